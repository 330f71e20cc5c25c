//! `roadseg-dse plot DIR`: redraw the plots of a finished sweep from its files.

use crate::error::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep report folder (with points.csv, pareto.csv and summary.json).
    dir: PathBuf,
}

pub fn run(a: Args) -> Result<ExitCode> {
    crate::report::sweep_plots::draw_all(&a.dir)?;
    println!("plots redrawn in {}", a.dir.display());
    Ok(ExitCode::SUCCESS)
}
