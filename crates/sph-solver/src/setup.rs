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
    let dp = scene.dp;
    let rho0 = scene.physics.rho0;
    let mass = rho0 * dp.powi(D as i32);
    let g = scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt();
    let eos = eos_of::<f64>(scene);
    let hydro = scene
        .physics
        .hydrostatic_init
        .unwrap_or(scene.physics.gravity_ramp.is_none());
    let geom = scene.geometry::<D>()?;
    // the top of the fluid as built: the boxes' upper faces (as before), and half a spacing
    // above the highest particle of any other shape
    let top = scene
        .fluid
        .iter()
        .filter_map(|f| f.box_corners().map(|(_, hi)| hi[D - 1]))
        .chain(
            geom.fluid
                .iter()
                .filter(|(n, _)| scene.fluid[*n].box_corners().is_none())
                .map(|(_, x)| x[D - 1] + 0.5 * dp),
        )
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
    let mut p = Particles::<f64, D>::new();
    // whether each fluid particle's density comes from an initial field (a formula of the
    // scene, or the Taylor–Green vortex below)
    let mut from_field = Vec::with_capacity(geom.fluid.len());
    for (n, x) in &geom.fluid {
        let f = &fields[*n];
        from_field.push(f.pressure.is_some() || f.density.is_some());
        let v = f
            .velocity
            .as_ref()
            .map(|v| Vector::<f64, D>::from_fn(|k, _| v[k].at(x.as_slice())))
            .unwrap_or_else(Vector::zeros);
        // the equation of state carries the background pressure p0: invert p + p0
        let rho = if let Some(pr) = &f.pressure {
            eos.density(pr.at(x.as_slice()) + scene.physics.p0)
        } else if let Some(r) = &f.density {
            r.at(x.as_slice())
        } else if hydro {
            eos.density(rho0 * g * (top - x[D - 1]) + scene.physics.p0)
        } else {
            rho0
        };
        p.push(*x, v, rho, mass, ParticleKind::Fluid);
    }
    if let Some(i) = (0..p.len()).find(|&i| {
        !(p.rho[i] > 0.0 && p.rho[i].is_finite()) || p.vel[i].iter().any(|v| !v.is_finite())
    }) {
        let n = geom.fluid[i].0;
        return Err(SphError::invalid(
            format!("fluid[{n}]"),
            format!(
                "the initial fields give particle {i} at {:?} the density {} and velocity {:?}: \
                 densities must be positive and values finite",
                p.pos[i].as_slice(),
                p.rho[i],
                p.vel[i].as_slice()
            ),
        ));
    }
    if let Some(tg) = TaylorGreen::of(scene) {
        // the exact velocity and pressure at t = 0, the pressure turned into density by the
        // equation of state
        for i in 0..p.len() {
            let (v, pr) = tg.at(&p.pos[i], 0.0);
            p.vel[i][0] = v[0];
            p.vel[i][1] = v[1];
            p.rho[i] = eos.density(pr + scene.physics.p0);
            from_field[i] = true;
        }
    }
    if scene.physics.density == DensityMode::Summation {
        // a summed density ρ_i = κ Σ_j m_j W_ij keeps an initial density (pressure) field only
        // in the masses: m_i = ρ_i V with the lattice volume V = dp^D. The hydrostatic
        // initialisation keeps m = ρ0 dp^D (DualSPHysics' convention: the fluid's mass is ρ0
        // times its volume)
        let volume = mass / rho0;
        for (i, field) in from_field.iter().enumerate() {
            if *field {
                p.mass[i] = p.rho[i] * volume;
            }
        }
    }
    if let Some(t) = &scene.tank {
        let (lo, hi) = (vec_of::<D>(&t.min), vec_of::<D>(&t.max));
        for x in tank_walls(lo, hi, dp, t.layers) {
            let n = tank_wall_normal(&x, &lo, &hi);
            p.push_wall(x, Vector::zeros(), rho0, mass, n);
        }
    }
    for w in &geom.walls {
        p.push_wall(w.x, Vector::zeros(), rho0, mass, w.normal);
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
            p.push_wall(x, v, rho0, mass, n);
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
            p.push(x, v, rho, mass, ParticleKind::Buffer);
        }
    }
    let per = periodicity_of::<f64, D>(scene)?;
    if let Some(i) = (0..p.len()).find(|&i| per.wrap(&p.pos[i]) != p.pos[i]) {
        return Err(SphError::invalid(
            "domain",
            format!(
                "particle {i} at {:?} lies outside the periodic box",
                p.pos[i].as_slice()
            ),
        ));
    }
    if p.count(ParticleKind::Fluid) == 0 {
        return Err(SphError::invalid(
            "fluid",
            "the fluid blocks hold no particle at this dp",
        ));
    }
    Ok(p)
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
