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
    /// Validate the K best Pareto points with the bit-accurate datapath (agreement with the
    /// float reference, and BEV MaxF/AP) and add them to the report.
    #[arg(long, value_name = "K")]
    validate: Option<usize>,
    /// Validation scans: synthetic:N[:SEED] or a folder of KITTI scans (default: the sweep
    /// file's [validate] scans, else synthetic:4:5000).
    #[arg(long)]
    scans: Option<String>,
    /// Weights (.npz) for the validation (default: the sweep file's, else the shipped ones).
    #[arg(long)]
    weights: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let spec = SweepSpec::load(&a.file)?;
    let accuracy = if a.scans.is_some() || a.weights.is_some() {
        let mut o = crate::dse::accuracy::options(&spec)?;
        if let Some(s) = &a.scans {
            o.scans = crate::datapath::validate::ScanSource::parse(s, 5000)
                .map_err(|m| crate::error::Error::Invalid(format!("--scans {m}")))?;
        }
        if let Some(w) = &a.weights {
            o.weights = Some(w.clone());
        }
        Some(o)
    } else {
        None
    };
    let opts = RunOptions {
        out: a.out.clone().unwrap_or_else(|| default_out(&spec)),
        max_points: a.max_points,
        progress: !a.quiet,
        validate: a.validate,
        accuracy,
    };
    let (s, dir) = run_to_dir(&spec, &opts)?;
    println!(
        "{}: {} ({:.2} s)",
        s.name,
        crate::report::sweep::counts(&s),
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
    if !s.accuracy.is_empty() {
        println!(
            "  validated {} arithmetic(s) on {}",
            s.accuracy.len(),
            s.accuracy_source
        );
    }
    for p in &s.validation {
        let a = &p.accuracy;
        println!(
            "  pick #{}: agreement {:.3} %, max |Δp| {:.2e}, MaxF float {} / fixed {}{}",
            p.point.index.unwrap_or(0),
            100.0 * a.agreement,
            a.max_abs_error,
            fmt_frac(a.max_f_float),
            fmt_frac(a.max_f_fixed),
            if a.trained {
                ""
            } else {
                " (untrained weights: MaxF means nothing)"
            }
        );
    }
    println!("report: {}", dir.display());
    Ok(ExitCode::SUCCESS)
}

fn fmt_frac(v: f64) -> String {
    if v.is_finite() {
        format!("{:.2} %", 100.0 * v)
    } else {
        "n/a".into()
    }
}
