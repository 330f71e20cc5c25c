//! `roadseg-dse sweep FILE`: evaluate every design point of a sweep file and write the
//! report folder (points.csv, pareto.csv, summary.md, summary.json, plots).

use crate::dse::run::{default_out, run_to_dir, RunOptions};
use crate::dse::spec::SweepSpec;
use crate::error::Result;
use crate::report::table::{amount, thousands};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep file (TOML), e.g. configs/sweep_xcku115.toml.
    file: PathBuf,
    /// Report folder (default: reports/<sweep name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Refuse sweeps with more points than this.
    #[arg(long, default_value_t = 10_000_000)]
    max_points: u64,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let spec = SweepSpec::load(&a.file)?;
    let opts = RunOptions {
        out: a.out.clone().unwrap_or_else(|| default_out(&spec)),
        max_points: a.max_points,
        progress: !a.quiet,
    };
    let (s, dir) = run_to_dir(&spec, &opts)?;
    println!(
        "{}: {} points, {} evaluated, {} invalid, {} feasible, {} on the Pareto front ({:.2} s)",
        s.name,
        thousands(s.total as f64),
        thousands(s.evaluated as f64),
        thousands(s.invalid_count as f64),
        thousands(s.feasible as f64),
        thousands(s.front_size as f64),
        s.seconds
    );
    for r in &s.invalid {
        println!(
            "  skipped {} invalid: {} ({})",
            thousands(r.count as f64),
            r.field,
            r.example
        );
    }
    for b in &s.best {
        let p = &b.point;
        let params: Vec<String> = p.params.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!(
            "  {}: #{} {} -> {:.3} ms, {} DSP, {} BRAM tiles, {} LUT on {}",
            b.objective,
            p.index.unwrap_or(0),
            params.join(" "),
            p.latency_ms,
            amount(p.resources.dsp),
            amount(p.resources.bram36),
            amount(p.resources.lut),
            p.part
        );
    }
    if let Some(p) = &s.paper {
        println!(
            "  paper design (model: {:.3} ms, {} DSP, {} BRAM tiles): {}",
            p.model.latency_ms,
            amount(p.model.resources.dsp),
            amount(p.model.resources.bram36),
            if p.on_front {
                "on the Pareto front".to_string()
            } else {
                format!("dominated by {} front point(s)", p.dominated_count)
            }
        );
    }
    println!("report: {}", dir.display());
    Ok(ExitCode::SUCCESS)
}
