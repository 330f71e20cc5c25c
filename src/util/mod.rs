//! Small helpers shared by every module: atomic file output.

pub mod fsio;
pub mod serde_f64;
