//! Symmetric eigendecomposition for CMA-ES: Householder reduction to tridiagonal form (EISPACK
//! `tred2`, as in JAMA), the tridiagonal matrix's eigenvectors by divide and conquer
//! ([`tridiagonal`], with the implicit QL algorithm `tql2` for its small blocks and as the
//! fallback), and the vectors taken back through the reflectors in blocks
//! ([`back_transform`]). The reduction's storage is kept transposed, so that every inner loop
//! runs over contiguous memory and the eigenvectors come out as rows.

use crate::simd::InstructionSet;

/// Eigenvalues (ascending) and unit eigenvectors of a symmetric matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct SymmetricEigen {
    /// Eigenvalues, ascending.
    pub values: Vec<f64>,
    /// Eigenvector `j` is `vectors[j * n .. (j + 1) * n]` (row-major: one eigenvector per row).
    pub vectors: Vec<f64>,
}

/// Eigendecomposition of the symmetric `n x n` row-major matrix `a` (only needs to be symmetric;
/// both triangles are read). `a = sum_j values[j] * v_j v_j^T`.
///
/// Runs with AVX-512 or AVX2 (with FMA) where the CPU has it ([`InstructionSet::detect`], which
/// `SHOAL_SIMD` caps). The code sums in a fixed order and writes every fused multiply-add as
/// `f64::mul_add`, which is an FMA instruction there and libm's correctly rounded `fma` on older
/// CPUs (much slower, the same bits): the result is the same bits on every CPU.
pub fn symmetric_eigen(a: &[f64], n: usize) -> SymmetricEigen {
    symmetric_eigen_on(InstructionSet::detect(), a, n)
}

/// [`symmetric_eigen`] on instruction set `isa`, which the CPU must have.
fn symmetric_eigen_on(isa: InstructionSet, a: &[f64], n: usize) -> SymmetricEigen {
    assert_eq!(a.len(), n * n, "symmetric_eigen: matrix must be n x n");
    match isa {
        // SAFETY: `isa` is AVX-512 only where the CPU supports AVX-512F and FMA
        // (`InstructionSet::detect`, or a test's `InstructionSet::available`).
        #[cfg(target_arch = "x86_64")]
        InstructionSet::Avx512 => unsafe { symmetric_eigen_avx512(a, n) },
        // SAFETY: as above, for AVX2 and FMA.
        #[cfg(target_arch = "x86_64")]
        InstructionSet::Avx2 => unsafe { symmetric_eigen_avx2(a, n) },
        _ => eigen(a, n),
    }
}

/// [`eigen`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn symmetric_eigen_avx2(a: &[f64], n: usize) -> SymmetricEigen {
    eigen(a, n)
}

/// [`eigen`] compiled for AVX-512.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn symmetric_eigen_avx512(a: &[f64], n: usize) -> SymmetricEigen {
    eigen(a, n)
}

/// The decomposition of [`symmetric_eigen`]; inlined (with its parts) into each instruction set's
/// caller so that all of it is compiled for that instruction set.
#[inline(always)]
fn eigen(a: &[f64], n: usize) -> SymmetricEigen {
    if n == 0 {
        return SymmetricEigen { values: vec![], vectors: vec![] };
    }
    // `u[b * n + a]` holds JAMA's `V[a][b]`: the algorithm runs on the transpose.
    let mut u = scratch(n * n);
    u.copy_from_slice(a);
    let mut d = vec![0.0; n];
    let mut e = vec![0.0; n];
    reduce(&mut u, &mut d, &mut e, n);
    // The tridiagonal matrix's eigenvectors by divide and conquer, then taken back through the
    // reflectors (see `back_transform`). Its diagonal is the reduced matrix's.
    let mut values: Vec<f64> = (0..n).map(|j| u[j * n + j]).collect();
    if let Some(q) = tridiagonal::eigenvectors(&mut values, &e[1..]) {
        let vectors = back_transform(q, &u, &d, n);
        recycle(u);
        return SymmetricEigen { values, vectors };
    }
    // A merge failed (see `tridiagonal`): the QL iteration with vectors, which always ends.
    accumulate(&mut u, &mut d, n);
    e[0] = 0.0;
    diagonalise(&mut u, &mut d, &mut e, n);
    let (values, vectors) = sorted_rows(&d, &u, n);
    recycle(u);
    SymmetricEigen { values, vectors }
}

/// The values `d` ascending (ties by index), and the rows of `u` (`n` long each) in that order.
fn sorted_rows(d: &[f64], u: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let order = tridiagonal::ascending(d);
    let values = order.iter().map(|&i| d[i]).collect();
    let mut vectors = Vec::with_capacity(order.len() * n);
    for &i in &order {
        vectors.extend_from_slice(&u[i * n..(i + 1) * n]);
    }
    (values, vectors)
}

/// `sum a_k b_k` with 32 running partial sums, in a fixed order so that the result depends on
/// nothing but the inputs: blocks of 32 products go to the 32 sums (four vector registers of
/// AVX-512, whose additions overlap), a remaining block of 8 to the first 8, the last few to a
/// scalar tail; then the sums are folded pairwise. One running sum, or one register of them,
/// would be bound by the latency of floating-point addition (the tridiagonalisation's dot
/// products took 15 % of CMA-ES with eight sums).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut partial = [0.0; 32];
    let (a_blocks, b_blocks) = (a.chunks_exact(32), b.chunks_exact(32));
    let (a_rest, b_rest) = (a_blocks.remainder(), b_blocks.remainder());
    for (x, y) in a_blocks.zip(b_blocks) {
        for j in 0..32 {
            partial[j] = x[j].mul_add(y[j], partial[j]);
        }
    }
    let (a_eights, b_eights) = (a_rest.chunks_exact(8), b_rest.chunks_exact(8));
    let (a_rest, b_rest) = (a_eights.remainder(), b_eights.remainder());
    for (x, y) in a_eights.zip(b_eights) {
        for j in 0..8 {
            partial[j] = x[j].mul_add(y[j], partial[j]);
        }
    }
    let tail = a_rest.iter().zip(b_rest).fold(0.0, |sum, (x, y)| x.mul_add(*y, sum));
    let mut eight = [0.0; 8];
    for j in 0..8 {
        eight[j] = (partial[j] + partial[j + 8]) + (partial[j + 16] + partial[j + 24]);
    }
    (eight[0] + eight[4])
        + (eight[1] + eight[5])
        + (eight[2] + eight[6])
        + (eight[3] + eight[7])
        + tail
}

/// Reflectors applied a block at a time: 32 per block.
const REFLECTOR_BLOCK: usize = 32;

/// The eigenvectors of the reduced matrix (the rows of `q`) taken back to eigenvectors of the
/// original one: `q H_1 H_2 ... H_{n-1}`, the product [`accumulate`] forms, applied to `q` without
/// forming it. Step `s` of [`reduce`] left its reflector `v_s` (`s` entries) in row `s` of `u`
/// and `h_s` in `d[s]`: `H_s = I - v_s v_s^T / h_s` (the identity where `h_s` is 0).
///
/// A block of reflectors is one `I - V T V^T` (LAPACK's compact WY form, `dlarft`), applied as
/// two matrix products: `q <- q - ((q V) T) V^T`. Forming the transformation row by row and then
/// multiplying took three times as long (dot products and updates of short rows).
#[inline(always)]
fn back_transform(mut q: Vec<f64>, u: &[f64], d: &[f64], n: usize) -> Vec<f64> {
    let mut first = 1;
    while first < n {
        let last = (first + REFLECTOR_BLOCK).min(n);
        let b = last - first;
        let len = last - 1;
        // V (len x b): column t is reflector first + t, zero below its length.
        let mut v = scratch(len * b);
        let mut vt = scratch(b * len);
        let mut tau = vec![0.0; b];
        for t in 0..b {
            let s = first + t;
            tau[t] = if d[s] != 0.0 { 1.0 / d[s] } else { 0.0 };
            for (k, x) in u[s * n..s * n + s].iter().enumerate() {
                v[k * b + t] = *x;
                vt[t * len + k] = *x;
            }
        }
        // T (b x b, upper triangular): H_first ... H_last-1 = I - V T V^T, column k from
        // T[..k, ..k] and the products v_l . v_k (plain loops: a closure here was compiled
        // without the caller's instruction set, its multiply-adds calls to libm).
        let gram = multiply(&vt, &v, b, len, b);
        let mut tt = vec![0.0; b * b];
        for k in 0..b {
            tt[k * b + k] = tau[k];
            for t in 0..k {
                let mut sum = 0.0;
                for l in t..k {
                    sum = tt[t * b + l].mul_add(gram[l * b + k], sum);
                }
                tt[t * b + k] = -tau[k] * sum;
            }
        }
        recycle(gram);
        // q[.., ..len] -= ((q[.., ..len] V) T) V^T.
        let mut w = scratch(n * b);
        product::<false>(Strided { data: &q, stride: n }, &v, &mut w, b, (n, len, b));
        let wt = multiply(&w, &tt, n, b, b);
        product::<true>(Strided { data: &wt, stride: b }, &vt, &mut q, n, (n, b, len));
        for buffer in [v, vt, w, wt] {
            recycle(buffer);
        }
        first = last;
    }
    q
}

/// `tred2`'s first loop, the Householder reduction: leaves the off-diagonal in `e`, the
/// diagonal on `u`'s, the reflectors in `u` and their norms in `d`, for [`back_transform`] (or
/// [`accumulate`]).
#[inline(always)]
fn reduce(u: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize) {
    let at = |a: usize, b: usize| b * n + a;
    for j in 0..n {
        d[j] = u[at(n - 1, j)];
    }
    for i in (1..n).rev() {
        let scale: f64 = d[..i].iter().map(|x| x.abs()).sum();
        let mut h = 0.0;
        if scale == 0.0 {
            e[i] = d[i - 1];
            for j in 0..i {
                d[j] = u[at(i - 1, j)];
                u[at(i, j)] = 0.0;
                u[at(j, i)] = 0.0;
            }
        } else {
            for dk in d[..i].iter_mut() {
                *dk /= scale;
                h += *dk * *dk;
            }
            let mut f = d[i - 1];
            let mut g = h.sqrt();
            if f > 0.0 {
                g = -g;
            }
            e[i] = scale * g;
            h -= f * g;
            d[i - 1] = f - g;
            e[..i].fill(0.0);
            for j in 0..i {
                f = d[j];
                u[at(j, i)] = f;
                // Column j of V below the diagonal is row j of u, contiguous.
                let col = &u[j * n..j * n + i];
                g = e[j] + col[j] * f + dot(&col[j + 1..i], &d[j + 1..i]);
                for (ek, ck) in e[j + 1..i].iter_mut().zip(&col[j + 1..i]) {
                    *ek += ck * f;
                }
                e[j] = g;
            }
            f = 0.0;
            for j in 0..i {
                e[j] /= h;
                f += e[j] * d[j];
            }
            let hh = f / (h + h);
            for j in 0..i {
                e[j] -= hh * d[j];
            }
            for j in 0..i {
                f = d[j];
                g = e[j];
                let col = &mut u[j * n + j..j * n + i];
                for ((ck, ek), dk) in col.iter_mut().zip(&e[j..i]).zip(&d[j..i]) {
                    *ck -= f.mul_add(*ek, g * dk);
                }
                d[j] = u[at(i - 1, j)];
                u[at(i, j)] = 0.0;
            }
        }
        d[i] = h;
    }
}

/// `tred2`'s second loop: turns the reflectors left in `u` by the reduction into the
/// transformation, and `d` into the diagonal of the tridiagonal matrix. Used where the QL
/// iteration runs on the whole matrix (the divide and conquer's fallback).
///
/// Step `i` applies the reflector held in row `i + 1` to rows `0..=i`. Each row's steps read
/// only that row and the reflectors, which no step changes before it uses them: so the
/// reflectors are copied out first, and the rows go through their steps a block of eight at a
/// time (the block, 15 KB, stays in L1 while the reflectors stream past once per block, where
/// step after step over all rows streamed the whole triangle from L2 twice). Every row sees
/// the same operations in the same order as in `tred2`: the same bits.
#[inline(always)]
fn accumulate(u: &mut [f64], d: &mut [f64], n: usize) {
    // Step i's reflector and its copy divided by h_i = d[i + 1], at i (i + 1) / 2.
    let packed = n * n.saturating_sub(1) / 2;
    let (mut reflectors, mut scaled) = (scratch_empty(packed), scratch_empty(packed));
    for i in 0..n.saturating_sub(1) {
        let h = d[i + 1];
        let next = &u[(i + 1) * n..(i + 1) * n + i + 1];
        reflectors.extend_from_slice(next);
        if h != 0.0 {
            scaled.extend(next.iter().map(|v| v / h));
        } else {
            scaled.extend(next.iter().map(|_| 0.0));
        }
    }
    // What the steps before row j's first one leave in it: step j - 1 zeroes its reflector
    // part, step j moves the diagonal entry to the last column (where it waits for `d`) and
    // puts a 1 in its place.
    for j in 0..n {
        let row = &mut u[j * n..(j + 1) * n];
        row[..j].fill(0.0);
        if j + 1 < n {
            row[n - 1] = row[j];
            row[j] = 1.0;
        }
    }
    const ROWS: usize = 8;
    for first in (0..n.saturating_sub(1)).step_by(ROWS) {
        let rows = first..(first + ROWS).min(n - 1);
        for i in first..n - 1 {
            if d[i + 1] == 0.0 {
                continue;
            }
            let at = i * (i + 1) / 2;
            let (next, scaled) = (&reflectors[at..at + i + 1], &scaled[at..at + i + 1]);
            for j in rows.start..rows.end.min(i + 1) {
                let col = &mut u[j * n..j * n + i + 1];
                let g = dot(next, col);
                for (c, dk) in col.iter_mut().zip(scaled) {
                    *c = (-g).mul_add(*dk, *c);
                }
            }
        }
    }
    for j in 0..n {
        d[j] = u[j * n + n - 1];
        u[j * n + n - 1] = 0.0;
    }
    if n > 0 {
        u[n * n - 1] = 1.0;
    }
    recycle(reflectors);
    recycle(scaled);
}

/// `sqrt(a^2 + b^2)` without overflow or underflow: the plain formula where the squares are
/// safely inside the normal range, else scaled by the larger magnitude. libm's `hypot`, which is
/// correctly rounded in every case, took 10 % of CMA-ES's time in the QL sweeps' serial
/// recurrence; this is within an ulp or two, which the iteration does not notice.
#[inline(always)]
fn hypot(a: f64, b: f64) -> f64 {
    let (a, b) = (a.abs(), b.abs());
    let (big, small) = if a > b { (a, b) } else { (b, a) };
    if big < 1e150 && small > 1e-150 {
        (a * a + b * b).sqrt()
    } else if big == 0.0 || big.is_infinite() {
        big
    } else {
        let r = small / big;
        big * (1.0 + r * r).sqrt()
    }
}

/// `tql2` on the transposed storage: each rotation mixes two contiguous rows of `u`.
#[inline(always)]
fn diagonalise(u: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize) {
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    let mut f = 0.0;
    let mut tst1: f64 = 0.0;
    let eps = f64::EPSILON;
    // The rotations only ever mix rows of `u`, and never depend on it: they are computed first
    // and applied later, many sweeps at a time (see `Sweeps`).
    let mut sweeps = Sweeps::default();
    for l in 0..n {
        tst1 = tst1.max(d[l].abs() + e[l].abs());
        let mut m = l;
        while m < n - 1 && e[m].abs() > eps * tst1 {
            m += 1;
        }
        if m > l {
            let mut iterations = 0;
            loop {
                iterations += 1;
                let g = d[l];
                let p = (d[l + 1] - g) / (2.0 * e[l]);
                let mut r = hypot(p, 1.0);
                if p < 0.0 {
                    r = -r;
                }
                d[l] = e[l] / (p + r);
                d[l + 1] = e[l] * (p + r);
                let dl1 = d[l + 1];
                let h = g - d[l];
                for di in d.iter_mut().skip(l + 2) {
                    *di -= h;
                }
                f += h;
                let el1 = e[l + 1];
                let (c, s, s2, c3) = ql_sweep(d, e, l, m, sweeps.begin(m, m - l));
                if sweeps.rotations.len() >= Sweeps::CAPACITY {
                    sweeps.apply(u, n);
                }
                let p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
                // EISPACK gives up after 30 iterations; twice that only guards against an
                // endless loop on pathological input (each iteration converges cubically).
                if e[l].abs() <= eps * tst1 || iterations >= 60 {
                    break;
                }
            }
        }
        d[l] += f;
        e[l] = 0.0;
    }
    sweeps.apply(u, n);
}

/// One QL sweep's chain of Givens rotations, rows `m` up to `l` of the tridiagonal matrix
/// (`tql2`'s inner loop): updates `d` and `e`, writes rotation `k` (rows `m - 1 - k` and
/// `m - k`) to `rotations[k]`, and returns the last `c`, `s`, the `s` and `c` before (`s2`,
/// `c3`) for the sweep's closing step.
///
/// A function of its own, never inlined, on purpose: the loop is one long chain of dependent
/// square roots and divisions, and inside the whole decomposition the compiler kept `p` and
/// `s` on the stack, adding a store and a load to every link. It has no fused multiply-add,
/// so it computes the same bits in every instruction set.
#[inline(never)]
fn ql_sweep(
    d: &mut [f64],
    e: &mut [f64],
    l: usize,
    m: usize,
    rotations: &mut [(f64, f64)],
) -> (f64, f64, f64, f64) {
    let (d, e) = (&mut d[..=m], &mut e[..=m]);
    let mut p = d[m];
    let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
    let (mut s, mut s2) = (0.0, 0.0);
    for (slot, i) in rotations.iter_mut().zip((l..m).rev()) {
        c3 = c2;
        c2 = c;
        s2 = s;
        let g = c * e[i];
        let h = c * p;
        let r = hypot(p, e[i]);
        e[i + 1] = s * r;
        s = e[i] / r;
        c = p / r;
        p = c * d[i] - s * g;
        d[i + 1] = h + s * (c * g + s * d[i]);
        *slot = (c, s);
    }
    (c, s, s2, c3)
}

/// QL sweeps whose Givens rotations are waiting to be applied to `u`: sweep `k` starts at row
/// `m_k` and holds `rotations[starts[k]..starts[k + 1]]` (see [`rotate_strip`]).
///
/// Applied one sweep at a time, each rotation streams two whole rows (the matrix, 430 KB at
/// n = 232, lives in L2) for six flops an element; it was a third of CMA-ES's time. Applied
/// strip by strip of 16 columns (then 8, 4, 1) through every pending sweep, the strip (30 KB)
/// stays in L1 (24 columns measured slower: 45 KB is about all of L1).
/// Each element still sees the same rotations in the same order: the same bits.
#[derive(Debug, Default)]
struct Sweeps {
    rows: Vec<usize>,
    starts: Vec<usize>,
    rotations: Vec<(f64, f64)>,
}

impl Sweeps {
    /// Pending rotations (16 bytes each) that trigger an application: 1 MB, which bounds the
    /// memory on matrices that need many sweeps.
    const CAPACITY: usize = 1 << 16;

    /// A new sweep from row `m`: its `len` rotations' slots, to fill in place (a `push` in the
    /// sweep's loop would put a call in it).
    fn begin(&mut self, m: usize, len: usize) -> &mut [(f64, f64)] {
        let first = self.rotations.len();
        self.rows.push(m);
        self.starts.push(first);
        self.rotations.resize(first + len, (0.0, 0.0));
        &mut self.rotations[first..]
    }

    #[inline(always)]
    fn apply(&mut self, u: &mut [f64], n: usize) {
        const STRIP: usize = 16;
        self.starts.push(self.rotations.len());
        let sweeps: Vec<(usize, &[(f64, f64)])> = self
            .rows
            .iter()
            .zip(self.starts.windows(2))
            .map(|(&m, range)| (m, &self.rotations[range[0]..range[1]]))
            .collect();
        let mut start = 0;
        while start + STRIP <= n {
            for &(m, rotations) in &sweeps {
                rotate_strip::<STRIP>(u, n, m, rotations, start);
            }
            start += STRIP;
        }
        while start + 8 <= n {
            for &(m, rotations) in &sweeps {
                rotate_strip::<8>(u, n, m, rotations, start);
            }
            start += 8;
        }
        while start + 4 <= n {
            for &(m, rotations) in &sweeps {
                rotate_strip::<4>(u, n, m, rotations, start);
            }
            start += 4;
        }
        while start < n {
            for &(m, rotations) in &sweeps {
                rotate_strip::<1>(u, n, m, rotations, start);
            }
            start += 1;
        }
        self.rows.clear();
        self.starts.clear();
        self.rotations.clear();
    }
}

/// Applies one QL sweep's Givens rotations to columns `start .. start + W` of the rows of `u`:
/// `rotations[k]` mixes rows `i = m - 1 - k` and `i + 1` as
/// `(row_i, row_i+1) <- (c row_i - s row_i+1, s row_i + c row_i+1)`, in that order.
///
/// Row `i + 1` is final after rotation `k` and row `i` only feeds rotation `k + 1`, so the
/// carried row stays in registers: one load and one store per element and rotation.
#[inline(always)]
fn rotate_strip<const W: usize>(
    u: &mut [f64],
    n: usize,
    m: usize,
    rotations: &[(f64, f64)],
    start: usize,
) {
    // Checked once here, so that the loop's row accesses need no bounds checks: rows
    // `m - len ..= m` exist and columns `start .. start + W` lie inside a row.
    assert!(
        rotations.len() <= m && m < n && start + W <= n && u.len() >= n * n,
        "rotate_strip: sweep outside the matrix"
    );
    let base = u.as_mut_ptr();
    // SAFETY: every row index below is in `m - rotations.len() ..= m` and `m < n`, every
    // column in `start .. start + W` with `start + W <= n`, and `u` holds `n * n` values
    // (asserted above); the strips of two different rows never overlap, and `u` is not
    // otherwise borrowed while the pointers are used.
    unsafe {
        let strip = |row: usize| base.add(row * n + start);
        let mut carried = [0.0; W];
        std::ptr::copy_nonoverlapping(strip(m), carried.as_mut_ptr(), W);
        let mut below = strip(m);
        for &(c, s) in rotations {
            let above = below.sub(n);
            let mut row = [0.0; W];
            std::ptr::copy_nonoverlapping(above, row.as_mut_ptr(), W);
            let mut done = [0.0; W];
            for ((d, h), a) in done.iter_mut().zip(carried.iter_mut()).zip(&row) {
                let b = *h;
                // The carried row's chain is one fused multiply-add a rotation; the products
                // of `a` are off it.
                *d = c.mul_add(b, s * *a);
                *h = (-s).mul_add(b, c * *a);
            }
            std::ptr::copy_nonoverlapping(done.as_ptr(), below, W);
            below = above;
        }
        std::ptr::copy_nonoverlapping(carried.as_ptr(), below, W);
    }
}

/// Runs `$imp` compiled for AVX-512 or AVX2 where the CPU has it ([`InstructionSet::detect`],
/// which `SHOAL_SIMD` caps), else as built: `$name` is a safe function, `$imp` its body inlined
/// into each version.
macro_rules! with_simd {
    ($(#[$doc:meta])* fn $name:ident($($arg:ident: $ty:ty),*) $(-> $ret:ty)? = $imp:ident) => {
        $(#[$doc])*
        pub(crate) fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,fma")]
                unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
                    $imp($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    $imp($($arg),*)
                }
                match InstructionSet::detect() {
                    // SAFETY: `detect` gives AVX-512 only where the CPU supports AVX-512F and FMA.
                    InstructionSet::Avx512 => return unsafe { avx512($($arg),*) },
                    // SAFETY: `detect` gives AVX2 only where the CPU supports AVX2 and FMA.
                    InstructionSet::Avx2 => return unsafe { avx2($($arg),*) },
                    InstructionSet::Baseline => {}
                }
            }
            $imp($($arg),*)
        }
    };
}

mod tridiagonal;

thread_local! {
    /// Buffers handed back by [`recycle`], for [`scratch`] to reuse.
    static POOL: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A zeroed buffer of `len` doubles, in the memory of a recycled one where one is big enough.
///
/// CMA-ES at n = 232 works on matrices of 200 to 430 KB. Allocated fresh each time, the
/// allocator takes them from the system and gives them back when they are freed, and every
/// first touch of a page faults: about 400 faults per eigendecomposition, 0.4 ms of its 5 ms
/// on the developers' machine (`perf stat -e page-faults`).
fn scratch(len: usize) -> Vec<f64> {
    let mut buffer = scratch_empty(len);
    buffer.resize(len, 0.0);
    buffer
}

/// An empty buffer with room for `len` doubles, to fill by `extend` (see [`scratch`]).
fn scratch_empty(len: usize) -> Vec<f64> {
    let reused = POOL.with(|pool| {
        let mut pool = pool.borrow_mut();
        // The smallest that fits, so that the big ones stay for the big requests.
        let fit = (0..pool.len())
            .filter(|&i| pool[i].capacity() >= len)
            .min_by_key(|&i| pool[i].capacity());
        fit.map(|i| pool.swap_remove(i))
    });
    let mut buffer = reused.unwrap_or_else(|| Vec::with_capacity(len));
    buffer.clear();
    buffer
}

/// Hands `buffer` back to [`scratch`]. Kept per thread: the sixteen biggest buffers of 32 KB to
/// 8 MB (smaller ones are cheap to allocate).
pub(crate) fn recycle(buffer: Vec<f64>) {
    const SMALLEST: usize = 1 << 12;
    const BIGGEST: usize = 1 << 20;
    const KEPT: usize = 16;
    if !(SMALLEST..=BIGGEST).contains(&buffer.capacity()) {
        return;
    }
    POOL.with(|pool| {
        let mut pool = pool.borrow_mut();
        if pool.len() < KEPT {
            pool.push(buffer);
        } else if let Some(i) = (0..pool.len()).min_by_key(|&i| pool[i].capacity()) {
            if pool[i].capacity() < buffer.capacity() {
                pool[i] = buffer;
            }
        }
    });
}

/// The row-major product `a b` of `a` (`rows x inner`) and `b` (`inner x cols`). Each entry
/// starts at 0 and adds `a[i][t] b[t][j]` for `t = 0, 1, ...` in order, fused, whatever the
/// tiling: the same bits on every instruction set.
#[inline(always)]
fn multiply(a: &[f64], b: &[f64], rows: usize, inner: usize, cols: usize) -> Vec<f64> {
    assert!(a.len() == rows * inner && b.len() == inner * cols, "multiply: sizes");
    let mut c = scratch(rows * cols);
    product::<false>(Strided { data: a, stride: inner }, b, &mut c, cols, (rows, inner, cols));
    c
}

/// Rows of a row-major matrix `stride` apart (a matrix's first columns, when the stride is
/// longer than a row of the product).
#[derive(Clone, Copy)]
struct Strided<'a> {
    data: &'a [f64],
    stride: usize,
}

/// `c = a b` (or `c -= a b` with `SUBTRACT`) for `a` (`rows x inner`), `b` (`inner x cols`,
/// contiguous) and `c` (rows `c_stride` apart). Each product's sum starts at 0 and adds
/// `a[i][t] b[t][j]` for `t = 0, 1, ...` in order, fused, whatever the tiling: the same bits on
/// every instruction set.
#[inline(always)]
fn product<const SUBTRACT: bool>(
    a: Strided,
    b: &[f64],
    c: &mut [f64],
    c_stride: usize,
    (rows, inner, cols): (usize, usize, usize),
) {
    assert!(
        b.len() == inner * cols
            && (rows == 0
                || (a.data.len() >= (rows - 1) * a.stride + inner
                    && c.len() >= (rows - 1) * c_stride + cols)),
        "product: sizes"
    );
    let mut start = 0;
    while start + 16 <= cols {
        product_tile::<16, SUBTRACT>(a, b, c, c_stride, (rows, inner, cols), start);
        start += 16;
    }
    while start + 4 <= cols {
        product_tile::<4, SUBTRACT>(a, b, c, c_stride, (rows, inner, cols), start);
        start += 4;
    }
    while start < cols {
        product_tile::<1, SUBTRACT>(a, b, c, c_stride, (rows, inner, cols), start);
        start += 1;
    }
}

/// Columns `start .. start + W` of [`product`], four rows at a time with their sums in
/// registers, while the tile of `b` (at most 16 columns by `inner` rows) stays in L1.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // `t` indexes four rows of `a` at once
fn product_tile<const W: usize, const SUBTRACT: bool>(
    a: Strided,
    b: &[f64],
    c: &mut [f64],
    c_stride: usize,
    (rows, inner, cols): (usize, usize, usize),
    start: usize,
) {
    const ROWS: usize = 4;
    let tile =
        |t: usize| -> &[f64; W] { b[t * cols + start..t * cols + start + W].try_into().unwrap() };
    let a_row = |i: usize| &a.data[i * a.stride..i * a.stride + inner];
    let store = |c: &mut [f64], i: usize, sum: &[f64; W]| {
        let out = &mut c[i * c_stride + start..i * c_stride + start + W];
        if SUBTRACT {
            for (x, s) in out.iter_mut().zip(sum) {
                *x -= s;
            }
        } else {
            out.copy_from_slice(sum);
        }
    };
    let mut i = 0;
    while i + ROWS <= rows {
        let a_rows: [&[f64]; ROWS] = std::array::from_fn(|r| a_row(i + r));
        let mut sums = [[0.0; W]; ROWS];
        for t in 0..inner {
            let bt = tile(t);
            for r in 0..ROWS {
                let x = a_rows[r][t];
                for w in 0..W {
                    sums[r][w] = x.mul_add(bt[w], sums[r][w]);
                }
            }
        }
        for (r, sum) in sums.iter().enumerate() {
            store(c, i + r, sum);
        }
        i += ROWS;
    }
    while i < rows {
        let mut sum = [0.0; W];
        for (t, x) in a_row(i).iter().enumerate() {
            let bt = tile(t);
            for w in 0..W {
                sum[w] = x.mul_add(bt[w], sum[w]);
            }
        }
        store(c, i, &sum);
        i += 1;
    }
}

with_simd! {
    /// `y_k = sum_j scales[j] z_k[j] axis_j` for every `z_k` of `zs` (`y = B D z`, the axes being
    /// the rows of `axes`), four samples at a time so that each axis is read once per block.
    /// Runs with AVX-512 or AVX2 (with FMA) where the CPU has it, with the same bits (see
    /// [`symmetric_eigen`]).
    fn scale_and_rotate(axes: &[f64], scales: &[f64], zs: &[Vec<f64>], n: usize) -> Vec<Vec<f64>>
        = scale_and_rotate_impl
}

#[inline(always)]
fn scale_and_rotate_impl(axes: &[f64], scales: &[f64], zs: &[Vec<f64>], n: usize) -> Vec<Vec<f64>> {
    const SAMPLES: usize = 4;
    if n == 0 {
        return vec![vec![]; zs.len()];
    }
    // c_j of each sample, a block of samples side by side; a short last block has zero
    // coefficients, whose products are computed and dropped.
    let coefficients: Vec<Vec<[f64; SAMPLES]>> = zs
        .chunks(SAMPLES)
        .map(|block| {
            (0..n)
                .map(|j| std::array::from_fn(|s| block.get(s).map_or(0.0, |z| scales[j] * z[j])))
                .collect()
        })
        .collect();
    // Block `b`'s sample `s` at `out[(b * SAMPLES + s) * n..]`.
    let mut out = scratch(coefficients.len() * SAMPLES * n);
    // A tile of columns through every block of samples: the tile of the axes (30 KB) stays in
    // L1 while the blocks go through it.
    let mut start = 0;
    while start + 16 <= n {
        for (block, ys) in coefficients.iter().zip(out.chunks_exact_mut(SAMPLES * n)) {
            rotate_tile::<SAMPLES, 16>(axes, block, ys, n, start);
        }
        start += 16;
    }
    while start + 4 <= n {
        for (block, ys) in coefficients.iter().zip(out.chunks_exact_mut(SAMPLES * n)) {
            rotate_tile::<SAMPLES, 4>(axes, block, ys, n, start);
        }
        start += 4;
    }
    while start < n {
        for (block, ys) in coefficients.iter().zip(out.chunks_exact_mut(SAMPLES * n)) {
            rotate_tile::<SAMPLES, 1>(axes, block, ys, n, start);
        }
        start += 1;
    }
    let ys = out.chunks_exact(n).take(zs.len()).map(<[f64]>::to_vec).collect();
    recycle(out);
    ys
}

/// Columns `start .. start + W` of [`scale_and_rotate`]'s `y` for a block of `S` samples
/// (`ys[s * n..(s + 1) * n]`), with the sums in registers: each `y_k[v]` starts at 0 and adds
/// `c_kj axis_j[v]` for `j = 0, 1, ...` in order, so the tiling does not change the bits.
#[inline(always)]
fn rotate_tile<const S: usize, const W: usize>(
    axes: &[f64],
    coefficients: &[[f64; S]],
    ys: &mut [f64],
    n: usize,
    start: usize,
) {
    let mut sums = [[0.0; W]; S];
    for (j, c) in coefficients.iter().enumerate() {
        let axis: &[f64; W] = axes[j * n + start..j * n + start + W].try_into().unwrap();
        for s in 0..S {
            for w in 0..W {
                sums[s][w] = c[s].mul_add(axis[w], sums[s][w]);
            }
        }
    }
    for (y, sum) in ys.chunks_exact_mut(n).zip(&sums) {
        y[start..start + W].copy_from_slice(sum);
    }
}

with_simd! {
    /// The upper triangle of `C <- decay C + c1 pc pc^T + cmu sum_k w_k y_k y_k^T` (row-major
    /// `n x n`), each row updated by the rank-one term then by the ranked samples in order; a
    /// few entries below the diagonal are overwritten with scratch. Runs with AVX-512 or AVX2
    /// (with FMA) where the CPU has it, with the same bits (see [`symmetric_eigen`]).
    fn update_covariance(
        covariance: &mut [f64],
        n: usize,
        decay: f64,
        c1: f64,
        path_c: &[f64],
        cmu: f64,
        ranked: &[(f64, Vec<f64>)]
    ) = update_covariance_impl
}

#[inline(always)]
fn update_covariance_impl(
    covariance: &mut [f64],
    n: usize,
    decay: f64,
    c1: f64,
    path_c: &[f64],
    cmu: f64,
    ranked: &[(f64, Vec<f64>)],
) {
    let m = ranked.len();
    // `cmu w_k y_k[i]`, row i's coefficients side by side.
    let mut coefficients = scratch(n * m);
    for (i, row) in coefficients.chunks_exact_mut(m.max(1)).enumerate().take(n) {
        for (c, (w, y)) in row.iter_mut().zip(ranked) {
            *c = cmu * w * y[i];
        }
    }
    let pc: Vec<f64> = path_c.iter().map(|p| c1 * p).collect();
    let mut update = CovarianceTiles {
        n,
        m,
        decay,
        pc: &pc,
        path_c,
        coefficients: &coefficients,
        ranked,
        packed: Vec::with_capacity(m * 32),
    };
    // Tiles of whole columns, each through every row that has entries of the upper triangle
    // in it; the tile's entries below the diagonal are updated too, as scratch
    // (`CmaEs::decompose` rebuilds the lower triangle from the upper one).
    let mut start = 0;
    while start + 32 <= n {
        update.tile::<32>(covariance, start);
        start += 32;
    }
    while start + 8 <= n {
        update.tile::<8>(covariance, start);
        start += 8;
    }
    while start < n {
        update.tile::<1>(covariance, start);
        start += 1;
    }
    recycle(coefficients);
}

/// [`update_covariance`] a tile of columns at a time: the tile's part of the samples is packed
/// once (32 columns of 120 samples: 30 KB, which stays in L1 while every row goes through it),
/// and two rows are updated at once, so that eight chains of fused multiply-adds overlap.
struct CovarianceTiles<'a> {
    n: usize,
    /// Number of ranked samples.
    m: usize,
    decay: f64,
    /// `c1 pc_i` of each row.
    pc: &'a [f64],
    path_c: &'a [f64],
    /// `cmu w_k y_k[i]` of row `i` at `coefficients[i * m..(i + 1) * m]`.
    coefficients: &'a [f64],
    ranked: &'a [(f64, Vec<f64>)],
    /// The tile's columns of sample `k` at `packed[k * W..(k + 1) * W]`.
    packed: Vec<f64>,
}

impl CovarianceTiles<'_> {
    /// Columns `start .. start + W` of rows `0 ..= start + W - 1`. Each entry takes the
    /// rank-one term, then adds the ranked samples' terms in order, with the sum in a register,
    /// as a whole-row update would: the tiling does not change the bits.
    #[inline(always)]
    fn tile<const W: usize>(&mut self, covariance: &mut [f64], start: usize) {
        let (n, m) = (self.n, self.m);
        self.packed.clear();
        for (_, y) in self.ranked {
            self.packed.extend_from_slice(&y[start..start + W]);
        }
        let p: &[f64; W] = self.path_c[start..start + W].try_into().unwrap();
        let rows = (start + W).min(n);
        // Two rows, then a last odd one, written out: the same loop generic in its row count
        // measured 20 % slower for the whole of CMA-ES (its sums did not stay in registers).
        let mut i = 0;
        while i + 2 <= rows {
            let (upper, lower) = covariance[i * n..(i + 2) * n].split_at_mut(n);
            let (entries_a, entries_b) =
                (&mut upper[start..start + W], &mut lower[start..start + W]);
            let (mut a, mut b) = ([0.0; W], [0.0; W]);
            for w in 0..W {
                a[w] = self.decay.mul_add(entries_a[w], self.pc[i] * p[w]);
                b[w] = self.decay.mul_add(entries_b[w], self.pc[i + 1] * p[w]);
            }
            let ca = &self.coefficients[i * m..(i + 1) * m];
            let cb = &self.coefficients[(i + 1) * m..(i + 2) * m];
            for ((&ca, &cb), y) in ca.iter().zip(cb).zip(self.packed.chunks_exact(W)) {
                let y: &[f64; W] = y.try_into().unwrap();
                for w in 0..W {
                    a[w] = ca.mul_add(y[w], a[w]);
                    b[w] = cb.mul_add(y[w], b[w]);
                }
            }
            entries_a.copy_from_slice(&a);
            entries_b.copy_from_slice(&b);
            i += 2;
        }
        if i < rows {
            let entries = &mut covariance[i * n + start..i * n + start + W];
            let mut a = [0.0; W];
            for w in 0..W {
                a[w] = self.decay.mul_add(entries[w], self.pc[i] * p[w]);
            }
            let ca = &self.coefficients[i * m..(i + 1) * m];
            for (&ca, y) in ca.iter().zip(self.packed.chunks_exact(W)) {
                let y: &[f64; W] = y.try_into().unwrap();
                for w in 0..W {
                    a[w] = ca.mul_add(y[w], a[w]);
                }
            }
            entries.copy_from_slice(&a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::Rng;
    use rand::{Rng as _, SeedableRng};

    fn check_decomposition(a: &[f64], n: usize, tolerance: f64) {
        let eig = symmetric_eigen(a, n);
        let v = |j: usize| &eig.vectors[j * n..(j + 1) * n];
        for j in 0..n {
            for k in 0..n {
                let dot: f64 = v(j).iter().zip(v(k)).map(|(x, y)| x * y).sum();
                let expected = if j == k { 1.0 } else { 0.0 };
                assert!((dot - expected).abs() < tolerance, "v{j}.v{k} = {dot}");
            }
            // A v_j = lambda_j v_j
            for r in 0..n {
                let av: f64 = (0..n).map(|c| a[r * n + c] * v(j)[c]).sum();
                assert!(
                    (av - eig.values[j] * v(j)[r]).abs() < tolerance * (1.0 + eig.values[j].abs()),
                    "n {n} j {j} r {r}: {av} vs {}",
                    eig.values[j] * v(j)[r]
                );
            }
        }
        assert!(eig.values.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn eigen_of_a_diagonal_matrix_is_its_sorted_diagonal() {
        let a = vec![3.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0];
        let eig = symmetric_eigen(&a, 3);
        assert_eq!(eig.values, vec![1.0, 2.0, 3.0]);
        check_decomposition(&a, 3, 1e-15);
    }

    #[test]
    fn eigen_of_a_two_by_two_matrix_is_exact() {
        // [[2, 1], [1, 2]] has eigenvalues 1 and 3.
        let eig = symmetric_eigen(&[2.0, 1.0, 1.0, 2.0], 2);
        assert!((eig.values[0] - 1.0).abs() < 1e-15 && (eig.values[1] - 3.0).abs() < 1e-15);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (eig.vectors[2].abs() - s).abs() < 1e-15 && (eig.vectors[3].abs() - s).abs() < 1e-15
        );
    }

    #[test]
    fn eigen_decomposes_random_symmetric_matrices() {
        for n in [1, 2, 5, 17, 40] {
            check_decomposition(&random_symmetric(n, 11 + n as u64), n, 1e-11);
        }
    }

    fn random_symmetric(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = Rng::seed_from_u64(seed);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..=i {
                let x: f64 = rng.gen_range(-1.0..1.0);
                a[i * n + j] = x;
                a[j * n + i] = x;
            }
        }
        a
    }

    /// `tred2`'s accumulation as written in JAMA (on the transposed storage), step after step
    /// over all rows: the reference of the blocked [`accumulate`].
    fn accumulate_step_by_step(u: &mut [f64], d: &mut [f64], n: usize) {
        let at = |a: usize, b: usize| b * n + a;
        for i in 0..n - 1 {
            u[at(n - 1, i)] = u[at(i, i)];
            u[at(i, i)] = 1.0;
            let h = d[i + 1];
            if h != 0.0 {
                let (head, tail) = u.split_at_mut((i + 1) * n);
                let next = &tail[..n];
                for k in 0..=i {
                    d[k] = next[k] / h;
                }
                for j in 0..=i {
                    let col = &mut head[j * n..j * n + i + 1];
                    let g = dot(&next[..=i], col);
                    for (c, dk) in col.iter_mut().zip(&d[..=i]) {
                        *c = (-g).mul_add(*dk, *c);
                    }
                }
            }
            for k in 0..=i {
                u[at(k, i + 1)] = 0.0;
            }
        }
        for j in 0..n {
            d[j] = u[at(n - 1, j)];
            u[at(n - 1, j)] = 0.0;
        }
        u[at(n - 1, n - 1)] = 1.0;
    }

    /// A random symmetric `n x n` matrix whose first `rows` rows and columns are decoupled from
    /// the rest (zero blocks off the diagonal): its reduction has a zero reflector (h = 0).
    fn decoupled(n: usize, rows: usize, seed: u64) -> Vec<f64> {
        let mut a = random_symmetric(n, seed);
        for j in 0..rows {
            for k in rows..n {
                a[j * n + k] = 0.0;
                a[k * n + j] = 0.0;
            }
        }
        a
    }

    #[test]
    fn blocked_accumulation_gives_the_bits_of_the_step_by_step_one() {
        // 1 and 2 rows, a block and a bit, several blocks with a short last one; and a matrix
        // with a zero reflector (h = 0: the block of zeros decouples the first rows).
        let zero_block = decoupled(12, 4, 3);
        let cases = [1, 2, 9, 40, 70].map(|n| (random_symmetric(n, 7 + n as u64), n));
        for (a, n) in cases.into_iter().chain([(zero_block, 12)]) {
            let (mut u, mut d, mut e) = (a.clone(), vec![0.0; n], vec![0.0; n]);
            reduce(&mut u, &mut d, &mut e, n);
            let (mut u_ref, mut d_ref) = (u.clone(), d.clone());
            accumulate_step_by_step(&mut u_ref, &mut d_ref, n);
            accumulate(&mut u, &mut d, n);
            assert!(u == u_ref && d == d_ref, "n = {n}");
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_eigen_bits() {
        // `eigen` as built (SSE2 on x86-64) against the dispatched AVX-512 or AVX2 build; n = 70
        // exercises the 16-, 4- and 1-column strips of the products, and 70 and 150 the
        // divide and conquer's merges.
        for n in [3, 9, 70, 150] {
            let a = random_symmetric(n, n as u64);
            assert!(symmetric_eigen(&a, n) == eigen(&a, n), "n = {n}");
            for isa in InstructionSet::available() {
                assert!(symmetric_eigen_on(isa, &a, n) == eigen(&a, n), "{isa:?}, n = {n}");
            }
        }
    }

    /// Random samples and weighted vectors for the sampling and covariance kernels.
    fn random_rows(rows: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = Rng::seed_from_u64(seed);
        (0..rows).map(|_| (0..n).map(|_| rng.gen_range(-2.0..2.0)).collect()).collect()
    }

    #[test]
    fn tiled_sampling_gives_the_bits_of_the_plain_sum() {
        // n = 37 and 7 samples exercise the 16-, 4- and 1-column tiles and a short last block.
        for (n, samples) in [(37, 7), (232, 9), (3, 1)] {
            let axes = random_symmetric(n, 1);
            let scales: Vec<f64> = random_rows(1, n, 2)[0].iter().map(|v| v.abs()).collect();
            let zs = random_rows(samples, n, 3);
            let plain: Vec<Vec<f64>> = zs
                .iter()
                .map(|z| {
                    let mut y = vec![0.0; n];
                    for j in 0..n {
                        let c = scales[j] * z[j];
                        for (v, a) in y.iter_mut().zip(&axes[j * n..(j + 1) * n]) {
                            *v = c.mul_add(*a, *v);
                        }
                    }
                    y
                })
                .collect();
            assert!(scale_and_rotate(&axes, &scales, &zs, n) == plain, "n = {n}");
            assert!(scale_and_rotate_impl(&axes, &scales, &zs, n) == plain, "n = {n}");
        }
    }

    #[test]
    fn tiled_covariance_update_gives_the_bits_of_the_plain_update() {
        for (n, samples) in [(37, 7), (232, 12), (2, 1), (3, 2)] {
            let start = random_symmetric(n, 4);
            let path_c = random_rows(1, n, 5).remove(0);
            let ranked: Vec<(f64, Vec<f64>)> = random_rows(samples, n, 6)
                .into_iter()
                .enumerate()
                .map(|(k, y)| (0.3 - 0.05 * k as f64, y))
                .collect();
            let (decay, c1, cmu): (f64, f64, f64) = (0.97, 0.01, 0.02);
            let mut plain = start.clone();
            for i in 0..n {
                let row = &mut plain[i * n + i..(i + 1) * n];
                let pc_i = c1 * path_c[i];
                for (c, p) in row.iter_mut().zip(&path_c[i..]) {
                    *c = decay.mul_add(*c, pc_i * p);
                }
                for (w, y) in &ranked {
                    let coefficient = cmu * w * y[i];
                    for (c, v) in row.iter_mut().zip(&y[i..]) {
                        *c = coefficient.mul_add(*v, *c);
                    }
                }
            }
            let mut dispatched = start.clone();
            update_covariance(&mut dispatched, n, decay, c1, &path_c, cmu, &ranked);
            let mut built = start;
            update_covariance_impl(&mut built, n, decay, c1, &path_c, cmu, &ranked);
            // The upper triangle only: the lower one is scratch.
            let upper = |c: &[f64]| -> Vec<f64> {
                (0..n).flat_map(|i| c[i * n + i..(i + 1) * n].to_vec()).collect()
            };
            assert!(upper(&dispatched) == upper(&plain), "n = {n}");
            assert!(upper(&built) == upper(&plain), "n = {n}");
        }
    }

    #[test]
    fn deferred_strip_rotations_equal_sweeps_of_whole_rows() {
        // Two sweeps (rows 9 down to 3, then 20 down to 14) on 45 columns: the 16-, 8-, 4- and
        // 1-column strips.
        let n = 45;
        let u = random_symmetric(n, 5);
        let angles = |from: usize| -> Vec<(f64, f64)> {
            (from..from + 6)
                .map(|k| (0.1 * k as f64).sin_cos())
                .map(|(s, c): (f64, f64)| (c, s))
                .collect()
        };
        let mut expected = u.clone();
        let mut sweeps = Sweeps::default();
        for (m, rotations) in [(9, angles(0)), (20, angles(6))] {
            for (k, &(c, s)) in rotations.iter().enumerate() {
                let i = m - 1 - k;
                for col in 0..n {
                    let (a, h) = (expected[i * n + col], expected[(i + 1) * n + col]);
                    expected[(i + 1) * n + col] = c.mul_add(h, s * a);
                    expected[i * n + col] = (-s).mul_add(h, c * a);
                }
            }
            sweeps.begin(m, rotations.len()).copy_from_slice(&rotations);
        }
        let mut actual = u;
        sweeps.apply(&mut actual, n);
        assert!(actual == expected);
        assert!(sweeps.rotations.is_empty() && sweeps.rows.is_empty());
    }

    #[test]
    fn hypot_is_within_two_ulp_and_safe_at_the_extremes() {
        for (a, b) in [(3.0, 4.0), (1e-3, 7.0), (-2.5, 1e-9), (0.1, 0.7)] {
            let (ours, libm) = (hypot(a, b), f64::hypot(a, b));
            assert!((ours - libm).abs() <= 2.0 * f64::EPSILON * libm, "{a} {b}");
        }
        assert!((hypot(3e200, 4e200) / 5e200 - 1.0).abs() < 1e-15);
        assert!((hypot(3e-200, 4e-200) / 5e-200 - 1.0).abs() < 1e-15);
        assert_eq!(hypot(0.0, 0.0), 0.0);
        assert_eq!(hypot(-0.0, 2.0), 2.0);
    }

    #[test]
    fn divide_and_conquer_agrees_with_the_ql_iteration() {
        // The two ways from the same tridiagonal matrix: the same eigenvalues, and the same
        // eigenvectors up to sign (the eigenvalues of a random matrix are well apart).
        for n in [33, 100, 232] {
            let a = random_symmetric(n, 100 + n as u64);
            let (mut u, mut d, mut e) = (a.clone(), vec![0.0; n], vec![0.0; n]);
            reduce(&mut u, &mut d, &mut e, n);
            let mut values: Vec<f64> = (0..n).map(|j| u[j * n + j]).collect();
            let q = tridiagonal::eigenvectors(&mut values, &e[1..]).unwrap();
            let dc = back_transform(q, &u, &d, n);
            accumulate(&mut u, &mut d, n);
            e[0] = 0.0;
            diagonalise(&mut u, &mut d, &mut e, n);
            for (j, &i) in tridiagonal::ascending(&d).iter().enumerate() {
                assert!(
                    (values[j] - d[i]).abs() < 1e-12,
                    "n {n}: value {j}: {} vs {}",
                    values[j],
                    d[i]
                );
                let dot: f64 = dc[j * n..(j + 1) * n]
                    .iter()
                    .zip(&u[i * n..(i + 1) * n])
                    .map(|(x, y)| x * y)
                    .sum();
                assert!((dot.abs() - 1.0).abs() < 1e-9, "n {n}: vector {j}: |dot| = {}", dot.abs());
            }
            check_decomposition(&a, n, 1e-11);
        }
    }

    #[test]
    fn blocked_back_transform_agrees_with_the_formed_transformation() {
        // Blocks of 32 reflectors with a short last one, one block, a single reflector; and a
        // zero reflector (h = 0).
        let zero_block = decoupled(40, 6, 3);
        let cases = [2, 3, 33, 100].map(|n| (random_symmetric(n, 60 + n as u64), n));
        for (a, n) in cases.into_iter().chain([(zero_block, 40)]) {
            let (mut u, mut d, mut e) = (a.clone(), vec![0.0; n], vec![0.0; n]);
            reduce(&mut u, &mut d, &mut e, n);
            let q = random_symmetric(n, 7);
            let blocked = back_transform(q.clone(), &u, &d, n);
            accumulate(&mut u, &mut d, n);
            let formed = multiply(&q, &u, n, n, n);
            for (x, y) in blocked.iter().zip(&formed) {
                assert!((x - y).abs() < 1e-12, "n = {n}: {x} vs {y}");
            }
        }
    }

    #[test]
    fn eigen_of_a_cma_es_covariance_is_accurate() {
        // The covariances CMA-ES decomposes: a multiple of the identity plus many small rank-one
        // terms (clustered eigenvalues, little deflation), and after long runs an
        // ill-conditioned one (eigenvalues from 1e-8 to 1).
        let n = 120;
        let mut rng = Rng::seed_from_u64(9);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            a[i * n + i] = 0.9;
        }
        for _ in 0..300 {
            let y: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.7..1.7)).collect();
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] += 3e-4 * y[i] * y[j];
                }
            }
        }
        check_decomposition(&a, n, 1e-12);
        let eig = symmetric_eigen(&a, n);
        let mut graded = vec![0.0; n * n];
        for (j, v) in eig.vectors.chunks_exact(n).enumerate() {
            let lambda = 10f64.powf(-8.0 * j as f64 / (n - 1) as f64);
            for r in 0..n {
                for c in 0..n {
                    graded[r * n + c] += lambda * v[r] * v[c];
                }
            }
        }
        check_decomposition(&graded, n, 1e-12);
    }

    #[test]
    fn eigen_of_a_matrix_with_nan_ends_through_the_fallback() {
        // The divide and conquer refuses a matrix that is not finite; the QL iteration (capped
        // at 60 iterations a value) ends, and the NaN shows in the result (CMA-ES checks its
        // covariance before, and stops on a non-finite one).
        let n = 40;
        let mut a = random_symmetric(n, 2);
        a[5 * n + 7] = f64::NAN;
        a[7 * n + 5] = f64::NAN;
        let eig = symmetric_eigen(&a, n);
        assert!(eig.values.iter().chain(&eig.vectors).any(|x| x.is_nan()));
    }

    #[test]
    fn eigen_handles_repeated_eigenvalues_and_ill_conditioning() {
        let n = 6;
        let mut a = vec![0.0; n * n];
        let diag = [1e-10, 1e-10, 1.0, 1.0, 1e4, 1e4];
        for i in 0..n {
            a[i * n + i] = diag[i];
        }
        a[1] = 1e-11;
        a[n] = 1e-11;
        check_decomposition(&a, n, 1e-10);
    }
}
