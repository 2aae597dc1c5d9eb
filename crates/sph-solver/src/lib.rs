//! SPH solvers assembled from the building blocks, scene files, and runs with output.
//!
//! [`Solver`] is generic over float type, dimension, kernel, the scheme's pair terms and the
//! neighbour visitor (a cell linked list by default); the boundary model, integrator,
//! corrections and open boundaries are run-time values. Every per-particle array of a run is in
//! one [`ParticleState`], and each pass of the step is a module of its own. [`Scene`] is the
//! TOML description a user writes, and
//! [`run_scene`] turns one into a monomorphised solver, runs it and writes VTK frames, CSV
//! observables and `summary.json`.
//!
//! ```
//! use sph_solver::{run_scene, RunOptions, Scene};
//!
//! // The built-in dam break at a very coarse spacing, for a few milliseconds.
//! let scene = Scene::load("dam_break_2d", &["dp=0.1".into(), "t_end=0.01".into()]).unwrap();
//! let dir = std::env::temp_dir().join("sph_solver_doctest");
//! let summary = run_scene(&scene, RunOptions::new(&dir)).unwrap();
//! assert_eq!(summary.status, sph_io::RunStatus::Completed);
//! assert!(summary.steps > 0 && summary.fluid_particles == 200);
//! ```

mod checkpoint;
mod dispatch;
pub mod distributed;
mod models;
mod observe;
mod passes;
pub mod probes;
mod run;
pub mod scene;
mod setup;
mod solver;
pub mod state;

pub use dispatch::{run_scene, run_scene_inspect, run_scene_on, DeviceBackend, Inspect, Inspector};
pub use models::{
    from_word, word, BoundaryName, DensityMode, Device, DiffusionName, EosName, InitialField,
    Integrator, KernelCorrection, MorrisNormalisation, Precision, PressureOffset, RiemannName,
    SchemeName, TransportVelocity, ViscosityName, WallVelocity,
};
pub use observe::{Measurement, Measures, Partials};
pub use run::{prepare_restart, run_simulation, HostState, Progress, RunOptions, Simulation};
pub use scene::{Scene, BUILTIN_SCENES};
pub use setup::{build_particle_share, build_particles, ParticleShare};
pub use solver::{Solver, SolverParams};
/// The lower crates' name enums that scenes hold directly (with their `serde` feature).
pub use sph_kernels::KernelName;
pub use sph_schemes::{Reconstruction, Transport};
pub use state::ParticleState;
