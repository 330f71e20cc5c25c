//! Plots of a sweep, drawn with plotters into SVG and PNG (text in the PNGs is rendered
//! with the embedded DejaVu Sans, so it reads the same on a machine without fonts).

use crate::error::{Error, Result};
use crate::util::fsio::write_atomic;
use plotters::coord::ranged1d::AsRangedCoord;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

const W: u32 = 1100;
const H: u32 = 720;

/// Registers the embedded fonts once (plotters' ab_glyph backend has none by itself).
fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

fn draw_err<E: std::fmt::Debug>(e: E) -> Error {
    Error::Invalid(format!("plot: {e:?}"))
}

/// Draws the same picture into `stem.svg` and `stem.png` in `dir`, atomically.
pub fn render_both(
    dir: &Path,
    stem: &str,
    draw_svg: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Result<()>,
    draw_png: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<()>,
) -> Result<()> {
    fonts();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        draw_svg(&root)?;
        root.present().map_err(draw_err)?;
    }
    write_atomic(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
    let mut buf = vec![0u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        draw_png(&root)?;
        root.present().map_err(draw_err)?;
    }
    let img = image::RgbImage::from_raw(W, H, buf)
        .ok_or_else(|| Error::Invalid("plot: bad image buffer".into()))?;
    let mut png = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut png),
        image::ImageOutputFormat::Png,
    )
    .map_err(|e| Error::Invalid(format!("plot: png: {e}")))?;
    write_atomic(&dir.join(format!("{stem}.png")), &png)
}

/// The series legend every chart draws, in a light box.
fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    size: u32,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", size))
        .draw()
        .map_err(draw_err)
}

/// A labelled marker (e.g. the paper's design).
#[derive(Debug, Clone)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub label: String,
    pub color: RGBColor,
    pub filled: bool,
}

/// A vertical line at `x` (a part's capacity or a budget).
#[derive(Debug, Clone)]
pub struct VLine {
    pub x: f64,
    pub label: String,
    pub dashed: bool,
}

/// Everything a latency-versus-resource scatter shows.
#[derive(Debug, Clone, Default)]
pub struct Scatter {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub infeasible: Vec<(f64, f64)>,
    pub feasible: Vec<(f64, f64)>,
    /// Members of the sweep's (multi-objective) Pareto front.
    pub front: Vec<(f64, f64)>,
    /// The exact 2-objective front of all feasible points (smaller x, smaller y); when empty,
    /// it is computed from `feasible`.
    pub front2d: Vec<(f64, f64)>,
    /// Points behind `feasible` and `infeasible` (which may be thinned).
    pub n_feasible: u64,
    pub n_infeasible: u64,
    pub markers: Vec<Marker>,
    pub vlines: Vec<VLine>,
}

/// Drops points that would land on the same 2-pixel cell: a million points stay drawable.
fn thin(
    points: &[(f64, f64)],
    tx: &dyn Fn(f64) -> f64,
    ty: &dyn Fn(f64) -> f64,
    xr: (f64, f64),
    yr: (f64, f64),
) -> Vec<(f64, f64)> {
    let cells_x = (W / 2) as f64;
    let cells_y = (H / 2) as f64;
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for &(x, y) in points {
        let cx = ((tx(x) - xr.0) / (xr.1 - xr.0) * cells_x).floor() as i64;
        let cy = ((ty(y) - yr.0) / (yr.1 - yr.0) * cells_y).floor() as i64;
        if seen.insert((cx, cy)) {
            out.push((x, y));
        }
    }
    out
}

/// The 2D staircase front (smaller x, smaller y) of a set of points.
pub fn staircase(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for q in p {
        if front.last().is_none_or(|l| q.1 < l.1) {
            front.push(q);
        }
    }
    let mut line = Vec::new();
    for (i, q) in front.iter().enumerate() {
        if i > 0 {
            line.push((q.0, front[i - 1].1));
        }
        line.push(*q);
    }
    line
}

fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a >= 1e4 {
        super::table::thousands(v)
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        let s = format!("{v:.1}");
        s.trim_end_matches(".0").to_string()
    } else if a == 0.0 {
        "0".into()
    } else {
        format!("{v:.2}")
    }
}

/// Draws a scatter; an axis is logarithmic when its data span more than 30×.
pub fn draw_scatter<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, s: &Scatter) -> Result<()> {
    root.fill(&WHITE).map_err(draw_err)?;
    let all: Vec<(f64, f64)> = s
        .infeasible
        .iter()
        .chain(&s.feasible)
        .copied()
        .chain(s.markers.iter().map(|m| (m.x, m.y)))
        .filter(|p| p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0)
        .collect();
    let xs = all.iter().map(|p| p.0).chain(s.vlines.iter().map(|v| v.x));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (mut y0, mut y1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (1.0, 10.0, 1.0, 10.0);
    }
    let log_x = x1 / x0 > 30.0;
    let log_y = y1 / y0 > 30.0;
    // Margins: a fraction of the span, multiplicative on a log axis.
    let pad = |a: f64, b: f64, log: bool| {
        if log {
            (a / 1.25, b * 1.25)
        } else {
            let d = if b > a {
                (b - a) * 0.06
            } else {
                a.abs().max(1.0) * 0.1
            };
            ((a - d).max(0.0), b + d)
        }
    };
    let (xa, xb) = pad(x0, x1, log_x);
    let (ya, yb) = pad(y0, y1, log_y);
    match (log_x, log_y) {
        (false, false) => scatter_in(root, s, xa..xb, ya..yb, (xa, xb), (ya, yb), (false, false)),
        (true, false) => scatter_in(
            root,
            s,
            (xa..xb).log_scale(),
            ya..yb,
            (xa, xb),
            (ya, yb),
            (true, false),
        ),
        (false, true) => scatter_in(
            root,
            s,
            xa..xb,
            (ya..yb).log_scale(),
            (xa, xb),
            (ya, yb),
            (false, true),
        ),
        (true, true) => scatter_in(
            root,
            s,
            (xa..xb).log_scale(),
            (ya..yb).log_scale(),
            (xa, xb),
            (ya, yb),
            (true, true),
        ),
    }
}

/// Where a fraction `f` of an axis lies in data units (geometric on a log axis).
fn along(r: (f64, f64), f: f64, log: bool) -> f64 {
    if log {
        r.0 * (r.1 / r.0).powf(f)
    } else {
        r.0 + (r.1 - r.0) * f
    }
}

#[allow(clippy::too_many_arguments)]
fn scatter_in<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    s: &Scatter,
    xspec: X,
    yspec: Y,
    xr: (f64, f64),
    yr: (f64, f64),
    (log_x, log_y): (bool, bool),
) -> Result<()>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(root)
        .caption(&s.title, ("sans-serif", 22).into_font())
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(xspec, yspec)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(if log_x {
            format!("{} (log scale)", s.x_label)
        } else {
            s.x_label.clone()
        })
        .y_desc(if log_y {
            format!("{} (log scale)", s.y_label)
        } else {
            s.y_label.clone()
        })
        .x_label_formatter(&|v| fmt_tick(*v))
        .y_label_formatter(&|v| fmt_tick(*v))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err)?;

    let tx = |v: f64| if log_x { v.log10() } else { v };
    let ty = |v: f64| if log_y { v.log10() } else { v };
    let cells = ((tx(xr.0), tx(xr.1)), (ty(yr.0), ty(yr.1)));
    let grey = RGBColor(190, 190, 190);
    let blue = RGBColor(60, 110, 200);
    let orange = RGBColor(230, 120, 20);
    let inf = thin(&s.infeasible, &tx, &ty, cells.0, cells.1);
    chart
        .draw_series(inf.iter().map(|p| Circle::new(*p, 2, grey.filled())))
        .map_err(draw_err)?
        .label(format!(
            "infeasible ({} points)",
            super::table::thousands(s.n_infeasible.max(s.infeasible.len() as u64) as f64)
        ))
        .legend(move |(x, y)| Circle::new((x, y), 4, grey.filled()));
    let fea = thin(&s.feasible, &tx, &ty, cells.0, cells.1);
    chart
        .draw_series(fea.iter().map(|p| Circle::new(*p, 2, blue.filled())))
        .map_err(draw_err)?
        .label(format!(
            "feasible ({} points)",
            super::table::thousands(s.n_feasible.max(s.feasible.len() as u64) as f64)
        ))
        .legend(move |(x, y)| Circle::new((x, y), 4, blue.filled()));
    let stair = staircase(if s.front2d.is_empty() {
        &s.feasible
    } else {
        &s.front2d
    });
    chart
        .draw_series(LineSeries::new(stair, orange.stroke_width(2)))
        .map_err(draw_err)?
        .label("Pareto front of these two")
        .legend(move |(x, y)| {
            PathElement::new(vec![(x - 10, y), (x + 10, y)], orange.stroke_width(2))
        });
    if !s.front.is_empty() {
        chart
            .draw_series(
                s.front
                    .iter()
                    .map(|p| Cross::new(*p, 5, orange.stroke_width(2))),
            )
            .map_err(draw_err)?
            .label(format!(
                "on the sweep's Pareto front (all objectives, {} points)",
                s.front.len()
            ))
            .legend(move |(x, y)| Cross::new((x, y), 5, orange.stroke_width(2)));
    }
    for (i, v) in s.vlines.iter().enumerate() {
        let color = RGBColor(110, 110, 110);
        let pts = vec![(v.x, yr.0), (v.x, yr.1)];
        if v.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 8, 6, color.stroke_width(1)))
                .map_err(draw_err)?;
        } else {
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(1)))
                .map_err(draw_err)?;
        }
        let ylab = along(yr, 0.02 + 0.04 * (i % 8) as f64, log_y);
        chart
            .draw_series(std::iter::once(Text::new(
                format!(" {}", v.label),
                (v.x, ylab),
                ("sans-serif", 13).into_font().color(&color),
            )))
            .map_err(draw_err)?;
    }
    for (i, m) in s.markers.iter().enumerate() {
        let style = if m.filled {
            m.color.filled()
        } else {
            m.color.stroke_width(2)
        };
        chart
            .draw_series(std::iter::once(TriangleMarker::new((m.x, m.y), 9, style)))
            .map_err(draw_err)?;
        // Labels of nearby markers are stacked a line apart; a marker in the right part of the
        // plot gets its label on its left so the text stays inside.
        let frac = if log_x {
            (m.x / xr.0).ln() / (xr.1 / xr.0).ln()
        } else {
            (m.x - xr.0) / (xr.1 - xr.0)
        };
        let right = frac > 0.55;
        let dy = 18 * i as i32;
        let font = ("sans-serif", 14).into_font().color(&m.color);
        let (text, dx, font) = if right {
            (
                format!("{}  ", m.label),
                -4,
                font.pos(Pos::new(HPos::Right, VPos::Top)),
            )
        } else {
            (
                format!("  {}", m.label),
                4,
                font.pos(Pos::new(HPos::Left, VPos::Top)),
            )
        };
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((m.x, m.y)) + Text::new(text, (dx, dy - 8), font),
            ))
            .map_err(draw_err)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    Ok(())
}

/// Grouped bars: one group per category, one bar per series.
#[derive(Debug, Clone, Default)]
pub struct Bars {
    pub title: String,
    pub y_label: String,
    pub categories: Vec<String>,
    /// (series name, one value per category; NaN = not available).
    pub series: Vec<(String, Vec<f64>)>,
    /// A horizontal reference line (e.g. 100 %).
    pub hline: Option<(f64, String)>,
    /// Stack the series in one bar per category instead of side by side.
    pub stacked: bool,
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(60, 110, 200),
    RGBColor(230, 120, 20),
    RGBColor(60, 160, 80),
    RGBColor(150, 80, 180),
    RGBColor(200, 60, 60),
    RGBColor(120, 120, 120),
    RGBColor(30, 170, 190),
    RGBColor(180, 150, 40),
];

/// Draws grouped bars with the value printed above each bar.
pub fn draw_bars<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, b: &Bars) -> Result<()> {
    root.fill(&WHITE).map_err(draw_err)?;
    let ncat = b.categories.len().max(1) as f64;
    let tops: Vec<f64> = if b.stacked {
        (0..b.categories.len())
            .map(|c| {
                b.series
                    .iter()
                    .map(|s| s.1.get(c).copied().filter(|v| v.is_finite()).unwrap_or(0.0))
                    .sum()
            })
            .collect()
    } else {
        b.series.iter().flat_map(|s| s.1.iter().copied()).collect()
    };
    let ymax = tops
        .iter()
        .copied()
        .chain(b.hline.iter().map(|h| h.0))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * if b.stacked { 1.4 } else { 1.18 };
    let mut chart = ChartBuilder::on(root)
        .caption(&b.title, ("sans-serif", 22).into_font())
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5..ncat - 0.5, 0.0..ymax)
        .map_err(draw_err)?;
    // Category c is centred on x = c, where the axis puts its integer ticks.
    let cats = b.categories.clone();
    let cat_label = |v: &f64| {
        let i = v.round();
        if (v - i).abs() < 1e-6 && i >= 0.0 {
            cats.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(b.categories.len().max(1))
        .x_label_formatter(&cat_label)
        .y_desc(b.y_label.clone())
        .y_label_formatter(&|v| fmt_tick(*v))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(draw_err)?;
    let ns = if b.stacked {
        1.0
    } else {
        b.series.len().max(1) as f64
    };
    let width = 0.8 / ns;
    let mut base = vec![0.0f64; b.categories.len()];
    for (si, (name, vals)) in b.series.iter().enumerate() {
        let color = PALETTE[si % PALETTE.len()];
        let slot = if b.stacked { 0.0 } else { si as f64 };
        let rects: Vec<_> = vals
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .map(|(ci, v)| {
                let x0 = ci as f64 - 0.4 + slot * width;
                let y0 = if b.stacked { base[ci] } else { 0.0 };
                Rectangle::new([(x0, y0), (x0 + width * 0.92, y0 + v)], color.filled())
            })
            .collect();
        chart
            .draw_series(rects)
            .map_err(draw_err)?
            .label(name.clone())
            .legend(move |(x, y)| Rectangle::new([(x - 6, y - 6), (x + 6, y + 6)], color.filled()));
        if b.stacked {
            for (ci, v) in vals.iter().enumerate().filter(|(_, v)| v.is_finite()) {
                base[ci] += v;
            }
            continue;
        }
        for (ci, v) in vals.iter().enumerate().filter(|(_, v)| v.is_finite()) {
            let x0 = ci as f64 - 0.4 + slot * width;
            chart
                .draw_series(std::iter::once(Text::new(
                    fmt_tick(*v),
                    (x0, v + ymax * 0.012),
                    ("sans-serif", 12).into_font(),
                )))
                .map_err(draw_err)?;
        }
    }
    if b.stacked {
        for (ci, top) in base.iter().enumerate() {
            chart
                .draw_series(std::iter::once(Text::new(
                    fmt_tick(*top),
                    (ci as f64 - 0.4, top + ymax * 0.012),
                    ("sans-serif", 12).into_font(),
                )))
                .map_err(draw_err)?;
        }
    }
    if let Some((y, label)) = &b.hline {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(-0.5, *y), (ncat - 0.5, *y)],
                8,
                6,
                RGBColor(200, 60, 60).stroke_width(1),
            ))
            .map_err(draw_err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (-0.48, y + ymax * 0.01),
                ("sans-serif", 13).into_font().color(&RGBColor(200, 60, 60)),
            )))
            .map_err(draw_err)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    Ok(())
}

/// Line series on a linear chart (e.g. accuracy against word width).
#[derive(Debug, Clone, Default)]
pub struct Lines {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// (series name, points).
    pub series: Vec<(String, Vec<(f64, f64)>)>,
    /// Dashed horizontal references (value, label).
    pub hlines: Vec<(f64, String)>,
}

/// Draws line series with markers.
pub fn draw_lines<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, l: &Lines) -> Result<()> {
    root.fill(&WHITE).map_err(draw_err)?;
    let pts = l
        .series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    for (y, _) in &l.hlines {
        if y.is_finite() {
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let dx = ((x1 - x0) * 0.05).max(0.5);
    let dy = ((y1 - y0) * 0.08).max(1e-3);
    let mut chart = ChartBuilder::on(root)
        .caption(&l.title, ("sans-serif", 18).into_font())
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 - dx)..(x1 + dx), (y0 - dy)..(y1 + dy))
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(l.x_label.clone())
        .y_desc(l.y_label.clone())
        .x_label_formatter(&|v| fmt_tick(*v))
        .y_label_formatter(&|v| format!("{v:.3}"))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err)?;
    for (i, (name, p)) in l.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let mut p: Vec<(f64, f64)> = p
            .iter()
            .copied()
            .filter(|q| q.0.is_finite() && q.1.is_finite())
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(p.clone(), color.stroke_width(2)))
            .map_err(draw_err)?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x - 10, y), (x + 10, y)], color.stroke_width(2))
            });
        chart
            .draw_series(p.iter().map(|q| Circle::new(*q, 4, color.filled())))
            .map_err(draw_err)?;
    }
    for (y, label) in &l.hlines {
        if !y.is_finite() {
            continue;
        }
        let c = RGBColor(120, 120, 120);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0 - dx, *y), (x1 + dx, *y)],
                8,
                6,
                c.stroke_width(1),
            ))
            .map_err(draw_err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (x0 - dx * 0.8, *y),
                ("sans-serif", 13)
                    .into_font()
                    .color(&c)
                    .pos(Pos::new(HPos::Left, VPos::Bottom)),
            )))
            .map_err(draw_err)?;
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight, 13)?;
    Ok(())
}

/// Draws two line charts side by side.
pub fn draw_lines_pair<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    a: &Lines,
    b: &Lines,
) -> Result<()> {
    let (l, r) = root.split_horizontally(W / 2);
    draw_lines(&l, a)?;
    draw_lines(&r, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn staircase_keeps_the_2d_front() {
        let s = staircase(&[(1.0, 5.0), (2.0, 3.0), (2.5, 4.0), (3.0, 1.0), (4.0, 1.0)]);
        assert_eq!(
            s,
            vec![(1.0, 5.0), (2.0, 5.0), (2.0, 3.0), (3.0, 3.0), (3.0, 1.0)]
        );
    }

    #[test]
    fn renders_svg_and_png() {
        let dir = tempfile::tempdir().unwrap();
        let s = Scatter {
            title: "t".into(),
            x_label: "DSP".into(),
            y_label: "ms".into(),
            feasible: vec![(100.0, 10.0), (200.0, 5.0)],
            infeasible: vec![(5000.0, 1.0)],
            front: vec![(200.0, 5.0)],
            markers: vec![Marker {
                x: 4480.0,
                y: 16.9,
                label: "paper".into(),
                color: RGBColor(200, 0, 0),
                filled: true,
            }],
            vlines: vec![VLine {
                x: 5520.0,
                label: "capacity".into(),
                dashed: false,
            }],
            ..Scatter::default()
        };
        render_both(
            dir.path(),
            "s",
            |a| draw_scatter(a, &s),
            |a| draw_scatter(a, &s),
        )
        .unwrap();
        let svg = std::fs::read_to_string(dir.path().join("s.svg")).unwrap();
        assert!(svg.contains("paper") && svg.contains("capacity"));
        let png = std::fs::read(dir.path().join("s.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
