//! Cuppen's divide and conquer for the eigenvectors of a symmetric tridiagonal matrix, in the
//! form of LAPACK's `dstedc` (`dlaed0` to `dlaed4`): split the matrix in two by a rank-one
//! correction, solve both halves, then merge them through the roots of a secular equation,
//! with deflation and Gu and Eisenstat's recomputed `z`, which keeps the merged eigenvectors
//! orthogonal to working precision.
//!
//! The QL iteration with vectors (`tql2`) spends its time in 56 000 Givens rotations of whole
//! rows at n = 232, a chain of dependent fused multiply-adds; here most of the work is a few
//! matrix products, which run at the speed of the arithmetic. Every sum has a fixed order, and
//! the kernels are the same code on every instruction set: the same bits everywhere.
//!
//! Where a merge cannot be trusted (a secular root that does not converge, a value that is not
//! finite), [`eigenvectors`] returns `None` and the caller falls back on the QL iteration.

use super::{diagonalise, recycle, scratch, scratch_empty, sorted_rows};

/// Halves at most this size are solved by the QL iteration (LAPACK's `SMLSIZ` is 25).
const LEAF: usize = 32;

/// Iterations of one secular root before the merge gives up (`dlaed4` allows 30; ours are
/// bracketed, so bisection steps make up for a slow model).
const MAX_ITERATIONS: usize = 80;

/// A model step of at most this fraction of the root's offset from its pole ends the iteration.
const CONVERGED_STEP: f64 = 1e-10;

/// The eigenvalues (ascending, into `d`) and eigenvectors of the symmetric tridiagonal matrix
/// with diagonal `d` and off-diagonal `off` (`off[i]` couples rows `i` and `i + 1`). The vectors
/// are the rows of the returned row-major `n x n` matrix: entry `j * n + i` is component `i` of
/// eigenvector `j`. `None` where a merge failed (see the module's documentation); `d` is
/// then unspecified.
#[inline(always)]
pub(super) fn eigenvectors(d: &mut [f64], off: &[f64]) -> Option<Vec<f64>> {
    let n = d.len();
    debug_assert_eq!(off.len(), n.saturating_sub(1));
    if n == 0 {
        return Some(vec![]);
    }
    // Scaled by a power of two (exact) to a largest entry in [1, 2), as `dstedc` scales to
    // norm 1: the secular equations and Gu and Eisenstat's products then stay far from
    // overflow and underflow whatever the matrix's scale.
    let largest = d.iter().chain(off).fold(0.0f64, |a, x| a.max(x.abs()));
    if !largest.is_finite() {
        return None;
    }
    let exponent =
        if largest > 0.0 { largest.log2().floor().clamp(-1000.0, 1000.0) as i32 } else { 0 };
    let (down, up) = (2f64.powi(-exponent), 2f64.powi(exponent));
    let off: Vec<f64> = off.iter().map(|x| x * down).collect();
    for x in d.iter_mut() {
        *x *= down;
    }
    let vectors = solve_scaled(d, &off)?;
    for x in d.iter_mut() {
        *x *= up;
    }
    Some(vectors)
}

/// [`eigenvectors`] of the scaled matrix.
#[inline(always)]
fn solve_scaled(d: &mut [f64], off: &[f64]) -> Option<Vec<f64>> {
    let n = d.len();
    let mut tasks = Vec::new();
    plan(d, off, 0, n, &mut tasks);
    // The tasks in post-order, the halves' results on a stack (`dlaed0` goes bottom-up the
    // same way). Iterative rather than recursive, so that all of it is inlined into the
    // caller and compiled for its instruction set.
    let mut stack: Vec<Vec<f64>> = Vec::new();
    for task in tasks {
        match task {
            Task::Leaf { start, len } => {
                stack.push(leaf(&mut d[start..start + len], &off[start..start + len - 1]));
            }
            Task::Merge { start, m, len } => {
                let q2 = stack.pop()?;
                let q1 = stack.pop()?;
                let beta = off[start + m - 1];
                let sign = if beta < 0.0 { -1.0 } else { 1.0 };
                stack.push(merge(&mut d[start..start + len], m, &q1, &q2, beta.abs(), sign)?);
                recycle(q1);
                recycle(q2);
            }
        }
    }
    stack.pop()
}

/// A step of [`eigenvectors`]: solve rows `start..start + len` by the QL iteration, or merge
/// the solved halves `start..start + m` and `start + m..start + len`.
#[derive(Debug, Clone, Copy)]
enum Task {
    Leaf { start: usize, len: usize },
    Merge { start: usize, m: usize, len: usize },
}

/// Splits rows `start..start + len` in halves down to [`LEAF`] rows, pushing the tasks in
/// post-order. Each split writes `T = diag(T1, T2) + rho v v^T`, with
/// `v = e_{m-1} + sign(beta) e_m` and `rho = |beta|` (never negative): the halves' corners give
/// up `|beta|`, before the halves are split in turn.
fn plan(d: &mut [f64], off: &[f64], start: usize, len: usize, tasks: &mut Vec<Task>) {
    if len <= LEAF {
        tasks.push(Task::Leaf { start, len });
        return;
    }
    let m = len / 2;
    let rho = off[start + m - 1].abs();
    d[start + m - 1] -= rho;
    d[start + m] -= rho;
    plan(d, off, start, m, tasks);
    plan(d, off, start + m, len - m, tasks);
    tasks.push(Task::Merge { start, m, len });
}

/// A small matrix by the QL iteration: eigenvalues sorted ascending, vectors as rows.
#[inline(always)]
fn leaf(d: &mut [f64], off: &[f64]) -> Vec<f64> {
    let n = d.len();
    // `diagonalise` takes tred2's layout (`e[i]` couples `i - 1` and `i`) and rotates the rows
    // of `u`: from the identity, row `j` becomes eigenvector `j`.
    let mut e = vec![0.0; n];
    e[1..].copy_from_slice(off);
    let mut u = vec![0.0; n * n];
    for i in 0..n {
        u[i * n + i] = 1.0;
    }
    diagonalise(&mut u, d, &mut e, n);
    let (values, q) = sorted_rows(d, &u, n);
    d.copy_from_slice(&values);
    q
}

/// Indices of `values` in ascending order (ties by index).
pub(super) fn ascending(values: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&i, &j| values[i].total_cmp(&values[j]).then(i.cmp(&j)));
    order
}

/// Where a column of `diag(Q1, Q2)` has its entries: the deflation's rotations mix a top column
/// with a bottom one.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Support {
    Top,
    Bottom,
    Both,
}

/// Rows `a` and `b` (distinct) of the row-major matrix `x` with rows of `n`.
#[inline(always)]
fn two_rows(x: &mut [f64], n: usize, a: usize, b: usize) -> (&mut [f64], &mut [f64]) {
    if a < b {
        let (head, tail) = x.split_at_mut(b * n);
        (&mut head[a * n..(a + 1) * n], &mut tail[..n])
    } else {
        let (head, tail) = x.split_at_mut(a * n);
        (&mut tail[..n], &mut head[b * n..(b + 1) * n])
    }
}

/// `dlaed1`: merges the halves' decompositions (`d[..m]` with `q1`, `d[m..]` with `q2`, both
/// ascending) coupled by `rho (e_{m-1} + sign e_m)(...)^T`, into `d` and the returned vectors.
#[inline(always)]
fn merge(d: &mut [f64], m: usize, q1: &[f64], q2: &[f64], rho: f64, sign: f64) -> Option<Vec<f64>> {
    let n = d.len();
    let n2 = n - m;
    // The columns of diag(Q1, Q2), as rows of `vectors`, and z = diag(Q1, Q2)^T v: the last
    // row of Q1 and the first row of Q2.
    let mut vectors = scratch(n * n);
    let mut z = vec![0.0; n];
    let mut support = vec![Support::Top; n];
    for j in 0..m {
        let row = &q1[j * m..(j + 1) * m];
        vectors[j * n..j * n + m].copy_from_slice(row);
        z[j] = row[m - 1];
    }
    for c in 0..n2 {
        let row = &q2[c * n2..(c + 1) * n2];
        vectors[(m + c) * n + m..(m + c + 1) * n].copy_from_slice(row);
        z[m + c] = sign * row[0];
        support[m + c] = Support::Bottom;
    }
    // |z|^2 = 2 up to rounding: normalise z and move its norm into rho.
    let norm2: f64 = z.iter().map(|x| x * x).sum();
    let rho = rho * norm2;
    let scale = 1.0 / norm2.sqrt();
    for x in &mut z {
        *x *= scale;
    }

    // `dlaed2`'s deflation, in ascending order of the poles. A column whose rho |z| is below
    // the tolerance keeps its pole and vector; of two poles closer than the tolerance allows, a
    // rotation zeroes one's z.
    let d_max = d.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let z_max = z.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let tol = 8.0 * f64::EPSILON * d_max.max(z_max);
    let mut kept: Vec<usize> = Vec::with_capacity(n);
    let mut deflated: Vec<usize> = Vec::new();
    let order = ascending(d);
    if rho * z_max <= tol {
        deflated = order;
    } else {
        let mut previous: Option<usize> = None;
        for j in order {
            if rho * z[j].abs() <= tol {
                deflated.push(j);
                continue;
            }
            let Some(before) = previous else {
                previous = Some(j);
                continue;
            };
            let tau = super::hypot(z[before], z[j]);
            let (c, s) = (z[j] / tau, -z[before] / tau);
            if ((d[j] - d[before]) * c * s).abs() <= tol {
                // Rotate so that `before`'s z is 0: it deflates with its rotated pole.
                z[j] = tau;
                z[before] = 0.0;
                let (x, y) = two_rows(&mut vectors, n, before, j);
                for (x, y) in x.iter_mut().zip(y.iter_mut()) {
                    let (bx, cy) = (*x, *y);
                    *x = c * bx + s * cy;
                    *y = c * cy - s * bx;
                }
                let (dc, ds) = (c * c, s * s);
                let d_before = d[before] * dc + d[j] * ds;
                d[j] = d[before] * ds + d[j] * dc;
                d[before] = d_before;
                if support[before] != support[j] {
                    support[before] = Support::Both;
                    support[j] = Support::Both;
                }
                deflated.push(before);
            } else {
                kept.push(before);
            }
            previous = Some(j);
        }
        kept.extend(previous);
    }

    let k = kept.len();
    let mut values: Vec<f64> = Vec::with_capacity(n);
    let mut merged = Vec::new();
    if k > 0 {
        let poles: Vec<f64> = kept.iter().map(|&j| d[j]).collect();
        let zk: Vec<f64> = kept.iter().map(|&j| z[j]).collect();
        let roots = secular_roots(&poles, &zk, rho)?;
        let u = rank_one_vectors(&poles, &zk, &roots)?;
        values.extend(roots.iter().map(|r| r.value(&poles)));
        merged = merge_products(&vectors, &kept, &support, &u, m, n);
        recycle(u);
    }
    values.extend(deflated.iter().map(|&j| d[j]));
    let order = ascending(&values);
    let mut q = scratch_empty(n * n);
    for (row, &j) in order.iter().enumerate() {
        d[row] = values[j];
        if j < k {
            q.extend_from_slice(&merged[j * n..(j + 1) * n]);
        } else {
            let c = deflated[j - k];
            q.extend_from_slice(&vectors[c * n..(c + 1) * n]);
        }
    }
    recycle(vectors);
    recycle(merged);
    if d.iter().chain(&q).all(|x| x.is_finite()) {
        Some(q)
    } else {
        None
    }
}

/// A root of the secular equation, `poles[origin] + tau`, kept as its offset from the nearer
/// pole so that its distance to every pole is accurate (`dlaed4`'s `DELTA`).
#[derive(Debug, Clone, Copy)]
struct Root {
    origin: usize,
    tau: f64,
}

impl Root {
    fn value(&self, poles: &[f64]) -> f64 {
        poles[self.origin] + self.tau
    }

    /// `poles[i] - root` for every `i`, into `out`.
    #[inline(always)]
    fn gaps(&self, poles: &[f64], out: &mut [f64]) {
        let origin = poles[self.origin];
        for (g, p) in out.iter_mut().zip(poles) {
            *g = (p - origin) - self.tau;
        }
    }
}

/// `dlaed4` for every root: `1 + rho sum_i z_i^2 / (poles_i - x) = 0` with `poles` strictly
/// increasing, `rho > 0` and no `z_i` zero. Root `j` lies between poles `j` and `j + 1` (the
/// last one above the last pole, within `rho |z|^2`).
#[inline(always)]
fn secular_roots(poles: &[f64], z: &[f64], rho: f64) -> Option<Vec<Root>> {
    let k = poles.len();
    let z2: Vec<f64> = z.iter().map(|x| x * x).collect();
    let rho_inv = 1.0 / rho;
    let mut shifted = vec![0.0; k];
    let mut roots = Vec::with_capacity(k);
    let shift = |shifted: &mut [f64], origin: f64| {
        for (s, p) in shifted.iter_mut().zip(poles) {
            *s = p - origin;
        }
    };
    for j in 0..k {
        let root = if j + 1 < k {
            // The sign at the midpoint tells the nearer pole, which becomes the origin.
            // dlaed4's first guess: the two poles of the interval exact, the other terms
            // frozen at their value at the midpoint (`c`).
            let gap = poles[j + 1] - poles[j];
            let half = 0.5 * gap;
            shift(&mut shifted, poles[j]);
            let sums = secular_sums(&shifted, &z2, j, half);
            let (zj, zk) = (z2[j], z2[j + 1]);
            let c =
                rho_inv + sums.total() - zj / (shifted[j] - half) - zk / (shifted[j + 1] - half);
            if rho_inv + sums.total() > 0.0 {
                let a = c * gap + zj + zk;
                let b = zj * gap;
                let root = (a * a - 4.0 * b * c).abs().sqrt();
                let guess = if a > 0.0 { 2.0 * b / (a + root) } else { (a - root) / (2.0 * c) };
                let tau = solve(&shifted, &z2, rho_inv, j, (0.0, half), guess)?;
                Root { origin: j, tau }
            } else {
                shift(&mut shifted, poles[j + 1]);
                let a = c * gap - zj - zk;
                let b = zk * gap;
                let root = (a * a + 4.0 * b * c).abs().sqrt();
                let guess = if a < 0.0 { 2.0 * b / (a - root) } else { -(a + root) / (2.0 * c) };
                let tau = solve(&shifted, &z2, rho_inv, j, (-half, 0.0), guess)?;
                Root { origin: j + 1, tau }
            }
        } else {
            // Above the last pole, within rho |z|^2; the first guess as dlaed4's, from the
            // last two poles (or the only one).
            shift(&mut shifted, poles[j]);
            let high = rho * z2.iter().sum::<f64>();
            let half = 0.5 * high;
            let sums = secular_sums(&shifted, &z2, j, half);
            let zk = z2[j];
            let (c, a, b) = if j > 0 {
                let (zj, gap) = (z2[j - 1], poles[j] - poles[j - 1]);
                let c = rho_inv + sums.total() - zj / (shifted[j - 1] - half) - zk / (-half);
                (c, -c * gap + zj + zk, zk * gap)
            } else {
                (rho_inv, 0.0, 0.0)
            };
            let guess = if j == 0 {
                zk * rho
            } else {
                let root = (a * a + 4.0 * b * c).abs().sqrt();
                if a < 0.0 {
                    2.0 * b / (root - a)
                } else {
                    (a + root) / (2.0 * c)
                }
            };
            let bracket = if rho_inv + sums.total() > 0.0 { (0.0, half) } else { (half, high) };
            Root { origin: j, tau: solve(&shifted, &z2, rho_inv, j, bracket, guess)? }
        };
        roots.push(root);
    }
    Some(roots)
}

/// The secular function's two parts at `tau` (poles shifted to the origin): `psi` over the
/// poles `0..=j`, `phi` over the rest, and their derivatives.
#[derive(Debug, Clone, Copy)]
struct SecularSums {
    psi: f64,
    dpsi: f64,
    phi: f64,
    dphi: f64,
}

impl SecularSums {
    fn total(&self) -> f64 {
        self.psi + self.phi
    }

    /// The sum of the terms' magnitudes: psi's terms are negative and phi's positive, for
    /// `tau` between poles `j` and `j + 1`.
    fn magnitude(&self) -> f64 {
        self.phi - self.psi
    }
}

/// Sums of `z2_i / (shifted_i - tau)` and `z2_i / (shifted_i - tau)^2`, eight partial sums
/// folded in a fixed order (the same bits on every instruction set).
#[inline(always)]
fn partial_sums(shifted: &[f64], z2: &[f64], tau: f64) -> (f64, f64) {
    const LANES: usize = 8;
    let (mut value, mut slope) = ([0.0; LANES], [0.0; LANES]);
    // One block of terms into the partial sums: a function, not a closure, so that it is
    // inlined and compiled for the caller's instruction set.
    #[inline(always)]
    fn add(
        s: &[f64; LANES],
        z: &[f64; LANES],
        tau: f64,
        sums: (&mut [f64; LANES], &mut [f64; LANES]),
    ) {
        let r: [f64; LANES] = std::array::from_fn(|l| 1.0 / (s[l] - tau));
        let t: [f64; LANES] = std::array::from_fn(|l| z[l] * r[l]);
        for l in 0..LANES {
            sums.0[l] += t[l];
            sums.1[l] = t[l].mul_add(r[l], sums.1[l]);
        }
    }
    let (s_blocks, z_blocks) = (shifted.chunks_exact(LANES), z2.chunks_exact(LANES));
    let (s_rest, z_rest) = (s_blocks.remainder(), z_blocks.remainder());
    for (s, z) in s_blocks.zip(z_blocks) {
        add(s.try_into().unwrap(), z.try_into().unwrap(), tau, (&mut value, &mut slope));
    }
    // The last few terms as one more block, padded with terms of z 0 at an infinite pole:
    // 0 / inf adds 0 to both sums.
    if !s_rest.is_empty() {
        let (mut s, mut z) = ([f64::INFINITY; LANES], [0.0; LANES]);
        s[..s_rest.len()].copy_from_slice(s_rest);
        z[..z_rest.len()].copy_from_slice(z_rest);
        add(&s, &z, tau, (&mut value, &mut slope));
    }
    let fold = |x: [f64; LANES]| ((x[0] + x[4]) + (x[1] + x[5])) + ((x[2] + x[6]) + (x[3] + x[7]));
    (fold(value), fold(slope))
}

#[inline(always)]
fn secular_sums(shifted: &[f64], z2: &[f64], j: usize, tau: f64) -> SecularSums {
    let (psi, dpsi) = partial_sums(&shifted[..=j], &z2[..=j], tau);
    let (phi, dphi) = partial_sums(&shifted[j + 1..], &z2[j + 1..], tau);
    SecularSums { psi, dpsi, phi, dphi }
}

/// The root `tau` in `(low, high)`, from `guess` where it lies inside, of
/// `rho_inv + sum_i z2_i / (shifted_i - tau)`, which grows with `tau` there. The step is that of `dlaed4`'s fixed-weight model (each half of the sum
/// replaced by one pole, the nearer one, fitted in value and slope: a quadratic); a step that
/// would leave the bracket bisects it instead.
#[inline(always)]
fn solve(
    shifted: &[f64],
    z2: &[f64],
    rho_inv: f64,
    j: usize,
    (mut low, mut high): (f64, f64),
    guess: f64,
) -> Option<f64> {
    let last = j + 1 == shifted.len();
    let mut tau = if guess > low && guess < high { guess } else { 0.5 * (low + high) };
    for _ in 0..MAX_ITERATIONS {
        let s = secular_sums(shifted, z2, j, tau);
        let w = rho_inv + s.total();
        // dlaed4's bound on the rounding error of w.
        let error = 8.0 * s.magnitude() + 2.0 * rho_inv + 3.0 * w.abs();
        if w.abs() <= f64::EPSILON * error || !w.is_finite() {
            return w.is_finite().then_some(tau);
        }
        if w > 0.0 {
            high = tau;
        } else {
            low = tau;
        }
        let dj = shifted[j] - tau;
        let eta = if last {
            let c = w - dj * s.dpsi;
            dj + s.dpsi * dj * dj / c
        } else {
            let dk = shifted[j + 1] - tau;
            let a = (dj + dk) * w - dj * dk * (s.dpsi + s.dphi);
            let b = dj * dk * w;
            let c = w - dj * s.dpsi - dk * s.dphi;
            let root = (a * a - 4.0 * b * c).abs().sqrt();
            if c == 0.0 {
                b / a
            } else if a <= 0.0 {
                (a - root) / (2.0 * c)
            } else {
                2.0 * b / (a + root)
            }
        };
        let mut next = tau + eta;
        if next > low && next < high {
            // The model's steps converge quadratically: after a step of 1e-10 of the offset,
            // the error is far below the rounding of the offset, and one more evaluation
            // (of which each root takes four or five) would only confirm it.
            if eta.abs() <= CONVERGED_STEP * next.abs() {
                return Some(next);
            }
        } else {
            next = 0.5 * (low + high);
        }
        if next == tau || !(next > low && next < high) {
            // The bracket is as narrow as the doubles allow.
            return Some(tau);
        }
        tau = next;
    }
    None
}

/// `dlaed3`: the eigenvectors of `diag(poles) + rho z z^T`, as the rows of a `k x k` matrix
/// (row `j` is the vector of root `j`), from Gu and Eisenstat's `z`, the one for which the
/// computed roots are exact.
#[inline(always)]
fn rank_one_vectors(poles: &[f64], z: &[f64], roots: &[Root]) -> Option<Vec<f64>> {
    let k = poles.len();
    // w_i = prod_j (poles_i - root_j) / prod_{j != i} (poles_i - poles_j) = -rho zhat_i^2,
    // one factor at a time in the order of j (the products of all factors could leave the
    // range of the doubles); the loops over i run without a branch, so they vectorise.
    let mut w = vec![1.0; k];
    let mut gaps = vec![0.0; k];
    for (j, root) in roots.iter().enumerate() {
        root.gaps(poles, &mut gaps);
        let pj = poles[j];
        for ((wi, g), p) in w[..j].iter_mut().zip(&gaps[..j]).zip(&poles[..j]) {
            *wi *= g / (p - pj);
        }
        w[j] *= gaps[j];
        for ((wi, g), p) in w[j + 1..].iter_mut().zip(&gaps[j + 1..]).zip(&poles[j + 1..]) {
            *wi *= g / (p - pj);
        }
    }
    let zhat: Vec<f64> = w.iter().zip(z).map(|(w, z)| (-w).sqrt().copysign(*z)).collect();
    let mut u = scratch(k * k);
    for (row, root) in u.chunks_exact_mut(k).zip(roots) {
        root.gaps(poles, &mut gaps);
        for ((x, zh), g) in row.iter_mut().zip(&zhat).zip(&gaps) {
            *x = zh / g;
        }
        let norm = sum_of_squares(row).sqrt();
        for x in row.iter_mut() {
            *x /= norm;
        }
    }
    u.iter().all(|x| x.is_finite()).then_some(u)
}

/// `sum x_i^2` with eight partial sums folded in a fixed order.
#[inline(always)]
fn sum_of_squares(x: &[f64]) -> f64 {
    let mut partial = [0.0; 8];
    let blocks = x.chunks_exact(8);
    let rest = blocks.remainder();
    for b in blocks {
        for l in 0..8 {
            partial[l] = b[l].mul_add(b[l], partial[l]);
        }
    }
    for (l, v) in rest.iter().enumerate() {
        partial[l] = v.mul_add(*v, partial[l]);
    }
    ((partial[0] + partial[4]) + (partial[1] + partial[5]))
        + ((partial[2] + partial[6]) + (partial[3] + partial[7]))
}

/// The merged eigenvectors (rows of the returned `k x n` matrix): vector `j` is
/// `sum_i u[j][i] vectors[kept_i]`. A column lives in the top rows, the bottom rows or both:
/// the top rows sum over the columns that have entries there, and so do the bottom rows (half
/// the products of one whole product).
#[inline(always)]
fn merge_products(
    vectors: &[f64],
    kept: &[usize],
    support: &[Support],
    u: &[f64],
    m: usize,
    n: usize,
) -> Vec<f64> {
    let k = kept.len();
    let mut out = scratch(k * n);
    for (rows, skip) in [(0..m, Support::Bottom), (m..n, Support::Top)] {
        let used: Vec<usize> = (0..k).filter(|&i| support[kept[i]] != skip).collect();
        if used.is_empty() {
            continue;
        }
        let len = rows.len();
        // a (k x used): u's columns of the used kept vectors; b (used x len): their rows.
        let mut a = scratch(k * used.len());
        for (row, u_row) in a.chunks_exact_mut(used.len()).zip(u.chunks_exact(k)) {
            for (x, &i) in row.iter_mut().zip(&used) {
                *x = u_row[i];
            }
        }
        let mut b = scratch_empty(used.len() * len);
        for &i in &used {
            let c = kept[i];
            b.extend_from_slice(&vectors[c * n + rows.start..c * n + rows.end]);
        }
        let c = super::multiply(&a, &b, k, used.len(), len);
        for (j, row) in c.chunks_exact(len).enumerate() {
            out[j * n + rows.start..j * n + rows.end].copy_from_slice(row);
        }
        recycle(a);
        recycle(b);
        recycle(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::Rng;
    use rand::{Rng as _, SeedableRng};

    /// max |T q_j - lambda_j q_j| and max |Q^T Q - I| of a tridiagonal decomposition.
    fn errors(diag: &[f64], off: &[f64], values: &[f64], q: &[f64]) -> (f64, f64) {
        let n = diag.len();
        let col = |j: usize| q[j * n..(j + 1) * n].iter().copied();
        let mut residual: f64 = 0.0;
        for (j, value) in values.iter().enumerate() {
            let v: Vec<f64> = col(j).collect();
            for i in 0..n {
                let mut t = diag[i] * v[i];
                if i > 0 {
                    t += off[i - 1] * v[i - 1];
                }
                if i + 1 < n {
                    t += off[i] * v[i + 1];
                }
                residual = residual.max((t - value * v[i]).abs());
            }
        }
        let mut orthogonality: f64 = 0.0;
        for j in 0..n {
            for l in 0..=j {
                let dot: f64 = col(j).zip(col(l)).map(|(a, b)| a * b).sum();
                let expected = if j == l { 1.0 } else { 0.0 };
                orthogonality = orthogonality.max((dot - expected).abs());
            }
        }
        (residual, orthogonality)
    }

    fn check(diag: &[f64], off: &[f64], what: &str) {
        let mut values = diag.to_vec();
        let q = eigenvectors(&mut values, off).unwrap_or_else(|| panic!("{what}: no result"));
        assert!(values.windows(2).all(|w| w[0] <= w[1]), "{what}: not ascending");
        let scale =
            diag.iter().chain(off).fold(0.0f64, |a, x| a.max(x.abs())).max(f64::MIN_POSITIVE);
        let (residual, orthogonality) = errors(diag, off, &values, &q);
        let n = diag.len() as f64;
        assert!(residual <= 50.0 * n * f64::EPSILON * scale, "{what}: residual {residual:e}");
        assert!(
            orthogonality <= 50.0 * n * f64::EPSILON,
            "{what}: orthogonality {orthogonality:e}"
        );
    }

    fn random(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = Rng::seed_from_u64(seed);
        let diag = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let off = (0..n - 1).map(|_| rng.gen_range(-1.0..1.0)).collect();
        (diag, off)
    }

    #[test]
    fn divide_and_conquer_decomposes_random_tridiagonal_matrices() {
        for n in [1, 2, 33, 64, 65, 100, 232] {
            let (diag, off) = random(n, n as u64);
            check(&diag, &off, &format!("random n = {n}"));
        }
    }

    #[test]
    fn divide_and_conquer_works_at_any_scale() {
        let (diag, off) = random(120, 4);
        for scale in [1e-300, 1e-150, 1e150, 1e300] {
            let d: Vec<f64> = diag.iter().map(|x| x * scale).collect();
            let o: Vec<f64> = off.iter().map(|x| x * scale).collect();
            check(&d, &o, &format!("scale {scale:e}"));
        }
        assert!(eigenvectors(&mut [f64::NAN; 40], &[0.0; 39]).is_none());
        assert_eq!(eigenvectors(&mut [], &[]), Some(vec![]));
    }

    #[test]
    fn divide_and_conquer_deflates_clusters_and_zero_couplings() {
        let n = 150;
        // The Wilkinson-like matrix: pairs of nearly equal eigenvalues.
        let diag: Vec<f64> = (0..n).map(|i| (i as f64 - 75.0).abs()).collect();
        check(&diag, &vec![1.0; n - 1], "Wilkinson");
        // The identity plus tiny couplings: one tight cluster (CMA-ES's first covariances).
        let (_, off) = random(n, 5);
        let tiny: Vec<f64> = off.iter().map(|x| 1e-9 * x).collect();
        check(&vec![1.0; n], &tiny, "identity plus 1e-9");
        // Exactly repeated eigenvalues and zero couplings (rho = 0 at the split).
        check(&vec![2.0; n], &vec![0.0; n - 1], "2 I");
        let mut off = vec![1.0; n - 1];
        off[n / 2 - 1] = 0.0;
        check(&vec![0.5; n], &off, "decoupled halves");
        // Graded: entries over twenty orders of magnitude.
        let diag: Vec<f64> = (0..n).map(|i| 10f64.powf(-(i as f64) / 8.0)).collect();
        let off: Vec<f64> = (0..n - 1).map(|i| 10f64.powf(-(i as f64) / 8.0 - 0.5)).collect();
        check(&diag, &off, "graded");
        // The 1-2-1 matrix (its eigenvalues are known in closed form).
        let mut values = vec![2.0; n];
        let off = vec![-1.0; n - 1];
        check(&values.clone(), &off, "1-2-1");
        eigenvectors(&mut values, &off).unwrap();
        for (j, v) in values.iter().enumerate() {
            let exact = 2.0 - 2.0 * (std::f64::consts::PI * (j + 1) as f64 / (n + 1) as f64).cos();
            assert!((v - exact).abs() < 1e-13, "1-2-1: eigenvalue {j}: {v} vs {exact}");
        }
    }
}
