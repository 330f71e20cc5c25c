//! Exact group sums on Intel AMX (`AMX-INT8` tile multiplies, x86-64 Linux), chosen at
//! run time when the CPU and the kernel allow it.
//!
//! A ≤16-bit word splits into an 8-bit signed high limb and an 8-bit unsigned low limb,
//! x = 256·xh + xl, so w·x = 65536·wh·xh + 256·(wh·xl + wl·xh) + wl·xl: four int8 tile
//! multiplies (`tdpbssd`, `tdpbsud`, `tdpbusd`, `tdpbuud`, one per signedness pair) into
//! three i32 accumulator tiles, combined in i64. Every limb product is at most 255² and
//! a tile step adds 64 of them, so the i32 tiles are flushed into i64 every
//! [`FLUSH_STEPS`] steps and can never overflow: the sums are exact, in any order.
//!
//! The input is never copied into an im2col matrix: with the image stored padded,
//! height × width × channel, the K taps of one kernel row at one pixel are K·C
//! contiguous bytes, so a tile row (64 bytes of one pixel's window row) is a strided
//! load straight from the limb plane, and 16 tile rows are 16 neighbouring pixels.
//! Weights are packed once per layer into the tiles' VNNI layout (zeros where a 64-byte
//! chunk runs past the window, so the bytes read there are multiplied by 0).

use super::QTensor;
use std::arch::asm;
use std::sync::OnceLock;

/// Tile steps between flushes: ⌊(2³¹ − 1) / (64 · 2 · 128 · 255)⌋ = 513 for the middle
/// tile (two multiplies of ≤ 128·255 per byte pair), 516 for the low tile (255²).
const FLUSH_STEPS: usize = 512;

/// Whether AMX-INT8 can be used here (CPU, OS state and the Linux permission), checked
/// once. `ROADSEG_NO_AMX=1` turns it off (to measure or test the other engines).
pub fn available() -> bool {
    static A: OnceLock<bool> = OnceLock::new();
    *A.get_or_init(|| std::env::var_os("ROADSEG_NO_AMX").is_none() && detect())
}

fn detect() -> bool {
    use std::arch::x86_64::{__cpuid, __cpuid_count};
    let (l1, l7) = (__cpuid(1), __cpuid_count(7, 0));
    let osxsave = (l1.ecx >> 27) & 1 == 1;
    let tile = (l7.edx >> 24) & 1 == 1;
    let int8 = (l7.edx >> 25) & 1 == 1;
    if !(osxsave && tile && int8) {
        return false;
    }
    let (lo, _hi): (u32, u32);
    // SAFETY: xgetbv with ecx = 0 is valid when OSXSAVE is set (checked above).
    unsafe {
        asm!("xgetbv", in("ecx") 0u32, out("eax") lo, out("edx") _hi, options(nostack, nomem));
    }
    // XCR0 bits 17 (XTILECFG) and 18 (XTILEDATA): the OS saves tile state.
    if lo & (3 << 17) != 3 << 17 {
        return false;
    }
    // arch_prctl(ARCH_REQ_XCOMP_PERM, XFEATURE_XTILEDATA): Linux ≥ 5.16 grants tile data.
    let ret: i64;
    // SAFETY: a plain system call with integer arguments; it only changes this process's
    // permission to use AMX state.
    unsafe {
        asm!("syscall", inlateout("rax") 158i64 => ret, in("rdi") 0x1023i64, in("rsi") 18i64,
             lateout("rcx") _, lateout("r11") _, options(nostack));
    }
    ret == 0
}

#[repr(C, align(64))]
struct TileConfig([u8; 64]);

/// Palette 1; tiles 0–6 are 16 rows × 64 bytes (C: 0–2, A: 3–4, B: 5–6).
static CONFIG: TileConfig = {
    let mut c = [0u8; 64];
    c[0] = 1;
    let mut t = 0;
    while t < 7 {
        c[16 + 2 * t] = 64;
        c[48 + t] = 16;
        t += 1;
    }
    TileConfig(c)
};

/// Runs `f` with the tile configuration loaded on this thread, releasing it after.
pub fn with_tiles<R>(f: impl FnOnce() -> R) -> R {
    assert!(available(), "AMX used without being available");
    // SAFETY: AMX is available and permitted; CONFIG is a valid 64-byte-aligned palette-1 config.
    unsafe { asm!("ldtilecfg [{}]", in(reg) CONFIG.0.as_ptr(), options(nostack)) };
    let r = f();
    // SAFETY: as above.
    unsafe { asm!("tilerelease", options(nostack)) };
    r
}

/// How many limbs each operand has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Limbs {
    /// ≤ 8-bit data and weights.
    One,
    /// Two-limb data, one-limb weights.
    TwoByOne,
    /// One-limb data, two-limb weights.
    OneByTwo,
    /// Two limbs each.
    Two,
}

struct Group {
    /// Channels of this group (the last may have fewer than conv_units).
    cg: usize,
    /// High (signed) and low (unsigned) limb planes: padded rows × padded cols × cg, plus tail slack.
    hi: Vec<i8>,
    lo: Vec<u8>,
    /// 64-byte chunks per kernel row: ⌈K·cg / 64⌉.
    chunks: usize,
    /// Packed weight tiles [filter tile][ky][chunk][16 × 64 bytes], high and low limbs.
    wh: Vec<i8>,
    wl: Vec<u8>,
}

/// One layer prepared for AMX: limb planes of each input group and packed weights.
pub struct Layer {
    k: usize,
    w: usize,
    wp: usize,
    f: usize,
    limbs: Limbs,
    groups: Vec<Group>,
}

impl Layer {
    /// Prepares a layer: `weights` [F][C][K][K], input `x`, `units` channels per group.
    pub fn new(
        x: &QTensor,
        weights: &[i64],
        f: usize,
        k: usize,
        units: usize,
        data_bits: u32,
        weight_bits: u32,
    ) -> Layer {
        assert!(super::amx_supports(data_bits, weight_bits));
        let limbs = match (data_bits > 8, weight_bits > 8) {
            (false, false) => Limbs::One,
            (true, false) => Limbs::TwoByOne,
            (false, true) => Limbs::OneByTwo,
            (true, true) => Limbs::Two,
        };
        let (h, w, c) = (x.h, x.w, x.c);
        let p = (k - 1) / 2;
        let (hp, wp) = (h + k - 1, w + k - 1);
        let ntx = w.div_ceil(16);
        let ntf = f.div_ceil(16);
        let x_two = data_bits > 8;
        let w_two = weight_bits > 8;
        let split = |v: i64, two: bool| -> (i8, u8) {
            if two {
                ((v >> 8) as i8, (v & 0xff) as u8)
            } else {
                (v as i8, 0)
            }
        };
        let groups = (0..c.div_ceil(units))
            .map(|g| {
                let c0 = g * units;
                let cg = units.min(c - c0);
                let chunks = (k * cg).div_ceil(64);
                // Largest byte a tile row reads: last padded row, last pixel tile, last chunk.
                let len = ((hp - 1) * wp + (ntx - 1) * 16 + 15) * cg + chunks * 64;
                let mut hi = vec![0i8; len];
                let mut lo = vec![0u8; len];
                for y in 0..h {
                    for xx in 0..w {
                        let src = (y * w + xx) * c + c0;
                        let dst = ((y + p) * wp + xx + p) * cg;
                        for ci in 0..cg {
                            let (a, b) = split(x.data[src + ci] as i64, x_two);
                            hi[dst + ci] = a;
                            lo[dst + ci] = b;
                        }
                    }
                }
                let tile = 16 * 64;
                let mut wh = vec![0i8; ntf * k * chunks * tile];
                let mut wl = vec![0u8; ntf * k * chunks * tile];
                for nt in 0..ntf {
                    for ky in 0..k {
                        for j in 0..chunks {
                            let base = ((nt * k + ky) * chunks + j) * tile;
                            for r in 0..16 {
                                for n in 0..16 {
                                    let fi = nt * 16 + n;
                                    if fi >= f {
                                        continue;
                                    }
                                    for i in 0..4 {
                                        let kk = j * 64 + 4 * r + i;
                                        if kk >= k * cg {
                                            continue;
                                        }
                                        let (kx, ci) = (kk / cg, kk % cg);
                                        let v = weights[((fi * c + c0 + ci) * k + ky) * k + kx];
                                        let (a, b) = split(v, w_two);
                                        wh[base + r * 64 + 4 * n + i] = a;
                                        wl[base + r * 64 + 4 * n + i] = b;
                                    }
                                }
                            }
                        }
                    }
                }
                Group {
                    cg,
                    hi,
                    lo,
                    chunks,
                    wh,
                    wl,
                }
            })
            .collect();
        Layer {
            k,
            w,
            wp,
            f,
            limbs,
            groups,
        }
    }

    pub fn groups(&self) -> usize {
        self.groups.len()
    }

    /// Exact sums of group `g` for every pixel of output row `y`: `out` is W × F.
    /// Must run inside [`with_tiles`].
    pub fn row_sums(&self, g: usize, y: usize, out: &mut [i64]) {
        let gr = &self.groups[g];
        let (k, w, f, cg) = (self.k, self.w, self.f, gr.cg);
        assert_eq!(out.len(), w * f);
        let ntf = f.div_ceil(16);
        let tile = 16 * 64;
        let mut c = [[0i32; 256]; 3];
        let mut wide = [[0i64; 256]; 3];
        for xt in 0..w.div_ceil(16) {
            let x0 = xt * 16;
            for nt in 0..ntf {
                for a in wide.iter_mut() {
                    a.fill(0);
                }
                // SAFETY: tiles are configured (with_tiles); every A load reads rows
                // x0..x0+15 of padded rows y..y+K−1 up to chunk end, inside `hi`/`lo` by
                // construction of their length; B loads read one packed 1 KiB tile.
                unsafe {
                    asm!(
                        "tilezero tmm0",
                        "tilezero tmm1",
                        "tilezero tmm2",
                        options(nostack)
                    );
                    let mut steps = 0;
                    for ky in 0..k {
                        let arow = ((y + ky) * self.wp + x0) * cg;
                        for j in 0..gr.chunks {
                            let a_off = arow + j * 64;
                            debug_assert!(a_off + 15 * cg + 64 <= gr.hi.len());
                            let b_off = ((nt * k + ky) * gr.chunks + j) * tile;
                            let ah = gr.hi.as_ptr().add(a_off);
                            let al = gr.lo.as_ptr().add(a_off);
                            let bh = gr.wh.as_ptr().add(b_off);
                            let bl = gr.wl.as_ptr().add(b_off);
                            asm!("tileloadd tmm3, [{p} + {s}*1]", p = in(reg) ah, s = in(reg) cg, options(nostack));
                            asm!("tileloadd tmm5, [{p} + {s}*1]", p = in(reg) bh, s = in(reg) 64usize, options(nostack));
                            match self.limbs {
                                Limbs::One => asm!("tdpbssd tmm0, tmm3, tmm5", options(nostack)),
                                Limbs::TwoByOne => {
                                    asm!("tileloadd tmm4, [{p} + {s}*1]", p = in(reg) al, s = in(reg) cg, options(nostack));
                                    asm!(
                                        "tdpbssd tmm0, tmm3, tmm5",
                                        "tdpbusd tmm1, tmm4, tmm5",
                                        options(nostack)
                                    );
                                }
                                Limbs::OneByTwo => {
                                    asm!("tileloadd tmm6, [{p} + {s}*1]", p = in(reg) bl, s = in(reg) 64usize, options(nostack));
                                    asm!(
                                        "tdpbssd tmm0, tmm3, tmm5",
                                        "tdpbsud tmm1, tmm3, tmm6",
                                        options(nostack)
                                    );
                                }
                                Limbs::Two => {
                                    asm!("tileloadd tmm4, [{p} + {s}*1]", p = in(reg) al, s = in(reg) cg, options(nostack));
                                    asm!("tileloadd tmm6, [{p} + {s}*1]", p = in(reg) bl, s = in(reg) 64usize, options(nostack));
                                    asm!(
                                        "tdpbssd tmm0, tmm3, tmm5",
                                        "tdpbsud tmm1, tmm3, tmm6",
                                        "tdpbusd tmm1, tmm4, tmm5",
                                        "tdpbuud tmm2, tmm4, tmm6",
                                        options(nostack)
                                    );
                                }
                            }
                            steps += 1;
                            if steps == FLUSH_STEPS {
                                steps = 0;
                                store(&mut c);
                                for (wa, ca) in wide.iter_mut().zip(&c) {
                                    for (a, b) in wa.iter_mut().zip(ca) {
                                        *a += *b as i64;
                                    }
                                }
                                asm!(
                                    "tilezero tmm0",
                                    "tilezero tmm1",
                                    "tilezero tmm2",
                                    options(nostack)
                                );
                            }
                        }
                    }
                    store(&mut c);
                }
                for (wa, ca) in wide.iter_mut().zip(&c) {
                    for (a, b) in wa.iter_mut().zip(ca) {
                        *a += *b as i64;
                    }
                }
                let (s0, s1) = match self.limbs {
                    Limbs::One => (0, 0),
                    Limbs::TwoByOne | Limbs::OneByTwo => (8, 0),
                    Limbs::Two => (16, 8),
                };
                for m in 0..16.min(w - x0) {
                    let o = &mut out[(x0 + m) * f..(x0 + m + 1) * f];
                    for n in 0..16.min(f - nt * 16) {
                        let i = m * 16 + n;
                        o[nt * 16 + n] = (wide[0][i] << s0) + (wide[1][i] << s1) + wide[2][i];
                    }
                }
            }
        }
    }
}

/// Stores the three accumulator tiles (16 × 16 i32 each).
///
/// # Safety
/// Tiles are configured.
#[inline(always)]
unsafe fn store(c: &mut [[i32; 256]; 3]) {
    asm!("tilestored [{p} + {s}*1], tmm0", p = in(reg) c[0].as_mut_ptr(), s = in(reg) 64usize, options(nostack));
    asm!("tilestored [{p} + {s}*1], tmm1", p = in(reg) c[1].as_mut_ptr(), s = in(reg) 64usize, options(nostack));
    asm!("tilestored [{p} + {s}*1], tmm2", p = in(reg) c[2].as_mut_ptr(), s = in(reg) 64usize, options(nostack));
}
