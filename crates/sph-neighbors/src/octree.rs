//! Adaptive 2^D-ary tree (binary tree in 1D, quadtree in 2D, octree in 3D).

use crate::{check_input, NeighborList, NeighborSearch, Periodicity};
use sph_core::{Real, SphError, SphResult, Vector};

/// Particles per leaf before a node is split.
const LEAF_SIZE: usize = 16;
/// Depth limit: coincident particles can never be separated, so stop splitting there.
const MAX_DEPTH: usize = 48;

#[derive(Clone, Debug)]
struct Node<const D: usize> {
    /// Tight bounding box of the node's particles (wrapped coordinates).
    lo: [f64; D],
    hi: [f64; D],
    /// Slot range in `order`.
    start: u32,
    end: u32,
    /// Children: `first_child..first_child + child_count`, or none for a leaf.
    first_child: u32,
    child_count: u32,
}

/// Adaptive octree (2^D children per node, split at the node centre until at most 16 particles
/// remain). It adapts to strongly non-uniform clouds without a grid, and answers gather queries
/// with a different radius per particle ([`Octree::search_variable`]), for variable-h schemes.
///
/// Pruning uses node boxes in `f64` with a relative margin, and the final test is the shared
/// predicate [`Periodicity::within`], so the neighbour sets equal those of the other methods.
#[derive(Clone, Debug)]
pub struct Octree<T: Real, const D: usize> {
    radius: T,
    periodicity: Periodicity<T, D>,
    nodes: Vec<Node<D>>,
    order: Vec<u32>,
    wrapped: Vec<[f64; D]>,
    slack: f64,
}

impl<T: Real, const D: usize> Octree<T, D> {
    /// An empty tree for search radius `radius` (used by [`NeighborSearch::search`]).
    pub fn new(radius: T, periodicity: Periodicity<T, D>) -> Self {
        Self {
            radius,
            periodicity,
            nodes: Vec::new(),
            order: Vec::new(),
            wrapped: Vec::new(),
            slack: 0.0,
        }
    }

    /// Number of tree nodes of the last build.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Build the tree over `pos` (positions wrapped into the periodic box along periodic axes).
    pub fn build(&mut self, pos: &[Vector<T, D>]) -> SphResult<()> {
        check_input(pos, self.radius, &self.periodicity)?;
        self.build_unchecked(pos);
        Ok(())
    }

    fn build_unchecked(&mut self, pos: &[Vector<T, D>]) {
        let n = pos.len();
        self.wrapped.clear();
        let mut scale = 0.0f64;
        for x in pos {
            let w = self.periodicity.wrap(x);
            let mut a = [0.0; D];
            for k in 0..D {
                a[k] = w[k].to_f64();
                scale = scale.max(a[k].abs()).max(x[k].to_f64().abs());
            }
            self.wrapped.push(a);
        }
        for k in 0..D {
            if self.periodicity.periodic[k] {
                scale = scale.max(self.periodicity.length(k).to_f64().abs());
            }
        }
        // The predicate works on T-rounded displacements: never prune within a few ulps.
        self.slack = 16.0 * T::EPSILON.to_f64() * scale;
        self.order.clear();
        self.order.extend(0..n as u32);
        self.nodes.clear();
        if n == 0 {
            return;
        }
        self.nodes.push(Node {
            lo: [0.0; D],
            hi: [0.0; D],
            start: 0,
            end: n as u32,
            first_child: 0,
            child_count: 0,
        });
        let mut stack = vec![(0usize, 0usize)];
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); 1 << D];
        while let Some((node, depth)) = stack.pop() {
            let (s, e) = (
                self.nodes[node].start as usize,
                self.nodes[node].end as usize,
            );
            let (mut lo, mut hi) = ([f64::INFINITY; D], [f64::NEG_INFINITY; D]);
            for &i in &self.order[s..e] {
                let x = &self.wrapped[i as usize];
                for k in 0..D {
                    lo[k] = lo[k].min(x[k]);
                    hi[k] = hi[k].max(x[k]);
                }
            }
            self.nodes[node].lo = lo;
            self.nodes[node].hi = hi;
            let degenerate = (0..D).all(|k| hi[k] - lo[k] <= 0.0);
            if e - s <= LEAF_SIZE || depth >= MAX_DEPTH || degenerate {
                continue;
            }
            let mut mid = [0.0; D];
            for k in 0..D {
                mid[k] = 0.5 * (lo[k] + hi[k]);
            }
            for b in buckets.iter_mut() {
                b.clear();
            }
            for &i in &self.order[s..e] {
                let x = &self.wrapped[i as usize];
                let mut b = 0;
                for k in 0..D {
                    if x[k] > mid[k] {
                        b |= 1 << k;
                    }
                }
                buckets[b].push(i);
            }
            let first_child = self.nodes.len() as u32;
            let mut cursor = s;
            let mut count = 0;
            for b in &buckets {
                if b.is_empty() {
                    continue;
                }
                self.order[cursor..cursor + b.len()].copy_from_slice(b);
                self.nodes.push(Node {
                    lo: [0.0; D],
                    hi: [0.0; D],
                    start: cursor as u32,
                    end: (cursor + b.len()) as u32,
                    first_child: 0,
                    child_count: 0,
                });
                stack.push((self.nodes.len() - 1, depth + 1));
                cursor += b.len();
                count += 1;
            }
            self.nodes[node].first_child = first_child;
            self.nodes[node].child_count = count;
        }
    }

    /// Squared distance from the (wrapped) point `x` to a node box, minimum image along
    /// periodic axes.
    #[inline]
    fn box_dist2(&self, x: &[f64; D], node: &Node<D>) -> f64 {
        let mut d2 = 0.0;
        for k in 0..D {
            let gap = |p: f64| (node.lo[k] - p).max(p - node.hi[k]).max(0.0);
            let mut g = gap(x[k]);
            if self.periodicity.periodic[k] {
                let l = self.periodicity.length(k).to_f64();
                g = g.min(gap(x[k] + l)).min(gap(x[k] - l));
            }
            d2 += g * g;
        }
        d2
    }

    /// Call `f(j)` for every j ≠ `skip` with |d_ij| ≤ `radius`, for query point `x`.
    pub fn for_each_neighbor<F: FnMut(usize)>(
        &self,
        pos: &[Vector<T, D>],
        x: &Vector<T, D>,
        radius: T,
        skip: usize,
        mut f: F,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let r2 = radius * radius;
        let wx = self.periodicity.wrap(x);
        let mut xf = [0.0; D];
        for k in 0..D {
            xf[k] = wx[k].to_f64();
        }
        let reach = radius.to_f64() * (1.0 + 1e-6) + self.slack;
        let reach2 = reach * reach;
        let mut stack = [0u32; 64 * 8];
        let mut top = 1usize;
        stack[0] = 0;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if self.box_dist2(&xf, node) > reach2 {
                continue;
            }
            if node.child_count == 0 {
                for &j in &self.order[node.start as usize..node.end as usize] {
                    let j = j as usize;
                    if j != skip && self.periodicity.within(x, &pos[j], r2).is_some() {
                        f(j);
                    }
                }
            } else {
                for c in 0..node.child_count {
                    stack[top] = node.first_child + c;
                    top += 1;
                }
            }
        }
    }

    /// Gather search with one radius per particle: j is a neighbour of i when
    /// |d_ij| ≤ `radii[i]` (so the relation need not be symmetric).
    pub fn search_variable(
        &mut self,
        pos: &[Vector<T, D>],
        radii: &[T],
        list: &mut NeighborList,
    ) -> SphResult<()> {
        if radii.len() != pos.len() {
            return Err(SphError::LengthMismatch {
                field: "radii",
                found: radii.len(),
                expected: pos.len(),
            });
        }
        if let Some(i) = radii
            .iter()
            .position(|r| !(*r > T::zero()) || !r.is_finite())
        {
            return Err(SphError::invalid(
                "radii",
                format!(
                    "particle {i}: radius {} must be positive and finite",
                    radii[i]
                ),
            ));
        }
        let rmax = radii.iter().fold(T::zero(), |a, r| a.max(*r));
        check_input(
            pos,
            if pos.is_empty() { T::one() } else { rmax },
            &self.periodicity,
        )?;
        self.build_unchecked(pos);
        let this = &*self;
        list.fill_with(pos.len(), |i, out| {
            this.for_each_neighbor(pos, &pos[i], radii[i], i, |j| out.push(j as u32));
        });
        Ok(())
    }
}

impl<T: Real, const D: usize> NeighborSearch<T, D> for Octree<T, D> {
    fn name(&self) -> &'static str {
        "octree"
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
        let r = self.radius;
        list.fill_with(pos.len(), |i, out| {
            this.for_each_neighbor(pos, &pos[i], r, i, |j| out.push(j as u32));
        });
        Ok(())
    }
}
