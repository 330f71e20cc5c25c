//! `roadseg-dse scans …`: synthetic KITTI-format scans, and looking at scans.
//! `generate` writes scans with labels and BEV ground truth; `inspect` prints rings,
//! coverage and ranges; `project` writes PNG pictures of the projection; `evaluate` runs
//! the paper's post-processing on the true cell labels of generated scans and scores the
//! BEV result with the KITTI metrics (the best the post-processing can do).

use super::Format;
use crate::error::{Error, Result};
use crate::lidar::{
    self, bev, hdl64, images, kitti, labels, metrics, postprocess, projection, stats,
};
use crate::report::table::Table;
use crate::util::fsio::StagedDir;
use clap::{Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Synthetic HDL-64E S2 scans of procedural road scenes: NNNNNN.bin (KITTI format),
    /// NNNNNN.label (one byte per point), NNNNNN_gt.png (KITTI BEV road ground truth),
    /// NNNNNN.scene.json.
    Generate {
        /// Number of scans.
        #[arg(long, default_value_t = 1)]
        count: u32,
        /// Seed of the first scan (scan k uses seed + k).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output folder (created; an existing non-empty one needs --force).
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing output folder.
        #[arg(long)]
        force: bool,
    },
    /// Points, rings found, coverage of the projection window, ranges of one or more scans.
    Inspect {
        /// KITTI .bin scans.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        #[command(flatten)]
        window: Window,
        /// table or json.
        #[arg(long, value_enum, default_value = "table")]
        format: Format,
    },
    /// PNG pictures of a scan's projection: range, heights, intensity, mask, labels (when a
    /// .label file is beside the scan or given), points from above; with --calib, the
    /// points in the camera image.
    Project {
        /// A KITTI .bin scan.
        file: PathBuf,
        /// Output folder (created; an existing non-empty one needs --force).
        #[arg(long)]
        out: PathBuf,
        /// Per-point labels (default: FILE with extension .label, when it exists).
        #[arg(long)]
        labels: Option<PathBuf>,
        /// KITTI calibration file (P2, R0_rect, Tr_velo_to_cam) for camera-view pictures.
        #[arg(long)]
        calib: Option<PathBuf>,
        #[command(flatten)]
        window: Window,
        /// Pixels per cell, horizontally and vertically.
        #[arg(long, default_value_t = 3)]
        scale: usize,
        #[arg(long)]
        force: bool,
    },
    /// The paper's post-processing on the true cell labels of generated scans (a folder
    /// from `generate`), scored against the BEV ground truth with the KITTI metrics.
    Evaluate {
        /// A folder written by `scans generate`.
        dir: PathBuf,
        #[command(flatten)]
        window: Window,
        /// table or json.
        #[arg(long, value_enum, default_value = "table")]
        format: Format,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum RingArg {
    ScanOrder,
    Elevation,
}

/// The projection window (defaults: the paper's).
#[derive(Debug, clap::Args)]
struct Window {
    /// Columns of the window.
    #[arg(long, default_value_t = 256)]
    cols: usize,
    /// Column width (degrees).
    #[arg(long, default_value_t = 0.4)]
    resolution_deg: f64,
    /// Window centre azimuth (degrees, 0 = forward, positive = left).
    #[arg(long, default_value_t = 0.0)]
    centre_deg: f64,
    /// How rows are assigned: from the file order or from the elevation angle.
    #[arg(long, value_enum, default_value = "scan-order")]
    ring_mode: RingArg,
}

impl Window {
    fn config(&self) -> Result<projection::ProjectionConfig> {
        let c = projection::ProjectionConfig {
            cols: self.cols,
            resolution_deg: self.resolution_deg,
            centre_deg: self.centre_deg,
            ring_mode: match self.ring_mode {
                RingArg::ScanOrder => projection::RingMode::ScanOrder,
                RingArg::Elevation => projection::RingMode::Elevation,
            },
            ..Default::default()
        };
        c.validate()?;
        Ok(c)
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    match a.cmd {
        Cmd::Generate {
            count,
            seed,
            out,
            force,
        } => generate(count, seed, &out, force),
        Cmd::Inspect {
            files,
            window,
            format,
        } => inspect(&files, &window.config()?, format),
        Cmd::Project {
            file,
            out,
            labels,
            calib,
            window,
            scale,
            force,
        } => project(
            &file,
            &out,
            labels,
            calib.as_deref(),
            &window.config()?,
            scale,
            force,
        ),
        Cmd::Evaluate {
            dir,
            window,
            format,
        } => evaluate(&dir, &window.config()?, format),
    }
}

fn staged(out: &Path, force: bool) -> Result<StagedDir> {
    if out.is_file() {
        return Err(Error::Invalid(format!(
            "--out {}: is a file, not a folder",
            out.display()
        )));
    }
    if !force && out.is_dir() {
        let nonempty = std::fs::read_dir(out)
            .map_err(|e| Error::io(out, e))?
            .next()
            .is_some();
        if nonempty {
            return Err(Error::Invalid(format!(
                "--out {}: folder exists and is not empty (add --force to replace it)",
                out.display()
            )));
        }
    }
    StagedDir::new(out)
}

fn pct(v: f64) -> String {
    format!("{:.1} %", 100.0 * v)
}

fn generate(count: u32, seed: u64, out: &Path, force: bool) -> Result<ExitCode> {
    if count == 0 || count > 100_000 {
        return Err(Error::Invalid(format!("--count {count}: must be 1…100000")));
    }
    let dir = staged(out, force)?;
    let params = lidar::SceneParams::default();
    let sensor = hdl64::Sensor::default();
    let cfg = projection::ProjectionConfig::default();
    let mut t = Table::new([
        "scan",
        "points",
        "rings",
        "coverage 64×256",
        "road points",
        "road in BEV (valid)",
        "objects",
    ]);
    for k in 0..count {
        let s = seed.wrapping_add(k as u64);
        let scene = lidar::generate_scene(s, &params);
        let scan = lidar::scan(&scene, &sensor, s);
        let gt = scene.bev_ground_truth();
        let stem = format!("{k:06}");
        kitti::write_bin(&dir.path(&format!("{stem}.bin")), &scan.points)?;
        labels::write_labels(&dir.path(&format!("{stem}.label")), &scan.labels)?;
        gt.write_png(&dir.path(&format!("{stem}_gt.png")))?;
        let json =
            serde_json::to_string_pretty(&scene).map_err(|e| Error::Invalid(e.to_string()))?;
        crate::util::fsio::write_atomic(&dir.path(&format!("{stem}.scene.json")), json.as_bytes())?;
        let proj = projection::project(&scan.points, &cfg);
        let h = labels::histogram(&scan.labels);
        t.row([
            format!("{stem}.bin (seed {s})"),
            scan.points.len().to_string(),
            proj.rings_found.to_string(),
            pct(proj.coverage()),
            pct(h[0] as f64 / scan.points.len().max(1) as f64),
            pct(gt.road_fraction()),
            scene.objects.len().to_string(),
        ]);
    }
    let dest = dir.commit()?;
    print!("{}", t.render());
    println!("\n{count} scan(s) written to {}", dest.display());
    Ok(ExitCode::SUCCESS)
}

fn inspect(
    files: &[PathBuf],
    cfg: &projection::ProjectionConfig,
    format: Format,
) -> Result<ExitCode> {
    let mut all = Vec::new();
    for f in files {
        let pts = kitti::read_bin(f)?;
        all.push((f.display().to_string(), stats::scan_stats(&pts, cfg)));
    }
    match format {
        Format::Json => {
            let v: Vec<serde_json::Value> = all
                .iter()
                .map(|(f, s)| {
                    let mut m = serde_json::to_value(s).unwrap_or_default();
                    if let Some(o) = m.as_object_mut() {
                        o.insert("file".into(), f.clone().into());
                        o.insert("window".into(), serde_json::json!({"rows": cfg.rows, "cols": cfg.cols, "resolution_deg": cfg.resolution_deg, "centre_deg": cfg.centre_deg}));
                    }
                    m
                })
                .collect();
            println!(
                "{}",
                serde_json::to_string_pretty(&v).map_err(|e| Error::Invalid(e.to_string()))?
            );
        }
        _ => {
            for (f, s) in &all {
                println!("{f}");
                println!("  points               {}", s.points);
                println!(
                    "  rings (scan order)   {} (azimuth wraps in the file order)",
                    s.rings_scan_order
                );
                println!(
                    "  rings (elevation)    {} of {} HDL-64E S2 lasers hit",
                    s.rings_elevation,
                    cfg.elevations_deg.len()
                );
                println!(
                    "  coverage {}×{} at {}° centred {}°: {} (rings by scan order), {} (by elevation); {} points in the window",
                    cfg.rows,
                    cfg.cols,
                    cfg.resolution_deg,
                    cfg.centre_deg,
                    pct(s.coverage_scan_order),
                    pct(s.coverage_elevation),
                    s.points_in_window
                );
                println!(
                    "  points per ring      min {:.0}, median {:.0}, max {:.0}",
                    s.points_per_ring.min, s.points_per_ring.median, s.points_per_ring.max
                );
                println!(
                    "  range                min {:.2} m, median {:.2} m, max {:.2} m",
                    s.range_m.min, s.range_m.median, s.range_m.max
                );
                let rf = s.range_fractions;
                println!(
                    "  range share          <10 m {}, 10–20 m {}, 20–40 m {}, ≥40 m {}",
                    pct(rf[0]),
                    pct(rf[1]),
                    pct(rf[2]),
                    pct(rf[3])
                );
                println!(
                    "  elevation            min {:.2}°, median {:.2}°, max {:.2}°",
                    s.elevation_deg.min, s.elevation_deg.median, s.elevation_deg.max
                );
                println!(
                    "  z                    min {:.2} m, median {:.2} m, max {:.2} m",
                    s.z_m.min, s.z_m.median, s.z_m.max
                );
                println!("  intensity            min {:.2}, median {:.2}, max {:.2}, mean {:.3} (reflectance, 0…1)", s.intensity.min, s.intensity.median, s.intensity.max, s.intensity_mean);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The `.label` file beside a scan, or the one given.
fn labels_for(file: &Path, given: Option<PathBuf>, n: usize) -> Result<Option<Vec<labels::Label>>> {
    match given {
        Some(p) => Ok(Some(labels::read_labels(&p, n)?)),
        None => {
            let p = file.with_extension("label");
            if p.is_file() {
                Ok(Some(labels::read_labels(&p, n)?))
            } else {
                Ok(None)
            }
        }
    }
}

/// The `_gt.png` written by `generate` beside a scan.
fn gt_for(file: &Path) -> Option<PathBuf> {
    let stem = file.file_stem()?.to_string_lossy().into_owned();
    let p = file.with_file_name(format!("{stem}_gt.png"));
    p.is_file().then_some(p)
}

fn project(
    file: &Path,
    out: &Path,
    labels_path: Option<PathBuf>,
    calib: Option<&Path>,
    cfg: &projection::ProjectionConfig,
    scale: usize,
    force: bool,
) -> Result<ExitCode> {
    if scale == 0 || scale > 16 {
        return Err(Error::Invalid(format!(
            "--scale {scale}: must be 1…16 pixels per cell"
        )));
    }
    let pts = kitti::read_bin(file)?;
    let labs = labels_for(file, labels_path, pts.len())?;
    let calib = calib.map(kitti::Calib::load).transpose()?;
    let gt = gt_for(file)
        .map(|p| bev::BevMask::read_png(&p))
        .transpose()?;
    let proj = projection::project(&pts, cfg);
    let dir = staged(out, force)?;
    let (sx, sy) = (scale, scale);
    let mut written = Vec::new();
    let mut put = |name: &str| {
        written.push(name.to_string());
        dir.path(name)
    };
    images::channel_png(&put("range.png"), &proj, 5, 0.0, 50.0, sx, sy)?;
    images::channel_png(&put("height_low.png"), &proj, 2, -2.5, 1.0, sx, sy)?;
    images::channel_png(&put("height_high.png"), &proj, 9, -2.5, 1.0, sx, sy)?;
    images::channel_png(&put("intensity.png"), &proj, 6, 0.0, 0.6, sx, sy)?;
    images::scores_png(
        &put("mask.png"),
        &proj.mask.mapv(|m| if m { 1.0 } else { 0.0 }),
        sx,
        sy,
    )?;
    images::bev_points_png(&put("bev_points.png"), &pts, labs.as_deref(), gt.as_ref())?;
    let mut oracle = None;
    if let Some(l) = &labs {
        images::cell_labels_png(&put("labels.png"), &labels::cell_labels(&proj, l), sx, sy)?;
        let road = labels::road_target(&proj, l);
        let m = postprocess::road_polygon_bev(&proj, &road)?;
        if let Some(g) = &gt {
            images::bev_compare_png(&put("bev_oracle_vs_gt.png"), &m.road, g)?;
            oracle = Some(metrics::evaluate(&[metrics::Sample::new(
                m.to_probability(),
                g.clone(),
            )])?);
        } else {
            images::mask_png(&put("bev_oracle.png"), &m.road)?;
        }
        if let Some(c) = &calib {
            let cam =
                postprocess::road_polygon_camera(&proj, &road, 0.5, c, kitti::KITTI_IMAGE_SIZE)?;
            images::mask_png(&put("camera_road_oracle.png"), &cam)?;
        }
    }
    if let Some(c) = &calib {
        images::camera_points_png(&put("camera_points.png"), &pts, c, kitti::KITTI_IMAGE_SIZE)?;
    }
    let dest = dir.commit()?;
    println!(
        "{}: {} points, {} rings, coverage {} of the {}×{} window",
        file.display(),
        pts.len(),
        proj.rings_found,
        pct(proj.coverage()),
        cfg.rows,
        cfg.cols
    );
    if let Some(m) = oracle {
        println!("post-processing of the true cell labels vs the BEV ground truth: MaxF {}, precision {}, recall {}", pct(m.max_f), pct(m.precision), pct(m.recall));
    }
    println!("wrote {} in {}", written.join(", "), dest.display());
    Ok(ExitCode::SUCCESS)
}

fn evaluate(dir: &Path, cfg: &projection::ProjectionConfig, format: Format) -> Result<ExitCode> {
    let mut bins: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bin"))
        .collect();
    bins.sort();
    let mut samples = Vec::new();
    for b in &bins {
        let pts = kitti::read_bin(b)?;
        let Some(l) = labels_for(b, None, pts.len())? else {
            continue;
        };
        let Some(g) = gt_for(b) else {
            continue;
        };
        let gt = bev::BevMask::read_png(&g)?;
        let proj = projection::project(&pts, cfg);
        let road = labels::road_target(&proj, &l);
        let m = postprocess::road_polygon_bev(&proj, &road)?;
        samples.push(metrics::Sample::new(m.to_probability(), gt));
    }
    if samples.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no scan with a .label file and a _gt.png beside it (write some with `scans generate`)",
            dir.display()
        )));
    }
    let m = metrics::evaluate(&samples)?;
    match format {
        Format::Json => {
            let v = serde_json::json!({"scans": samples.len(), "metrics": m});
            println!(
                "{}",
                serde_json::to_string_pretty(&v).map_err(|e| Error::Invalid(e.to_string()))?
            );
        }
        _ => {
            println!("{} scans: the paper's post-processing applied to the true cell labels (lowest point road), scored on the KITTI BEV grid", samples.len());
            println!(
                "  MaxF {}  AP {}  precision {}  recall {}  FPR {}  FNR {}",
                pct(m.max_f),
                pct(m.ap),
                pct(m.precision),
                pct(m.recall),
                pct(m.fpr),
                pct(m.fnr)
            );
            println!("  (pixels: TP {}, FP {}, FN {}, TN {}; a hard mask, so AP mixes the mask with the all-road threshold t = 0)", m.tp, m.fp, m.fn_, m.tn);
        }
    }
    Ok(ExitCode::SUCCESS)
}
