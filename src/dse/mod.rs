//! Design-space exploration: sweep files, their expansion, parallel evaluation, Pareto
//! fronts, and the ILP optimizer.

pub mod params;
pub mod pareto;
pub mod record;
pub mod run;
pub mod space;
pub mod spec;
pub mod summary;
pub mod sweep;
