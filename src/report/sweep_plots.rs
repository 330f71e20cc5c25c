//! The four plots of a sweep report, drawn from `points.csv`, `pareto.csv` and
//! `summary.json` — the same code for a sweep that just finished and for `plot DIR`.

use super::plots::{draw_bars, draw_scatter, render_both, Bars, Marker, Scatter, VLine};
use super::table::thousands;
use crate::dse::summary::Summary;
use crate::error::{Error, Result};
use crate::resources::Kind;
use plotters::style::RGBColor;
use std::collections::HashSet;
use std::path::Path;

/// The columns of points.csv the plots need.
#[derive(Debug, Default)]
pub struct PlotPoints {
    pub index: Vec<u64>,
    pub latency_ms: Vec<f64>,
    pub dsp: Vec<f64>,
    pub bram36: Vec<f64>,
    pub feasible: Vec<bool>,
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

/// Reads the plotted columns of points.csv (streaming; a million rows take ~30 MB).
pub fn read_points(path: &Path) -> Result<PlotPoints> {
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
    let mut p = PlotPoints::default();
    let mut rec = csv::StringRecord::new();
    while rdr
        .read_record(&mut rec)
        .map_err(|e| Error::input(&name, e.to_string()))?
    {
        let g = |i: usize| rec.get(i).unwrap_or("");
        p.index.push(parse(path, "index", g(ci))?);
        p.latency_ms.push(parse(path, "latency_ms", g(cl))?);
        p.dsp.push(parse(path, "dsp", g(cd))?);
        p.bram36.push(parse(path, "bram36", g(cb))?);
        p.feasible.push(g(cf) == "true");
    }
    Ok(p)
}

/// Reads summary.json of a finished sweep.
pub fn read_summary(dir: &Path) -> Result<Summary> {
    let p = dir.join("summary.json");
    let s = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
    serde_json::from_str(&s).map_err(|e| Error::input(p.display().to_string(), e.to_string()))
}

fn scatter(s: &Summary, pts: &PlotPoints, front: &HashSet<u64>, kind: Kind) -> Scatter {
    let xs = if kind == Kind::Dsp {
        &pts.dsp
    } else {
        &pts.bram36
    };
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
    for (i, &x) in xs.iter().enumerate() {
        let p = (x, pts.latency_ms[i]);
        if pts.feasible[i] {
            sc.feasible.push(p);
            if front.contains(&pts.index[i]) {
                sc.front.push(p);
            }
        } else {
            sc.infeasible.push(p);
        }
    }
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

/// Draws every plot of a sweep folder into it.
pub fn draw_all(dir: &Path) -> Result<()> {
    let s = read_summary(dir)?;
    let pts = read_points(&dir.join("points.csv"))?;
    let front: HashSet<u64> = read_csv_columns(&dir.join("pareto.csv"), &["index"])?
        .remove(0)
        .iter()
        .map(|v| parse(&dir.join("pareto.csv"), "index", v))
        .collect::<Result<_>>()?;
    for (stem, kind) in [
        ("latency_vs_dsp", Kind::Dsp),
        ("latency_vs_bram", Kind::Bram36),
    ] {
        let sc = scatter(&s, &pts, &front, kind);
        render_both(
            dir,
            stem,
            |a| draw_scatter(a, &sc),
            |a| draw_scatter(a, &sc),
        )?;
    }
    let u = utilization(&s);
    render_both(
        dir,
        "utilization",
        |a| draw_bars(a, &u),
        |a| draw_bars(a, &u),
    )?;
    if !s.per_layer.is_empty() {
        let l = per_layer(&s);
        render_both(dir, "per_layer", |a| draw_bars(a, &l), |a| draw_bars(a, &l))?;
    }
    Ok(())
}
