//! Direct "same" convolution on height × width × channel tensors, register-blocked and
//! generic over the element: f32 for the float reference, f64 and i64 for exact integer
//! sums in the datapath.
//!
//! A block of `MP` consecutive output pixels × `NF` filters lives in registers while the
//! K·K·C products stream past: for each tap row ky the K·C inputs of a pixel are
//! contiguous in the padded HWC image, and the weights are packed tap-major with the
//! `NF` filters innermost, so the inner step is one broadcast input times an `NF`-wide
//! weight vector. The block sizes follow the vector registers the CPU has (AVX-512: 32
//! registers of 512 bit; AVX2: 16 of 256 bit; SSE2 otherwise), chosen at run time with
//! `is_x86_feature_detected!` so the binary stays portable. Rows run in parallel (rayon).

use rayon::prelude::*;

/// The multiply-accumulate of an element type: `acc + a·b`.
pub trait Mac<T>: Send + Sync {
    fn mac(acc: T, a: T, b: T) -> T;
}

/// Fused multiply-add (one rounding); only used where the CPU has FMA.
pub struct Fused;
/// Separate multiply and add (two roundings for floats, wrapping for integers).
pub struct Plain;

impl Mac<f32> for Fused {
    #[inline(always)]
    fn mac(acc: f32, a: f32, b: f32) -> f32 {
        a.mul_add(b, acc)
    }
}
impl Mac<f32> for Plain {
    #[inline(always)]
    fn mac(acc: f32, a: f32, b: f32) -> f32 {
        acc + a * b
    }
}
impl Mac<f64> for Fused {
    #[inline(always)]
    fn mac(acc: f64, a: f64, b: f64) -> f64 {
        a.mul_add(b, acc)
    }
}
impl Mac<f64> for Plain {
    #[inline(always)]
    fn mac(acc: f64, a: f64, b: f64) -> f64 {
        acc + a * b
    }
}
impl Mac<i64> for Fused {
    #[inline(always)]
    fn mac(acc: i64, a: i64, b: i64) -> i64 {
        acc.wrapping_add(a.wrapping_mul(b))
    }
}
impl Mac<i64> for Plain {
    #[inline(always)]
    fn mac(acc: i64, a: i64, b: i64) -> i64 {
        acc.wrapping_add(a.wrapping_mul(b))
    }
}

/// An element the kernel runs on, with its filter-block widths per vector ISA.
pub trait Elem: Copy + Default + Send + Sync + 'static
where
    Fused: Mac<Self>,
    Plain: Mac<Self>,
{
}
impl Elem for f32 {}
impl Elem for f64 {}
impl Elem for i64 {}

/// Output pixels per register block.
const MP: usize = 6;

/// Weights packed for one filter block: [ky][kx][c][NF] with `NF` filters innermost
/// (zeros beyond the last filter).
fn pack<T: Elem>(w: &[T], f: usize, c: usize, k: usize, nf: usize) -> Vec<Vec<T>>
where
    Fused: Mac<T>,
    Plain: Mac<T>,
{
    (0..f.div_ceil(nf))
        .map(|b| {
            let mut v = vec![T::default(); k * k * c * nf];
            for j in 0..nf.min(f - b * nf) {
                let fi = b * nf + j;
                for ci in 0..c {
                    for ky in 0..k {
                        for kx in 0..k {
                            v[((ky * k + kx) * c + ci) * nf + j] =
                                w[((fi * c + ci) * k + ky) * k + kx];
                        }
                    }
                }
            }
            v
        })
        .collect()
}

/// Zero-pads an H × W × C image by `p` on every side.
pub fn pad<T: Copy + Default>(x: &[T], h: usize, w: usize, c: usize, p: usize) -> Vec<T> {
    let wp = w + 2 * p;
    let mut out = vec![T::default(); (h + 2 * p) * wp * c];
    for y in 0..h {
        let dst = ((y + p) * wp + p) * c;
        out[dst..dst + w * c].copy_from_slice(&x[y * w * c..(y + 1) * w * c]);
    }
    out
}

/// One block of `P` pixels × `NF` filters.
///
/// # Safety
/// `x` points at padded row y, column x0 of an image whose rows are `row_stride`
/// elements apart, with at least K rows and `P + K − 1` columns from there; `w` holds
/// K·K·C·NF elements; `out` has room for `P` pixels `out_stride` apart, `f_valid` each.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn block<T: Copy + Default, M: Mac<T>, const P: usize, const NF: usize>(
    x: *const T,
    row_stride: usize,
    c: usize,
    k: usize,
    w: *const T,
    out: *mut T,
    out_stride: usize,
    f_valid: usize,
) {
    let mut acc = [[T::default(); NF]; P];
    let kc = k * c;
    for ky in 0..k {
        let xr = x.add(ky * row_stride);
        let wr = w.add(ky * kc * NF);
        for t in 0..kc {
            let wv: [T; NF] = std::ptr::read_unaligned(wr.add(t * NF) as *const [T; NF]);
            for (p, a) in acc.iter_mut().enumerate() {
                let xv = *xr.add(p * c + t);
                for f in 0..NF {
                    a[f] = M::mac(a[f], xv, wv[f]);
                }
            }
        }
    }
    for (p, a) in acc.iter().enumerate() {
        let o = out.add(p * out_stride);
        for (f, v) in a.iter().enumerate().take(f_valid) {
            *o.add(f) = *v;
        }
    }
}

/// One output row: every pixel block and filter block.
///
/// # Safety
/// As for [`block`], for the whole row; `out` is W × F.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn row<T: Copy + Default, M: Mac<T>, const NF: usize>(
    xp: &[T],
    wp: usize,
    c: usize,
    k: usize,
    y: usize,
    w_out: usize,
    f: usize,
    packed: &[Vec<T>],
    out: &mut [T],
) {
    let rs = wp * c;
    let base = xp.as_ptr().add(y * rs);
    for (b, wb) in packed.iter().enumerate() {
        let fv = NF.min(f - b * NF);
        let o = out.as_mut_ptr().add(b * NF);
        let mut x0 = 0;
        while x0 < w_out {
            // The last block overlaps the previous one rather than running short.
            let xs = if x0 + MP > w_out && w_out >= MP {
                w_out - MP
            } else {
                x0
            };
            if xs + MP <= w_out {
                block::<T, M, MP, NF>(
                    base.add(xs * c),
                    rs,
                    c,
                    k,
                    wb.as_ptr(),
                    o.add(xs * f),
                    f,
                    fv,
                );
                x0 = xs + MP;
            } else {
                block::<T, M, 1, NF>(
                    base.add(xs * c),
                    rs,
                    c,
                    k,
                    wb.as_ptr(),
                    o.add(xs * f),
                    f,
                    fv,
                );
                x0 = xs + 1;
            }
        }
    }
}

/// Explicit AVX-512 kernels for the float types. A block is `P` pixels × `NV` vector
/// registers of filters (6 × 4: 24 accumulators + 4 weights + 1 broadcast of the 32 zmm
/// registers). The K·K·C reduction runs in chunks of at most [`KC`] steps within a
/// kernel row, so a chunk's weights (≤ 32 KiB) stay in L1 while every pixel block of the
/// row passes over them; partial sums wait in a row buffer between chunks.
#[cfg(target_arch = "x86_64")]
macro_rules! kernel {
    ($row:ident, $block:ident, $e:ty, $lanes:expr, $zero:ident, $load:ident, $splat:ident, $fma:ident, $store:ident) => {
        /// # Safety
        /// `x` points at the first input of pixel 0 of the block for this chunk, pixels
        /// `c` elements apart; `w` at the chunk's first weight vector (`NV`·lanes
        /// elements per step); `acc` at pixel 0's partial sums, pixels `astride` apart.
        #[target_feature(enable = "avx512f,fma")]
        #[inline]
        unsafe fn $block<const NV: usize, const P: usize>(
            x: *const $e,
            c: usize,
            steps: usize,
            w: *const $e,
            acc_ptr: *mut $e,
            astride: usize,
            first: bool,
        ) {
            const L: usize = $lanes;
            let mut acc = [[$zero(); NV]; P];
            if !first {
                for (p, a) in acc.iter_mut().enumerate() {
                    for (j, v) in a.iter_mut().enumerate() {
                        *v = $load(acc_ptr.add(p * astride + j * L));
                    }
                }
            }
            for t in 0..steps {
                let wt = w.add(t * NV * L);
                let mut wv = [$zero(); NV];
                for (j, v) in wv.iter_mut().enumerate() {
                    *v = $load(wt.add(j * L));
                }
                for (p, a) in acc.iter_mut().enumerate() {
                    let xv = $splat(*x.add(p * c + t));
                    for j in 0..NV {
                        a[j] = $fma(xv, wv[j], a[j]);
                    }
                }
            }
            for (p, a) in acc.iter().enumerate() {
                for (j, v) in a.iter().enumerate() {
                    $store(acc_ptr.add(p * astride + j * L), *v);
                }
            }
        }

        /// One output row for one filter block of `NV` vectors, into `acc` (W × NV·lanes).
        ///
        /// # Safety
        /// As `super::row`; `w` holds K·K·C steps of NV·lanes weights.
        #[target_feature(enable = "avx512f,fma")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn rowblock<const NV: usize, const P: usize>(
            base: *const $e,
            rs: usize,
            c: usize,
            k: usize,
            w_out: usize,
            w: *const $e,
            acc: *mut $e,
        ) {
            let nf = NV * $lanes;
            let kc = k * c;
            let mut first = true;
            for ky in 0..k {
                let mut t0 = 0;
                while t0 < kc {
                    let steps = KC.min(kc - t0);
                    let wc = w.add((ky * kc + t0) * nf);
                    let xr = base.add(ky * rs + t0);
                    let mut x0 = 0;
                    while x0 + P <= w_out {
                        $block::<NV, P>(xr.add(x0 * c), c, steps, wc, acc.add(x0 * nf), nf, first);
                        x0 += P;
                    }
                    while x0 < w_out {
                        $block::<NV, 1>(xr.add(x0 * c), c, steps, wc, acc.add(x0 * nf), nf, first);
                        x0 += 1;
                    }
                    first = false;
                    t0 += steps;
                }
            }
        }

        /// # Safety
        /// As `super::row` with `packed` blocks of 4 · lanes filters.
        #[target_feature(enable = "avx512f,fma")]
        #[allow(clippy::too_many_arguments)]
        pub unsafe fn $row(
            xp: &[$e],
            wp: usize,
            c: usize,
            k: usize,
            y: usize,
            w_out: usize,
            f: usize,
            packed: &[Vec<$e>],
            out: &mut [$e],
        ) {
            const L: usize = $lanes;
            let nf = 4 * L;
            let rs = wp * c;
            let base = xp.as_ptr().add(y * rs);
            let mut acc: Vec<$e> = vec![0 as $e; w_out * nf];
            for (b, wb) in packed.iter().enumerate() {
                let fv = nf.min(f - b * nf);
                let nv = fv.div_ceil(L);
                // Repack the block's weights to `nv` vectors per step when it is narrower.
                let narrow;
                let wptr = if nv == 4 {
                    wb.as_ptr()
                } else {
                    narrow = wb.chunks_exact(nf).flat_map(|s| s[..nv * L].iter().copied()).collect::<Vec<$e>>();
                    narrow.as_ptr()
                };
                let a = acc.as_mut_ptr();
                match nv {
                    4 => rowblock::<4, 6>(base, rs, c, k, w_out, wptr, a),
                    3 => rowblock::<3, 6>(base, rs, c, k, w_out, wptr, a),
                    2 => rowblock::<2, 12>(base, rs, c, k, w_out, wptr, a),
                    _ => rowblock::<1, 12>(base, rs, c, k, w_out, wptr, a),
                }
                let anf = nv * L;
                for xx in 0..w_out {
                    out[xx * f + b * nf..xx * f + b * nf + fv].copy_from_slice(&acc[xx * anf..xx * anf + fv]);
                }
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    /// Reduction steps per chunk: 128 × 256 bytes of weights = 32 KiB.
    const KC: usize = 128;

    kernel!(
        row_f32,
        block_f32,
        f32,
        16,
        _mm512_setzero_ps,
        _mm512_loadu_ps,
        _mm512_set1_ps,
        _mm512_fmadd_ps,
        _mm512_storeu_ps
    );
}

/// The f64 kernel shares the structure; it lives in its own module so the two
/// instantiations of the macro do not collide.
#[cfg(target_arch = "x86_64")]
mod avx512d {
    use std::arch::x86_64::*;
    const KC: usize = 128;
    kernel!(
        row_f64,
        block_f64,
        f64,
        8,
        _mm512_setzero_pd,
        _mm512_loadu_pd,
        _mm512_set1_pd,
        _mm512_fmadd_pd,
        _mm512_storeu_pd
    );
}

/// Elements with an explicit AVX-512 row kernel.
trait Explicit512: Sized {
    /// # Safety
    /// As [`row`]; the CPU has AVX-512F and FMA; `packed` has 256-byte filter blocks.
    #[allow(clippy::too_many_arguments)]
    unsafe fn row512(
        xp: &[Self],
        wp: usize,
        c: usize,
        k: usize,
        y: usize,
        w_out: usize,
        f: usize,
        packed: &[Vec<Self>],
        out: &mut [Self],
    ) -> bool;
}

impl<T: 'static> Explicit512 for T {
    #[allow(clippy::too_many_arguments)]
    unsafe fn row512(
        xp: &[T],
        wp: usize,
        c: usize,
        k: usize,
        y: usize,
        w_out: usize,
        f: usize,
        packed: &[Vec<T>],
        out: &mut [T],
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            let id = std::any::TypeId::of::<T>();
            if id == std::any::TypeId::of::<f32>() {
                // SAFETY: T is f32, so the slices reinterpret as themselves.
                let xp = std::slice::from_raw_parts(xp.as_ptr() as *const f32, xp.len());
                let packed =
                    std::slice::from_raw_parts(packed.as_ptr() as *const Vec<f32>, packed.len());
                let out = std::slice::from_raw_parts_mut(out.as_mut_ptr() as *mut f32, out.len());
                avx512::row_f32(xp, wp, c, k, y, w_out, f, packed, out);
                return true;
            }
            if id == std::any::TypeId::of::<f64>() {
                // SAFETY: T is f64.
                let xp = std::slice::from_raw_parts(xp.as_ptr() as *const f64, xp.len());
                let packed =
                    std::slice::from_raw_parts(packed.as_ptr() as *const Vec<f64>, packed.len());
                let out = std::slice::from_raw_parts_mut(out.as_mut_ptr() as *mut f64, out.len());
                avx512d::row_f64(xp, wp, c, k, y, w_out, f, packed, out);
                return true;
            }
        }
        let _ = (xp, wp, c, k, y, w_out, f, packed, out);
        false
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn row_avx512<T: Copy + Default + 'static, const NF: usize>(
    xp: &[T],
    wp: usize,
    c: usize,
    k: usize,
    y: usize,
    w_out: usize,
    f: usize,
    packed: &[Vec<T>],
    out: &mut [T],
) where
    Fused: Mac<T>,
{
    if !T::row512(xp, wp, c, k, y, w_out, f, packed, out) {
        row::<T, Fused, NF>(xp, wp, c, k, y, w_out, f, packed, out)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn row_avx2<T: Copy + Default, const NF: usize>(
    xp: &[T],
    wp: usize,
    c: usize,
    k: usize,
    y: usize,
    w_out: usize,
    f: usize,
    packed: &[Vec<T>],
    out: &mut [T],
) where
    Fused: Mac<T>,
{
    row::<T, Fused, NF>(xp, wp, c, k, y, w_out, f, packed, out)
}

/// The vector ISA the kernels use on this CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    Avx512,
    Avx2,
    Baseline,
}

impl Isa {
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f")
                && std::is_x86_feature_detected!("avx512dq")
                && std::is_x86_feature_detected!("fma")
            {
                return Isa::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }
}

/// out[y][x][f] = Σ_{ky,kx,c} x[y+ky−p][x+kx−p][c] · w[f][c][ky][kx] over an H × W × C
/// image `x` (zero outside), weights in the PyTorch layout [F][C][K][K]; returns H × W × F.
pub fn conv2d<T: Elem>(
    x: &[T],
    h: usize,
    w: usize,
    c: usize,
    wt: &[T],
    f: usize,
    k: usize,
) -> Vec<T>
where
    Fused: Mac<T>,
    Plain: Mac<T>,
{
    conv2d_isa(Isa::detect(), x, h, w, c, wt, f, k)
}

/// [`conv2d`] on a chosen ISA (at most what the CPU has; tests compare them).
#[allow(clippy::too_many_arguments)]
pub fn conv2d_isa<T: Elem>(
    isa: Isa,
    x: &[T],
    h: usize,
    w: usize,
    c: usize,
    wt: &[T],
    f: usize,
    k: usize,
) -> Vec<T>
where
    Fused: Mac<T>,
    Plain: Mac<T>,
{
    assert_eq!(x.len(), h * w * c, "conv2d: input size");
    assert_eq!(wt.len(), f * c * k * k, "conv2d: weight size");
    assert!(k % 2 == 1, "conv2d: odd kernel");
    let isa = isa.min_with(Isa::detect());
    let p = (k - 1) / 2;
    let xp = pad(x, h, w, c, p);
    let wp = w + 2 * p;
    let mut out = vec![T::default(); h * w * f];
    if h == 0 || w == 0 || f == 0 {
        return out;
    }
    let bytes = std::mem::size_of::<T>();
    // Filters per block: four vector registers' worth (AVX-512, AVX2) or two (SSE2).
    let nf = match isa {
        Isa::Avx512 => 4 * 64 / bytes,
        Isa::Avx2 => 2 * 32 / bytes,
        Isa::Baseline => 2 * 16 / bytes,
    };
    let packed = pack(wt, f, c, k, nf);
    out.par_chunks_mut(w * f).enumerate().for_each(|(y, o)| {
        // SAFETY: xp is (h + k − 1) × (w + k − 1) × c, so every block of row y reads inside
        // it; `o` is the W × F output row and `packed` was built with block width `nf`.
        unsafe {
            match (isa, nf) {
                #[cfg(target_arch = "x86_64")]
                (Isa::Avx512, 64) => row_avx512::<T, 64>(&xp, wp, c, k, y, w, f, &packed, o),
                #[cfg(target_arch = "x86_64")]
                (Isa::Avx512, 32) => row_avx512::<T, 32>(&xp, wp, c, k, y, w, f, &packed, o),
                #[cfg(target_arch = "x86_64")]
                (Isa::Avx2, 16) => row_avx2::<T, 16>(&xp, wp, c, k, y, w, f, &packed, o),
                #[cfg(target_arch = "x86_64")]
                (Isa::Avx2, 8) => row_avx2::<T, 8>(&xp, wp, c, k, y, w, f, &packed, o),
                (_, 8) => row::<T, Plain, 8>(&xp, wp, c, k, y, w, f, &packed, o),
                (_, 4) => row::<T, Plain, 4>(&xp, wp, c, k, y, w, f, &packed, o),
                _ => unreachable!("block width {nf} for {bytes}-byte elements"),
            }
        }
    });
    out
}

impl Isa {
    /// The less capable of two ISAs.
    fn min_with(self, o: Isa) -> Isa {
        let r = |i: Isa| match i {
            Isa::Avx512 => 2,
            Isa::Avx2 => 1,
            Isa::Baseline => 0,
        };
        if r(self) <= r(o) {
            self
        } else {
            o
        }
    }
}

/// The plain six-loop convolution, for tests.
pub fn conv2d_naive<T: Elem>(
    x: &[T],
    h: usize,
    w: usize,
    c: usize,
    wt: &[T],
    f: usize,
    k: usize,
) -> Vec<T>
where
    Fused: Mac<T>,
    Plain: Mac<T>,
{
    let p = (k - 1) as isize / 2;
    let mut out = vec![T::default(); h * w * f];
    for y in 0..h {
        for xx in 0..w {
            for fi in 0..f {
                let mut acc = T::default();
                for ci in 0..c {
                    for ky in 0..k {
                        for kx in 0..k {
                            let (sy, sx) =
                                (y as isize + ky as isize - p, xx as isize + kx as isize - p);
                            if sy >= 0 && sx >= 0 && (sy as usize) < h && (sx as usize) < w {
                                let v = x[((sy as usize) * w + sx as usize) * c + ci];
                                acc = Plain::mac(acc, v, wt[((fi * c + ci) * k + ky) * k + kx]);
                            }
                        }
                    }
                }
                out[(y * w + xx) * f + fi] = acc;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: i64) -> Vec<i64> {
        (0..n as i64)
            .map(|i| ((i * 7919 + seed * 104_729) % 201) - 100)
            .collect()
    }

    #[test]
    fn integer_kernel_matches_naive_on_every_isa() {
        for &(h, w, c, f, k) in &[
            (3, 7, 2, 3, 3),
            (5, 13, 3, 70, 5),
            (1, 1, 1, 1, 1),
            (4, 6, 5, 33, 3),
        ] {
            let x = data(h * w * c, 1);
            let wt = data(f * c * k * k, 2);
            let want = conv2d_naive(&x, h, w, c, &wt, f, k);
            for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512] {
                assert_eq!(
                    conv2d_isa(isa, &x, h, w, c, &wt, f, k),
                    want,
                    "{isa:?} {h}x{w}x{c} f{f} k{k}"
                );
            }
        }
    }

    #[test]
    fn float_kernel_close_to_naive() {
        let (h, w, c, f, k) = (6, 17, 4, 20, 5);
        let x: Vec<f32> = data(h * w * c, 3)
            .iter()
            .map(|&v| v as f32 / 37.0)
            .collect();
        let wt: Vec<f32> = data(f * c * k * k, 4)
            .iter()
            .map(|&v| v as f32 / 91.0)
            .collect();
        let want = conv2d_naive(&x, h, w, c, &wt, f, k);
        let got = conv2d(&x, h, w, c, &wt, f, k);
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-4 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }
}
