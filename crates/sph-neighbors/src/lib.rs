//! Neighbour search for SPH: which particles j lie within the search radius of particle i.
//!
//! Three methods give *identical* neighbour sets, checked against each other by the property
//! tests of this crate:
//! - [`CellLinkedList`]: the lecture's linked-list grid ("implementation and GPUs": the crucial
//!   piece), built by a rayon-parallel counting sort of particles by cell, in 1D, 2D and 3D;
//! - [`Octree`]: an adaptive 2^D-ary tree, which also answers queries with a search radius per
//!   particle;
//! - [`BruteForce`]: all pairs, the reference.
//!
//! # The neighbour relation
//! j ≠ i is a neighbour of i when |d_ij|² ≤ R², **inclusive**, where d_ij = x_i − x_j is the
//! displacement of [`Periodicity::displacement`] (minimum image along periodic axes) computed in
//! the particles' float type, and R the search radius. Every method evaluates exactly this
//! predicate ([`Periodicity::within`]) on the same floats, so their sets agree bit for bit;
//! acceleration structures only ever prune candidates with a conservative margin.
//!
//! The result every consumer can use is a CSR [`NeighborList`] (offsets + indices, neighbours of
//! each particle in ascending index order); the cell list also offers an allocation-free visitor
//! ([`CellLinkedList::for_each_neighbor`]) for fused solver pair loops.
//!
//! ```
//! use sph_neighbors::{CellLinkedList, NeighborList, NeighborSearch, Periodicity};
//! use sph_core::Vector;
//!
//! let pos: Vec<Vector<f64, 2>> = (0..10).map(|i| Vector::<f64, 2>::new(i as f64 * 0.1, 0.0)).collect();
//! let mut cll = CellLinkedList::new(0.1, Periodicity::none());
//! let mut list = NeighborList::new();
//! cll.search(&pos, &mut list).unwrap();
//! // inclusive at the radius: 0.1 away on both sides (up to rounding of i * 0.1)
//! assert!(list.neighbors(5).contains(&4));
//! assert_eq!(list.neighbors(0), &[1]);
//! ```

mod brute;
mod cell_list;
mod list;
mod octree;
mod periodic;
mod visitor;

pub use brute::BruteForce;
pub use cell_list::CellLinkedList;
pub use list::NeighborList;
pub use octree::Octree;
pub use periodic::Periodicity;
pub use visitor::{ListVisitor, NeighborVisitor};

use sph_core::{first_non_finite, Real, SphError, SphResult, Vector};

/// A neighbour-search method: fills a CSR [`NeighborList`] for a set of positions.
///
/// Implementations keep their acceleration structure and scratch buffers between calls, so a
/// solver that searches every step does not reallocate once sizes settle.
pub trait NeighborSearch<T: Real, const D: usize>: Send + Sync {
    /// Name of the method (`cell-list`, `octree`, `brute-force`).
    fn name(&self) -> &'static str;
    /// Search radius R.
    fn radius(&self) -> T;
    /// Periodic directions.
    fn periodicity(&self) -> &Periodicity<T, D>;
    /// Find every neighbour of every particle of `pos` and write them to `list`.
    ///
    /// Errors with [`SphError::NonFinite`] naming the first particle whose position is NaN or
    /// infinite, and with [`SphError::InvalidParameter`] for an unusable radius.
    fn search(&mut self, pos: &[Vector<T, D>], list: &mut NeighborList) -> SphResult<()>;
}

/// Validate positions and radius before any cell or tree index is computed.
pub(crate) fn check_input<T: Real, const D: usize>(
    pos: &[Vector<T, D>],
    radius: T,
    periodicity: &Periodicity<T, D>,
) -> SphResult<()> {
    if !(radius > T::zero()) || !radius.is_finite() {
        return Err(SphError::invalid(
            "radius",
            format!("search radius must be positive and finite, got {radius}"),
        ));
    }
    periodicity.check_radius(radius)?;
    if let Some(i) = first_non_finite(pos) {
        return Err(SphError::NonFinite {
            index: i,
            field: "position",
            value: format!("{:?}", pos[i].as_slice()),
        });
    }
    Ok(())
}
