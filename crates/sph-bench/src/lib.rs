//! Accuracy against cost for the SPH solver: the validation scenes (Taylor–Green, dam break,
//! Poiseuille, hydrostatic tank, lid-driven cavity) run over a grid of kernel × h/dx ×
//! resolution × scheme × diffusion × boundary model, and as they ship at the same resolutions
//! ([`cases::Setup`]).
//!
//! Each run goes through a child process of the `sph-bench` executable (`run-one`), which
//! measures its own peak memory; the sweep records the error against the reference, wall time,
//! particle-steps per second and peak memory ([`sweep::Record`]), and writes `accuracy.csv`,
//! markdown tables and PNG plots of error against wall time with the Pareto front
//! ([`report`]). Runs that diverge, or use a scheme this build lacks, are rows with status
//! `failed` or `skipped`, never an abort.
//!
//! ```
//! use sph_bench::cases::{Case, RunSpec, Setup};
//! use sph_bench::sweep::{run_one, Status};
//! use sph_solver::{BoundaryName, DiffusionName, KernelName, SchemeName};
//!
//! let spec = RunSpec {
//!     case: Case::TaylorGreen,
//!     scheme: SchemeName::Wcsph,
//!     diffusion: DiffusionName::None,
//!     kernel: KernelName::WendlandC2,
//!     h_over_dp: 1.3,
//!     dp: 0.1,
//!     boundary: BoundaryName::Dbc,
//!     t_end: Some(0.05),
//!     setup: Setup::Documented,
//!     options: Vec::new(),
//! };
//! let dir = std::env::temp_dir().join(format!("sph-bench-doc-{}", std::process::id()));
//! let r = run_one(&spec, &dir);
//! assert_eq!(r.status, Status::Completed);
//! assert!(r.error.is_finite() && r.steps > 0);
//! # std::fs::remove_dir_all(&dir).ok();
//! ```

pub mod cases;
pub mod memory;
pub mod perf;
pub mod report;
pub mod sweep;
