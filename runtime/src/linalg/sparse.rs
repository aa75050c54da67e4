//! [`SparseLu`]: `A = L U` of a square sparse matrix whose pivot order and fill pattern are chosen
//! once, by [`SparseLu::analyse`] at given values, and then kept: [`SparseLu::factor`] at new values
//! of the same pattern runs a fixed list of multiply–adds over the entries that can be non-zero,
//! and allocates nothing. This is the run-time form of what the generator does for the Schur solve
//! at generation time: the structure is the mechanism's, only the numbers change from step to step.

// Index loops over the dense analysis matrix read closer to the elimination than iterators.
#![allow(clippy::needless_range_loop)]

use super::SingularMatrix;

/// Where [`SparseLu::analyse`] may take its pivots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pivoting {
    /// On the diagonal only, in minimum-degree order: for symmetric positive definite matrices
    /// (the normal matrix `Φ_q Φ_qᵀ`), where every diagonal order is stable.
    Diagonal,
    /// Anywhere, in Markowitz order among the entries at least `THRESHOLD` times the largest of
    /// their column (threshold partial pivoting): for general matrices (Φ_u).
    Threshold,
}

/// Threshold of [`Pivoting::Threshold`]: a pivot is at least this fraction of the largest entry of
/// its column in the active submatrix.
pub const THRESHOLD: f64 = 0.1;

/// [`SparseLu::factor`] rejects a pivot at most this fraction of the largest entry of the matrix:
/// the fixed order no longer fits the values (analyse again).
const PIVOT_TOLERANCE: f64 = 1e-13;

/// Slot marker of an entry that stays zero.
const EMPTY: usize = usize::MAX;

/// A sparse LU factorization with a fixed pivot order and fill pattern (see the module
/// documentation). Fill it through [`SparseLu::slot`] and [`SparseLu::values_mut`], then
/// [`SparseLu::factor`] and [`SparseLu::solve`].
#[derive(Clone, Debug)]
pub struct SparseLu {
    n: usize,
    /// The matrix's entries, then its factors, one slot per entry that can be non-zero.
    values: Vec<f64>,
    /// Slot of entry `(r, c)` at `r n + c`, or [`EMPTY`].
    slot_of: Vec<usize>,
    /// Row and column of the `k`-th pivot.
    pivot_rows: Vec<usize>,
    pivot_cols: Vec<usize>,
    /// Slot of the `k`-th pivot.
    diagonal: Vec<usize>,
    /// Eliminations of step `k`: `eliminations[step_starts[k]..step_starts[k + 1]]`.
    step_starts: Vec<usize>,
    /// `(slot of the multiplier l, end of its updates)`; its updates start where the previous
    /// elimination's end.
    eliminations: Vec<(usize, usize)>,
    /// Target slots: the `i`-th update of an elimination at step `k` is `target −= l · u_i`, with
    /// `u_i` the `i`-th entry of pivot row `k`'s U part (every elimination runs over all of it).
    updates: Vec<usize>,
    /// Slots of pivot row `k`: `row_starts[k]..row_starts[k + 1]`, L's part before `diagonal[k]`,
    /// U's after.
    row_starts: Vec<usize>,
    /// The pivot step of each slot's column.
    step_of_slot: Vec<usize>,
    work: Vec<f64>,
}

impl SparseLu {
    /// Chooses the pivot order of the `n × n` matrix whose structurally non-zero entries are
    /// `pattern` (duplicates allowed, summed) with the given `values` (parallel to `pattern`), and
    /// the fill it causes; the values are only used to choose stable pivots, [`SparseLu::factor`]
    /// still needs them loaded. Fails when no admissible pivot is left at some step.
    pub fn analyse(
        n: usize,
        pattern: &[(usize, usize)],
        values: &[f64],
        pivoting: Pivoting,
    ) -> Result<Self, SingularMatrix> {
        let mut a = vec![0.0; n * n];
        let mut structural = vec![false; n * n];
        for (&(r, c), v) in pattern.iter().zip(values) {
            a[r * n + c] += v;
            structural[r * n + c] = true;
        }
        if pivoting == Pivoting::Diagonal {
            for i in 0..n {
                structural[i * n + i] = true;
            }
        }
        let (pivot_rows, pivot_cols) = choose_pivots(n, &mut a, &mut structural, pivoting)?;
        Ok(Self::with_order(n, &structural, pivot_rows, pivot_cols))
    }

    /// The factorization's tables from the filled pattern and the pivot order. The slots go pivot
    /// row by pivot row, each row's L part, pivot and U part in turn, so that the triangular solves
    /// read the factors in storage order.
    fn with_order(
        n: usize,
        filled: &[bool],
        pivot_rows: Vec<usize>,
        pivot_cols: Vec<usize>,
    ) -> Self {
        let mut step_of_col = vec![0; n];
        for (k, &c) in pivot_cols.iter().enumerate() {
            step_of_col[c] = k;
        }
        let mut slot_of = vec![EMPTY; n * n];
        let (mut row_starts, mut diagonal, mut step_of_slot) = (vec![0], Vec::new(), Vec::new());
        for (k, &pr) in pivot_rows.iter().enumerate() {
            let mut steps: Vec<usize> = (0..n)
                .filter(|&c| filled[pr * n + c])
                .map(|c| step_of_col[c])
                .collect();
            steps.sort_unstable();
            for j in steps {
                if j == k {
                    diagonal.push(step_of_slot.len());
                }
                slot_of[pr * n + pivot_cols[j]] = step_of_slot.len();
                step_of_slot.push(j);
            }
            row_starts.push(step_of_slot.len());
        }
        let (mut step_starts, mut eliminations, mut updates) = (vec![0], Vec::new(), Vec::new());
        for k in 0..n {
            let (pr, pc) = (pivot_rows[k], pivot_cols[k]);
            let pivot_row_upper = diagonal[k] + 1..row_starts[k + 1];
            for &r in &pivot_rows[k + 1..] {
                let l = slot_of[r * n + pc];
                if l == EMPTY {
                    continue;
                }
                for u in pivot_row_upper.clone() {
                    let c = pivot_cols[step_of_slot[u]];
                    updates.push(slot_of[r * n + c]);
                }
                eliminations.push((l, updates.len()));
            }
            step_starts.push(eliminations.len());
            debug_assert_eq!(slot_of[pr * n + pc], diagonal[k]);
        }
        SparseLu {
            n,
            values: vec![0.0; step_of_slot.len()],
            slot_of,
            pivot_rows,
            pivot_cols,
            diagonal,
            row_starts,
            step_of_slot,
            step_starts,
            eliminations,
            updates,
            work: vec![0.0; n],
        }
    }

    /// Order of the matrix.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Entries the factors can hold (the matrix's pattern and its fill).
    pub fn stored_entries(&self) -> usize {
        self.values.len()
    }

    /// Multiply–adds of one [`SparseLu::factor`].
    pub fn factor_updates(&self) -> usize {
        self.updates.len()
    }

    /// The row of the pivot taken at elimination step `step` (the step a [`SingularMatrix`] from
    /// [`SparseLu::factor`] names).
    pub fn pivot_row(&self, step: usize) -> usize {
        self.pivot_rows[step]
    }

    /// The slot of entry `(r, c)` in [`SparseLu::values_mut`]; `None` for an entry outside the
    /// analysed pattern (which must stay zero).
    pub fn slot(&self, r: usize, c: usize) -> Option<usize> {
        let s = self.slot_of[r * self.n + c];
        (s != EMPTY).then_some(s)
    }

    /// The slots to fill with the matrix before [`SparseLu::factor`] (zero them first: the last
    /// factorization is stored there).
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Factors the matrix loaded through [`SparseLu::values_mut`], in place, with the analysed
    /// pivot order. Fails on a pivot that is not finite or at most `1e-13` times the largest entry
    /// (the order no longer fits: analyse again at these values).
    pub fn factor(&mut self) -> Result<(), SingularMatrix> {
        let largest = self.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let v = &mut self.values;
        let mut start = 0;
        for k in 0..self.n {
            let pivot = v[self.diagonal[k]];
            if !pivot.is_finite() || pivot.abs() <= PIVOT_TOLERANCE * largest {
                return Err(SingularMatrix { column: k });
            }
            let inv = 1.0 / pivot;
            // the pivot row's U part, final at this step, read by every elimination below it
            let upper = &v[self.diagonal[k] + 1..self.row_starts[k + 1]];
            let row = &mut self.work[..upper.len()];
            row.copy_from_slice(upper);
            for &(l, end) in &self.eliminations[self.step_starts[k]..self.step_starts[k + 1]] {
                v[l] *= inv;
                let f = v[l];
                for (&target, &u) in self.updates[start..end].iter().zip(&*row) {
                    v[target] -= f * u;
                }
                start = end;
            }
        }
        Ok(())
    }

    /// Solves `A x = b` in place (`b` becomes `x`) with the last factorization.
    pub fn solve(&mut self, b: &mut [f64]) {
        let (v, steps, y) = (&self.values, &self.step_of_slot, &mut self.work);
        let dot = |slots: std::ops::Range<usize>, y: &[f64]| -> f64 {
            v[slots.clone()]
                .iter()
                .zip(&steps[slots])
                .map(|(a, &j)| a * y[j])
                .sum()
        };
        for k in 0..self.n {
            y[k] = b[self.pivot_rows[k]] - dot(self.row_starts[k]..self.diagonal[k], y);
        }
        for k in (0..self.n).rev() {
            let d = self.diagonal[k];
            y[k] = (y[k] - dot(d + 1..self.row_starts[k + 1], y)) / v[d];
        }
        for (k, &c) in self.pivot_cols.iter().enumerate() {
            b[c] = y[k];
        }
    }

    /// The smallest and largest absolute pivot of the last factorization (a cheap conditioning
    /// indicator).
    pub fn pivot_range(&self) -> (f64, f64) {
        self.diagonal
            .iter()
            .map(|&s| self.values[s].abs())
            .fold((f64::INFINITY, 0.0), |(lo, hi), v| (lo.min(v), hi.max(v)))
    }
}

/// Eliminates the dense `a` (`structural` marking the entries that can be non-zero, updated with
/// the fill) in the order `pivoting` chooses; returns the pivot rows and columns in order.
fn choose_pivots(
    n: usize,
    a: &mut [f64],
    structural: &mut [bool],
    pivoting: Pivoting,
) -> Result<(Vec<usize>, Vec<usize>), SingularMatrix> {
    let mut row_active = vec![true; n];
    let mut col_active = vec![true; n];
    let (mut pivot_rows, mut pivot_cols) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut col_max = vec![0.0f64; n];
    let mut row_count = vec![0usize; n];
    let mut col_count = vec![0usize; n];
    for k in 0..n {
        // the active submatrix's column maxima and row and column counts
        col_max.fill(0.0);
        row_count.fill(0);
        col_count.fill(0);
        for r in (0..n).filter(|&r| row_active[r]) {
            for c in (0..n).filter(|&c| col_active[c] && structural[r * n + c]) {
                col_max[c] = col_max[c].max(a[r * n + c].abs());
                row_count[r] += 1;
                col_count[c] += 1;
            }
        }
        // (Markowitz cost, −relative size, row, column) of the best admissible pivot
        let mut best: Option<(usize, f64, usize, usize)> = None;
        for r in (0..n).filter(|&r| row_active[r]) {
            let cols: Vec<usize> = match pivoting {
                Pivoting::Diagonal => vec![r],
                Pivoting::Threshold => (0..n).filter(|&c| col_active[c]).collect(),
            };
            for c in cols {
                let v = a[r * n + c].abs();
                let admissible = match pivoting {
                    Pivoting::Diagonal => v > 0.0,
                    Pivoting::Threshold => v > 0.0 && v >= THRESHOLD * col_max[c],
                };
                if !structural[r * n + c] || !admissible || !v.is_finite() {
                    continue;
                }
                let cost = (row_count[r] - 1) * (col_count[c] - 1);
                let candidate = (cost, -v / col_max[c], r, c);
                if best.is_none_or(|b| (candidate.0, candidate.1) < (b.0, b.1)) {
                    best = Some(candidate);
                }
            }
        }
        let Some((_, _, pr, pc)) = best else {
            return Err(SingularMatrix { column: k });
        };
        row_active[pr] = false;
        col_active[pc] = false;
        pivot_rows.push(pr);
        pivot_cols.push(pc);
        let pivot = a[pr * n + pc];
        let rows: Vec<usize> = (0..n)
            .filter(|&r| row_active[r] && structural[r * n + pc])
            .collect();
        let cols: Vec<usize> = (0..n)
            .filter(|&c| col_active[c] && structural[pr * n + c])
            .collect();
        for r in rows {
            let f = a[r * n + pc] / pivot;
            for &c in &cols {
                a[r * n + c] -= f * a[pr * n + c];
                structural[r * n + c] = true;
            }
        }
    }
    Ok((pivot_rows, pivot_cols))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::DenseLu;

    /// A sparse 6 × 6 test matrix with a zero diagonal entry (row 0 must pivot elsewhere).
    fn matrix(scale: f64) -> (Vec<(usize, usize)>, Vec<f64>) {
        let entries = [
            (0, 1, 2.0),
            (0, 4, 1.0),
            (1, 0, 3.0),
            (1, 1, 1.0),
            (2, 2, 4.0),
            (2, 5, -1.0),
            (3, 0, 1.0),
            (3, 3, 5.0),
            (4, 4, 2.0),
            (4, 1, 1.0),
            (5, 5, 3.0),
            (5, 2, 1.0),
            (5, 0, 0.5),
        ];
        let pattern = entries.iter().map(|&(r, c, _)| (r, c)).collect();
        let values = entries
            .iter()
            .enumerate()
            .map(|(i, &(_, _, v))| v * (1.0 + scale * i as f64))
            .collect();
        (pattern, values)
    }

    fn load(lu: &mut SparseLu, pattern: &[(usize, usize)], values: &[f64]) {
        lu.values_mut().fill(0.0);
        for (&(r, c), v) in pattern.iter().zip(values) {
            let s = lu.slot(r, c).expect("analysed");
            lu.values_mut()[s] += v;
        }
    }

    /// Refactored at other values of the same pattern, the solve matches a dense LU's.
    #[test]
    fn refactors_new_values_with_the_analysed_order() {
        let (pattern, values) = matrix(0.0);
        let mut lu = SparseLu::analyse(6, &pattern, &values, Pivoting::Threshold).expect("regular");
        for scale in [0.0, 0.1, -0.05] {
            let (_, values) = matrix(scale);
            load(&mut lu, &pattern, &values);
            lu.factor().expect("regular");
            let mut dense = DenseLu::new(6);
            for (&(r, c), v) in pattern.iter().zip(&values) {
                dense.matrix_mut()[r * 6 + c] += v;
            }
            dense.factor().expect("regular");
            let b = [1.0, -2.0, 0.5, 3.0, 0.25, -1.5];
            let (mut x, mut y) = (b, b);
            lu.solve(&mut x);
            dense.solve(&mut y);
            for i in 0..6 {
                assert!((x[i] - y[i]).abs() < 1e-13, "{x:?} {y:?}");
            }
        }
        assert!(lu.factor_updates() < 6 * 6 * 6 / 3);
    }

    /// Diagonal pivoting of a symmetric positive definite matrix.
    #[test]
    fn solves_a_symmetric_positive_definite_system_on_its_diagonal() {
        // tridiagonal [4 1; 1 4 1; …] with a corner entry
        let mut pattern = Vec::new();
        let mut values = Vec::new();
        for i in 0..5 {
            pattern.push((i, i));
            values.push(4.0);
            if i + 1 < 5 {
                pattern.extend([(i, i + 1), (i + 1, i)]);
                values.extend([1.0, 1.0]);
            }
        }
        pattern.extend([(0, 4), (4, 0)]);
        values.extend([0.5, 0.5]);
        let mut lu = SparseLu::analyse(5, &pattern, &values, Pivoting::Diagonal).expect("spd");
        load(&mut lu, &pattern, &values);
        lu.factor().expect("spd");
        let x = [1.0, 2.0, -1.0, 0.5, 3.0];
        let mut b = [0.0; 5];
        for (&(r, c), v) in pattern.iter().zip(&values) {
            b[r] += v * x[c];
        }
        lu.solve(&mut b);
        for i in 0..5 {
            assert!((b[i] - x[i]).abs() < 1e-14, "{b:?}");
        }
    }

    #[test]
    fn reports_a_singular_matrix() {
        let pattern = [(0, 0), (0, 1), (1, 0), (1, 1)];
        let err = SparseLu::analyse(2, &pattern, &[1.0, 2.0, 2.0, 4.0], Pivoting::Threshold);
        assert_eq!(err.err(), Some(SingularMatrix { column: 1 }));
        // analysed at regular values, refactored at singular ones
        let mut lu = SparseLu::analyse(2, &pattern, &[1.0, 2.0, 0.0, 4.0], Pivoting::Threshold)
            .expect("regular");
        load(&mut lu, &pattern, &[1.0, 2.0, 2.0, 4.0]);
        assert!(lu.factor().is_err());
    }
}
