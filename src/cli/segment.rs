//! `roadseg-dse segment SCAN.bin --out DIR`: the road found by the bit-accurate datapath,
//! as a BEV picture and over the range image.

use crate::config::DesignPoint;
use crate::datapath::validate as v;
use crate::error::{Error, Result};
use crate::lidar::{bev, images, projection};
use crate::util::fsio::StagedDir;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A KITTI Velodyne scan (.bin).
    scan: PathBuf,
    /// The design point (TOML); default: the paper's (configs/paper_xcku115.toml, built in).
    #[arg(long)]
    design: Option<PathBuf>,
    #[command(flatten)]
    model: super::model_args::ModelArgs,
    /// Output folder (created; an existing non-empty one needs --force).
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing output folder.
    #[arg(long)]
    force: bool,
    /// Pixels per cell in the range-image pictures.
    #[arg(long, default_value_t = 3)]
    scale: usize,
}

fn staged(out: &Path, force: bool) -> Result<StagedDir> {
    if out.is_file() {
        return Err(Error::Invalid(format!(
            "--out {}: is a file, not a folder",
            out.display()
        )));
    }
    if !force
        && out.is_dir()
        && std::fs::read_dir(out)
            .map_err(|e| Error::io(out, e))?
            .next()
            .is_some()
    {
        return Err(Error::Invalid(format!(
            "--out {}: folder exists and is not empty (add --force to replace it)",
            out.display()
        )));
    }
    StagedDir::new(out)
}

pub fn run(a: Args) -> Result<ExitCode> {
    let dp = match &a.design {
        Some(p) => DesignPoint::load(p)?,
        None => DesignPoint::paper(),
    };
    let plan = crate::arch::Plan::new(&dp);
    let net = crate::nn::Network::from_plan(&plan);
    let mi = a.model.load(&plan, &net)?;
    let scan = v::read_scan(&a.scan)?;
    let w = &mi.weights;
    let model = v::Model::new(&plan, w, &mi.calib, mi.quant, mi.method)?;
    let seg = v::segment(&model, &scan)?;
    let scale = a.scale.clamp(1, 16);
    let dir = staged(&a.out, a.force)?;
    seg.bev.write_png(&dir.path("bev_road.png"))?;
    images::bev_points_png(
        &dir.path("bev_points.png"),
        &scan.points,
        None,
        Some(&seg.bev),
    )?;
    images::scores_png(&dir.path("road_scores.png"), &seg.scores, scale, scale)?;
    range_overlay_png(
        &dir.path("range_road.png"),
        &seg.projection,
        &seg.scores,
        scale,
    )?;
    let road_cells = seg.scores.iter().filter(|&&s| s >= 0.5).count();
    let summary = serde_json::json!({
        "scan": a.scan.display().to_string(),
        "design": dp.name,
        "weights": { "label": w.label(), "trained": w.is_trained() },
        "data_bits": plan.arith.data_bits,
        "road_cells": road_cells,
        "cells": seg.scores.len(),
        "bev_road_fraction": seg.bev.road_fraction(),
        "quantization": model.quant,
    });
    crate::util::fsio::write_atomic(
        &dir.path("segment.json"),
        serde_json::to_string_pretty(&summary)
            .map_err(|e| Error::Invalid(e.to_string()))?
            .as_bytes(),
    )?;
    let dest = dir.commit()?;
    println!(
        "{}: {} of {} cells road (fixed-point datapath, {}-bit); BEV road {:.1} % of the grid",
        a.scan.display(),
        road_cells,
        seg.scores.len(),
        plan.arith.data_bits,
        100.0 * seg.bev.road_fraction()
    );
    println!("weights: {}", w.label());
    if !w.is_trained() {
        println!("note: untrained weights, so this \"road\" is whatever a random network outputs; pass --weights for a real segmentation");
    }
    println!(
        "wrote bev_road.png, bev_points.png, road_scores.png, range_road.png, segment.json to {}",
        dest.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The range image (range of the lowest point, 0 to 80 m, grey) with road cells in magenta.
fn range_overlay_png(
    path: &Path,
    proj: &projection::Projection,
    scores: &ndarray::Array2<f32>,
    s: usize,
) -> Result<()> {
    let (rows, cols) = (proj.rows(), proj.cols());
    let (w, h) = (cols * s, rows * s);
    let mut px = vec![0u8; w * h * 3];
    for i in 0..rows {
        for j in 0..cols {
            let c = if !proj.mask[[i, j]] {
                [0, 0, 0]
            } else {
                let g = (255.0 * (1.0 - (proj.channels[[5, i, j]] / 80.0).clamp(0.0, 1.0))) as u8;
                if scores[[i, j]] >= 0.5 {
                    [230, g / 3, 230]
                } else {
                    [g, g, g]
                }
            };
            for dy in 0..s {
                for dx in 0..s {
                    let o = ((i * s + dy) * w + j * s + dx) * 3;
                    px[o..o + 3].copy_from_slice(&c);
                }
            }
        }
    }
    let _ = bev::ROWS;
    images::write_rgb_png(path, w as u32, h as u32, &px)
}
