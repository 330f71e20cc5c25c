//! Writers: text tables for people, JSON and CSV for tools (DESIGN.md §3).

pub mod csv;
pub mod json;
pub mod table;
pub mod text;
