//! [`GpuCellList`]: the CSR neighbour search on the device.

use crate::constants::{BORDER_BIT, MAX_CELLS};
use crate::kernels::grid::{Grid, GridConfig, GridGeometry};
use crate::kernels::neighbors::NeighborKernels;
use crate::kernels::scan::Scan;
use crate::kernels::{encoder, read_back, real_bytes, storage, upload};
use crate::{GpuContext, Precision};
use sph_core::{first_non_finite, Real, SphError, SphResult, Vector};
use sph_neighbors::{NeighborList, NeighborSearch, Periodicity};
use std::sync::Arc;

/// Precision of the float type `T` (f32 or f64).
pub(crate) fn precision_of<T: Real>() -> Precision {
    if std::mem::size_of::<T>() == 4 {
        Precision::F32
    } else {
        Precision::F64
    }
}

/// Grid neighbour search on the GPU, with the neighbour sets of the CPU methods.
///
/// The device computes |d|² for every candidate in the 3^D cells around each particle, with the
/// minimum image of [`Periodicity::displacement`]. WGSL does not promise IEEE rounding for every
/// operation (division may be off by 2.5 ulp, a·b + c may be fused), so a pair is decided on the
/// device only when |d|² is farther than a margin from R²:
/// δ = 16 D ε (R M + R²), M the largest |coordinate| (or period), ε the float type's epsilon,
/// which bounds the difference of the two |d|² by a factor ≥ 2 (each component is computed with
/// at most two roundings of magnitude ≤ ε M on either side, and the sum of squares with D).
/// Pairs within the margin come back flagged and the host applies the exact CPU predicate
/// [`Periodicity::within`] to them, so the result equals [`sph_neighbors::BruteForce`]'s bit for
/// bit. Rows come back in cell-visit order and are sorted on the host. Cells are (√(R² + δ) + 16 ε M)(1 + 10⁻⁴) wide, so rounding in the cell index never
/// loses a candidate.
pub struct GpuCellList<T: Real, const D: usize> {
    ctx: Arc<GpuContext>,
    radius: T,
    periodicity: Periodicity<T, D>,
    cfg: GridConfig,
    kernels: NeighborKernels,
    state: Option<State>,
}

struct State {
    n: u32,
    cells: u32,
    pos: wgpu::Buffer,
    grid: Grid,
    offsets: wgpu::Buffer,
    offsets_scan: Scan,
    indices: wgpu::Buffer,
    indices_cap: u64,
}

impl<T: Real, const D: usize> GpuCellList<T, D> {
    /// A search with radius `radius` on a newly opened device of `T`'s precision.
    pub fn new(radius: T, periodicity: Periodicity<T, D>) -> SphResult<Self> {
        let ctx = GpuContext::new(precision_of::<T>())?;
        Self::with_context(ctx, radius, periodicity)
    }

    /// A search on an open device (its precision must be `T`'s).
    pub fn with_context(
        ctx: Arc<GpuContext>,
        radius: T,
        periodicity: Periodicity<T, D>,
    ) -> SphResult<Self> {
        if ctx.precision != precision_of::<T>() {
            return Err(SphError::invalid(
                "precision",
                format!(
                    "device opened for {}, positions are {}",
                    ctx.precision.as_str(),
                    precision_of::<T>().as_str()
                ),
            ));
        }
        if D != 2 && D != 3 {
            return Err(SphError::invalid(
                "dimension",
                format!("the GPU grid handles 2 and 3, got {D}"),
            ));
        }
        let mut cfg = GridConfig {
            precision: ctx.precision,
            dim: D,
            periodic: [false; 3],
            lo: [0.0; 3],
            len: [1.0; 3],
        };
        for k in 0..D {
            cfg.periodic[k] = periodicity.periodic[k];
            cfg.lo[k] = periodicity.lo[k].to_f64();
            cfg.len[k] = periodicity.length(k).to_f64();
        }
        let kernels = NeighborKernels::new(&ctx, &cfg)?;
        Ok(Self {
            ctx,
            radius,
            periodicity,
            cfg,
            kernels,
            state: None,
        })
    }

    /// The device.
    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    fn ensure_state(&mut self, n: u32, cells: u32) -> SphResult<()> {
        let ok = matches!(&self.state, Some(s) if s.n == n && s.cells >= cells);
        if ok {
            return Ok(());
        }
        let ctx = &self.ctx;
        let b = ctx.precision.bytes();
        let pos_bytes = b * D as u64 * u64::from(n);
        if pos_bytes > ctx.max_binding() {
            return Err(SphError::invalid(
                "positions",
                format!(
                    "{n} particles need {pos_bytes} bytes in one GPU buffer, the adapter allows {}",
                    ctx.max_binding()
                ),
            ));
        }
        let pos = storage(ctx, "pos", pos_bytes);
        let grid = Grid::new(ctx, &self.cfg, &pos, n, cells)?;
        self.state = Some(State {
            n,
            cells,
            offsets: storage(ctx, "offsets", 4 * (u64::from(n) + 1)),
            offsets_scan: Scan::new(ctx, n + 1)?,
            indices: storage(ctx, "indices", 16),
            indices_cap: 0,
            pos,
            grid,
        });
        Ok(())
    }
}

impl<T: Real, const D: usize> NeighborSearch<T, D> for GpuCellList<T, D> {
    fn name(&self) -> &'static str {
        "gpu-cell-list"
    }
    fn radius(&self) -> T {
        self.radius
    }
    fn periodicity(&self) -> &Periodicity<T, D> {
        &self.periodicity
    }

    fn search(&mut self, pos: &[Vector<T, D>], list: &mut NeighborList) -> SphResult<()> {
        let radius = self.radius;
        if !(radius > T::zero()) || !radius.is_finite() {
            return Err(SphError::invalid(
                "radius",
                format!("search radius must be positive and finite, got {radius}"),
            ));
        }
        self.periodicity.check_radius(radius)?;
        if let Some(i) = first_non_finite(pos) {
            return Err(SphError::NonFinite {
                index: i,
                field: "position",
                value: format!("{:?}", pos[i].as_slice()),
            });
        }
        if pos.is_empty() {
            *list = NeighborList::from_csr(vec![0], Vec::new())?;
            return Ok(());
        }
        let n = u32::try_from(pos.len())
            .ok()
            .filter(|&n| n < BORDER_BIT)
            .ok_or_else(|| SphError::invalid("positions", "more than 2^31 particles"))?;
        // Bounding box and magnitude bound M for the rounding margin.
        let mut lo = [0.0f64; 3];
        let mut hi = [0.0f64; 3];
        let mut m = 0.0f64;
        for k in 0..D {
            lo[k] = f64::INFINITY;
            hi[k] = f64::NEG_INFINITY;
            if self.periodicity.periodic[k] {
                m = m
                    .max(self.cfg.len[k].abs())
                    .max(self.cfg.lo[k].abs())
                    .max((self.cfg.lo[k] + self.cfg.len[k]).abs());
            }
        }
        for x in pos {
            for k in 0..D {
                let v = x[k].to_f64();
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
                m = m.max(v.abs());
            }
        }
        let eps = self.ctx.precision.epsilon();
        let r = radius.to_f64();
        let r2 = (radius * radius).to_f64();
        let margin = 16.0 * D as f64 * eps * (r * m + r2);
        let min_cell = ((r2 + margin).sqrt() + 16.0 * eps * m) * (1.0 + 1e-4);
        let max_cells = (4 * u64::from(n)).clamp(4096, u64::from(MAX_CELLS));
        let geom = GridGeometry::new(&self.cfg, lo, hi, min_cell, max_cells);
        let cells = geom.cells();
        self.ensure_state(n, cells)?;
        let ctx = self.ctx.clone();
        let st = self.state.as_mut().expect("state just built");
        let flat: Vec<f64> = pos
            .iter()
            .flat_map(|x| x.iter().map(|c| c.to_f64()))
            .collect();
        upload(&ctx, &st.pos, &real_bytes(ctx.precision, &flat));
        st.grid.set_geometry(&ctx, &geom, r2 - margin, r2 + margin);
        let mut enc = encoder(&ctx);
        st.grid.encode(&ctx, &mut enc, cells);
        let bind = |indices: &wgpu::Buffer| {
            self.kernels.count.bind(
                &ctx,
                &[
                    &st.pos,
                    &st.grid.gridf,
                    &st.grid.gridu,
                    &st.grid.start,
                    &st.grid.order,
                    &st.offsets,
                    indices,
                ],
            )
        };
        let bg = bind(&st.indices);
        self.kernels.count.dispatch(&mut enc, &bg, n + 1);
        st.offsets_scan.encode(&ctx, &mut enc, &st.offsets, n + 1);
        let offsets_bytes = read_back(&ctx, &[(&st.offsets, 4 * (u64::from(n) + 1))], enc)?;
        let offsets: Vec<u32> = bytemuck::pod_collect_to_vec(&offsets_bytes[0]);
        let total = u64::from(offsets[n as usize]);
        if 4 * total > ctx.max_binding() {
            return Err(SphError::invalid(
                "positions",
                format!(
                    "{total} neighbour entries exceed the adapter's largest GPU buffer ({} bytes)",
                    ctx.max_binding()
                ),
            ));
        }
        if total > st.indices_cap {
            st.indices = storage(&ctx, "indices", 4 * total);
            st.indices_cap = total;
        }
        let bg = bind(&st.indices);
        let mut enc = encoder(&ctx);
        self.kernels.write.dispatch(&mut enc, &bg, n);
        let raw = read_back(&ctx, &[(&st.indices, 4 * total)], enc)?;
        let raw: Vec<u32> = bytemuck::pod_collect_to_vec(&raw[0]);
        // Host decision of the flagged pairs with the CPU predicate.
        let r2t = radius * radius;
        let mut out_off = Vec::with_capacity(n as usize + 1);
        let mut out_idx = Vec::with_capacity(raw.len());
        out_off.push(0u32);
        for i in 0..n as usize {
            for &e in &raw[offsets[i] as usize..offsets[i + 1] as usize] {
                let j = e & !BORDER_BIT;
                if j as usize == i {
                    continue;
                }
                if e & BORDER_BIT == 0
                    || self
                        .periodicity
                        .within(&pos[i], &pos[j as usize], r2t)
                        .is_some()
                {
                    out_idx.push(j);
                }
            }
            let start = *out_off.last().unwrap_or(&0) as usize;
            out_idx[start..].sort_unstable();
            out_off.push(out_idx.len() as u32);
        }
        *list = NeighborList::from_csr(out_off, out_idx)?;
        Ok(())
    }
}
