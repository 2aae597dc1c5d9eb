//! The first-order moving-least-squares fit of a scalar and a vector field around a point: the
//! one fit of the workspace, used at particles ([`Operators::mls_interpolate`]), at probes
//! ([`mls_at_probes`](crate::mls_at_probes)), at mDBC ghost nodes and at the mirror nodes of
//! open boundaries (`sph_boundary::GhostMoments` is this type).
//!
//! [`Operators::mls_interpolate`]: crate::Operators::mls_interpolate

use sph_core::{Matrix, Real, Vector};

/// Which fit [`MlsMoments::fit`] produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MlsStatus {
    /// First order: exact for linear fields.
    Linear,
    /// The system was singular or below the determinant threshold (too few, collinear or
    /// one-sided neighbours): Shepard values Σ V_j f_j W_j / Σ V_j W_j, gradients zero.
    Shepard,
}

/// The sums over the particles j around a point x_g of the first-order kernel-corrected fit
/// (Liu & Liu 2006; English et al. 2021, Comp. Part. Mech. 9, eq. 12, for the ghost nodes of
/// mDBC): for a field f,
///
/// ```text
/// [ Σ V_j W_gj          Σ V_j (x_j − x_g)ᵀ W_gj      ] [ f_g  ]   [ Σ V_j f_j W_gj  ]
/// [ Σ V_j ∇_gW_gj       Σ V_j ∇_gW_gj ⊗ (x_j − x_g)  ] [ ∇f_g ] = [ Σ V_j f_j ∇_gW_gj ]
/// ```
///
/// solved for one scalar field (the density of mDBC, accumulated from V_j ρ_j = m_j, or any f
/// with `mass` = V_j f_j) and one vector field (the velocity). The first row is the
/// W-weighted least-squares condition on the value, the others the kernel-gradient moments of
/// the first-order consistency condition, so the fit is exact for linear fields whenever the
/// system is regular, also for truncated supports (a ghost node outside the fluid). The
/// (D+1)² system is solved by its Schur complement on the D×D block, so nothing is allocated.
#[derive(Clone, Copy, Debug)]
pub struct MlsMoments<T: Real, const D: usize> {
    a: T,
    b: Vector<T, D>,
    c: Vector<T, D>,
    m: Matrix<T, D>,
    rho_w: T,
    rho_g: Vector<T, D>,
    vel_w: Vector<T, D>,
    vel_g: Matrix<T, D>,
}

impl<T: Real, const D: usize> Default for MlsMoments<T, D> {
    fn default() -> Self {
        Self {
            a: T::zero(),
            b: Vector::zeros(),
            c: Vector::zeros(),
            m: Matrix::zeros(),
            rho_w: T::zero(),
            rho_g: Vector::zeros(),
            vel_w: Vector::zeros(),
            vel_g: Matrix::zeros(),
        }
    }
}

/// The first-order fit at a point x_g ([`MlsMoments::fit`]): the scalar field (the density in
/// mDBC) and the vector field (the velocity) there, and their gradients (zero for the Shepard
/// fallback), so that f(x) ≈ f_g + ∇f_g·(x − x_g).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MlsFit<T: Real, const D: usize> {
    /// The scalar field at x_g (ρ for mDBC).
    pub rho: T,
    /// Its gradient at x_g.
    pub grad_rho: Vector<T, D>,
    /// The vector field at x_g (v).
    pub vel: Vector<T, D>,
    /// Its gradient at x_g: row a is ∇v_a, so v(x) ≈ v_g + ∇v (x − x_g).
    pub grad_vel: Matrix<T, D>,
    /// Which fit this is.
    pub status: MlsStatus,
}

impl<T: Real, const D: usize> MlsMoments<T, D> {
    /// Add particle j: volume `vol` = V_j, `mass` = V_j f_j of the scalar field (m_j for the
    /// density), the vector field's value `vel`, W_gj, ∇_gW_gj and x_j − x_g.
    #[inline(always)]
    pub fn add(
        &mut self,
        vol: T,
        mass: T,
        vel: &Vector<T, D>,
        w: T,
        grad_w: &Vector<T, D>,
        x_jg: &Vector<T, D>,
    ) {
        self.a += vol * w;
        self.b += x_jg * (vol * w);
        self.c += grad_w * vol;
        self.m += grad_w * x_jg.transpose() * vol;
        self.rho_w += mass * w;
        self.rho_g += grad_w * mass;
        self.vel_w += vel * (vol * w);
        self.vel_g += grad_w * vel.transpose() * vol;
    }

    /// The scalar field extrapolated to the point x_g + `x_wg` (for mDBC the wall particle,
    /// x_wg = x_w − x_g), ρ_w = ρ_g + ∇ρ_g·x_wg, and the vector field v_g at x_g itself (the
    /// slip conditions mirror it about the wall: no slip v_w = 2 v_wall − v_g). First order
    /// where |det| of the system is at least `threshold`, else the Shepard values at x_g;
    /// `None` with no particle around it.
    pub fn extrapolate(&self, x_wg: &Vector<T, D>, threshold: T) -> Option<(T, Vector<T, D>)> {
        self.fit(threshold)
            .map(|f| (f.rho + f.grad_rho.dot(x_wg), f.vel))
    }

    /// The fit at x_g: ρ_g, ∇ρ_g, v_g and ∇v_g (row a: ∇v_a = M⁻¹(g_a − c v_a), g_a column a of
    /// Σ V ∇W ⊗ v). First order ([`MlsStatus::Linear`]) where |det| of the system (≈ 1 for a
    /// full support, dimensionless) is at least `threshold` (English et al. 2021 use 10⁻³),
    /// else the Shepard values with zero gradients ([`MlsStatus::Shepard`]); `None` with no
    /// particle of positive weight around x_g.
    pub fn fit(&self, threshold: T) -> Option<MlsFit<T, D>> {
        if !(self.a > T::zero()) {
            return None;
        }
        if let Some(m_inv) = self.m.try_inverse() {
            // Schur complement: (a − bᵀM⁻¹c) f_g = s − bᵀM⁻¹g, ∇f_g = M⁻¹(g − c f_g)
            let bm = m_inv.transpose() * self.b;
            let schur = self.a - bm.dot(&self.c);
            let det = determinant(&self.m) * schur;
            if det.abs() >= threshold && schur != T::zero() {
                let rho = (self.rho_w - bm.dot(&self.rho_g)) / schur;
                let grad_rho = m_inv * (self.rho_g - self.c * rho);
                // component a: (a − bᵀM⁻¹c) v_a = s_a − bᵀM⁻¹g_a, g_a column a of Σ V ∇W ⊗ v
                let vel = (self.vel_w - self.vel_g.transpose() * bm) / schur;
                let grad_vel = (m_inv * (self.vel_g - self.c * vel.transpose())).transpose();
                return Some(MlsFit {
                    rho,
                    grad_rho,
                    vel,
                    grad_vel,
                    status: MlsStatus::Linear,
                });
            }
        }
        Some(MlsFit {
            rho: self.rho_w / self.a,
            grad_rho: Vector::zeros(),
            vel: self.vel_w / self.a,
            grad_vel: Matrix::zeros(),
            status: MlsStatus::Shepard,
        })
    }
}

/// det M by Gaussian elimination with partial pivoting (nalgebra's `determinant` needs
/// dimension bounds a const-generic D does not carry).
fn determinant<T: Real, const D: usize>(m: &Matrix<T, D>) -> T {
    let mut a = *m;
    let mut det = T::one();
    for k in 0..D {
        let p = (k..D)
            .max_by(|&x, &y| {
                a[(x, k)]
                    .abs()
                    .partial_cmp(&a[(y, k)].abs())
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .unwrap_or(k);
        if a[(p, k)] == T::zero() {
            return T::zero();
        }
        if p != k {
            a.swap_rows(p, k);
            det = -det;
        }
        det *= a[(k, k)];
        for r in k + 1..D {
            let f = a[(r, k)] / a[(k, k)];
            for c in k..D {
                let v = a[(k, c)];
                a[(r, c)] -= f * v;
            }
        }
    }
    det
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn determinant_agrees_with_nalgebra() {
        let m = Matrix::<f64, 3>::new(2.0, 1.0, 0.0, 0.5, -1.0, 3.0, 4.0, 0.0, 1.0);
        assert!((determinant(&m) - m.determinant()).abs() < 1e-12);
        let s = Matrix::<f64, 2>::new(1.0, 2.0, 2.0, 4.0);
        assert_eq!(determinant(&s), 0.0);
    }
}
