//! The model choices of a run that are not type parameters: integrator, density evaluation,
//! wall velocity and kernel correction. Each is a serde enum whose variant names are the scene
//! words (`time.integrator = "symplectic"`), defined once and used by the scene, the solver and
//! the GPU path alike.

use serde::{Deserialize, Serialize};
use sph_core::{SphError, SphResult};

/// Time integrators (lecture, "WCSPH scheme"; DualSPHysics' Verlet).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Verlet (Verlet 1967, as in DualSPHysics): v^{n+1} = v^{n−1} + 2Δt a^n, with an Euler step
    /// every `verlet_interval` steps to couple the two leapfrog chains. One force evaluation.
    Verlet,
    /// Kick–drift–kick leapfrog: half kick, drift, forces at the new positions, half kick. One
    /// force evaluation per step (the last one is reused).
    Symplectic,
    /// Midpoint predictor–corrector (Monaghan 1989): forces at t^n, predictor to t^{n+½},
    /// forces there, corrector. Two force evaluations per step.
    PredictorCorrector,
}

impl Integrator {
    /// Parse a scene name.
    pub fn parse(name: &str) -> SphResult<Self> {
        match name {
            "verlet" => Ok(Self::Verlet),
            "symplectic" => Ok(Self::Symplectic),
            "predictor-corrector" => Ok(Self::PredictorCorrector),
            x => Err(SphError::invalid(
                "time.integrator",
                format!("unknown `{x}`"),
            )),
        }
    }
}

/// How fluid density is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DensityMode {
    /// Dρ/Dt by the continuity equation (with the scheme's diffusion term).
    Continuity,
    /// ρ_i = Σ_j m_j W_ij, recomputed before every force evaluation.
    Summation,
}

/// The velocity wall particles carry in the pair terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WallVelocity {
    /// Their own (prescribed) velocity: the DBC default. The no-slip plane then lies inside the
    /// wall layers, which widens a channel by up to a spacing per wall.
    #[serde(rename = "wall")]
    Prescribed,
    /// No-slip extrapolation (Adami, Hu & Adams 2012, eq. 22): ṽ_w = 2 v_w − Σ_f v_f W_wf / Σ_f
    /// W_wf over fluid neighbours f, so that the velocity interpolated at the wall surface is
    /// v_w. It enters every wall pair term (Adami et al. use it in the viscous term only; for
    /// flow parallel to a wall the continuity contributions of the extrapolated part cancel).
    /// With mDBC the fluid velocity at the ghost node, extrapolated to the wall particle, takes
    /// the place of the Shepard average.
    NoSlip,
    /// Free slip: the fluid velocity seen from the wall (the Shepard average, or mDBC's ghost
    /// value) with its normal component relative to the wall reflected at the geometric wall
    /// normal n̂ ([`Particles::normal`](sph_core::Particles::normal)): ṽ_w = ṽ − 2((ṽ − v_w)·n̂) n̂. The tangential velocity
    /// is the fluid's, so the viscous terms exert no wall friction, and the normal one is
    /// mirrored, so the wall stays impermeable. Walls without a normal keep their own velocity.
    FreeSlip,
}

/// Kernel-gradient correction of the first-derivative pair terms (scene key
/// `physics.kernel_correction`; lecture, "SPH - Boundary conditions - kernel corrections"):
/// the correction compensates the neighbours missing from a truncated support (free surface,
/// thin wall layers) by ∇W(x_i − x_j) → ∇W^L = L(x_i) ∇W(x_i − x_j).
///
/// The solver computes L_i for every fluid particle in a pre-pass of each force evaluation
/// (one neighbour pass, only when the option is on) and hands the pair terms the
/// pair-averaged gradient ∇̃_iW_ij = ½(L_i + L_j) ∇_iW_ij ([`PairData::grad`](sph_schemes::PairData::grad)): it stays
/// antisymmetric in i ↔ j, so the symmetric pair loop still conserves momentum exactly. (SPHinXsys
/// uses (B_i + B_j)∇W_ij in its particle relaxation and the related antisymmetric
/// (φ_i B_j + φ_j B_i)∇W_ij in its corrected gradient, B the same correction matrix; see its
/// tutorial "Conservative SPH formulation with zero- and first-order consistency".) Being an
/// average, ½(L_i + L_j)∇W_ij reproduces linear gradients only where L varies slowly; the
/// per-particle L_i itself is exact for them (tested). For a fluid–wall pair both sides use
/// the fluid particle's L_i (wall particles have no correction of their own: their density is
/// set by the boundary model, not by a consistent sum over their support). The sums over the
/// support run over all neighbours of the fluid particle, fluid and wall, with volumes
/// V_j = m_j/ρ_j, so next to DBC wall layers that fill the kernel support L_i ≈ I and the
/// correction acts where neighbours are actually missing.
///
/// Corrected are the pressure gradient and the continuity (velocity-divergence) terms of every
/// scheme; the viscous (Morris, artificial) and δ-SPH density-diffusion terms keep the plain
/// kernel factor F ([`PairData`](sph_schemes::PairData) documents why).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KernelCorrection {
    /// No correction (the default): ∇̃W = ∇W, and the pre-pass is skipped.
    #[default]
    None,
    /// Shepard: L_i = I / γ_i, γ_i = Σ_j W_ij m_j/ρ_j with the self term j = i.
    Shepard,
    /// MLS / renormalisation: L_i = [Σ_j ∇_iW_ij ⊗ (x_j − x_i) m_j/ρ_j]⁻¹ (identity on a full
    /// lattice in the continuum limit), the identity where that moment matrix is singular or
    /// ill-conditioned ([`Renormalization::from_moment`](sph_operators::Renormalization::from_moment): isolated or splashing particles).
    Mls,
}

impl KernelCorrection {
    /// Parse a scene name: `none`, `shepard`, `mls`.
    pub fn parse(name: &str) -> SphResult<Self> {
        match name {
            "none" => Ok(Self::None),
            "shepard" => Ok(Self::Shepard),
            "mls" => Ok(Self::Mls),
            x => Err(SphError::invalid(
                "physics.kernel_correction",
                format!("unknown `{x}`; expected none, shepard or mls"),
            )),
        }
    }
}
