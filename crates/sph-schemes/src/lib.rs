//! SPH fluid schemes written as per-pair physics, assembled from small model types.
//!
//! A scheme answers one question: what does neighbour j contribute to the density rate and the
//! acceleration of particle i? The solver owns the loop; the scheme owns the formula. Models are
//! type parameters, and an absent model is a zero-sized `No…` type whose contribution is a
//! compile-time zero, so a scene without viscosity or diffusion pays nothing for them (no
//! per-pair branch, no trait-object call).
//!
//! Lecture sections "WCSPH" and "diffusive terms, δ-SPH":
//!
//! - continuity Dρ_i/Dt = Σ_j m_j v_ij·∇_iW_ij + δ h c0 𝒟_i,
//!   𝒟_i = 2 Σ_j ψ_ij (x_ij·∇_jW_ij)/|x_ij|² V_j = 2 Σ_j ψ_ij F_ij V_j;
//! - momentum Dv_i/Dt = −Σ_j m_j (P_ij + Π_ij) ∇_iW_ij + viscous terms + f_i, with
//!   P_ij = p_i/ρ_i² + p_j/ρ_j² (q = 2) or (p_i + p_j)/(ρ_iρ_j) (q = 1);
//! - Tait equation of state p = b[(ρ/ρ0)^γ − 1] + p0.
//!
//! Lecture section "R-SPH variant" ([`RiemannSph`], scheme name `rsph`): pair Riemann problems
//! on the axis n_ij = −x_ij/|x_ij| (from i to j, left state i, right state j; see [`riemann`])
//! give an interface velocity v* and pressure p*, and
//!
//! - continuity Dρ_i/Dt = 2ρ_i Σ_j (v_i − v*)·∇_iW_ij m_j/ρ_j;
//! - momentum Dv_i/Dt = −2 Σ_j p*/(ρ_iρ_j) ∇_iW_ij m_j + f_i, without artificial viscosity.
//!
//! Solvers: [`LinearisedRiemann`] (acoustic), [`LowDissipationRiemann`] (Zhang, Hu & Adams
//! 2017) and [`Hllc`]; [`hllc_ale_flux`] is the moving-interface flux G_E of R-ALE-SPH. States
//! are first order by default; [`reconstruct`] has MUSCL reconstruction with slope limiters for
//! a solver that provides gradients.
//!
//! ```
//! use sph_schemes::{ArtificialViscosity, EquationOfState, FluidScheme, Molteni, PairData};
//! use sph_schemes::{ParticleData, Q2, Tait, Wcsph};
//! use sph_core::Vector;
//!
//! let eos = Tait::new(1000.0_f64, 20.0, 7, 0.0);
//! let scheme = Wcsph::<f64, 2, _, Q2, _, _>::new(
//!     eos,
//!     ArtificialViscosity::new(0.02, 0.0, 0.01),
//!     Molteni::new(0.1),
//!     0.01,
//! );
//! let a = ParticleData::new(Vector::<f64, 2>::zeros(), 1001.0, eos.pressure(1001.0), 0.1, 20.0);
//! let b = ParticleData { rho: 1000.0, p: 0.0, ..a };
//! let pair = PairData::new(Vector::<f64, 2>::new(0.01, 0.0), 1e-4, 1.0e5, 0.0);
//! let r = scheme.fluid_pair(&a, &b, &pair);
//! // the compressed particle is pushed away from its neighbour (+x) ...
//! assert!(r.acc.x > 0.0);
//! // ... and density diffusion lowers its density toward the neighbour's
//! assert!(r.drho < 0.0);
//! ```

mod diffusion;
mod eos;
mod rale;
pub mod reconstruct;
pub mod riemann;
mod rsph;
pub mod tvf;
mod viscosity;
mod wcsph;

pub use diffusion::{Antuono, AnyDiffusion, DensityDiffusion, Fourtakas, Molteni, NoDiffusion};
pub use eos::{EquationOfState, LinearEos, Tait};
pub use rale::{RaleSph, Transport};
pub use reconstruct::{
    muscl_normal_velocity, muscl_scalar, reconstruct_pair, FirstOrder, Minmod, Reconstruction,
    SlopeLimiter, VanLeer,
};
pub use riemann::{
    davis_wave_speeds, euler_flux, hllc_ale_flux, AnyRiemann, CentredRiemann, EulerState,
    EulerVector, Hllc, InterfaceState, LinearisedRiemann, LowDissipationRiemann, RiemannSolver,
    RiemannState,
};
pub use rsph::{
    first_order_states, interface_velocity, mirrored_normal_velocity, pair_axis, RiemannSph,
};
/// Which per-particle gradients a scheme's pair terms read (see
/// [`FluidScheme::gradients`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Gradients {
    /// ⟨∇ρ⟩^L ([`ParticleData::grad_rho`]).
    pub density: bool,
    /// ⟨∇v⟩^L ([`ParticleData::grad_vel`]).
    pub velocity: bool,
}

pub use viscosity::{AnyViscosity, ArtificialViscosity, LaminarViscosity, NoViscosity, Viscosity};
pub use wcsph::{
    FluidScheme, PairData, PairRates, ParticleData, PressureForm, PressureGradient, Wcsph, Q1, Q2,
};
