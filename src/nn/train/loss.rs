//! Class-weighted softmax cross-entropy over the cells of one scan.
//!
//! loss = Σ_cells w[t]·(−log softmax(z)[t]) / Σ_cells w[t] over the labelled cells (target
//! t ≠ `IGNORE`; empty cells carry no loss), and its gradient with respect to the logits,
//! ∂loss/∂z_k = w[t]·(softmax(z)_k − [k = t]) / Σ w. The weights make the minority road
//! class count as much as the rest (see `ClassWeights`).

/// Target value of a cell without a label (an empty cell): no loss, no gradient.
pub const IGNORE: u8 = u8::MAX;

/// Loss value and the gradient per logit (H × W × classes, the logits' layout).
pub struct LossGrad {
    pub loss: f64,
    /// Σ w over the labelled cells (0 when none).
    pub weight: f64,
    pub grad: Vec<f32>,
}

/// Softmax cross-entropy of `logits` (cells × classes) against `target` (one class per
/// cell, or `IGNORE`), weighted per class by `w`.
pub fn softmax_cross_entropy(logits: &[f32], classes: usize, target: &[u8], w: &[f32]) -> LossGrad {
    assert_eq!(
        logits.len(),
        target.len() * classes,
        "loss: logits vs targets"
    );
    assert_eq!(w.len(), classes, "loss: class weights");
    let mut grad = vec![0.0f32; logits.len()];
    let mut sum_w = 0.0f64;
    let mut sum_l = 0.0f64;
    let mut p = vec![0.0f64; classes];
    for (cell, &t) in target.iter().enumerate() {
        if t == IGNORE || t as usize >= classes {
            continue;
        }
        let z = &logits[cell * classes..(cell + 1) * classes];
        let m = z.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
        let mut s = 0.0f64;
        for (pk, &zk) in p.iter_mut().zip(z) {
            *pk = (zk as f64 - m).exp();
            s += *pk;
        }
        let wt = w[t as usize] as f64;
        sum_w += wt;
        // −log p_t = log Σ e^(z−m) − (z_t − m).
        sum_l += wt * (s.ln() - (z[t as usize] as f64 - m));
        let g = &mut grad[cell * classes..(cell + 1) * classes];
        for (k, (gk, pk)) in g.iter_mut().zip(&p).enumerate() {
            let y = if k == t as usize { 1.0 } else { 0.0 };
            *gk = (wt * (pk / s - y)) as f32;
        }
    }
    if sum_w > 0.0 {
        let inv = (1.0 / sum_w) as f32;
        for g in grad.iter_mut() {
            *g *= inv;
        }
    }
    LossGrad {
        loss: if sum_w > 0.0 { sum_l / sum_w } else { 0.0 },
        weight: sum_w,
        grad,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_and_gradient_by_hand() {
        // Two cells: logits (0, ln 3) → p = (1/4, 3/4); target 1 with weight 2.
        // Second cell ignored. loss = −log(3/4); grad = (1/4, −1/4) (2 / 2 = 1).
        let z = [0.0, 3f32.ln(), 5.0, -5.0];
        let r = softmax_cross_entropy(&z, 2, &[1, IGNORE], &[1.0, 2.0]);
        assert!((r.loss - (4.0f64 / 3.0).ln()).abs() < 1e-6);
        assert!((r.grad[0] - 0.25).abs() < 1e-6 && (r.grad[1] + 0.25).abs() < 1e-6);
        assert_eq!(&r.grad[2..], &[0.0, 0.0]);
        assert_eq!(r.weight, 2.0);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let z: Vec<f32> = (0..12)
            .map(|i| ((i * 37) % 11) as f32 / 3.0 - 1.5)
            .collect();
        let t = [0u8, 1, 2, IGNORE];
        let w = [0.5f32, 2.0, 1.0];
        let r = softmax_cross_entropy(&z, 3, &t, &w);
        for i in 0..z.len() {
            let h = 1e-3f32;
            let (mut a, mut b) = (z.clone(), z.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (softmax_cross_entropy(&a, 3, &t, &w).loss
                - softmax_cross_entropy(&b, 3, &t, &w).loss)
                / (2.0 * h as f64);
            assert!(
                (fd - r.grad[i] as f64).abs() < 1e-4,
                "{i}: {fd} vs {}",
                r.grad[i]
            );
        }
    }
}
