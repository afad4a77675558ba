//! flow-solver: resin filling of a fibre preform on a moving mesh (Darcy flow of resin and
//! air in the fabric layer of an RTM mould), as a coupling participant and standalone.
//!
//! - [`setup::Setup`]: the validated `[participants.flow]` scene section ([`config`] documents
//!   every key).
//! - [`solver::FlowSolver`]: the finite-volume solver (mesh, motion, pressure, filling).
//! - [`participant::FlowParticipant`]: the coupling participant around it (interface mesh,
//!   displacement in, force out, checkpoints, VTU output, metrics).
//! - [`standalone`]: running a scene without the coupler.

// Cell loops index several per-cell arrays by the cell id; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod assembly;
pub mod column_laws;
pub mod config;
pub mod cross_flux;
pub mod dual;
pub mod error;
pub mod faces;
pub mod faer_cg;
pub mod fluxes;
pub mod gates;
pub mod interface;
pub mod kept_factor;
pub mod law;
pub mod layered;
pub mod mesh;
pub mod motion;
pub mod multigrid;
pub mod multigrid_cg;
pub mod newton;
pub mod newton_loop;
pub mod newton_system;
pub mod overflow;
pub mod participant;
pub mod partner;
pub mod permeability;
pub mod plane_strain;
pub mod pocket_pressure;
pub mod pockets;
pub mod preform;
pub mod pressure;
pub mod schedule;
pub mod setup;
pub mod solid;
pub mod solver;
pub mod sparse_lu;
pub mod standalone;
pub mod state;
pub mod static_faces;
pub mod step;
pub mod strength;
pub mod surface;
pub mod vtk;

pub use error::FlowError;
pub use setup::Setup;
pub use solver::FlowSolver;
