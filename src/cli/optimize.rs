//! `roadseg-dse optimize FILE`: the best design of a sweep's space under its budgets, as an
//! integer linear program, then the memory placement of that design.

use super::Format;
use crate::dse::optimize::{describe, optimize, parse_objective};
use crate::dse::placement::place;
use crate::dse::record::point_at;
use crate::dse::spec::SweepSpec;
use crate::error::{Error, Result};
use crate::report::table::{amount, thousands, Table};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep file (TOML): its axes are the space, its budgets and constraints the limits.
    file: PathBuf,
    /// The objective: a metric (latency_ms, fps, cycles, lut, ff, dsp, bram36, uram), optionally
    /// prefixed by min: or max: (default: the sweep file's first objective).
    #[arg(long)]
    objective: Option<String>,
    /// table or json.
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let spec = SweepSpec::load(&a.file)?;
    let objective = match &a.objective {
        Some(s) => Some(parse_objective(s).ok_or_else(|| {
            Error::Invalid(format!(
                "--objective {s:?}: expected a metric (latency_ms, fps, cycles, lut, ff, dsp, bram36, uram), optionally min: or max:"
            ))
        })?),
        None => None,
    };
    let o = optimize(&spec, objective)?;
    let placement = o.best.and_then(|(i, _)| {
        let dp = point_at(&spec, i);
        let part = dp.target.part().ok()?;
        let limits = dp.target.budget_pct.limits(&part.capacity());
        place(&crate::arch::Plan::new(&dp), &part, &limits)
    });
    if a.format == Format::Json {
        let mut v = serde_json::to_value(&o).expect("outcome serializes");
        if let (Some((i, _)), Some(r)) = (o.best, o.record) {
            let params: serde_json::Map<String, serde_json::Value> = describe(&spec, i)
                .into_iter()
                .map(|(k, v)| (k, json!(v.to_string())))
                .collect();
            v["design"] = json!({
                "index": i,
                "params": params,
                "resources": crate::report::json::resources(&r.resources),
                "utilization": crate::report::json::resources(&r.utilization),
                "latency_ms": r.latency_ms,
                "fps": r.fps,
                "cycles": r.cycles,
            });
        }
        v["feasible"] = json!(o.best.is_some());
        v["placement"] = serde_json::to_value(&placement).expect("placement serializes");
        println!("{}", serde_json::to_string_pretty(&v).expect("json"));
        return Ok(if o.best.is_some() {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        });
    }
    println!(
        "{}: {} for {} points ({} engine options, {} valid within the latency/fps constraints, {} after removing dominated ones) on {}",
        spec.name,
        o.objective,
        thousands(o.space_points as f64),
        thousands(o.options as f64),
        thousands(o.options_valid as f64),
        thousands(o.options_after_dominance as f64),
        o.sites.join(", ")
    );
    println!(
        "ILP: {} variables, {} constraints, solved (with the binding analysis) in {:.3} s by microlp",
        thousands(o.variables as f64),
        thousands(o.constraints as f64),
        o.solve_seconds
    );
    match (o.best, o.record) {
        (Some((i, v)), Some(r)) => {
            let params: Vec<String> = describe(&spec, i)
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect();
            println!(
                "optimum: #{i} {} -> {} = {v:.6}",
                params.join(" "),
                o.objective
            );
            println!(
                "  {:.3} ms ({:.1} fps), {} DSP, {} BRAM tiles, {} URAM, {} LUT, {} FF",
                r.latency_ms,
                r.fps,
                amount(r.resources.dsp),
                amount(r.resources.bram36),
                amount(r.resources.uram),
                amount(r.resources.lut),
                amount(r.resources.ff)
            );
        }
        _ => println!("no feasible design in this space"),
    }
    for b in &o.binding {
        match (b.least_needed, b.relaxed_optimum) {
            (Some((need, lim)), _) => println!(
                "  binds: {} — the smallest design needs {} against a limit of {}",
                b.constraint,
                amount(need),
                amount(lim)
            ),
            (None, Some(r)) => println!(
                "  binds: {} — without it the optimum would be {r:.6}",
                b.constraint
            ),
            (None, None) => println!("  binds: {}", b.constraint),
        }
    }
    if let Some(p) = &placement {
        println!("\nmemory placement of the optimum (ILP, {:.3} s): summed utilization {:.4} vs {:.4} as configured", p.seconds, p.cost, p.configured_cost);
        let mut t = Table::new([
            "memory",
            "count",
            "depth x width",
            "configured",
            "placed in",
            "BRAM36",
            "URAM",
            "LUT",
        ]);
        for m in &p.memories {
            t.row([
                m.role.name().to_string(),
                m.count.to_string(),
                format!("{} x {}", thousands(m.depth as f64), m.width),
                m.configured.name().to_string(),
                m.chosen.name().to_string(),
                amount(m.resources.bram36),
                amount(m.resources.uram),
                amount(m.resources.lut),
            ]);
        }
        print!("{}", t.render());
    }
    Ok(if o.best.is_some() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
