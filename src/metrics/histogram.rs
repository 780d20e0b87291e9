//! Fixed-bin histograms (docs/model.md section 3): the one histogram type of shoal, 1-D for the
//! per-frame quantities and 2-D for the presence grid `E`.

use serde::{Deserialize, Serialize};

use super::BinSpec;

impl BinSpec {
    /// The `bins + 1` bin edges, `edge_k = (lo * (bins - k) + hi * k) / bins`.
    ///
    /// This form gives `lo` and `hi` exactly at the ends and an exact 0 in the middle of a
    /// symmetric range such as the angular speed's `[-2 pi, 2 pi]`, so a stationary agent's
    /// `omega = 0` lands on a known edge (and thus in the upper bin).
    pub fn edges(&self) -> Vec<f64> {
        let bins = self.bins.max(1);
        let n = bins as f64;
        (0..=bins)
            .map(|k| {
                if k == bins {
                    self.hi
                } else {
                    (self.lo * (n - k as f64) + self.hi * k as f64) / n
                }
            })
            .collect()
    }

    /// The bin of `value`: `k` with `edges[k] <= value < edges[k + 1]`; a value below `lo` goes
    /// to the first bin, a value at or above `hi` to the last one. A NaN goes to the first bin
    /// (callers refuse NaN before binning).
    ///
    /// This is the plain definition, for tests and one-off use; the hot loop uses `BinCounter`,
    /// which gives the same bin.
    pub fn bin_of(&self, value: f64) -> usize {
        let edges = self.edges();
        let inner = &edges[1..edges.len() - 1];
        inner.iter().take_while(|&&e| value >= e).count()
    }
}

/// One bin of a [`BinCounter`]: its inner bounds, side by side so that checking a bin touches
/// one cache line. (The counts are kept per lane by the accumulator.)
#[derive(Debug, Clone, Copy)]
pub(crate) struct Slot {
    /// Lower edge, NaN for the first bin (which holds everything below).
    lower: f64,
    /// Upper edge, NaN for the last bin (which holds everything above).
    upper: f64,
}

/// Slots for `edges`, the outermost two edges replaced by NaN so that the bin search stops at
/// the first and last bins without a separate test.
pub(crate) fn slots(edges: &[f64]) -> Box<[Slot]> {
    let bins = edges.len().saturating_sub(1).max(1);
    let edge = |k: usize| if k == 0 || k >= bins { f64::NAN } else { edges[k] };
    (0..bins).map(|k| Slot { lower: edge(k), upper: edge(k + 1) }).collect()
}

/// Moves a first guess `k` of the bin of `value` to the slot whose bounds hold it:
/// `lower <= value < upper` (a NaN bound always holds).
///
/// The guess comes from a product that can be an ulp off near an edge: the check is one load
/// and two compares, and the rare correction is out of line.
#[inline(always)]
pub(crate) fn correct_bin(slots: &[Slot], k: usize, value: f64) -> usize {
    let slot = &slots[k];
    if value >= slot.upper || value < slot.lower {
        walk_to_bin(slots, k, value)
    } else {
        k
    }
}

/// The correction of [`correct_bin`], as loops so that no bins, however narrow, give a wrong
/// bin.
#[cold]
#[inline(never)]
fn walk_to_bin(slots: &[Slot], mut k: usize, value: f64) -> usize {
    while value >= slots[k].upper {
        k += 1;
    }
    while value < slots[k].lower {
        k -= 1;
    }
    k
}

/// `1.5 * 2^52`: adding it to a float in `[0, 2^51)` leaves the nearest integer in the low
/// bits of the sum, a float-to-int conversion without the saturation checks of `as`.
pub(crate) const ROUNDING_MAGIC: f64 = 6_755_399_441_055_744.0;

/// The index `k` of a guess made by [`BinCounter::guess_bits`] (or any clamped value in
/// `[0, 2^31)` plus [`ROUNDING_MAGIC`]).
#[inline(always)]
pub(crate) fn guess_index(bits: f64) -> usize {
    bits.to_bits() as u32 as usize
}

/// How near an edge a position in bins may lie for [`Margin::bin_at`] to decide its bin:
/// `width` bins, with the constants of the check.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Margin {
    /// The margin, in bins (read by the tests, which check that only positions this near an
    /// edge are left to the exact check).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) width: f64,
    /// The clamp of positions, `[2 width, bins - 2 width]`.
    low: f64,
    high: f64,
    /// `width + 0.5` and `width - 0.5`: the offsets of the two roundings.
    down: f64,
    up: f64,
}

impl Margin {
    /// A margin of `width` bins (a position, clamped to the bins, then rounds the same from
    /// `width` below and above it only when no whole number lies between). From a width of a
    /// quarter bin on, where the clamp could move a position across an edge, every position
    /// is left to the exact check.
    pub(crate) fn new(width: f64, bins: usize) -> Margin {
        let bins = bins as f64;
        if width < 0.25 {
            Margin {
                width,
                low: 2.0 * width,
                high: bins - 2.0 * width,
                down: width + 0.5,
                up: width - 0.5,
            }
        } else {
            // The two roundings 1.25 bins apart: never the same.
            Margin { width, low: 0.0, high: bins, down: 1.0, up: 0.25 }
        }
    }

    /// The bin of the position `t` in bins (`floor(t)`, clamped to the bins), and whether `t`
    /// may lie within the margin of an inner edge (a whole number from 1 to the last bin), where
    /// the side needs the exact edges: comparisons and roundings only, which loops over lanes
    /// vectorise.
    ///
    /// `t` is clamped to `[2m, bins - 2m]` (`m` the width), which keeps its bin and moves
    /// it off the outer edges; then `t - m` and `t + m` are taken to bins by rounding after
    /// -0.5. The same bin for both is `floor(t)`, with no edge within `m`; two bins say that
    /// an inner edge lies there (or that `t - m` rounded onto one: a needless exact check).
    #[inline(always)]
    pub(crate) fn bin_at(&self, t: f64) -> (u32, bool) {
        let t = if t > self.low { t } else { self.low };
        let t = if t < self.high { t } else { self.high };
        let below = (t - self.down) + ROUNDING_MAGIC;
        let above = (t + self.up) + ROUNDING_MAGIC;
        (below.to_bits() as u32, below != above)
    }
}

/// A [`BinSpec`] prepared for the hot loop, with two ways to the bin of a value that both
/// agree with [`BinSpec::bin_of`] exactly: a guess (a multiply-add, a clamp and a rounding)
/// checked against the exact edges, one value at a time; and, for many lanes at once,
/// [`BinCounter::lane_bins`], which decides from the value's position in bins alone unless it
/// lies within a margin of an edge, and then leaves the lanes to the first way.
#[derive(Debug, Clone)]
pub(crate) struct BinCounter {
    /// `bins / (hi - lo)`.
    scale: f64,
    /// `-lo * scale - 0.5`: rounding `value * scale + offset` to nearest gives about
    /// `floor((value - lo) * scale)`.
    offset: f64,
    /// Index of the last bin, as a float for the clamp.
    last: f64,
    /// `-lo * scale`: `value * scale + origin` is the value's position in bins, whose whole
    /// numbers are the edges.
    origin: f64,
    /// How near a whole number a position must be for [`BinCounter::positional_bins`] to leave the
    /// side of the edge to the exact check: far wider than the rounding of the position and
    /// of the edges (a few ulps of the range's ends, in bins).
    margin: Margin,
    /// The same for [`BinCounter::lane_bins_of_roots`], whose square roots are single
    /// precision (within 2^-23 of the value): far wider than their error, in bins.
    root_margin: Margin,
    slots: Box<[Slot]>,
}

impl BinCounter {
    /// The bins of `spec` (a `bins` of 0, which validated settings never
    /// hold, is taken as 1 so that the hot loop cannot index out of bounds).
    pub(crate) fn new(spec: &BinSpec) -> Self {
        debug_assert!(spec.bins >= 1 && spec.hi > spec.lo, "invalid bins {spec:?}");
        debug_assert!(spec.bins < 1 << 31, "too many bins {spec:?}");
        let bins = spec.bins.max(1);
        let scale = bins as f64 / (spec.hi - spec.lo);
        let reach = spec.lo.abs().max(spec.hi.abs()) * scale + bins as f64;
        BinCounter {
            scale,
            offset: -spec.lo * scale - 0.5,
            last: (bins - 1) as f64,
            origin: -spec.lo * scale,
            margin: Margin::new(1e-9 + 64.0 * f64::EPSILON * reach, bins),
            root_margin: Margin::new(1e-9 + 1e-6 * reach, bins),
            slots: slots(&spec.edges()),
        }
    }

    /// The position in bins of `value` (`value * scale + origin`, whose whole numbers are the
    /// edges), for [`Margin::bin_at`].
    #[inline(always)]
    pub(crate) fn position(&self, value: f64) -> f64 {
        value * self.scale + self.origin
    }

    /// Number of bins.
    pub(crate) fn len(&self) -> usize {
        self.slots.len()
    }

    /// The first guess of the bin of `value` as the float `2^52 * 1.5 + k` (its low 32 bits are
    /// `k`, see [`guess_index`]): a multiply-add, two compares and an add, which a loop over
    /// values vectorises.
    #[inline(always)]
    pub(crate) fn guess_bits(&self, value: f64) -> f64 {
        let v = value * self.scale + self.offset;
        let v = if v > 0.0 { v } else { 0.0 };
        let v = if v < self.last { v } else { self.last };
        v + ROUNDING_MAGIC
    }

    /// The bin of each lane's value, as [`BinSpec::bin_of`] gives it: from the values' positions
    /// in bins ([`BinCounter::positional_bins`]), or, when some value lies too near an edge for
    /// that, from guesses checked against the exact edges.
    #[inline(always)]
    pub(crate) fn lane_bins<const L: usize>(&self, values: &[f64; L]) -> [u32; L] {
        self.positional_bins(values).unwrap_or_else(|| self.checked_bins(values))
    }

    /// The bin of each lane's value from its position in bins alone: comparisons and roundings
    /// that vectorise, with no lookup per lane. `None` when some value lies within
    /// [`BinCounter::margin`] of an inner edge, where only the exact edges can tell its side;
    /// that is about one value in 10^9 that are not on an edge exactly.
    #[inline(always)]
    fn positional_bins<const L: usize>(&self, values: &[f64; L]) -> Option<[u32; L]> {
        let mut bins = [0u32; L];
        let mut near = false;
        for l in 0..L {
            let (k, unsure) = self.margin.bin_at(self.position(values[l]));
            bins[l] = k;
            near |= unsure;
        }
        if near {
            None
        } else {
            Some(bins)
        }
    }

    /// The bin of each lane's value from its guess ([`BinCounter::guess_bits`], in a loop that
    /// vectorises), checked against the exact edges lane by lane.
    #[inline(always)]
    fn checked_bins<const L: usize>(&self, values: &[f64; L]) -> [u32; L] {
        let mut bits = [0.0; L];
        for l in 0..L {
            bits[l] = self.guess_bits(values[l]);
        }
        std::array::from_fn(|l| correct_bin(&self.slots, guess_index(bits[l]), values[l]) as u32)
    }

    /// The bins of the values `sqrt(squares[l]) / divisor`, as [`BinCounter::lane_bins`] gives
    /// them, from square roots taken in single precision (four times the throughput of
    /// double-precision ones, which were the metrics' bottleneck; see
    /// [`BinCounter::root_positions`]). A lane whose value lies too near an edge for that is
    /// binned exactly: the bin of `exact(squares[l])`, the caller's value in double precision.
    #[inline(always)]
    pub(crate) fn lane_bins_of_roots<const L: usize>(
        &self,
        squares: &[f64; L],
        divisor: f64,
        exact: impl Fn(f64) -> f64,
    ) -> [u32; L] {
        let (mut bins, mut unsure) = self.root_positions(squares, divisor);
        while unsure != 0 {
            let l = unsure.trailing_zeros() as usize;
            bins[l] = self.bin_of(exact(squares[l])) as u32;
            unsure &= unsure - 1;
        }
        bins
    }

    /// The first part of [`BinCounter::lane_bins_of_roots`]: the bins from the single-precision
    /// roots, and the lanes (bit `l`) that these cannot decide. Those are the values within
    /// [`BinCounter::root_margin`] of an inner edge (a value exactly on an edge is one), and the
    /// squares outside the range where single precision holds them to 2^-24 (`0`, exact in
    /// both, aside).
    #[inline(always)]
    pub(crate) fn root_positions<const L: usize>(
        &self,
        squares: &[f64; L],
        divisor: f64,
    ) -> ([u32; L], u32) {
        const { assert!(L <= 32, "a lane mask holds 32 lanes") };
        let scale = self.scale / divisor;
        let mut bins = [0u32; L];
        let mut unsure = 0u32;
        for l in 0..L {
            let square = squares[l];
            let outside = !((square > 1e-30) & (square < 1e30)) & (square != 0.0);
            let t = ((square as f32).sqrt() as f64) * scale + self.origin;
            let (k, near) = self.root_margin.bin_at(t);
            bins[l] = k;
            unsure |= ((outside | near) as u32) << l;
        }
        (bins, unsure)
    }

    /// The bin of `value`, as [`BinSpec::bin_of`], from its guess checked against the edges.
    #[inline(always)]
    pub(crate) fn bin_of(&self, value: f64) -> usize {
        correct_bin(&self.slots, guess_index(self.guess_bits(value)), value)
    }
}

/// The bin edges of a histogram: one list for 1-D, one per axis for the 2-D presence grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Edges {
    /// Edges of a 1-D histogram (`bins + 1` values).
    OneD(Vec<f64>),
    /// Edges of a 2-D histogram along x (columns) and y (rows).
    TwoD {
        /// Edges along x.
        x: Vec<f64>,
        /// Edges along y.
        y: Vec<f64>,
    },
}

/// Counts of one quantity in fixed bins. A 2-D histogram (the presence grid) is row-major:
/// `counts[iy * x_bins + ix]`, y rows then x columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    x: BinSpec,
    y: Option<BinSpec>,
    counts: Vec<u64>,
}

impl Histogram {
    /// An empty 1-D histogram over `bins`.
    pub fn new(bins: BinSpec) -> Self {
        Histogram { x: bins, y: None, counts: vec![0; bins.bins] }
    }

    /// An empty 2-D histogram over `x` columns and `y` rows.
    pub fn new_2d(x: BinSpec, y: BinSpec) -> Self {
        Histogram { x, y: Some(y), counts: vec![0; x.bins * y.bins] }
    }

    /// A histogram with the given counts; `None` when their number does not match the bins.
    pub fn with_counts(x: BinSpec, y: Option<BinSpec>, counts: Vec<u64>) -> Option<Self> {
        let expected = x.bins * y.map_or(1, |y| y.bins);
        (counts.len() == expected).then_some(Histogram { x, y, counts })
    }

    /// A histogram from parts known to agree (`counts.len()` is the number of bins).
    pub(crate) fn from_parts(x: BinSpec, y: Option<BinSpec>, counts: Vec<u64>) -> Self {
        debug_assert_eq!(counts.len(), x.bins * y.map_or(1, |y| y.bins));
        Histogram { x, y, counts }
    }

    /// Bins along x (the only axis of a 1-D histogram).
    pub fn x_bins(&self) -> &BinSpec {
        &self.x
    }

    /// Bins along y, for a 2-D histogram.
    pub fn y_bins(&self) -> Option<&BinSpec> {
        self.y.as_ref()
    }

    /// The counts, row-major for 2-D.
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    /// The bin edges.
    pub fn edges(&self) -> Edges {
        match &self.y {
            None => Edges::OneD(self.x.edges()),
            Some(y) => Edges::TwoD { x: self.x.edges(), y: y.edges() },
        }
    }

    /// Total number of samples.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Whether the histogram holds no sample.
    pub fn is_empty(&self) -> bool {
        self.total() == 0
    }

    /// Counts divided by the total; `None` for an empty histogram, which has no frequencies.
    pub fn frequencies(&self) -> Option<Vec<f64>> {
        let total = self.total();
        if total == 0 {
            return None;
        }
        let total = total as f64;
        Some(self.counts.iter().map(|&c| c as f64 / total).collect())
    }

    /// Adds one sample to the bin of `value` (1-D histograms).
    pub fn add(&mut self, value: f64) {
        debug_assert!(self.y.is_none());
        let k = self.x.bin_of(value);
        self.counts[k] += 1;
    }

    /// The centre of the first bin along x at which at least half of the samples have been
    /// counted (the bin holding the middle sample): a histogram's stand-in for the median of the
    /// values it counted, which it no longer holds. NaN for an empty histogram.
    pub fn median_bin_centre(&self) -> f64 {
        let total = self.total();
        if total == 0 {
            return f64::NAN;
        }
        let spec = self.x_bins();
        let width = (spec.hi - spec.lo) / spec.bins as f64;
        let mut seen = 0;
        for (k, &count) in self.counts().iter().enumerate() {
            seen += count;
            if 2 * seen >= total {
                return spec.lo + (k as f64 + 0.5) * width;
            }
        }
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(bins: usize, lo: f64, hi: f64) -> BinSpec {
        BinSpec { bins, lo, hi }
    }

    #[test]
    fn edges_hit_both_ends_and_zero_of_a_symmetric_range() {
        let two_pi = 2.0 * std::f64::consts::PI;
        let edges = spec(40, -two_pi, two_pi).edges();
        assert_eq!(edges.len(), 41);
        assert_eq!(edges[0], -two_pi);
        assert_eq!(edges[20], 0.0);
        assert_eq!(edges[40], two_pi);
        assert_eq!(spec(4, 0.0, 1.0).edges(), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
    }

    #[test]
    fn value_on_an_inner_edge_goes_to_the_upper_bin() {
        let s = spec(10, 0.0, 1.0);
        let b = BinCounter::new(&s);
        for k in 1..10 {
            let edge = s.edges()[k];
            assert_eq!(s.bin_of(edge), k);
            assert_eq!(b.bin_of(edge), k, "edge {edge}");
        }
        assert_eq!(b.bin_of(0.3), 3);
        assert_eq!(b.bin_of(0.29999999999999993), 2);
    }

    #[test]
    fn value_equal_to_hi_goes_to_the_last_bin() {
        let s = spec(30, 0.0, 0.3);
        assert_eq!(s.bin_of(0.3), 29);
        assert_eq!(BinCounter::new(&s).bin_of(0.3), 29);
    }

    #[test]
    fn out_of_range_values_go_to_the_edge_bins() {
        let s = spec(5, -1.0, 1.0);
        let b = BinCounter::new(&s);
        for v in [-1e300, -1.5, -1.0000001, f64::NEG_INFINITY] {
            assert_eq!(b.bin_of(v), 0);
            assert_eq!(s.bin_of(v), 0);
        }
        for v in [1.0, 1.5, 1e300, f64::INFINITY] {
            assert_eq!(b.bin_of(v), 4);
            assert_eq!(s.bin_of(v), 4);
        }
    }

    #[test]
    fn frequencies_divide_by_the_total_and_are_none_when_empty() {
        let mut h = Histogram::new(spec(4, 0.0, 1.0));
        assert_eq!(h.frequencies(), None);
        for v in [0.1, 0.1, 0.6, 0.9] {
            h.add(v);
        }
        assert_eq!(h.counts(), &[2, 0, 1, 1]);
        assert_eq!(h.total(), 4);
        assert_eq!(h.frequencies(), Some(vec![0.5, 0.0, 0.25, 0.25]));
    }

    #[test]
    fn two_d_histogram_reports_edges_per_axis() {
        let h = Histogram::new_2d(spec(2, 0.0, 1.0), spec(3, 0.0, 3.0));
        assert_eq!(h.counts().len(), 6);
        assert_eq!(h.edges(), Edges::TwoD { x: vec![0.0, 0.5, 1.0], y: vec![0.0, 1.0, 2.0, 3.0] });
    }

    /// What the lane paths must give: the plain definition, lane by lane; `None` is allowed
    /// (the caller then checks every lane exactly) but only where some value is near an edge.
    fn check_lanes(s: &BinSpec, values: [f64; 4]) {
        let b = BinCounter::new(s);
        let plain = values.map(|v| s.bin_of(v) as u32);
        let near = |v: f64, margin: f64| {
            let t = (v - s.lo) * s.bins as f64 / (s.hi - s.lo);
            (t - t.round()).abs() < 2.0 * margin + 1e-12
        };
        assert_eq!(b.lane_bins(&values), plain, "{s:?} {values:?}");
        match b.positional_bins(&values) {
            Some(k) => assert_eq!(k, plain, "{s:?} {values:?}"),
            None => assert!(values.iter().any(|&v| near(v, b.margin.width)), "{s:?} {values:?}"),
        }
        if values.iter().all(|&v| v >= 0.0) {
            let squares = values.map(|v| v * v);
            let roots = plain_of_roots(s, &squares, 1.0);
            let (k, unsure) = b.root_positions(&squares, 1.0);
            for l in 0..4 {
                let q = squares[l];
                if unsure & 1 << l == 0 {
                    assert_eq!(k[l], roots[l], "{s:?} {values:?} lane {l}");
                } else {
                    assert!(
                        near(q.sqrt(), b.root_margin.width) || q < 1e-30,
                        "{s:?} {values:?} {l}"
                    );
                }
            }
            assert_eq!(b.lane_bins_of_roots(&squares, 1.0, f64::sqrt), roots, "{s:?} {values:?}");
        }
    }

    #[test]
    fn bin_at_decides_only_away_from_inner_edges() {
        let m = Margin::new(0.01, 10);
        // Inside a bin, and beyond the outer edges (clamped): decided.
        for (t, k) in [(3.5, 3), (3.02, 3), (3.98, 3), (0.0, 0), (-5.0, 0), (0.005, 0)] {
            assert_eq!(m.bin_at(t), (k, false), "{t}");
        }
        for (t, k) in [(9.995, 9), (10.0, 9), (1e300, 9), (f64::NAN, 0)] {
            assert_eq!(m.bin_at(t), (k, false), "{t}");
        }
        // Within the margin of an inner edge: left to the exact check.
        for t in [1.0, 3.0, 3.005, 2.995, 9.0, 9.009] {
            assert!(m.bin_at(t).1, "{t}");
        }
        // A margin of a quarter bin or more leaves every position to the exact check.
        let wide = Margin::new(0.3, 10);
        for t in [-1.0, 0.0, 0.5, 3.5, 9.99, 10.0, 20.0] {
            assert!(wide.bin_at(t).1, "{t}");
        }
        // One bin: no inner edge, so nothing is near one.
        for t in [-1.0, 0.0, 0.5, 1.0, 2.0] {
            assert_eq!(Margin::new(0.2, 1).bin_at(t), (0, false), "{t}");
        }
    }

    fn plain_of_roots(s: &BinSpec, squares: &[f64; 4], divisor: f64) -> [u32; 4] {
        squares.map(|q| s.bin_of(q.sqrt() / divisor) as u32)
    }

    #[test]
    fn lane_bins_agree_with_the_plain_definition_at_and_beside_every_edge() {
        for s in [spec(30, 0.0, 1.5), spec(7, -3.0, 4.0), spec(1, 0.0, 1.0), spec(12, 2.5, 2.6)] {
            for (k, &e) in s.edges().iter().enumerate() {
                let below = f64::from_bits(e.to_bits() - 1);
                let above = f64::from_bits(e.to_bits() + 1);
                check_lanes(&s, [e, below, above, s.lo + 0.37 * (s.hi - s.lo)]);
                // Lanes far from every edge take the vectorised path.
                let middle = s.lo + (k as f64 + 0.5) * (s.hi - s.lo) / s.bins as f64;
                let far = [middle, s.lo - 1.0, s.hi + 1.0, s.hi * 1e6];
                check_lanes(&s, far);
                assert!(BinCounter::new(&s).positional_bins(&far).is_some(), "{s:?} {far:?}");
            }
        }
        // A zero value (an agent at a wall, two agents on one spot) is exact on both paths.
        let s = spec(30, 0.0, 1.5);
        assert_eq!(BinCounter::new(&s).positional_bins(&[0.0; 4]), Some([0; 4]));
        assert_eq!(BinCounter::new(&s).root_positions(&[0.0; 4], 1.0), ([0; 4], 0));
        // Polarisation: the root of the sum over n unit vectors, divided by n.
        let p = spec(10, 0.0, 1.0);
        let squares = [25.0, 0.0, 6.5, 12.96];
        assert_eq!(
            BinCounter::new(&p).lane_bins_of_roots(&squares, 5.0, |q| q.sqrt() / 5.0),
            plain_of_roots(&p, &squares, 5.0)
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]
        #[test]
        fn lane_bins_agree_with_the_plain_definition(
            bins in 1usize..50, lo in -10.0f64..10.0, width in 1e-3f64..10.0,
            t in proptest::array::uniform4(-0.2f64..1.2)
        ) {
            let s = spec(bins, lo, lo + width);
            check_lanes(&s, t.map(|t| lo + t * width));
        }

        #[test]
        fn binner_agrees_with_the_plain_definition(
            bins in 1usize..50, lo in -10.0f64..10.0, width in 1e-3f64..10.0, t in -0.2f64..1.2
        ) {
            let s = spec(bins, lo, lo + width);
            let v = lo + t * width;
            proptest::prop_assert_eq!(BinCounter::new(&s).bin_of(v), s.bin_of(v));
            // Edges themselves too, where rounding is most likely to bite.
            let k = ((t.clamp(0.0, 1.0)) * bins as f64) as usize;
            let e = s.edges()[k.min(bins)];
            proptest::prop_assert_eq!(BinCounter::new(&s).bin_of(e), s.bin_of(e));
        }
    }
}
