//! `roadseg-dse`: design-space exploration for the FPGA CNN accelerator of Lyu, Bai and
//! Huang ("Real-Time Road Segmentation Using LiDAR Data Processing on an FPGA").
//!
//! Data flows one way: a TOML design point (`config`) becomes an `arch::Plan`, the one
//! description of the hardware; the estimator (`estimate`), the cycle simulator (`sim`)
//! and the bit-accurate datapath read the plan; `dse` sweeps many points and `report`
//! writes what they found.

pub mod arch;
pub mod cli;
pub mod config;
pub mod device;
pub mod dse;
pub mod error;
pub mod estimate;
pub mod evaluate;
pub mod lidar;
pub mod reference;
pub mod report;
pub mod resources;
pub mod sim;
pub mod util;

pub use error::{Error, Result};
