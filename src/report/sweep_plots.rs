//! The four plots of a sweep report, drawn from `points.csv`, `pareto.csv` and
//! `summary.json` — the same code for a sweep that just finished and for `plot DIR`.

use super::plots::{
    draw_bars, draw_lines_pair, draw_scatter, render_both, Bars, Lines, Marker, Scatter, VLine,
};
use super::table::thousands;
use crate::dse::summary::Summary;
use crate::error::{Error, Result};
use crate::resources::Kind;
use plotters::style::RGBColor;
use std::collections::HashSet;
use std::path::Path;

/// Resolution of the plot grid: cells of 1/400 of a decade in each coordinate.
const CELLS_PER_DECADE: f64 = 400.0;

fn cell(v: f64) -> i32 {
    if v > 0.0 && v.is_finite() {
        (v.log10() * CELLS_PER_DECADE).floor() as i32
    } else {
        i32::MIN
    }
}

/// The plotted points of a sweep, kept as one point per cell of a fine logarithmic grid
/// (the first point to reach a cell, in index order): bounded by the number of distinct
/// cells, not by the sweep's size, and the same whether filled during the sweep or from
/// `points.csv` afterwards.
#[derive(Debug, Clone, Default)]
pub struct PlotCells {
    /// (x cell, y cell, feasible) → (x, y), for latency against DSP and against BRAM.
    dsp: std::collections::HashMap<(i32, i32, bool), (u64, f64, f64)>,
    bram: std::collections::HashMap<(i32, i32, bool), (u64, f64, f64)>,
    /// The exact 2-objective fronts (x, latency) of the feasible points.
    front_dsp: Vec<(f64, f64)>,
    front_bram: Vec<(f64, f64)>,
    pub feasible: u64,
    pub infeasible: u64,
}

impl PlotCells {
    /// Adds one point (`index` orders the ties: the lowest index keeps a cell).
    /// Values are taken as the CSV stores them, so the sweep and `plot DIR` draw the same.
    pub fn add(&mut self, index: u64, latency_ms: f64, dsp: f64, bram36: f64, feasible: bool) {
        let v = crate::dse::sweep::csv_value;
        let (latency_ms, dsp, bram36) = (v(latency_ms), v(dsp), v(bram36));
        if feasible {
            self.feasible += 1;
        } else {
            self.infeasible += 1;
        }
        if feasible {
            front2_insert(&mut self.front_dsp, (dsp, latency_ms));
            front2_insert(&mut self.front_bram, (bram36, latency_ms));
        }
        let y = cell(latency_ms);
        for (map, x) in [(&mut self.dsp, dsp), (&mut self.bram, bram36)] {
            let e = map
                .entry((cell(x), y, feasible))
                .or_insert((index, x, latency_ms));
            if index < e.0 {
                *e = (index, x, latency_ms);
            }
        }
    }

    /// Merges another accumulator (any order gives the same result).
    pub fn merge(&mut self, o: PlotCells) {
        for p in o.front_dsp {
            front2_insert(&mut self.front_dsp, p);
        }
        for p in o.front_bram {
            front2_insert(&mut self.front_bram, p);
        }
        self.feasible += o.feasible;
        self.infeasible += o.infeasible;
        for (mine, theirs) in [(&mut self.dsp, o.dsp), (&mut self.bram, o.bram)] {
            for (k, v) in theirs {
                let e = mine.entry(k).or_insert(v);
                if v.0 < e.0 {
                    *e = v;
                }
            }
        }
    }

    /// The kept points of one plot, in index order: (x, y, feasible).
    fn points(&self, kind: Kind) -> Vec<(f64, f64, bool)> {
        let map = if kind == Kind::Dsp {
            &self.dsp
        } else {
            &self.bram
        };
        let mut v: Vec<(u64, f64, f64, bool)> =
            map.iter().map(|(k, p)| (p.0, p.1, p.2, k.2)).collect();
        v.sort_by_key(|p| (p.0, p.3));
        v.into_iter().map(|p| (p.1, p.2, p.3)).collect()
    }
}

fn read_csv_columns(path: &Path, cols: &[&str]) -> Result<Vec<Vec<String>>> {
    let name = path.display().to_string();
    let mut rdr = csv::Reader::from_path(path).map_err(|e| Error::input(&name, e.to_string()))?;
    let headers = rdr
        .headers()
        .map_err(|e| Error::input(&name, e.to_string()))?
        .clone();
    let idx: Vec<usize> = cols
        .iter()
        .map(|c| {
            headers
                .iter()
                .position(|h| h == *c)
                .ok_or_else(|| Error::input(&name, format!("no column `{c}`")))
        })
        .collect::<Result<_>>()?;
    let mut out = vec![Vec::new(); cols.len()];
    for r in rdr.records() {
        let r = r.map_err(|e| Error::input(&name, e.to_string()))?;
        for (o, &i) in out.iter_mut().zip(&idx) {
            o.push(r.get(i).unwrap_or("").to_string());
        }
    }
    Ok(out)
}

fn parse<T: std::str::FromStr>(path: &Path, col: &str, v: &str) -> Result<T> {
    v.parse().map_err(|_| {
        Error::input(
            path.display().to_string(),
            format!("column `{col}`: cannot read {v:?}"),
        )
    })
}

/// Keeps `front` the set of points no other point beats in both coordinates (one per tie).
fn front2_insert(front: &mut Vec<(f64, f64)>, p: (f64, f64)) {
    if front.iter().any(|q| q.0 <= p.0 && q.1 <= p.1) {
        return;
    }
    front.retain(|q| !(p.0 <= q.0 && p.1 <= q.1));
    front.push(p);
}

/// Reads the plotted columns of points.csv into plot cells (streaming).
pub fn read_points(path: &Path) -> Result<PlotCells> {
    let name = path.display().to_string();
    let mut rdr = csv::Reader::from_path(path).map_err(|e| Error::input(&name, e.to_string()))?;
    let headers = rdr
        .headers()
        .map_err(|e| Error::input(&name, e.to_string()))?
        .clone();
    let col = |c: &str| {
        headers
            .iter()
            .position(|h| h == c)
            .ok_or_else(|| Error::input(&name, format!("no column `{c}`")))
    };
    let (ci, cl, cd, cb, cf) = (
        col("index")?,
        col("latency_ms")?,
        col("dsp")?,
        col("bram36")?,
        col("feasible")?,
    );
    let mut p = PlotCells::default();
    let mut rec = csv::ByteRecord::new();
    while rdr
        .read_byte_record(&mut rec)
        .map_err(|e| Error::input(&name, e.to_string()))?
    {
        let g = |i: usize| {
            rec.get(i)
                .and_then(|b| std::str::from_utf8(b).ok())
                .unwrap_or("")
        };
        p.add(
            parse(path, "index", g(ci))?,
            parse(path, "latency_ms", g(cl))?,
            parse(path, "dsp", g(cd))?,
            parse(path, "bram36", g(cb))?,
            g(cf) == "true",
        );
    }
    Ok(p)
}

/// Reads summary.json of a finished sweep.
pub fn read_summary(dir: &Path) -> Result<Summary> {
    let p = dir.join("summary.json");
    let s = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
    serde_json::from_str(&s).map_err(|e| Error::input(p.display().to_string(), e.to_string()))
}

fn scatter(s: &Summary, cells: &PlotCells, front: &[(f64, f64, f64)], kind: Kind) -> Scatter {
    let mut sc = Scatter {
        title: format!(
            "{}: latency vs {}",
            s.name,
            if kind == Kind::Dsp {
                "DSP slices"
            } else {
                "block RAM"
            }
        ),
        x_label: kind.label().into(),
        y_label: "latency per scan (ms)".into(),
        ..Scatter::default()
    };
    for (x, y, feasible) in cells.points(kind) {
        if feasible {
            sc.feasible.push((x, y));
        } else {
            sc.infeasible.push((x, y));
        }
    }
    let mut f2 = if kind == Kind::Dsp {
        cells.front_dsp.clone()
    } else {
        cells.front_bram.clone()
    };
    f2.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    sc.front2d = f2;
    sc.n_feasible = cells.feasible;
    sc.n_infeasible = cells.infeasible;
    sc.front = front
        .iter()
        .map(|&(lat, dsp, bram)| (if kind == Kind::Dsp { dsp } else { bram }, lat))
        .collect();
    if let Some(p) = &s.paper {
        let rep = p.reported_resources.get(kind);
        sc.markers.push(Marker {
            x: rep,
            y: p.reported_latency_ms,
            label: format!(
                "paper XCKU115 (reported): {} ms, {}",
                p.reported_latency_ms,
                thousands(rep)
            ),
            color: RGBColor(200, 30, 30),
            filled: true,
        });
        let m = p.model.resources.get(kind);
        sc.markers.push(Marker {
            x: m,
            y: p.model.latency_ms,
            label: format!(
                "paper design (this model): {:.1} ms, {}",
                p.model.latency_ms,
                thousands(m)
            ),
            color: RGBColor(140, 20, 120),
            filled: false,
        });
    }
    // With many parts only their capacities are drawn, labelled by name.
    let many = s.parts.len() > 3;
    for part in &s.parts {
        let cap = part.capacity.get(kind);
        if cap > 0.0 {
            sc.vlines.push(VLine {
                x: cap,
                label: if many {
                    part.name.trim_start_matches("XC").to_string()
                } else {
                    format!("{} capacity {}", part.name, thousands(cap))
                },
                dashed: false,
            });
        }
        let lim = part.limits.get(kind);
        if !many && lim > 0.0 && lim < cap {
            sc.vlines.push(VLine {
                x: lim,
                label: format!("{} budget {}", part.name, thousands(lim)),
                dashed: true,
            });
        }
    }
    sc
}

fn utilization(s: &Summary) -> Bars {
    let kinds = Kind::ALL;
    let mut b = Bars {
        title: format!(
            "{}: utilization of chosen points (% of each point's part)",
            s.name
        ),
        y_label: "utilization (%)".into(),
        categories: kinds.iter().map(|k| k.key().to_uppercase()).collect(),
        series: Vec::new(),
        hline: Some((100.0, "100 % of the part".into())),
        stacked: false,
    };
    let mut seen = HashSet::new();
    for best in &s.best {
        let p = &best.point;
        if p.index.is_some_and(|i| !seen.insert(i)) {
            continue;
        }
        b.series.push((
            format!("{} (#{}, {})", best.objective, p.index.unwrap_or(0), p.part),
            kinds.iter().map(|k| pct(p.utilization.get(*k))).collect(),
        ));
    }
    if let Some(p) = &s.paper {
        b.series.push((
            format!("paper design, this model ({})", p.model.part),
            kinds
                .iter()
                .map(|k| pct(p.model.utilization.get(*k)))
                .collect(),
        ));
        let cap = crate::device::lookup("xcku115")
            .map(|p| p.capacity())
            .unwrap_or_default();
        b.series.push((
            "paper Table II, reported (XCKU115, BRAM of 2,160)".into(),
            kinds
                .iter()
                .map(|k| {
                    if *k == Kind::Uram {
                        f64::NAN
                    } else {
                        pct(p.reported_resources.get(*k) / cap.get(*k))
                    }
                })
                .collect(),
        ));
    }
    b
}

fn pct(frac: f64) -> f64 {
    if frac.is_finite() {
        frac * 100.0
    } else {
        f64::NAN
    }
}

fn per_layer(s: &Summary) -> Bars {
    let phase = |f: fn(&crate::dse::summary::LayerCycles) -> u64| -> Vec<f64> {
        s.per_layer.iter().map(|l| f(l) as f64).collect()
    };
    Bars {
        title: format!(
            "{}: cycles per layer of point #{} (best {})",
            s.name,
            s.per_layer_point.unwrap_or(0),
            s.objective_metrics.first().cloned().unwrap_or_default()
        ),
        y_label: "cycles (p = passes)".into(),
        categories: s
            .per_layer
            .iter()
            .map(|l| format!("L{} ({}p)", l.layer, l.passes))
            .collect(),
        series: vec![
            ("streaming".into(), phase(|l| l.stream)),
            ("line-buffer fill and row wrap".into(), phase(|l| l.fill)),
            ("loading the layer input".into(), phase(|l| l.load)),
            ("drain and FSM turnaround".into(), phase(|l| l.control)),
            ("stalls (DDR4, ports, weights)".into(), phase(|l| l.stalls)),
        ],
        hline: None,
        stacked: true,
    }
}

/// Draws every plot of a sweep folder into it, reading its files.
pub fn draw_all(dir: &Path) -> Result<()> {
    let s = read_summary(dir)?;
    let cells = read_points(&dir.join("points.csv"))?;
    let pareto = dir.join("pareto.csv");
    let cols = read_csv_columns(&pareto, &["latency_ms", "dsp", "bram36"])?;
    let mut front = Vec::new();
    for ((lat, dsp), bram) in cols[0].iter().zip(&cols[1]).zip(&cols[2]) {
        front.push((
            parse(&pareto, "latency_ms", lat)?,
            parse(&pareto, "dsp", dsp)?,
            parse(&pareto, "bram36", bram)?,
        ));
    }
    draw(dir, &s, &cells, &front)
}

/// Draws every plot from a summary, the plot cells and the front (latency, DSP, BRAM).
pub fn draw(dir: &Path, s: &Summary, cells: &PlotCells, front: &[(f64, f64, f64)]) -> Result<()> {
    for (stem, kind) in [
        ("latency_vs_dsp", Kind::Dsp),
        ("latency_vs_bram", Kind::Bram36),
    ] {
        let sc = scatter(s, cells, front, kind);
        render_both(
            dir,
            stem,
            |a| draw_scatter(a, &sc),
            |a| draw_scatter(a, &sc),
        )?;
    }
    let u = utilization(s);
    render_both(
        dir,
        "utilization",
        |a| draw_bars(a, &u),
        |a| draw_bars(a, &u),
    )?;
    if !s.per_layer.is_empty() {
        let l = per_layer(s);
        render_both(dir, "per_layer", |a| draw_bars(a, &l), |a| draw_bars(a, &l))?;
    }
    if !s.accuracy.is_empty() {
        let (m, g) = accuracy_vs_bits(s);
        render_both(
            dir,
            "accuracy_vs_bits",
            |a| draw_lines_pair(a, &m, &g),
            |a| draw_lines_pair(a, &m, &g),
        )?;
    }
    Ok(())
}

/// MaxF (fixed point) and class agreement against the data width, one line per weight
/// width (and per network when the sweep varies it); float MaxF as the reference.
fn accuracy_vs_bits(s: &Summary) -> (Lines, Lines) {
    use std::collections::BTreeMap;
    let several_nets = s
        .accuracy
        .iter()
        .map(|e| (e.layers, e.kernel, e.filters, e.accumulator_bits))
        .collect::<HashSet<_>>()
        .len()
        > 1;
    // Keyed by (network, weight bits) so the series come in numeric order.
    let mut maxf: BTreeMap<(String, u32), Vec<(f64, f64)>> = BTreeMap::new();
    let mut agree: BTreeMap<(String, u32), Vec<(f64, f64)>> = BTreeMap::new();
    let mut floats: BTreeMap<String, f64> = BTreeMap::new();
    for e in &s.accuracy {
        let net = if several_nets {
            format!(
                "L{} K{} F{} acc {}, ",
                e.layers, e.kernel, e.filters, e.accumulator_bits
            )
        } else {
            String::new()
        };
        let a = &e.accuracy;
        let k = (net.clone(), e.weight_bits);
        maxf.entry(k.clone())
            .or_default()
            .push((e.data_bits as f64, a.max_f_fixed));
        agree
            .entry(k)
            .or_default()
            .push((e.data_bits as f64, a.agreement));
        if a.max_f_float.is_finite() {
            floats.insert(format!("{net}float reference MaxF"), a.max_f_float);
        }
    }
    let name =
        |((net, w), v): ((String, u32), Vec<(f64, f64)>)| (format!("{net}{w}-bit weights"), v);
    let trained = s.accuracy.iter().all(|e| e.accuracy.trained);
    let m = Lines {
        title: format!(
            "BEV MaxF, fixed point{}",
            if trained {
                ""
            } else {
                " (UNTRAINED weights: meaningless)"
            }
        ),
        x_label: "data bits".into(),
        y_label: "MaxF (fraction)".into(),
        series: maxf.into_iter().map(name).collect(),
        hlines: floats.into_iter().map(|(k, v)| (v, k)).collect(),
    };
    let g = Lines {
        title: "cells where fixed-point class = float class".into(),
        x_label: "data bits".into(),
        y_label: "agreement".into(),
        series: agree.into_iter().map(name).collect(),
        hlines: vec![(0.999, "99.9 %".into())],
    };
    (m, g)
}
