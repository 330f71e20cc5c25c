//! The sweep report's text files: `summary.md` for people, `summary.json` for tools.

use super::table::{amount, thousands};
use crate::dse::summary::{PointSummary, Summary};
use std::fmt::Write;

fn point_row(p: &PointSummary, axes: &[String]) -> String {
    let mut cells = vec![
        p.label.clone(),
        p.index.map_or("—".into(), |i| i.to_string()),
    ];
    for a in axes {
        cells.push(p.params.get(a).cloned().unwrap_or_else(|| "—".into()));
    }
    cells.extend([
        p.part.clone(),
        format!("{:.3}", p.latency_ms),
        format!("{:.1}", p.fps),
        amount(p.resources.dsp),
        amount(p.resources.bram36),
        amount(p.resources.lut),
        amount(p.resources.ff),
        amount(p.resources.uram),
    ]);
    format!("| {} |", cells.join(" | "))
}

fn point_header(axes: &[String]) -> String {
    let mut h = vec!["point".to_string(), "index".to_string()];
    h.extend(axes.iter().cloned());
    h.extend(
        [
            "part",
            "latency (ms)",
            "fps",
            "DSP",
            "BRAM36 tiles",
            "LUT",
            "FF",
            "URAM",
        ]
        .map(String::from),
    );
    let sep = vec!["---"; h.len()].join(" | ");
    format!("| {} |\n| {} |", h.join(" | "), sep)
}

/// "N points (E evaluated, I invalid combinations skipped), F feasible, P on the Pareto front".
pub fn counts(s: &Summary) -> String {
    format!(
        "{} points ({} evaluated, {} invalid combinations skipped), {} feasible, {} on the Pareto front",
        thousands(s.total as f64),
        thousands(s.evaluated as f64),
        thousands(s.invalid_count as f64),
        thousands(s.feasible as f64),
        thousands(s.front_size as f64),
    )
}

/// `summary.md`.
pub fn markdown(s: &Summary) -> String {
    let axes: Vec<String> = s.axes.iter().map(|a| a.0.clone()).collect();
    let mut m = String::new();
    let _ = writeln!(m, "# Sweep `{}`\n", s.name);
    if !s.description.is_empty() {
        let _ = writeln!(m, "{}\n", s.description);
    }
    let _ = writeln!(m, "From `{}`: {}.\n", s.file, counts(s));
    let _ = writeln!(m, "Objectives: {}.", s.objectives.join(", "));
    if !s.constraints.is_empty() {
        let c: Vec<String> = s
            .constraints
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        let _ = writeln!(m, "Constraints: {}.", c.join(", "));
    }
    let _ = writeln!(m, "\nAxes:\n");
    for (a, v) in &s.axes {
        let _ = writeln!(m, "- `{a}`: {}", v.join(", "));
    }
    if !s.invalid.is_empty() {
        let _ = writeln!(m, "\n## Invalid combinations, by reason\n");
        let _ = writeln!(m, "| field | points | example |\n| --- | --- | --- |");
        for r in &s.invalid {
            let _ = writeln!(
                m,
                "| `{}` | {} | {} |",
                r.field,
                thousands(r.count as f64),
                r.example
            );
        }
    }
    let _ = writeln!(m, "\n## Best point per objective\n");
    if s.best.is_empty() {
        let _ = writeln!(
            m,
            "No feasible point: every point breaks a budget, a clock limit or a constraint."
        );
    } else {
        let _ = writeln!(m, "{}", point_header(&axes));
        for b in &s.best {
            let mut p = b.point.clone();
            p.label = b.objective.clone();
            let _ = writeln!(m, "{}", point_row(&p, &axes));
        }
    }
    if let Some(p) = &s.paper {
        let _ = writeln!(m, "\n## The paper's design\n");
        let r = &p.reported_resources;
        let _ = writeln!(
            m,
            "Reported: {:.1} ms, {} DSP, {} BRAM tiles, {} LUT, {} FF on the XCKU115. \
             Through this tool's models (with the sweep's budgets): {:.3} ms, {} DSP, {} BRAM tiles, {} LUT, {} FF{}.\n",
            p.reported_latency_ms,
            thousands(r.dsp),
            thousands(r.bram36),
            thousands(r.lut),
            thousands(r.ff),
            p.model.latency_ms,
            amount(p.model.resources.dsp),
            amount(p.model.resources.bram36),
            amount(p.model.resources.lut),
            amount(p.model.resources.ff),
            if p.model.feasible { "" } else { " — infeasible under this sweep's budgets and constraints" },
        );
        if p.on_front {
            let _ = writeln!(m, "No feasible point of the sweep dominates it: it is on the Pareto front of these objectives.");
        } else {
            let _ = writeln!(
                m,
                "{} front point(s) dominate it (better or equal in every objective, strictly better in one). The most improved:\n",
                p.dominated_count
            );
            let metrics: Vec<String> = s.objective_metrics.clone();
            let _ = writeln!(
                m,
                "| index | {} |\n| --- | {} |",
                metrics
                    .iter()
                    .map(|k| format!("{k} change"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                vec!["---"; metrics.len()].join(" | ")
            );
            for d in &p.dominated_by {
                let cells: Vec<String> = metrics
                    .iter()
                    .map(|k| {
                        d.change_pct
                            .get(k)
                            .copied()
                            .flatten()
                            .map_or("—".into(), |v| format!("{v:+.1} %"))
                    })
                    .collect();
                let _ = writeln!(m, "| {} | {} |", d.index, cells.join(" | "));
            }
        }
    }
    if !s.accuracy.is_empty() || !s.validation.is_empty() {
        let _ = writeln!(m, "\n## Accuracy (bit-accurate datapath)\n");
        let _ = writeln!(m, "Validated on {}.", s.accuracy_source);
        let untrained = s.accuracy.iter().any(|e| !e.accuracy.trained);
        if untrained {
            let _ = writeln!(
                m,
                "Some networks ran with untrained (He-initialized) weights: their MaxF and AP mean nothing; agreement still measures the datapath."
            );
        }
        let f = |v: f64| {
            if v.is_finite() {
                format!("{:.2} %", 100.0 * v)
            } else {
                "—".into()
            }
        };
        if !s.validation.is_empty() {
            let _ = writeln!(m, "\nThe best front points:\n");
            let _ = writeln!(
                m,
                "| point | index | part | latency (ms) | DSP | BRAM36 | agreement | max abs error | MaxF float | MaxF fixed | AP float | AP fixed |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
            );
            for p in &s.validation {
                let a = &p.accuracy;
                let _ = writeln!(
                    m,
                    "| {} | {} | {} | {:.3} | {} | {} | {:.3} % | {:.2e} | {} | {} | {} | {} |",
                    p.point.label,
                    p.point.index.unwrap_or(0),
                    p.point.part,
                    p.point.latency_ms,
                    amount(p.point.resources.dsp),
                    amount(p.point.resources.bram36),
                    100.0 * a.agreement,
                    a.max_abs_error,
                    f(a.max_f_float),
                    f(a.max_f_fixed),
                    f(a.ap_float),
                    f(a.ap_fixed)
                );
            }
        }
        if !s.accuracy.is_empty() {
            let _ = writeln!(
                m,
                "\nEvery arithmetic validated (points with the same arithmetic share it):\n"
            );
            let _ = writeln!(
                m,
                "| layers | kernel | filters | data bits | weight bits | accumulator bits | agreement | score SQNR (dB) | MaxF float | MaxF fixed | AP fixed | trained |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
            );
            for e in &s.accuracy {
                let a = &e.accuracy;
                let _ = writeln!(
                    m,
                    "| {} | {} | {} | {} | {} | {} | {:.3} % | {:.1} | {} | {} | {} | {} |",
                    e.layers,
                    e.kernel,
                    e.filters,
                    e.data_bits,
                    e.weight_bits,
                    e.accumulator_bits,
                    100.0 * a.agreement,
                    a.score_sqnr_db,
                    f(a.max_f_float),
                    f(a.max_f_fixed),
                    f(a.ap_fixed),
                    if a.trained { "yes" } else { "no" }
                );
            }
        }
    }
    let _ = writeln!(m, "\n## Pareto front\n");
    if s.front.is_empty() {
        let _ = writeln!(m, "Empty: no feasible point.");
    } else {
        let _ = writeln!(
            m,
            "{} points (all in `pareto.csv`; the first 50 here).\n",
            thousands(s.front_size as f64)
        );
        let _ = writeln!(m, "{}", point_header(&axes));
        for p in s.front.iter().take(50) {
            let _ = writeln!(m, "{}", point_row(p, &axes));
        }
    }
    let _ = writeln!(m, "\n## Plots\n");
    for (f, what) in [
        ("latency_vs_dsp", "latency against DSP slices"),
        ("latency_vs_bram", "latency against block-RAM tiles"),
        (
            "utilization",
            "utilization of the chosen points beside the paper's Table II",
        ),
        (
            "per_layer",
            "per-layer cycles of the lowest-latency feasible point",
        ),
    ] {
        let _ = writeln!(m, "- [{what}]({f}.svg) (also `{f}.png`)");
    }
    m
}

/// `summary.json`.
pub fn json(s: &Summary) -> String {
    serde_json::to_string_pretty(s).expect("summary serializes")
}
