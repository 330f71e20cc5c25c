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
