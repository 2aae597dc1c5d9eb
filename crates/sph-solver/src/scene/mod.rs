//! Scene files: TOML descriptions of geometry and models, with strict validation. This module
//! holds the types of a scene and what is derived from them (gravity, c0, h, bounds); reading
//! and `--set` overrides are in `parse`, the checks in `validate`, shapes and initial fields in
//! `shapes`, the particle count and memory estimate in `estimate`.
//!
//! Every scene has the top-level keys `dp`, `t_end`, `scheme`, `kernel` and `boundary`; tables
//! hold the rest and have documented defaults. Unknown keys are errors (serde
//! `deny_unknown_fields`), so a typo never silently falls back to a default.

use crate::models::{
    BoundaryName, DensityMode, Device, DiffusionName, EosName, InitialField, Integrator,
    KernelCorrection, MorrisNormalisation, Precision, PressureOffset, RiemannName, SchemeName,
    TransportVelocity, ViscosityName, WallVelocity,
};
use serde::{Deserialize, Serialize};
use sph_core::SphError;
use sph_kernels::{Kernel as _, KernelName};
use sph_operators::pair::morris_lattice_moment;
use sph_operators::SurfaceShifting;
use sph_schemes::{Reconstruction, Transport};

/// Built-in scenes: name and TOML text (the same files as in `scenes/`).
pub const BUILTIN_SCENES: &[(&str, &str)] = &[
    (
        "dam_break_2d",
        include_str!("../../../../scenes/dam_break_2d.toml"),
    ),
    (
        "dam_break_cylinder_2d",
        include_str!("../../../../scenes/dam_break_cylinder_2d.toml"),
    ),
    (
        "dam_break_building_3d",
        include_str!("../../../../scenes/dam_break_building_3d.toml"),
    ),
    (
        "dam_break_3d",
        include_str!("../../../../scenes/dam_break_3d.toml"),
    ),
    (
        "hydrostatic_2d",
        include_str!("../../../../scenes/hydrostatic_2d.toml"),
    ),
    (
        "taylor_green_2d",
        include_str!("../../../../scenes/taylor_green_2d.toml"),
    ),
    (
        "poiseuille_2d",
        include_str!("../../../../scenes/poiseuille_2d.toml"),
    ),
    (
        "couette_2d",
        include_str!("../../../../scenes/couette_2d.toml"),
    ),
    (
        "lid_driven_cavity_2d",
        include_str!("../../../../scenes/lid_driven_cavity_2d.toml"),
    ),
    (
        "dam_break_lobovsky_2d",
        include_str!("../../../../scenes/dam_break_lobovsky_2d.toml"),
    ),
    (
        "spheric_test2_3d",
        include_str!("../../../../scenes/spheric_test2_3d.toml"),
    ),
    (
        "channel_inlet_outlet_2d",
        include_str!("../../../../scenes/channel_inlet_outlet_2d.toml"),
    ),
];

/// A whole scene.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Scene name (output directory `out/<name>` by default).
    pub name: String,
    /// 2 or 3.
    pub dimension: usize,
    /// Initial particle spacing (m).
    pub dp: f64,
    /// Simulated end time (s).
    pub t_end: f64,
    /// `wcsph` | `delta-sph` | `rsph` | `rale-sph`.
    pub scheme: SchemeName,
    /// Kernel name: `wendland-c2` | `wendland-c4` | `gaussian` | `quintic-spline` |
    /// `cubic-spline`.
    pub kernel: KernelName,
    /// `dbc` (dynamic boundary conditions) or `mdbc` (modified DBC: wall density and velocity
    /// from the fluid at ghost nodes mirrored across the wall surface, English et al. 2021).
    pub boundary: BoundaryName,
    /// `cpu` (default) or `gpu`.
    #[serde(default)]
    pub device: Device,
    /// `f64` or `f32` ([`Precision`]): the float type the solver computes in. Unset: f64 on
    /// the CPU, f32 on the GPU (or `SPH_GPU_PRECISION`).
    #[serde(default)]
    pub precision: Option<Precision>,
    /// Physical and model parameters.
    #[serde(default)]
    pub physics: Physics,
    /// Time integration.
    #[serde(default)]
    pub time: TimeParams,
    /// Output control.
    #[serde(default)]
    pub output: OutputParams,
    /// Fluid regions, each filled on a lattice of spacing dp: boxes (`min`, `max`) or shapes
    /// (`shape = "circle" | "sphere" | "cylinder" | "polygon" | "mesh"`, [`FluidSpec`]), with
    /// initial velocity, pressure or density as numbers or formulas.
    #[serde(default)]
    pub fluid: Vec<FluidSpec>,
    /// Obstacles and containers (`[[obstacle]]`, [`ObstacleSpec`]): a shape removed from the
    /// fluid and sampled as a wall shell of `layers` layers inside (`side = "inside"`, a solid
    /// body) or outside (`side = "outside"`, a container) its surface.
    #[serde(default)]
    pub obstacle: Vec<ObstacleSpec>,
    /// Named constants for the formulas of the initial fields (`[constants]`, `U = 0.5`).
    #[serde(default)]
    pub constants: std::collections::BTreeMap<String, f64>,
    /// The directory relative mesh files are read from: the scene file's (set by
    /// [`Scene::load`]; the current directory otherwise).
    #[serde(skip)]
    pub base_dir: Option<std::path::PathBuf>,
    /// The schemes the scene file gives settings of their own (`[per_scheme.<scheme>]`,
    /// applied by [`Scene::parse`] when `scheme` is one of them), one entry per table.
    #[serde(skip)]
    pub per_scheme: Vec<SchemeName>,
    /// The tank (inner faces; open at the top).
    pub tank: Option<TankSpec>,
    /// The computational box and its periodic axes (for scenes without a tank, or to make
    /// axes periodic).
    pub domain: Option<DomainSpec>,
    /// Boxes of wall particles, each filled on a lattice of spacing dp (plates of channels).
    #[serde(default)]
    pub wall: Vec<BoxSpec>,
    /// An analytic initial flow field for the fluid.
    pub initial: Option<InitialSpec>,
    /// Inlet buffer zones (`[[inlet]]`), filled with buffer particles at the start.
    #[serde(default)]
    pub inlet: Vec<OpenSpec>,
    /// Outlet buffer zones (`[[outlet]]`).
    #[serde(default)]
    pub outlet: Vec<OpenSpec>,
    /// Which observables to record.
    #[serde(default)]
    pub observables: Observables,
    /// Pressure probes (`[[probe]]`, [`ProbeSpec`]): named points or lines of points where
    /// pressure, velocity and density are sampled into `probes.csv`.
    #[serde(default)]
    pub probe: Vec<ProbeSpec>,
    /// Free-surface gauges (`[[gauge]]`, [`GaugeSpec`]): vertical lines whose water level is
    /// written to `gauges.csv`.
    #[serde(default)]
    pub gauge: Vec<GaugeSpec>,
    /// Pressure forces on wall bodies (`[[force]]`, [`ForceSpec`]): `forces.csv`.
    #[serde(default)]
    pub force: Vec<ForceSpec>,
    /// The most particles (fluid, wall and buffer) the scene may create; more is an error
    /// before anything is allocated, naming `dp`, the count and the memory they need. Default
    /// [`DEFAULT_MAX_PARTICLES`]; `sph run --max-particles N` sets it.
    #[serde(default = "default_max_particles")]
    pub max_particles: u64,
}

mod estimate;
mod parse;
mod shapes;
mod validate;
pub use crate::probes::{ForceSpec, GaugeSpec, ProbeSpec};
pub use estimate::{
    ParticleEstimate, BYTES_PER_PARTICLE_2D, BYTES_PER_PARTICLE_3D, DEFAULT_MAX_PARTICLES,
};
pub use shapes::{
    compile, Compiled, FluidSpec, Formula, ObstacleSpec, SceneGeometry, ShapeKeys, ShapeName,
    SideName,
};

fn default_max_particles() -> u64 {
    DEFAULT_MAX_PARTICLES
}

/// Physical parameters and model choices.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Physics {
    /// Reference density ρ0 (kg/m³).
    pub rho0: f64,
    /// Gravity vector (m/s²); default (0, −9.81) or (0, 0, −9.81).
    pub gravity: Option<Vec<f64>>,
    /// Gravity ramp time t_damp (s): g(t) = g ½[sin((−½ + t/t_damp)π) + 1] (Adami et al. 2012).
    pub gravity_ramp: Option<f64>,
    /// h / dp.
    pub h_over_dp: f64,
    /// Speed of sound c0 (m/s); if absent, `c0_coefficient · sqrt(g H)` with H the fluid height.
    pub c0: Option<f64>,
    /// Coefficient of sqrt(g H) for c0.
    pub c0_coefficient: f64,
    /// `tait` | `linear`.
    pub eos: EosName,
    /// Tait exponent γ.
    pub gamma: i32,
    /// Background pressure p0 (Pa).
    pub p0: f64,
    /// `artificial` | `laminar` | `none` (R-SPH: `laminar` or `none`).
    pub viscosity: ViscosityName,
    /// Riemann solver of `rsph` and `rale-sph`: `low-dissipation` (Zhang, Hu & Adams 2017) |
    /// `linearised` | `hllc` | `centred` (no dissipation; for tests).
    pub riemann: RiemannName,
    /// The limiter coefficient η of the `low-dissipation` solver, β = min(η max(u_L − u_R, 0),
    /// c̄) (Zhang, Hu & Adams 2017, who use 3): smaller η, less dissipation for compression.
    pub riemann_eta: f64,
    /// Left/right states of `rsph` and `rale-sph`: `first-order` (the particle values) or MUSCL
    /// reconstruction with the `minmod` or `van-leer` limiter (renormalised gradients of ρ and
    /// v, one extra neighbour pass).
    pub reconstruction: Reconstruction,
    /// Transport velocity v0 of `rale-sph`: `lagrangian` (v0 = v), `eulerian` (v0 = 0, no free
    /// surface) or `shifted` (v0 = v + δv with the shifting coefficient physics.shifting).
    /// Default: `shifted` when physics.shifting > 0, else `lagrangian`.
    pub transport: Option<Transport>,
    /// Artificial viscosity α.
    pub alpha: f64,
    /// Artificial viscosity β.
    pub beta: f64,
    /// Kinematic viscosity ν (m²/s) for `laminar`.
    pub nu: f64,
    /// ε of the Morris Laplacian's regularisation F r²/(r² + ε h²) for `laminar` (Morris, Fox &
    /// Zhu 1997 use 0.01, the default). Our F is finite at r = 0, so ε = 0 is safe and gives
    /// the plain weight F: on a square lattice the Laplacian's moment
    /// Σ_j V_j y_ij² F r²/(r² + ε h²) is 0.985 with ε = 0.01 and 0.997 with ε = 0 for Wendland
    /// C2 at h = 1.5 dp, 0.994 and 1.0008 for the quintic spline at h = dp, and the steady
    /// Poiseuille speed is 1/m − 1 too high (tests/channels.rs, docs/accuracy.md).
    pub morris_epsilon: f64,
    /// `none` (the default) | `lattice`: the Morris term divided by its lattice moment
    /// ([`MorrisNormalisation`]; for `laminar`, like `nu` and `morris_epsilon`: the other
    /// viscosities have no Morris term).
    pub morris_normalisation: MorrisNormalisation,
    /// `none` | `molteni` | `fourtakas` | `antuono` (δ-SPH density diffusion).
    pub diffusion: DiffusionName,
    /// Diffusion coefficient δ.
    pub delta: f64,
    /// q of the pressure gradient form: 1 or 2.
    pub pressure_q: u32,
    /// `continuity` | `summation`.
    pub density: DensityMode,
    /// Summation density: Shepard-sum threshold below which a particle counts as free-surface
    /// and takes max(ρ, ρ0) (0 for flows without a free surface).
    pub surface_shepard: f64,
    /// Velocity of wall particles in the pair terms: `wall` (their own, the default), `no-slip`
    /// (Adami et al. 2012 extrapolation, for viscous channel flows; with mDBC from the ghost
    /// node) or `free-slip` (the fluid's velocity with its normal part mirrored at the wall).
    pub wall_velocity: WallVelocity,
    /// Particle shifting coefficient A (0 = off; 2 is usual): δx = −A h U Δt ∇C.
    pub shifting: f64,
    /// Shifting where the support is truncated (the free surface): `none` (the default: not
    /// shifted) | `tangential` (along the surface only, δ⁺-SPH; [`SurfaceShifting`]).
    pub shifting_surface: SurfaceShifting,
    /// `none` (the default) | `adami`: the transport-velocity formulation of Adami, Hu & Adams
    /// 2013 ([`TransportVelocity`]; replaces physics.shifting).
    pub transport_velocity: TransportVelocity,
    /// Background pressure p_b of `physics.transport_velocity = "adami"` (Pa); default ρ0 c0².
    pub background_pressure: Option<f64>,
    /// Kernel-gradient correction of the pressure-gradient and continuity terms (lecture, "SPH -
    /// Boundary conditions - kernel corrections"): `none` (the default), `shepard`
    /// (L_i = I/Σ_j W_ij V_j) or `mls` (renormalisation, L_i = [Σ_j ∇_iW_ij ⊗ (x_j − x_i) V_j]⁻¹);
    /// see `sph_solver::KernelCorrection`.
    pub kernel_correction: KernelCorrection,
    /// `none` (the default) | `local-mean`: the pressure gradient sees p − p̄_i, p̄_i the mean
    /// pressure over the support (Basa, Quinlan & Lastiwka 2009; [`PressureOffset`]), for
    /// flows without a free surface.
    pub pressure_offset: PressureOffset,
    /// Initialise the fluid density from the hydrostatic pressure (default true unless a
    /// gravity ramp is set).
    pub hydrostatic_init: Option<bool>,
}

impl Default for Physics {
    fn default() -> Self {
        Self {
            rho0: 1000.0,
            gravity: None,
            gravity_ramp: None,
            h_over_dp: 1.414,
            c0: None,
            c0_coefficient: 20.0,
            eos: EosName::Tait,
            gamma: 7,
            p0: 0.0,
            viscosity: ViscosityName::Artificial,
            riemann: RiemannName::LowDissipation,
            riemann_eta: 3.0,
            reconstruction: Reconstruction::FirstOrder,
            transport: None,
            alpha: 0.02,
            beta: 0.0,
            nu: 1e-6,
            morris_epsilon: 0.01,
            morris_normalisation: MorrisNormalisation::None,
            diffusion: DiffusionName::None,
            delta: 0.1,
            pressure_q: 2,
            density: DensityMode::Continuity,
            surface_shepard: 0.99,
            wall_velocity: WallVelocity::Prescribed,
            shifting: 0.0,
            shifting_surface: SurfaceShifting::None,
            transport_velocity: TransportVelocity::None,
            background_pressure: None,
            kernel_correction: KernelCorrection::None,
            pressure_offset: PressureOffset::None,
            hydrostatic_init: None,
        }
    }
}

/// Time integration parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TimeParams {
    /// `verlet` | `symplectic` | `predictor-corrector`.
    pub integrator: Integrator,
    /// CFL number.
    pub cfl: f64,
    /// Verlet: every N steps an Euler step decouples the two leapfrog chains.
    pub verlet_interval: u32,
    /// Fixed time step (s) instead of the CFL-based one.
    pub dt_fixed: Option<f64>,
    /// Reorder particles by cell every N steps (cache locality).
    pub resort_interval: u32,
}

impl Default for TimeParams {
    fn default() -> Self {
        Self {
            integrator: Integrator::Verlet,
            cfl: 0.2,
            verlet_interval: 40,
            dt_fixed: None,
            resort_interval: 1,
        }
    }
}

/// Output parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct OutputParams {
    /// Time between VTK frames (s); 0 disables frames.
    pub frame_interval: f64,
    /// Time between observable rows (s).
    pub observe_interval: f64,
    /// Time between rows of `probes.csv`, `gauges.csv` and `forces.csv` (s; default
    /// `observe_interval`).
    pub probe_interval: Option<f64>,
    /// Simulated time between checkpoints (s); 0 (the default) writes none, except when the
    /// run is interrupted (Ctrl-C, SIGTERM). Each checkpoint replaces `checkpoint.bin` in the
    /// output directory atomically; `sph run --restart DIR` continues the run from it, bit
    /// for bit.
    pub checkpoint_interval: f64,
}

impl Default for OutputParams {
    fn default() -> Self {
        Self {
            frame_interval: 0.05,
            observe_interval: 0.01,
            probe_interval: None,
            checkpoint_interval: 0.0,
        }
    }
}

/// An axis-aligned box of fluid.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lower corner.
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
    /// Initial velocity (default zero).
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
}

/// An open-topped tank: inner faces at `min`/`max`, walls of `layers` particle layers.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TankSpec {
    /// Inner lower corner.
    pub min: Vec<f64>,
    /// Inner upper corner (the top face along the last axis is open).
    pub max: Vec<f64>,
    /// Number of wall layers (default 1: enough for DBC, whose wall particles repel by their
    /// own density). `rsph` and `rale-sph` mirror the fluid into the wall particles and need
    /// ⌈κ h/dp⌉ layers across the kernel support (3 for Wendland at h = 1.414 dp); fewer is
    /// an error.
    #[serde(default = "one")]
    pub layers: usize,
}

fn one() -> usize {
    1
}

/// The computational box: particles live in [min, max); along a periodic axis a particle that
/// leaves through one face comes back through the other, and neighbours interact across it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Lower corner.
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
    /// Per axis: periodic or not (default: none).
    #[serde(default)]
    pub periodic: Vec<bool>,
}

/// An inlet or outlet buffer zone (`sph_boundary::OpenBoundary`): the box [min, max] outside the
/// fluid, filled with buffer particles at spacing dp, and the unit normal of its interface into
/// the fluid (a coordinate axis, ±e_k). Its thickness along the normal must cover the kernel
/// support κh, so that fluid next to the interface has a full support.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OpenSpec {
    /// Lower corner of the buffer box.
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
    /// Interface normal into the fluid, e.g. `[1.0, 0.0]` for an inlet on the left.
    pub normal: Vec<f64>,
    /// A vector (fixed velocity; an inlet must have one unless it extrapolates),
    /// `"zero-gradient"` or `"extrapolated"` (from the fluid at the ghost node). Default: the
    /// inlet has none (an error), the outlet `"zero-gradient"`.
    #[serde(default)]
    pub velocity: Option<OpenVelocitySpec>,
    /// A number (fixed gauge pressure, Pa), `"hydrostatic"` (ρ0 |g| below `water_level`),
    /// `"zero-gradient"` or `"extrapolated"`. Default: inlet `"extrapolated"`, outlet `0`.
    #[serde(default)]
    pub pressure: Option<OpenPressureSpec>,
    /// Free-surface water level along the last axis: no buffer particle above it.
    #[serde(default)]
    pub water_level: Option<f64>,
}

/// The velocity of an open boundary zone (`velocity = [1.0, 0.0]` or `velocity =
/// "zero-gradient"`): a fixed vector or a rule. An unknown rule is an error naming the key and
/// listing the rules.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(untagged)]
pub enum OpenVelocitySpec {
    /// A fixed vector (m/s).
    Fixed(Vec<f64>),
    /// A rule.
    Rule(OpenVelocityRule),
}

/// The velocity rules of an open boundary zone (`sph_boundary::OpenVelocity`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OpenVelocityRule {
    /// The fluid's velocity at the mirror node, unchanged across the buffer.
    ZeroGradient,
    /// Extrapolated from the fluid at the mirror node (first-order fit).
    Extrapolated,
}

/// The pressure of an open boundary zone (`pressure = 0.0` or `pressure = "hydrostatic"`): a
/// fixed gauge pressure (Pa) or a rule. An unknown rule is an error naming the key and listing
/// the rules.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(untagged)]
pub enum OpenPressureSpec {
    /// A fixed gauge pressure (Pa).
    Fixed(f64),
    /// A rule.
    Rule(OpenPressureRule),
}

/// The pressure rules of an open boundary zone (`sph_boundary::OpenPressure`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OpenPressureRule {
    /// ρ0 |g| (water_level − z): needs `water_level`.
    Hydrostatic,
    /// The fluid's pressure at the mirror node, unchanged across the buffer.
    ZeroGradient,
    /// Extrapolated from the fluid at the mirror node (first-order fit).
    Extrapolated,
}

/// A rule word of an open zone, deserialised by its enum (the error lists the words).
fn open_rule<'de, R: Deserialize<'de>, E: serde::de::Error>(word: &str) -> Result<R, E> {
    R::deserialize(serde::de::value::StrDeserializer::<E>::new(word)).map_err(|e: E| E::custom(e))
}

impl<'de> Deserialize<'de> for OpenVelocitySpec {
    fn deserialize<De: serde::Deserializer<'de>>(de: De) -> Result<Self, De::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = OpenVelocitySpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a vector of numbers, `zero-gradient` or `extrapolated`")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Self::Value, E> {
                open_rule(s).map(OpenVelocitySpec::Rule)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Self::Value, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(OpenVelocitySpec::Fixed(v))
            }
        }
        de.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for OpenPressureSpec {
    fn deserialize<De: serde::Deserializer<'de>>(de: De) -> Result<Self, De::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = OpenPressureSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number (Pa), `hydrostatic`, `zero-gradient` or `extrapolated`")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Self::Value, E> {
                open_rule(s).map(OpenPressureSpec::Rule)
            }
            fn visit_f64<E: serde::de::Error>(self, x: f64) -> Result<Self::Value, E> {
                Ok(OpenPressureSpec::Fixed(x))
            }
            fn visit_i64<E: serde::de::Error>(self, x: i64) -> Result<Self::Value, E> {
                Ok(OpenPressureSpec::Fixed(x as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, x: u64) -> Result<Self::Value, E> {
                Ok(OpenPressureSpec::Fixed(x as f64))
            }
        }
        de.deserialize_any(V)
    }
}

/// An analytic initial flow field.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// `taylor-green`: u = −U cos(2πx/L) sin(2πy/L), v = U sin(2πx/L) cos(2πy/L), with
    /// p = −(ρ0U²/4)[cos(4πx/L) + cos(4πy/L)] turned into density by the equation of state
    /// (2D; L the domain length along x).
    pub field: InitialField,
    /// Velocity scale U (m/s).
    #[serde(default = "unit")]
    pub u0: f64,
    /// Reynolds number Re = U L / ν: when given, it sets `physics.nu` (laminar viscosity).
    #[serde(default)]
    pub reynolds: Option<f64>,
}

fn unit() -> f64 {
    1.0
}

/// Observables to record.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Observables {
    /// Dam-break surge front → `front.csv` (`t,front`).
    pub front: bool,
    /// Hydrostatic tank → `hydrostatic.csv` (`t,p_bottom,level,kinetic_energy`).
    pub hydrostatic: bool,
    /// Decay of a vortex → `decay.csv` (`t,kinetic_energy,max_speed`; with the Taylor–Green
    /// initial field also `l1`, the L1 error of the speed against the exact solution:
    /// Σ_i ||v_i| − |v_e(x_i, t)|| / Σ_i |v_e(x_i, t)| over the fluid particles).
    pub decay: bool,
    /// Channel velocity profile → `profile.csv` (`t,y,u`): u along the first axis averaged over
    /// layers of thickness dp across the last axis, at each of `profile_times` and at `t_end`.
    pub profile: bool,
    /// Times of the profiles (s).
    pub profile_times: Vec<f64>,
    /// Centre-line velocities of a 2D box (lid-driven cavity) at `t_end` →
    /// `centerline_u.csv` (`y,u`: u on the vertical line through the middle of the fluid
    /// blocks' bounding box) and `centerline_v.csv` (`x,v`: v on the horizontal one). Each row
    /// is a Shepard-normalised Wendland C2 interpolation of the fluid particles,
    /// Σ_j V_j W_ij v_j / Σ_j V_j W_ij, at probes dp/2 apart; the coordinate written is the
    /// kernel-weighted centroid of the particles averaged (the probe itself in the interior,
    /// pulled inwards within 2h of a wall, where the support is one-sided), at which the
    /// average is a second-order estimate.
    pub centerline: bool,
    /// Open boundaries → `flux.csv` (`t,inflow,outflow,fluid_particles`): the fluid mass per
    /// second that entered through the inlets and left through the outlets over each observe
    /// interval ending at t, and the fluid particle count at t.
    pub flux: bool,
    /// `[x_min, x_max]`: the channel profile averages only the fluid particles in this range of
    /// the first axis (default: all).
    pub profile_window: Option<Vec<f64>>,
}

fn bad(name: &str, reason: impl Into<String>) -> SphError {
    SphError::invalid(name, reason)
}

impl Scene {
    /// Gravity vector (defaulted by dimension).
    pub fn gravity(&self) -> Vec<f64> {
        self.physics.gravity.clone().unwrap_or_else(|| {
            let mut g = vec![0.0; self.dimension];
            if let Some(last) = g.last_mut() {
                *last = -9.81;
            }
            g
        })
    }

    /// Height of the fluid (extent along the last axis over all blocks and shapes).
    pub fn fluid_height(&self) -> f64 {
        let d = self.dimension;
        let ext = self.fluid_extents();
        let lo = ext
            .iter()
            .filter_map(|(a, _)| a.get(d - 1).copied())
            .fold(f64::INFINITY, f64::min);
        let hi = ext
            .iter()
            .filter_map(|(_, b)| b.get(d - 1).copied())
            .fold(f64::NEG_INFINITY, f64::max);
        (hi - lo).max(0.0)
    }

    /// Speed of sound c0.
    pub fn c0(&self) -> f64 {
        self.physics.c0.unwrap_or_else(|| {
            let g = self.gravity().iter().map(|x| x * x).sum::<f64>().sqrt();
            self.physics.c0_coefficient * (g * self.fluid_height()).sqrt()
        })
    }

    /// The box the fluid must lie in: the domain if given, else the tank's inner faces.
    pub fn bounds(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        match (&self.domain, &self.tank) {
            (Some(d), _) => Some((d.min.clone(), d.max.clone())),
            (None, Some(t)) => Some((t.min.clone(), t.max.clone())),
            _ => None,
        }
    }

    /// Per axis: periodic or not.
    pub fn periodic_axes(&self) -> Vec<bool> {
        let mut p = vec![false; self.dimension];
        if let Some(d) = &self.domain {
            for (k, &x) in d.periodic.iter().enumerate().take(self.dimension) {
                p[k] = x;
            }
        }
        p
    }

    /// The kinematic viscosity Morris' term applies (`laminar`): `physics.nu`, or ν/m with
    /// `physics.morris_normalisation = "lattice"`, m the lattice moment of the scene's kernel at
    /// its h/dp and ε ([`sph_operators::pair::morris_lattice_moment`]). The observables keep ν.
    pub fn morris_nu(&self) -> f64 {
        let p = &self.physics;
        let m = match p.morris_normalisation {
            MorrisNormalisation::None => 1.0,
            MorrisNormalisation::Lattice => match self.dimension {
                3 => morris_lattice_moment::<_, 3>(self.kernel, p.h_over_dp, p.morris_epsilon),
                _ => morris_lattice_moment::<_, 2>(self.kernel, p.h_over_dp, p.morris_epsilon),
            },
        };
        p.nu / m
    }

    /// The background pressure p_b of the transport-velocity formulation
    /// (`physics.background_pressure`, default ρ0 c0²), or `None` when it is off.
    pub fn background_pressure(&self) -> Option<f64> {
        match self.physics.transport_velocity {
            TransportVelocity::None => None,
            TransportVelocity::Adami => Some(
                self.physics
                    .background_pressure
                    .unwrap_or_else(|| self.physics.rho0 * self.c0() * self.c0()),
            ),
        }
    }

    /// Smoothing length h = (h/dp) dp.
    pub fn h(&self) -> f64 {
        self.physics.h_over_dp * self.dp
    }

    /// The lid-driven cavity's walls and domain rebuilt at this scene's dp: `layers` rows all
    /// round ([`cavity_walls`]), the lid at the speed of the scene's moving wall (1 if none).
    /// `lid_driven_cavity_2d` at a dp other than its own takes this (its `[[wall]]` boxes are
    /// three layers of its L/50).
    pub fn rebuild_cavity_walls(&mut self, layers: usize) {
        let lid = self
            .wall
            .iter()
            .find_map(|w| w.velocity.as_ref().map(|v| v[0]))
            .unwrap_or(1.0);
        self.wall = cavity_walls(self.dp, layers, lid, self.boundary);
        let t = layers as f64 * self.dp;
        if let Some(d) = self.domain.as_mut() {
            d.min = vec![-t, -t];
            d.max = vec![1.0 + t, 1.0 + t];
        }
    }
}

/// The walls of the unit lid-driven cavity (`lid_driven_cavity_2d`) at spacing `dp` for the wall
/// model `boundary`: `layers` rows of wall particles all round, the side walls and the floor at
/// rest, and the lid at speed `lid` along x.
///
/// - mDBC (the scene's model): the lid over the whole top, −layers·dp ≤ x ≤ 1 + layers·dp, as
///   in Ghia et al.'s problem and PySPH's example. The corner blocks above the side walls move
///   with the lid, so the wall velocity jumps from 0 to U at the upper corners (the problem's
///   corner singularity, resolved to one dp).
/// - DBC: the lid over layers·dp ≤ x ≤ 1 − layers·dp, the strips above the corners at rest, so
///   that no moving wall particle has a side wall in its support: DBC wall densities follow the
///   continuity equation and drift without bound there (the scene file says why).
pub fn cavity_walls(dp: f64, layers: usize, lid: f64, boundary: BoundaryName) -> Vec<BoxSpec> {
    let t = layers as f64 * dp;
    let b = |min: [f64; 2], max: [f64; 2], v: Option<[f64; 2]>| BoxSpec {
        min: min.to_vec(),
        max: max.to_vec(),
        velocity: v.map(|v| v.to_vec()),
    };
    let mut walls = vec![
        b([-t, -t], [1.0 + t, 0.0], None),
        b([-t, 0.0], [0.0, 1.0], None),
        b([1.0, 0.0], [1.0 + t, 1.0], None),
    ];
    match boundary {
        BoundaryName::Mdbc => walls.push(b([-t, 1.0], [1.0 + t, 1.0 + t], Some([lid, 0.0]))),
        BoundaryName::Dbc => walls.extend([
            b([-t, 1.0], [t, 1.0 + t], None),
            b([1.0 - t, 1.0], [1.0 + t, 1.0 + t], None),
            b([t, 1.0], [1.0 - t, 1.0 + t], Some([lid, 0.0])),
        ]),
    }
    walls
}

#[cfg(test)]
mod tests;
