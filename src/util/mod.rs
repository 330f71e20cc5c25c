//! Small helpers shared by every module: atomic file output.

pub mod fsio;
