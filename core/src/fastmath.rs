//! `exp` and `ln` for the hot loops (the E-step's responsibilities), written
//! so the compiler vectorises them: no branches, no table look-ups, no calls
//! — SSE2/AVX2 natively, `simd128` in the page (where `f64::exp` is a
//! software routine called per element).
//!
//! **exp** (Cody–Waite range reduction + Taylor polynomial): `x = n ln 2 + r`
//! with `n = round(x / ln 2)`, `|r| ≤ ln 2 / 2`, `ln 2` split in a high part
//! exact in 32 bits and a low part, so `r` is exact to an ulp; `e^r` by its
//! Taylor series to degree 13, whose truncation error is below
//! `(ln 2/2)^14 / 14! · e^(ln 2/2) < 4.4e-18` relative, evaluated by
//! Estrin's scheme (short dependency chains); `2^n` by building the
//! exponent bits. What remains is the rounding of the ~16 operations:
//! below 3e-15 relative (test: `fast_exp_is_within_its_bound`, measured
//! ≤ 2.3e-16, one ulp, on a dense grid). Valid for `x ∈ [−708, 709]` (the normal
//! range of the result); below, it returns 0 — the E-step only asks in
//! `[−40, 0]`.
//!
//! **ln** (`x = 2^e m`, `m ∈ [√½, √2)`, `ln m = 2 atanh s`, `s = (m−1)/(m+1)`,
//! `|s| ≤ 0.1716`): the odd series of `atanh` to `s^21`, truncation below
//! `0.1716^22/23 · 1/(1 − s²) < 6e-19` relative to `ln m`'s scale; valid for
//! positive normal `x` (measured ≤ 2.3e-16 over `[1e-300, 1e300]`).

use wide::f64x4;

const LN2_HI: f64 = 0.693_147_180_369_123_8; // 32 significant bits: n·LN2_HI is exact
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// 1.5 · 2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// `e^x` (see the module notes for the error bound and the range).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    exp_with::<false>(x)
}

/// [`exp`] with its multiply-adds fused (`FUSED`): for code compiled for
/// FMA, where each is one instruction and one rounding instead of two
/// (within the same bound; not bit for bit [`exp`]). Without FMA in the
/// compiled code a fused multiply-add is a slow library call.
#[inline(always)]
pub fn exp_with<const FUSED: bool>(x: f64) -> f64 {
    // Clamp into the normal range (branch-free: min/max); the mask below
    // sends what was under it to 0.
    let scaled = exp_in_range_with::<FUSED>(x.clamp(-708.0, 709.0));
    if x < -708.0 {
        0.0
    } else {
        scaled
    }
}

/// [`exp`] of an `x` the caller knows to be in `[−708, 709]`, bit for bit
/// [`exp`] there: without its clamp and mask, two to four fewer operations
/// an element for the loops that already bound their arguments (the
/// E-step's shifted log densities, in `[−40, 0]`). Outside, meaningless.
#[inline(always)]
pub fn exp_in_range(x: f64) -> f64 {
    exp_in_range_with::<false>(x)
}

/// [`exp_in_range`], its multiply-adds fused or not as [`exp_with`].
#[inline(always)]
pub fn exp_in_range_with<const FUSED: bool>(x: f64) -> f64 {
    let madd = |a: f64, b: f64, c: f64| if FUSED { a.mul_add(b, c) } else { a * b + c };
    let t = madd(x, LOG2_E, ROUND);
    let n = t - ROUND;
    let r = madd(-n, LN2_LO, madd(-n, LN2_HI, x));
    // Taylor to r^13 (1/k! as literals) by Estrin's scheme: pairs, then
    // pairs of pairs with r², r⁴, r⁸ — a dependency chain of 8 operations
    // instead of Horner's 26, so consecutive elements overlap in the
    // pipelines (the loops that call this are latency-bound otherwise).
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let b0 = 1.0 + r;
    let b1 = madd(r, 1.0 / 6.0, 0.5);
    let b2 = madd(r, 1.0 / 120.0, 1.0 / 24.0);
    let b3 = madd(r, 1.0 / 5_040.0, 1.0 / 720.0);
    let b4 = madd(r, 1.0 / 362_880.0, 1.0 / 40_320.0);
    let b5 = madd(r, 1.0 / 39_916_800.0, 1.0 / 3_628_800.0);
    let b6 = madd(r, 1.0 / 6_227_020_800.0, 1.0 / 479_001_600.0);
    let c0 = madd(r2, b1, b0);
    let c1 = madd(r2, b3, b2);
    let c2 = madd(r2, b5, b4);
    let d0 = madd(r4, c1, c0);
    let d1 = madd(r4, b6, c2);
    let p = madd(r8, d1, d0);
    // 2^n from the exponent bits: n sits in t's low bits (two's complement
    // in the 52-bit field); adding the bias and shifting builds 2^n.
    let bits = (t.to_bits().wrapping_add(1023) & 0x7ff) << 52;
    p * f64::from_bits(bits)
}

/// `ln x` for positive normal `x` (see the module notes).
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    let bits = x.to_bits();
    // x = 2^e · m with m ∈ [1, 2); then move m into [√½, √2).
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let big = m > std::f64::consts::SQRT_2;
    m = if big { m * 0.5 } else { m };
    e += i64::from(big);
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    // 2 atanh s = 2 (s + s³/3 + … + s²¹/21).
    let mut q = 1.0 / 21.0;
    q = q * s2 + 1.0 / 19.0;
    q = q * s2 + 1.0 / 17.0;
    q = q * s2 + 1.0 / 15.0;
    q = q * s2 + 1.0 / 13.0;
    q = q * s2 + 1.0 / 11.0;
    q = q * s2 + 1.0 / 9.0;
    q = q * s2 + 1.0 / 7.0;
    q = q * s2 + 1.0 / 5.0;
    q = q * s2 + 1.0 / 3.0;
    q = q * s2 + 1.0;
    let e = e as f64;
    e * LN2_HI + (2.0 * s * q + e * LN2_LO)
}

/// `e^x` of every element, in place.
pub fn exp_in_place(values: &mut [f64]) {
    for v in values {
        *v = exp(*v);
    }
}

/// `Σ aᵢbᵢ` over the common length with four running sums: a strict-order
/// sum is one add's latency per element and does not vectorise.
#[inline(always)]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    // The four sums as one explicit 4-lane vector: left to itself the
    // compiler vectorised across chunks and shuffled the lanes apart.
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let lanes = |x: &[f64]| f64x4::new([x[0], x[1], x[2], x[3]]);
    let mut acc = f64x4::ZERO;
    for (x, y) in ca.zip(cb) {
        acc += lanes(x) * lanes(y);
    }
    let acc = acc.to_array();
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}
