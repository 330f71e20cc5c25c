//! Small helpers shared by every module: atomic file output, PNG output.

pub mod fsio;
pub mod png;
pub mod serde_f64;
