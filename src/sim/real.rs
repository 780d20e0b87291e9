//! The floating-point type of the fast engine (docs/model.md section 5 in f32 or f64) and the
//! elementary functions it needs, written so that a loop over lanes vectorises: no branches (only
//! selects) and every multiply-add fused ([`Real::mul_add`]), so that the SIMD and the scalar code
//! give bit-identical results on every CPU: one rounding per multiply-add, whether an FMA
//! instruction computes it or, on an x86-64 CPU without FMA (the only library call left, and a
//! slow one), libm's `fmaf`/`fma`.
//!
//! Accuracy (measured by the tests below against the f64 standard library over dense grids):
//!
//! | function | f32 | f64 |
//! |---|---|---|
//! | `tanh` | 4.1e-7 absolute | 3.3e-16 absolute |
//! | `atan2` | 2.8e-7 rad | 4.4e-16 rad |
//! | `sin`, `cos` on [-pi, pi] | 7.6e-8 | 2.2e-16 |
//!
//! The f64 functions are within a few ulp. The f32 ones are within a few ulp of 1 too, which is
//! below the rounding that f32 itself puts on a 20-term MLP sum (about 1e-6 of its terms).

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A lane value of the fast engine: `f32` or `f64`.
pub trait Real:
    Copy
    + Send
    + Sync
    + PartialOrd
    + Default
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// pi rounded to this type.
    const PI: Self;
    /// 2 pi rounded to this type.
    const TWO_PI: Self;
    /// 1 / (2 pi).
    const INV_TWO_PI: Self;
    /// pi / 2.
    const HALF_PI: Self;
    /// 2 / pi.
    const TWO_OVER_PI: Self;
    /// pi / 4 rounded to this type.
    const QUARTER_PI: Self;
    /// pi / 4 minus [`Real::QUARTER_PI`], the part that the rounding lost.
    const QUARTER_PI_LOW: Self;
    /// pi / 2 split in three parts for an exact argument reduction (Cody and Waite).
    const HALF_PI_PARTS: [Self; 3];
    /// Adding then subtracting this rounds to the nearest integer (1.5 * 2^mantissa bits).
    const ROUNDING_MAGIC: Self;
    /// Above this ratio `min / max` the arctangent is reduced around pi / 4.
    const ATAN_SPLIT: Self;

    /// Converts from f64 (rounding to nearest).
    fn from_f64(v: f64) -> Self;
    /// Converts to f64 (exact).
    fn to_f64(self) -> f64;
    /// Correctly rounded square root (one instruction).
    fn sqrt(self) -> Self;
    /// `self * a + b` with one rounding (IEEE fused multiply-add): one instruction where the CPU
    /// has FMA, a correctly rounded library call where it does not, so the same bits either way.
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// `self` where `keep`, else +0, by a bit mask: exact, and a form that the loop vectoriser
    /// keeps as a vector AND (a plain `if` on two arrays' values can become a per-lane branch or
    /// a load through a selected pointer, which does not vectorise).
    fn masked(self, keep: bool) -> Self;
    /// The bitwise OR of two values: with [`Real::masked`], picks the one unmasked value of several.
    fn or_bits(self, other: Self) -> Self;
    /// Hyperbolic tangent, accurate to the type (see the module table).
    fn tanh(self) -> Self;
    /// Arctangent of `t` for `-(1 - split) / (1 + split) <= t <= split`: the reduced argument.
    fn atan_reduced(t: Self) -> Self;
    /// `(sin r, cos r)` for `|r| <= pi / 4`.
    fn sin_cos_reduced(r: Self) -> (Self, Self);
}

/// `if a < b { a } else { b }`: one `minps`/`minpd` instruction (NaN never reaches the engine).
#[inline(always)]
pub fn min<R: Real>(a: R, b: R) -> R {
    if a < b {
        a
    } else {
        b
    }
}

/// `if a > b { a } else { b }`: one `maxps`/`maxpd` instruction.
#[inline(always)]
pub fn max<R: Real>(a: R, b: R) -> R {
    if a > b {
        a
    } else {
        b
    }
}

/// `v` clamped into `[lo, hi]`.
#[inline(always)]
pub fn clamp<R: Real>(v: R, lo: R, hi: R) -> R {
    max(min(v, hi), lo)
}

/// Absolute value.
#[inline(always)]
pub fn abs<R: Real>(v: R) -> R {
    if v < R::ZERO {
        -v
    } else {
        v
    }
}

/// Nearest integer (ties to even) for `|v| < 2^(mantissa bits - 1)`, by the magic-number trick.
#[inline(always)]
pub fn round<R: Real>(v: R) -> R {
    (v + R::ROUNDING_MAGIC) - R::ROUNDING_MAGIC
}

/// `wrap(a)` of docs/model.md: `a` mapped to (-pi, pi]. Exact `a - 2 pi k` for the `k` that lands in
/// range; for `a` in (-2 pi, 2 pi) it is the same operation as a single `+- 2 pi` correction.
#[inline(always)]
pub fn wrap<R: Real>(a: R) -> R {
    let r = a - round(a * R::INV_TWO_PI) * R::TWO_PI;
    let r = if r > R::PI { r - R::TWO_PI } else { r };
    if r <= -R::PI {
        r + R::TWO_PI
    } else {
        r
    }
}

/// `if pick { a } else { b }` by bit masks (exact), a form that always vectorises.
#[inline(always)]
pub fn select<R: Real>(pick: bool, a: R, b: R) -> R {
    a.masked(pick).or_bits(b.masked(!pick))
}

/// `wrap(a)` for `a` in (-2 pi, 2 pi], the difference of two wrapped angles: one correction
/// (at most one of the two applies). By [`select`]: as plain `if`s, in a short loop over lanes,
/// LLVM made it a per-lane branch.
#[inline(always)]
pub fn wrap_difference<R: Real>(a: R) -> R {
    let a = select(a > R::PI, a - R::TWO_PI, a);
    select(a <= -R::PI, a + R::TWO_PI, a)
}

/// `atan2(dy, dx)` and `atan2(-dy, -dx)` (the bearing from i to j and from j to i) with one
/// shared core. Zeros count as positive zeros, as the reference's `y_j - y_i` is `+0` when the
/// coordinates are equal: `atan2(0, 0) = 0` both ways and `atan2(0, -1) = pi`.
#[inline(always)]
pub fn atan2_pair<R: Real>(dy: R, dx: R) -> (R, R) {
    let ax = abs(dx);
    let ay = abs(dy);
    let big = max(ax, ay);
    let small = min(ax, ay);
    // Ratio small / big in [0, 1]; above the split use atan(r) = pi/4 + atan((r - 1) / (r + 1)).
    let near_diagonal = small > R::ATAN_SPLIT * big;
    let num = if near_diagonal { small - big } else { small };
    let den = if near_diagonal { small + big } else { big };
    let den = if den == R::ZERO { R::ONE } else { den };
    let reduced = R::atan_reduced(num / den);
    let base = if near_diagonal { R::QUARTER_PI + (reduced + R::QUARTER_PI_LOW) } else { reduced };
    let first_octant = if ay > ax { R::HALF_PI - base } else { base };
    let forward = quadrant(first_octant, dx < R::ZERO, dy < R::ZERO);
    let backward = quadrant(first_octant, dx > R::ZERO, dy > R::ZERO);
    (forward, backward)
}

/// Places an angle of [0, pi/2] in the quadrant given by the signs of x and y.
#[inline(always)]
fn quadrant<R: Real>(angle: R, x_negative: bool, y_negative: bool) -> R {
    let a = if x_negative { R::PI - angle } else { angle };
    if y_negative {
        -a
    } else {
        a
    }
}

/// `atan2(y, x)` with the conventions of [`atan2_pair`] (the engine only needs pairs).
#[cfg(test)]
pub fn atan2<R: Real>(y: R, x: R) -> R {
    atan2_pair(y, x).0
}

/// `(sin a, cos a)` for `a` in [-pi, pi] (a wrapped heading).
#[inline(always)]
pub fn sin_cos<R: Real>(a: R) -> (R, R) {
    let q = round(a * R::TWO_OVER_PI); // -2 ..= 2
    let [p1, p2, p3] = R::HALF_PI_PARTS;
    let r = ((a - q * p1) - q * p2) - q * p3;
    let (s, c) = R::sin_cos_reduced(r);
    let odd = q == R::ONE || q == -R::ONE;
    let (s, c) = if odd { (c, s) } else { (s, c) };
    // a = q pi/2 + r: sin is negative for q in {-2, -1, 2}, cos for q in {-2, 1, 2}.
    let two = R::ONE + R::ONE;
    let sin = if q <= -R::ONE || q >= two { -s } else { s };
    let cos = if q >= R::ONE || q <= -two { -c } else { c };
    (sin, cos)
}

impl Real for f32 {
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    const PI: f32 = std::f32::consts::PI;
    const TWO_PI: f32 = std::f32::consts::TAU;
    const INV_TWO_PI: f32 = (1.0 / std::f64::consts::TAU) as f32;
    const HALF_PI: f32 = std::f32::consts::FRAC_PI_2;
    const TWO_OVER_PI: f32 = std::f32::consts::FRAC_2_PI;
    const QUARTER_PI: f32 = std::f32::consts::FRAC_PI_4;
    const QUARTER_PI_LOW: f32 =
        (std::f64::consts::FRAC_PI_4 - std::f32::consts::FRAC_PI_4 as f64) as f32;
    // Cephes sinf.c (pi/4 split, doubled): the first two parts have few bits, so q * part is
    // exact for |q| <= 2.
    const HALF_PI_PARTS: [f32; 3] = [1.5703125, 4.837_513e-4, 7.549_79e-8];
    const ROUNDING_MAGIC: f32 = 12_582_912.0; // 1.5 * 2^23
    const ATAN_SPLIT: f32 = 0.414_213_57; // tan(pi/8)

    #[inline(always)]
    fn from_f64(v: f64) -> f32 {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn mul_add(self, a: f32, b: f32) -> f32 {
        f32::mul_add(self, a, b)
    }
    #[inline(always)]
    fn masked(self, keep: bool) -> f32 {
        f32::from_bits(self.to_bits() & (keep as u32).wrapping_neg())
    }
    #[inline(always)]
    fn or_bits(self, other: f32) -> f32 {
        f32::from_bits(self.to_bits() | other.to_bits())
    }

    /// Rational approximation of degree 13/6 on [-7.9, 7.9] (the one of Eigen's
    /// `generic_fast_tanh_float`); beyond, its value at +-7.9 (within 3e-7 of +-1).
    #[inline(always)]
    fn tanh(self) -> f32 {
        const CLAMP: f32 = 7.905_311;
        let x = clamp(self, -CLAMP, CLAMP);
        let x2 = x * x;
        let p = x2.mul_add(-2.760_768_5e-16, 2.000_188e-13);
        let p = x2.mul_add(p, -8.604_672e-11);
        let p = x2.mul_add(p, 5.122_297e-8);
        let p = x2.mul_add(p, 1.485_722_4e-5);
        let p = x2.mul_add(p, 6.372_619_3e-4);
        let p = x2.mul_add(p, 4.893_524_6e-3);
        let p = x * p;
        let q = x2.mul_add(1.198_258_4e-6, 1.185_347_1e-4);
        let q = x2.mul_add(q, 2.268_434_6e-3);
        let q = x2.mul_add(q, 4.893_525e-3);
        p / q
    }

    /// Cephes atanf.c: `t + t^3 P(t^2)` on |t| <= tan(pi/8).
    #[inline(always)]
    fn atan_reduced(t: f32) -> f32 {
        let z = t * t;
        let p = z.mul_add(8.053_744_5e-2, -1.387_768_6e-1);
        let p = z.mul_add(p, 1.997_771_1e-1);
        let p = z.mul_add(p, -3.333_295e-1);
        t + t * z * p
    }

    /// Cephes sinf.c and cosf.c on |r| <= pi/4.
    #[inline(always)]
    fn sin_cos_reduced(r: f32) -> (f32, f32) {
        let z = r * r;
        let s = z.mul_add(-1.951_529_6e-4, 8.332_161e-3);
        let s = z.mul_add(s, -1.666_665_5e-1);
        let sin = r + r * z * s;
        let c = z.mul_add(2.443_315_7e-5, -1.388_731_6e-3);
        let c = z.mul_add(c, 4.166_664_6e-2);
        let cos = (z * z * c - 0.5 * z) + 1.0;
        (sin, cos)
    }
}

impl Real for f64 {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    const PI: f64 = std::f64::consts::PI;
    const TWO_PI: f64 = std::f64::consts::TAU;
    const INV_TWO_PI: f64 = 1.0 / std::f64::consts::TAU;
    const HALF_PI: f64 = std::f64::consts::FRAC_PI_2;
    const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
    const QUARTER_PI: f64 = std::f64::consts::FRAC_PI_4;
    const QUARTER_PI_LOW: f64 = 3.061_616_997_868_383e-17; // pi/4 - f64(pi/4)
                                                           // Cephes sin.c (pi/4 split, doubled).
    const HALF_PI_PARTS: [f64; 3] =
        [1.570_796_251_296_997, 7.549_789_415_861_596e-8, 5.390_302_858_158_119e-15];
    const ROUNDING_MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    const ATAN_SPLIT: f64 = 0.66;

    #[inline(always)]
    fn from_f64(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn mul_add(self, a: f64, b: f64) -> f64 {
        f64::mul_add(self, a, b)
    }
    #[inline(always)]
    fn masked(self, keep: bool) -> f64 {
        f64::from_bits(self.to_bits() & (keep as u64).wrapping_neg())
    }
    #[inline(always)]
    fn or_bits(self, other: f64) -> f64 {
        f64::from_bits(self.to_bits() | other.to_bits())
    }

    /// `sign(x) (1 - e) / (1 + e)` with `e = exp(-2|x|)`; the absolute error stays at a few ulp
    /// of 1 also near 0, which is what the engine needs (it sums tanh values).
    #[inline(always)]
    fn tanh(self) -> f64 {
        // tanh(19.1) rounds to 1 in f64; the clamp keeps exp's scale a normal number.
        let a = min(abs(self), 20.0);
        let e = exp_non_positive(-2.0 * a);
        let t = (1.0 - e) / (1.0 + e);
        if self < 0.0 {
            -t
        } else {
            t
        }
    }

    /// Cephes atan.c: `t + t^3 P(t^2) / Q(t^2)` on -0.2 <= t <= 0.66.
    #[inline(always)]
    fn atan_reduced(t: f64) -> f64 {
        let z = t * t;
        let p = z.mul_add(-8.750_608_600_031_904e-1, -1.615_753_718_733_365e1);
        let p = z.mul_add(p, -7.500_855_792_314_705e1);
        let p = z.mul_add(p, -1.228_866_684_490_136_2e2);
        let p = z.mul_add(p, -6.485_021_904_942_025e1);
        let q = z + 2.485_846_490_142_306_3e1;
        let q = z.mul_add(q, 1.650_270_098_316_988_6e2);
        let q = z.mul_add(q, 4.328_810_604_912_903e2);
        let q = z.mul_add(q, 4.853_903_996_359_137e2);
        let q = z.mul_add(q, 1.945_506_571_482_614e2);
        t + t * (z * p / q)
    }

    /// Cephes sin.c on |r| <= pi/4.
    #[inline(always)]
    fn sin_cos_reduced(r: f64) -> (f64, f64) {
        let z = r * r;
        let s = z.mul_add(1.589_623_015_765_465_7e-10, -2.505_074_776_285_780_7e-8);
        let s = z.mul_add(s, 2.755_731_362_138_572_5e-6);
        let s = z.mul_add(s, -1.984_126_982_958_954e-4);
        let s = z.mul_add(s, 8.333_333_333_322_118e-3);
        let s = z.mul_add(s, -1.666_666_666_666_663e-1);
        let sin = r + r * (z * s);
        let c = z.mul_add(-1.135_853_652_138_768_2e-11, 2.087_570_084_197_473e-9);
        let c = z.mul_add(c, -2.755_731_417_929_674e-7);
        let c = z.mul_add(c, 2.480_158_728_885_170_5e-5);
        let c = z.mul_add(c, -1.388_888_888_887_305_6e-3);
        let c = z.mul_add(c, 4.166_666_666_666_659e-2);
        let cos = (1.0 - 0.5 * z) + z * (z * c);
        (sin, cos)
    }
}

/// `exp(a)` for -40 <= a <= 0 (Cephes exp.c: a = n ln 2 + r, a Pade form for exp(r), then the
/// scale 2^n built from the exponent bits, with integer operations that vectorise).
#[inline(always)]
fn exp_non_positive(a: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HIGH: f64 = 6.931_457_519_531_25e-1;
    const LN2_LOW: f64 = 1.428_606_820_309_417_2e-6;
    let shifted = a.mul_add(LOG2E, f64::ROUNDING_MAGIC);
    let n = shifted - f64::ROUNDING_MAGIC;
    let r = (a - n * LN2_HIGH) - n * LN2_LOW;
    let rr = r * r;
    let p = rr.mul_add(1.261_771_930_748_106e-4, 3.029_944_077_074_419_6e-2);
    let p = rr.mul_add(p, 1.0); // 9.99999999999999999910E-1 in Cephes, 1 in f64
    let px = r * p;
    let q = rr.mul_add(3.001_985_051_386_644_5e-6, 2.524_483_403_496_841e-3);
    let q = rr.mul_add(q, 2.272_655_482_081_550_3e-1);
    let q = rr.mul_add(q, 2.0);
    let exp_r = 1.0 + 2.0 * px / (q - px);
    // The low bits of `shifted` hold n (two's complement); rebuild 2^n as exponent bits.
    let n_bits = shifted.to_bits().wrapping_sub(f64::ROUNDING_MAGIC.to_bits());
    let scale = f64::from_bits(n_bits.wrapping_add(1023) << 52);
    exp_r * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense grid of `n` points over [lo, hi].
    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |k| lo + (hi - lo) * k as f64 / n as f64)
    }

    fn max_error(f: impl Fn(f64) -> f64, exact: impl Fn(f64) -> f64, xs: Vec<f64>) -> f64 {
        xs.into_iter().map(|x| (f(x) - exact(x)).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn tanh_f32_is_within_5e7_of_libm() {
        let xs: Vec<f64> = grid(-12.0, 12.0, 200_000).collect();
        let err = max_error(|x| Real::tanh(x as f32) as f64, |x| (x as f32 as f64).tanh(), xs);
        assert!(err < 5.0e-7, "max error {err:e}");
    }

    #[test]
    fn tanh_f64_is_within_5e16_of_libm() {
        let xs: Vec<f64> = grid(-25.0, 25.0, 200_000).chain(grid(-1e-3, 1e-3, 1000)).collect();
        let err = max_error(Real::tanh, f64::tanh, xs);
        assert!(err < 5.0e-16, "max error {err:e}");
    }

    #[test]
    fn tanh_is_odd_and_saturates() {
        for x in [0.0, 0.3, 1.7, 6.0, 30.0] {
            assert_eq!(Real::tanh(-x), -Real::tanh(x));
            assert_eq!(Real::tanh(-(x as f32)), -Real::tanh(x as f32));
        }
        assert_eq!(Real::tanh(40.0_f64), 1.0);
        assert_eq!(Real::tanh(0.0_f64), 0.0);
    }

    /// Points on circles of several radii, angles through every octant and on the axes.
    fn circle_points() -> Vec<(f64, f64)> {
        let mut points = Vec::new();
        for radius in [1e-6, 0.01, 0.7, 1.4] {
            for a in grid(-std::f64::consts::PI, std::f64::consts::PI, 20_000) {
                points.push((radius * a.sin(), radius * a.cos()));
            }
        }
        points
    }

    #[test]
    fn atan2_f64_is_within_1e15_of_libm() {
        let err = circle_points()
            .into_iter()
            .map(|(y, x)| angle_error(atan2(y, x), y.atan2(x)))
            .fold(0.0, f64::max);
        assert!(err < 1.0e-15, "max error {err:e}");
    }

    #[test]
    fn atan2_f32_is_within_4e7_of_libm() {
        let err = circle_points()
            .into_iter()
            .map(|(y, x)| {
                let (yf, xf) = (y as f32, x as f32);
                angle_error(atan2(yf, xf) as f64, (yf as f64).atan2(xf as f64))
            })
            .fold(0.0, f64::max);
        assert!(err < 4.0e-7, "max error {err:e}");
    }

    /// Difference of two angles, across the +-pi cut.
    fn angle_error(a: f64, b: f64) -> f64 {
        let d = (a - b).abs();
        d.min(2.0 * std::f64::consts::PI - d)
    }

    #[test]
    fn atan2_pair_gives_both_directions() {
        let (forward, backward) = atan2_pair(1.0_f64, 1.0);
        assert!((forward - std::f64::consts::FRAC_PI_4).abs() < 1e-16);
        assert!((backward + 3.0 * std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        let (forward, backward) = atan2_pair(-0.3_f64, 0.4);
        assert!((forward - (-0.3_f64).atan2(0.4)).abs() < 1e-16);
        assert!((backward - 0.3_f64.atan2(-0.4)).abs() < 1e-15);
    }

    #[test]
    fn atan2_follows_positive_zero_conventions() {
        assert_eq!(atan2_pair(0.0_f64, 0.0), (0.0, 0.0));
        assert_eq!(atan2_pair(0.0_f64, 2.0), (0.0, std::f64::consts::PI));
        assert_eq!(atan2_pair(0.0_f64, -2.0), (std::f64::consts::PI, 0.0));
        assert_eq!(atan2_pair(0.0_f32, 0.0), (0.0, 0.0));
        let (up, down) = atan2_pair(3.0_f64, 0.0);
        assert_eq!((up, down), (std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2));
    }

    #[test]
    fn sin_cos_f64_is_within_3e16_of_libm() {
        let pi = std::f64::consts::PI;
        let mut err: f64 = 0.0;
        for a in grid(-pi, pi, 200_000) {
            let (s, c) = sin_cos(a);
            err = err.max((s - a.sin()).abs()).max((c - a.cos()).abs());
        }
        assert!(err < 3.0e-16, "max error {err:e}");
    }

    #[test]
    fn sin_cos_f32_is_within_1e7_of_libm() {
        let pi = std::f64::consts::PI;
        let mut err: f64 = 0.0;
        for a in grid(-pi, pi, 200_000) {
            let af = a as f32;
            let (s, c) = sin_cos(af);
            let exact = af as f64;
            err = err.max((s as f64 - exact.sin()).abs()).max((c as f64 - exact.cos()).abs());
        }
        assert!(err < 1.0e-7, "max error {err:e}");
    }

    #[test]
    fn wrap_maps_into_half_open_interval() {
        let pi = std::f64::consts::PI;
        assert_eq!(wrap(pi), pi);
        assert_eq!(wrap(-pi), pi);
        assert_eq!(wrap(0.5), 0.5);
        assert!((wrap(3.0 * pi / 2.0) + pi / 2.0).abs() < 1e-15);
        assert!((wrap(-7.0) - (-7.0 + 2.0 * pi)).abs() < 1e-15);
        assert!((wrap(13.0) - (13.0 - 4.0 * pi)).abs() < 1e-14);
        assert_eq!(wrap_difference(pi + 0.25), pi + 0.25 - 2.0 * pi);
        assert_eq!(wrap_difference(-pi), pi);
        assert_eq!(wrap(-std::f32::consts::PI), std::f32::consts::PI);
    }

    #[test]
    fn wrap_equals_single_correction_in_its_range() {
        let pi = std::f64::consts::PI;
        for a in grid(-2.0 * pi + 1e-9, 2.0 * pi - 1e-9, 10_000) {
            assert_eq!(wrap(a), wrap_difference(a), "a = {a}");
        }
    }

    proptest::proptest! {
        #[test]
        fn atan2_pair_matches_libm_both_ways(y in -2.0f64..2.0, x in -2.0f64..2.0) {
            let (forward, backward) = atan2_pair(y, x);
            proptest::prop_assert!(angle_error(forward, y.atan2(x)) < 1e-15);
            proptest::prop_assert!(angle_error(backward, (-y).atan2(-x)) < 1e-15);
        }

        #[test]
        fn wrap_lands_in_range_a_whole_number_of_turns_away(a in -100.0f64..100.0) {
            let w = wrap(a);
            let pi = std::f64::consts::PI;
            proptest::prop_assert!(w > -pi && w <= pi);
            let turns = (a - w) / (2.0 * pi);
            proptest::prop_assert!((turns - turns.round()).abs() < 1e-12);
        }

        #[test]
        fn sin_cos_f32_stays_on_the_unit_circle(a in -std::f32::consts::PI..std::f32::consts::PI) {
            let (s, c) = sin_cos(a);
            proptest::prop_assert!(((s * s + c * c) as f64 - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn exp_matches_libm_on_its_range() {
        let mut err: f64 = 0.0;
        for a in grid(-40.0, 0.0, 100_000) {
            err = err.max((exp_non_positive(a) - a.exp()).abs() / a.exp());
        }
        assert!(err < 4.0e-16, "max relative error {err:e}");
    }
}
