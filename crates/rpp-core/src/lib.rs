#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod batch;
pub mod collision;
pub mod config;
pub mod error;
pub mod generate;
pub mod ladder;
pub mod lattice;
pub mod motion;
pub mod moveit;
pub mod paper;
pub mod plan;
pub mod planner;
pub mod pose;
pub mod posture;
pub mod problem;
pub mod robot;
mod rounding;
pub mod scene;
pub mod search;
pub mod timing;

/// The math crate, re-exported so users get the version the core uses.
pub use nalgebra;

pub use error::{Result, RppError};
pub use plan::{Outcome, Plan};
pub use problem::Problem;
pub use robot::{DhJoint, Robot};
pub use scene::Scene;
