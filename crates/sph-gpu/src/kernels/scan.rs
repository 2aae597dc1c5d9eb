//! Exclusive prefix sum (scan) of a u32 array on the device, in ⌈log_WG n⌉ levels.
//!
//! Level k scans blocks of `WORKGROUP_SIZE` entries and collects the block totals; the totals
//! are scanned at level k + 1 and added back. The counting sort uses it for the cell start table
//! (scan of the cell counts) and the CSR search for the row offsets.

use super::{storage, Kernel};
use crate::constants::{prelude, WORKGROUP_SIZE};
use crate::{GpuContext, Precision};
use sph_core::{SphError, SphResult};

const SOURCE: &str = include_str!("scan.wgsl");

/// Named WGSL sources of this kernel.
pub fn sources(precision: Precision, dim: usize) -> Vec<(String, String)> {
    vec![(
        "scan".into(),
        format!("{}{SOURCE}", prelude(precision, dim)),
    )]
}

/// A scan of arrays of up to `capacity` entries (buffers for every level kept).
#[derive(Debug)]
pub struct Scan {
    block: Kernel,
    add: Kernel,
    /// Per level: block sums buffer, length buffer, length.
    levels: Vec<(wgpu::Buffer, wgpu::Buffer)>,
    capacity: u32,
}

impl Scan {
    /// Kernels and level buffers for arrays of up to `capacity` entries.
    pub fn new(ctx: &GpuContext, capacity: u32) -> SphResult<Self> {
        let max = WORKGROUP_SIZE.pow(3);
        if capacity > max {
            return Err(SphError::invalid(
                "particles",
                format!("GPU scan of {capacity} entries exceeds its limit {max}"),
            ));
        }
        let src = &sources(ctx.precision, 2)[0].1;
        let mut levels = Vec::new();
        let mut n = capacity.max(1);
        loop {
            let blocks = n.div_ceil(WORKGROUP_SIZE);
            levels.push((
                storage(ctx, "scan sums", 4 * u64::from(blocks)),
                storage(ctx, "scan len", 16),
            ));
            if blocks <= 1 {
                break;
            }
            n = blocks;
        }
        Ok(Self {
            block: Kernel::new(ctx, "scan_block", src, "scan_block")?,
            add: Kernel::new(ctx, "add_sums", src, "add_sums")?,
            levels,
            capacity,
        })
    }

    /// Record an in-place exclusive scan of the first `len` entries of `data`.
    pub fn encode(
        &self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        data: &wgpu::Buffer,
        len: u32,
    ) {
        debug_assert!(len <= self.capacity);
        // Lengths and bind groups per level, top-down; then the add-back bottom-up.
        let mut lens = Vec::new();
        let mut n = len.max(1);
        for (k, (_, lb)) in self.levels.iter().enumerate() {
            ctx.queue
                .write_buffer(lb, 0, bytemuck::cast_slice(&[n, 0, 0, 0]));
            lens.push(n);
            let blocks = n.div_ceil(WORKGROUP_SIZE);
            if blocks <= 1 || k + 1 == self.levels.len() {
                break;
            }
            n = blocks;
        }
        let mut groups = Vec::new();
        for k in 0..lens.len() {
            let d = if k == 0 { data } else { &self.levels[k - 1].0 };
            let bg = self
                .block
                .bind(ctx, &[d, &self.levels[k].0, &self.levels[k].1]);
            self.block.dispatch(enc, &bg, lens[k]);
            groups.push(bg);
        }
        for k in (0..lens.len().saturating_sub(1)).rev() {
            self.add.dispatch(enc, &groups[k], lens[k]);
        }
    }
}
