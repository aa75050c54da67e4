//! Eigenvalues and eigenvectors of a general real matrix: nalgebra's real Schur form of the
//! balanced matrix for the eigenvalues, inverse iteration in complex arithmetic for an
//! eigenvector.
//!
//! **Balancing** (a diagonal similarity by powers of 2 that evens out the norms of each row and
//! its column, Parlett–Reinsch, as LAPACK's `dgeev` does) comes first because the period maps mix
//! units: metres, per-period rates and newtons, entries from ~1e-6 to ~1e5. Unbalanced, the
//! Schur form's round-off is ~1e-16 of the largest entry, and a nearly defective cluster of
//! multipliers (the six alike legs) turns it into errors of a few percent in their moduli.

use nalgebra::{Complex, DMatrix, DVector};

use super::LinearError;

/// Iterations of the Schur decomposition before it counts as failed.
const SCHUR_ITERATIONS: usize = 100_000;
/// Inverse-iteration sweeps (each gains ~10 digits on a shift 1e-10 from the eigenvalue).
const INVERSE_SWEEPS: usize = 3;

/// The eigenvalues of the square matrix `a` (module documentation: balanced first).
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, LinearError> {
    let mut balanced = a.clone();
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut balanced);
    let schur = nalgebra::linalg::Schur::try_new(balanced, f64::EPSILON, SCHUR_ITERATIONS)
        .ok_or_else(|| LinearError::Singular("the Schur decomposition did not converge".into()))?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// The largest modulus of the eigenvalues of `a` (its spectral radius).
pub fn spectral_radius(a: &DMatrix<f64>) -> Result<f64, LinearError> {
    Ok(eigenvalues(a)?.iter().map(|l| l.norm()).fold(0.0, f64::max))
}

/// A unit eigenvector of `a` for its eigenvalue `lambda`, by inverse iteration with the shift
/// moved off `lambda` by 1e-10 of the matrix's scale (so that `A − μI` is regular).
pub fn eigenvector(
    a: &DMatrix<f64>,
    lambda: Complex<f64>,
) -> Result<DVector<Complex<f64>>, LinearError> {
    let n = a.nrows();
    let scale = a.amax().max(1.0);
    let shift = lambda + Complex::new(1e-10 * scale, 1e-10 * scale);
    let shifted = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(a[(i, j)], 0.0)
            - if i == j {
                shift
            } else {
                Complex::new(0.0, 0.0)
            }
    });
    let lu = shifted.lu();
    let mut v = DVector::from_fn(n, |i, _| Complex::new(1.0 + (i as f64 * 0.37).sin(), 0.0));
    for _ in 0..INVERSE_SWEEPS {
        v = lu.solve(&v).ok_or_else(|| {
            LinearError::Singular(format!("inverse iteration at the eigenvalue {lambda}"))
        })?;
        let norm = v.norm();
        if !norm.is_finite() || norm == 0.0 {
            return Err(LinearError::Singular(format!(
                "inverse iteration at the eigenvalue {lambda} broke down"
            )));
        }
        v /= Complex::new(norm, 0.0);
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_damped_oscillator_and_a_real_root() {
        // ẍ = −4x − 0.4ẋ (λ = −0.2 ± 1.99i), and ẏ = −3y
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -4.0, -0.4, 0.0, 0.0, 0.0, -3.0]);
        let mut values = eigenvalues(&a).unwrap();
        values.sort_by(|x, y| x.im.total_cmp(&y.im));
        let root = (4.0_f64 - 0.04).sqrt();
        assert!((values[0] - Complex::new(-0.2, -root)).norm() < 1e-12);
        assert!((values[1] - Complex::new(-3.0, 0.0)).norm() < 1e-12);
        assert!((spectral_radius(&a).unwrap() - 3.0).abs() < 1e-12);
        let lambda = values[2];
        let v = eigenvector(&a, lambda).unwrap();
        let av = a.map(|x| Complex::new(x, 0.0)) * &v;
        assert!((av - v.map(|x| x * lambda)).norm() < 1e-9);
    }
}
