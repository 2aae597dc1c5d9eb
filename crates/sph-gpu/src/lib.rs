//! The GPU path of the SPH toolkit, on wgpu: grid neighbour search and the whole WCSPH / δ-SPH
//! time step on the device.
//!
//! - [`GpuCellList`]: the lecture's linked-list grid ("implementation and GPUs") as a counting
//!   sort on the device (cell index per particle with an atomic rank, prefix sum into the cell
//!   start table, scatter, per-cell sort), implementing [`sph_neighbors::NeighborSearch`] with
//!   exactly the neighbour sets of [`sph_neighbors::BruteForce`].
//! - [`GpuWcsph`]: particle arrays live on the device; each step rebuilds the grid, reorders the
//!   particles by cell, evaluates p(ρ), the pair physics of `sph_schemes::Wcsph` with DBC walls,
//!   reduces the CFL time step and integrates (Verlet or kick–drift–kick). Only the time-step
//!   scalars come back each step; frames and observables read the state back on demand.
//! - [`GpuBackend`]: the `sph_solver::DeviceBackend` that a scene selects with `device = "gpu"`.
//!
//! Device set-up ([`GpuContext`]) honours `WGPU_BACKEND` and never panics: no adapter, or no
//! `SHADER_F64` for [`Precision::F64`], is an error with the reason, and the caller runs on the
//! CPU instead (never on a device that would change the precision silently). Constants shared
//! by Rust and WGSL live in [`constants`] only, and the smoothing kernel's κ and α_d come from
//! [`sph_kernels::Kernel`]; every kernel is a `.rs` + `.wgsl` pair in `kernels/`, parsed by naga
//! (which also gives each pipeline its bind group layout, read from the module's declared
//! buffers) and validated in the unit tests without an adapter.
//!
//! # Example
//!
//! Open a device and run the grid neighbour search on it: the neighbour lists are those of
//! the CPU brute-force search. Without an adapter [`GpuContext::new`] returns the reason, and
//! this example stops there, as a program would fall back to the CPU ([`run_scene`] does that
//! for a whole scene).
//!
//! ```
//! use sph_core::Vector;
//! use sph_gpu::{GpuCellList, GpuContext, Precision};
//! use sph_neighbors::{BruteForce, NeighborList, NeighborSearch, Periodicity};
//!
//! let ctx = match GpuContext::new(Precision::F32) {
//!     Ok(ctx) => ctx,
//!     Err(e) => {
//!         eprintln!("no usable GPU adapter, skipping: {e}");
//!         return Ok(());
//!     }
//! };
//! println!("running on {}", ctx.describe());
//!
//! // A 10 × 10 lattice of spacing 0.1 in 2D, neighbours within 0.15 (the diagonals at 0.141).
//! let pos: Vec<Vector<f32, 2>> = (0..100)
//!     .map(|k| Vector::<f32, 2>::new((k % 10) as f32 * 0.1, (k / 10) as f32 * 0.1))
//!     .collect();
//! let mut gpu = GpuCellList::with_context(ctx, 0.15f32, Periodicity::none())?;
//! let mut list = NeighborList::new();
//! gpu.search(&pos, &mut list)?;
//!
//! let mut expected = NeighborList::new();
//! BruteForce::new(0.15f32, Periodicity::none()).search(&pos, &mut expected)?;
//! assert_eq!(list, expected);
//! assert_eq!(list.neighbors(11).len(), 8); // an inner particle: its 8 lattice neighbours
//! # Ok::<(), sph_core::SphError>(())
//! ```

pub mod backend;
pub mod constants;
mod context;
pub mod kernels;
mod search;
mod sim;

pub use backend::{run_scene, DeviceUsed, GpuBackend};
pub use context::{GpuContext, Precision, NEEDED_STORAGE_BUFFERS};
pub use search::GpuCellList;
pub use sim::GpuWcsph;
