//! The neighbour seam of pair loops: visit the neighbours of particle i in place.

use crate::{CellLinkedList, NeighborList, NeighborSearch, Periodicity};
use sph_core::{Real, SphResult, Vector};

/// What a solver's pair loop needs of a neighbour search: rebuild for new positions, then visit
/// the neighbours j of particle i, all of them or only those with j > i (each pair once), as
/// `f(j, x_ij, |x_ij|²)` with x_ij = x_i − x_j the minimum-image displacement and the same
/// inclusive predicate |x_ij|² ≤ R² as [`NeighborSearch`].
///
/// [`CellLinkedList`] implements it directly (no list in memory, and a cell order the solver
/// sorts its arrays by); [`ListVisitor`] turns any [`NeighborSearch`] (octree, brute force, a
/// GPU grid that returns a CSR list) into one. The methods are generic, so the pair loop is
/// monomorphised per method and no pair goes through a trait object.
pub trait NeighborVisitor<T: Real, const D: usize>: Send + Sync {
    /// Method name.
    fn name(&self) -> &'static str;
    /// Rebuild for the positions `pos` (errors name a non-finite particle).
    fn rebuild(&mut self, pos: &[Vector<T, D>]) -> SphResult<()>;
    /// A locality order of the last rebuild (position s holds the old index of the particle to
    /// put at s), if the method has one; the solver then permutes its arrays by it and calls
    /// [`mark_permuted`](Self::mark_permuted).
    fn order(&self) -> Option<&[u32]>;
    /// The caller permuted its arrays by [`order`](Self::order): particle s is now the one
    /// that sat at `order()[s]`.
    fn mark_permuted(&mut self);
    /// Call `f(j, x_ij, r²)` for every neighbour j ≠ i of particle i at `x`.
    fn for_each_neighbor<F: FnMut(usize, Vector<T, D>, T)>(&self, x: &Vector<T, D>, i: usize, f: F);
    /// Like [`for_each_neighbor`](Self::for_each_neighbor), for neighbours j > i only.
    fn for_each_neighbor_after<F: FnMut(usize, Vector<T, D>, T)>(
        &self,
        x: &Vector<T, D>,
        i: usize,
        f: F,
    );
    /// Call `f(j, x − x_j, r²)` for every particle j of the last rebuild within the search
    /// radius of an arbitrary point `x` (a probe such as an mDBC ghost node).
    fn for_each_near_point<F: FnMut(usize, Vector<T, D>, T)>(&self, x: &Vector<T, D>, f: F);
    /// The number of particles of the last rebuild, where the method knows it (a consumer that
    /// is handed a visitor and positions separately, such as `sph_operators::Operators`, checks
    /// that they match). `None` by default.
    fn particle_count(&self) -> Option<usize> {
        None
    }
}

impl<T: Real, const D: usize> NeighborVisitor<T, D> for CellLinkedList<T, D> {
    fn name(&self) -> &'static str {
        "cell-list"
    }
    fn rebuild(&mut self, pos: &[Vector<T, D>]) -> SphResult<()> {
        self.build(pos)
    }
    fn order(&self) -> Option<&[u32]> {
        Some(CellLinkedList::order(self))
    }
    fn mark_permuted(&mut self) {
        CellLinkedList::mark_permuted(self)
    }
    #[inline(always)]
    fn for_each_neighbor<F: FnMut(usize, Vector<T, D>, T)>(
        &self,
        x: &Vector<T, D>,
        i: usize,
        f: F,
    ) {
        CellLinkedList::for_each_neighbor(self, x, i, f)
    }
    #[inline(always)]
    fn for_each_neighbor_after<F: FnMut(usize, Vector<T, D>, T)>(
        &self,
        x: &Vector<T, D>,
        i: usize,
        f: F,
    ) {
        CellLinkedList::for_each_neighbor_after(self, x, i, f)
    }
    #[inline(always)]
    fn for_each_near_point<F: FnMut(usize, Vector<T, D>, T)>(&self, x: &Vector<T, D>, f: F) {
        CellLinkedList::for_each_neighbor(self, x, usize::MAX, f)
    }
    fn particle_count(&self) -> Option<usize> {
        Some(self.len())
    }
}

/// Any [`NeighborSearch`] as a [`NeighborVisitor`]: the search fills a CSR list at every
/// rebuild, and the visits walk it. It keeps a copy of the positions to form x_ij, and has no
/// locality order of its own (the solver then keeps its particle order).
pub struct ListVisitor<T: Real, const D: usize, S: NeighborSearch<T, D>> {
    search: S,
    list: NeighborList,
    pos: Vec<Vector<T, D>>,
    periodicity: Periodicity<T, D>,
}

impl<T: Real, const D: usize, S: NeighborSearch<T, D>> ListVisitor<T, D, S> {
    /// Wrap `search`.
    pub fn new(search: S) -> Self {
        let periodicity = *search.periodicity();
        Self {
            search,
            list: NeighborList::new(),
            pos: Vec::new(),
            periodicity,
        }
    }
    /// The CSR list of the last rebuild.
    pub fn list(&self) -> &NeighborList {
        &self.list
    }
}

impl<T: Real, const D: usize, S: NeighborSearch<T, D>> NeighborVisitor<T, D>
    for ListVisitor<T, D, S>
{
    fn name(&self) -> &'static str {
        self.search.name()
    }
    fn rebuild(&mut self, pos: &[Vector<T, D>]) -> SphResult<()> {
        self.search.search(pos, &mut self.list)?;
        self.pos.clear();
        self.pos.extend_from_slice(pos);
        Ok(())
    }
    fn order(&self) -> Option<&[u32]> {
        None
    }
    fn mark_permuted(&mut self) {}
    #[inline]
    fn for_each_neighbor<F: FnMut(usize, Vector<T, D>, T)>(
        &self,
        x: &Vector<T, D>,
        i: usize,
        mut f: F,
    ) {
        for &j in self.list.neighbors(i) {
            let d = self.periodicity.displacement(x, &self.pos[j as usize]);
            f(j as usize, d, d.norm_squared());
        }
    }
    #[inline]
    fn for_each_neighbor_after<F: FnMut(usize, Vector<T, D>, T)>(
        &self,
        x: &Vector<T, D>,
        i: usize,
        mut f: F,
    ) {
        // neighbours are listed in ascending order
        let n = self.list.neighbors(i);
        let start = n.partition_point(|&j| j as usize <= i);
        for &j in &n[start..] {
            let d = self.periodicity.displacement(x, &self.pos[j as usize]);
            f(j as usize, d, d.norm_squared());
        }
    }
    /// A list holds pairs of particles only, so a probe point is tested against every particle
    /// (O(N) per query): the cell list is the search to pair with many probes (mDBC).
    fn for_each_near_point<F: FnMut(usize, Vector<T, D>, T)>(&self, x: &Vector<T, D>, mut f: F) {
        let r = self.search.radius();
        let r2 = r * r;
        for (j, xj) in self.pos.iter().enumerate() {
            if let Some((d, rr)) = self.periodicity.within(x, xj, r2) {
                f(j, d, rr);
            }
        }
    }
    fn particle_count(&self) -> Option<usize> {
        Some(self.pos.len())
    }
}
