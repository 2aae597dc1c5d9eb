//! Smoothed Particle Hydrodynamics toolkit: one crate that re-exports the building blocks.
//!
//! Each block is also a crate of its own, for users who need only part of it (a solver that
//! needs only kernels depends on `sph-kernels` and compiles nothing else):
//!
//! | module | crate | what |
//! |---|---|---|
//! | [`core`] | `sph-core` | float/dimension abstraction, particle storage, errors |
//! | [`kernels`] | `sph-kernels` | smoothing kernels |
//! | [`neighbors`] | `sph-neighbors` | cell list, octree, brute force |
//! | [`schemes`] | `sph-schemes` | EOS, viscosity, diffusion, WCSPH / δ-SPH pair physics |
//! | [`boundary`] | `sph-boundary` | boundary models and wall geometry |
//! | [`solver`] | `sph-solver` | solvers, integrators, scenes, runs |
//! | [`io`] | `sph-io` | VTK frames, CSV, summary.json |
//!
//! ```
//! use sph::kernels::{Kernel, WendlandC2};
//! let w = WendlandC2.w::<f64, 3>(0.0, 1.0);
//! assert!((w - 21.0 / (16.0 * std::f64::consts::PI)).abs() < 1e-12);
//! ```

pub use sph_boundary as boundary;
pub use sph_core as core;
pub use sph_geometry as geometry;
pub use sph_io as io;
pub use sph_kernels as kernels;
pub use sph_neighbors as neighbors;
#[cfg(feature = "plot")]
pub use sph_plot as plot;
pub use sph_schemes as schemes;
pub use sph_solver as solver;
