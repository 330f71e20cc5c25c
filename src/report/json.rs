//! The JSON objects of DESIGN.md §3 (`resources`, `capacity`, `utilization`, `fits`,
//! `violations`, `timing`), shared by every subcommand that prints `--format json`.

use crate::estimate::{Estimate, Fit};
use crate::evaluate::Evaluation;
use crate::resources::{Kind, Resources};
use crate::sim::Timing;
use serde_json::{json, Map, Value};

/// `{ "lut", "ff", "dsp", "bram36", "uram" }`.
pub fn resources(r: &Resources) -> Value {
    let mut m = Map::new();
    for k in Kind::ALL {
        let v = r.get(k);
        m.insert(
            k.key().into(),
            if v.is_finite() { json!(v) } else { Value::Null },
        );
    }
    Value::Object(m)
}

/// `timing`: cycles, latency_ms, fps, clock_mhz, dsp_efficiency (and how it was obtained).
pub fn timing(t: &Timing) -> Value {
    json!({
        "cycles": t.cycles,
        "latency_ms": t.latency_ms,
        "fps": t.fps,
        "clock_mhz": t.clock_mhz,
        "dsp_efficiency": t.dsp_efficiency,
        "mode": t.mode.name(),
    })
}

/// `fits`, `violations`, `capacity`, `limits`, `utilization`.
pub fn fit(f: &Fit, into: &mut Map<String, Value>) {
    into.insert("capacity".into(), resources(&f.capacity));
    into.insert("limits".into(), resources(&f.limits));
    into.insert("utilization".into(), resources(&f.utilization));
    into.insert("fits".into(), json!(f.fits));
    into.insert(
        "violations".into(),
        Value::Array(
            f.violations
                .iter()
                .map(|v| {
                    json!({
                        "resource": v.resource,
                        "used": v.used,
                        "limit": v.limit,
                        "over_pct": v.over_pct(),
                        "reason": v.reason,
                    })
                })
                .collect(),
        ),
    );
}

/// The breakdown by component.
pub fn breakdown(e: &Estimate) -> Value {
    Value::Array(
        e.components
            .iter()
            .map(|c| {
                json!({
                    "component": c.name,
                    "primitive": c.primitive,
                    "resources": resources(&c.resources),
                })
            })
            .collect(),
    )
}

/// The full object for one evaluated design point.
pub fn evaluation(name: &str, ev: &Evaluation) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("name".into(), json!(name));
    m.insert("part".into(), json!(ev.part.name));
    m.insert("speed_grade".into(), json!(ev.speed_grade));
    m.insert("resources".into(), resources(&ev.estimate.total));
    fit(&ev.fit, &mut m);
    m.insert("timing".into(), timing(&ev.timing));
    m.insert("breakdown".into(), breakdown(&ev.estimate));
    m.insert("passes".into(), json!(ev.plan.total_passes()));
    m.insert("macs".into(), json!(ev.plan.total_macs()));
    m
}

fn stalls(s: &crate::sim::Stalls) -> Value {
    let mut m = Map::new();
    for c in crate::sim::Stalls::CAUSES {
        m.insert(c.into(), json!(s.get(c)));
    }
    Value::Object(m)
}

fn phases(b: &crate::sim::Breakdown) -> Value {
    let mut m = Map::new();
    for p in crate::sim::Breakdown::PHASES {
        m.insert(p.into(), json!(b.get(p)));
    }
    Value::Object(m)
}

/// The object `simulate --format json` prints: `timing`, `per_layer`, `mode` (DESIGN.md §3)
/// plus the breakdown, stalls by cause, cycles per pass, traffic, DDR4 and clock checks.
pub fn simulation(name: &str, ev: &Evaluation, r: &crate::sim::SimResult) -> Map<String, Value> {
    let plan = &ev.plan;
    let t = Timing::from_cycles(plan, r.summary.cycles, r.mode);
    let mut m = Map::new();
    m.insert("name".into(), json!(name));
    m.insert("part".into(), json!(ev.part.name));
    m.insert("speed_grade".into(), json!(ev.speed_grade));
    m.insert("mode".into(), json!(r.mode.name()));
    m.insert("timing".into(), timing(&t));
    m.insert("gops".into(), json!(t.gops(plan)));
    m.insert("ops_per_mac".into(), json!(2));
    m.insert("macs".into(), json!(plan.total_macs()));
    m.insert("multipliers".into(), json!(plan.engine.mult.count));
    m.insert("passes".into(), json!(r.summary.passes));
    let pc: u64 = r.layers.iter().map(|l| l.pass_cycles).sum();
    m.insert(
        "cycles_per_pass".into(),
        json!({
            "min": r.layers.iter().map(|l| l.min_pass_cycles).min(),
            "max": r.layers.iter().map(|l| l.max_pass_cycles).max(),
            "mean": pc as f64 / r.summary.passes.max(1) as f64,
        }),
    );
    m.insert("breakdown".into(), phases(&r.summary.breakdown));
    m.insert("stalls".into(), stalls(&r.summary.breakdown.stalls));
    m.insert("accesses".into(), json!(r.summary.accesses));
    m.insert(
        "per_layer".into(),
        Value::Array(
            r.layers
                .iter()
                .zip(&plan.layers)
                .map(|(l, lp)| {
                    json!({
                        "layer": l.layer,
                        "passes": l.passes,
                        "cycles": l.cycles(),
                        "latency_ms": l.cycles() as f64 / (plan.clock_mhz * 1e3),
                        "start": l.start,
                        "end": l.end,
                        "in_groups": lp.in_groups,
                        "out_groups": lp.out_groups,
                        "cycles_per_pass": {
                            "min": l.min_pass_cycles,
                            "max": l.max_pass_cycles,
                            "mean": l.mean_pass_cycles(),
                        },
                        "breakdown": phases(&l.breakdown),
                        "stalls": stalls(&l.breakdown.stalls),
                        "ddr4_read_bytes": l.accesses.ddr4_read_bytes,
                        "ddr4_write_bytes": l.accesses.ddr4_write_bytes,
                    })
                })
                .collect(),
        ),
    );
    m.insert(
        "ddr4".into(),
        match &plan.dram {
            None => Value::Null,
            Some(d) => json!({
                "channels": d.channels,
                "peak_gbps": d.peak_gbps,
                "sustained_gbps": d.sustained_gbps,
                "bytes_per_cycle": d.bytes_per_cycle_q16 as f64 / (1u64 << crate::arch::RATE_FRAC_BITS) as f64,
                "read_latency_cycles": d.read_latency,
                "overlap": d.overlap,
                "staging_buffers": d.staging_buffers,
                "map_bytes": d.map_bytes,
                "read_bytes": r.summary.accesses.ddr4_read_bytes,
                "write_bytes": r.summary.accesses.ddr4_write_bytes,
            }),
        },
    );
    let clocks: Vec<_> = ev
        .fit
        .violations
        .iter()
        .filter(|v| v.resource == "clock_mhz")
        .map(|v| json!({"used": v.used, "limit": v.limit, "reason": v.reason}))
        .collect();
    m.insert(
        "clock".into(),
        json!({"clock_mhz": plan.clock_mhz, "feasible": clocks.is_empty(), "violations": clocks}),
    );
    fit(&ev.fit, &mut m);
    m
}
