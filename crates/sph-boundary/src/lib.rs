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

mod open;
pub use open::{GhostFit, OpenBoundary, OpenEvent, OpenKind, OpenPressure, OpenVelocity};

/// What the solver does with wall particles.
pub trait BoundaryModel: Copy + Send + Sync + std::fmt::Debug {
    /// Scene-file name of the type (`dbc`, `mdbc`; `any` for the run-time choice).
    const NAME: &'static str;
    /// Scene-file name of this model.
    fn name(&self) -> &'static str {
        Self::NAME
    }
    /// Whether wall particles evolve their density by continuity (DBC).
    fn evolves_wall_density(&self) -> bool;
    /// Correction applied to a wall density after each update.
    fn correct_wall_density<T: Real>(&self, rho: T, rho0: T) -> T;
    /// For models that take the wall state from the fluid at ghost nodes (mDBC): the
    /// determinant threshold of the first-order extrapolation ([`GhostMoments::extrapolate`]).
    /// `None` (the default): no ghost nodes.
    fn ghost_nodes(&self) -> Option<f64> {
        None
    }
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

/// Modified dynamic boundary conditions (English, Domínguez, Vacondio, Crespo, Stansby, Lind,
/// Chiapponi & Gómez-Gesteira 2021, Comp. Part. Mech. 9:1; lecture, "mDBC"). Each wall particle
/// w has a ghost node x_g = x_w + 2 n_w, its mirror image across the wall surface
/// ([`Particles::normal`](sph_core::Particles) n_w is the vector from x_w to the surface). Before
/// every force evaluation the fluid around x_g gives ρ_g and ∇ρ_g by a first-order
/// kernel-corrected (MLS) fit, and the wall takes ρ_w = ρ_g + (x_w − x_g)·∇ρ_g
/// ([`GhostMoments`]) and, for slip conditions, the mirror of the ghost-node velocity v_g; where the fit's matrix is near-singular (a ghost node near the free
/// surface or a corner) the zeroth-order Shepard value ρ_g = Σ m_j W / Σ V_j W is used, and
/// with no fluid around the ghost the wall rests at ρ0. Wall densities are clamped at ρ0 from
/// below, as for [`Dbc`], so that walls never pull the fluid. Velocities at the ghost node give
/// the free- or no-slip wall velocity (the solver's wall-velocity option).
///
/// Compared with DBC the wall surface is where the geometry puts it (half a spacing outside the
/// last fluid row) rather than somewhere within a smoothing length of the wall particles, and
/// the wall pressure is the fluid's, extrapolated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mdbc {
    /// Below this |det| of the first-order system the extrapolation falls back to Shepard
    /// (DualSPHysics uses 10⁻³; the matrix is dimensionless, ≈ 1 in a full support).
    pub threshold: f64,
}

impl Default for Mdbc {
    fn default() -> Self {
        Self { threshold: 1e-3 }
    }
}

impl BoundaryModel for Mdbc {
    const NAME: &'static str = "mdbc";
    fn evolves_wall_density(&self) -> bool {
        false
    }
    #[inline(always)]
    fn correct_wall_density<T: Real>(&self, rho: T, rho0: T) -> T {
        rho.max(rho0)
    }
    fn ghost_nodes(&self) -> Option<f64> {
        Some(self.threshold)
    }
}

/// A boundary model chosen at run time (scene key `boundary`). The solver asks the model only
/// once per pass, never per pair, so one solver type serves both without a cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyBoundary {
    /// [`Dbc`].
    Dbc(Dbc),
    /// [`Mdbc`].
    Mdbc(Mdbc),
}

impl From<Dbc> for AnyBoundary {
    fn from(b: Dbc) -> Self {
        Self::Dbc(b)
    }
}

impl From<Mdbc> for AnyBoundary {
    fn from(b: Mdbc) -> Self {
        Self::Mdbc(b)
    }
}

impl BoundaryModel for AnyBoundary {
    const NAME: &'static str = "any";
    fn name(&self) -> &'static str {
        match self {
            Self::Dbc(b) => b.name(),
            Self::Mdbc(b) => b.name(),
        }
    }
    fn evolves_wall_density(&self) -> bool {
        match self {
            Self::Dbc(b) => b.evolves_wall_density(),
            Self::Mdbc(b) => b.evolves_wall_density(),
        }
    }
    #[inline(always)]
    fn correct_wall_density<T: Real>(&self, rho: T, rho0: T) -> T {
        match self {
            Self::Dbc(b) => b.correct_wall_density(rho, rho0),
            Self::Mdbc(b) => b.correct_wall_density(rho, rho0),
        }
    }
    fn ghost_nodes(&self) -> Option<f64> {
        match self {
            Self::Dbc(b) => b.ghost_nodes(),
            Self::Mdbc(b) => b.ghost_nodes(),
        }
    }
}

/// The first-order fit of mDBC at a ghost node x_g (English et al. 2021, eq. 12): the sums
/// over the fluid particles j around it, `add(V_j, m_j, &v_j, W_gj, &∇_gW_gj, &(x_j − x_g))`,
/// then [`extrapolate`](sph_operators::MlsMoments::extrapolate) (ρ at the wall particle, v at
/// the ghost node) or [`fit`](sph_operators::MlsMoments::fit) ([`GhostFit`]). It is the
/// workspace's one first-order MLS fit, [`sph_operators::MlsMoments`], under its mDBC name.
pub use sph_operators::MlsMoments as GhostMoments;

/// Points of a lattice of spacing `dp` filling the box [min, max]: cell centres
/// min + (k + ½) dp for every k with the whole cell inside the box.
pub fn lattice_box<T: Real, const D: usize>(
    min: Vector<T, D>,
    max: Vector<T, D>,
    dp: T,
) -> Vec<Vector<T, D>> {
    let mut out = Vec::new();
    for_each_lattice_box(min, max, dp, |x| out.push(x));
    out
}

/// Visit the points of [`lattice_box`] in its order, without storing them (a rank of a split
/// run keeps only its share of a large block).
pub fn for_each_lattice_box<T: Real, const D: usize>(
    min: Vector<T, D>,
    max: Vector<T, D>,
    dp: T,
    mut f: impl FnMut(Vector<T, D>),
) {
    let mut counts = [0usize; D];
    for k in 0..D {
        let n = ((max[k] - min[k]) / dp + T::lit(1e-9)).floor().to_f64();
        counts[k] = if n > 0.0 { n as usize } else { 0 };
    }
    let total: usize = counts.iter().product();
    for mut idx in 0..total {
        let mut x = Vector::<T, D>::zeros();
        for k in 0..D {
            let c = idx % counts[k];
            idx /= counts[k];
            x[k] = min[k] + (T::lit(c as f64) + T::lit(0.5)) * dp;
        }
        f(x);
    }
}

/// Wall particles of an open-topped tank whose inner faces are the box [min, max] (the top face,
/// along the last axis, is open): `layers` layers at spacing `dp`, the first layer a distance dp/2
/// outside the faces, so that the wall surface lies midway between fluid and wall particles.
///
/// Along each axis the coordinates are min − (j + ½) dp (the lower walls), min + (c + ½) dp
/// inside, and max + (j + ½) dp (the upper walls, none along the last axis), and the particles
/// are the points of that product grid outside the inner box. Where the box is a whole number
/// of spacings long the three sets are one lattice, min − layers·dp + (c + ½) dp; where it is
/// not, the upper walls still sit at max + (j + ½) dp, so no wall is lost and none is closer
/// to its face than dp/2 (a single lattice through the lower walls would miss the upper ones).
pub fn tank_walls<T: Real, const D: usize>(
    min: Vector<T, D>,
    max: Vector<T, D>,
    dp: T,
    layers: usize,
) -> Vec<Vector<T, D>> {
    let pad = dp * T::lit(layers as f64);
    let half = T::lit(0.5);
    let axes: Vec<Vec<T>> = (0..D)
        .map(|k| {
            let lo = min[k] - pad;
            let n = ((max[k] - min[k]) / dp + T::lit(1e-9)).floor().to_f64();
            let n = if n > 0.0 { n as usize } else { 0 };
            let mut c: Vec<T> = (0..layers + n)
                .map(|c| lo + (T::lit(c as f64) + half) * dp)
                .collect();
            if k + 1 < D {
                let whole = (T::lit(n as f64) * dp - (max[k] - min[k])).abs() <= T::lit(1e-9) * dp;
                c.extend((0..layers).map(|j| {
                    if whole {
                        lo + (T::lit((layers + n + j) as f64) + half) * dp
                    } else {
                        max[k] + (T::lit(j as f64) + half) * dp
                    }
                }));
            }
            c
        })
        .collect();
    let total: usize = axes.iter().map(Vec::len).product();
    let mut out = Vec::new();
    for mut idx in 0..total {
        let mut x = Vector::<T, D>::zeros();
        for k in 0..D {
            let c = idx % axes[k].len();
            idx /= axes[k].len();
            x[k] = axes[k][c];
        }
        if (0..D).any(|k| x[k] < min[k] || (k + 1 < D && x[k] > max[k])) {
            out.push(x);
        }
    }
    out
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

    /// A tank that is not a whole number of spacings long keeps every wall, each layer
    /// (j + ½) dp outside its face (DualSPHysics' building case: 0.67 m = 78.8 dp wide, whose
    /// far wall a single lattice through the near walls missed).
    #[test]
    fn tank_walls_of_a_fractional_size_sit_half_a_spacing_outside_each_face() {
        let dp = 0.0085;
        let (lo, hi) = (
            Vector::<f64, 3>::zeros(),
            Vector::<f64, 3>::new(1.6, 0.67, 0.4),
        );
        for layers in [1, 3] {
            let w = tank_walls(lo, hi, dp, layers);
            // per axis: layers + ⌊size/dp⌋ (+ layers below the open top): the count of the
            // padded box less the inner one, as the scene's particle estimate counts it
            let n = [188usize, 78, 47];
            let outer: usize = (0..3)
                .map(|k| n[k] + layers + if k < 2 { layers } else { 0 })
                .product();
            assert_eq!(
                w.len(),
                outer - n.iter().product::<usize>(),
                "layers {layers}"
            );
            for k in 0..2 {
                // the upper walls along x and y: layer j at max + (j + ½) dp
                for j in 0..layers {
                    let at = hi[k] + (j as f64 + 0.5) * dp;
                    assert!(
                        w.iter().any(|x| (x[k] - at).abs() < 1e-12),
                        "axis {k}: no wall layer {j} at {at}"
                    );
                }
                let nearest = w
                    .iter()
                    .filter(|x| x[k] > hi[k])
                    .map(|x| x[k] - hi[k])
                    .fold(f64::INFINITY, f64::min);
                assert!((nearest - 0.5 * dp).abs() < 1e-12, "axis {k}: {nearest}");
            }
        }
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

    #[test]
    fn ghost_fit_reproduces_linear_fields_and_falls_back_to_shepard() {
        use sph_core::Matrix;
        use sph_operators::MlsStatus;
        type V2 = Vector<f64, 2>;
        // Wendland C2 in 2D at h = 0.13, fluid on a lattice above y = 0 (spacing 0.1, unit
        // "volume" 0.01), ghost node at y = 0.05 above the wall particle at y = −0.05
        let h = 0.13;
        let alpha = 7.0 / (4.0 * std::f64::consts::PI * h * h);
        let w = |r: f64| {
            let q = r / h;
            if q < 2.0 {
                alpha * (1.0 - q / 2.0).powi(4) * (2.0 * q + 1.0)
            } else {
                0.0
            }
        };
        // (dW/dr)/r = −5 α (1 − q/2)³ / h²
        let f = |r: f64| {
            let q = r / h;
            if q < 2.0 {
                -5.0 * alpha * (1.0 - q / 2.0).powi(3) / (h * h)
            } else {
                0.0
            }
        };
        let rho = |x: &V2| 1000.0 + 3.0 * x.x - 7.0 * x.y;
        let vel = |x: &V2| V2::new(1.0 + 2.0 * x.y, -x.x);
        let fluid = lattice_box(V2::new(0.0, 0.0), V2::new(1.0, 0.6), 0.1);
        let x_w = V2::new(0.45, -0.05);
        let x_g = V2::new(0.45, 0.05);
        let mut g = GhostMoments::<f64, 2>::default();
        for x in &fluid {
            let d = x_g - x;
            let r = d.norm();
            let vol = 0.01;
            g.add(vol, vol * rho(x), &vel(x), w(r), &(d * f(r)), &(x - x_g));
        }
        // the truncated support (no fluid below y = 0) does not matter to a first-order fit:
        // ρ extrapolated to the wall particle, v at the ghost node, both exact
        let (r_w, v_g) = g.extrapolate(&(x_w - x_g), 1e-3).unwrap();
        assert!((r_w - rho(&x_w)).abs() < 1e-9, "{r_w} vs {}", rho(&x_w));
        assert!((v_g - vel(&x_g)).norm() < 1e-12, "{v_g:?}");
        // and the gradients of the fit: ∇ρ = (3, −7), ∇v = [[0, 2], [−1, 0]] (rows ∇v_a), so
        // that the open boundaries' first-order extrapolation of velocity is exact too
        let fit = g.fit(1e-3).unwrap();
        assert_eq!(fit.status, MlsStatus::Linear);
        assert!((fit.grad_rho - V2::new(3.0, -7.0)).norm() < 1e-8, "{fit:?}");
        let gv = Matrix::<f64, 2>::new(0.0, 2.0, -1.0, 0.0);
        assert!((fit.grad_vel - gv).norm() < 1e-10, "{:?}", fit.grad_vel);
        // one fluid particle only: the system is singular, Shepard gives its own values
        let mut one = GhostMoments::<f64, 2>::default();
        let x = V2::new(0.5, 0.1);
        let d = x_g - x;
        one.add(
            0.01,
            0.01 * rho(&x),
            &vel(&x),
            w(d.norm()),
            &(d * f(d.norm())),
            &(x - x_g),
        );
        assert_eq!(one.fit(1e-3).unwrap().status, MlsStatus::Shepard);
        let (r1, v1) = one.extrapolate(&(x_w - x_g), 1e-3).unwrap();
        assert!((r1 - rho(&x)).abs() < 1e-9 && (v1 - vel(&x)).norm() < 1e-12);
        // nothing around the ghost node
        assert!(GhostMoments::<f64, 2>::default()
            .extrapolate(&(x_w - x_g), 1e-3)
            .is_none());
        assert_eq!(AnyBoundary::Mdbc(Mdbc::default()).name(), "mdbc");
        assert!(!Mdbc::default().evolves_wall_density());
        assert_eq!(AnyBoundary::Dbc(Dbc).ghost_nodes(), None);
    }
}
