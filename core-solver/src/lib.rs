//! Finite-element foam core of rtm-cosim: plane strain quad8 and hex20 elements, linear elastic
//! (factorized once, every load a forward/back substitution), structured box meshes, VTU output,
//! and the coupling participant that reads interface forces and writes interface displacements.

pub mod assembly;
pub mod box_mesh;
pub mod calculix;
pub mod compliance;
pub mod config;
pub mod dofs;
pub mod element;
pub mod hyperelastic;
pub mod inp;
pub mod kinematics;
pub mod linear;
pub mod loads;
pub mod material;
pub mod mesh;
pub mod model;
pub mod msh;
pub mod newton;
pub mod participant;
pub mod post;
pub mod shape;
pub mod solver;
pub mod sparse_solver;
pub mod vtu;

pub use participant::CoreParticipant;
pub use solver::CoreSolver;
