//! How operators visit neighbours: the CSR list or the cell-list visitor.

use sph_core::{Real, Vector};
use sph_neighbors::{CellLinkedList, NeighborList, Periodicity};

/// The neighbours j ≠ i of each particle i, with the displacement x_ij = x_i − x_j.
///
/// Operators are generic over this trait (static dispatch, the closure is inlined), so the same
/// operator code runs on a precomputed [`NeighborList`] and on the cell list's visitor.
pub trait Neighborhood<T: Real, const D: usize>: Sync {
    /// Number of particles i that can be queried.
    fn len(&self) -> usize;
    /// Whether there is no particle.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Call `f(j, x_ij, |x_ij|²)` for every neighbour j ≠ i of particle `i`.
    fn for_each_neighbor<F: FnMut(usize, Vector<T, D>, T)>(&self, i: usize, f: F);
}

/// A neighbourhood that also answers queries at arbitrary points (probes, e.g. mDBC ghost
/// nodes), not only at particles.
pub trait ProbeNeighborhood<T: Real, const D: usize>: Sync {
    /// Call `f(j, x − x_j, |x − x_j|²)` for every particle j within the search radius of `x`.
    fn for_each_near<F: FnMut(usize, Vector<T, D>, T)>(&self, x: &Vector<T, D>, f: F);
}

/// A CSR [`NeighborList`] with the positions it was built from and the periodicity used for the
/// minimum-image displacement.
///
/// The list may have been built with a search radius larger than the kernel support: W and ∇W
/// vanish beyond it, so the extra pairs contribute nothing (they only cost time).
#[derive(Clone, Copy, Debug)]
pub struct ListNeighborhood<'a, T: Real, const D: usize> {
    list: &'a NeighborList,
    pos: &'a [Vector<T, D>],
    periodicity: Periodicity<T, D>,
}

impl<'a, T: Real, const D: usize> ListNeighborhood<'a, T, D> {
    /// Bind a list to its positions. Panics if the list does not cover `pos.len()` particles
    /// (a programming error: the list was built for other positions).
    pub fn new(
        list: &'a NeighborList,
        pos: &'a [Vector<T, D>],
        periodicity: Periodicity<T, D>,
    ) -> Self {
        assert_eq!(
            list.len(),
            pos.len(),
            "neighbour list covers {} particles but {} positions were given",
            list.len(),
            pos.len()
        );
        Self {
            list,
            pos,
            periodicity,
        }
    }

    /// The positions.
    pub fn positions(&self) -> &'a [Vector<T, D>] {
        self.pos
    }
}

impl<T: Real, const D: usize> Neighborhood<T, D> for ListNeighborhood<'_, T, D> {
    #[inline(always)]
    fn len(&self) -> usize {
        self.pos.len()
    }
    #[inline(always)]
    fn for_each_neighbor<F: FnMut(usize, Vector<T, D>, T)>(&self, i: usize, mut f: F) {
        let xi = &self.pos[i];
        for &j in self.list.neighbors(i) {
            let j = j as usize;
            let d = self.periodicity.displacement(xi, &self.pos[j]);
            f(j, d, d.norm_squared());
        }
    }
}

/// A built [`CellLinkedList`] with the positions it was built from: neighbours are found on the
/// fly, allocation-free. Its search radius must be at least the kernel support radius.
#[derive(Clone, Copy, Debug)]
pub struct CellNeighborhood<'a, T: Real, const D: usize> {
    cells: &'a CellLinkedList<T, D>,
    pos: &'a [Vector<T, D>],
}

impl<'a, T: Real, const D: usize> CellNeighborhood<'a, T, D> {
    /// Bind a cell list (already [`build`](CellLinkedList::build)-ed on `pos`) to `pos`.
    /// Panics if the cell list was built for a different number of particles.
    pub fn new(cells: &'a CellLinkedList<T, D>, pos: &'a [Vector<T, D>]) -> Self {
        assert_eq!(
            cells.len(),
            pos.len(),
            "cell list holds {} particles but {} positions were given",
            cells.len(),
            pos.len()
        );
        Self { cells, pos }
    }
}

impl<T: Real, const D: usize> Neighborhood<T, D> for CellNeighborhood<'_, T, D> {
    #[inline(always)]
    fn len(&self) -> usize {
        self.pos.len()
    }
    #[inline(always)]
    fn for_each_neighbor<F: FnMut(usize, Vector<T, D>, T)>(&self, i: usize, f: F) {
        self.cells.for_each_neighbor(&self.pos[i], i, f);
    }
}

impl<T: Real, const D: usize> ProbeNeighborhood<T, D> for CellNeighborhood<'_, T, D> {
    #[inline(always)]
    fn for_each_near<F: FnMut(usize, Vector<T, D>, T)>(&self, x: &Vector<T, D>, f: F) {
        self.cells.for_each_neighbor(x, usize::MAX, f);
    }
}

impl<T: Real, const D: usize> ProbeNeighborhood<T, D> for CellLinkedList<T, D> {
    #[inline(always)]
    fn for_each_near<F: FnMut(usize, Vector<T, D>, T)>(&self, x: &Vector<T, D>, f: F) {
        self.for_each_neighbor(x, usize::MAX, f);
    }
}
