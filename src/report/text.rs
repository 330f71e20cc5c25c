//! Human-readable reports of one evaluated design point.

use super::table::{amount, error_pct, pct, thousands, Table};
use crate::estimate::memory_maps;
use crate::evaluate::Evaluation;
use crate::reference::PaperReference;
use crate::resources::Kind;
use std::fmt::Write;

/// Resources, capacity, utilization (and the paper's Table II beside them when given).
pub fn resources(ev: &Evaluation, paper: Option<&PaperReference>) -> String {
    let mut head = vec![
        "resource",
        "used",
        "capacity",
        "utilization",
        "budget limit",
    ];
    if paper.is_some() {
        head.extend(["paper Table II", "model error"]);
    }
    let mut t = Table::new(head);
    for k in Kind::ALL {
        let used = ev.estimate.total.get(k);
        let mut row = vec![
            k.label().to_string(),
            amount(used),
            thousands(ev.fit.capacity.get(k)),
            pct(ev.fit.utilization.get(k)),
            amount(ev.fit.limits.get(k)),
        ];
        if let Some(p) = paper {
            let r = p.resources.get(k);
            if k == Kind::Uram {
                row.extend(["—".to_string(), "—".to_string()]);
            } else {
                row.extend([thousands(r), error_pct(used, r)]);
            }
        }
        t.row(row);
    }
    t.render()
}

/// The breakdown by component.
pub fn breakdown(ev: &Evaluation) -> String {
    let mut t = Table::new([
        "component",
        "primitive",
        "LUT",
        "FF",
        "DSP",
        "BRAM36",
        "URAM",
    ]);
    for c in &ev.estimate.components {
        let r = &c.resources;
        t.row([
            c.name.to_string(),
            c.primitive.to_string(),
            amount(r.lut),
            amount(r.ff),
            amount(r.dsp),
            amount(r.bram36),
            amount(r.uram),
        ]);
    }
    let r = &ev.estimate.total;
    t.row([
        "total".to_string(),
        String::new(),
        amount(r.lut),
        amount(r.ff),
        amount(r.dsp),
        amount(r.bram36),
        amount(r.uram),
    ]);
    t.render()
}

/// Every memory: count, depth × width, storage, the primitive shape and what it costs.
pub fn memories(ev: &Evaluation) -> String {
    let mut t = Table::new([
        "memory",
        "count",
        "depth x width (bits)",
        "storage",
        "shape",
        "primitives each",
        "BRAM36 tiles",
        "URAM",
        "LUT",
    ]);
    for m in memory_maps(&ev.plan, ev.part.family) {
        let s = m.mapping.shape;
        let shape = if m.storage == crate::config::Storage::Ddr4 {
            "off chip".to_string()
        } else {
            format!("{} {}x{}", s.primitive, s.depth, s.width)
        };
        t.row([
            m.role.name().to_string(),
            m.count.to_string(),
            format!("{} x {}", thousands(m.depth as f64), m.width),
            m.storage.name().to_string(),
            shape,
            format!("{} x {}", m.mapping.columns, m.mapping.banks),
            amount(m.total.bram36),
            amount(m.total.uram),
            amount(m.total.lut),
        ]);
    }
    t.render()
}

/// The DSP mapping in words, with the paper's 4,480 beside it when given.
pub fn dsp_note(ev: &Evaluation, paper: Option<&PaperReference>) -> String {
    let e = &ev.plan.engine;
    let d = &ev.estimate.dsp;
    let mut s = String::new();
    let _ = write!(
        s,
        "{} multipliers = {} units x {} filters x {}x{} taps x {} pixel(s)/cycle at {} x {} bits -> {} {} slices{}",
        thousands(e.mult.count as f64),
        e.conv_units,
        e.filters_per_unit,
        e.kernel,
        e.kernel,
        e.pixels_per_cycle,
        e.mult.a_bits,
        e.mult.b_bits,
        thousands(d.multipliers as f64),
        ev.part.family.dsp_name(),
        if d.packed { " (two products per slice, WP486)" } else { "" },
    );
    if d.tree_adders > 0 || d.absorbed_adders > 0 {
        let _ = write!(
            s,
            "; in-unit adder trees: {} adders in the multipliers' post-adders (PCIN cascade), {} slices as ALU adders",
            thousands(d.absorbed_adders as f64),
            thousands(d.tree_adders as f64)
        );
    }
    let _ = write!(s, "; total {}.", thousands(d.total() as f64));
    if let Some(p) = paper {
        let _ = write!(
            s,
            " The paper reports {}: {} above the {} multipliers alone ({:.1} per filter lane of {} taps).",
            thousands(p.resources.dsp),
            thousands(p.resources.dsp - e.mult.count as f64),
            thousands(e.mult.count as f64),
            (p.resources.dsp - e.mult.count as f64) / e.unit_tree.instances as f64,
            e.kernel * e.kernel,
        );
    }
    s
}

/// The latency line.
pub fn timing(ev: &Evaluation) -> String {
    let t = &ev.timing;
    format!(
        "latency {:.3} ms ({} cycles at {} MHz, {:.1} fps), {} passes, DSP efficiency {:.1} % [{}]",
        t.latency_ms,
        thousands(t.cycles as f64),
        t.clock_mhz,
        t.fps,
        ev.plan.total_passes(),
        t.dsp_efficiency * 100.0,
        t.mode.describe()
    )
}

/// The fit verdict: one line per violation.
pub fn verdict(ev: &Evaluation) -> String {
    if ev.fit.fits {
        return format!(
            "fits {} (speed grade {}) within its budgets at {} MHz\n",
            ev.part.name, ev.speed_grade, ev.plan.clock_mhz
        );
    }
    let mut s = format!(
        "does NOT fit {} (speed grade {}):\n",
        ev.part.name, ev.speed_grade
    );
    for v in &ev.fit.violations {
        let unit = if v.resource == "clock_mhz" {
            " MHz"
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "  {}: used {}{unit} > limit {}{unit} ({}), {:.1} % over",
            v.resource,
            amount(v.used),
            amount(v.limit),
            v.reason,
            v.over_pct()
        );
    }
    s
}
