//! The integer operations of the hardware: fitting a value into a register of a given
//! width (wrap or saturate), and requantization (rounding shift, saturation to the
//! feature-map word, ReLU). Shared by the reference and the fast path so both apply the
//! same rule.

use crate::config::{Overflow, Rounding};

/// Smallest and largest value of a signed `width`-bit register (1 ≤ width ≤ 64).
#[inline]
pub fn limits(width: u32) -> (i64, i64) {
    debug_assert!((1..=64).contains(&width));
    let max = if width >= 64 {
        i64::MAX
    } else {
        (1i64 << (width - 1)) - 1
    };
    (-max - 1, max)
}

/// Puts an exact value into a signed `width`-bit register: two's-complement wrap
/// (keep the low `width` bits) or clamp.
#[inline]
pub fn fit(v: i128, width: u32, ov: Overflow) -> i64 {
    match ov {
        Overflow::Wrap => {
            let sh = 128 - width;
            ((v << sh) >> sh) as i64
        }
        Overflow::Saturate => {
            let (lo, hi) = limits(width);
            v.clamp(lo as i128, hi as i128) as i64
        }
    }
}

/// [`fit`] for a value already held in an i64 (the common case; no 128-bit arithmetic).
#[inline]
pub fn fit64(v: i64, width: u32, ov: Overflow) -> i64 {
    if width >= 64 {
        return v;
    }
    match ov {
        Overflow::Wrap => {
            let sh = 64 - width;
            (v << sh) >> sh
        }
        Overflow::Saturate => {
            let (lo, hi) = limits(width);
            v.clamp(lo, hi)
        }
    }
}

/// a + b fitted into `width` bits, exactly (the adder is one bit wider than its register).
#[inline]
pub fn add_fit(a: i64, b: i64, width: u32, ov: Overflow) -> i64 {
    match a.checked_add(b) {
        Some(v) => fit64(v, width, ov),
        None => fit(a as i128 + b as i128, width, ov),
    }
}

/// v / 2^s with the configured rounding, exactly (any s ≥ 0, any i64 v).
#[inline]
pub fn round_shift(v: i64, s: u32, r: Rounding) -> i64 {
    if s == 0 {
        return v;
    }
    if s >= 62 {
        // Wide shifts in i128 (|v| < 2^63, so beyond 100 bits the result no longer changes).
        let s = s.min(100);
        let v = v as i128;
        let q = v >> s;
        let rem = v & ((1i128 << s) - 1);
        let half = 1i128 << (s - 1);
        return (match r {
            Rounding::Truncate => q,
            Rounding::HalfUp => q + (rem >= half) as i128,
            Rounding::HalfEven => q + (rem > half || (rem == half && (q & 1) == 1)) as i128,
        }) as i64;
    }
    let q = v >> s;
    match r {
        Rounding::Truncate => q,
        // floor((v + 2^(s−1)) / 2^s) without the overflowing add: carry in bit s−1.
        Rounding::HalfUp => q + ((v >> (s - 1)) & 1),
        Rounding::HalfEven => {
            let rem = v & ((1i64 << s) - 1);
            let half = 1i64 << (s - 1);
            if rem > half || (rem == half && (q & 1) == 1) {
                q + 1
            } else {
                q
            }
        }
    }
}

/// The requantization lane: the accumulator (at `shift` more fractional bits than the
/// output) rounded to the output's fractional bits, ReLU when the layer has one, then
/// saturated to `data_bits`. Returns the output word and whether saturation changed it.
/// A negative `shift` (output with more fractional bits than the products) shifts left.
#[inline]
pub fn requantize(acc: i64, shift: i32, r: Rounding, data_bits: u32, relu: bool) -> (i32, bool) {
    let (lo, hi) = limits(data_bits);
    if shift >= 0 {
        let mut v = round_shift(acc, shift as u32, r);
        if relu && v < 0 {
            v = 0;
        }
        let c = v.clamp(lo, hi);
        return (c as i32, c != v);
    }
    let s = (-shift).min(64) as u32;
    let mut v = (acc as i128) << s;
    if relu && v < 0 {
        v = 0;
    }
    let c = v.clamp(lo as i128, hi as i128);
    (c as i32, c != v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit64_and_add_fit_agree_with_fit() {
        for &v in &[0i64, 1, -1, 127, 128, -129, 1 << 40, i64::MAX, i64::MIN] {
            for w in [2u32, 8, 17, 48, 63, 64] {
                for ov in [Overflow::Wrap, Overflow::Saturate] {
                    assert_eq!(fit64(v, w, ov), fit(v as i128, w, ov));
                    for &b in &[0i64, 1, -1, i64::MAX, i64::MIN] {
                        assert_eq!(add_fit(v, b, w, ov), fit(v as i128 + b as i128, w, ov));
                    }
                }
            }
        }
    }

    #[test]
    fn fit_wraps_and_saturates() {
        assert_eq!(fit(127, 8, Overflow::Wrap), 127);
        assert_eq!(fit(128, 8, Overflow::Wrap), -128);
        assert_eq!(fit(-129, 8, Overflow::Wrap), 127);
        assert_eq!(fit(300, 8, Overflow::Saturate), 127);
        assert_eq!(fit(-300, 8, Overflow::Saturate), -128);
        assert_eq!(fit(i64::MAX as i128 + 1, 64, Overflow::Wrap), i64::MIN);
        assert_eq!(fit(i64::MAX as i128 + 1, 64, Overflow::Saturate), i64::MAX);
    }

    fn exact(v: i64, s: u32, r: Rounding) -> i64 {
        // Reference by rational arithmetic in i128.
        let d = 1i128 << s;
        let v = v as i128;
        assert!(s < 120);
        let fl = v.div_euclid(d);
        let rem = v.rem_euclid(d);
        (match r {
            Rounding::Truncate => fl,
            Rounding::HalfUp => {
                if 2 * rem >= d {
                    fl + 1
                } else {
                    fl
                }
            }
            Rounding::HalfEven => {
                if 2 * rem > d || (2 * rem == d && fl % 2 != 0) {
                    fl + 1
                } else {
                    fl
                }
            }
        }) as i64
    }

    #[test]
    fn rounding_modes_match_rational_definition() {
        let vals = [
            0i64,
            1,
            -1,
            2,
            -2,
            3,
            -3,
            5,
            -5,
            6,
            -6,
            7,
            -7,
            8,
            -8,
            12,
            -12,
            1 << 40,
            -(1 << 40) - 1,
            i64::MAX,
            i64::MIN,
        ];
        for &v in &vals {
            for s in [1u32, 2, 3, 4, 17, 40, 61, 62, 63, 64, 90] {
                for r in [Rounding::Truncate, Rounding::HalfUp, Rounding::HalfEven] {
                    assert_eq!(round_shift(v, s, r), exact(v, s, r), "v={v} s={s} {r:?}");
                }
            }
        }
        // Ties: 2.5 → 3 (half up), 2 (half even); −2.5 → −2 (half up), −2 (half even).
        assert_eq!(round_shift(5, 1, Rounding::HalfUp), 3);
        assert_eq!(round_shift(5, 1, Rounding::HalfEven), 2);
        assert_eq!(round_shift(-5, 1, Rounding::HalfUp), -2);
        assert_eq!(round_shift(-5, 1, Rounding::HalfEven), -2);
        assert_eq!(round_shift(-5, 1, Rounding::Truncate), -3);
    }

    #[test]
    fn requantize_saturates_and_relus() {
        assert_eq!(
            requantize(1 << 20, 4, Rounding::HalfUp, 16, true),
            (32767, true)
        );
        assert_eq!(
            requantize(-(1 << 20), 4, Rounding::HalfUp, 16, false),
            (-32768, true)
        );
        assert_eq!(
            requantize(-(1 << 20), 4, Rounding::HalfUp, 16, true),
            (0, false)
        );
        assert_eq!(requantize(3, -2, Rounding::Truncate, 8, false), (12, false));
        assert_eq!(
            requantize(100, -2, Rounding::Truncate, 8, false),
            (127, true)
        );
    }
}
