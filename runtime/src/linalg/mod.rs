//! Linear algebra on preallocated buffers, so that a step allocates nothing: [`DenseLu`], LU with
//! partial pivoting on row-major buffers (the implicit method's iteration matrices, Baumgarte's
//! KKT system), and [`SparseLu`], LU of a sparse matrix whose pivot order and fill are fixed when it
//! is analysed (the constraint handling's normal matrix and Φ_u, refactored at every new state).
//! nalgebra's decompositions take their matrix by value and allocate; these do not.

mod sparse;

use nalgebra::ComplexField;

pub use sparse::{Pivoting, SparseLu};

/// A square LU factorization with partial (row) pivoting, `P A = L U`, stored in place; real
/// (`DenseLu`) or complex (`DenseLu<Complex<f64>>`, Radau IIA's complex stage system), pivoting on
/// the modulus.
#[derive(Clone, Debug)]
pub struct DenseLu<T = f64> {
    n: usize,
    lu: Vec<T>,
    pivots: Vec<usize>,
}

/// The matrix was singular to working precision: the pivot of `column` was zero (or not finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularMatrix {
    /// Column whose pivot vanished.
    pub column: usize,
}

impl<T: ComplexField<RealField = f64> + Copy> DenseLu<T> {
    /// Workspace for `n × n` matrices.
    pub fn new(n: usize) -> Self {
        DenseLu {
            n,
            lu: vec![T::zero(); n * n],
            pivots: vec![0; n],
        }
    }

    /// Order of the matrices.
    pub fn order(&self) -> usize {
        self.n
    }

    /// The buffer to fill with the matrix (row-major) before [`DenseLu::factor`].
    pub fn matrix_mut(&mut self) -> &mut [T] {
        &mut self.lu
    }

    /// Factors the matrix written through [`DenseLu::matrix_mut`], in place.
    pub fn factor(&mut self) -> Result<(), SingularMatrix> {
        let n = self.n;
        let a = &mut self.lu;
        for k in 0..n {
            let mut best = k;
            let mut best_abs = a[k * n + k].modulus();
            for r in k + 1..n {
                let v = a[r * n + k].modulus();
                if v > best_abs {
                    best = r;
                    best_abs = v;
                }
            }
            if best_abs == 0.0 || !best_abs.is_finite() {
                return Err(SingularMatrix { column: k });
            }
            self.pivots[k] = best;
            if best != k {
                for c in 0..n {
                    a.swap(k * n + c, best * n + c);
                }
            }
            let inv = T::one() / a[k * n + k];
            for r in k + 1..n {
                let factor = a[r * n + k] * inv;
                a[r * n + k] = factor;
                if factor != T::zero() {
                    for c in k + 1..n {
                        let u = a[k * n + c];
                        a[r * n + c] -= factor * u;
                    }
                }
            }
        }
        Ok(())
    }

    /// Solves `A x = b` in place (`b` becomes `x`) with the last factorization.
    pub fn solve(&self, b: &mut [T]) {
        let n = self.n;
        let a = &self.lu;
        for k in 0..n {
            b.swap(k, self.pivots[k]);
        }
        for r in 1..n {
            let s = dot(&a[r * n..r * n + r], &b[..r]);
            b[r] -= s;
        }
        for r in (0..n).rev() {
            let s = b[r] - dot(&a[r * n + r + 1..(r + 1) * n], &b[r + 1..]);
            b[r] = s / a[r * n + r];
        }
    }

    /// The smallest and largest modulus of a diagonal entry of `U` (a cheap conditioning
    /// indicator).
    pub fn pivot_range(&self) -> (f64, f64) {
        let n = self.n;
        (0..n)
            .map(|k| self.lu[k * n + k].modulus())
            .fold((f64::INFINITY, 0.0), |(lo, hi), v| (lo.min(v), hi.max(v)))
    }
}

/// `x · y` (no conjugation) with four partial sums, so that the compiler can keep several
/// multiply–adds in flight (a single running sum serializes them: the triangular solves ran at
/// ~2 flops/ns).
fn dot<T: ComplexField<RealField = f64> + Copy>(x: &[T], y: &[T]) -> T {
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let mut tail = T::zero();
    for (a, b) in xc.remainder().iter().zip(yc.remainder()) {
        tail += *a * *b;
    }
    let mut acc = [T::zero(); 4];
    for (a, b) in xc.zip(yc) {
        for k in 0..4 {
            acc[k] += a[k] * b[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_pivoting_system() {
        let mut lu = DenseLu::new(3);
        lu.matrix_mut()
            .copy_from_slice(&[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        lu.factor().expect("regular");
        let x = [1.0, -2.0, 0.5];
        let mut b = [2.0 * x[1] + x[2], x[0] + x[1], 3.0 * x[0] + x[2]];
        lu.solve(&mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14, "{b:?}");
        }
    }

    #[test]
    fn solves_a_complex_system() {
        use nalgebra::Complex;
        let c = |re, im| Complex::new(re, im);
        let a = [c(0.0, 1.0), c(2.0, 0.0), c(1.0, -1.0), c(3.0, 0.5)];
        let mut lu = DenseLu::new(2);
        lu.matrix_mut().copy_from_slice(&a);
        lu.factor().expect("regular");
        let x = [c(1.0, -2.0), c(0.5, 0.25)];
        let mut b = [a[0] * x[0] + a[1] * x[1], a[2] * x[0] + a[3] * x[1]];
        lu.solve(&mut b);
        for i in 0..2 {
            assert!((b[i] - x[i]).norm() < 1e-14, "{b:?}");
        }
    }

    #[test]
    fn reports_a_singular_matrix() {
        let mut lu = DenseLu::<f64>::new(2);
        lu.matrix_mut().copy_from_slice(&[1.0, 2.0, 2.0, 4.0]);
        assert_eq!(lu.factor(), Err(SingularMatrix { column: 1 }));
    }
}
