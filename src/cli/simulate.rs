//! `roadseg-dse simulate FILE`: cycles, latency, per-layer passes, stalls by cause.

use crate::error::{Error, Result};
use crate::evaluate::evaluate;
use crate::reference;
use crate::report::{json, text};
use crate::sim::{self, Mode};
use std::path::PathBuf;
use std::process::ExitCode;

/// Simulator mode on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SimMode {
    /// Closed form (the same counts as exact).
    Fast,
    /// FSMs stepped cycle by cycle (the reference).
    Exact,
}

/// Output format of `simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SimFormat {
    Table,
    Json,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    point: super::PointArgs,
    /// fast (closed form) or exact (cycle by cycle); both give the same counts.
    #[arg(long, value_enum, default_value = "fast")]
    mode: SimMode,
    /// table or json.
    #[arg(long, value_enum, default_value = "table")]
    format: SimFormat,
    /// Write one CSV row per pass (layer, pass, start, end, stalls by cause) to this file.
    #[arg(long)]
    trace: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let (dp, part) = a.point.load()?;
    let file = a.point.file.display().to_string();
    // A plan that cannot run is the file's fault: say which file.
    sim::check(&crate::arch::Plan::new(&dp)).map_err(|e| Error::input(&file, e.to_string()))?;
    let ev = evaluate(&dp, part)?;
    let mode = match a.mode {
        SimMode::Fast => Mode::Fast,
        SimMode::Exact => Mode::Exact,
    };
    let r = sim::simulate(&ev.plan, mode, a.trace.is_some())?;
    if let Some(path) = &a.trace {
        sim::trace::write(path, &r.passes)?;
    }
    let paper = reference::is_paper_design(&dp, &ev.part.name).then(reference::paper);
    match a.format {
        SimFormat::Json => {
            let mut m = json::simulation(&dp.name, &ev, &r);
            if let Some(p) = &paper {
                m.insert(
                    "paper".into(),
                    serde_json::json!({
                        "source": p.source,
                        "latency_ms": p.latency_ms,
                        "cycles_per_pass": p.cycles_per_pass,
                    }),
                );
            }
            println!("{}", serde_json::to_string_pretty(&m).expect("json"));
        }
        SimFormat::Table => {
            println!(
                "{} on {} (speed grade {}), {} MHz\n",
                dp.name, ev.part.name, ev.speed_grade, dp.accelerator.clock_mhz
            );
            print!("{}", text::simulation(&ev, &r, paper.as_ref()));
            if let Some(path) = &a.trace {
                println!(
                    "\ntrace: {} passes written to {}",
                    r.passes.len(),
                    path.display()
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
