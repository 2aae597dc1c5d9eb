//! Left/right states of a pair Riemann problem: first order (the particle values) or MUSCL
//! reconstruction to the pair midpoint with a slope limiter.
//!
//! The states are reconstructed at the midpoint x̄_ij = (x_i + x_j)/2 along the axis from i to
//! j (the left state belongs to i, the right state to j; see [`crate::riemann`]). With the pair
//! difference Δ = q_j − q_i and the gradient increments Δ_i = ∇q_i·(x_j − x_i),
//! Δ_j = ∇q_j·(x_j − x_i) (the caller's per-particle gradients, e.g. from a renormalised SPH
//! gradient), MUSCL gives (van Leer 1979; Vila 1999, Math. Models Methods Appl. Sci. 9:161):
//!
//! q_L = q_i + ½ φ(Δ_i, Δ),  q_R = q_j − ½ φ(Δ_j, Δ),
//!
//! where φ is a two-slope limiter ([`SlopeLimiter`]). φ ≡ 0 ([`FirstOrder`]) gives the
//! particle values, the first-order scheme and the default of [`crate::RiemannSph`]. All
//! limiters here are odd, φ(−a, −b) = −φ(a, b), so exchanging i and j exchanges q_L and q_R
//! (the reconstruction keeps the pair symmetry R-SPH needs for momentum conservation), and they
//! satisfy |½φ(a, Δ)| ≤ |Δ| with the sign of Δ, so q_L and q_R lie between q_i and q_j.

use sph_core::{Matrix, Real, Vector};

/// A two-slope limiter φ(a, b) for MUSCL reconstruction (a: the gradient slope, b: the pair
/// difference).
pub trait SlopeLimiter: Copy + Send + Sync + std::fmt::Debug + Default {
    /// Name of the limiter.
    const NAME: &'static str;
    /// φ(a, b).
    fn limit<T: Real>(a: T, b: T) -> T;
}

/// No reconstruction: φ ≡ 0, left/right states are the particle values (first order).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FirstOrder;

/// minmod(a, b) = sign(a) min(|a|, |b|) if ab > 0, else 0 (the most dissipative TVD limiter).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Minmod;

/// van Leer's harmonic limiter φ(a, b) = 2ab/(a + b) if ab > 0, else 0 (van Leer 1974).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VanLeer;

impl SlopeLimiter for FirstOrder {
    const NAME: &'static str = "first-order";
    #[inline(always)]
    fn limit<T: Real>(_a: T, _b: T) -> T {
        T::zero()
    }
}

impl SlopeLimiter for Minmod {
    const NAME: &'static str = "minmod";
    #[inline(always)]
    fn limit<T: Real>(a: T, b: T) -> T {
        if a * b <= T::zero() {
            T::zero()
        } else if a > T::zero() {
            a.min(b)
        } else {
            a.max(b)
        }
    }
}

impl SlopeLimiter for VanLeer {
    const NAME: &'static str = "van-leer";
    #[inline(always)]
    fn limit<T: Real>(a: T, b: T) -> T {
        let ab = a * b;
        if ab <= T::zero() {
            T::zero()
        } else {
            T::lit(2.0) * ab / (a + b)
        }
    }
}

/// (q_L, q_R) from the particle values and the gradient increments Δ_i = ∇q_i·(x_j − x_i),
/// Δ_j = ∇q_j·(x_j − x_i): q_L = q_i + ½ φ(Δ_i, q_j − q_i), q_R = q_j − ½ φ(Δ_j, q_j − q_i).
#[inline(always)]
pub fn reconstruct_pair<T: Real, L: SlopeLimiter>(q_i: T, q_j: T, dq_i: T, dq_j: T) -> (T, T) {
    let half = T::lit(0.5);
    let delta = q_j - q_i;
    (
        q_i + half * L::limit(dq_i, delta),
        q_j - half * L::limit(dq_j, delta),
    )
}

/// MUSCL states of a scalar q (density, pressure, …) with per-particle gradients ∇q_i, ∇q_j
/// and x_ij = x_i − x_j: [`reconstruct_pair`] with Δ_i = −∇q_i·x_ij, Δ_j = −∇q_j·x_ij.
#[inline(always)]
pub fn muscl_scalar<T: Real, const D: usize, L: SlopeLimiter>(
    q_i: T,
    q_j: T,
    grad_i: &Vector<T, D>,
    grad_j: &Vector<T, D>,
    x_ij: &Vector<T, D>,
) -> (T, T) {
    reconstruct_pair::<T, L>(q_i, q_j, -grad_i.dot(x_ij), -grad_j.dot(x_ij))
}

/// MUSCL states of the normal velocity u = v·n along the pair axis n (from i to j), with
/// per-particle velocity gradients (∇v)_ab = ∂v_a/∂x_b: q = v·n and Δ_k = n·((∇v)_k (x_j − x_i)).
#[inline(always)]
pub fn muscl_normal_velocity<T: Real, const D: usize, L: SlopeLimiter>(
    v_i: &Vector<T, D>,
    v_j: &Vector<T, D>,
    grad_v_i: &Matrix<T, D>,
    grad_v_j: &Matrix<T, D>,
    x_ij: &Vector<T, D>,
    n: &Vector<T, D>,
) -> (T, T) {
    let x_ji = -x_ij;
    reconstruct_pair::<T, L>(
        v_i.dot(n),
        v_j.dot(n),
        n.dot(&(grad_v_i * x_ji)),
        n.dot(&(grad_v_j * x_ji)),
    )
}

/// A slope limiter chosen at run time (scene key `physics.reconstruction`): one type for every
/// choice, so a solver is compiled once rather than once per limiter. The match costs one
/// predictable branch per pair. With the `serde` feature it (de)serialises as the scene word,
/// [`Reconstruction::name`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum Reconstruction {
    /// Particle values ([`FirstOrder`]).
    #[default]
    FirstOrder,
    /// MUSCL with [`Minmod`].
    Minmod,
    /// MUSCL with [`VanLeer`].
    VanLeer,
}

impl Reconstruction {
    /// Every limiter, in a fixed order.
    pub const ALL: [Reconstruction; 3] = [Self::FirstOrder, Self::Minmod, Self::VanLeer];

    /// The scene name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::FirstOrder => FirstOrder::NAME,
            Self::Minmod => Minmod::NAME,
            Self::VanLeer => VanLeer::NAME,
        }
    }

    /// [`muscl_scalar`] with this limiter.
    #[inline(always)]
    pub fn scalar<T: Real, const D: usize>(
        &self,
        q_i: T,
        q_j: T,
        grad_i: &Vector<T, D>,
        grad_j: &Vector<T, D>,
        x_ij: &Vector<T, D>,
    ) -> (T, T) {
        match self {
            Self::FirstOrder => (q_i, q_j),
            Self::Minmod => muscl_scalar::<T, D, Minmod>(q_i, q_j, grad_i, grad_j, x_ij),
            Self::VanLeer => muscl_scalar::<T, D, VanLeer>(q_i, q_j, grad_i, grad_j, x_ij),
        }
    }

    /// [`muscl_normal_velocity`] with this limiter.
    #[inline(always)]
    pub fn normal_velocity<T: Real, const D: usize>(
        &self,
        v_i: &Vector<T, D>,
        v_j: &Vector<T, D>,
        grad_v_i: &Matrix<T, D>,
        grad_v_j: &Matrix<T, D>,
        x_ij: &Vector<T, D>,
        n: &Vector<T, D>,
    ) -> (T, T) {
        match self {
            Self::FirstOrder => (v_i.dot(n), v_j.dot(n)),
            Self::Minmod => {
                muscl_normal_velocity::<T, D, Minmod>(v_i, v_j, grad_v_i, grad_v_j, x_ij, n)
            }
            Self::VanLeer => {
                muscl_normal_velocity::<T, D, VanLeer>(v_i, v_j, grad_v_i, grad_v_j, x_ij, n)
            }
        }
    }
}
