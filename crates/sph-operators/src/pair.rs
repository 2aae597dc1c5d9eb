//! Per-pair terms of every operator, as small inline functions.
//!
//! A solver with its own fused pair loop (continuity, momentum and diffusion in one pass) calls
//! these so that each formula exists once. Conventions: x_ij = x_i − x_j, r = |x_ij|,
//! ∇_i W_ij = −x_ij F(r) with F ≥ 0 ([`ScaledKernel::f`](sph_kernels::ScaledKernel::f)),
//! V_j = m_j/ρ_j. The [`Operators`](crate::Operators) sums are built from exactly these
//! functions.

use crate::linalg::try_inverse_conditioned;
use sph_core::{Matrix, Real, Vector};

/// Morris weight from the kernel's F: F(r) r²/(r² + εh²) ≥ 0.
///
/// Equal to −x_ij·∇_iW_ij / (|x_ij|² + εh²) = x_ij·∇_jW_ij / (|x_ij|² + εh²), the factor of the
/// Morris Laplacian (lecture, "2nd order derivatives"; Morris, Fox & Zhu 1997, J. Comput. Phys.
/// 136, eq. 25 there with the 0.01 h² regularisation). With `eps_h2 = 0` it is F(r) itself,
/// finite at r = 0.
#[inline(always)]
pub fn morris_weight<T: Real>(r2: T, f: T, eps_h2: T) -> T {
    if eps_h2 == T::zero() {
        f
    } else {
        f * r2 / (r2 + eps_h2)
    }
}

/// Morris weight from an arbitrary (e.g. renormalised) kernel gradient g_ij ≈ ∇_iW_ij:
/// −x_ij·g_ij / (|x_ij|² + εh²). Returns 0 for coincident particles when `eps_h2 = 0`.
#[inline(always)]
pub fn morris_weight_grad<T: Real, const D: usize>(
    x_ij: &Vector<T, D>,
    grad_ij: &Vector<T, D>,
    eps_h2: T,
) -> T {
    let den = x_ij.norm_squared() + eps_h2;
    if den > T::zero() {
        -x_ij.dot(grad_ij) / den
    } else {
        T::zero()
    }
}

/// Pair term of the Morris Laplacian ⟨∇²f⟩_i = 2 Σ_j (f_j − f_i) w_ij V_j, with w_ij the
/// [`morris_weight`]: returns 2 (f_j − f_i) w_ij V_j.
#[inline(always)]
pub fn laplacian_term<T: Real, V: crate::FieldValue<T>>(f_i: V, f_j: V, weight: T, vol_j: T) -> V {
    (f_j - f_i) * (weight * vol_j * T::lit(2.0))
}

/// Viscous acceleration of i due to j in the form of Morris, Fox & Zhu 1997 (eq. 29 there):
/// m_j (μ_i + μ_j)/(ρ_i ρ_j) · (x_ij·∇_iW_ij)/(|x_ij|² + εh²) · v_ij
/// = m_j (μ_i + μ_j)/(ρ_i ρ_j) · w_ij (v_j − v_i), with μ the dynamic viscosity and w_ij the
/// [`morris_weight`]. For uniform μ, ρ the sum over j is ν ⟨∇²v⟩_i.
#[inline(always)]
pub fn viscous_morris_term<T: Real, const D: usize>(
    mu_i: T,
    mu_j: T,
    rho_i: T,
    rho_j: T,
    m_j: T,
    v_ij: &Vector<T, D>,
    weight: T,
) -> Vector<T, D> {
    v_ij * (-(mu_i + mu_j) * m_j * weight / (rho_i * rho_j))
}

/// Coefficient c_ij of the q-form ⟨∇f/ρ⟩_{i,q} = Σ_j c_ij ∇_iW_ij m_j (lecture, "how to
/// discretize differential operator"):
/// c_ij = f_i/(ρ_i^q ρ_j^{2−q}) + f_j/(ρ_i^{2−q} ρ_j^q), for any real q.
///
/// Derivation: discretise the identity ∇f/ρ = (f/ρ^q) ∇(ρ^{q−1}) + ρ^{q−2} ∇(f/ρ^{q−1}) with
/// ⟨∇g⟩_i = Σ_j g_j ∇_iW_ij m_j/ρ_j. **Note:** the lecture's general formula prints the
/// exponents the other way round (f_i/(ρ_i^{2−q} ρ_j^q) + …), which for q = 2 would give
/// f_i/ρ_j² + f_j/ρ_i² and contradicts its own q = 2 case f_i/ρ_i² + f_j/ρ_j²; the form here
/// follows from the identity and reproduces both named cases.
///
/// c_ij = c_ji, so with the antisymmetric ∇_iW_ij the pair forces are equal and opposite and
/// Σ_i m_i a_i = 0. [`q1_coefficient`] and [`q2_coefficient`] are the same for q = 1, 2 without
/// `powf`.
#[inline(always)]
pub fn q_coefficient<T: Real>(f_i: T, f_j: T, rho_i: T, rho_j: T, q: T) -> T {
    let two_q = T::lit(2.0) - q;
    f_i / (rho_i.powf(q) * rho_j.powf(two_q)) + f_j / (rho_i.powf(two_q) * rho_j.powf(q))
}

/// q = 1: c_ij = (f_i + f_j)/(ρ_i ρ_j).
#[inline(always)]
pub fn q1_coefficient<T: Real>(f_i: T, f_j: T, rho_i: T, rho_j: T) -> T {
    (f_i + f_j) / (rho_i * rho_j)
}

/// q = 2: c_ij = f_i/ρ_i² + f_j/ρ_j² (the Hamiltonian form of the lecture's
/// "SPH as Hamiltonian system").
#[inline(always)]
pub fn q2_coefficient<T: Real>(f_i: T, f_j: T, rho_i: T, rho_j: T) -> T {
    f_i / (rho_i * rho_i) + f_j / (rho_j * rho_j)
}

/// ψ_ij of Molteni & Colagrossi 2009 (Comput. Phys. Commun. 180): ρ_j − ρ_i.
#[inline(always)]
pub fn psi_molteni<T: Real>(rho_i: T, rho_j: T) -> T {
    rho_j - rho_i
}

/// ψ_ij of Antuono et al. 2010 (δ-SPH; Comput. Phys. Commun. 181), in the lecture's scaling
/// (the sum carries the factor 2):
/// ψ_ij = (ρ_j − ρ_i) − ½ (⟨∇ρ⟩_i^L + ⟨∇ρ⟩_j^L) · (x_j − x_i),
/// with ⟨∇ρ⟩^L the renormalised density gradients
/// ([`Operators::gradient_renormalized`](crate::Operators::gradient_renormalized)).
/// Zero for a linear density field, and ψ_ji = −ψ_ij.
#[inline(always)]
pub fn psi_antuono<T: Real, const D: usize>(
    rho_i: T,
    rho_j: T,
    grad_rho_i: &Vector<T, D>,
    grad_rho_j: &Vector<T, D>,
    x_ij: &Vector<T, D>,
) -> T {
    // x_j − x_i = −x_ij
    (rho_j - rho_i) + (grad_rho_i + grad_rho_j).dot(x_ij) * T::lit(0.5)
}

/// The hydrostatic reference of Fourtakas et al. 2019 (Comput. Fluids 190, "Local uniform
/// stencil (LUST) boundary condition…", density-diffusion correction of Sect. 2.3; the
/// DualSPHysics `DDT2`).
///
/// For the Tait equation p = B[(ρ/ρ0)^γ − 1], B = c0²ρ0/γ, and hydrostatic pressure
/// p_j − p_i = ρ0 g·(x_j − x_i) (g the signed gravity vector, e.g. (0, −9.81)),
/// ρ_ji^H = ρ0 [(1 + ρ0 g·(x_j − x_i)/B)^{1/γ} − 1].
/// In the usual vertical notation, g·(x_j − x_i) = |g| (z_i − z_j): a particle j below i has
/// ρ_ji^H > 0. It is the exact Tait density difference when p_i = 0, and agrees with the
/// linearised profile ρ_j − ρ_i = ρ0² g·x_ji/(γB) to first order in ρ0 g·x_ji/B everywhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hydrostatic<T: Real, const D: usize> {
    /// Reference density ρ0.
    pub rho0: T,
    /// ρ0 g / B (vector, 1/m).
    pub g_over_b: Vector<T, D>,
    /// 1/γ.
    pub inv_gamma: T,
}

impl<T: Real, const D: usize> Hydrostatic<T, D> {
    /// From ρ0, the numerical speed of sound c0, the Tait exponent γ and gravity g.
    pub fn new(rho0: T, c0: T, gamma: T, gravity: Vector<T, D>) -> Self {
        let b = c0 * c0 * rho0 / gamma;
        Self {
            rho0,
            g_over_b: gravity * (rho0 / b),
            inv_gamma: T::one() / gamma,
        }
    }

    /// ρ_ji^H for x_ij = x_i − x_j. The base 1 + ρ0 g·x_ji/B is clamped at 0 (reached only for
    /// separations larger than the height c0²/(γ|g|) of a column the model can represent).
    #[inline(always)]
    pub fn rho_ji(&self, x_ij: &Vector<T, D>) -> T {
        let base = (T::one() - self.g_over_b.dot(x_ij)).max(T::zero());
        self.rho0 * (base.powf(self.inv_gamma) - T::one())
    }
}

/// ψ_ij of Fourtakas et al. 2019: (ρ_j − ρ_i) − ρ_ji^H, the Molteni term with the hydrostatic
/// part removed, so a fluid at hydrostatic rest sees (almost) no diffusion.
///
/// Unlike [`psi_molteni`] it is antisymmetric only to first order: ψ_ij + ψ_ji =
/// −ρ0[(1 + a)^{1/γ} + (1 − a)^{1/γ} − 2] ≈ ρ0 (1/γ)(1 − 1/γ) a², a = ρ0 g·x_ji/B, so the global
/// sum of the diffusion terms is zero up to this O(a²) term (a ≈ 10⁻³ for usual c0).
#[inline(always)]
pub fn psi_fourtakas<T: Real, const D: usize>(
    rho_i: T,
    rho_j: T,
    x_ij: &Vector<T, D>,
    hydro: &Hydrostatic<T, D>,
) -> T {
    (rho_j - rho_i) - hydro.rho_ji(x_ij)
}

/// Pair term of the δ-SPH density diffusion in the lecture's form (section "diffusive terms,
/// δ-SPH"): 𝒟_i = 2 Σ_j ψ_ij (x_ij·∇_jW_ij)/|x_ij|² V_j = 2 Σ_j ψ_ij F(r) V_j; this returns
/// 2 ψ_ij F(r_ij) V_j. Multiply the sum by δ h c0.
///
/// With ψ_ij = ρ_j − ρ_i the term is diffusive (a density maximum has ψ_ij < 0 for all j and
/// decreases) and is a discrete Laplacian of ρ: it equals [`laplacian_term`] with ε = 0.
#[inline(always)]
pub fn diffusion_term<T: Real>(psi: T, f: T, vol_j: T) -> T {
    psi * f * vol_j * T::lit(2.0)
}

/// Contribution of pair (i, j) to the renormalisation moment matrix
/// M_i = Σ_j V_j ∇_iW_ij ⊗ (x_j − x_i), so that Σ_j (f_j − f_i) ∇_iW_ij V_j = M_i ∇f for any
/// linear f and L_i = M_i⁻¹ (Randles & Libersky 1996; Bonet & Lok 1999).
///
/// (The lecture writes the product as x_ji ⊗ ∇W with the other index convention; the matrix
/// that makes the *corrected gradient* exact is this one. On symmetric stencils both agree.)
#[inline(always)]
pub fn renormalization_moment<T: Real, const D: usize>(
    grad_ij: &Vector<T, D>,
    x_ij: &Vector<T, D>,
    vol_j: T,
) -> Matrix<T, D> {
    grad_ij * x_ij.transpose() * (-vol_j)
}

/// Configuration of a first-order MLS fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MlsConfig<T: Real> {
    /// Largest accepted Frobenius condition number of the (centred) moment matrix before the fit
    /// falls back to the Shepard interpolation (zeroth order).
    pub max_condition: T,
}

impl<T: Real> Default for MlsConfig<T> {
    fn default() -> Self {
        Self {
            max_condition: T::lit(1.0e4),
        }
    }
}

/// Which fit an MLS evaluation produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MlsStatus {
    /// First order: exact for linear fields.
    Linear,
    /// The moment matrix was singular or ill-conditioned (too few or collinear neighbours):
    /// Shepard interpolation Σ f_j W_j V_j / Σ W_j V_j, gradient set to zero.
    Shepard,
    /// No neighbour with W > 0: value and gradient are zero.
    #[default]
    Empty,
}

/// Result of a first-order MLS fit f(x′) ≈ value + gradient·(x′ − x) at a point x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MlsFit<T: Real, const D: usize> {
    /// Interpolated value at x.
    pub value: T,
    /// Fitted gradient.
    pub gradient: Vector<T, D>,
    /// Which fit was used.
    pub status: MlsStatus,
}

impl<T: Real, const D: usize> Default for MlsFit<T, D> {
    fn default() -> Self {
        Self {
            value: T::zero(),
            gradient: Vector::zeros(),
            status: MlsStatus::Empty,
        }
    }
}

/// Accumulator of a first-order moving-least-squares fit (Dilts 1999; used by mDBC, English et
/// al. 2021, Comp. Part. Mech. 9, to extrapolate density to ghost nodes).
///
/// Minimises Σ_j w_j (f_j − a − b·d_j)², d_j = x_j − x, w_j = W(|d_j|) V_j. Solved in D × D
/// form by eliminating a: with S0 = Σ w, S1 = Σ w d, S2 = Σ w d dᵀ, F0 = Σ w f, F1 = Σ w f d,
/// b = (S2 − S1 S1ᵀ/S0)⁻¹ (F1 − S1 F0/S0) and a = (F0 − S1·b)/S0. Exact for linear fields
/// whenever the centred moment matrix is invertible, also for truncated supports.
#[derive(Clone, Copy, Debug)]
pub struct MlsAccumulator<T: Real, const D: usize> {
    s0: T,
    s1: Vector<T, D>,
    s2: Matrix<T, D>,
    f0: T,
    f1: Vector<T, D>,
}

impl<T: Real, const D: usize> Default for MlsAccumulator<T, D> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const D: usize> MlsAccumulator<T, D> {
    /// An empty accumulator.
    #[inline(always)]
    pub fn new() -> Self {
        Self {
            s0: T::zero(),
            s1: Vector::zeros(),
            s2: Matrix::zeros(),
            f0: T::zero(),
            f1: Vector::zeros(),
        }
    }

    /// Add neighbour j: `d = x_j − x`, weight `w = W(|d|) V_j`, value `f = f_j`.
    #[inline(always)]
    pub fn add(&mut self, d: &Vector<T, D>, w: T, f: T) {
        let wd = d * w;
        self.s0 += w;
        self.s1 += wd;
        self.s2 += wd * d.transpose();
        self.f0 += w * f;
        self.f1 += wd * f;
    }

    /// Solve the fit; falls back as documented in [`MlsStatus`].
    #[inline]
    pub fn solve(&self, cfg: &MlsConfig<T>) -> MlsFit<T, D> {
        if self.s0 <= T::zero() || !self.s0.is_finite() {
            return MlsFit::default();
        }
        let inv_s0 = T::one() / self.s0;
        let c = self.s2 - self.s1 * self.s1.transpose() * inv_s0;
        match try_inverse_conditioned(&c, cfg.max_condition) {
            Some(ci) => {
                let b = ci * (self.f1 - self.s1 * (self.f0 * inv_s0));
                MlsFit {
                    value: (self.f0 - self.s1.dot(&b)) * inv_s0,
                    gradient: b,
                    status: MlsStatus::Linear,
                }
            }
            None => MlsFit {
                value: self.f0 * inv_s0,
                gradient: Vector::zeros(),
                status: MlsStatus::Shepard,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q_coefficients_agree_and_are_symmetric() {
        let (fi, fj, ri, rj) = (3.0_f64, -1.5, 998.0, 1004.0);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        assert!(
            rel(
                q_coefficient(fi, fj, ri, rj, 1.0),
                q1_coefficient(fi, fj, ri, rj)
            ) < 1e-14
        );
        assert!(
            rel(
                q_coefficient(fi, fj, ri, rj, 2.0),
                q2_coefficient(fi, fj, ri, rj)
            ) < 1e-14
        );
        let q = 0.7;
        assert_eq!(
            q_coefficient(fi, fj, ri, rj, q),
            q_coefficient(fj, fi, rj, ri, q)
        );
    }

    #[test]
    fn fourtakas_sign_and_surface_exactness() {
        // water column, gravity down (−y); i at the free surface (p_i = 0, ρ_i = ρ0), j 0.1 m deeper
        let (rho0, c0, gamma) = (1000.0_f64, 30.0, 7.0);
        let g = Vector::<f64, 2>::new(0.0, -9.81);
        let hydro = Hydrostatic::new(rho0, c0, gamma, g);
        let b = c0 * c0 * rho0 / gamma;
        let depth = 0.1;
        let rho_j = rho0 * (1.0 + rho0 * 9.81 * depth / b).powf(1.0 / gamma);
        let x_ij = Vector::<f64, 2>::new(0.0, depth); // x_i above x_j
        assert!(hydro.rho_ji(&x_ij) > 0.0);
        let psi = psi_fourtakas(rho0, rho_j, &x_ij, &hydro);
        assert!(psi.abs() < 1e-12 * rho0, "{psi}");
        // Molteni does not vanish there
        assert!(psi_molteni(rho0, rho_j) > 1e-3);
    }
}
