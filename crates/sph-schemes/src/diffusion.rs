//! Density diffusion terms of δ-SPH.

use sph_core::Real;

/// The ψ_ij of the density diffusion term δ h c0 · 2 Σ_j ψ_ij F_ij V_j (lecture, "diffusive
/// terms, δ-SPH"). Every implementation is odd under exchanging i and j (ψ_ji = −ψ_ij), so the
/// V_j-weighted pair terms cancel and global mass Σ V_i Dρ_i/Dt is conserved.
pub trait DensityDiffusion<T: Real>: Copy + Send + Sync + std::fmt::Debug {
    /// Whether the term is present (false only for [`NoDiffusion`]).
    const ACTIVE: bool;
    /// δ.
    fn delta(&self) -> T;
    /// ψ_ij for densities ρ_i, ρ_j and z_ij = (x_i − x_j)·ê_up (height of i above j).
    fn psi(&self, rho_i: T, rho_j: T, z_ij: T) -> T;
}

/// No density diffusion (plain WCSPH).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoDiffusion;

impl<T: Real> DensityDiffusion<T> for NoDiffusion {
    const ACTIVE: bool = false;
    fn delta(&self) -> T {
        T::zero()
    }
    #[inline(always)]
    fn psi(&self, _: T, _: T, _: T) -> T {
        T::zero()
    }
}

/// Molteni & Colagrossi (2009): ψ_ij = ρ_j − ρ_i. Does not vanish in a hydrostatic column,
/// which raises the free surface spuriously (the lecture's warning).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Molteni<T: Real> {
    delta: T,
}

impl<T: Real> Molteni<T> {
    /// Molteni–Colagrossi diffusion with coefficient δ (usually 0.1).
    pub fn new(delta: T) -> Self {
        Self { delta }
    }
}

impl<T: Real> DensityDiffusion<T> for Molteni<T> {
    const ACTIVE: bool = true;
    fn delta(&self) -> T {
        self.delta
    }
    #[inline(always)]
    fn psi(&self, rho_i: T, rho_j: T, _z_ij: T) -> T {
        rho_j - rho_i
    }
}

/// Fourtakas, Dominguez, Vacondio & Rogers (2019): the hydrostatic part is removed,
/// ψ_ij = (ρ_j − ρ_i) − ρ^H_ji, where ρ^H_ji is the density difference between j and i in a
/// hydrostatic column (j lower ⇒ denser).
///
/// The paper writes ρ^H_ji = ρ0[(1 + ρ0 g z_ij / B)^{1/γ} − 1], B = c0²ρ0/γ. We use its
/// first-order form ρ^H_ji = ρ0 g z_ij / c0²: it is exactly odd in z_ij, so the pair terms cancel
/// and global mass is conserved to round-off, it costs no `powf` per pair, and in a Tait column
/// it leaves a residual of the same order, O((ρ0 g z / B)²), as the paper's form does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fourtakas<T: Real> {
    delta: T,
    /// ρ0 g / c0²
    k: T,
}

impl<T: Real> Fourtakas<T> {
    /// Fourtakas diffusion with δ, reference density ρ0, gravity magnitude g and sound speed c0.
    pub fn new(delta: T, rho0: T, g: T, c0: T) -> Self {
        Self {
            delta,
            k: rho0 * g / (c0 * c0),
        }
    }
}

impl<T: Real> DensityDiffusion<T> for Fourtakas<T> {
    const ACTIVE: bool = true;
    fn delta(&self) -> T {
        self.delta
    }
    #[inline(always)]
    fn psi(&self, rho_i: T, rho_j: T, z_ij: T) -> T {
        (rho_j - rho_i) - self.k * z_ij
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{EquationOfState, Tait};

    #[test]
    fn fourtakas_vanishes_on_the_hydrostatic_profile() {
        // A Tait hydrostatic column: p(z) = ρ0 g (H − z) ⇒ ρ(z) = eos.density(p(z)).
        let (rho0, g, c0, h_col) = (1000.0f64, 9.81, 40.0, 1.0);
        let eos = Tait::new(rho0, c0, 7, 0.0);
        let f = Fourtakas::new(0.1, rho0, g, c0);
        let m = Molteni::new(0.1);
        let rho = |z: f64| eos.density(rho0 * g * (h_col - z));
        let k = rho0 * g * 7.0 / (c0 * c0 * rho0);
        for (zi, zj) in [(0.9, 0.85), (0.3, 0.35), (0.5, 0.5), (0.05, 0.0)] {
            let psi_f = f.psi(rho(zi), rho(zj), zi - zj);
            let psi_m = m.psi(rho(zi), rho(zj), zi - zj);
            // ρ^H is exact to first order in k = ρ0 g/B; the remainder is the second-order
            // term of ρ0 (1 + k a)^{1/γ}: |ψ| ≈ ρ0 (γ−1)/γ² k² (H − z) |z_ij|, bounded here
            // with a factor 1.5.
            let bound = 1.5 * rho0 * 6.0 / 49.0 * k * k * (h_col - zi.min(zj)) * (zi - zj).abs();
            assert!(psi_f.abs() <= bound + 1e-12, "ψ_F = {psi_f}, bound {bound}");
            if zi != zj {
                // Molteni's ψ is the full first-order difference ρ0 k z_ij / γ
                let first = rho0 * k * (zi - zj) / 7.0;
                assert!((psi_m.abs() - first.abs()).abs() < 0.05 * first.abs());
                assert!(
                    psi_f.abs() < 0.05 * psi_m.abs(),
                    "Fourtakas removes ≥ 95% of it"
                );
            }
        }
    }
}
