//! Cell linked list, built by a parallel counting sort of particles by cell.

use crate::{check_input, NeighborList, NeighborSearch, Periodicity};
use rayon::prelude::*;
use sph_core::{Real, SphResult, Vector};

/// Cells per axis between a cell and the farthest that can hold neighbours: cells have edge
/// ≥ R / STENCIL, so the neighbours of a particle lie within ±STENCIL cells along each axis.
/// Cells of R/2 (5^D cells, 31 % fewer candidate distances in 2D) were no faster on the 2D
/// dam break and the MLS tank (one thread, alternating runs: within the host's noise).
const STENCIL: i64 = 1;

/// Candidate slots per batch of distance tests ([`CellLinkedList::scan`]): the bits of the
/// hit mask.
const SCAN_BATCH: usize = 64;

/// Candidates per vector group of [`hit_mask`]: an AVX2 register of `f64`.
const LANES: usize = 4;

/// The vector instructions the distance tests may use, detected at run time (the build
/// targets baseline x86-64, which has SSE2 only). AVX-512 was slower on the 3D building case
/// (15.1 % of its samples in the distance tests against 13.8 % with AVX2, on an AMD EPYC).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Simd {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Simd {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            return Self::Avx2;
        }
        Self::Baseline
    }

    /// [`hit_mask`] compiled for these instructions.
    #[inline(always)]
    #[allow(unsafe_code)]
    fn hit_mask<T: Real, const D: usize>(self, x: &[T; D], coords: &[&[T]; D], r2: T) -> u64 {
        match self {
            Self::Baseline => hit_mask(x, coords, r2),
            // SAFETY: `Avx2` is only chosen where the processor reports AVX2 (`detect`).
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => unsafe { hit_mask_avx2(x, coords, r2) },
        }
    }
}

/// [`hit_mask`] with AVX2 (four `f64` or eight `f32` lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(unsafe_code)]
unsafe fn hit_mask_avx2<T: Real, const D: usize>(x: &[T; D], coords: &[&[T]; D], r2: T) -> u64 {
    hit_mask(x, coords, r2)
}

/// Bit k set when candidate k (coordinates `coords[a][k]`, at most [`SCAN_BATCH`] of them) lies
/// within R of `x`: |x − x_k|² ≤ R², the squares summed in axis order as
/// `Vector::norm_squared` sums them (no fused multiply–add), so the hits are exactly those of
/// [`Periodicity::within`] whatever instructions compute them.
#[inline(always)]
fn hit_mask<T: Real, const D: usize>(x: &[T; D], coords: &[&[T]; D], r2: T) -> u64 {
    let len = coords[0].len().min(SCAN_BATCH);
    let within = |k: usize| {
        let mut r = T::zero();
        for (a, c) in coords.iter().enumerate() {
            let d = x[a] - c[k];
            r += d * d;
        }
        r <= r2
    };
    let coords: [&[T]; D] = std::array::from_fn(|a| &coords[a][..len]);
    let mut mask = 0u64;
    let groups = len / LANES;
    for g in 0..groups {
        let mut r = [T::zero(); LANES];
        for (a, c) in coords.iter().enumerate() {
            let c = &c[g * LANES..(g + 1) * LANES];
            for (r, &c) in r.iter_mut().zip(c) {
                let d = x[a] - c;
                *r += d * d;
            }
        }
        let mut m = 0u64;
        for (l, &r) in r.iter().enumerate() {
            m |= u64::from(r <= r2) << l;
        }
        mask |= m << (g * LANES);
    }
    for k in groups * LANES..len {
        mask |= u64::from(within(k)) << k;
    }
    mask
}

/// Largest number of cells per axis of the neighbourhood of a cell (offsets −S … S).
const MAX_AXIS_CELLS: usize = 2 * STENCIL as usize + 1;

/// Cell linked list (the lecture's linked-list algorithm; Monaghan & Lattanzio 1985) over a grid
/// of cells of edge ≥ R: the neighbours of a particle lie in its own cell and the 3^D − 1 cells
/// around it.
///
/// Build: one cell key per particle (in parallel), then a stable parallel counting sort by key
/// (per-thread histograms, one prefix sum, per-thread scatter), then a gather of positions into
/// cell order so the pair loop reads memory contiguously. The grid spans the bounding box of the
/// particles (so clouds far from the origin cost nothing extra); along periodic axes it spans the
/// periodic box and neighbour cells wrap around. When the bounding box holds far more cells than
/// particles (strongly clustered clouds), cells are stored sparsely (sorted keys, binary search)
/// instead of in a dense table.
#[derive(Clone, Debug)]
pub struct CellLinkedList<T: Real, const D: usize> {
    radius: T,
    periodicity: Periodicity<T, D>,
    grid: Grid<D>,
    /// Particle index of each sorted slot.
    order: Vec<u32>,
    /// Positions in sorted order, one array per axis (the distance tests run over them as
    /// vectors).
    sorted: [Vec<T>; D],
    /// The widest vector instructions [`hit_mask`] may use on this processor.
    simd: Simd,
    /// Dense: start of every cell's slot range (length ncells + 1).
    cell_start: Vec<u32>,
    /// Sparse: the occupied cell keys, ascending, and their starts (length keys + 1).
    sparse_keys: Vec<u64>,
    sparse_start: Vec<u32>,
    keys: Vec<u64>,
    hist: Vec<u32>,
    sparse_pairs: Vec<(u64, u32)>,
    /// Whether slot s holds particle s (after [`CellLinkedList::mark_permuted`]).
    identity: bool,
}

#[derive(Clone, Copy, Debug)]
struct Grid<const D: usize> {
    origin: [f64; D],
    inv_cell: [f64; D],
    n: [i64; D],
    periodic: [bool; D],
    dense: bool,
}

impl<const D: usize> Grid<D> {
    fn empty() -> Self {
        Self {
            origin: [0.0; D],
            inv_cell: [1.0; D],
            n: [1; D],
            periodic: [false; D],
            dense: true,
        }
    }

    #[inline(always)]
    fn coord<T: Real>(&self, x: &Vector<T, D>) -> [i64; D] {
        let mut c = [0i64; D];
        for k in 0..D {
            let t = (x[k].to_f64() - self.origin[k]) * self.inv_cell[k];
            // Saturating float → int conversion; clamping is conservative (see module tests).
            // Off the periodic axes truncation gives the cell of floor(t): the two differ only
            // for t < 0, which clamps to cell 0 either way (floor is a libm call on baseline
            // x86-64, which has no SSE4.1 rounding instruction).
            c[k] = if self.periodic[k] {
                floor_to_i64(t).rem_euclid(self.n[k])
            } else {
                (t as i64).clamp(0, self.n[k] - 1)
            };
        }
        c
    }

    #[inline(always)]
    fn key(&self, c: &[i64; D]) -> u64 {
        let mut key = 0u64;
        for k in (0..D).rev() {
            key = key * self.n[k] as u64 + c[k] as u64;
        }
        key
    }

    /// The cells along axis 0 that can hold neighbours of a particle in cell `c0`, as runs of
    /// consecutive cells (first, last): their keys are consecutive too (axis 0 varies fastest),
    /// so each run is one slot range. One run, or two where a periodic axis wraps around; in
    /// the order of the offsets −S … S, as [`axis_cells`](Self::axis_cells) lists the other
    /// axes' cells.
    #[inline(always)]
    fn axis0_runs(&self, c0: i64) -> ([(i64, i64); 2], usize) {
        let n = self.n[0];
        let (lo, hi) = (c0 - STENCIL, c0 + STENCIL);
        if !self.periodic[0] {
            ([(lo.max(0), hi.min(n - 1)), (0, 0)], 1)
        } else if n < MAX_AXIS_CELLS as i64 {
            ([(0, n - 1), (0, 0)], 1)
        } else if lo < 0 {
            ([(lo + n, n - 1), (0, hi)], 2)
        } else if hi >= n {
            ([(lo, n - 1), (0, hi - n)], 2)
        } else {
            ([(lo, hi), (0, 0)], 1)
        }
    }

    fn cell_count(&self) -> u128 {
        self.n.iter().map(|&n| n as u128).product()
    }

    /// The (deduplicated) cells along each axis but axis 0 (which goes by
    /// [`axis0_runs`](Self::axis0_runs)) that can hold neighbours of cell `c`, in the order of
    /// the offsets −S … S; entry 0 is left empty.
    #[inline(always)]
    fn axis_cells(&self, c: &[i64; D]) -> ([[i64; MAX_AXIS_CELLS]; D], [usize; D]) {
        let mut cells = [[0i64; MAX_AXIS_CELLS]; D];
        let mut counts = [0usize; D];
        for k in 1..D {
            let n = self.n[k];
            if self.periodic[k] && n < MAX_AXIS_CELLS as i64 {
                for (m, cell) in cells[k].iter_mut().take(n as usize).enumerate() {
                    *cell = m as i64;
                }
                counts[k] = n as usize;
            } else {
                for o in -STENCIL..=STENCIL {
                    let mut ck = c[k] + o;
                    if self.periodic[k] {
                        ck = ck.rem_euclid(n);
                    } else if ck < 0 || ck >= n {
                        continue;
                    }
                    cells[k][counts[k]] = ck;
                    counts[k] += 1;
                }
            }
        }
        (cells, counts)
    }
}

impl<T: Real, const D: usize> CellLinkedList<T, D> {
    /// An empty cell list for search radius `radius`.
    pub fn new(radius: T, periodicity: Periodicity<T, D>) -> Self {
        Self {
            radius,
            periodicity,
            grid: Grid::empty(),
            order: Vec::new(),
            sorted: std::array::from_fn(|_| Vec::new()),
            simd: Simd::detect(),
            cell_start: vec![0, 0],
            sparse_keys: Vec::new(),
            sparse_start: vec![0],
            keys: Vec::new(),
            hist: Vec::new(),
            sparse_pairs: Vec::new(),
            identity: false,
        }
    }

    /// Declare that the caller has permuted its particle arrays by [`order`](Self::order), so
    /// that particle s now sits in slot s: the structure stays valid without a rebuild, and
    /// [`for_each_neighbor_after`](Self::for_each_neighbor_after) can skip whole slot ranges.
    pub fn mark_permuted(&mut self) {
        for (s, o) in self.order.iter_mut().enumerate() {
            *o = s as u32;
        }
        self.identity = true;
    }

    /// Change the search radius (takes effect at the next [`build`](Self::build)).
    pub fn set_radius(&mut self, radius: T) {
        self.radius = radius;
    }

    /// Particle indices in cell order (slot s holds particle `order()[s]`). A solver can permute
    /// its particle arrays by this order to make pair loops cache-friendly.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Number of particles in the last build.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether the last build had no particle.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Whether the last build used the dense cell table (false: sparse, for clustered clouds).
    pub fn is_dense(&self) -> bool {
        self.grid.dense
    }

    /// Build the cell structure for `pos`. Errors name a non-finite particle.
    pub fn build(&mut self, pos: &[Vector<T, D>]) -> SphResult<()> {
        check_input(pos, self.radius, &self.periodicity)?;
        let n = pos.len();
        self.identity = false;
        self.grid = self.make_grid(pos);
        let grid = self.grid;
        self.keys.resize(n, 0);
        self.keys
            .par_iter_mut()
            .zip(pos.par_iter())
            .with_min_len(4096)
            .for_each(|(k, x)| *k = grid.key(&grid.coord(x)));
        self.order.resize(n, 0);
        if grid.dense {
            self.counting_sort(grid.cell_count() as usize);
        } else {
            self.sparse_sort();
        }
        let order = &self.order;
        for (k, sorted) in self.sorted.iter_mut().enumerate() {
            sorted.resize(n, T::zero());
            sorted
                .par_iter_mut()
                .zip(order.par_iter())
                .with_min_len(4096)
                .for_each(|(s, &o)| *s = pos[o as usize][k]);
        }
        Ok(())
    }

    fn make_grid(&self, pos: &[Vector<T, D>]) -> Grid<D> {
        let r = self.radius.to_f64();
        // Cells must not be narrower than the largest exact distance the predicate can accept:
        // the displacement is computed in T, so allow its rounding (a few ulps of the coordinates
        // and of the period) on top of R.
        let mut scale = 0.0f64;
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for x in pos {
            for k in 0..D {
                let v = x[k].to_f64();
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
                scale = scale.max(v.abs());
            }
        }
        for k in 0..D {
            if self.periodicity.periodic[k] {
                scale = scale
                    .max(self.periodicity.length(k).to_f64().abs())
                    .max(self.periodicity.lo[k].to_f64().abs());
            }
        }
        let eps = T::EPSILON.to_f64();
        let cell = (r * (1.0 + 1e-6) + 16.0 * eps * scale) / STENCIL as f64;
        let mut g = Grid::empty();
        for k in 0..D {
            if self.periodicity.periodic[k] {
                let l = self.periodicity.length(k).to_f64();
                let nk = ((l / cell).floor() as i64).max(1);
                g.origin[k] = self.periodicity.lo[k].to_f64();
                g.inv_cell[k] = nk as f64 / l;
                g.n[k] = nk;
                g.periodic[k] = true;
            } else if pos.is_empty() {
                g.n[k] = 1;
            } else {
                g.origin[k] = lo[k];
                g.inv_cell[k] = 1.0 / cell;
                // Cap the per-axis count so keys fit in u64 even for absurd extents; the cap
                // only makes cells larger (still ≥ R), which keeps the search exact.
                let span = ((hi[k] - lo[k]) / cell).floor();
                let nk = if span >= 1.0e6 {
                    g.inv_cell[k] = 1.0e6 / (hi[k] - lo[k]) * (1.0 - 1e-12);
                    1_000_001
                } else {
                    span as i64 + 1
                };
                g.n[k] = nk;
            }
        }
        let cells = g.cell_count();
        let per_particle = 4 * (STENCIL as u128).pow(D as u32);
        g.dense =
            cells <= (per_particle * pos.len() as u128).max(1 << 16) && cells < u32::MAX as u128;
        g
    }

    /// Stable counting sort of `keys` into `order`, cell table into `cell_start`.
    #[allow(unsafe_code)]
    fn counting_sort(&mut self, ncells: usize) {
        let n = self.keys.len();
        let threads = rayon::current_num_threads().clamp(1, 16);
        // Per-thread histograms only pay off when each thread has many particles per cell row.
        let parts = if n < 1 << 14 || ncells * threads > 8 * n {
            1
        } else {
            threads
        };
        let chunk = n.div_ceil(parts).max(1);
        self.hist.clear();
        self.hist.resize(parts * ncells, 0);
        let keys = &self.keys;
        self.hist
            .par_chunks_mut(ncells)
            .enumerate()
            .for_each(|(p, h)| {
                let lo = (p * chunk).min(n);
                let hi = ((p + 1) * chunk).min(n);
                for &k in &keys[lo..hi] {
                    h[k as usize] += 1;
                }
            });
        // Exclusive prefix over (cell, part): part p of cell c starts after all parts of the
        // cells before c and the parts before p of cell c, which keeps the sort stable.
        self.cell_start.clear();
        self.cell_start.resize(ncells + 1, 0);
        let mut run = 0u32;
        for c in 0..ncells {
            self.cell_start[c] = run;
            for p in 0..parts {
                let slot = &mut self.hist[p * ncells + c];
                let count = *slot;
                *slot = run;
                run += count;
            }
        }
        self.cell_start[ncells] = run;
        struct Out(*mut u32);
        // SAFETY: shared across the scatter threads below; see the SAFETY note there.
        unsafe impl Sync for Out {}
        let out = Out(self.order.as_mut_ptr());
        let out = &out;
        self.hist
            .par_chunks_mut(ncells)
            .enumerate()
            .for_each(|(p, cursor)| {
                let lo = (p * chunk).min(n);
                let hi = ((p + 1) * chunk).min(n);
                for i in lo..hi {
                    let c = &mut cursor[keys[i] as usize];
                    // SAFETY: the prefix sum gives every (cell, part) a disjoint slot range of
                    // exactly its count inside 0..n, so each slot is written by one thread once
                    // and `order` (length n) outlives the scope.
                    unsafe { *out.0.add(*c as usize) = i as u32 };
                    *c += 1;
                }
            });
    }

    /// Sort by (key, index) for grids too large for a dense table.
    fn sparse_sort(&mut self) {
        self.sparse_pairs.clear();
        self.sparse_pairs
            .extend(self.keys.iter().enumerate().map(|(i, &k)| (k, i as u32)));
        self.sparse_pairs.par_sort_unstable();
        self.sparse_keys.clear();
        self.sparse_start.clear();
        for (s, &(k, i)) in self.sparse_pairs.iter().enumerate() {
            self.order[s] = i;
            if self.sparse_keys.last() != Some(&k) {
                self.sparse_keys.push(k);
                self.sparse_start.push(s as u32);
            }
        }
        self.sparse_start.push(self.sparse_pairs.len() as u32);
    }

    /// The slot range of the cells with keys `first..=last`.
    #[inline(always)]
    fn key_range(&self, first: u64, last: u64) -> (usize, usize) {
        if self.grid.dense {
            (
                self.cell_start[first as usize] as usize,
                self.cell_start[last as usize + 1] as usize,
            )
        } else {
            let a = self.sparse_keys.partition_point(|&k| k < first);
            let b = self.sparse_keys.partition_point(|&k| k <= last);
            (self.sparse_start[a] as usize, self.sparse_start[b] as usize)
        }
    }

    /// Call `f(j, d_ij, r²)` for every particle j ≠ `skip` of the last build with
    /// |d_ij|² ≤ R², where d_ij = x − x_j (minimum image). `x` may be any point (a probe), in
    /// which case pass `usize::MAX` as `skip`. Visits in cell order; allocation-free.
    #[inline]
    pub fn for_each_neighbor<F>(&self, x: &Vector<T, D>, skip: usize, mut f: F)
    where
        F: FnMut(usize, Vector<T, D>, T),
    {
        self.visit_cells(x, |lo, hi| {
            self.scan(x, lo, hi, |s, d, rr| {
                let j = self.order[s] as usize;
                if j != skip {
                    f(j, d, rr);
                }
            });
        });
    }

    /// The position of slot `s`.
    #[inline(always)]
    fn sorted_pos(&self, s: usize) -> Vector<T, D> {
        Vector::from_fn(|k, _| self.sorted[k][s])
    }

    /// Call `f(s, d, r²)` for the slots s in `lo..hi` whose particles lie within R of `x`, in
    /// slot order, with d = x − x_s (minimum image) and r² = |d|².
    ///
    /// Without periodic axes the distances are tested [`SCAN_BATCH`] slots at a time as
    /// vectors into a bit mask ([`hit_mask`]), then `f` runs on the set bits: no branch per
    /// candidate (about one candidate in six is a neighbour in 3D, a branch the processor
    /// mostly mispredicts). Along periodic axes each candidate takes the minimum image. d and
    /// r² are those of [`Periodicity::within`], bit for bit.
    #[inline(always)]
    fn scan<F: FnMut(usize, Vector<T, D>, T)>(
        &self,
        x: &Vector<T, D>,
        lo: usize,
        hi: usize,
        mut f: F,
    ) {
        let r2 = self.radius * self.radius;
        let periodic = self.periodicity.any();
        let xa: [T; D] = std::array::from_fn(|k| x[k]);
        let mut first = lo;
        while first < hi {
            let len = (hi - first).min(SCAN_BATCH);
            let mut mask = if periodic {
                (0..len).fold(0u64, |m, k| {
                    let d = self
                        .periodicity
                        .displacement(x, &self.sorted_pos(first + k));
                    m | u64::from(d.norm_squared() <= r2) << k
                })
            } else {
                let coords: [&[T]; D] =
                    std::array::from_fn(|k| &self.sorted[k][first..first + len]);
                self.simd.hit_mask(&xa, &coords, r2)
            };
            // one call of `f` (the pair loop inlines it)
            while mask != 0 {
                let s = first + mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let xj = self.sorted_pos(s);
                let d = if periodic {
                    self.periodicity.displacement(x, &xj)
                } else {
                    x - xj
                };
                f(s, d, d.norm_squared());
            }
            first += len;
        }
    }

    /// Call `f(lo, hi)` with the slot ranges of the cells that can hold neighbours of `x`, a
    /// range per run of cells along axis 0 ([`Grid::axis0_runs`]; 3 or 9 ranges in 2D or 3D
    /// instead of 9 or 27 cells), in the order of the cells.
    #[inline(always)]
    fn visit_cells<F: FnMut(usize, usize)>(&self, x: &Vector<T, D>, mut f: F) {
        if self.order.is_empty() {
            return;
        }
        let c = self.grid.coord(x);
        let (cells, counts) = self.grid.axis_cells(&c);
        let (runs, nruns) = self.grid.axis0_runs(c[0]);
        let mut idx = [0usize; D];
        'outer: loop {
            let mut cc = [0i64; D];
            for k in 1..D {
                cc[k] = cells[k][idx[k]];
            }
            let row = self.grid.key(&cc);
            for &(first, last) in &runs[..nruns] {
                let (lo, hi) = self.key_range(row + first as u64, row + last as u64);
                f(lo, hi);
            }
            // next combination of the cells along the other axes
            for k in 1..D {
                idx[k] += 1;
                if idx[k] < counts[k] {
                    continue 'outer;
                }
                idx[k] = 0;
            }
            break;
        }
    }
}

impl<T: Real, const D: usize> CellLinkedList<T, D> {
    /// Like [`for_each_neighbor`](Self::for_each_neighbor) for particle `i` at `x`, but only for
    /// neighbours j > i: each unordered pair is visited once, for symmetric pair loops. After
    /// [`mark_permuted`](Self::mark_permuted) the slots up to i are skipped without a distance
    /// test.
    #[inline]
    pub fn for_each_neighbor_after<F>(&self, x: &Vector<T, D>, i: usize, mut f: F)
    where
        F: FnMut(usize, Vector<T, D>, T),
    {
        self.visit_cells(x, |lo, hi| {
            let lo = if self.identity { lo.max(i + 1) } else { lo };
            self.scan(x, lo, hi, |s, d, rr| {
                let j = if self.identity {
                    s
                } else {
                    self.order[s] as usize
                };
                if j > i {
                    f(j, d, rr);
                }
            });
        });
    }
}

impl<T: Real, const D: usize> NeighborSearch<T, D> for CellLinkedList<T, D> {
    fn name(&self) -> &'static str {
        "cell-list"
    }
    fn radius(&self) -> T {
        self.radius
    }
    fn periodicity(&self) -> &Periodicity<T, D> {
        &self.periodicity
    }
    fn search(&mut self, pos: &[Vector<T, D>], list: &mut NeighborList) -> SphResult<()> {
        self.build(pos)?;
        let this = &*self;
        list.fill_with(pos.len(), |i, out| {
            this.for_each_neighbor(&pos[i], i, |j, _, _| out.push(j as u32));
        });
        Ok(())
    }
}

/// `t.floor() as i64` without the libm call that `floor` is on baseline x86-64 (no SSE4.1
/// rounding instruction): truncate (saturating, NaN to 0, as `as` does), then step down where
/// that rounded up.
#[inline(always)]
fn floor_to_i64(t: f64) -> i64 {
    let i = t as i64;
    if (i as f64) > t {
        i.saturating_sub(1)
    } else {
        i
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// [`floor_to_i64`] is `floor` then `as i64`, for negative, positive, integral, huge and
    /// non-finite values.
    #[test]
    fn floor_without_libm_is_floor() {
        let mut xs: Vec<f64> = (-4000..=4000).map(|k| k as f64 * 0.00137 - 1e-12).collect();
        xs.extend([
            -0.0, 0.0, -1.0, 1.0, -0.5, 0.5, 1e300, -1e300, 4.5e18, -9.3e18,
        ]);
        xs.extend([
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ]);
        for t in xs {
            assert_eq!(floor_to_i64(t), t.floor() as i64, "t = {t}");
        }
    }

    /// The distance tests give the same hits with every instruction set this processor has,
    /// for every batch length and for candidates exactly at the radius, and the hits are those
    /// of the shared predicate.
    #[test]
    fn hit_masks_agree_with_the_predicate_for_every_instruction_set() {
        let mut rng = StdRng::seed_from_u64(7);
        // binary fractions: x + r is exact and |d|² = r² exactly at the radius
        let r = 0.25f64;
        let x = [0.125f64, -0.25, 0.0625];
        let mut sets = vec![Simd::Baseline];
        if Simd::detect() != Simd::Baseline {
            sets.push(Simd::detect());
        }
        for len in 0..=SCAN_BATCH {
            let mut c: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::new());
            for k in 0..len {
                let p: [f64; 3] = if k % 5 == 0 {
                    // exactly at the radius along one axis
                    [x[0] + r, x[1], x[2]]
                } else {
                    std::array::from_fn(|a| x[a] + rng.gen_range(-0.4..0.4))
                };
                for a in 0..3 {
                    c[a].push(p[a]);
                }
            }
            let coords: [&[f64]; 3] = std::array::from_fn(|a| &c[a][..]);
            let p = Periodicity::<f64, 3>::none();
            let xv = Vector::<f64, 3>::from(x);
            let expect = (0..len).fold(0u64, |m, k| {
                let xk = Vector::<f64, 3>::new(c[0][k], c[1][k], c[2][k]);
                m | u64::from(p.within(&xv, &xk, r * r).is_some()) << k
            });
            for simd in &sets {
                assert_eq!(simd.hit_mask(&x, &coords, r * r), expect, "{simd:?}, {len}");
            }
        }
    }
}
