//! Writers: text tables for people, JSON and CSV for tools (DESIGN.md §3).

pub mod csv;
pub mod json;
pub mod plots;
pub mod sweep;
pub mod sweep_plots;
pub mod table;
pub mod text;
