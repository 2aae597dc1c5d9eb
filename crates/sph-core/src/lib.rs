//! Core types of the SPH toolkit: the float abstraction [`Real`], dimension-generic vectors
//! ([`Vector`]), structure-of-arrays particle storage ([`Particles`] with the borrowed views
//! [`ParticlesRef`] / [`ParticlesMut`]) and the typed error [`SphError`].
//!
//! Every other crate of the workspace depends on this one and on nothing higher. Dimension is a
//! const generic `D` (1, 2 or 3) and the float type `T` is `f32` or `f64`, so a solver is written
//! once and instantiated for every case:
//!
//! ```
//! use sph_core::{Particles, ParticleKind, Vector};
//!
//! // A 2 x 2 block of water particles at spacing dp = 0.1 m, in f64 and 2D.
//! let dp = 0.1_f64;
//! let mut p = Particles::<f64, 2>::with_capacity(4);
//! for i in 0..2 {
//!     for j in 0..2 {
//!         let x = Vector::<f64, 2>::new(i as f64 * dp, j as f64 * dp);
//!         p.push(x, Vector::zeros(), 1000.0, 1000.0 * dp * dp, ParticleKind::Fluid);
//!     }
//! }
//! assert_eq!(p.len(), 4);
//! assert_eq!(p.count(ParticleKind::Fluid), 4);
//! p.check_finite().unwrap();
//! let view = p.as_ref();
//! assert_eq!(view.pos[3], Vector::<f64, 2>::new(0.1, 0.1));
//! ```

mod error;
mod particles;
mod real;

pub use error::{SphError, SphResult};
pub use particles::{
    retain_by_mask, ParticleKind, Particles, ParticlesMut, ParticlesRef, PermuteScratch,
};
pub use real::Real;

/// A `D`-dimensional column vector of `T` (nalgebra's statically sized vector).
pub type Vector<T, const D: usize> = nalgebra::SVector<T, D>;

/// A `D × D` matrix of `T` (used for renormalisation matrices and tensors).
pub type Matrix<T, const D: usize> = nalgebra::SMatrix<T, D, D>;

/// An axis-aligned box `[min, max]` in `D` dimensions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb<T: Real, const D: usize> {
    /// Lower corner.
    pub min: Vector<T, D>,
    /// Upper corner.
    pub max: Vector<T, D>,
}

impl<T: Real, const D: usize> Aabb<T, D> {
    /// A box from its two corners.
    pub fn new(min: Vector<T, D>, max: Vector<T, D>) -> Self {
        Self { min, max }
    }

    /// Whether `x` lies inside the closed box.
    pub fn contains(&self, x: &Vector<T, D>) -> bool {
        (0..D).all(|k| x[k] >= self.min[k] && x[k] <= self.max[k])
    }

    /// Edge lengths `max − min`.
    pub fn extent(&self) -> Vector<T, D> {
        self.max - self.min
    }

    /// The smallest box holding every point of `points`, or `None` for an empty slice.
    pub fn from_points(points: &[Vector<T, D>]) -> Option<Self> {
        let first = points.first()?;
        let mut b = Self::new(*first, *first);
        for x in points {
            for k in 0..D {
                b.min[k] = b.min[k].min(x[k]);
                b.max[k] = b.max[k].max(x[k]);
            }
        }
        Some(b)
    }
}

/// The position of the first particle whose coordinates are not all finite, if any.
///
/// Every neighbour search and the solver call this before they index cells, so that a NaN or an
/// infinity becomes [`SphError::NonFinite`] naming the particle instead of a panic.
pub fn first_non_finite<T: Real, const D: usize>(points: &[Vector<T, D>]) -> Option<usize> {
    points.iter().position(|x| x.iter().any(|c| !c.is_finite()))
}
