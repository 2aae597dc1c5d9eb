//! Discrete SPH operators: interpolation, gradients, divergence, the q-form pressure gradient,
//! the Morris Laplacian, kernel corrections (renormalisation, Shepard, first-order MLS),
//! δ-SPH density diffusion and Fickian particle shifting.
//!
//! Formulas follow the lecture notes the project is designed on (cited as "lecture", with the
//! slide title) and the papers named in each item's documentation.
//!
//! # Structure
//! - [`pair`]: the per-pair terms as small `#[inline]` functions (q-form coefficient, Morris
//!   weight, ψ_ij of the density-diffusion variants, the renormalisation moment, …). A solver
//!   with its own fused pair loop calls these instead of repeating formulas.
//! - [`support`]: the sums over one particle's support that several corrections share (Shepard
//!   sum, ∇C, moment matrices, raw ∇ρ and ∇v), accumulated once per neighbour pass, and what is
//!   derived from them: the kernel corrections L_i, the renormalised gradients and the Fickian
//!   shift with its Taylor correction.
//! - [`MlsMoments`]: the first-order MLS fit of a scalar and a vector field around a point
//!   (at particles, probes, mDBC ghost nodes and open-boundary mirror nodes).
//! - [`Operators`]: the same terms summed over the neighbours, one rayon-parallel pass over the
//!   particles per call, writing into caller-provided output slices (no allocation per call).
//!   Neighbours come from any [`NeighborVisitor`](sph_neighbors::NeighborVisitor): the
//!   [`CellLinkedList`](sph_neighbors::CellLinkedList) visits them in place, and
//!   [`ListVisitor`](sph_neighbors::ListVisitor) turns any
//!   [`NeighborSearch`](sph_neighbors::NeighborSearch) (octree, brute force, a GPU grid) into
//!   one; probes ([`mls_at_probes`]) use its point queries.
//! - [`Scalars`]: a per-particle scalar input given as a slice, a constant ([`Uniform`]) or
//!   m_j/ρ_j ([`MassDensity`]), so volumes and viscosities need no temporary array.
//!
//! # Who uses what
//! The solver (`sph-solver`) accumulates [`SupportSums`] for its kernel corrections (Shepard,
//! MLS: [`Renormalization::from_moment`] of [`pair::renormalization_moment`]), the renormalised
//! gradients of Antuono's δ-SPH and MUSCL, and Fickian shifting
//! ([`SupportSums::fickian_shift_corrected`], the per-particle step of
//! [`Operators::fickian_shift`]); its mDBC ghost nodes and open-boundary mirror nodes use
//! [`MlsMoments`] (as `sph_boundary::GhostMoments`). Through `sph-schemes` its pair loop uses
//! the ψ_ij of [`pair::psi_molteni`], [`pair::psi_fourtakas`] and [`pair::psi_antuono`], and
//! the Morris and q-form pair terms. The [`Operators`] sums are built from the same functions;
//! they serve tests, the convergence study (`docs/operators.md`) and users who want a whole
//! field at once.
//!
//! # Conventions
//! x_ij = x_i − x_j (minimum image), r = |x_ij|, W_ij = W(r, h), and
//! ∇_i W_ij = −x_ij F(r) with F ≥ 0 (lecture, "2nd order derivatives";
//! [`ScaledKernel::f`](sph_kernels::ScaledKernel::f)). Interpolations include the self term
//! j = i (W(0) V_i); derivative sums do not need it (it is zero).
//!
//! ```
//! use sph_core::Vector;
//! use sph_kernels::{ScaledKernel, WendlandC2};
//! use sph_neighbors::{CellLinkedList, NeighborVisitor, Periodicity};
//! use sph_operators::{Operators, Uniform};
//!
//! // 20 x 20 lattice, dx = 0.05, h = 1.3 dx
//! let dx = 0.05_f64;
//! let pos: Vec<Vector<f64, 2>> = (0..400)
//!     .map(|k| Vector::<f64, 2>::new((k % 20) as f64 * dx, (k / 20) as f64 * dx))
//!     .collect();
//! let kernel = ScaledKernel::<WendlandC2, f64, 2>::new(1.3 * dx);
//! let mut cells = CellLinkedList::new(kernel.radius(), Periodicity::none());
//! cells.rebuild(&pos).unwrap();
//! let ops = Operators::new(kernel, &cells, &pos);
//!
//! // symmetric gradient of f = 3 + 2x − y at an interior particle: exact up to the lattice
//! // quadrature error of Wendland C2 at h/dx = 1.3 (≈ 2.6 %, see docs/operators.md)
//! let f: Vec<f64> = pos.iter().map(|x| 3.0 + 2.0 * x.x - x.y).collect();
//! let mut g = vec![Vector::zeros(); pos.len()];
//! ops.gradient_difference(Uniform(dx * dx), &f, &mut g).unwrap();
//! let i = 10 * 20 + 10;
//! assert!((g[i] - Vector::<f64, 2>::new(2.0, -1.0)).norm() < 0.03 * 5f64.sqrt());
//! ```

mod corrections;
mod diffusion;
mod linalg;
mod mls;
mod operators;
pub mod pair;
mod shifting;
pub mod support;

pub use corrections::{mls_at_probes, Renormalization, RenormalizationConfig};
pub use diffusion::DensityDiffusion;
pub use linalg::{min_symmetric_eigenvalue, try_inverse_conditioned};
pub use mls::{MlsFit, MlsMoments, MlsStatus};
pub use operators::{Operators, QForm};
pub use pair::Hydrostatic;
pub use shifting::{max_fluid_speed, FickianShift, SHIFT_REQUEST};
pub use support::{
    Shift, SupportPair, SupportRequest, SupportSums, SurfaceShifting, TRUNCATED_SUPPORT,
};

use sph_core::{Real, SphError, SphResult, Vector};
use std::ops::{Add, AddAssign, Mul, Sub};

/// A value a field can take at a particle: a scalar `T` or a vector `Vector<T, D>`.
///
/// Interpolation and the Laplacian are written once for both.
pub trait FieldValue<T: Real>:
    Copy + Send + Sync + Add<Output = Self> + Sub<Output = Self> + Mul<T, Output = Self> + AddAssign
{
    /// The additive zero.
    fn zero() -> Self;
}

impl<T: Real> FieldValue<T> for T {
    #[inline(always)]
    fn zero() -> Self {
        T::zero()
    }
}

impl<T: Real, const D: usize> FieldValue<T> for Vector<T, D> {
    #[inline(always)]
    fn zero() -> Self {
        Vector::zeros()
    }
}

/// A per-particle scalar input (volume, viscosity, …) read as `get(j)`.
///
/// Implemented for a slice (one value per particle), for [`Uniform`] (one value for all) and
/// for [`MassDensity`] (V_j = m_j/ρ_j computed on the fly, the lecture's ΔV_j = m_j/ρ_j).
pub trait Scalars<T: Real>: Copy + Send + Sync {
    /// The value at particle `j`.
    fn get(&self, j: usize) -> T;
    /// Number of entries, or `None` for a constant.
    fn len(&self) -> Option<usize>;
    /// Whether the source has a length of zero (a constant is never empty).
    fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }
}

impl<T: Real> Scalars<T> for &[T] {
    #[inline(always)]
    fn get(&self, j: usize) -> T {
        self[j]
    }
    fn len(&self) -> Option<usize> {
        Some(<[T]>::len(self))
    }
}

/// The same value for every particle (e.g. V = dx^D on a lattice, or a constant viscosity).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uniform<T>(pub T);

impl<T: Real> Scalars<T> for Uniform<T> {
    #[inline(always)]
    fn get(&self, _: usize) -> T {
        self.0
    }
    fn len(&self) -> Option<usize> {
        None
    }
}

/// Particle volumes V_j = m_j / ρ_j from mass and density arrays.
#[derive(Clone, Copy, Debug)]
pub struct MassDensity<'a, T> {
    /// Masses m_j.
    pub mass: &'a [T],
    /// Densities ρ_j.
    pub rho: &'a [T],
}

impl<T: Real> Scalars<T> for MassDensity<'_, T> {
    #[inline(always)]
    fn get(&self, j: usize) -> T {
        self.mass[j] / self.rho[j]
    }
    fn len(&self) -> Option<usize> {
        Some(self.mass.len().min(self.rho.len()))
    }
}

/// Error unless `found == expected`.
pub(crate) fn check_len(field: &'static str, found: usize, expected: usize) -> SphResult<()> {
    if found == expected {
        Ok(())
    } else {
        Err(SphError::LengthMismatch {
            field,
            found,
            expected,
        })
    }
}

/// Error unless a [`Scalars`] source has `expected` entries (constants always pass).
pub(crate) fn check_scalars<T: Real, S: Scalars<T>>(
    field: &'static str,
    s: &S,
    expected: usize,
) -> SphResult<()> {
    match s.len() {
        Some(n) => check_len(field, n, expected),
        None => Ok(()),
    }
}
