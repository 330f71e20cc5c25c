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

/// The report of `simulate`: totals, where the cycles go, stalls, layers, DDR4, clock.
pub fn simulation(
    ev: &Evaluation,
    r: &crate::sim::SimResult,
    paper: Option<&PaperReference>,
) -> String {
    use crate::sim::{Breakdown, Stalls, Timing};
    let plan = &ev.plan;
    let t = Timing::from_cycles(plan, r.summary.cycles, r.mode);
    let cycles = r.summary.cycles as f64;
    let mut s = String::new();
    let pc: u64 = r.layers.iter().map(|l| l.pass_cycles).sum();
    let mean = pc as f64 / r.summary.passes.max(1) as f64;
    let _ = writeln!(
        s,
        "total {} cycles = {:.3} ms at {} MHz ({:.1} fps) [{}]",
        thousands(cycles),
        t.latency_ms,
        plan.clock_mhz,
        t.fps,
        r.mode.describe()
    );
    let per: Vec<String> = r.layers.iter().map(|l| format!("{}", l.passes)).collect();
    let _ = writeln!(
        s,
        "{} passes (per layer: {}); cycles per pass: min {}, max {}, mean {:.1}",
        r.summary.passes,
        per.join(" + "),
        thousands(
            r.layers
                .iter()
                .map(|l| l.min_pass_cycles)
                .min()
                .unwrap_or(0) as f64
        ),
        thousands(
            r.layers
                .iter()
                .map(|l| l.max_pass_cycles)
                .max()
                .unwrap_or(0) as f64
        ),
        mean
    );
    let _ = writeln!(
        s,
        "DSP efficiency {:.1} % (useful MACs / ({} multipliers x cycles)); {:.1} GOP/s achieved (1 MAC = 2 ops)",
        t.dsp_efficiency * 100.0,
        thousands(plan.engine.mult.count as f64),
        t.gops(plan)
    );
    if let Some(p) = paper {
        let _ = writeln!(
            s,
            "paper: {} ms ({} model), about {} cycles per pass ({} model); the paper's \"352 times\" is 11 x 32, the engine runs {} passes",
            p.latency_ms,
            error_pct(t.latency_ms, p.latency_ms),
            thousands(p.cycles_per_pass),
            error_pct(mean, p.cycles_per_pass),
            r.summary.passes
        );
    }
    let clock: Vec<_> = ev
        .fit
        .violations
        .iter()
        .filter(|v| v.resource == "clock_mhz")
        .collect();
    if clock.is_empty() {
        let _ = writeln!(
            s,
            "clock {} MHz is within the DSP and memory fmax of {} speed grade {}",
            plan.clock_mhz, ev.part.name, ev.speed_grade
        );
    } else {
        for v in clock {
            let _ = writeln!(
                s,
                "CLOCK VIOLATION: {} MHz > {} MHz ({}); the cycles above assume it closes",
                v.used, v.limit, v.reason
            );
        }
    }

    s.push_str("\nWhere the cycles go\n");
    let b = &r.summary.breakdown;
    let mut tb = Table::new(["phase", "cycles", "share", "what"]);
    let what = |k: &str| match k {
        "stream" => "scan cycles that complete an output word",
        "fill" => "line-buffer fill: (K-1) lines + lookahead before the first window",
        "edge" => "row wrap of the window (no output)",
        "drain" => "pipeline latency after a pass's last read",
        "pass_turnaround" => "loop FSM between passes",
        "load" => "padding-RAM writes of each layer's input",
        "layer_turnaround" => "layer FSM transitions",
        "weight_load" => "stall: shadow weights not ready",
        "port_conflict" => "stall: channels sharing a padding-RAM write port",
        "ddr4_read" => "stall: load waits for DDR4 read data",
        "ddr4_write" => "stall: waits for a DDR4 write-back",
        _ => "",
    };
    for k in Breakdown::PHASES.iter().chain(Stalls::CAUSES.iter()) {
        let v = b.get(k) as f64;
        tb.row([
            k.to_string(),
            thousands(v),
            pct(v / cycles.max(1.0)),
            what(k).to_string(),
        ]);
    }
    tb.row([
        "total".to_string(),
        thousands(b.total() as f64),
        pct(b.total() as f64 / cycles.max(1.0)),
        String::new(),
    ]);
    s.push_str(&tb.render());

    s.push_str("\nPer layer\n");
    let mut tl = Table::new([
        "layer",
        "passes",
        "in x out groups",
        "cycles",
        "ms",
        "cycles/pass",
        "load cycles",
        "stall cycles",
    ]);
    for (l, lp) in r.layers.iter().zip(&plan.layers) {
        tl.row([
            l.layer.to_string(),
            l.passes.to_string(),
            format!("{} x {}", lp.in_groups, lp.out_groups),
            thousands(l.cycles() as f64),
            format!("{:.3}", l.cycles() as f64 / (plan.clock_mhz * 1e3)),
            if l.min_pass_cycles == l.max_pass_cycles {
                thousands(l.min_pass_cycles as f64)
            } else {
                format!(
                    "{}-{}",
                    thousands(l.min_pass_cycles as f64),
                    thousands(l.max_pass_cycles as f64)
                )
            },
            thousands(l.breakdown.load as f64),
            thousands(l.breakdown.stalls.total() as f64),
        ]);
    }
    s.push_str(&tl.render());

    if let Some(d) = &plan.dram {
        let a = &r.summary.accesses;
        let _ = writeln!(
            s,
            "\nDDR4: {} channel(s), {:.2} GB/s peak, {:.2} GB/s sustained = {:.2} bytes/cycle at {} MHz; \
             read latency {} cycles; write-back {} ({} staging buffer(s) of one pass each)\n\
             traffic: {:.2} MiB read, {:.2} MiB written per inference ({} KiB per output map)",
            d.channels,
            d.peak_gbps,
            d.sustained_gbps,
            d.bytes_per_cycle_q16 as f64 / (1u64 << crate::arch::RATE_FRAC_BITS) as f64,
            plan.clock_mhz,
            d.read_latency,
            if d.overlap { "overlapped with compute" } else { "not overlapped" },
            d.staging_buffers,
            a.ddr4_read_bytes as f64 / 1048576.0,
            a.ddr4_write_bytes as f64 / 1048576.0,
            d.map_bytes / 1024,
        );
    }
    s
}
