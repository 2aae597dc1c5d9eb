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

    /// How many values [`push_values`](Self::push_values) writes: 2 + 4D + 2D².
    pub const VALUES: usize = 2 + 4 * D + 2 * D * D;

    /// Append every sum, in a fixed order. The moments of a union of particle sets are the sums
    /// of each set's, so a domain-decomposed run adds these values over its ranks and reads
    /// the total back with [`from_values`](Self::from_values).
    pub fn push_values(&self, out: &mut Vec<T>) {
        out.push(self.a);
        out.extend(self.b.iter().chain(&self.c).chain(self.m.iter()));
        out.push(self.rho_w);
        out.extend(
            self.rho_g
                .iter()
                .chain(&self.vel_w)
                .chain(self.vel_g.iter()),
        );
    }

    /// The moments whose values [`push_values`](Self::push_values) wrote at the start of
    /// `v` (at least [`VALUES`](Self::VALUES) long).
    pub fn from_values(v: &[T]) -> Self {
        let vector = |at: usize| Vector::<T, D>::from_fn(|k, _| v[at + k]);
        let matrix = |at: usize| Matrix::<T, D>::from_column_slice(&v[at..at + D * D]);
        let at_m = 1 + 2 * D;
        let at_rho = at_m + D * D;
        Self {
            a: v[0],
            b: vector(1),
            c: vector(1 + D),
            m: matrix(at_m),
            rho_w: v[at_rho],
            rho_g: vector(at_rho + 1),
            vel_w: vector(at_rho + 1 + D),
            vel_g: matrix(at_rho + 1 + 2 * D),
        }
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

    /// The moments of two particle sets, written as values and added, are the moments of the
    /// union: the two orders of addition differ by round-off (1e-15 relative), which the
    /// fit's 4×4 system amplifies by its condition number (here below 1e4), so the fits agree
    /// to 1e-10; a value read back from the wrong place changes the fit at order 1. Values
    /// written, read and written again are the same bits.
    #[test]
    fn values_of_two_sets_add_to_the_moments_of_their_union() {
        fn moments(js: std::ops::Range<usize>) -> MlsMoments<f64, 3> {
            let mut m = MlsMoments::default();
            for j in js {
                let t = j as f64;
                let x = Vector::<f64, 3>::new(t.sin(), (1.3 * t).cos(), 0.2 * t - 0.5);
                let v = Vector::<f64, 3>::new(0.1 * t, -t.cos(), 2.0);
                m.add(
                    0.9 + 0.01 * t,
                    1000.0 + t,
                    &v,
                    1.0 / (1.0 + t),
                    &(x * -0.7),
                    &x,
                );
            }
            m
        }
        let (a, b, all) = (moments(0..7), moments(7..20), moments(0..20));
        let (mut va, mut vb) = (Vec::new(), Vec::new());
        a.push_values(&mut va);
        b.push_values(&mut vb);
        assert_eq!(va.len(), MlsMoments::<f64, 3>::VALUES);
        let sum: Vec<f64> = va.iter().zip(&vb).map(|(x, y)| x + y).collect();
        let (fit, want) = (
            MlsMoments::<f64, 3>::from_values(&sum).fit(1e-12).unwrap(),
            all.fit(1e-12).unwrap(),
        );
        assert_eq!(fit.status, MlsStatus::Linear);
        assert!((fit.rho - want.rho).abs() <= 1e-10 * want.rho.abs());
        assert!((fit.vel - want.vel).norm() <= 1e-10 * (1.0 + want.vel.norm()));
        assert!((fit.grad_vel - want.grad_vel).norm() <= 1e-9 * (1.0 + want.grad_vel.norm()));
        let back = MlsMoments::<f64, 3>::from_values(&va);
        let mut again = Vec::new();
        back.push_values(&mut again);
        assert_eq!(again, va);
    }
}
