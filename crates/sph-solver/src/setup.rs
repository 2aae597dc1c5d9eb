//! What a scene gives a solver before it runs: the particles (fluid blocks and shapes, tank
//! walls, open-boundary buffers), the open zones, the periodic axes and the parameters.

use crate::models::{BoundaryName, DensityMode, EosName};
use crate::observe::TaylorGreen;
use crate::scene::{
    OpenPressureRule, OpenPressureSpec, OpenSpec, OpenVelocityRule, OpenVelocitySpec, Scene,
};
use crate::solver::SolverParams;
use sph_boundary::{
    box_wall_normal, lattice_box, tank_wall_normal, tank_walls, AnyBoundary, Dbc, Mdbc,
    OpenBoundary, OpenKind, OpenPressure, OpenVelocity,
};
use sph_core::{ParticleKind, Particles, Real, SphError, SphResult, Vector};
use sph_neighbors::Periodicity;
use sph_schemes::{EquationOfState, Tait};

/// A scene's coordinate list (D entries) as a vector.
pub(crate) fn vec_of<const D: usize>(v: &[f64]) -> Vector<f64, D> {
    real_vec_of::<f64, D>(v)
}

/// A scene's coordinate list (D entries) as a vector of `T`.
pub(crate) fn real_vec_of<T: Real, const D: usize>(v: &[f64]) -> Vector<T, D> {
    Vector::<T, D>::from_fn(|k, _| T::lit(v[k]))
}

/// Particles of the scene: fluid blocks (hydrostatic density if asked) and tank walls.
pub fn build_particles<const D: usize>(scene: &Scene) -> SphResult<Particles<f64, D>> {
    Ok(build_particle_share::<D>(scene, 0, 1)?.particles)
}

/// One rank's share of a scene's particles ([`build_particle_share`]): what a rank of a split
/// run builds instead of the whole scene, to hand to [`Solver::with_share`](crate::Solver::with_share).
#[derive(Clone, Debug)]
pub struct ParticleShare<const D: usize> {
    /// The particles of the share, in the order the scene builds them.
    pub particles: Particles<f64, D>,
    /// Each one's place in the whole scene's order: its particle id.
    pub ids: Vec<u32>,
    /// The particles of the whole scene.
    pub total: usize,
    /// The mass of the scene's first fluid particle, from which summation density's lattice
    /// normalisation κ is computed (as a solver of the whole scene computes it).
    pub first_fluid_mass: f64,
}

/// One particle of the scene as it is built.
struct Built<const D: usize> {
    x: Vector<f64, D>,
    v: Vector<f64, D>,
    rho: f64,
    mass: f64,
    kind: ParticleKind,
    /// A wall particle's normal ([`Particles::normal`]).
    normal: Option<Vector<f64, D>>,
}

/// Where the scene's particles go as they are built: every `ranks`-th one, from the
/// `rank`-th, into this share. The fluid comes as this rank's points alone
/// ([`Scene::geometry_share`]), the walls and buffers one by one.
struct ShareBuilder<const D: usize> {
    share: ParticleShare<D>,
    rank: usize,
    ranks: usize,
    periodicity: Periodicity<f64, D>,
}

impl<const D: usize> ShareBuilder<D> {
    /// The scene's next particle (`share.total` of them so far), kept if it is this rank's.
    fn add(&mut self, b: Built<D>) -> SphResult<()> {
        let k = self.share.total;
        let kept = self.next_is_kept();
        self.share.total += 1;
        if kept {
            self.keep(k, b)?;
        }
        Ok(())
    }

    /// Whether the scene's next particle is this rank's.
    fn next_is_kept(&self) -> bool {
        self.share.total % self.ranks == self.rank
    }

    /// [`add`](Self::add) a wall particle at rest density.
    fn add_wall(
        &mut self,
        x: Vector<f64, D>,
        v: Vector<f64, D>,
        normal: Vector<f64, D>,
        rho0: f64,
        mass: f64,
    ) -> SphResult<()> {
        let (kind, normal) = (ParticleKind::Boundary, Some(normal));
        self.add(Built {
            x,
            v,
            rho: rho0,
            mass,
            kind,
            normal,
        })
    }

    /// The scene's particle `k`, this rank's.
    fn keep(&mut self, k: usize, b: Built<D>) -> SphResult<()> {
        if self.periodicity.wrap(&b.x) != b.x {
            return Err(SphError::invalid(
                "domain",
                format!(
                    "particle {k} at {:?} lies outside the periodic box",
                    b.x.as_slice()
                ),
            ));
        }
        let id = u32::try_from(k)
            .ok()
            .filter(|&id| id < u32::MAX)
            .ok_or_else(|| {
                SphError::invalid("dp", "the scene holds more particles than ids (2^32 − 1)")
            })?;
        let p = &mut self.share.particles;
        match b.normal {
            Some(n) => p.push_wall(b.x, b.v, b.rho, b.mass, n),
            None => p.push(b.x, b.v, b.rho, b.mass, b.kind),
        }
        self.share.ids.push(id);
        Ok(())
    }
}

/// Rank `rank`'s share of the scene's particles when `ranks` ranks split the run: every
/// `ranks`-th particle in the order [`build_particles`] builds them (so each rank holds
/// `total / ranks` of them, wherever the fluid is), with its index in that order as its id.
/// Every rank walks the whole geometry, the fluid point by point, and stores only its share
/// (and the obstacles' wall points, a surface's worth): a rank's memory is its share of the
/// scene from the start, never the whole.
/// The shares are then moved to their subdomains ([`Solver::with_share`](crate::Solver::with_share)
/// and [`with_exchange`](crate::Solver::with_exchange)). One rank: the whole scene.
pub fn build_particle_share<const D: usize>(
    scene: &Scene,
    rank: usize,
    ranks: usize,
) -> SphResult<ParticleShare<D>> {
    if ranks == 0 || rank >= ranks {
        return Err(SphError::invalid(
            "ranks",
            format!("rank {rank} of {ranks} ranks"),
        ));
    }
    let dp = scene.dp;
    let rho0 = scene.physics.rho0;
    let mass = rho0 * dp.powi(D as i32);
    let g = scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt();
    let eos = eos_of::<f64>(scene);
    let hydro = scene
        .physics
        .hydrostatic_init
        .unwrap_or(scene.physics.gravity_ramp.is_none());
    let geom = scene.geometry_share::<D>(rank, ranks)?;
    // the top of the fluid as built: the boxes' upper faces (as before), and half a spacing
    // above the highest particle of any other shape
    let top = scene
        .fluid
        .iter()
        .filter_map(|f| f.box_corners().map(|(_, hi)| hi[D - 1]))
        .chain((geom.shape_top > f64::NEG_INFINITY).then_some(geom.shape_top + 0.5 * dp))
        .fold(f64::NEG_INFINITY, f64::max);
    // the initial fields of each entry, compiled once
    struct Fields {
        velocity: Option<Vec<crate::scene::Compiled>>,
        pressure: Option<crate::scene::Compiled>,
        density: Option<crate::scene::Compiled>,
    }
    let mut fields = Vec::with_capacity(scene.fluid.len());
    for (n, f) in scene.fluid.iter().enumerate() {
        let key = format!("fluid[{n}]");
        let c = |k: &str, x: &crate::scene::Formula| {
            crate::scene::compile(&format!("{key}.{k}"), x, &scene.constants)
        };
        fields.push(Fields {
            velocity: f
                .velocity
                .as_ref()
                .map(|v| {
                    v.iter()
                        .enumerate()
                        .map(|(k, x)| c(&format!("velocity[{k}]"), x))
                        .collect::<SphResult<Vec<_>>>()
                })
                .transpose()?,
            pressure: f.pressure.as_ref().map(|x| c("pressure", x)).transpose()?,
            density: f.density.as_ref().map(|x| c("density", x)).transpose()?,
        });
    }
    let mut out = ShareBuilder {
        share: ParticleShare {
            particles: Particles::new(),
            ids: Vec::new(),
            total: 0,
            first_fluid_mass: mass,
        },
        rank,
        ranks,
        periodicity: periodicity_of::<f64, D>(scene)?,
    };
    let taylor_green = TaylorGreen::of(scene);
    // a summed density ρ_i = κ Σ_j m_j W_ij keeps an initial density (pressure) field only in
    // the masses: m_i = ρ_i V with the lattice volume V = dp^D. The hydrostatic initialisation
    // keeps m = ρ0 dp^D (DualSPHysics' convention: the fluid's mass is ρ0 times its volume)
    let summation = scene.physics.density == DensityMode::Summation;
    // fluid particle i at x, of entry n: (velocity, density, mass)
    let fluid_values = |i: usize, n: usize, x: &Vector<f64, D>| {
        let f = &fields[n];
        let mut v = f
            .velocity
            .as_ref()
            .map(|v| Vector::<f64, D>::from_fn(|k, _| v[k].at(x.as_slice())))
            .unwrap_or_else(Vector::zeros);
        // the equation of state carries the background pressure p0: invert p + p0
        let mut rho = if let Some(pr) = &f.pressure {
            eos.density(pr.at(x.as_slice()) + scene.physics.p0)
        } else if let Some(r) = &f.density {
            r.at(x.as_slice())
        } else if hydro {
            eos.density(rho0 * g * (top - x[D - 1]) + scene.physics.p0)
        } else {
            rho0
        };
        if !(rho > 0.0 && rho.is_finite()) || v.iter().any(|v| !v.is_finite()) {
            return Err(SphError::invalid(
                format!("fluid[{n}]"),
                format!(
                    "the initial fields give particle {i} at {:?} the density {rho} and velocity \
                     {:?}: densities must be positive and values finite",
                    x.as_slice(),
                    v.as_slice()
                ),
            ));
        }
        let mut from_field = f.pressure.is_some() || f.density.is_some();
        if let Some(tg) = &taylor_green {
            // the exact velocity and pressure at t = 0, the pressure turned into density by
            // the equation of state
            let (u, pr) = tg.at(x, 0.0);
            v[0] = u[0];
            v[1] = u[1];
            rho = eos.density(pr + scene.physics.p0);
            from_field = true;
        }
        let m = if summation && from_field {
            rho * (mass / rho0)
        } else {
            mass
        };
        Ok((v, rho, m))
    };
    let Some((n0, x0)) = geom.first_fluid else {
        return Err(SphError::invalid(
            "fluid",
            "the fluid blocks hold no particle at this dp",
        ));
    };
    out.share.first_fluid_mass = fluid_values(0, n0, &x0)?.2;
    // this rank's fluid points: the k-th is the scene's fluid particle rank + k · ranks
    for (k, (n, x)) in geom.fluid.iter().enumerate() {
        let i = rank + k * ranks;
        let (v, rho, m) = fluid_values(i, *n, x)?;
        let (kind, normal) = (ParticleKind::Fluid, None);
        out.keep(
            i,
            Built {
                x: *x,
                v,
                rho,
                mass: m,
                kind,
                normal,
            },
        )?;
    }
    out.share.total = geom.fluid_total;
    if let Some(t) = &scene.tank {
        let (lo, hi) = (vec_of::<D>(&t.min), vec_of::<D>(&t.max));
        for x in tank_walls(lo, hi, dp, t.layers) {
            let n = tank_wall_normal(&x, &lo, &hi);
            out.add_wall(x, Vector::zeros(), n, rho0, mass)?;
        }
    }
    for w in &geom.walls {
        out.add_wall(w.x, Vector::zeros(), w.normal, rho0, mass)?;
    }
    // the non-box fluid shapes, for the normals of `[[wall]]` boxes next to them
    let fluid_shapes: Vec<Option<sph_geometry::Shape<D>>> = if scene.wall.is_empty() {
        Vec::new()
    } else {
        scene
            .fluid_shapes::<D>()?
            .into_iter()
            .zip(&scene.fluid)
            .map(|(s, f)| f.box_corners().is_none().then_some(s))
            .collect()
    };
    scene.check_wall_layers()?;
    for b in &scene.wall {
        // A moving wall keeps its place and carries its velocity: a plate sliding in its own
        // plane looks the same at every instant (Couette flow).
        let v = b
            .velocity
            .as_ref()
            .map(|v| vec_of::<D>(v))
            .unwrap_or_else(Vector::zeros);
        for x in lattice_box(vec_of::<D>(&b.min), vec_of::<D>(&b.max), dp) {
            if !out.next_is_kept() {
                // another rank's: its normal is that rank's to find
                out.share.total += 1;
                continue;
            }
            // the wall surface is the nearest face of the fluid the scene starts with (open
            // boundaries' buffers included: a plate alongside an inlet bounds its buffer too)
            let shapes = fluid_shapes.iter().map(|s| match s {
                Some(s) => {
                    let c = s.closest(&x);
                    if c.distance > 0.0 {
                        c.point - x
                    } else {
                        Vector::zeros()
                    }
                }
                None => Vector::zeros(),
            });
            let n = scene
                .fluid
                .iter()
                .filter_map(|f| f.box_corners())
                .map(|(lo, hi)| (lo.to_vec(), hi.to_vec()))
                .chain(
                    scene
                        .inlet
                        .iter()
                        .chain(&scene.outlet)
                        .map(|z| (z.min.clone(), z.max.clone())),
                )
                .map(|(lo, hi)| box_wall_normal(&x, &vec_of::<D>(&lo), &vec_of::<D>(&hi), false))
                .chain(shapes.filter(|n| n.norm_squared() > 0.0))
                .min_by(|a, b| a.norm_squared().total_cmp(&b.norm_squared()))
                .unwrap_or_else(Vector::zeros);
            out.add_wall(x, v, n, rho0, mass)?;
        }
    }
    for z in open_zones_of::<f64, D>(scene)? {
        let v = match z.velocity {
            OpenVelocity::Fixed(v) => v,
            _ => Vector::zeros(),
        };
        for x in lattice_box(z.min, z.max, dp) {
            if !z.contains(&x) {
                continue; // above the water level
            }
            let rho = match z.pressure {
                OpenPressure::Hydrostatic => {
                    let depth = z.water_level.map_or(0.0, |l| (l - x[D - 1]).max(0.0));
                    eos.density(rho0 * g * depth + scene.physics.p0)
                }
                OpenPressure::Fixed(pg) => eos.density(pg + scene.physics.p0),
                _ => rho0,
            };
            let (kind, normal) = (ParticleKind::Buffer, None);
            out.add(Built {
                x,
                v,
                rho,
                mass,
                kind,
                normal,
            })?;
        }
    }
    Ok(out.share)
}

/// The scene's `[[inlet]]` and `[[outlet]]` zones (validated by the scene), in float type `T`.
pub fn open_zones_of<T: Real, const D: usize>(scene: &Scene) -> SphResult<Vec<OpenBoundary<T, D>>> {
    let zone = |kind: OpenKind, z: &OpenSpec| -> SphResult<OpenBoundary<T, D>> {
        // defaults: an outlet's velocity is zero-gradient (an inlet must name one; validated),
        // an inlet's pressure extrapolated and an outlet's 0
        let velocity = match &z.velocity {
            Some(OpenVelocitySpec::Fixed(v)) => OpenVelocity::Fixed(real_vec_of::<T, D>(v)),
            Some(OpenVelocitySpec::Rule(OpenVelocityRule::Extrapolated)) => {
                OpenVelocity::Extrapolated
            }
            Some(OpenVelocitySpec::Rule(OpenVelocityRule::ZeroGradient)) | None => {
                OpenVelocity::ZeroGradient
            }
        };
        let pressure = match (&z.pressure, kind) {
            (Some(OpenPressureSpec::Fixed(p)), _) => OpenPressure::Fixed(T::lit(*p)),
            (Some(OpenPressureSpec::Rule(OpenPressureRule::Hydrostatic)), _) => {
                OpenPressure::Hydrostatic
            }
            (Some(OpenPressureSpec::Rule(OpenPressureRule::ZeroGradient)), _) => {
                OpenPressure::ZeroGradient
            }
            (Some(OpenPressureSpec::Rule(OpenPressureRule::Extrapolated)), _)
            | (None, OpenKind::Inlet) => OpenPressure::Extrapolated,
            (None, OpenKind::Outlet) => OpenPressure::Fixed(T::zero()),
        };
        let b = OpenBoundary::new(
            kind,
            real_vec_of::<T, D>(&z.min),
            real_vec_of::<T, D>(&z.max),
            real_vec_of::<T, D>(&z.normal),
            velocity,
            pressure,
        )?;
        Ok(match z.water_level {
            Some(l) => b.with_water_level(T::lit(l), D - 1),
            None => b,
        })
    };
    let mut out = Vec::new();
    for z in &scene.inlet {
        out.push(zone(OpenKind::Inlet, z)?);
    }
    for z in &scene.outlet {
        out.push(zone(OpenKind::Outlet, z)?);
    }
    Ok(out)
}

pub(crate) fn periodicity_of<T: Real, const D: usize>(
    scene: &Scene,
) -> SphResult<Periodicity<T, D>> {
    let axes = scene.periodic_axes();
    match &scene.domain {
        Some(d) if axes.iter().any(|p| *p) => Periodicity::new(
            std::array::from_fn(|k| axes[k]),
            real_vec_of::<T, D>(&d.min),
            real_vec_of::<T, D>(&d.max),
        ),
        _ => Ok(Periodicity::none()),
    }
}

/// The scene's defaults, defined once in the scene module ([`TimeParams`](crate::scene::TimeParams)
/// and [`Physics`](crate::scene::Physics) as a scene without `[time]` and `[physics]` keys gets
/// them), without gravity and without periodic axes, for a solver built in code:
/// `SolverParams { gravity, ..Default::default() }`.
impl<T: Real, const D: usize> Default for SolverParams<T, D> {
    fn default() -> Self {
        let (time, physics) = (
            crate::scene::TimeParams::default(),
            crate::scene::Physics::default(),
        );
        Self {
            gravity: Vector::zeros(),
            gravity_ramp: physics.gravity_ramp.map(T::lit),
            cfl: T::lit(time.cfl),
            integrator: time.integrator,
            verlet_interval: time.verlet_interval,
            dt_fixed: time.dt_fixed.map(T::lit),
            density: physics.density,
            periodicity: Periodicity::none(),
            resort_interval: time.resort_interval,
            surface_shepard: T::lit(physics.surface_shepard),
            wall_velocity: physics.wall_velocity,
            shifting: T::lit(physics.shifting),
            shifting_surface: physics.shifting_surface,
            kernel_correction: physics.kernel_correction,
            background_pressure: None,
            pressure_offset: physics.pressure_offset,
        }
    }
}

/// What a solver of the scene is built from, whatever its kernel and scheme: the particles,
/// the parameters, the boundary model and the open boundaries, in the run's float type `T`.
pub(crate) struct SolverInputs<T: Real, const D: usize> {
    pub particles: Particles<T, D>,
    pub params: SolverParams<T, D>,
    pub boundary: AnyBoundary,
    pub zones: Vec<OpenBoundary<T, D>>,
}

/// The inputs of a solver of `scene` with its `particles` ([`build_particles`], in `T`).
// Not inlined into `drive`: it is compiled once per float type and dimension rather than per
// kernel and scheme.
#[inline(never)]
pub(crate) fn solver_inputs<T: Real, const D: usize>(
    scene: &Scene,
    particles: Particles<T, D>,
) -> SphResult<SolverInputs<T, D>> {
    let lit = T::lit;
    Ok(SolverInputs {
        particles,
        params: SolverParams {
            gravity: real_vec_of::<T, D>(&scene.gravity()),
            gravity_ramp: scene.physics.gravity_ramp.map(lit),
            cfl: lit(scene.time.cfl),
            integrator: scene.time.integrator,
            verlet_interval: scene.time.verlet_interval,
            dt_fixed: scene.time.dt_fixed.map(lit),
            density: scene.physics.density,
            periodicity: periodicity_of::<T, D>(scene)?,
            resort_interval: scene.time.resort_interval,
            surface_shepard: lit(scene.physics.surface_shepard),
            wall_velocity: scene.physics.wall_velocity,
            shifting: lit(scene.physics.shifting),
            shifting_surface: scene.physics.shifting_surface,
            kernel_correction: scene.physics.kernel_correction,
            background_pressure: scene.background_pressure().map(lit),
            pressure_offset: scene.physics.pressure_offset,
        },
        boundary: match scene.boundary {
            BoundaryName::Dbc => AnyBoundary::Dbc(Dbc),
            BoundaryName::Mdbc => AnyBoundary::Mdbc(Mdbc::default()),
        },
        zones: open_zones_of::<T, D>(scene)?,
    })
}

/// The equation of state of the scene in float type `T`: Tait with γ = 1 for `linear`.
pub(crate) fn eos_of<T: Real>(scene: &Scene) -> Tait<T> {
    let gamma = match scene.physics.eos {
        EosName::Linear => 1,
        EosName::Tait => scene.physics.gamma,
    };
    Tait::new(
        T::lit(scene.physics.rho0),
        T::lit(scene.c0()),
        gamma,
        T::lit(scene.physics.p0),
    )
}
