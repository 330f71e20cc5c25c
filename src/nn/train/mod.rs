//! Training the network of a design point on labelled LiDAR scans: backpropagation through
//! the convolutions, ReLUs and a class-weighted softmax cross-entropy (empty cells carry no
//! loss), Adam with a cosine learning-rate schedule, dropout where the paper has it, the
//! paper's FOV-shift augmentation, mini-batches whose samples run in parallel, and
//! checkpoints that resume bit for bit.
//!
//! Determinism: every random choice (initialization, the order of the scans, the crop of
//! each sample, the dropout masks) comes from a stream keyed by (seed, epoch or step,
//! sample), gradients are reduced over fixed chunks in a fixed order and per-sample
//! gradients are summed in batch order, so a seed gives the same weights whatever the
//! number of threads, and resuming a checkpoint gives the same weights as not stopping.

pub mod adam;
pub mod backward;
pub mod checkpoint;
pub mod data;
pub mod eval;
pub mod loss;
pub mod run;
pub mod step;

use crate::error::{Error, Result};
use crate::lidar::labels::{Label, EMPTY_CELL};
use crate::lidar::normalize::Normalization;
use crate::lidar::rng::Rng;
use crate::nn::{Network, Provenance, Weights, ROAD_CLASS};
use adam::{AdamConfig, Moments};
use checkpoint::Checkpoint;
use data::{TrainScan, Window};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use step::{Dropout, Params};

/// How the loss weighs the classes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClassWeights {
    /// Inverse class frequency over the labelled training cells, normalized so the
    /// weights average to 1 over the cells: each class contributes the same total weight.
    Balanced,
    /// Inverse square root of the class frequency (halfway to balanced in log terms), the
    /// same normalization.
    Sqrt,
    /// Road cells weigh `w`, every other labelled cell 1.
    Road(f32),
}

impl ClassWeights {
    /// `balanced`, `sqrt` or a number (the road weight).
    pub fn parse(s: &str) -> std::result::Result<ClassWeights, String> {
        match s {
            "balanced" => Ok(ClassWeights::Balanced),
            "sqrt" => Ok(ClassWeights::Sqrt),
            _ => s
                .parse::<f32>()
                .ok()
                .filter(|w| w.is_finite() && *w > 0.0)
                .map(ClassWeights::Road)
                .ok_or_else(|| format!("`{s}`: expected balanced, sqrt or a positive number")),
        }
    }

    /// The weight of each class from the labelled cells of the training scans' centred
    /// windows (class 1 = road, class 0 = the rest; further classes never occur).
    pub fn weights(&self, scans: &[TrainScan], win: &Window, classes: usize) -> Vec<f32> {
        let mut w = vec![1.0f32; classes];
        let (mut road, mut other) = (0u64, 0u64);
        for s in scans {
            let (_, l) = s.crop(win, win.shift);
            for &c in l.iter() {
                if c == Label::Road as u8 {
                    road += 1;
                } else if c != EMPTY_CELL {
                    other += 1;
                }
            }
        }
        let n = (road + other).max(1) as f64;
        let (fr, fo) = ((road.max(1)) as f64 / n, (other.max(1)) as f64 / n);
        let (wr, wo) = match self {
            ClassWeights::Road(r) => (*r as f64, 1.0),
            ClassWeights::Balanced => (1.0 / fr, 1.0 / fo),
            ClassWeights::Sqrt => (1.0 / fr.sqrt(), 1.0 / fo.sqrt()),
        };
        // Mean weight over the cells = 1.
        let mean = fr * wr + fo * wo;
        if classes > ROAD_CLASS {
            w[ROAD_CLASS] = (wr / mean) as f32;
            w[0] = (wo / mean) as f32;
        }
        w
    }
}

/// The options of a training run (stored in its checkpoints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainOptions {
    /// The training scans as given (`synthetic:N:SEED` or a folder).
    pub scans: String,
    pub epochs: usize,
    /// Samples per mini-batch (run in parallel).
    pub batch: usize,
    /// Peak learning rate, its final fraction (cosine decay) and linear warm-up steps.
    pub lr: f64,
    pub lr_floor: f64,
    pub warmup_steps: u64,
    pub adam: AdamConfig,
    /// Drop probability of the paper's dropout layers (0 = none).
    pub dropout: f32,
    /// FOV shift: largest move of the window's centre, in columns each way.
    pub shift_cols: usize,
    pub class_weights: ClassWeights,
    /// Seed of the initialization, the scan order, the crops and the dropout masks.
    pub seed: u64,
}

impl TrainOptions {
    /// Checks the numbers.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Invalid(m));
        if self.epochs == 0 || self.epochs > 100_000 {
            return bad(format!("--epochs {}: must be 1…100000", self.epochs));
        }
        if self.batch == 0 || self.batch > 1024 {
            return bad(format!("--batch {}: must be 1…1024", self.batch));
        }
        if !(self.lr > 0.0 && self.lr < 1.0) {
            return bad(format!("--lr {}: must be in (0, 1)", self.lr));
        }
        if !(0.0..=1.0).contains(&self.lr_floor) {
            return bad(format!("--lr-floor {}: must be in [0, 1]", self.lr_floor));
        }
        if !(0.0..0.95).contains(&self.dropout) {
            return bad(format!("--dropout {}: must be in [0, 0.95)", self.dropout));
        }
        if !(self.adam.weight_decay >= 0.0 && self.adam.weight_decay < 1.0) {
            return bad(format!(
                "--weight-decay {}: must be in [0, 1)",
                self.adam.weight_decay
            ));
        }
        Ok(())
    }
}

/// One line of the training curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    pub epoch: usize,
    pub steps: u64,
    /// Learning rate at the epoch's last step.
    pub lr: f64,
    /// Mean training loss over the epoch's samples (weighted cross-entropy, nats).
    pub loss: f64,
    /// Held-out BEV MaxF / AP and cell-level MaxF / AP (fractions), when evaluated.
    pub val_max_f: Option<f64>,
    pub val_ap: Option<f64>,
    pub val_cell_max_f: Option<f64>,
    pub val_cell_ap: Option<f64>,
    /// Wall time of the epoch's training steps and of its evaluation (s).
    pub train_s: f64,
    pub eval_s: f64,
}

/// A training run in progress.
pub struct Trainer {
    pub net: Network,
    pub opts: TrainOptions,
    pub win: Window,
    pub norm: Normalization,
    pub class_w: Vec<f32>,
    pub dropout: Dropout,
    pub params: Params,
    pub moments: Vec<(Moments, Moments)>,
    /// Optimizer steps taken and epochs completed.
    pub step: u64,
    pub epochs_done: usize,
    pub log: Vec<EpochLog>,
}

/// Stream keys of the random choices (distinct constants so streams never coincide).
const KEY_ORDER: u64 = 0x0DE2_0001;
const KEY_CROP: u64 = 0x0C20_0002;

impl Trainer {
    /// A fresh run: He-initialized weights from `opts.seed`, the normalization and class
    /// weights fitted on the training scans.
    pub fn new(net: Network, opts: TrainOptions, scans: &[TrainScan]) -> Result<Trainer> {
        opts.validate()?;
        if net.classes <= ROAD_CLASS {
            return Err(Error::Invalid(format!(
                "the design's network has {} output class(es); road segmentation needs 2",
                net.classes
            )));
        }
        let win = Window {
            rows: net.rows,
            cols: net.cols,
            shift: opts.shift_cols,
        };
        if scans.is_empty() {
            return Err(Error::Invalid("no training scans".into()));
        }
        let norm = data::fit_normalization(scans, &win)?;
        let class_w = opts.class_weights.weights(scans, &win, net.classes);
        let params = Params::from_weights(&Weights::he(&net, opts.seed));
        let moments = checkpoint::zero_moments(&params);
        Ok(Trainer {
            dropout: Dropout::paper(net.layers.len(), opts.dropout),
            net,
            win,
            norm,
            class_w,
            params,
            moments,
            step: 0,
            epochs_done: 0,
            log: Vec::new(),
            opts,
        })
    }

    /// Continues a run from a checkpoint (its options, with `epochs` as the new total).
    pub fn resume(net: Network, ck: Checkpoint, epochs: usize) -> Result<Trainer> {
        let mut opts = ck.options.clone();
        opts.epochs = epochs;
        opts.validate()?;
        let norm = ck
            .weights
            .normalization
            .clone()
            .ok_or_else(|| Error::Invalid("checkpoint without normalization".into()))?;
        Ok(Trainer {
            dropout: Dropout::paper(net.layers.len(), opts.dropout),
            win: Window {
                rows: net.rows,
                cols: net.cols,
                shift: opts.shift_cols,
            },
            net,
            norm,
            class_w: ck.class_weights,
            params: Params::from_weights(&ck.weights),
            moments: ck.moments,
            step: ck.step,
            epochs_done: ck.epochs_done,
            log: ck.log,
            opts,
        })
    }

    /// Optimizer steps per epoch over `n` scans.
    pub fn steps_per_epoch(&self, n: usize) -> u64 {
        n.div_ceil(self.opts.batch) as u64
    }

    /// The weights as they stand, with their normalization.
    pub fn weights(&self, provenance: Provenance) -> Weights {
        let mut w = Weights::he(&self.net, 0);
        self.params.store(&mut w);
        w.normalization = Some(self.norm.clone());
        w.provenance = provenance;
        w
    }

    /// The state to save.
    pub fn checkpoint(&self, provenance: Provenance) -> Checkpoint {
        Checkpoint {
            weights: self.weights(provenance),
            moments: self.moments.clone(),
            epochs_done: self.epochs_done,
            step: self.step,
            options: self.opts.clone(),
            class_weights: self.class_w.clone(),
            log: self.log.clone(),
        }
    }

    /// The order of the scans in epoch `e` (Fisher–Yates on the epoch's stream).
    fn order(&self, n: usize, e: usize) -> Vec<usize> {
        let mut rng = Rng::stream(self.opts.seed, KEY_ORDER, e as u64);
        let mut v: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = rng.int(0, i as i64) as usize;
            v.swap(i, j);
        }
        v
    }

    /// Trains one epoch over `scans`; `on_step(step_in_epoch, mean loss so far)` after every
    /// optimizer step. Returns (mean loss, lr of the last step).
    pub fn epoch(&mut self, scans: &[TrainScan], on_step: &mut dyn FnMut(u64, f64)) -> (f64, f64) {
        let e = self.epochs_done;
        let order = self.order(scans.len(), e);
        let total = self.steps_per_epoch(scans.len()) * self.opts.epochs as u64;
        let (mut sum_loss, mut n_loss) = (0.0f64, 0usize);
        let mut lr = self.opts.lr;
        for (bi, batch) in order.chunks(self.opts.batch).enumerate() {
            lr = adam::schedule_lr(
                self.opts.lr,
                self.opts.lr_floor,
                self.step,
                total,
                self.opts.warmup_steps,
            );
            let step = self.step;
            let (net, params, norm, win) = (&self.net, &self.params, &self.norm, &self.win);
            let (cw, drop, seed) = (&self.class_w, &self.dropout, self.opts.seed);
            let grads: Vec<step::SampleGrad> = batch
                .par_iter()
                .with_max_len(1)
                .map(|&idx| {
                    let mut r = Rng::stream(seed ^ KEY_CROP, step, idx as u64);
                    let offset = r.int(0, 2 * win.shift as i64) as usize;
                    let (proj, labels) = scans[idx].crop(win, offset);
                    let x = data::input(norm, &proj);
                    let t = data::target(&labels);
                    step::sample_grad(net, params, &x, &t, cw, drop, (seed, step, idx as u64))
                })
                .collect();
            let mut g = params.zeros_like();
            for sg in &grads {
                g.add(&sg.grad);
                sum_loss += sg.loss;
                n_loss += 1;
            }
            g.scale(1.0 / grads.len() as f32);
            self.step += 1;
            for ((p, gl), (mw, mb)) in self
                .params
                .layers
                .iter_mut()
                .zip(&g.layers)
                .zip(self.moments.iter_mut())
            {
                adam::step(&self.opts.adam, lr, self.step, &mut p.0, &gl.0, mw, true);
                adam::step(&self.opts.adam, lr, self.step, &mut p.1, &gl.1, mb, false);
            }
            on_step(bi as u64 + 1, sum_loss / n_loss.max(1) as f64);
        }
        self.epochs_done += 1;
        (sum_loss / n_loss.max(1) as f64, lr)
    }
}
