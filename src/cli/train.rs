//! `roadseg-dse train FILE --out W.npz`: trains the float network of a design point on
//! labelled scans (synthetic, or a folder of KITTI scans with `.label` files), with a
//! checkpoint every epoch and `--resume`.

use crate::datapath::validate::ScanSource;
use crate::error::{Error, Result};
use crate::nn::train::adam::AdamConfig;
use crate::nn::train::eval::EvalReport;
use crate::nn::train::run::{self, Observer, RunConfig};
use crate::nn::train::{ClassWeights, EpochLog, TrainOptions, Trainer};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Seed of the first synthetic training scan when `--scans synthetic:N` gives none: far
/// from the seeds `validate` uses by default (0…, calibration 1000…) and from `--val`'s.
pub const TRAIN_SCAN_SEED: u64 = 100_000;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A design point (TOML): its network is trained (rows, cols, layers, kernel, filters).
    file: PathBuf,
    /// Training scans: synthetic:N[:SEED] (generated with per-point labels; default seed
    /// 100000) or a folder of KITTI .bin scans, each with its NAME.label.
    #[arg(long)]
    scans: Option<String>,
    /// Total epochs (with --resume: train until this many are done).
    #[arg(long, default_value_t = 30)]
    epochs: usize,
    /// Seed of the initialization, scan order, crops and dropout masks.
    #[arg(long)]
    seed: Option<u64>,
    /// Continue from a checkpoint (its options are kept; only --epochs may change).
    #[arg(long)]
    resume: Option<PathBuf>,
    /// The trained weights (.npz, with the input normalization).
    #[arg(long)]
    out: PathBuf,
    /// Samples per mini-batch, computed in parallel.
    #[arg(long)]
    batch: Option<usize>,
    /// Peak learning rate of Adam (cosine decay to --lr-floor × it).
    #[arg(long)]
    lr: Option<f64>,
    /// Final learning rate as a fraction of --lr.
    #[arg(long)]
    lr_floor: Option<f64>,
    /// Linear warm-up steps.
    #[arg(long)]
    warmup: Option<u64>,
    /// L2 weight decay on the weights (not the biases).
    #[arg(long)]
    weight_decay: Option<f64>,
    /// Drop probability of the dropout layers after the paper's blocks 6 and 10 (scaled to
    /// other depths: after blocks round(0.6·(L−1)) and L−1).
    #[arg(long)]
    dropout: Option<f32>,
    /// FOV shift: the window's centre moves by up to this many degrees each way.
    #[arg(long)]
    shift_deg: Option<f64>,
    /// Class weights of the loss: balanced, sqrt (inverse square-root frequency) or a road
    /// weight (other cells 1).
    #[arg(long)]
    class_weights: Option<String>,
    /// Held-out scans evaluated after every epoch (BEV MaxF/AP, cell MaxF/AP), or "none".
    #[arg(long, default_value = "synthetic:8:90000")]
    val: String,
    /// Checkpoint written every epoch (default: OUT with .ckpt.npz).
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Training curve, CSV (default: OUT with .log.csv).
    #[arg(long)]
    log: Option<PathBuf>,
}

/// Defaults of a fresh run.
fn defaults() -> TrainOptions {
    TrainOptions {
        scans: format!("synthetic:200:{TRAIN_SCAN_SEED}"),
        epochs: 30,
        batch: 4,
        lr: 1e-3,
        lr_floor: 0.02,
        warmup_steps: 50,
        adam: AdamConfig::default(),
        dropout: 0.1,
        shift_cols: 25,
        class_weights: ClassWeights::Sqrt,
        seed: 1,
    }
}

fn pct(v: f64) -> String {
    format!("{:.2} %", 100.0 * v)
}

/// Progress bar (only on a terminal) and one line per epoch on stdout.
struct Console {
    bar: Option<indicatif::ProgressBar>,
    epochs: usize,
}

impl Observer for Console {
    fn ready(
        &mut self,
        t: &Trainer,
        train: usize,
        val: usize,
        resumed: usize,
        ceiling: Option<&crate::lidar::metrics::RoadMetrics>,
    ) {
        let o = &t.opts;
        println!(
            "network: {} layers, {}×{} kernels, {} × {} cells, {:.2} GMAC per scan",
            t.net.layers.len(),
            t.net.kernel,
            t.net.kernel,
            t.net.rows,
            t.net.cols,
            t.net.macs() as f64 / 1e9
        );
        println!(
            "data: {train} training scan(s) ({}), {val} held-out scan(s); FOV shift ±{} columns ({:.1}°)",
            o.scans,
            o.shift_cols,
            o.shift_cols as f64 * 0.4
        );
        println!(
            "options: batch {}, Adam lr {:.1e} (cosine to ×{}, {} warm-up steps), weight decay {}, dropout {} after block(s) {:?}, class weights {:?} → {:?}, seed {}",
            o.batch, o.lr, o.lr_floor, o.warmup_steps, o.adam.weight_decay, o.dropout, t.dropout.after, o.class_weights, t.class_w, o.seed
        );
        if let Some(c) = ceiling {
            println!(
                "held-out ceiling (true cell labels through the post-processing): BEV MaxF {} AP {}",
                pct(c.max_f),
                pct(c.ap)
            );
        }
        if resumed > 0 {
            println!("resuming after epoch {resumed} (step {})", t.step);
        }
    }

    fn epoch_start(&mut self, epoch: usize, epochs: usize, steps: u64) {
        self.epochs = epochs;
        if std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(steps);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "epoch {prefix} {bar:30} {pos}/{len} steps  loss {msg}  eta {eta}",
                )
                .expect("valid template"),
            );
            b.set_prefix(format!("{epoch}/{epochs}"));
            self.bar = Some(b);
        }
    }

    fn step(&mut self, done: u64, mean_loss: f64) {
        if let Some(b) = &self.bar {
            b.set_position(done);
            b.set_message(format!("{mean_loss:.4}"));
        }
    }

    fn epoch_end(&mut self, l: &EpochLog, ev: Option<&EvalReport>) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        let val = match ev {
            Some(r) => {
                let bev = r
                    .bev
                    .as_ref()
                    .map_or("no BEV ground truth".to_string(), |m| {
                        format!("BEV MaxF {} AP {}", pct(m.max_f), pct(m.ap))
                    });
                let cells = r.cells.as_ref().map_or(String::new(), |m| {
                    format!(", cells MaxF {} AP {}", pct(m.max_f), pct(m.ap))
                });
                format!("; held-out {bev}{cells}")
            }
            None => String::new(),
        };
        println!(
            "epoch {}/{}: loss {:.4}, lr {:.2e}{val} ({:.0} s train, {:.0} s eval)",
            l.epoch, self.epochs, l.loss, l.lr, l.train_s, l.eval_s
        );
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    let (dp, _) = super::load_point(&a.file, None, None)?;
    let plan = crate::arch::Plan::new(&dp);
    let net = crate::nn::Network::from_plan(&plan);
    if net.input_channels != crate::lidar::projection::CHANNELS {
        return Err(Error::Invalid(format!(
            "the design's network takes {} input channels; LiDAR projections have {}",
            net.input_channels,
            crate::lidar::projection::CHANNELS
        )));
    }
    let mut o = defaults();
    if a.resume.is_some() {
        let given = [
            ("--scans", a.scans.is_some()),
            ("--seed", a.seed.is_some()),
            ("--batch", a.batch.is_some()),
            ("--lr", a.lr.is_some()),
            ("--lr-floor", a.lr_floor.is_some()),
            ("--warmup", a.warmup.is_some()),
            ("--weight-decay", a.weight_decay.is_some()),
            ("--dropout", a.dropout.is_some()),
            ("--shift-deg", a.shift_deg.is_some()),
            ("--class-weights", a.class_weights.is_some()),
        ];
        if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
            return Err(Error::Invalid(format!(
                "{flag}: not allowed with --resume (a resumed run keeps its checkpoint's options; only --epochs may change)"
            )));
        }
    }
    if let Some(s) = &a.scans {
        // Normalize synthetic:N to synthetic:N:SEED so the checkpoint names the exact scans.
        o.scans = match ScanSource::parse(s, TRAIN_SCAN_SEED)
            .map_err(|m| Error::Invalid(format!("--scans {m}")))?
        {
            ScanSource::Synthetic { count, seed } => format!("synthetic:{count}:{seed}"),
            ScanSource::Dir(d) => d.display().to_string(),
        };
    }
    o.epochs = a.epochs;
    o.seed = a.seed.unwrap_or(o.seed);
    o.batch = a.batch.unwrap_or(o.batch);
    o.lr = a.lr.unwrap_or(o.lr);
    o.lr_floor = a.lr_floor.unwrap_or(o.lr_floor);
    o.warmup_steps = a.warmup.unwrap_or(o.warmup_steps);
    o.adam.weight_decay = a.weight_decay.unwrap_or(o.adam.weight_decay);
    o.dropout = a.dropout.unwrap_or(o.dropout);
    if let Some(d) = a.shift_deg {
        if !(0.0..=90.0).contains(&d) {
            return Err(Error::Invalid(format!(
                "--shift-deg {d}: must be 0…90 degrees"
            )));
        }
        o.shift_cols = (d / 0.4).round() as usize;
    }
    if let Some(c) = &a.class_weights {
        o.class_weights =
            ClassWeights::parse(c).map_err(|m| Error::Invalid(format!("--class-weights {m}")))?;
    }
    let val = if a.val == "none" {
        None
    } else {
        Some(ScanSource::parse(&a.val, 90_000).map_err(|m| Error::Invalid(format!("--val {m}")))?)
    };
    let cfg = RunConfig {
        net,
        options: o,
        resume: a.resume.clone(),
        epochs: a.epochs,
        val,
        checkpoint: a
            .checkpoint
            .clone()
            .unwrap_or_else(|| run::beside(&a.out, "ckpt.npz")),
        log: a
            .log
            .clone()
            .unwrap_or_else(|| run::beside(&a.out, "log.csv")),
        out: a.out.clone(),
    };
    let mut console = Console {
        bar: None,
        epochs: a.epochs,
    };
    let s = run::run(&cfg, &mut console)?;
    println!(
        "wrote {} ({} epochs, {} steps); checkpoint {}, training curve {}",
        a.out.display(),
        s.log.len(),
        s.log.last().map_or(0, |l| l.steps),
        cfg.checkpoint.display(),
        cfg.log.display()
    );
    if let Some(m) = s.final_eval.as_ref().and_then(|r| r.bev.as_ref()) {
        println!(
            "held-out BEV: MaxF {}, AP {} (float weights)",
            pct(m.max_f),
            pct(m.ap)
        );
    }
    Ok(ExitCode::SUCCESS)
}
