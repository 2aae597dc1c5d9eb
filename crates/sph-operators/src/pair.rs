//! Per-pair terms of every operator, as small inline functions.
//!
//! A solver with its own fused pair loop (continuity, momentum and diffusion in one pass) calls
//! these so that each formula exists once. Conventions: x_ij = x_i − x_j, r = |x_ij|,
//! ∇_i W_ij = −x_ij F(r) with F ≥ 0 ([`ScaledKernel::f`](sph_kernels::ScaledKernel::f)),
//! V_j = m_j/ρ_j. The [`Operators`](crate::Operators) sums are built from exactly these
//! functions.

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

/// The lattice moment m of the Morris Laplacian: on the square (2D) or cubic (3D) lattice of
/// spacing dp, V_j = dp^D, the operator 2 Σ_j V_j w_ij (f_j − f_i) ([`laplacian_term`]) applied
/// to a quadratic f = ½ xᵀHx gives m tr H instead of tr H, with
///
/// m = (1/D) Σ_{j≠i} V_j w(r_j) r_j², w = F r²/(r² + εh²) ([`morris_weight`]).
///
/// In the continuum limit (h/dp → ∞) with ε = 0 it is ∫ F r² dV / D = 1; at a fixed h/dp it is
/// not, and it does not converge as dp → 0 (for Wendland C2 at h = 1.3 dp and ε = 0.01 it is
/// 0.963: 4 % too little viscosity at any resolution). Dividing the Morris term by m makes the
/// operator exact for quadratics on the lattice, so what remains is the O(h²) smoothing error
/// (lecture, "2nd order derivatives"; the same consistency argument as the renormalised
/// gradient's M_i⁻¹, applied to the second moment with the lattice as the reference
/// distribution). Computed once from the kernel formula: `h_over_dp` = h/dp, `epsilon` = ε.
pub fn morris_lattice_moment<K: sph_kernels::Kernel, const D: usize>(
    kernel: K,
    h_over_dp: f64,
    epsilon: f64,
) -> f64 {
    let k = sph_kernels::ScaledKernel::<K, f64, D>::with_kernel(kernel, h_over_dp);
    let eps_h2 = epsilon * h_over_dp * h_over_dp;
    let reach = k.radius().ceil() as i64;
    // every lattice point in [−reach, reach]^D, odometer order
    let mut index = [-reach; D];
    let mut sum = 0.0;
    loop {
        let r2: f64 = index.iter().map(|&i| (i * i) as f64).sum();
        if r2 > 0.0 && r2 < k.radius2() {
            sum += morris_weight(r2, k.f(r2.sqrt()), eps_h2) * r2;
        }
        let Some(axis) = index.iter().position(|&i| i < reach) else {
            break;
        };
        index[axis] += 1;
        index[..axis].fill(-reach);
    }
    sum / D as f64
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

/// The hydrostatic density difference of Fourtakas, Domínguez, Vacondio & Rogers 2019
/// (Comput. Fluids 190, "Local uniform stencil (LUST) boundary condition…", Sect. 2.3; the
/// DualSPHysics `DDT2`), linearised.
///
/// The paper writes ρ^H_ji = ρ0[(1 + ρ0 g z_ji/B)^{1/γ} − 1] with B = c0²ρ0/γ (the Tait
/// density difference between j and i in a column at hydrostatic rest; g the signed vertical
/// gravity, z_ji = z_j − z_i). Its first-order form, kept here, is
/// ρ^H_ji = ρ0 |g| z_ij / c0² = k z_ij, with z_ij = z_i − z_j the height of i above j (j lower ⇒
/// denser). It is exactly odd in z_ij, so the pair terms cancel and global mass is conserved to
/// round-off; it costs no `powf` per pair; and in a Tait column it leaves a residual of the
/// same order, O((ρ0 g z/B)²), as the paper's form ([`psi_fourtakas`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hydrostatic<T: Real> {
    /// k = ρ0 |g| / c0² (1/m).
    pub k: T,
}

impl<T: Real> Hydrostatic<T> {
    /// From ρ0, the magnitude |g| of gravity and the numerical speed of sound c0.
    pub fn new(rho0: T, g: T, c0: T) -> Self {
        Self {
            k: rho0 * g / (c0 * c0),
        }
    }

    /// ρ^H_ji for a pair with i at height `z_ij` = z_i − z_j above j.
    #[inline(always)]
    pub fn rho_ji(&self, z_ij: T) -> T {
        self.k * z_ij
    }
}

/// ψ_ij of Fourtakas et al. 2019: (ρ_j − ρ_i) − ρ^H_ji with the linearised hydrostatic
/// difference ρ^H_ji = k z_ij of [`Hydrostatic`] (z_ij = z_i − z_j), the Molteni term with the
/// hydrostatic part removed, so a fluid at hydrostatic rest sees (almost) no diffusion.
///
/// ψ_ji = −ψ_ij exactly. In a Tait column (ρ = ρ0 (1 + P)^{1/γ}, P = ρ0|g|(H − z)/B) the mean
/// value theorem gives ψ_ij = ρ0 (a/γ)[(1 + ξ)^{1/γ−1} − 1] with a = ρ0|g|z_ij/B and ξ between
/// P_i and P_j, so |ψ_ij| ≤ (1 − 1/γ) max(P_i, P_j) ρ0 |a|/γ: second order, where Molteni's
/// ψ is first order.
#[inline(always)]
pub fn psi_fourtakas<T: Real>(rho_i: T, rho_j: T, z_ij: T, hydro: &Hydrostatic<T>) -> T {
    (rho_j - rho_i) - hydro.rho_ji(z_ij)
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

#[cfg(test)]
mod tests {
    use super::*;
    use sph_kernels::{KernelName, QuinticSpline, WendlandC2};

    /// The lattice moment against the values the Poiseuille test computes with its own lattice
    /// sum (Σ_j y_j² w_j over the 2D lattice, crates/sph-solver/tests/channels.rs) and against
    /// the continuum limit: ∫ F r² dV = −∫ W'(r) r dV = D ∫ W dV = D (integration by parts),
    /// so m → 1 as h/dp grows with ε = 0; the lattice sum of a smooth kernel converges to the
    /// integral much faster than 1e-3 by h = 4 dp.
    #[test]
    fn morris_lattice_moment_matches_the_lattice_sums_and_the_continuum_limit() {
        let m = morris_lattice_moment::<_, 2>(WendlandC2, 1.3, 0.01);
        assert!((m - 0.9627).abs() < 5e-5, "{m}");
        let m = morris_lattice_moment::<_, 2>(WendlandC2, 1.5, 0.01);
        assert!((m - 0.985).abs() < 5e-4, "{m}");
        let m = morris_lattice_moment::<_, 2>(QuinticSpline, 1.0, 0.0);
        assert!((m - 1.0008).abs() < 5e-5, "{m}");
        let m = morris_lattice_moment::<_, 2>(QuinticSpline, 1.0, 0.01);
        assert!((m - 0.9940).abs() < 5e-5, "{m}");
        for kernel in [
            KernelName::WendlandC2,
            KernelName::QuinticSpline,
            KernelName::CubicSpline,
        ] {
            let m2 = morris_lattice_moment::<_, 2>(kernel, 4.0, 0.0);
            let m3 = morris_lattice_moment::<_, 3>(kernel, 4.0, 0.0);
            assert!(
                (m2 - 1.0).abs() < 1e-3 && (m3 - 1.0).abs() < 1e-3,
                "{kernel:?}: {m2} {m3}"
            );
        }
    }

    /// What m is for: the Morris Laplacian ([`laplacian_term`] with [`morris_weight`]) of
    /// f = ½ xᵀHx at a lattice point is m tr H, for a full (non-diagonal) H, in 3D.
    #[test]
    fn morris_laplacian_of_a_quadratic_on_the_lattice_is_the_moment_times_the_trace() {
        let (h_over_dp, eps) = (1.3, 0.01);
        let k = sph_kernels::ScaledKernel::<WendlandC2, f64, 3>::with_kernel(WendlandC2, h_over_dp);
        let hess = Matrix::<f64, 3>::new(1.0, 0.3, -0.2, 0.3, -2.0, 0.5, -0.2, 0.5, 4.0);
        let f = |x: &Vector<f64, 3>| 0.5 * x.dot(&(hess * x));
        let xi = Vector::<f64, 3>::new(0.0, 0.0, 0.0);
        let mut lap = 0.0;
        for i in -3..=3 {
            for j in -3..=3 {
                for l in -3..=3 {
                    let xj = Vector::<f64, 3>::new(i as f64, j as f64, l as f64);
                    let r2 = xj.norm_squared();
                    if r2 > 0.0 && r2 < k.radius2() {
                        let w = morris_weight(r2, k.f(r2.sqrt()), eps * h_over_dp * h_over_dp);
                        lap += laplacian_term(f(&xi), f(&xj), w, 1.0);
                    }
                }
            }
        }
        let m = morris_lattice_moment::<_, 3>(WendlandC2, h_over_dp, eps);
        assert!(
            (lap - m * hess.trace()).abs() < 1e-12 * hess.trace().abs(),
            "{lap} vs {m}"
        );
    }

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
    fn fourtakas_sign_and_antisymmetry() {
        // water column, gravity down; i 0.1 m above j, both on the Tait hydrostatic profile
        let (rho0, c0, gamma, g) = (1000.0_f64, 30.0, 7.0, 9.81);
        let hydro = Hydrostatic::new(rho0, g, c0);
        let b = c0 * c0 * rho0 / gamma;
        let depth = 0.1;
        let rho_j = rho0 * (1.0 + rho0 * g * depth / b).powf(1.0 / gamma);
        assert!(hydro.rho_ji(depth) > 0.0, "j below i is denser");
        let psi = psi_fourtakas(rho0, rho_j, depth, &hydro);
        let mo = psi_molteni(rho0, rho_j);
        // second order: |ψ| ≤ (1 − 1/γ) P_j ρ0 a/γ with P_j = a = ρ0 g depth / B
        let a = rho0 * g * depth / b;
        assert!(
            psi.abs() <= (1.0 - 1.0 / gamma) * a * rho0 * a / gamma,
            "{psi}"
        );
        assert!(psi.abs() < 0.01 * mo, "{psi} vs Molteni {mo}");
        assert_eq!(
            psi_fourtakas(rho_j, rho0, -depth, &hydro),
            -psi,
            "exactly odd"
        );
    }
}
