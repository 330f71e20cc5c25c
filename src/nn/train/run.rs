//! A whole training run as `roadseg-dse train` drives it: load (or generate) the scans,
//! start or resume, then per epoch train, evaluate on held-out scans, write the checkpoint
//! and the training curve (both atomically), and finally the weights.

use super::checkpoint::Checkpoint;
use super::data::{self, EvalScan, TrainScan, Window};
use super::eval::{self, EvalReport};
use super::{EpochLog, TrainOptions, Trainer};
use crate::datapath::validate::ScanSource;
use crate::error::{Error, Result};
use crate::nn::{Network, Provenance, Weights};
use crate::util::fsio::write_atomic;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a run needs.
#[derive(Debug, Clone)]
pub struct RunConfig {
    pub net: Network,
    /// The options of a fresh run (ignored when resuming: the checkpoint's are used).
    pub options: TrainOptions,
    /// A checkpoint to continue from.
    pub resume: Option<PathBuf>,
    /// Total epochs (a resumed run trains until this many are done).
    pub epochs: usize,
    /// Held-out scans evaluated after every epoch (None: no evaluation).
    pub val: Option<ScanSource>,
    pub out: PathBuf,
    pub checkpoint: PathBuf,
    pub log: PathBuf,
}

/// Hooks for a front end (progress bar, printing).
pub trait Observer {
    /// The data is ready; `resumed` is the number of epochs already done.
    /// `ceiling`: the held-out scans' true labels through the post-processing.
    fn ready(
        &mut self,
        trainer: &Trainer,
        train: usize,
        val: usize,
        resumed: usize,
        ceiling: Option<&crate::lidar::metrics::RoadMetrics>,
    );
    fn epoch_start(&mut self, epoch: usize, epochs: usize, steps: u64);
    fn step(&mut self, done: u64, mean_loss: f64);
    fn epoch_end(&mut self, log: &EpochLog, eval: Option<&EvalReport>);
}

/// The result of a run.
pub struct RunSummary {
    pub weights: Weights,
    pub log: Vec<EpochLog>,
    pub final_eval: Option<EvalReport>,
}

/// The training curve as CSV (one row per epoch; empty cells where not evaluated).
pub fn log_csv(log: &[EpochLog]) -> String {
    let mut s = String::from(
        "epoch,steps,lr,train_loss,val_bev_max_f,val_bev_ap,val_cell_max_f,val_cell_ap,train_s,eval_s\n",
    );
    let o = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.5}"));
    for l in log {
        s.push_str(&format!(
            "{},{},{:.3e},{:.5},{},{},{},{},{:.1},{:.1}\n",
            l.epoch,
            l.steps,
            l.lr,
            l.loss,
            o(l.val_max_f),
            o(l.val_ap),
            o(l.val_cell_max_f),
            o(l.val_cell_ap),
            l.train_s,
            l.eval_s
        ));
    }
    s
}

/// `W.npz` → `W.ckpt.npz` / `W.log.csv` beside it.
pub fn beside(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "weights".into());
    out.with_file_name(format!("{stem}.{suffix}"))
}

/// Runs the training.
pub fn run(cfg: &RunConfig, obs: &mut dyn Observer) -> Result<RunSummary> {
    let (mut trainer, src) = match &cfg.resume {
        Some(ck) => {
            let c = Checkpoint::load(ck, &cfg.net)?;
            let src = ScanSource::parse(&c.options.scans, 0).map_err(|m| {
                Error::input(ck.display().to_string(), format!("training scans {m}"))
            })?;
            (Trainer::resume(cfg.net.clone(), c, cfg.epochs)?, src)
        }
        None => {
            cfg.options.validate()?;
            let src = ScanSource::parse(&cfg.options.scans, 0)
                .map_err(|m| Error::Invalid(format!("--scans {m}")))?;
            let win = Window {
                rows: cfg.net.rows,
                cols: cfg.net.cols,
                shift: cfg.options.shift_cols,
            };
            let scans = data::load_training(&src, &win)?;
            let t = Trainer::new(cfg.net.clone(), cfg.options.clone(), &scans)?;
            return finish(cfg, obs, t, scans);
        }
    };
    let scans = data::load_training(&src, &trainer.win)?;
    trainer.opts.epochs = cfg.epochs;
    finish(cfg, obs, trainer, scans)
}

fn finish(
    cfg: &RunConfig,
    obs: &mut dyn Observer,
    mut trainer: Trainer,
    scans: Vec<TrainScan>,
) -> Result<RunSummary> {
    let val: Vec<EvalScan> = match &cfg.val {
        Some(v) => data::load_eval(v, &trainer.win)?,
        None => Vec::new(),
    };
    let ceiling = eval::ceiling(&val)?;
    obs.ready(
        &trainer,
        scans.len(),
        val.len(),
        trainer.epochs_done,
        ceiling.as_ref(),
    );
    let steps = trainer.steps_per_epoch(scans.len());
    let mut last_eval = None;
    while trainer.epochs_done < cfg.epochs {
        let e = trainer.epochs_done + 1;
        obs.epoch_start(e, cfg.epochs, steps);
        let t0 = Instant::now();
        let (loss, lr) = trainer.epoch(&scans, &mut |d, l| obs.step(d, l));
        let train_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let ev = if val.is_empty() {
            None
        } else {
            let w = trainer.weights(Provenance::File(cfg.out.clone()));
            Some(eval::evaluate(&trainer.net, &w, &val)?)
        };
        let row = EpochLog {
            epoch: e,
            steps: trainer.step,
            lr,
            loss,
            val_max_f: ev.as_ref().and_then(|r| r.bev.as_ref().map(|m| m.max_f)),
            val_ap: ev.as_ref().and_then(|r| r.bev.as_ref().map(|m| m.ap)),
            val_cell_max_f: ev.as_ref().and_then(|r| r.cells.as_ref().map(|m| m.max_f)),
            val_cell_ap: ev.as_ref().and_then(|r| r.cells.as_ref().map(|m| m.ap)),
            train_s,
            eval_s: t1.elapsed().as_secs_f64(),
        };
        trainer.log.push(row.clone());
        trainer
            .checkpoint(Provenance::File(cfg.checkpoint.clone()))
            .save(&cfg.checkpoint, &trainer.net)?;
        write_atomic(&cfg.log, log_csv(&trainer.log).as_bytes())?;
        obs.epoch_end(&row, ev.as_ref());
        last_eval = ev;
    }
    let weights = trainer.weights(Provenance::File(cfg.out.clone()));
    weights.save(&cfg.out)?;
    Ok(RunSummary {
        weights,
        log: trainer.log,
        final_eval: last_eval,
    })
}
