//! Density diffusion terms of δ-SPH.

use crate::{PairData, ParticleData};
use sph_core::Real;
use sph_operators::pair::{self, Hydrostatic};

/// The ψ_ij of the density diffusion term δ h c0 · 2 Σ_j ψ_ij F_ij V_j (lecture, "diffusive
/// terms, δ-SPH"). Every implementation is odd under exchanging i and j (ψ_ji = −ψ_ij), so the
/// V_j-weighted pair terms cancel and global mass Σ V_i Dρ_i/Dt is conserved.
pub trait DensityDiffusion<T: Real>: Copy + Send + Sync + std::fmt::Debug {
    /// Whether the term is present (false only for [`NoDiffusion`]).
    const ACTIVE: bool;
    /// Whether ψ reads the renormalised density gradients [`ParticleData::grad_rho`].
    const NEEDS_GRADIENT: bool = false;
    /// δ.
    fn delta(&self) -> T;
    /// Whether the term is present, at run time ([`AnyDiffusion`] decides per value).
    fn is_active(&self) -> bool {
        Self::ACTIVE
    }
    /// Whether ψ reads the density gradients, at run time.
    fn needs_gradient(&self) -> bool {
        Self::NEEDS_GRADIENT
    }
    /// ψ_ij of the pair (i, j); `pair.z_ij` = (x_i − x_j)·ê_up is the height of i above j.
    fn psi<const D: usize>(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> T;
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
    fn psi<const D: usize>(
        &self,
        _: &ParticleData<T, D>,
        _: &ParticleData<T, D>,
        _: &PairData<T, D>,
    ) -> T {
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
    fn psi<const D: usize>(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        _: &PairData<T, D>,
    ) -> T {
        pair::psi_molteni(i.rho, j.rho)
    }
}

/// Fourtakas, Domínguez, Vacondio & Rogers (2019): the hydrostatic part is removed,
/// ψ_ij = (ρ_j − ρ_i) − ρ^H_ji, where ρ^H_ji is the density difference between j and i in a
/// hydrostatic column (j lower ⇒ denser): [`sph_operators::pair::psi_fourtakas`] with the
/// first-order ρ^H_ji = ρ0 g z_ij / c0² of [`Hydrostatic`] (exactly odd in z_ij, so global mass
/// is conserved to round-off, and no `powf` per pair; the paper's
/// ρ0[(1 + ρ0 g z_ij / B)^{1/γ} − 1], B = c0²ρ0/γ, leaves a residual of the same order in a Tait
/// column).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fourtakas<T: Real> {
    delta: T,
    hydro: Hydrostatic<T>,
}

impl<T: Real> Fourtakas<T> {
    /// Fourtakas diffusion with δ, reference density ρ0, gravity magnitude g and sound speed c0.
    pub fn new(delta: T, rho0: T, g: T, c0: T) -> Self {
        Self {
            delta,
            hydro: Hydrostatic::new(rho0, g, c0),
        }
    }

    /// The hydrostatic density difference it removes.
    pub fn hydrostatic(&self) -> &Hydrostatic<T> {
        &self.hydro
    }
}

impl<T: Real> DensityDiffusion<T> for Fourtakas<T> {
    const ACTIVE: bool = true;
    fn delta(&self) -> T {
        self.delta
    }
    #[inline(always)]
    fn psi<const D: usize>(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> T {
        pair::psi_fourtakas(i.rho, j.rho, pair.z_ij, &self.hydro)
    }
}

/// Antuono, Colagrossi, Marrone & Molteni (2010), the δ-SPH of the lecture:
/// ψ_ij = (ρ_j − ρ_i) − ½ (⟨∇ρ⟩^L_i + ⟨∇ρ⟩^L_j)·(x_j − x_i)
/// ([`sph_operators::pair::psi_antuono`]), with the renormalised density gradients
/// ⟨∇ρ⟩^L_i = L_i Σ_j (ρ_j − ρ_i) ∇_iW_ij V_j that the solver computes before the pair loop.
/// It vanishes for any linear density field, so the hydrostatic stratification is not diffused
/// away; the price is one more neighbour pass per force evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Antuono<T: Real> {
    delta: T,
}

impl<T: Real> Antuono<T> {
    /// Antuono diffusion with coefficient δ (usually 0.1).
    pub fn new(delta: T) -> Self {
        Self { delta }
    }
}

impl<T: Real> DensityDiffusion<T> for Antuono<T> {
    const ACTIVE: bool = true;
    const NEEDS_GRADIENT: bool = true;
    fn delta(&self) -> T {
        self.delta
    }
    #[inline(always)]
    fn psi<const D: usize>(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> T {
        pair::psi_antuono(i.rho, j.rho, &i.grad_rho, &j.grad_rho, &pair.x_ij)
    }
}

/// A density diffusion chosen at run time (scene key `physics.diffusion`). The scene driver
/// compiles WCSPH once for all diffusion terms instead of once per term; the match is one
/// predictable branch per pair, and `None` contributes ψ = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyDiffusion<T: Real> {
    /// [`NoDiffusion`].
    None,
    /// [`Molteni`].
    Molteni(Molteni<T>),
    /// [`Fourtakas`].
    Fourtakas(Fourtakas<T>),
    /// [`Antuono`].
    Antuono(Antuono<T>),
}

impl<T: Real> DensityDiffusion<T> for AnyDiffusion<T> {
    const ACTIVE: bool = true;
    const NEEDS_GRADIENT: bool = true;
    fn delta(&self) -> T {
        match self {
            Self::None => T::zero(),
            Self::Molteni(d) => d.delta(),
            Self::Fourtakas(d) => d.delta(),
            Self::Antuono(d) => d.delta(),
        }
    }
    fn is_active(&self) -> bool {
        !matches!(self, Self::None)
    }
    fn needs_gradient(&self) -> bool {
        matches!(self, Self::Antuono(_))
    }
    #[inline(always)]
    fn psi<const D: usize>(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> T {
        match self {
            Self::None => T::zero(),
            Self::Molteni(d) => d.psi(i, j, pair),
            Self::Fourtakas(d) => d.psi(i, j, pair),
            Self::Antuono(d) => d.psi(i, j, pair),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{EquationOfState, Tait};
    use sph_core::Vector;

    type V2 = Vector<f64, 2>;

    fn particle(rho: f64, grad_rho: V2) -> ParticleData<f64, 2> {
        ParticleData {
            vel: V2::zeros(),
            rho,
            p: 0.0,
            mass: 1.0,
            c: 1.0,
            grad_rho,
            ..ParticleData::new(V2::zeros(), rho, 0.0, 1.0, 1.0)
        }
    }

    fn vertical_pair(z_ij: f64) -> PairData<f64, 2> {
        PairData::new(V2::new(0.0, z_ij), z_ij * z_ij, 1.0, z_ij)
    }

    #[test]
    fn antuono_vanishes_on_linear_fields_and_is_odd() {
        let a = Antuono::new(0.1);
        let grad = V2::new(3.0, -40.0);
        let rho = |x: V2| 1000.0 + grad.dot(&x);
        let (xi, xj) = (V2::new(0.1, 0.4), V2::new(0.12, 0.37));
        let (pi, pj) = (particle(rho(xi), grad), particle(rho(xj), grad));
        let x_ij = xi - xj;
        let pair = PairData::new(x_ij, x_ij.norm_squared(), 1.0, x_ij.y);
        // a linear field is reproduced exactly by the gradient term (round-off of ρ ≈ 1e3)
        assert!(a.psi(&pi, &pj, &pair).abs() < 1e-10);
        // with other gradients ψ is nonzero and odd: ψ_ji = −ψ_ij
        let (qi, qj) = (
            particle(1001.0, V2::new(1.0, 2.0)),
            particle(999.5, V2::zeros()),
        );
        let back = pair.reversed();
        let (fwd, bwd) = (a.psi(&qi, &qj, &pair), a.psi(&qj, &qi, &back));
        assert!(fwd.abs() > 0.1);
        assert_eq!(fwd, -bwd);
        // Molteni diffuses the same linear field: the contrast the gradient term removes
        assert!(Molteni::new(0.1).psi(&pi, &pj, &pair).abs() > 0.5);
    }

    /// Guard: the solver's δ-SPH results must not change with the move of the Fourtakas ψ into
    /// `sph_operators::pair`. Bit for bit, ψ is still (ρ_j − ρ_i) − (ρ0 g / c0²) z_ij, the
    /// formula this scheme used before.
    #[test]
    fn fourtakas_psi_is_bit_identical_to_the_former_formula() {
        let mut s = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..10_000 {
            let (rho0, g, c0) = (900.0 + 200.0 * rnd(), 9.81 * rnd(), 10.0 + 90.0 * rnd());
            let f = Fourtakas::new(0.1, rho0, g, c0);
            let (pi, pj) = (
                particle(rho0 * (0.99 + 0.02 * rnd()), V2::zeros()),
                particle(rho0 * (0.99 + 0.02 * rnd()), V2::zeros()),
            );
            let pair = vertical_pair(0.1 * (rnd() - 0.5));
            let former = (pj.rho - pi.rho) - rho0 * g / (c0 * c0) * pair.z_ij;
            assert_eq!(f.psi(&pi, &pj, &pair).to_bits(), former.to_bits());
            // and in f32
            let f32s = Fourtakas::<f32>::new(0.1, rho0 as f32, g as f32, c0 as f32);
            let (ri, rj, z) = (pi.rho as f32, pj.rho as f32, pair.z_ij as f32);
            let former = (rj - ri) - rho0 as f32 * g as f32 / (c0 as f32 * c0 as f32) * z;
            let got = pair::psi_fourtakas(ri, rj, z, f32s.hydrostatic());
            assert_eq!(got.to_bits(), former.to_bits());
        }
    }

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
            let (pi, pj) = (
                particle(rho(zi), V2::zeros()),
                particle(rho(zj), V2::zeros()),
            );
            let pair = vertical_pair(zi - zj);
            let psi_f = f.psi(&pi, &pj, &pair);
            let psi_m = m.psi(&pi, &pj, &pair);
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
