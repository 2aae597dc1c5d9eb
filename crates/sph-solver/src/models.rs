//! Every model name a scene can hold, as a serde enum whose variant names are the scene words
//! (`time.integrator = "symplectic"`), defined once and used by the scene, the solver, the GPU
//! path and the benchmark alike. An unknown word is a deserialisation error that names the key
//! and lists the valid words (`unknown variant `slip`, expected one of `wall`, `no-slip`,
//! `free-slip``); downstream code matches the enums exhaustively.
//!
//! Names whose types live in lower crates derive their serde impls there (feature `serde`):
//! [`KernelName`](sph_kernels::KernelName), [`Transport`](sph_schemes::Transport) and
//! [`Reconstruction`](sph_schemes::Reconstruction). The run-time model types that carry
//! parameters (`AnyRiemann`, `AnyBoundary`, `AnyViscosity`, `AnyDiffusion`) get a name enum
//! here ([`RiemannName`], [`BoundaryName`], [`ViscosityName`], [`DiffusionName`]), mapped to the
//! model in one `match` in the scene driver.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sph_core::{SphError, SphResult};

/// The scene word of a model name (`symplectic` for [`Integrator::Symplectic`]): its serde
/// name, so that output (`summary.json`) writes exactly what a scene file reads.
pub fn word<T: Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        other => format!("{other:?}"),
    }
}

/// Parse a scene word outside a scene file (command-line options, the benchmark grid): the
/// error names `key` and lists the valid words, as a scene file's does.
pub fn from_word<T: DeserializeOwned>(key: &str, word: &str) -> SphResult<T> {
    use serde::de::value::{Error, StrDeserializer};
    T::deserialize(StrDeserializer::<Error>::new(word))
        .map_err(|e| SphError::invalid(key, e.to_string()))
}

/// `Display` as the scene word.
macro_rules! display_as_word {
    ($($t:ty),*) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&word(self))
            }
        }
    )*};
}

display_as_word!(
    SchemeName,
    BoundaryName,
    Device,
    Precision,
    EosName,
    ViscosityName,
    DiffusionName,
    RiemannName,
    InitialField,
    Integrator,
    DensityMode,
    WallVelocity,
    KernelCorrection,
    TransportVelocity,
    MorrisNormalisation,
    PressureOffset
);

/// The fluid scheme (scene key `scheme`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SchemeName {
    /// Weakly compressible SPH (`sph_schemes::Wcsph` without density diffusion).
    Wcsph,
    /// δ-SPH: WCSPH with density diffusion (`physics.diffusion`).
    DeltaSph,
    /// Riemann SPH (`sph_schemes::RiemannSph`).
    Rsph,
    /// Riemann ALE SPH (`sph_schemes::RaleSph`).
    RaleSph,
}

impl SchemeName {
    /// Every scheme, in a fixed order.
    pub const ALL: [SchemeName; 4] = [Self::Wcsph, Self::DeltaSph, Self::Rsph, Self::RaleSph];

    /// R-SPH and R-ALE-SPH: dissipation from a Riemann solver, walls as mirrored ghost states.
    pub fn is_riemann(self) -> bool {
        match self {
            Self::Wcsph | Self::DeltaSph => false,
            Self::Rsph | Self::RaleSph => true,
        }
    }
}

/// The wall boundary model (scene key `boundary`), mapped to `sph_boundary::AnyBoundary`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryName {
    /// Dynamic boundary conditions (`sph_boundary::Dbc`).
    Dbc,
    /// Modified DBC (`sph_boundary::Mdbc`, English et al. 2021): wall states from ghost nodes.
    Mdbc,
}

/// Where the run computes (scene key `device`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Device {
    /// The CPU solver (the default).
    #[default]
    Cpu,
    /// The wgpu path of `sph-gpu` (a build with the `gpu` feature).
    Gpu,
}

/// The float type a run computes in (scene key `precision`): every per-particle field, the
/// pair terms and the time step. The CPU solver runs f64 unless a scene asks for f32; the GPU
/// path runs f32 unless a scene (or `SPH_GPU_PRECISION`) asks for f64. Output is f64 either
/// way: an f32 run hands its particles to the observables and frames widened, exactly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Precision {
    /// Single precision: half the memory traffic of f64, 24-bit mantissa (ε = 6.0e-8), so a
    /// position |x| carries an absolute rounding of about ε |x| per step.
    #[serde(rename = "f32")]
    F32,
    /// Double precision (ε = 1.1e-16).
    #[serde(rename = "f64")]
    F64,
}

impl Precision {
    /// `f32` or `f64`.
    pub fn as_str(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }

    /// Parse `f32` / `f64` outside a scene file; `key` names the setting in the error.
    pub fn parse(s: &str, key: &str) -> SphResult<Self> {
        from_word(key, s)
    }

    /// Bytes per real.
    pub fn bytes(self) -> u64 {
        match self {
            Precision::F32 => 4,
            Precision::F64 => 8,
        }
    }

    /// Machine epsilon, the spacing of the floats just above 1.
    pub fn epsilon(self) -> f64 {
        match self {
            Precision::F32 => f32::EPSILON as f64,
            Precision::F64 => f64::EPSILON,
        }
    }
}

/// The equation of state (scene key `physics.eos`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EosName {
    /// Tait: p = B[(ρ/ρ0)^γ − 1] + p0 with γ = `physics.gamma` (the default).
    #[default]
    Tait,
    /// Linear: Tait with γ = 1.
    Linear,
}

/// The viscosity model (scene key `physics.viscosity`), mapped to `sph_schemes::AnyViscosity`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViscosityName {
    /// Monaghan's artificial viscosity with `physics.alpha`, `physics.beta` (the default).
    #[default]
    Artificial,
    /// Morris' laminar viscosity with `physics.nu`.
    Laminar,
    /// None.
    None,
}

/// The normalisation of Morris' laminar viscous term (scene key `physics.morris_normalisation`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MorrisNormalisation {
    /// The operator of Morris, Fox & Zhu (1997) as it stands (the default). At a fixed h/dp its
    /// lattice moment m is not 1 and does not tend to 1 as dp → 0 (0.963 for Wendland C2 at
    /// h = 1.3 dp, ε = 0.01): the viscosity comes out m times too small at every resolution.
    #[default]
    None,
    /// Divided by its lattice moment m ([`sph_operators::pair::morris_lattice_moment`] of the
    /// scene's kernel, dimension, h/dp and ε): exact for quadratic velocity fields on the
    /// lattice, so only the O(h²) smoothing error remains. The term applies ν/m
    /// ([`Scene::morris_nu`](crate::Scene::morris_nu)); no cost per pair. Exact where the
    /// particles stay on the lattice (Eulerian R-ALE-SPH, channels), approximate where they do
    /// not.
    Lattice,
}

/// The density diffusion of δ-SPH (scene key `physics.diffusion`), mapped to
/// `sph_schemes::AnyDiffusion`.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum DiffusionName {
    /// None (the default; every scheme but `delta-sph`).
    #[default]
    None,
    /// Molteni & Colagrossi (2009).
    Molteni,
    /// Fourtakas et al. (2019): the hydrostatic part removed.
    Fourtakas,
    /// Antuono et al. (2010): renormalised density gradients.
    Antuono,
}

/// The Riemann solver of `rsph` and `rale-sph` (scene key `physics.riemann`), mapped to
/// `sph_schemes::AnyRiemann`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RiemannName {
    /// Zhang, Hu & Adams (2017) low-dissipation limiter (the default).
    #[default]
    LowDissipation,
    /// The linearised (acoustic) solver.
    Linearised,
    /// HLLC.
    Hllc,
    /// The centred average, no dissipation (for tests).
    Centred,
}

/// The analytic initial field of `[initial]` (key `initial.field`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialField {
    /// The 2D Taylor–Green vortex.
    TaylorGreen,
}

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
    /// ill-conditioned ([`Renormalization::from_moment`](sph_operators::Renormalization::from_moment): isolated or splashing particles)
    /// and where the support is truncated (γ_i < [`TRUNCATED_SUPPORT`](sph_operators::TRUNCATED_SUPPORT):
    /// the free surface), where M_i⁻¹ amplifies the gradient in the direction of the missing
    /// neighbours.
    Mls,
}

/// Which pressure a particle's pressure gradient sees (scene key `physics.pressure_offset`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PressureOffset {
    /// The pressures themselves (the default).
    #[default]
    None,
    /// p − p̄_i, p̄_i the mean pressure over particle i's support: the correction of Basa,
    /// Quinlan & Lastiwka (2009, Int. J. Numer. Meth. Fluids 60:1127) that PySPH's EDAC scheme
    /// applies to internal flows. A constant pressure then exerts no force on disordered
    /// particles; momentum is conserved only where Σ_j (V_i² + V_j²) ∇W_ij vanishes (on a
    /// lattice; [`SupportSums::pressure_offset_acceleration`](sph_operators::SupportSums::pressure_offset_acceleration)).
    /// For flows without a free surface: at a truncated support it does nothing.
    LocalMean,
}

/// How the Lagrangian schemes (`wcsph`, `delta-sph`, `rsph`) move their particles, and how
/// `rale-sph` obtains the δv of its shifted transport (scene key `physics.transport_velocity`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TransportVelocity {
    /// Particles move with the fluid velocity (the default; `physics.shifting` may shift them
    /// after each step).
    #[default]
    None,
    /// The transport-velocity formulation of Adami, Hu & Adams (2013, J. Comput. Phys.
    /// 241:292): particles move with ṽ = v + ½Δt ã, ã = −(p_b/m_i) Σ_j (V_i² + V_j²) ∇_iW_ij
    /// the acceleration of the background pressure p_b = `physics.background_pressure`
    /// (default ρ0 c0², theirs), and the momentum equation of the Lagrangian schemes gains the
    /// stress A = ρ v ⊗ (ṽ − v) (`sph_schemes::tvf`). With `rale-sph` it is the shifted
    /// transport's δv (the ALE fluxes account for the relative motion, no stress term).
    /// Replaces particle shifting (`physics.shifting` must be 0).
    Adami,
}
