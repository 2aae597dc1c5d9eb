//! CSR neighbour search kernels (count, then write and sort each row).

use super::grid::GridConfig;
use super::Kernel;
use crate::GpuContext;
use sph_core::SphResult;

const SOURCE: &str = include_str!("neighbors.wgsl");

/// Named WGSL sources of this kernel.
pub fn sources(cfg: &GridConfig) -> Vec<(String, String)> {
    vec![("neighbors".into(), format!("{}{SOURCE}", cfg.head()))]
}

/// The two pipelines of the CSR search.
#[derive(Debug)]
pub struct NeighborKernels {
    /// Candidates per particle into `offsets[i]`.
    pub count: Kernel,
    /// Candidates into `indices[offsets[i]..]`, sorted.
    pub write: Kernel,
}

impl NeighborKernels {
    /// Build both pipelines.
    pub fn new(ctx: &GpuContext, cfg: &GridConfig) -> SphResult<Self> {
        let src = &sources(cfg)[0].1;
        Ok(Self {
            count: Kernel::new(ctx, "neighbors_count", src, "count")?,
            write: Kernel::new(ctx, "neighbors_write", src, "write")?,
        })
    }
}
