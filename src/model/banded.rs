//! Symmetric banded matrices and their LDLᵀ factorisation: the Newton step in O(n·b²).
//!
//! The discrete energy couples only nodes of one element, so its Hessian is banded with
//! half-bandwidth equal to the element degree. LDLᵀ without pivoting is a congruence, so the count
//! of negative pivots is the number of negative eigenvalues (Sylvester's law of inertia): the
//! same factorisation that gives the Newton step tells whether the equilibrium is stable.

// Index loops mirror the matrix formulas; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

/// A symmetric n×n matrix stored by its lower band: `band[i * (b + 1) + j] = A[i][i − j]`.
#[derive(Debug, Clone)]
pub struct SymmetricBanded {
    n: usize,
    b: usize,
    band: Vec<f64>,
}

/// The factors L (unit lower, banded) and D of `A = L D Lᵀ`.
#[derive(Debug, Clone)]
pub struct Ldlt {
    n: usize,
    b: usize,
    /// Strictly-lower band of L in the same layout as the matrix (j ≥ 1).
    lower: Vec<f64>,
    diagonal: Vec<f64>,
}

impl SymmetricBanded {
    pub fn zeros(n: usize, half_bandwidth: usize) -> Self {
        Self { n, b: half_bandwidth, band: vec![0.0; n * (half_bandwidth + 1)] }
    }

    pub fn size(&self) -> usize {
        self.n
    }

    pub fn half_bandwidth(&self) -> usize {
        self.b
    }

    /// The lower band, `band[i * (b + 1) + j] = A[i][i − j]`, for assembly in place.
    pub fn band_mut(&mut self) -> &mut [f64] {
        &mut self.band
    }

    pub fn clear(&mut self) {
        self.band.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Adds `value` to A[i][j] (and so to A[j][i]); requires |i − j| ≤ b.
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, value: f64) {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        debug_assert!(r - c <= self.b);
        self.band[r * (self.b + 1) + (r - c)] += value;
    }

    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        if r - c > self.b {
            0.0
        } else {
            self.band[r * (self.b + 1) + (r - c)]
        }
    }

    /// y = A x.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate().take(self.n) {
            let lo = i.saturating_sub(self.b);
            let hi = (i + self.b).min(self.n - 1);
            *yi = (lo..=hi).map(|j| self.get(i, j) * x[j]).sum();
        }
    }

    /// Gershgorin bounds on the spectrum: (lower, upper).
    pub fn gershgorin(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for i in 0..self.n {
            let first = i.saturating_sub(self.b);
            let last = (i + self.b).min(self.n - 1);
            let radius: f64 =
                (first..=last).filter(|&j| j != i).map(|j| self.get(i, j).abs()).sum();
            let d = self.get(i, i);
            lo = lo.min(d - radius);
            hi = hi.max(d + radius);
        }
        (lo, hi)
    }

    /// LDLᵀ of `A − shift·I` into `out` (reused to avoid allocation). Returns false when a pivot
    /// is exactly zero or non-finite (the factorisation does not exist).
    pub fn factor_shifted_into(&self, shift: f64, out: &mut Ldlt) -> bool {
        // Fixed bandwidths unroll and drop bounds checks; the operation order is the generic one.
        match self.b {
            1 => self.factor_fixed::<2>(shift, out),
            2 => self.factor_fixed::<3>(shift, out),
            3 => {
                let mut rows = CubicRows::new(out, self.n, shift);
                rows.advance(&self.band, self.n);
                rows.finish()
            }
            _ => self.factor_generic(shift, out),
        }
    }

    /// [`factor_shifted_into`](Self::factor_shifted_into) for half-bandwidth `W − 1`.
    fn factor_fixed<const W: usize>(&self, shift: f64, out: &mut Ldlt) -> bool {
        let (n, b) = (self.n, W - 1);
        debug_assert_eq!(self.b, b);
        out.n = n;
        out.b = b;
        out.lower.resize(n * W, 0.0);
        out.diagonal.resize(n, 0.0);
        let band = &self.band[..n * W];
        let lower = &mut out.lower[..n * W];
        let diagonal = &mut out.diagonal[..n];
        for i in 0..n {
            let a: &[f64; W] = band[i * W..(i + 1) * W].try_into().expect("row");
            // The b rows above (fewer at the top) and their pivots; row[j] = L[i][i − j].
            let first = i.saturating_sub(b);
            let (above, rest) = lower.split_at_mut(i * W);
            let row: &mut [f64; W] = (&mut rest[..W]).try_into().expect("row");
            let above = &above[first * W..];
            let pivots = &diagonal[first..i];
            let m_count = i - first;
            // With m_count == b (every row but the first b) the loops have constant trip counts.
            let d = if m_count == b {
                factor_row::<W>(a, row, above, pivots, b, shift)
            } else {
                factor_row::<W>(a, row, above, pivots, m_count, shift)
            };
            if d == 0.0 || !d.is_finite() {
                return false;
            }
            diagonal[i] = d;
        }
        true
    }

    fn factor_generic(&self, shift: f64, out: &mut Ldlt) -> bool {
        let (n, b, w) = (self.n, self.b, self.b + 1);
        out.n = n;
        out.b = b;
        out.lower.resize(n * w, 0.0);
        out.diagonal.resize(n, 0.0);
        for i in 0..n {
            let first = i.saturating_sub(b);
            // L[i][j] for j in first..i.
            for j in first..i {
                let mut sum = self.band[i * w + (i - j)];
                let kfirst = first.max(j.saturating_sub(b));
                for k in kfirst..j {
                    sum -=
                        out.lower[i * w + (i - k)] * out.diagonal[k] * out.lower[j * w + (j - k)];
                }
                out.lower[i * w + (i - j)] = sum / out.diagonal[j];
            }
            let mut d = self.band[i * w] - shift;
            for k in first..i {
                let l = out.lower[i * w + (i - k)];
                d -= l * l * out.diagonal[k];
            }
            if d == 0.0 || !d.is_finite() {
                return false;
            }
            out.diagonal[i] = d;
        }
        true
    }

    pub fn factor(&self) -> Option<Ldlt> {
        let mut f = Ldlt::empty();
        self.factor_shifted_into(0.0, &mut f).then_some(f)
    }

    /// Number of eigenvalues below `shift` (Sturm count via the inertia of A − shift·I), or
    /// `None` if the shifted matrix is exactly singular.
    pub fn count_below(&self, shift: f64, work: &mut Ldlt) -> Option<usize> {
        self.factor_shifted_into(shift, work).then(|| work.negative_pivots())
    }
}

/// Row i of LDLᵀ: L[i][i − c + m] (into `row[c − m]`) for the `c` rows above, whose L rows are
/// `above` (W apart) and pivots `pivots`; returns the pivot D[i].
#[inline(always)]
fn factor_row<const W: usize>(
    a: &[f64; W],
    row: &mut [f64; W],
    above: &[f64],
    pivots: &[f64],
    c: usize,
    shift: f64,
) -> f64 {
    for m in 0..c {
        let mut sum = a[c - m];
        let upper = &above[m * W..m * W + W];
        for t in 0..m {
            sum -= row[c - t] * pivots[t] * upper[m - t];
        }
        row[c - m] = sum / pivots[m];
    }
    let mut d = a[0] - shift;
    for t in 0..c {
        let l = row[c - t];
        d -= l * l * pivots[t];
    }
    d
}

/// LDLᵀ of a half-bandwidth-3 matrix (the cubic elements' Hessian, the hot path of every solve)
/// built as its rows become final. The Newton assembly hands over each row once no element adds
/// to it any more, so the factorisation's chain (every row waits for the pivot above it) runs
/// beside the assembly of the next element instead of after all of them;
/// [`SymmetricBanded::factor_shifted_into`] feeds it the whole matrix at once. The arithmetic is
/// `factor_row`'s, operation for operation: the same bits either way.
pub struct CubicRows<'f> {
    factor: &'f mut Ldlt,
    shift: f64,
    /// Rows factored so far.
    next: usize,
    /// Pivots of rows next − 3, next − 2, next − 1.
    pivots: [f64; 3],
    /// L[next−2][next−3], L[next−1][next−3], L[next−1][next−2]: all a row needs of the rows above
    /// besides their pivots.
    above: [f64; 3],
    singular: bool,
}

impl<'f> CubicRows<'f> {
    /// Starts the factorisation of an `n`×`n` matrix shifted by `shift` into `factor`.
    pub fn new(factor: &'f mut Ldlt, n: usize, shift: f64) -> Self {
        factor.n = n;
        factor.b = 3;
        factor.lower.resize(n * 4, 0.0);
        factor.diagonal.resize(n, 0.0);
        Self { factor, shift, next: 0, pivots: [0.0; 3], above: [0.0; 3], singular: false }
    }

    /// Factors the rows before `complete` of `band` (the matrix's lower band in
    /// [`SymmetricBanded`]'s layout, at least `complete` rows of it): they must be final.
    #[inline(always)]
    pub fn advance(&mut self, band: &[f64], complete: usize) {
        const W: usize = 4;
        if self.singular {
            return;
        }
        let lower = &mut self.factor.lower[..];
        let diagonal = &mut self.factor.diagonal[..];
        // The first three rows have fewer rows above: the generic row.
        while self.next < complete.min(3) {
            let i = self.next;
            let a: &[f64; W] = band[i * W..(i + 1) * W].try_into().expect("row");
            let (above, rest) = lower.split_at_mut(i * W);
            let row: &mut [f64; W] = (&mut rest[..W]).try_into().expect("row");
            let d = factor_row::<W>(a, row, above, &diagonal[..i], i, self.shift);
            if d == 0.0 || !d.is_finite() {
                self.singular = true;
                return;
            }
            diagonal[i] = d;
            self.next += 1;
            if self.next == 3 {
                self.pivots = [diagonal[0], diagonal[1], diagonal[2]];
                self.above = [lower[W + 1], lower[2 * W + 2], lower[2 * W + 1]];
            }
        }
        if complete <= self.next {
            return;
        }
        let mut window = CubicWindow { pivots: self.pivots, above: self.above, good: true };
        let (start, count) = (self.next, complete - self.next);
        let (band, lower) = (&band[start * W..complete * W], &mut lower[start * W..complete * W]);
        let diagonal = &mut diagonal[start..complete];
        if count == 3 {
            // An inner element's three rows: a fixed trip count, unrolled.
            for k in 0..3 {
                let row = window.row(band[k * W..(k + 1) * W].try_into().expect("row"), self.shift);
                lower[k * W..(k + 1) * W].copy_from_slice(&row);
                diagonal[k] = window.pivots[2];
            }
        } else {
            for (a, (row, pivot)) in
                band.chunks_exact(W).zip(lower.chunks_exact_mut(W).zip(diagonal.iter_mut()))
            {
                row.copy_from_slice(&window.row(a.try_into().expect("row"), self.shift));
                *pivot = window.pivots[2];
            }
        }
        // Rows past a zero or non-finite pivot are garbage; the factorisation is reported
        // missing, as at the first bad pivot.
        self.singular = !window.good;
        self.next = complete;
        self.pivots = window.pivots;
        self.above = window.above;
    }

    /// Whether every row was factored, each with a finite non-zero pivot (else the
    /// factorisation does not exist).
    pub fn finish(self) -> bool {
        !self.singular && self.next == self.factor.n
    }
}

/// What a row of the cubic kernel needs of the three rows above it (see [`CubicRows`]).
struct CubicWindow {
    /// Pivots of rows i − 3, i − 2, i − 1.
    pivots: [f64; 3],
    /// L[i−2][i−3], L[i−1][i−3], L[i−1][i−2].
    above: [f64; 3],
    /// No zero or non-finite pivot so far.
    good: bool,
}

impl CubicWindow {
    /// Row i of L (entries 1..=3; entry 0 unused) from A's row `a`; its pivot becomes
    /// `pivots[2]` as the window moves down a row. `factor_row`'s operations for c = 3.
    #[inline(always)]
    fn row(&mut self, a: &[f64; 4], shift: f64) -> [f64; 4] {
        let [p0, p1, p2] = self.pivots;
        let [l10, l20, l21] = self.above;
        let r3 = a[3] / p0;
        let r2 = (a[2] - r3 * p0 * l10) / p1;
        let r1 = (a[1] - r3 * p0 * l20 - r2 * p1 * l21) / p2;
        let d = a[0] - shift - r3 * r3 * p0 - r2 * r2 * p1 - r1 * r1 * p2;
        self.good &= d != 0.0 && d.is_finite();
        self.pivots = [p1, p2, d];
        self.above = [l21, r2, r1];
        [0.0, r1, r2, r3]
    }
}

impl Ldlt {
    pub fn empty() -> Self {
        Self { n: 0, b: 0, lower: Vec::new(), diagonal: Vec::new() }
    }

    /// Number of negative eigenvalues of the factored matrix.
    pub fn negative_pivots(&self) -> usize {
        self.diagonal.iter().filter(|&&d| d < 0.0).count()
    }

    /// Smallest pivot relative to the largest (a cheap conditioning indicator).
    pub fn pivots(&self) -> &[f64] {
        &self.diagonal
    }

    /// Solves A x = rhs in place.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        match self.b {
            1 => self.solve_fixed::<2>(x),
            2 => self.solve_fixed::<3>(x),
            3 => self.solve_cubic(x),
            _ => self.solve_generic(x),
        }
    }

    /// [`solve_in_place`](Self::solve_in_place) for half-bandwidth `W − 1` (same operation order).
    /// The first and last `b` rows have fewer neighbours; every other row works on a window of
    /// fixed size, which unrolls without bounds checks.
    fn solve_fixed<const W: usize>(&self, x: &mut [f64]) {
        let (n, b) = (self.n, W - 1);
        let lower = &self.lower[..n * W];
        let x = &mut x[..n];
        let edge = b.min(n);
        for i in 0..edge {
            let mut sum = x[i];
            for k in 0..i {
                sum -= lower[i * W + (i - k)] * x[k];
            }
            x[i] = sum;
        }
        for (i, row) in lower.chunks_exact(W).enumerate().skip(edge) {
            let window: &mut [f64; W] = (&mut x[i - b..=i]).try_into().expect("window");
            let mut sum = window[b];
            for t in 0..b {
                sum -= row[b - t] * window[t];
            }
            window[b] = sum;
        }
        for (xi, d) in x.iter_mut().zip(&self.diagonal) {
            *xi /= d;
        }
        let steady = n.saturating_sub(b);
        for i in (steady..n).rev() {
            let mut sum = x[i];
            for k in i + 1..n {
                sum -= lower[k * W + (k - i)] * x[k];
            }
            x[i] = sum;
        }
        for i in (0..steady).rev() {
            // Rows i + 1 ..= i + b of L hold column i at offsets 1 ..= b.
            let below: &[f64] = &lower[(i + 1) * W..(i + 1 + b) * W];
            let window: &mut [f64; W] = (&mut x[i..=i + b]).try_into().expect("window");
            let mut sum = window[0];
            for t in 0..b {
                sum -= below[t * W + t + 1] * window[t + 1];
            }
            window[0] = sum;
        }
    }

    /// [`solve_in_place`](Self::solve_in_place) for half-bandwidth 3 in `solve_fixed`'s operation
    /// order: the three neighbours each sweep needs ride along in locals, and the division by D
    /// happens as the backward sweep reaches a row (the forward sweep needs undivided values).
    fn solve_cubic(&self, x: &mut [f64]) {
        const W: usize = 4;
        let n = self.n;
        if n <= 3 {
            self.solve_fixed::<W>(x);
            return;
        }
        let lower = &self.lower[..n * W];
        let diagonal = &self.diagonal[..n];
        let x = &mut x[..n];
        x[1] -= lower[W + 1] * x[0];
        x[2] = x[2] - lower[2 * W + 2] * x[0] - lower[2 * W + 1] * x[1];
        let (mut y0, mut y1, mut y2) = (x[0], x[1], x[2]);
        for (xi, row) in x.iter_mut().zip(lower.chunks_exact(W)).skip(3) {
            let y = *xi - row[3] * y0 - row[2] * y1 - row[1] * y2;
            *xi = y;
            (y0, y1, y2) = (y1, y2, y);
        }
        // Backward: x1, x2, x3 are x of rows i + 1, i + 2, i + 3.
        let last = n - 1;
        x[last] /= diagonal[last];
        x[last - 1] = x[last - 1] / diagonal[last - 1] - lower[last * W + 1] * x[last];
        x[last - 2] = x[last - 2] / diagonal[last - 2]
            - lower[(last - 1) * W + 1] * x[last - 1]
            - lower[last * W + 2] * x[last];
        let (mut x1, mut x2, mut x3) = (x[last - 2], x[last - 1], x[last]);
        for i in (0..n - 3).rev() {
            let below = &lower[(i + 1) * W..(i + 4) * W];
            let xi = x[i] / diagonal[i] - below[1] * x1 - below[W + 2] * x2 - below[2 * W + 3] * x3;
            x[i] = xi;
            (x1, x2, x3) = (xi, x1, x2);
        }
    }

    fn solve_generic(&self, x: &mut [f64]) {
        let (n, b, w) = (self.n, self.b, self.b + 1);
        for i in 0..n {
            let first = i.saturating_sub(b);
            let mut sum = x[i];
            for k in first..i {
                sum -= self.lower[i * w + (i - k)] * x[k];
            }
            x[i] = sum;
        }
        for (xi, d) in x.iter_mut().zip(&self.diagonal) {
            *xi /= d;
        }
        for i in (0..n).rev() {
            let last = (i + b).min(n - 1);
            let mut sum = x[i];
            for k in i + 1..=last {
                sum -= self.lower[k * w + (k - i)] * x[k];
            }
            x[i] = sum;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn random_banded(n: usize, b: usize, seed: u64) -> (SymmetricBanded, DMatrix<f64>) {
        let mut state = seed;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut a = SymmetricBanded::zeros(n, b);
        let mut dense = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(b)..=i {
                let v = if i == j { next() + 0.3 } else { next() };
                a.add(i, j, v);
                dense[(i, j)] = v;
                dense[(j, i)] = v;
            }
        }
        (a, dense)
    }

    #[test]
    fn solve_matches_dense_solve() {
        for (n, b) in [(1, 1), (7, 1), (12, 2), (20, 3)] {
            let (a, dense) = random_banded(n, b, 7 + n as u64);
            let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let mut x = rhs.clone();
            a.factor().expect("nonsingular").solve_in_place(&mut x);
            let mut ax = vec![0.0; n];
            a.multiply(&x, &mut ax);
            for (l, r) in ax.iter().zip(&rhs) {
                assert!((l - r).abs() < 1e-9, "residual {}", l - r);
            }
            let exact = dense.lu().solve(&nalgebra::DVector::from_vec(rhs)).unwrap();
            for (l, r) in x.iter().zip(exact.iter()) {
                assert!((l - r).abs() < 1e-8 * (1.0 + r.abs()));
            }
        }
    }

    /// The unrolled kernels promise the generic loops' operation order: the same bits, which the
    /// solver's paths (and so every front) depend on.
    #[test]
    fn fixed_bandwidth_kernels_give_the_generic_bits() {
        for b in 1..=3 {
            for n in (1..=9).chain([17, 40]) {
                let (a, _) = random_banded(n, b, 100 * b as u64 + n as u64);
                let (mut fixed, mut generic) = (Ldlt::empty(), Ldlt::empty());
                let shift = 0.1;
                assert!(a.factor_shifted_into(shift, &mut fixed));
                assert!(a.factor_generic(shift, &mut generic));
                let w = b + 1;
                for i in 0..n {
                    assert_eq!(fixed.diagonal[i].to_bits(), generic.diagonal[i].to_bits());
                    for j in 1..=i.min(b) {
                        let (f, g) = (fixed.lower[i * w + j], generic.lower[i * w + j]);
                        assert_eq!(f.to_bits(), g.to_bits(), "b {b} n {n} L[{i}][{}]", i - j);
                    }
                }
                let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
                let (mut x, mut y) = (rhs.clone(), rhs);
                fixed.solve_in_place(&mut x);
                generic.solve_generic(&mut y);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&x), bits(&y), "b {b} n {n}");
            }
        }
    }

    /// Fed a few rows at a time, as the assembly hands them over, the cubic factorisation gives
    /// the one-shot bits, and reports a zero pivot wherever it falls.
    #[test]
    fn cubic_rows_fed_piecewise_give_the_one_shot_bits() {
        for n in [1, 2, 3, 4, 5, 8, 17, 40] {
            let (a, _) = random_banded(n, 3, 300 + n as u64);
            let mut whole = Ldlt::empty();
            assert!(a.factor_shifted_into(0.1, &mut whole));
            for chunk in [1, 2, 3, 5] {
                let mut pieces = Ldlt::empty();
                let mut rows = CubicRows::new(&mut pieces, n, 0.1);
                let mut complete = 0;
                while complete < n {
                    complete = (complete + chunk).min(n);
                    rows.advance(&a.band, complete);
                }
                assert!(rows.finish(), "n {n} chunk {chunk}");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&pieces.diagonal), bits(&whole.diagonal), "n {n} chunk {chunk}");
                for i in 0..n {
                    for j in 1..=i.min(3) {
                        let (p, w) = (pieces.lower[i * 4 + j], whole.lower[i * 4 + j]);
                        assert_eq!(
                            p.to_bits(),
                            w.to_bits(),
                            "n {n} chunk {chunk} L[{i}][{}]",
                            i - j
                        );
                    }
                }
            }
        }
        // A diagonal matrix with one zero: the factorisation does not exist, whether the zero
        // falls among the first three rows (the generic rows) or below them (the kernel), and
        // however the rows are fed; shifted, it exists.
        for zero_row in [1, 5] {
            let n = 12;
            let mut a = SymmetricBanded::zeros(n, 3);
            for i in 0..n {
                a.add(i, i, if i == zero_row { 0.0 } else { 2.0 });
            }
            let mut factor = Ldlt::empty();
            assert!(!a.factor_shifted_into(0.0, &mut factor), "zero at row {zero_row}");
            for chunk in [1, 2, 3, 5] {
                let mut rows = CubicRows::new(&mut factor, n, 0.0);
                let mut complete = 0;
                while complete < n {
                    complete = (complete + chunk).min(n);
                    rows.advance(&a.band, complete);
                }
                assert!(!rows.finish(), "zero at row {zero_row}, chunk {chunk}");
            }
            assert!(a.factor_shifted_into(-1.0, &mut factor), "shifted, it has");
        }
    }

    #[test]
    fn inertia_counts_negative_eigenvalues() {
        for seed in 0..20 {
            let (a, dense) = random_banded(15, 2, seed);
            let eigen = dense.symmetric_eigenvalues();
            let shift = 0.05;
            let expected = eigen.iter().filter(|&&l| l < shift).count();
            let mut work = Ldlt::empty();
            assert_eq!(a.count_below(shift, &mut work), Some(expected), "seed {seed}");
        }
    }
}
