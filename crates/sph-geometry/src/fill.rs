//! Filling the particle lattice from shapes.

use crate::Shape;
use sph_core::Vector;

/// The particle lattice: points origin + (k + ½) dp for integer k on every axis, the cell
/// centres of a grid of spacing dp whose cell faces lie on origin + k dp (the lattice of
/// `sph_boundary::lattice_box` with origin = the box's lower corner, and of its tank walls).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice<const D: usize> {
    /// A corner of the grid cells.
    pub origin: Vector<f64, D>,
    /// Spacing.
    pub dp: f64,
}

/// Which side of a surface a wall shell lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Inside the closed surface (a solid obstacle, the fluid outside).
    Inside,
    /// Outside the closed surface (a container, the fluid inside).
    Outside,
}

/// A wall particle of a shell: its place and its geometric wall normal in the convention of
/// `sph_core::Particles::normal`: the vector from `x` to the nearest point of the surface, so
/// that its direction points into the fluid and its length is the distance |φ(x)|.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallPoint<const D: usize> {
    /// Position.
    pub x: Vector<f64, D>,
    /// Nearest surface point minus x.
    pub normal: Vector<f64, D>,
}

impl<const D: usize> Lattice<D> {
    /// The lattice of spacing `dp` with cell faces through `origin`.
    pub fn new(origin: Vector<f64, D>, dp: f64) -> Self {
        Self { origin, dp }
    }

    /// The point of index k: origin + (k + ½) dp.
    pub fn point(&self, k: &[i64; D]) -> Vector<f64, D> {
        Vector::<f64, D>::from_fn(|a, _| self.origin[a] + (k[a] as f64 + 0.5) * self.dp)
    }

    /// The index range [lo, hi] (inclusive) of lattice points in the box [min, max], as `f64`
    /// counts per axis so that a runaway dp cannot overflow (zero where the box holds none).
    pub fn index_range(&self, min: &Vector<f64, D>, max: &Vector<f64, D>) -> ([f64; D], [f64; D]) {
        let mut lo = [0.0; D];
        let mut hi = [0.0; D];
        for a in 0..D {
            lo[a] = ((min[a] - self.origin[a]) / self.dp - 0.5).ceil();
            hi[a] = ((max[a] - self.origin[a]) / self.dp - 0.5).floor();
        }
        (lo, hi)
    }

    /// The number of lattice points in the box [min, max] (an upper bound of any fill of a
    /// shape with that bounding box).
    pub fn count_in_box(&self, min: &Vector<f64, D>, max: &Vector<f64, D>) -> f64 {
        let (lo, hi) = self.index_range(min, max);
        (0..D).map(|a| (hi[a] - lo[a] + 1.0).max(0.0)).product()
    }

    /// Visit every lattice point of the box [min, max].
    pub fn for_each_in_box(
        &self,
        min: &Vector<f64, D>,
        max: &Vector<f64, D>,
        mut f: impl FnMut(Vector<f64, D>),
    ) {
        let (lo, hi) = self.index_range(min, max);
        let mut n = [0i64; D];
        for a in 0..D {
            if hi[a] < lo[a] {
                return;
            }
            n[a] = (hi[a] - lo[a]) as i64 + 1;
        }
        let total: i64 = n.iter().product();
        let mut k = [0i64; D];
        for mut idx in 0..total {
            for a in 0..D {
                k[a] = lo[a] as i64 + idx % n[a];
                idx /= n[a];
            }
            f(self.point(&k));
        }
    }

    /// Lattice points strictly inside the shape (φ < 0): a fluid region. A point on the
    /// surface belongs to the wall side, so a fluid fill and a wall shell of the same surface
    /// never share a point.
    pub fn inside(&self, shape: &Shape<D>) -> Vec<Vector<f64, D>> {
        let mut out = Vec::new();
        self.for_each_inside(shape, |x| out.push(x));
        out
    }

    /// Visit the points of [`inside`](Self::inside) in its order, without storing them.
    pub fn for_each_inside(&self, shape: &Shape<D>, mut f: impl FnMut(Vector<f64, D>)) {
        let (min, max) = shape.bounds();
        self.for_each_in_box(&min, &max, |x| {
            if shape.signed_distance(&x) < 0.0 {
                f(x);
            }
        });
    }

    /// Wall particles of a shell of `layers` layers on `side` of the shape's surface: the
    /// lattice points x with 0 ≤ ∓φ(x) ≤ layers·dp (φ ≤ 0 inside, φ ≥ 0 outside), each with
    /// its normal, the nearest surface point minus x (length |φ|; zero for a point exactly on
    /// the surface, which then has no geometric normal). With the fluid on the same lattice on
    /// the other side, the first wall layer lies about dp/2 from the surface (exactly, for faces
    /// on cell faces), as for the tank walls.
    pub fn shell(&self, shape: &Shape<D>, layers: usize, side: Side) -> Vec<WallPoint<D>> {
        let pad = layers as f64 * self.dp;
        let (mut min, mut max) = shape.bounds();
        if side == Side::Outside {
            min.add_scalar_mut(-pad);
            max.add_scalar_mut(pad);
        }
        let mut out = Vec::new();
        self.for_each_in_box(&min, &max, |x| {
            let c = shape.closest(&x);
            let d = match side {
                Side::Inside => -c.distance,
                Side::Outside => c.distance,
            };
            if (0.0..=pad).contains(&d) {
                out.push(WallPoint {
                    x,
                    normal: c.point - x,
                });
            }
        });
        out
    }
}
