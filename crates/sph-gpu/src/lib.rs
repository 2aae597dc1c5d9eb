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
//! by Rust and WGSL live in [`constants`] only; every kernel is a `.rs` + `.wgsl` pair in
//! `kernels/`, validated by naga in the unit tests without an adapter.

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
