//! All-pairs reference search.

use crate::{check_input, NeighborList, NeighborSearch, Periodicity};
use sph_core::{Real, SphError, SphResult, Vector};

/// O(N²) search over all pairs: the reference the other methods are tested against.
#[derive(Clone, Debug)]
pub struct BruteForce<T: Real, const D: usize> {
    radius: T,
    periodicity: Periodicity<T, D>,
}

impl<T: Real, const D: usize> BruteForce<T, D> {
    /// A brute-force search with radius `radius`.
    pub fn new(radius: T, periodicity: Periodicity<T, D>) -> Self {
        Self {
            radius,
            periodicity,
        }
    }

    /// Gather search with one radius per particle: j is a neighbour of i when |d_ij| ≤ `radii[i]`.
    pub fn search_variable(
        &self,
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
        let rmax = radii.iter().fold(T::zero(), |a, r| a.max(*r));
        check_input(
            pos,
            if pos.is_empty() { T::one() } else { rmax },
            &self.periodicity,
        )?;
        let p = &self.periodicity;
        list.fill_with(pos.len(), |i, out| {
            let r2 = radii[i] * radii[i];
            for (j, xj) in pos.iter().enumerate() {
                if j != i && p.within(&pos[i], xj, r2).is_some() {
                    out.push(j as u32);
                }
            }
        });
        Ok(())
    }
}

impl<T: Real, const D: usize> NeighborSearch<T, D> for BruteForce<T, D> {
    fn name(&self) -> &'static str {
        "brute-force"
    }
    fn radius(&self) -> T {
        self.radius
    }
    fn periodicity(&self) -> &Periodicity<T, D> {
        &self.periodicity
    }
    fn search(&mut self, pos: &[Vector<T, D>], list: &mut NeighborList) -> SphResult<()> {
        check_input(pos, self.radius, &self.periodicity)?;
        let r2 = self.radius * self.radius;
        let p = &self.periodicity;
        list.fill_with(pos.len(), |i, out| {
            for (j, xj) in pos.iter().enumerate() {
                if j != i && p.within(&pos[i], xj, r2).is_some() {
                    out.push(j as u32);
                }
            }
        });
        Ok(())
    }
}
