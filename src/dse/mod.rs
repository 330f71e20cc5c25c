//! Design-space exploration: sweep files, their expansion, parallel evaluation, Pareto
//! fronts, and the ILP optimizer.

pub mod accuracy;
pub mod optimize;
pub mod params;
pub mod pareto;
pub mod placement;
pub mod record;
pub mod run;
pub mod space;
pub mod spec;
pub mod summary;
pub mod sweep;
