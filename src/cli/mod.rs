//! The command line: one file per subcommand, each parsing its arguments, calling the
//! library and printing. No logic lives here.

mod devices;
mod estimate;
mod fit;
mod model_args;
mod optimize;
mod plot;
mod scans;
mod segment;
mod simulate;
mod sweep;
mod train;
mod validate;

use crate::error::Result;
use clap::{Parser, Subcommand, ValueEnum};
use std::process::ExitCode;

/// Design-space exploration for an FPGA CNN accelerator that segments the road in LiDAR scans.
#[derive(Debug, Parser)]
#[command(name = "roadseg-dse", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Resources of a design point on its part, with a breakdown and the paper's Table II.
    Estimate(estimate::Args),
    /// Exit 0 when a design fits its part's budgets and clock limits, 1 when not.
    Fit(fit::Args),
    /// The part database: capacities and clock limits per speed grade.
    Devices(devices::Args),
    /// Cycle simulation: latency, per-layer passes and cycles, stalls by cause, DSP efficiency.
    Simulate(simulate::Args),
    /// Evaluate every point of a sweep file; write points, Pareto front, summary and plots.
    Sweep(sweep::Args),
    /// Redraw the plots of a finished sweep from its report folder.
    Plot(plot::Args),
    /// The best design of a sweep's space as an integer linear program, and its memory placement.
    Optimize(optimize::Args),
    /// LiDAR scans: synthetic KITTI-format scans, inspection, projection pictures.
    Scans(scans::Args),
    /// Float reference vs bit-accurate datapath on scans: agreement, errors, SQNR, MaxF/AP.
    Validate(validate::Args),
    /// The road in one scan from the bit-accurate datapath, as BEV and range-image PNGs.
    Segment(segment::Args),
    /// Train a design point's network on labelled scans (checkpoints, --resume).
    Train(train::Args),
}

/// Output format of a report printed to stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Table,
    Json,
    Csv,
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Estimate(a) => estimate::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Devices(a) => devices::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Optimize(a) => optimize::run(a),
        Command::Scans(a) => scans::run(a),
        Command::Validate(a) => validate::run(a),
        Command::Segment(a) => segment::run(a),
        Command::Train(a) => train::run(a),
    }
}

/// A design point and the part to judge it on: the arguments of estimate, fit and simulate.
#[derive(Debug, clap::Args)]
pub(crate) struct PointArgs {
    /// A design point (TOML), e.g. configs/paper_xcku115.toml.
    pub file: std::path::PathBuf,
    /// Use this part instead of the file's target (a name from `devices`, or a part TOML).
    #[arg(long)]
    pub part: Option<String>,
    /// Speed grade on the part (default: the file's).
    #[arg(long, allow_hyphen_values = true)]
    pub speed_grade: Option<String>,
}

impl PointArgs {
    /// Loads the design point with the overrides applied.
    pub fn load(&self) -> Result<(crate::config::DesignPoint, Option<crate::device::Part>)> {
        load_point(
            &self.file,
            self.part.as_deref(),
            self.speed_grade.as_deref(),
        )
    }
}

/// Loads a design point and applies `--part` / `--speed-grade` overrides.
pub(crate) fn load_point(
    file: &std::path::Path,
    part: Option<&str>,
    grade: Option<&str>,
) -> Result<(crate::config::DesignPoint, Option<crate::device::Part>)> {
    let mut dp = crate::config::DesignPoint::load(file)?;
    let part = part.map(crate::device::from_arg).transpose()?;
    if let Some(p) = &part {
        dp.target.part = p.name.clone();
    }
    if let Some(g) = grade {
        dp.target.speed_grade = g.to_string();
    }
    if let Some(p) = &part {
        if p.grade(&dp.target.speed_grade).is_none() {
            return Err(crate::error::Error::Invalid(format!(
                "--part {}: no speed grade {:?}; it has {} (choose one with --speed-grade)",
                p.name,
                dp.target.speed_grade,
                p.grade_names().join(", ")
            )));
        }
    } else if grade.is_some() {
        dp.validate()
            .map_err(|v| v.into_error(&file.display().to_string(), None))?;
    }
    Ok((dp, part))
}
