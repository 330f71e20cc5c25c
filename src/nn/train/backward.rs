//! Gradients of a "same" K×K stride-1 convolution on height × width × channel tensors
//! (the layer `nn::conv::conv2d` computes: out[y][x][f] = Σ x[y+ky−p][x+kx−p][c] ·
//! w[f][c][ky][kx], zero outside the image).
//!
//! * Input gradient: dx[y][x][c] = Σ dz[y−ky+p][x−kx+p][f] · w[f][c][ky][kx], which is the
//!   same "same" convolution of dz with the kernels flipped in both axes and the channel
//!   roles swapped (`flip_transpose`), so it runs on the forward kernel `conv2d`.
//! * Weight gradient: dw[f][c][ky][kx] = Σ_{y,x} x_pad[y+ky][x+kx][c] · dz[y][x][f], the
//!   correlation of the padded input with the output gradient. For one image row y and
//!   tap row ky, the K·C values x_pad[y+ky][x + kx][c] of pixel x are contiguous, so the row
//!   is a (W × K·C) matrix with row stride C (a Toeplitz view, no im2col copy) and the tap
//!   row's K·C × F block of dw gains its transpose times the row of dz (W × F). The AVX-512
//!   kernel keeps a block of K·C values × 64 filters in registers while the pixels of an
//!   L1-sized chunk stream past (one broadcast input times four filter vectors).
//! * Bias gradient: db[f] = Σ dz[y][x][f].
//!
//! Every sum runs in a fixed order (rows are cut into fixed chunks whose partial sums are
//! added in chunk order), so gradients do not depend on the number of threads.

use crate::nn::conv::{conv2d, pad, Isa};
use rayon::prelude::*;

/// Weights [F][C][K][K] turned into the kernels of the input gradient: [C][F][K][K] with
/// both kernel axes flipped.
pub fn flip_transpose(wt: &[f32], f: usize, c: usize, k: usize) -> Vec<f32> {
    let mut out = vec![0.0; wt.len()];
    for fi in 0..f {
        for ci in 0..c {
            for ky in 0..k {
                for kx in 0..k {
                    out[((ci * f + fi) * k + (k - 1 - ky)) * k + (k - 1 - kx)] =
                        wt[((fi * c + ci) * k + ky) * k + kx];
                }
            }
        }
    }
    out
}

/// dx (H × W × C) from dz (H × W × F) and the layer's weights [F][C][K][K].
#[allow(clippy::too_many_arguments)]
pub fn input_grad(
    dz: &[f32],
    h: usize,
    w: usize,
    f: usize,
    wt: &[f32],
    c: usize,
    k: usize,
) -> Vec<f32> {
    let wf = flip_transpose(wt, f, c, k);
    conv2d(dz, h, w, f, &wf, c, k)
}

/// db[f] = Σ over pixels of dz, in pixel order.
pub fn bias_grad(dz: &[f32], f: usize) -> Vec<f32> {
    let mut db = vec![0.0f32; f];
    for px in dz.chunks_exact(f) {
        for (d, v) in db.iter_mut().zip(px) {
            *d += *v;
        }
    }
    db
}

/// Image rows per task of the weight gradient (fixed, so the sum order is fixed).
const ROWS_PER_TASK: usize = 4;
/// Pixels per chunk: the chunk's dz (64 × 64 filters × 4 B = 16 KiB) and input
/// ((64 + K − 1) × 64 channels × 4 B ≈ 17 KiB) stay in L1 while every block passes over them.
const PX_CHUNK: usize = 64;

/// dw [F][C][K][K] from the layer input x (H × W × C) and dz (H × W × F).
#[allow(clippy::too_many_arguments)]
pub fn weight_grad(
    x: &[f32],
    h: usize,
    w: usize,
    c: usize,
    dz: &[f32],
    f: usize,
    k: usize,
) -> Vec<f32> {
    weight_grad_isa(Isa::detect(), x, h, w, c, dz, f, k)
}

/// [`weight_grad`] on a chosen ISA (AVX-512 or the portable loop; tests compare them).
#[allow(clippy::too_many_arguments)]
pub fn weight_grad_isa(
    isa: Isa,
    x: &[f32],
    h: usize,
    w: usize,
    c: usize,
    dz: &[f32],
    f: usize,
    k: usize,
) -> Vec<f32> {
    assert_eq!(x.len(), h * w * c, "weight_grad: input size");
    assert_eq!(dz.len(), h * w * f, "weight_grad: gradient size");
    assert!(k % 2 == 1, "weight_grad: odd kernel");
    let p = (k - 1) / 2;
    let xp = pad(x, h, w, c, p);
    let wp = w + 2 * p;
    let kc = k * c;
    // Filters padded to whole 16-lane vectors, so every block is full width.
    let fp = f.div_ceil(16) * 16;
    let mut dzp = vec![0.0f32; h * w * fp];
    for (dst, src) in dzp.chunks_exact_mut(fp).zip(dz.chunks_exact(f)) {
        dst[..f].copy_from_slice(src);
    }
    let use512 = isa == Isa::Avx512 && Isa::detect() == Isa::Avx512;
    let tasks: Vec<usize> = (0..h.div_ceil(ROWS_PER_TASK)).collect();
    let partials: Vec<Vec<f32>> = tasks
        .par_iter()
        .map(|&t| {
            // Packed [ky][kx·C + c][fp].
            let mut acc = vec![0.0f32; k * kc * fp];
            for y in t * ROWS_PER_TASK..((t + 1) * ROWS_PER_TASK).min(h) {
                for ky in 0..k {
                    let xr = &xp[(y + ky) * wp * c..(y + ky + 1) * wp * c];
                    let dzr = &dzp[y * w * fp..(y + 1) * w * fp];
                    let a = &mut acc[ky * kc * fp..(ky + 1) * kc * fp];
                    if use512 {
                        #[cfg(target_arch = "x86_64")]
                        // SAFETY: the CPU has AVX-512F (checked above); `xr` holds W + K − 1
                        // pixels of C values, so every pixel x < W reads x·C + t < (W + K − 1)·C
                        // for t < K·C; `dzr` holds W × fp and `a` K·C × fp values.
                        unsafe {
                            avx512::row(xr, c, kc, dzr, fp, w, a)
                        }
                    } else {
                        row_portable(xr, c, kc, dzr, fp, w, a);
                    }
                }
            }
            acc
        })
        .collect();
    let mut packed = vec![0.0f32; k * kc * fp];
    for part in &partials {
        for (s, v) in packed.iter_mut().zip(part) {
            *s += *v;
        }
    }
    let mut out = vec![0.0f32; f * c * k * k];
    for ky in 0..k {
        for kx in 0..k {
            for ci in 0..c {
                let src = &packed[((ky * k + kx) * c + ci) * fp..][..f];
                for (fi, v) in src.iter().enumerate() {
                    out[((fi * c + ci) * k + ky) * k + kx] = *v;
                }
            }
        }
    }
    out
}

/// One image row and tap row: a[t][f] += Σ_x xr[x·C + t] · dz[x][f], t < K·C, portable.
fn row_portable(xr: &[f32], c: usize, kc: usize, dz: &[f32], fp: usize, w: usize, a: &mut [f32]) {
    for x0 in (0..w).step_by(PX_CHUNK) {
        let x1 = (x0 + PX_CHUNK).min(w);
        for t in 0..kc {
            let at = &mut a[t * fp..(t + 1) * fp];
            for x in x0..x1 {
                let v = xr[x * c + t];
                let d = &dz[x * fp..(x + 1) * fp];
                for (s, dv) in at.iter_mut().zip(d) {
                    *s += v * *dv;
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::PX_CHUNK;
    use std::arch::x86_64::*;

    /// A block of `MT` consecutive t × `NV` vectors of 16 filters over pixels x0..x1.
    ///
    /// # Safety
    /// AVX-512F; `xr` readable at x·c + t0 + i for x < x1, i < MT; `dz` at x·fp + 16·NV;
    /// `a` at (t0 + i)·fp + 16·NV.
    #[target_feature(enable = "avx512f,fma")]
    #[inline]
    #[allow(clippy::too_many_arguments)]
    unsafe fn block<const MT: usize, const NV: usize>(
        xr: *const f32,
        c: usize,
        t0: usize,
        dz: *const f32,
        fp: usize,
        x0: usize,
        x1: usize,
        a: *mut f32,
    ) {
        let mut acc = [[_mm512_setzero_ps(); NV]; MT];
        for (i, r) in acc.iter_mut().enumerate() {
            for (j, v) in r.iter_mut().enumerate() {
                *v = _mm512_loadu_ps(a.add((t0 + i) * fp + 16 * j));
            }
        }
        for x in x0..x1 {
            let dp = dz.add(x * fp);
            let mut d = [_mm512_setzero_ps(); NV];
            for (j, v) in d.iter_mut().enumerate() {
                *v = _mm512_loadu_ps(dp.add(16 * j));
            }
            let xp = xr.add(x * c + t0);
            for (i, r) in acc.iter_mut().enumerate() {
                let xv = _mm512_set1_ps(*xp.add(i));
                for j in 0..NV {
                    r[j] = _mm512_fmadd_ps(xv, d[j], r[j]);
                }
            }
        }
        for (i, r) in acc.iter().enumerate() {
            for (j, v) in r.iter().enumerate() {
                _mm512_storeu_ps(a.add((t0 + i) * fp + 16 * j), *v);
            }
        }
    }

    /// All t-blocks of one filter group of `NV` vectors (at filter offset `f0`).
    ///
    /// # Safety
    /// As [`block`] for every t < kc.
    #[target_feature(enable = "avx512f,fma")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn group<const MT: usize, const NV: usize>(
        xr: *const f32,
        c: usize,
        kc: usize,
        dz: *const f32,
        fp: usize,
        x0: usize,
        x1: usize,
        a: *mut f32,
    ) {
        let mut t0 = 0;
        while t0 + MT <= kc {
            block::<MT, NV>(xr, c, t0, dz, fp, x0, x1, a);
            t0 += MT;
        }
        while t0 < kc {
            block::<1, NV>(xr, c, t0, dz, fp, x0, x1, a);
            t0 += 1;
        }
    }

    /// One image row and tap row (see `super::row_portable`).
    ///
    /// # Safety
    /// AVX-512F and FMA present; sizes as in `super::weight_grad_isa`.
    #[target_feature(enable = "avx512f,fma")]
    pub unsafe fn row(
        xr: &[f32],
        c: usize,
        kc: usize,
        dz: &[f32],
        fp: usize,
        w: usize,
        a: &mut [f32],
    ) {
        let (xr, dz, a) = (xr.as_ptr(), dz.as_ptr(), a.as_mut_ptr());
        let mut x0 = 0;
        while x0 < w {
            let x1 = (x0 + PX_CHUNK).min(w);
            let mut f0 = 0;
            while f0 < fp {
                let nv = ((fp - f0) / 16).min(4);
                let (d, ap) = (dz.add(f0), a.add(f0));
                match nv {
                    4 => group::<6, 4>(xr, c, kc, d, fp, x0, x1, ap),
                    3 => group::<7, 3>(xr, c, kc, d, fp, x0, x1, ap),
                    2 => group::<12, 2>(xr, c, kc, d, fp, x0, x1, ap),
                    _ => group::<16, 1>(xr, c, kc, d, fp, x0, x1, ap),
                }
                f0 += 16 * nv;
            }
            x0 = x1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u64) -> Vec<f32> {
        let mut r = crate::lidar::rng::Rng::new(seed);
        (0..n).map(|_| r.range(-1.0, 1.0) as f32).collect()
    }

    /// dw by the definition, in f64.
    #[allow(clippy::too_many_arguments)]
    fn naive_dw(
        x: &[f32],
        h: usize,
        w: usize,
        c: usize,
        dz: &[f32],
        f: usize,
        k: usize,
    ) -> Vec<f64> {
        let p = (k / 2) as isize;
        let mut out = vec![0.0; f * c * k * k];
        for fi in 0..f {
            for ci in 0..c {
                for ky in 0..k {
                    for kx in 0..k {
                        let mut s = 0.0f64;
                        for y in 0..h {
                            for xx in 0..w {
                                let (sy, sx) =
                                    (y as isize + ky as isize - p, xx as isize + kx as isize - p);
                                if sy >= 0 && sx >= 0 && (sy as usize) < h && (sx as usize) < w {
                                    s += x[((sy as usize) * w + sx as usize) * c + ci] as f64
                                        * dz[(y * w + xx) * f + fi] as f64;
                                }
                            }
                        }
                        out[((fi * c + ci) * k + ky) * k + kx] = s;
                    }
                }
            }
        }
        out
    }

    #[test]
    fn weight_grad_matches_definition_on_every_path() {
        for &(h, w, c, f, k) in &[
            (5, 70, 3, 2, 5),
            (9, 13, 16, 8, 5),
            (6, 9, 7, 70, 3),
            (3, 4, 2, 33, 1),
        ] {
            let x = data(h * w * c, 1);
            let dz = data(h * w * f, 2);
            let want = naive_dw(&x, h, w, c, &dz, f, k);
            for isa in [Isa::Baseline, Isa::Avx512] {
                let got = weight_grad_isa(isa, &x, h, w, c, &dz, f, k);
                for (i, (a, b)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (*a as f64 - b).abs() <= 1e-4 * (1.0 + b.abs()),
                        "{isa:?} {h}x{w}x{c} f{f} k{k} [{i}]: {a} vs {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn input_grad_is_the_adjoint_of_the_convolution() {
        // <conv(x), dz> = <x, input_grad(dz)> for every x and dz.
        let (h, w, c, f, k) = (6, 11, 5, 7, 5);
        let x = data(h * w * c, 3);
        let wt = data(f * c * k * k, 4);
        let dz = data(h * w * f, 5);
        let y = conv2d(&x, h, w, c, &wt, f, k);
        let dx = input_grad(&dz, h, w, f, &wt, c, k);
        let lhs: f64 = y.iter().zip(&dz).map(|(a, b)| *a as f64 * *b as f64).sum();
        let rhs: f64 = x.iter().zip(&dx).map(|(a, b)| *a as f64 * *b as f64).sum();
        assert!(
            (lhs - rhs).abs() < 1e-3 * lhs.abs().max(1.0),
            "{lhs} vs {rhs}"
        );
    }

    #[test]
    fn bias_grad_sums_pixels() {
        assert_eq!(
            bias_grad(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 2),
            vec![9.0, 12.0]
        );
    }
}
