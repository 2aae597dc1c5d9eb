//! Small dense linear algebra for D × D matrices (D ≤ 3 in practice), allocation-free.

use sph_core::{Matrix, Real};

/// Smallest eigenvalue of the symmetric part ½(A + Aᵀ) of `a`, by cyclic Jacobi rotations.
///
/// Used for free-surface detection (Marrone et al. 2010: the smallest eigenvalue of the
/// renormalisation moment matrix is ≈ 1 inside the fluid and drops towards 0 at the surface).
pub fn min_symmetric_eigenvalue<T: Real, const D: usize>(a: &Matrix<T, D>) -> T {
    let half = T::lit(0.5);
    let mut s = (a + a.transpose()) * half;
    if D == 1 {
        return s[(0, 0)];
    }
    for _sweep in 0..32 {
        let mut off = T::zero();
        let mut diag = T::zero();
        for p in 0..D {
            diag += s[(p, p)] * s[(p, p)];
            for q in p + 1..D {
                off += s[(p, q)] * s[(p, q)];
            }
        }
        if off <= diag * T::EPSILON * T::EPSILON || off == T::zero() {
            break;
        }
        for p in 0..D {
            for q in p + 1..D {
                let apq = s[(p, q)];
                if apq == T::zero() {
                    continue;
                }
                // Rotation annihilating s_pq (Golub & Van Loan, Alg. 8.5.1).
                let theta = (s[(q, q)] - s[(p, p)]) / (apq * T::lit(2.0));
                let sign = if theta >= T::zero() {
                    T::one()
                } else {
                    -T::one()
                };
                let t = sign / (theta.abs() + (theta * theta + T::one()).sqrt());
                let c = T::one() / (t * t + T::one()).sqrt();
                let sn = t * c;
                for k in 0..D {
                    let skp = s[(k, p)];
                    let skq = s[(k, q)];
                    s[(k, p)] = c * skp - sn * skq;
                    s[(k, q)] = sn * skp + c * skq;
                }
                for k in 0..D {
                    let spk = s[(p, k)];
                    let sqk = s[(q, k)];
                    s[(p, k)] = c * spk - sn * sqk;
                    s[(q, k)] = sn * spk + c * sqk;
                }
            }
        }
    }
    let mut m = s[(0, 0)];
    for k in 1..D {
        m = m.min(s[(k, k)]);
    }
    m
}

/// Inverse of `a` by Gauss–Jordan elimination with partial pivoting, or `None` when `a` is
/// singular or its Frobenius condition number ‖A‖_F ‖A⁻¹‖_F exceeds `max_condition` (or the
/// result is not finite).
pub fn try_inverse_conditioned<T: Real, const D: usize>(
    a: &Matrix<T, D>,
    max_condition: T,
) -> Option<Matrix<T, D>> {
    let mut m = *a;
    let mut inv = Matrix::<T, D>::identity();
    let scale = a.norm();
    if scale <= T::zero() || !scale.is_finite() {
        return None;
    }
    for col in 0..D {
        let mut piv = col;
        let mut best = m[(col, col)].abs();
        for r in col + 1..D {
            let v = m[(r, col)].abs();
            if v > best {
                best = v;
                piv = r;
            }
        }
        if best <= scale * T::EPSILON * T::lit(4.0) {
            return None;
        }
        if piv != col {
            m.swap_rows(piv, col);
            inv.swap_rows(piv, col);
        }
        let d = T::one() / m[(col, col)];
        for k in 0..D {
            m[(col, k)] *= d;
            inv[(col, k)] *= d;
        }
        for r in 0..D {
            if r != col {
                let factor = m[(r, col)];
                if factor != T::zero() {
                    for k in 0..D {
                        let mc = m[(col, k)];
                        let ic = inv[(col, k)];
                        m[(r, k)] -= factor * mc;
                        inv[(r, k)] -= factor * ic;
                    }
                }
            }
        }
    }
    let cond = scale * inv.norm();
    if !cond.is_finite() || cond > max_condition {
        return None;
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_and_inverse() {
        let a = Matrix::<f64, 3>::new(4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 1.0);
        let inv = try_inverse_conditioned(&a, 1e6).unwrap();
        assert!((a * inv - Matrix::<f64, 3>::identity()).norm() < 1e-12);
        // characteristic polynomial root check: det(A − λ I) = 0
        let l = min_symmetric_eigenvalue(&a);
        let det = (a - Matrix::<f64, 3>::identity() * l).determinant();
        assert!(det.abs() < 1e-10, "{l} {det}");
        assert!(l > 0.0 && l < 1.0);
        let sing = Matrix::<f64, 2>::new(1.0, 2.0, 2.0, 4.0);
        assert!(try_inverse_conditioned(&sing, 1e6).is_none());
        let ill = Matrix::<f64, 2>::new(1.0, 0.0, 0.0, 1e-5);
        assert!(try_inverse_conditioned(&ill, 1e3).is_none());
        assert!(try_inverse_conditioned(&ill, 1e6).is_some());
    }
}
