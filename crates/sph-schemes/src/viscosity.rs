//! Viscous terms: artificial viscosity and Morris laminar viscosity.

use crate::wcsph::{PairData, ParticleData};
use sph_core::{Real, Vector};
use sph_operators::pair;

/// A viscous contribution to the acceleration of particle i from neighbour j.
///
/// Every term here has the pairwise form a_i = m_j G_ij, a_j = −m_i G_ij with G_ij returned by
/// [`pair_term`](Self::pair_term), so momentum is conserved pair by pair and a symmetric pair
/// loop evaluates G once for both particles.
pub trait Viscosity<T: Real, const D: usize>: Copy + Send + Sync + std::fmt::Debug {
    /// G_ij (acceleration of i per unit mass of j), and the |μ_ij| entering the viscous
    /// time-step bound.
    fn pair_term(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
        h: T,
    ) -> (Vector<T, D>, T);
    /// Acceleration of i due to j, m_j G_ij, and |μ_ij|.
    #[inline(always)]
    fn accel(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
        h: T,
    ) -> (Vector<T, D>, T) {
        let (g, mu) = self.pair_term(i, j, pair, h);
        (g * j.mass, mu)
    }
    /// Time-step bound from the viscosity alone (e.g. 0.125 h²/ν), or infinity.
    fn dt_limit(&self, h: T) -> T;
}

/// No viscous term.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoViscosity;

impl<T: Real, const D: usize> Viscosity<T, D> for NoViscosity {
    #[inline(always)]
    fn pair_term(
        &self,
        _: &ParticleData<T, D>,
        _: &ParticleData<T, D>,
        _: &PairData<T, D>,
        _: T,
    ) -> (Vector<T, D>, T) {
        (Vector::zeros(), T::zero())
    }
    fn dt_limit(&self, _h: T) -> T {
        T::lit(f64::INFINITY)
    }
}

/// Monaghan's artificial viscosity (lecture, "WCSPH scheme"):
/// Π_ij = (−α c̄_ij μ_ij + β μ_ij²)/ρ̄_ij for v_ij·x_ij < 0, else 0, with
/// μ_ij = h v_ij·x_ij / (|x_ij|² + ε h²); acceleration −m_j Π_ij ∇_iW_ij.
/// With β = 0 it models ν = α h c0 / (d (d + 2)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArtificialViscosity<T: Real> {
    /// α.
    pub alpha: T,
    /// β.
    pub beta: T,
    /// ε (regularisation, usually 0.01).
    pub epsilon: T,
}

impl<T: Real> ArtificialViscosity<T> {
    /// Artificial viscosity with α, β, ε.
    pub fn new(alpha: T, beta: T, epsilon: T) -> Self {
        Self {
            alpha,
            beta,
            epsilon,
        }
    }
}

impl<T: Real, const D: usize> Viscosity<T, D> for ArtificialViscosity<T> {
    #[inline(always)]
    fn pair_term(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
        h: T,
    ) -> (Vector<T, D>, T) {
        let v_ij = i.vel - j.vel;
        let vx = v_ij.dot(&pair.x_ij);
        let mu = h * vx / (pair.r2 + self.epsilon * h * h);
        if vx >= T::zero() {
            return (Vector::zeros(), mu.abs());
        }
        let half = T::lit(0.5);
        let c_bar = half * (i.c + j.c);
        let rho_bar = half * (i.rho + j.rho);
        let pi_ij = (-self.alpha * c_bar * mu + self.beta * mu * mu) / rho_bar;
        // −Π ∇W with ∇_iW = −x_ij F
        (pair.x_ij * (pi_ij * pair.f), mu.abs())
    }
    fn dt_limit(&self, _h: T) -> T {
        T::lit(f64::INFINITY)
    }
}

/// Laminar viscosity of Morris, Fox & Zhu (1997):
/// Σ_j m_j (μ_i + μ_j)/(ρ_iρ_j) · (x_ij·∇_iW_ij)/(|x_ij|² + ε h²) · v_ij, μ = ρν, with the
/// regularised weight of [`sph_operators::pair::morris_weight`] (ε > 0; with ε = 0 the weight
/// is F itself, finite at r = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaminarViscosity<T: Real> {
    /// Kinematic viscosity ν (m²/s).
    pub nu: T,
    /// ε (regularisation, usually 0.01).
    pub epsilon: T,
}

impl<T: Real> LaminarViscosity<T> {
    /// Morris viscosity with kinematic viscosity ν.
    pub fn new(nu: T, epsilon: T) -> Self {
        Self { nu, epsilon }
    }
}

impl<T: Real, const D: usize> Viscosity<T, D> for LaminarViscosity<T> {
    #[inline(always)]
    fn pair_term(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
        h: T,
    ) -> (Vector<T, D>, T) {
        let v_ij = i.vel - j.vel;
        // (μ_i + μ_j)/(ρ_iρ_j) = ν (1/ρ_j + 1/ρ_i); x·∇_iW/(r² + εh²) = −F r²/(r² + εh²), the
        // negative Morris weight
        let coef = self.nu * (i.rho + j.rho) / (i.rho * j.rho);
        let x_grad = -pair::morris_weight(pair.r2, pair.f, self.epsilon * h * h);
        (v_ij * (coef * x_grad), T::zero())
    }
    fn dt_limit(&self, h: T) -> T {
        T::lit(0.125) * h * h / self.nu
    }
}

/// A viscosity chosen at run time (scene key `physics.viscosity`): the scene driver compiles
/// each scheme once for all viscosities; the match is one predictable branch per pair, and
/// `None` contributes nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyViscosity<T: Real> {
    /// [`NoViscosity`].
    None,
    /// [`ArtificialViscosity`].
    Artificial(ArtificialViscosity<T>),
    /// [`LaminarViscosity`].
    Laminar(LaminarViscosity<T>),
}

impl<T: Real, const D: usize> Viscosity<T, D> for AnyViscosity<T> {
    #[inline(always)]
    fn pair_term(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
        h: T,
    ) -> (Vector<T, D>, T) {
        match self {
            Self::None => (Vector::zeros(), T::zero()),
            Self::Artificial(v) => v.pair_term(i, j, pair, h),
            Self::Laminar(v) => v.pair_term(i, j, pair, h),
        }
    }
    fn dt_limit(&self, h: T) -> T {
        match self {
            Self::None => T::lit(f64::INFINITY),
            Self::Artificial(v) => Viscosity::<T, D>::dt_limit(v, h),
            Self::Laminar(v) => Viscosity::<T, D>::dt_limit(v, h),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PressureGradient, Q1, Q2};

    /// Guard: the solver's results must not change with the pair terms taken from
    /// `sph_operators::pair`. The Morris viscosity (with the ε = 0.01 every scene uses) and the
    /// q = 1, 2 pressure coefficients are bit for bit the formulas the schemes used before.
    #[test]
    fn morris_and_q_form_terms_are_bit_identical_to_the_former_formulas() {
        let mut s = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..10_000 {
            let (h, nu) = (0.01 + 0.1 * rnd(), 1e-6 + 1e-2 * rnd());
            let visc = LaminarViscosity::new(nu, 0.01);
            let rho = |r: f64| 1000.0 * (0.98 + 0.04 * r);
            let v = |a: f64, b: f64| Vector::<f64, 2>::new(a - 0.5, b - 0.5);
            let i = ParticleData::new(v(rnd(), rnd()), rho(rnd()), 1e3 * rnd(), 1.0, 20.0);
            let j = ParticleData::new(v(rnd(), rnd()), rho(rnd()), 1e3 * rnd(), 1.0, 20.0);
            let x_ij = v(rnd(), rnd()) * (2.0 * h);
            let f = 1e3 * rnd();
            let pair = PairData::new(x_ij, x_ij.norm_squared(), f, x_ij.y);
            let (got, _) = Viscosity::<f64, 2>::pair_term(&visc, &i, &j, &pair, h);
            let coef = nu * (i.rho + j.rho) / (i.rho * j.rho);
            let x_grad = -pair.f * pair.r2 / (pair.r2 + 0.01 * h * h);
            let former = (i.vel - j.vel) * (coef * x_grad);
            assert_eq!(got, former);
            let (pi, pj) = (i.p, j.p);
            assert_eq!(
                Q1.coefficient(pi, i.rho, pj, j.rho).to_bits(),
                ((pi + pj) / (i.rho * j.rho)).to_bits()
            );
            assert_eq!(
                Q2.coefficient(pi, i.rho, pj, j.rho).to_bits(),
                (pi / (i.rho * i.rho) + pj / (j.rho * j.rho)).to_bits()
            );
        }
    }
}
