//! SPH boundary models behind one seam, and the wall geometry they are built from.
//!
//! Wall particles live in the same [`Particles`](sph_core::Particles) arrays as the fluid, with
//! [`ParticleKind::Boundary`](sph_core::ParticleKind); a [`BoundaryModel`] says what the solver
//! does with them. [`Dbc`] is the dynamic boundary condition of the lecture ("BC: dynamic
//! boundary conditions"; Crespo, Gómez-Gesteira & Dalrymple 2007): wall particles stay where
//! they are, their density evolves by the continuity equation from the fluid around them, and
//! the pressure it gives repels approaching fluid.
//!
//! ```
//! use sph_boundary::{lattice_box, tank_walls, BoundaryModel, Dbc};
//! use sph_core::Vector;
//!
//! // A 1 m × 0.5 m open tank with two wall layers at dp = 0.1 m, and a block of fluid inside.
//! let walls = tank_walls(Vector::<f64, 2>::new(0.0, 0.0), Vector::<f64, 2>::new(1.0, 0.5), 0.1, 2);
//! let fluid = lattice_box(Vector::<f64, 2>::new(0.0, 0.0), Vector::<f64, 2>::new(0.3, 0.3), 0.1);
//! assert_eq!(fluid.len(), 9);
//! assert!(walls.iter().all(|w| w.x <= 0.0 || w.x >= 1.0 || w.y <= 0.0));
//! assert!(Dbc.evolves_wall_density());
//! assert_eq!(Dbc.correct_wall_density(990.0, 1000.0), 1000.0);
//! ```

use sph_core::{Real, Vector};

/// What the solver does with wall particles.
pub trait BoundaryModel: Copy + Send + Sync + std::fmt::Debug {
    /// Scene-file name (`dbc`, …).
    const NAME: &'static str;
    /// Whether wall particles evolve their density by continuity (DBC, mDBC).
    fn evolves_wall_density(&self) -> bool;
    /// Correction applied to a wall density after each update.
    fn correct_wall_density<T: Real>(&self, rho: T, rho0: T) -> T;
}

/// Dynamic boundary conditions: fixed wall particles, density by continuity, clamped at ρ0
/// from below so that walls never attract fluid (negative pressure) — as DualSPHysics does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Dbc;

impl BoundaryModel for Dbc {
    const NAME: &'static str = "dbc";
    fn evolves_wall_density(&self) -> bool {
        true
    }
    #[inline(always)]
    fn correct_wall_density<T: Real>(&self, rho: T, rho0: T) -> T {
        rho.max(rho0)
    }
}

/// Points of a lattice of spacing `dp` filling the box [min, max]: cell centres
/// min + (k + ½) dp for every k with the whole cell inside the box.
pub fn lattice_box<T: Real, const D: usize>(
    min: Vector<T, D>,
    max: Vector<T, D>,
    dp: T,
) -> Vec<Vector<T, D>> {
    let mut counts = [0usize; D];
    for k in 0..D {
        let n = ((max[k] - min[k]) / dp + T::lit(1e-9)).floor().to_f64();
        counts[k] = if n > 0.0 { n as usize } else { 0 };
    }
    let total: usize = counts.iter().product();
    let mut out = Vec::with_capacity(total);
    for mut idx in 0..total {
        let mut x = Vector::<T, D>::zeros();
        for k in 0..D {
            let c = idx % counts[k];
            idx /= counts[k];
            x[k] = min[k] + (T::lit(c as f64) + T::lit(0.5)) * dp;
        }
        out.push(x);
    }
    out
}

/// Wall particles of an open-topped tank whose inner faces are the box [min, max] (the top face,
/// along the last axis, is open): `layers` layers at spacing `dp`, the first layer a distance dp/2
/// outside the faces, so that the wall surface lies midway between fluid and wall particles.
pub fn tank_walls<T: Real, const D: usize>(
    min: Vector<T, D>,
    max: Vector<T, D>,
    dp: T,
    layers: usize,
) -> Vec<Vector<T, D>> {
    let pad = dp * T::lit(layers as f64);
    let mut outer_min = min;
    let mut outer_max = max;
    for k in 0..D {
        outer_min[k] -= pad;
        if k + 1 < D {
            outer_max[k] += pad;
        }
    }
    lattice_box(outer_min, outer_max, dp)
        .into_iter()
        .filter(|x| (0..D).any(|k| x[k] < min[k] || (k + 1 < D && x[k] > max[k])))
        .collect()
}

/// Geometric wall normal of a particle at `x` outside the fluid region [min, max]: the vector
/// from `x` to the nearest point of that region (see [`Particles::normal`](sph_core::Particles)),
/// i.e. the box clamp of `x` minus `x`. Below a flat face it is the face normal scaled by the
/// distance to the face; beyond an edge or corner it points to the edge, the direction of the
/// bisector for a particle on the diagonal. `open_top` leaves the last axis unbounded above
/// (an open tank). Zero for a point inside the region.
pub fn box_wall_normal<T: Real, const D: usize>(
    x: &Vector<T, D>,
    min: &Vector<T, D>,
    max: &Vector<T, D>,
    open_top: bool,
) -> Vector<T, D> {
    let mut n = Vector::<T, D>::zeros();
    for k in 0..D {
        let hi = if open_top && k + 1 == D {
            x[k].max(max[k])
        } else {
            max[k]
        };
        n[k] = x[k].max(min[k]).min(hi) - x[k];
    }
    n
}

/// The normals of [`tank_walls`] particles: [`box_wall_normal`] to the open-topped inner box.
pub fn tank_wall_normal<T: Real, const D: usize>(
    x: &Vector<T, D>,
    min: &Vector<T, D>,
    max: &Vector<T, D>,
) -> Vector<T, D> {
    box_wall_normal(x, min, max, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tank_counts() {
        // 2D tank 1 × 1 at dp 0.1, one layer: bottom row 12 (incl. corners) + 2 × 10 sides
        let w = tank_walls(
            Vector::<f64, 2>::zeros(),
            Vector::<f64, 2>::new(1.0, 1.0),
            0.1,
            1,
        );
        assert_eq!(w.len(), 12 + 20);
        let w3 = tank_walls(
            Vector::<f64, 3>::zeros(),
            Vector::<f64, 3>::new(1.0, 1.0, 1.0),
            0.25,
            1,
        );
        // 6×6 bottom + 4 side walls of 4 high: 6·6 + (6·6 − 4·4)·4
        assert_eq!(w3.len(), 36 + 20 * 4);
        assert!(lattice_box(
            Vector::<f64, 2>::zeros(),
            Vector::<f64, 2>::new(-1.0, 1.0),
            0.1
        )
        .is_empty());
    }

    #[test]
    fn tank_normals_point_to_the_inner_faces() {
        type V2 = Vector<f64, 2>;
        let (lo, hi) = (V2::zeros(), V2::new(1.0, 1.0));
        let w = tank_walls(lo, hi, 0.1, 3);
        for x in &w {
            let n = tank_wall_normal(x, &lo, &hi);
            // the nearest inner-face point lies on the face, and the particle at most 3 layers
            // (plus the corner diagonal) away
            let foot = x + n;
            assert!(
                n.norm() > 0.0 && n.norm() <= 0.25 * 2f64.sqrt() + 1e-12,
                "{x:?}"
            );
            assert!(foot.x >= 0.0 && foot.x <= 1.0 && foot.y >= 0.0, "{x:?}");
        }
        // the floor layers point straight up, by their depth below y = 0
        let n = tank_wall_normal(&V2::new(0.45, -0.15), &lo, &hi);
        assert!((n - V2::new(0.0, 0.15)).norm() < 1e-12);
        // a side wall above the rim of the open top points sideways only
        let n = tank_wall_normal(&V2::new(1.05, 2.0), &lo, &hi);
        assert!((n - V2::new(-0.05, 0.0)).norm() < 1e-12);
        // a corner particle on the diagonal points along the bisector
        let n = tank_wall_normal(&V2::new(-0.05, -0.05), &lo, &hi);
        assert!((n - V2::new(0.05, 0.05)).norm() < 1e-12);
        // a closed box clamps the top too
        let n = box_wall_normal(&V2::new(0.5, 1.25), &lo, &hi, false);
        assert!((n - V2::new(0.0, -0.25)).norm() < 1e-12);
    }
}
