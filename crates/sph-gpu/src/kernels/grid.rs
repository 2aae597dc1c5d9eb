//! The GPU grid: cell of each particle, counting sort into cell order, cell start table, and
//! the generated WGSL helpers that walk the 3^D adjacent cells.
//!
//! Cells have edge ≥ R plus a rounding margin, so any pair within R lies in adjacent cells.
//! Cell coordinates are clamped to the grid; clamping is 1-Lipschitz in the coordinate, so two
//! particles in adjacent cells stay in adjacent (or the same) clamped cells and no pair is lost:
//! particles outside the grid only make the edge cells fuller. Along a periodic axis positions
//! are wrapped into [lo, lo + L), the cell count divides L and the neighbour cells wrap; with
//! fewer than three cells along it, each cell is visited once.

use super::{storage, Kernel};
use crate::constants::{prelude, vector_access, wgsl_real};
use crate::kernels::scan::Scan;
use crate::{GpuContext, Precision};
use sph_core::SphResult;
use std::fmt::Write;

const SOURCE: &str = include_str!("grid.wgsl");

/// What the grid helpers are generated for.
#[derive(Clone, Debug, PartialEq)]
pub struct GridConfig {
    /// Float type.
    pub precision: Precision,
    /// Dimension (2 or 3).
    pub dim: usize,
    /// Periodic axes.
    pub periodic: [bool; 3],
    /// Lower corner of the periodic box.
    pub lo: [f64; 3],
    /// Periods L.
    pub len: [f64; 3],
}

impl GridConfig {
    /// A configuration with one periodic axis, for the shader validation tests.
    pub fn test_config(precision: Precision, dim: usize) -> Self {
        Self {
            precision,
            dim,
            periodic: [true, false, false],
            lo: [0.0; 3],
            len: [1.0; 3],
        }
    }

    /// The WGSL helpers `min_image`, `cell_of`, `cell_lin` and `neighbor_cell`; they read
    /// `gridf` = [origin (3), 1/cell (3), r²_lo, r²_hi] and `gridu` = [dims (3), cells, N].
    pub fn helpers(&self) -> String {
        let xyz = ["x", "y", "z"];
        let mut s = String::new();
        // Minimum image, as Periodicity::displacement: d − L round(d/L) per periodic axis.
        let _ = writeln!(s, "fn min_image(d0: vecd) -> vecd {{\n    var d = d0;");
        for k in 0..self.dim {
            if self.periodic[k] {
                let l = wgsl_real(self.len[k]);
                let c = xyz[k];
                let _ = writeln!(
                    s,
                    "    d.{c} = d.{c} - real({l}) * round(d.{c} / real({l}));"
                );
            }
        }
        let _ = writeln!(s, "    return d;\n}}");
        // Cell coordinates, clamped (NaN goes to cell 0).
        let _ = writeln!(
            s,
            "fn cell_of(x: vecd) -> vec3<i32> {{\n    var c = vec3<i32>(0, 0, 0);"
        );
        for k in 0..self.dim {
            let c = xyz[k];
            if self.periodic[k] {
                let l = wgsl_real(self.len[k]);
                let lo = wgsl_real(self.lo[k]);
                let _ = writeln!(
                    s,
                    "    var t{k} = x.{c} - real({lo});\n    t{k} = t{k} - real({l}) * floor(t{k} / real({l}));\n    t{k} = floor(t{k} * gridf[{}]);",
                    3 + k
                );
            } else {
                let _ = writeln!(
                    s,
                    "    var t{k} = floor((x.{c} - gridf[{k}]) * gridf[{}]);",
                    3 + k
                );
            }
            let _ = writeln!(
                s,
                "    t{k} = select(real(0.0), t{k}, t{k} == t{k});\n    c.{c} = i32(clamp(t{k}, real(0.0), real(gridu[{k}] - 1u)));"
            );
        }
        let _ = writeln!(s, "    return c;\n}}");
        let _ = writeln!(
            s,
            "fn cell_lin(c: vec3<i32>) -> i32 {{\n    return c.x + i32(gridu[0]) * (c.y + i32(gridu[1]) * c.z);\n}}"
        );
        // The t-th of the 3^D adjacent cells of c, or −1.
        let _ = writeln!(
            s,
            "fn neighbor_cell(c: vec3<i32>, t: u32) -> i32 {{\n    var lin = 0;\n    var stride = 1;\n    var p = t;"
        );
        for k in 0..self.dim {
            let c = xyz[k];
            let _ = writeln!(
                s,
                "    let o{k} = i32(p % 3u);\n    p = p / 3u;\n    let n{k} = i32(gridu[{k}]);"
            );
            if self.periodic[k] {
                let _ = writeln!(
                    s,
                    "    var cc{k} = (c.{c} + o{k} - 1 + n{k}) % n{k};\n    if (n{k} < 3) {{\n        if (o{k} >= n{k}) {{ return -1; }}\n        cc{k} = o{k};\n    }}"
                );
            } else {
                let _ = writeln!(
                    s,
                    "    let cc{k} = c.{c} + o{k} - 1;\n    if (cc{k} < 0 || cc{k} >= n{k}) {{ return -1; }}"
                );
            }
            let _ = writeln!(
                s,
                "    lin = lin + cc{k} * stride;\n    stride = stride * n{k};"
            );
        }
        let _ = writeln!(s, "    return lin;\n}}");
        s
    }

    /// Prelude, position access and grid helpers: the head of every kernel that walks cells.
    pub fn head(&self) -> String {
        format!(
            "{}{}{}",
            prelude(self.precision, self.dim),
            vector_access(self.dim, &["pos"], false),
            self.helpers()
        )
    }
}

/// Named WGSL sources of the grid kernels.
pub fn sources(cfg: &GridConfig) -> Vec<(String, String)> {
    vec![("grid".into(), format!("{}{SOURCE}", cfg.head()))]
}

/// Grid geometry for one build: origin, cell edge and cell counts per axis (3 entries, unused
/// axes 0 / 1 / 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridGeometry {
    /// Lower corner (periodic axes: the periodic box's lo).
    pub origin: [f64; 3],
    /// Cell edge per axis.
    pub cell: [f64; 3],
    /// Cells per axis.
    pub dims: [u32; 3],
}

impl GridGeometry {
    /// Number of cells.
    pub fn cells(&self) -> u32 {
        self.dims.iter().product()
    }

    /// Grid over [lo, hi] with cells of edge ≥ `min_cell`, at most `max_cells` cells (cells grow
    /// if needed); periodic axes get L / ⌊L / min_cell⌋.
    pub fn new(
        cfg: &GridConfig,
        lo: [f64; 3],
        hi: [f64; 3],
        min_cell: f64,
        max_cells: u64,
    ) -> Self {
        let mut cell = min_cell;
        loop {
            let mut g = Self {
                origin: lo,
                cell: [cell; 3],
                dims: [1; 3],
            };
            let mut total = 1u64;
            for k in 0..cfg.dim {
                if cfg.periodic[k] {
                    let n = (cfg.len[k] / cell).floor().max(1.0);
                    g.origin[k] = cfg.lo[k];
                    g.cell[k] = cfg.len[k] / n;
                    g.dims[k] = n as u32;
                } else {
                    let n = ((hi[k] - lo[k]) / cell).floor() + 1.0;
                    g.dims[k] = n.clamp(1.0, 1e9) as u32;
                }
                total = total.saturating_mul(u64::from(g.dims[k]));
            }
            if total <= max_cells {
                return g;
            }
            cell *= 1.5;
        }
    }

    /// `gridf` contents: origin, 1/cell, then r²_lo, r²_hi.
    pub fn floats(&self, r2_lo: f64, r2_hi: f64) -> Vec<f64> {
        let mut v = self.origin.to_vec();
        v.extend(self.cell.iter().map(|c| 1.0 / c));
        v.push(r2_lo);
        v.push(r2_hi);
        v
    }

    /// `gridu` contents: dims, cells, particles.
    pub fn uints(&self, n: u32) -> [u32; 8] {
        [
            self.dims[0],
            self.dims[1],
            self.dims[2],
            self.cells(),
            n,
            0,
            0,
            0,
        ]
    }
}

/// Device buffers and pipelines of the counting sort for up to `capacity` particles and
/// `cells` cells.
#[derive(Debug)]
pub struct Grid {
    /// gridf (reals).
    pub gridf: wgpu::Buffer,
    /// gridu (u32).
    pub gridu: wgpu::Buffer,
    /// Cell of each particle.
    pub cell: wgpu::Buffer,
    /// Rank of each particle in its cell.
    pub rank: wgpu::Buffer,
    /// Counts, scanned in place into the cell start table (cells + 1 entries).
    pub start: wgpu::Buffer,
    /// Particles in cell order.
    pub order: wgpu::Buffer,
    cell_index: Kernel,
    scatter: Kernel,
    sort_cells: Kernel,
    bind: wgpu::BindGroup,
    scan: Scan,
    /// Cells.
    pub cells: u32,
    /// Particles.
    pub n: u32,
}

impl Grid {
    /// Buffers for `n` particles at positions `pos` and `cells` cells.
    pub fn new(
        ctx: &GpuContext,
        cfg: &GridConfig,
        pos: &wgpu::Buffer,
        n: u32,
        cells: u32,
    ) -> SphResult<Self> {
        let src = &sources(cfg)[0].1;
        let b = ctx.precision.bytes();
        let gridf = storage(ctx, "gridf", 8 * b);
        let gridu = storage(ctx, "gridu", 32);
        let cell = storage(ctx, "cell", 4 * u64::from(n));
        let rank = storage(ctx, "rank", 4 * u64::from(n));
        let start = storage(ctx, "start", 4 * (u64::from(cells) + 1));
        let order = storage(ctx, "order", 4 * u64::from(n));
        let cell_index = Kernel::new(ctx, "cell_index", src, "cell_index")?;
        let bind = cell_index.bind(ctx, &[pos, &gridf, &gridu, &cell, &rank, &start, &order]);
        Ok(Self {
            scatter: Kernel::new(ctx, "scatter", src, "scatter")?,
            sort_cells: Kernel::new(ctx, "sort_cells", src, "sort_cells")?,
            scan: Scan::new(ctx, cells + 1)?,
            cell_index,
            bind,
            gridf,
            gridu,
            cell,
            rank,
            start,
            order,
            cells,
            n,
        })
    }

    /// Write the geometry (cells must not exceed the allocation) and the pair-test bounds.
    pub fn set_geometry(&self, ctx: &GpuContext, g: &GridGeometry, r2_lo: f64, r2_hi: f64) {
        debug_assert!(g.cells() <= self.cells);
        super::upload(
            ctx,
            &self.gridf,
            &super::real_bytes(ctx.precision, &g.floats(r2_lo, r2_hi)),
        );
        super::upload(ctx, &self.gridu, bytemuck::cast_slice(&g.uints(self.n)));
    }

    /// Record the counting sort: counts, start table (scan), scatter, per-cell sort.
    pub fn encode(&self, ctx: &GpuContext, enc: &mut wgpu::CommandEncoder, cells: u32) {
        enc.clear_buffer(&self.start, 0, None);
        self.cell_index.dispatch(enc, &self.bind, self.n);
        self.scan.encode(ctx, enc, &self.start, cells + 1);
        self.scatter.dispatch(enc, &self.bind, self.n);
        self.sort_cells.dispatch(enc, &self.bind, cells);
    }
}
