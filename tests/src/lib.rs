//! Participants that live with the system tests: the elastic-tube benchmark pair and the stub
//! that can stand in for any solver.

pub mod invalid;
pub mod stub;
pub mod tube;
