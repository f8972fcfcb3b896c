//! # deligrasp
//!
//! The runtime of deligrasp: configuration, the grasp pipeline (plan -> grasp) and the
//! command-line interface, on top of [`deligrasp_core`]. The CLI is a thin layer over
//! this library, so everything `deligrasp grasp` does is available to Rust programs.
//!
//! ```
//! use deligrasp::{config::Config, pipeline::{GraspRequest, plan, run_sim}};
//!
//! let config = Config::default();
//! let request = GraspRequest::new("raspberry");
//! let planned = plan(&request, &config).unwrap();
//! let report = run_sim(&planned, &config, 0, &mut deligrasp_core::controller::NoObserver).unwrap();
//! assert!(report.outcome.is_success());
//! ```

pub mod bench;
pub mod cli;
pub mod config;
pub mod error;
pub mod gripper_model;
pub mod interrupt;
pub mod job;
pub mod pipeline;
pub mod planning;
pub mod reference;
pub mod runlog;
pub mod sim_bus;
pub use deligrasp_core::strategy;
pub mod verify;

pub use deligrasp_core as core;
pub use error::Error;
