//! Adam (Kingma & Ba 2015) over flat parameter vectors, with the learning rate of each
//! step given by the caller (the schedule lives in `schedule_lr`).

use serde::{Deserialize, Serialize};

/// Adam's constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// L2 weight decay added to the gradient of the weights (not of the biases).
    pub weight_decay: f64,
}

impl Default for AdamConfig {
    /// Kingma & Ba's defaults for β1, β2, ε; no weight decay.
    fn default() -> Self {
        AdamConfig {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
        }
    }
}

/// First and second moment estimates of one parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    pub m: Vec<f32>,
    pub v: Vec<f32>,
}

impl Moments {
    pub fn zeros(n: usize) -> Self {
        Moments {
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }
}

/// One Adam step on `theta` with gradient `g`; `t` is the 1-based step count (bias
/// correction), `decay` whether weight decay applies to this vector.
pub fn step(
    cfg: &AdamConfig,
    lr: f64,
    t: u64,
    theta: &mut [f32],
    g: &[f32],
    mom: &mut Moments,
    decay: bool,
) {
    let (b1, b2) = (cfg.beta1, cfg.beta2);
    let c1 = 1.0 - b1.powf(t as f64);
    let c2 = 1.0 - b2.powf(t as f64);
    let wd = if decay { cfg.weight_decay } else { 0.0 };
    for (((p, &gi), m), v) in theta
        .iter_mut()
        .zip(g)
        .zip(mom.m.iter_mut())
        .zip(mom.v.iter_mut())
    {
        let gi = gi as f64 + wd * *p as f64;
        let mi = b1 * *m as f64 + (1.0 - b1) * gi;
        let vi = b2 * *v as f64 + (1.0 - b2) * gi * gi;
        *m = mi as f32;
        *v = vi as f32;
        let upd = lr * (mi / c1) / ((vi / c2).sqrt() + cfg.eps);
        *p = (*p as f64 - upd) as f32;
    }
}

/// Cosine decay from `lr` at step 0 to `lr · floor` at `total` steps (Loshchilov & Hutter
/// 2017, without restarts), after `warmup` steps of linear warm-up from lr / warmup.
pub fn schedule_lr(lr: f64, floor: f64, step: u64, total: u64, warmup: u64) -> f64 {
    if warmup > 0 && step < warmup {
        return lr * (step + 1) as f64 / warmup as f64;
    }
    let span = total.saturating_sub(warmup).max(1) as f64;
    let s = (step.saturating_sub(warmup) as f64 / span).min(1.0);
    lr * (floor + (1.0 - floor) * 0.5 * (1.0 + (std::f64::consts::PI * s).cos()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_by_the_learning_rate() {
        // With bias correction the first update is lr · g / |g| (ε aside).
        let mut th = vec![1.0f32, -1.0];
        let mut m = Moments::zeros(2);
        step(
            &AdamConfig::default(),
            0.1,
            1,
            &mut th,
            &[0.5, -2.0],
            &mut m,
            false,
        );
        assert!(
            (th[0] - 0.9).abs() < 1e-6 && (th[1] + 0.9).abs() < 1e-6,
            "{th:?}"
        );
    }

    #[test]
    fn minimizes_a_quadratic() {
        let mut th = vec![3.0f32];
        let mut m = Moments::zeros(1);
        for t in 1..=2000 {
            let g = [2.0 * th[0]];
            step(&AdamConfig::default(), 0.01, t, &mut th, &g, &mut m, false);
        }
        assert!(th[0].abs() < 1e-2, "{th:?}");
    }

    #[test]
    fn cosine_schedule_ends_at_the_floor() {
        assert!((schedule_lr(1.0, 0.1, 0, 100, 0) - 1.0).abs() < 1e-12);
        assert!((schedule_lr(1.0, 0.1, 100, 100, 0) - 0.1).abs() < 1e-12);
        assert!((schedule_lr(1.0, 0.1, 50, 100, 0) - 0.55).abs() < 1e-12);
        assert!((schedule_lr(1.0, 0.0, 0, 100, 10) - 0.1).abs() < 1e-12);
    }
}
