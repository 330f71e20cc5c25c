//! `roadseg-dse validate FILE`: the float reference and the bit-accurate datapath of a
//! design point on LiDAR scans — class agreement, score errors, SQNR and saturation per
//! layer, and the KITTI BEV metrics of both where ground truth exists.

use super::Format;
use crate::datapath::validate::{self as v, ScanSource};
use crate::error::{Error, Result};
use crate::evaluate::evaluate;
use crate::report::{json, table::Table};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A design point (TOML), e.g. configs/paper_xcku115.toml.
    file: PathBuf,
    /// Scans to validate on: synthetic:N[:SEED] (generated, with BEV ground truth) or a
    /// folder of KITTI .bin scans (NAME_gt.png beside a scan is its ground truth).
    #[arg(long, default_value = "synthetic:4")]
    scans: String,
    #[command(flatten)]
    model: super::model_args::ModelArgs,
    /// Write the fixed-point formats used to this JSON file (to store with the design).
    #[arg(long)]
    save_quant: Option<PathBuf>,
    /// table or json.
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
}

fn pct(x: f64) -> String {
    format!("{:.3} %", 100.0 * x)
}

pub fn run(a: Args) -> Result<ExitCode> {
    if a.format == Format::Csv {
        return Err(Error::Invalid(
            "validate --format csv: not available (table or json)".into(),
        ));
    }
    let (dp, _) = super::load_point(&a.file, None, None)?;
    let ev = evaluate(&dp, None)?;
    let plan = &ev.plan;
    let net = crate::nn::Network::from_plan(plan);
    let mi = a.model.load(plan, &net)?;
    let w = &mi.weights;
    let src = ScanSource::parse(&a.scans, 0).map_err(|m| Error::Invalid(format!("--scans {m}")))?;
    let scans = v::load_scans(&src)?;
    let model = v::Model::new(plan, w, &mi.calib, mi.quant, mi.method)?;
    if let Some(p) = &a.save_quant {
        model.quant.save(p)?;
    }
    let r = crate::datapath::compare::validate(&model, &scans)?;
    let untrained = !w.is_trained();
    let note = untrained.then_some(
        "untrained weights: the network has never seen a road, so MaxF and AP mean nothing here; agreement, errors and SQNR still measure the datapath",
    );
    match a.format {
        Format::Json => {
            let pair = |f: fn(&crate::lidar::metrics::RoadMetrics) -> f64| {
                r.metrics
                    .as_ref()
                    .map(|m| json!({ "float": f(&m.float), "fixed": f(&m.fixed) }))
            };
            let out = json!({
                "name": dp.name,
                "weights": { "label": w.label(), "trained": !untrained },
                "note": note,
                "scans": { "source": src.describe(), "count": r.scans, "cells": r.cells, "with_ground_truth": r.metrics.as_ref().map_or(0, |m| m.scans) },
                "calibration": { "method": model.quant.method, "scans": model.quant.calibration_scans, "normalization": model.normalization_source },
                "data_bits": plan.arith.data_bits,
                "weight_bits": plan.arith.weight_bits,
                "accumulator_bits": plan.arith.accumulator_bits,
                "agreement": r.agreement,
                "max_abs_error": r.max_abs_error,
                "mean_abs_error": r.mean_abs_error,
                // The score layer's SQNR (null when fixed equals float), then every layer's.
                "sqnr_db": r.layers.last().and_then(|l| l.sqnr_db),
                "sqnr_db_per_layer": r.layers.iter().map(|l| l.sqnr_db).collect::<Vec<_>>(),
                "saturated": r.layers.iter().map(|l| l.saturated).collect::<Vec<_>>(),
                "input_saturated": r.input_saturated,
                "per_layer": r.layers,
                "max_f": pair(|m| m.max_f),
                "ap": pair(|m| m.ap),
                "metrics": r.metrics,
                "resources": json::resources(&ev.estimate.total),
                "timing": json::timing(&ev.timing),
            });
            println!(
                "{}",
                serde_json::to_string_pretty(&out).map_err(|e| Error::Invalid(e.to_string()))?
            );
        }
        Format::Table | Format::Csv => {
            // (csv was refused above)
            println!(
                "{}: {}-bit data, {}-bit weights, {}-bit accumulator, {:?} rounding, {:?} overflow",
                dp.name,
                plan.arith.data_bits,
                plan.arith.weight_bits,
                plan.arith.accumulator_bits,
                plan.arith.rounding,
                plan.arith.overflow
            );
            println!("weights: {}", w.label());
            println!(
                "scans: {} ({} cells); calibration: {} on {} scan(s); input normalization {}",
                src.describe(),
                r.cells,
                model.quant.method,
                model.quant.calibration_scans,
                model.normalization_source
            );
            println!();
            let mut t = Table::new([
                "layer",
                "frac in/w/out (bits)",
                "SQNR (dB)",
                "saturated",
                "of outputs",
                "engine",
            ]);
            for l in &r.layers {
                t.row([
                    l.layer.to_string(),
                    format!("{}/{}/{}", l.input_frac, l.weight_frac, l.output_frac),
                    l.sqnr_db.map_or("exact".into(), |s| format!("{s:.1}")),
                    l.saturated.to_string(),
                    l.outputs.to_string(),
                    l.method.clone(),
                ]);
            }
            print!("{}", t.render());
            println!();
            println!(
                "class agreement fixed vs float: {} of cells",
                pct(r.agreement)
            );
            println!(
                "road probability error: max {:.2e}, mean {:.2e} (probability, 0–1)",
                r.max_abs_error, r.mean_abs_error
            );
            println!("input values saturated: {}", r.input_saturated);
            match &r.metrics {
                Some(m) => println!(
                    "KITTI BEV ({} scan(s) with ground truth): MaxF float {} / fixed {}, AP float {} / fixed {}",
                    m.scans,
                    pct(m.float.max_f),
                    pct(m.fixed.max_f),
                    pct(m.float.ap),
                    pct(m.fixed.ap)
                ),
                None => println!("KITTI BEV metrics: no scan has ground truth"),
            }
            if let Some(n) = note {
                println!("note: {n}");
            }
            println!(
                "hardware: {:.2} ms per scan at {} MHz (cycle simulator, {} mode), {} DSP, {} BRAM tiles",
                ev.timing.latency_ms,
                ev.timing.clock_mhz,
                ev.timing.mode.name(),
                ev.estimate.total.dsp,
                ev.estimate.total.bram36
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
