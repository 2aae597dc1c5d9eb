//! The particle count and memory of a scene, estimated from its geometry before anything is
//! allocated, and the limit a run must stay within (`max_particles`, `--max-particles`).

use super::{bad, Scene};
use sph_core::SphError;

/// The default particle limit, 50 million: about 14 GB in 2D and 18 GB in 3D
/// ([`BYTES_PER_PARTICLE_2D`] and [`BYTES_PER_PARTICLE_3D`]), which a workstation still holds,
/// and about a day per simulated second at the 1e6–1e7 particle-steps/s of a few cores. A fixed
/// number rather than one derived from the free memory, so that a scene valid on one machine is
/// valid on every other; a typo in `dp` (1e-7 for 1e-2) gives trillions, far beyond either.
pub const DEFAULT_MAX_PARTICLES: u64 = 50_000_000;

/// Host memory of one 2D particle in a CPU run (bytes, f64): the particle arrays (position,
/// velocity, normal, ρ, m, p, kind, id) and the solver's per-particle state (rates, the
/// integrator's previous and start-of-step copies, sound speed, wall velocity, shifting, the
/// cell-order permutation and its scratch), ten vectors, eleven scalars and six indices.
pub const BYTES_PER_PARTICLE_2D: u64 = 10 * 16 + 11 * 8 + 6 * 4 + 1;
/// [`BYTES_PER_PARTICLE_2D`] in 3D.
pub const BYTES_PER_PARTICLE_3D: u64 = 10 * 24 + 11 * 8 + 6 * 4 + 1;

/// The particles a scene will create, counted from its geometry before anything is allocated
/// ([`Scene::particle_estimate`]). Counts are `f64` so that a runaway `dp` cannot overflow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleEstimate {
    /// Fluid particles of the `[[fluid]]` blocks and shapes (less the obstacles).
    pub fluid: f64,
    /// Wall particles: the tank's layers, the `[[wall]]` boxes and the `[[obstacle]]` shells.
    pub wall: f64,
    /// Buffer particles of the `[[inlet]]` and `[[outlet]]` zones (before `water_level`).
    pub buffer: f64,
    /// Host memory of the run (bytes), open-boundary reserve included.
    pub bytes: f64,
}

impl ParticleEstimate {
    /// All particles.
    pub fn total(&self) -> f64 {
        self.fluid + self.wall + self.buffer
    }
}

/// Lattice points of spacing `dp` in the box [min, max] (as `sph_boundary::lattice_box` places
/// them), without making them.
fn lattice_count(min: &[f64], max: &[f64], dp: f64) -> f64 {
    min.iter()
        .zip(max)
        .map(|(a, b)| ((b - a) / dp + 1e-9).floor().max(0.0))
        .product()
}

/// A particle count: whole below ten million, else in exponent form (`2.00e14`).
fn count_text(n: f64) -> String {
    if n < 1e7 {
        format!("{n:.0}")
    } else {
        format!("{n:.2e}")
    }
}

/// A byte count with a binary-prefix unit: `3.2 GiB`.
fn bytes_text(b: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut x = b;
    let mut u = 0;
    while x >= 1024.0 && u + 1 < units.len() {
        x /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{x:.0} {}", units[u])
    } else {
        format!("{x:.1} {}", units[u])
    }
}

impl Scene {
    /// Fluid particles and obstacle wall particles. Box fluids alone: the lattice count of each
    /// box. With shapes or obstacles: the exact count of [`Scene::geometry`] when the lattice
    /// points of the shapes' bounding boxes stay within `max_particles`, else Σ V/dp^D over the
    /// fluid regions and Σ S·layers·dp/dp^D over the obstacle shells (volume V, surface S): the
    /// particles fill the volume at one per dp^D, within the lattice error at the surfaces.
    fn shape_counts<const D: usize>(&self) -> (f64, f64) {
        let dp = self.dp;
        let boxes = |f: &super::FluidSpec| f.box_corners().map(|(a, b)| lattice_count(a, b, dp));
        if self.obstacle.is_empty() && self.fluid.iter().all(|f| boxes(f).is_some()) {
            return (
                self.fluid.iter().filter_map(boxes).fold(0.0, |a, b| a + b),
                0.0,
            );
        }
        let (Ok(fluid), Ok(obstacles)) = (self.fluid_shapes::<D>(), self.obstacle_shapes::<D>())
        else {
            return (0.0, 0.0); // validation names the entry
        };
        let lattice = self.lattice::<D>();
        let cell = dp.powi(D as i32);
        let mut bound = 0.0;
        let (mut fl, mut wl) = (0.0, 0.0);
        for (f, s) in self.fluid.iter().zip(&fluid) {
            let (a, b) = s.bounds();
            let n = boxes(f).unwrap_or_else(|| lattice.count_in_box(&a, &b));
            bound += n;
            fl += boxes(f).unwrap_or(s.volume() / cell);
        }
        for (o, s) in self.obstacle.iter().zip(&obstacles) {
            let (a, b) = s.bounds();
            let pad = o.layers as f64 * dp;
            bound += lattice.count_in_box(&a.add_scalar(-pad), &b.add_scalar(pad));
            wl += s.surface_measure() * pad / cell;
        }
        if bound <= self.max_particles as f64 {
            // counted, not stored: a share of every usize::MAX-th fluid point keeps the first
            if let Ok(g) = self.geometry_share::<D>(0, usize::MAX) {
                return (g.fluid_total as f64, g.walls.len() as f64);
            }
        }
        (fl, wl)
    }

    /// The particles the scene will create and the memory a CPU run of them needs, from the
    /// geometry alone (fluid blocks, tank walls with their layers, wall boxes, inlet and outlet
    /// buffers; an open boundary reserves room for twice its buffer particles). Call it on a
    /// scene whose boxes have `dimension` components (validated).
    pub fn particle_estimate(&self) -> ParticleEstimate {
        let dp = self.dp;
        let d = self.dimension;
        // (a fold from +0: an empty f64 `sum` is −0)
        let (fluid, shape_walls) = match d {
            3 => self.shape_counts::<3>(),
            _ => self.shape_counts::<2>(),
        };
        let mut wall = shape_walls
            + self
                .wall
                .iter()
                .map(|b| lattice_count(&b.min, &b.max, dp))
                .fold(0.0, |a, b| a + b);
        if let Some(t) = &self.tank {
            // the layers around the inner box, open at the top (as `sph_boundary::tank_walls`)
            let pad = t.layers as f64 * dp;
            let outer_min: Vec<f64> = t.min.iter().map(|x| x - pad).collect();
            let outer_max: Vec<f64> = (0..d)
                .map(|k| t.max[k] + if k + 1 < d { pad } else { 0.0 })
                .collect();
            let inner_max: Vec<f64> = (0..d).map(|k| t.max[k]).collect();
            wall += (lattice_count(&outer_min, &outer_max, dp)
                - lattice_count(&t.min, &inner_max, dp))
            .max(0.0);
        }
        let buffer: f64 = self
            .inlet
            .iter()
            .chain(&self.outlet)
            .map(|z| lattice_count(&z.min, &z.max, dp))
            .fold(0.0, |a, b| a + b);
        let per = if d == 3 {
            BYTES_PER_PARTICLE_3D
        } else {
            BYTES_PER_PARTICLE_2D
        } as f64;
        ParticleEstimate {
            fluid,
            wall,
            buffer,
            bytes: per * (fluid + wall + 3.0 * buffer),
        }
    }

    /// Refuse a scene of more than `max_particles` particles, before anything is allocated.
    pub(super) fn check_particle_count(&self) -> Result<(), SphError> {
        let e = self.particle_estimate();
        let n = e.total();
        if n <= self.max_particles as f64 {
            return Ok(());
        }
        // the spacing that fits: counts scale as dp^-D
        let fits = self.dp * (n / self.max_particles as f64).powf(1.0 / self.dimension as f64);
        let parts = [(e.fluid, "fluid"), (e.wall, "wall"), (e.buffer, "buffer")]
            .iter()
            .filter(|(n, _)| *n > 0.0)
            .map(|(n, what)| format!("{} {what}", count_text(*n)))
            .collect::<Vec<_>>()
            .join(" + ");
        Err(bad(
            "dp",
            format!(
                "dp = {} makes about {} particles ({parts}), which need about {} of memory; \
                 the limit is {} particles. Use dp ≥ {fits:.3e}, or raise the limit with \
                 --max-particles N (scene key max_particles)",
                self.dp,
                count_text(n),
                bytes_text(e.bytes),
                self.max_particles
            ),
        ))
    }
}
