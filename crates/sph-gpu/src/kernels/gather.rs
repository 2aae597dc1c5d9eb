//! Gather kernel: reorders a per-particle array into cell order (`dst[s] = src[order[s]]`), so
//! the pair loop reads neighbours contiguously, as the CPU solver's resort does.

use super::Kernel;
use crate::constants::prelude;
use crate::{GpuContext, Precision};
use sph_core::SphResult;

const SOURCE: &str = include_str!("gather.wgsl");

/// Element type and stride of a gathered array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Elem {
    /// `dim` reals per particle (positions, velocities).
    Vector,
    /// One real per particle.
    Real,
    /// One u32 per particle (kinds, ids).
    Uint,
}

fn source(precision: Precision, dim: usize, e: Elem) -> String {
    let (elem, stride) = match e {
        Elem::Vector => ("real", dim),
        Elem::Real => ("real", 1),
        Elem::Uint => ("u32", 1),
    };
    format!(
        "{}const STRIDE: u32 = {stride}u;\n{}",
        prelude(precision, dim),
        SOURCE.replace("ELEM", elem)
    )
}

/// Named WGSL sources of this kernel.
pub fn sources(precision: Precision, dim: usize) -> Vec<(String, String)> {
    [Elem::Vector, Elem::Real, Elem::Uint]
        .into_iter()
        .map(|e| (format!("gather {e:?}"), source(precision, dim, e)))
        .collect()
}

/// The gather pipelines, one per element kind.
#[derive(Debug)]
pub struct Gather {
    kernels: [Kernel; 3],
}

impl Gather {
    /// Build the three pipelines.
    pub fn new(ctx: &GpuContext, dim: usize) -> SphResult<Self> {
        let k = |e: Elem| Kernel::new(ctx, "gather", &source(ctx.precision, dim, e), "gather");
        Ok(Self {
            kernels: [k(Elem::Vector)?, k(Elem::Real)?, k(Elem::Uint)?],
        })
    }

    /// The pipeline for `e`.
    pub fn kernel(&self, e: Elem) -> &Kernel {
        &self.kernels[e as usize]
    }
}
