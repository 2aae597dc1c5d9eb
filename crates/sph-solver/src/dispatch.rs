//! From a scene to a running solver: the entry points, and the choice of the monomorphised
//! solver (scheme family, kernel type, dimension) with the scene's models as run-time values.

use crate::distributed::{failure_agreement, run_distributed, Halo, Reduce};
use crate::models::{Device, DiffusionName, Precision, RiemannName, SchemeName, ViscosityName};
use crate::run::{run_simulation, RunOptions, Simulation, Widened};
use crate::scene::Scene;
use crate::setup::{build_particle_share, eos_of, solver_inputs, SolverInputs};
use crate::solver::Solver;
use sph_boundary::BoundaryModel;
use sph_core::{ParticleKind, Particles, Real, SphError, SphResult};
use sph_io::Summary;
use sph_kernels::{Kernel, KernelName, WendlandC2};
use sph_schemes::{
    Antuono, AnyDiffusion, AnyRiemann, AnyViscosity, ArtificialViscosity, FluidScheme, Fourtakas,
    LaminarViscosity, LowDissipationRiemann, Molteni, PressureForm, RaleSph, Reconstruction,
    RiemannSph, Tait, Transport, Wcsph,
};
use std::path::Path;

/// Run a validated scene. Set-up problems (bad geometry, unwritable directory) are returned as
/// errors before anything runs; a run that starts always ends with `summary.json` written, with
/// `status: failed` and the error if it diverged. Without `opts.comm`, the run goes on a
/// thread of rayon's pool (the global one, or the caller's if it is in one), so the callbacks
/// of `opts` are `Send`.
pub fn run_scene(scene: &Scene, opts: RunOptions<'_>) -> SphResult<Summary> {
    run_scene_on(scene, opts, None)
}

/// A device implementation of whole runs (the GPU crate implements it; the solver only defines
/// the seam, so a CPU-only build compiles no device code).
pub trait DeviceBackend {
    /// The device a scene selects it with (`device = "gpu"`).
    fn device(&self) -> Device;
    /// Run a validated scene whose `device` is [`device`](Self::device). Same contract as
    /// [`run_scene`]: set-up errors before the run, `summary.json` always written once it starts.
    fn run(&self, scene: &Scene, opts: RunOptions<'_>) -> SphResult<Summary>;
}

/// [`run_scene`], with scenes whose `device` is not `cpu` handed to `backend`. Without a backend
/// for the scene's device the run ends before it starts, with an error naming `device`.
pub fn run_scene_on(
    scene: &Scene,
    opts: RunOptions<'_>,
    backend: Option<&dyn DeviceBackend>,
) -> SphResult<Summary> {
    scene.validate()?;
    if scene.device != Device::Cpu && opts.comm.as_ref().is_some_and(|c| c.size() > 1) {
        return Err(SphError::invalid(
            "device",
            "runs on several ranks are CPU runs: use device = \"cpu\"",
        ));
    }
    match (scene.device, backend) {
        (Device::Cpu, _) => {}
        (Device::Gpu, Some(b)) if b.device() == scene.device => {
            create_out_dir(&opts.out_dir)?;
            return b.run(scene, opts);
        }
        (Device::Gpu, _) => {
            return Err(SphError::invalid(
                "device",
                format!(
                    "`{}` is not available in this build (build with the `gpu` feature), use \
                     device = \"cpu\"",
                    scene.device
                ),
            ))
        }
    }
    create_out_dir(&opts.out_dir)?;
    on_worker(opts.comm.is_some(), move || match scene.dimension {
        2 => Dispatch::<2> {
            scene,
            opts,
            inspect: None,
        }
        .run(),
        3 => Dispatch::<3> {
            scene,
            opts,
            inspect: None,
        }
        .run(),
        d => Err(SphError::invalid(
            "dimension",
            format!("must be 2 or 3, got {d}"),
        )),
    })
}

/// Run a whole CPU run on a thread of rayon's pool (the global one, or the one the caller is
/// in): a pass's parallel loop then starts from a worker, which takes its share of the work,
/// and a loop of one task (the per-particle updates of a small run) runs inline, where from
/// any other thread every loop is handed to the pool and waited for. Ranks of a distributed
/// run stay on their own threads (`ranks`): ranks that are threads of one program block on one
/// another, and more of them than workers would wait for ever in the pool's queue.
fn on_worker<R: Send>(ranks: bool, run: impl FnOnce() -> R + Send) -> R {
    if ranks {
        run()
    } else {
        rayon::scope(|_| run())
    }
}

/// What [`run_scene_inspect`] calls with the particles at the end of a run.
pub type Inspect<'a, const D: usize> = dyn FnMut(&Particles<f64, D>) + Send + 'a;

/// The particles [`run_scene_inspect`] hands over at the end of a run, by dimension.
pub enum Inspector<'a, 'b> {
    /// For a 2D scene.
    Two(&'a mut Inspect<'b, 2>),
    /// For a 3D scene.
    Three(&'a mut Inspect<'b, 3>),
}

/// [`run_scene`] on the CPU, then inspect the particles at the end of the run (completed or
/// not) with the closure of the scene's dimension: for tests and tools that measure a field the
/// observables do not write. Not generic, so a caller does not compile the solvers again.
pub fn run_scene_inspect(
    scene: &Scene,
    opts: RunOptions<'_>,
    inspector: Inspector<'_, '_>,
) -> SphResult<Summary> {
    scene.validate()?;
    let d = match &inspector {
        Inspector::Two(_) => 2,
        Inspector::Three(_) => 3,
    };
    if scene.device != Device::Cpu || scene.dimension != d {
        return Err(SphError::invalid(
            "dimension",
            format!(
                "run_scene_inspect with a {d}D inspector runs {d}D scenes on the CPU, got {}D on `{}`",
                scene.dimension, scene.device
            ),
        ));
    }
    create_out_dir(&opts.out_dir)?;
    on_worker(opts.comm.is_some(), move || match inspector {
        Inspector::Two(inspect) => Dispatch::<2> {
            scene,
            opts,
            inspect: Some(inspect),
        }
        .run(),
        Inspector::Three(inspect) => Dispatch::<3> {
            scene,
            opts,
            inspect: Some(inspect),
        }
        .run(),
    })
}

fn create_out_dir(dir: &Path) -> SphResult<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        SphError::Other(format!(
            "cannot create output directory {}: {e}",
            dir.display()
        ))
    })
}

struct Dispatch<'a, 'b, 'c, const D: usize> {
    scene: &'a Scene,
    opts: RunOptions<'b>,
    inspect: Option<&'a mut Inspect<'c, D>>,
}

impl<const D: usize> Dispatch<'_, '_, '_, D> {
    /// The shipped kernel (Wendland C2) runs as its own type; every other kernel runs as the
    /// run-time [`KernelName`], with the same values bit for bit and one branch per kernel
    /// call, so the build compiles two solvers per scheme and dimension instead of five. An
    /// f32 run (`precision = "f32"`, WCSPH and δ-SPH only: validated) takes the run-time kernel:
    /// two more solvers in all, where every scheme and kernel type in f32 doubled the build of
    /// this crate for a few per cent of speed (README.md, Benchmarks).
    fn run(self) -> SphResult<Summary> {
        let Self {
            scene,
            opts,
            inspect,
        } = self;
        match (scene.precision.unwrap_or(Precision::F64), scene.kernel) {
            (Precision::F64, KernelName::WendlandC2) => {
                choose_models::<_, D>(WendlandC2, scene, opts, inspect)
            }
            (Precision::F64, named) => choose_models::<_, D>(named, scene, opts, inspect),
            (Precision::F32, _) if opts.comm.as_ref().is_some_and(|c| c.size() > 1) => {
                Err(SphError::invalid(
                    "precision",
                    "runs on several ranks are f64 runs: use precision = \"f64\"",
                ))
            }
            (Precision::F32, named) => match scene.scheme {
                SchemeName::Wcsph | SchemeName::DeltaSph => {
                    drive::<f32, _, D, _>(named, scene, opts, inspect, wcsph_of::<f32, D>(scene))
                }
                // refused by `Scene::validate`
                SchemeName::Rsph | SchemeName::RaleSph => Err(SphError::invalid(
                    "precision",
                    format!("`{}` runs in f64 only", scene.scheme),
                )),
            },
        }
    }
}

/// The viscosity of the scene (validated), as a run-time choice.
fn viscosity_of<T: Real>(scene: &Scene) -> AnyViscosity<T> {
    let p = &scene.physics;
    let lit = T::lit;
    match p.viscosity {
        ViscosityName::Artificial => AnyViscosity::Artificial(ArtificialViscosity::new(
            lit(p.alpha),
            lit(p.beta),
            lit(0.01),
        )),
        ViscosityName::Laminar => AnyViscosity::Laminar(LaminarViscosity::new(
            lit(scene.morris_nu()),
            lit(p.morris_epsilon),
        )),
        ViscosityName::None => AnyViscosity::None,
    }
}

/// The density diffusion of the scene (validated), as a run-time choice.
fn diffusion_of<T: Real>(scene: &Scene) -> AnyDiffusion<T> {
    let p = &scene.physics;
    let lit = T::lit;
    let g = scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt();
    match p.diffusion {
        DiffusionName::Molteni => AnyDiffusion::Molteni(Molteni::new(lit(p.delta))),
        DiffusionName::Antuono => AnyDiffusion::Antuono(Antuono::new(lit(p.delta))),
        DiffusionName::Fourtakas => AnyDiffusion::Fourtakas(Fourtakas::new(
            lit(p.delta),
            lit(p.rho0),
            lit(g),
            lit(scene.c0()),
        )),
        DiffusionName::None => AnyDiffusion::None,
    }
}

/// The Riemann solver and reconstruction of `rsph` / `rale-sph` (validated by the scene).
fn riemann_of(scene: &Scene) -> (AnyRiemann<f64>, Reconstruction) {
    let p = &scene.physics;
    let riemann = match p.riemann {
        RiemannName::LowDissipation => {
            AnyRiemann::LowDissipation(LowDissipationRiemann::new(p.riemann_eta))
        }
        RiemannName::Linearised => AnyRiemann::Linearised,
        RiemannName::Hllc => AnyRiemann::Hllc,
        RiemannName::Centred => AnyRiemann::Centred,
    };
    (riemann, p.reconstruction)
}

/// The transport velocity of `rale-sph`: the scene's, else shifted when shifting or the
/// transport-velocity formulation is on.
fn transport_of(scene: &Scene) -> Transport {
    match scene.physics.transport {
        Some(t) => t,
        None if scene.physics.shifting > 0.0 || scene.background_pressure().is_some() => {
            Transport::Shifted
        }
        None => Transport::Lagrangian,
    }
}

/// One compiled solver per scheme family, kernel type and dimension: the models inside a
/// scheme (viscosity, diffusion, q-form, Riemann solver, limiter) are run-time choices, one
/// predictable branch per pair, which keeps the f64 build to twelve solver instances (three
/// families, Wendland C2 or the run-time [`KernelName`], 2D or 3D).
fn choose_models<K: Kernel, const D: usize>(
    kernel: K,
    scene: &Scene,
    opts: RunOptions<'_>,
    inspect: Option<&mut Inspect<'_, D>>,
) -> SphResult<Summary> {
    let h = scene.h();
    let visc = viscosity_of::<f64>(scene);
    // the stress term of the transport-velocity formulation (rale-sph's ALE fluxes need none)
    let tvf = scene.background_pressure().is_some();
    match scene.scheme {
        SchemeName::Rsph | SchemeName::RaleSph => {
            let (riemann, rec) = riemann_of(scene);
            let g = scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt();
            let rho0_g = scene.physics.rho0 * g;
            if scene.scheme == SchemeName::RaleSph {
                let s = RaleSph::<f64, D, _, _, _>::new(
                    eos_of::<f64>(scene),
                    riemann,
                    visc,
                    h,
                    transport_of(scene),
                );
                drive::<f64, K, D, _>(
                    kernel,
                    scene,
                    opts,
                    inspect,
                    s.with_reconstruction(rec).with_hydrostatic(rho0_g),
                )
            } else {
                let s = RiemannSph::<f64, D, _, _, _>::new(eos_of::<f64>(scene), riemann, visc, h);
                drive::<f64, K, D, _>(
                    kernel,
                    scene,
                    opts,
                    inspect,
                    s.with_reconstruction(rec)
                        .with_hydrostatic(rho0_g)
                        .with_transport_velocity(tvf),
                )
            }
        }
        SchemeName::Wcsph | SchemeName::DeltaSph => {
            drive::<f64, K, D, _>(kernel, scene, opts, inspect, wcsph_of::<f64, D>(scene))
        }
    }
}

/// WCSPH and δ-SPH: the scheme of the scene in float type `T`.
type SceneWcsph<T, const D: usize> =
    Wcsph<T, D, Tait<T>, PressureForm, AnyViscosity<T>, AnyDiffusion<T>>;

fn wcsph_of<T: Real, const D: usize>(scene: &Scene) -> SceneWcsph<T, D> {
    Wcsph::new(
        eos_of::<T>(scene),
        viscosity_of::<T>(scene),
        diffusion_of::<T>(scene),
        T::lit(scene.h()),
    )
    .with_pressure_form(PressureForm::of_q(scene.physics.pressure_q).unwrap_or_default())
    .with_transport_velocity(scene.background_pressure().is_some())
}

/// Build the solver for one combination of models, and run it.
fn drive<T, K, const D: usize, S>(
    kernel: K,
    scene: &Scene,
    opts: RunOptions<'_>,
    inspect: Option<&mut Inspect<'_, D>>,
    scheme: S,
) -> SphResult<Summary>
where
    T: RunFloat,
    K: Kernel,
    S: FluidScheme<T, D>,
{
    let mut opts = opts;
    let built = build_solver::<T, K, D, S>(kernel, scene, &mut opts, scheme);
    let solver = match &opts.comm {
        // a rank whose share did not build (an open boundary's check fails on the rank that
        // holds the particle) stops every rank here, before the first exchange
        Some(comm) => failure_agreement(&**comm, built)?,
        None => built?,
    };
    T::run(scene, opts, solver, inspect)
}

/// The solver of `scene` (of this rank's share of it in a split run:
/// [`build_particle_share`]), with its open boundaries, resumed from `opts.resume` if set.
fn build_solver<T, K, const D: usize, S>(
    kernel: K,
    scene: &Scene,
    opts: &mut RunOptions<'_>,
    scheme: S,
) -> SphResult<Solver<T, D, K, S>>
where
    T: RunFloat,
    K: Kernel,
    S: FluidScheme<T, D>,
{
    let (rank, ranks) = opts.comm.as_ref().map_or((0, 1), |c| (c.rank(), c.size()));
    let share = build_particle_share::<D>(scene, rank, ranks)?;
    let (ids, total, first_fluid_mass) = (share.ids, share.total, share.first_fluid_mass);
    let SolverInputs {
        particles,
        params,
        boundary,
        zones,
    } = solver_inputs::<T, D>(scene, T::from_f64_particles(share.particles))?;
    let buffers = particles.count(ParticleKind::Buffer);
    let mut solver =
        Solver::<T, D, K, S>::with_kernel(kernel, particles, params, scheme, boundary)?;
    if ranks > 1 {
        solver = solver.with_share(ids, total, T::lit(first_fluid_mass))?;
    }
    if !zones.is_empty() {
        // an inlet can fill the domain by its own buffer before the outlet drains anything
        solver = solver.with_open_boundaries(zones, 2 * buffers)?;
    }
    if let Some(r) = opts.resume.as_mut() {
        solver.load_checkpoint(r)?;
    }
    Ok(solver)
}

/// The scene's particles in float type `Self`, and how a built solver of that type runs: f64
/// on one rank or on several, f32 on one, seen by the run loop through f64 host arrays
/// ([`Widened`]).
trait RunFloat: Real {
    /// The particles as the scene builds them (in f64: geometry, hydrostatic densities,
    /// initial fields), moved for f64 and rounded once for f32.
    fn from_f64_particles<const D: usize>(p: Particles<f64, D>) -> Particles<Self, D>;
    fn run<K: Kernel, S: FluidScheme<Self, D>, const D: usize>(
        scene: &Scene,
        opts: RunOptions<'_>,
        solver: Solver<Self, D, K, S>,
        inspect: Option<&mut Inspect<'_, D>>,
    ) -> SphResult<Summary>;
}

impl RunFloat for f64 {
    fn from_f64_particles<const D: usize>(p: Particles<f64, D>) -> Particles<f64, D> {
        p
    }
    fn run<K: Kernel, S: FluidScheme<f64, D>, const D: usize>(
        scene: &Scene,
        opts: RunOptions<'_>,
        mut solver: Solver<f64, D, K, S>,
        inspect: Option<&mut Inspect<'_, D>>,
    ) -> SphResult<Summary> {
        if let Some(comm) = opts.comm.clone() {
            let radius = solver.kernel().radius();
            let p = solver.particles();
            // mDBC: a wall's density comes from the fluid around its mirror point x + 2n (the
            // largest |n| over every rank's walls)
            let mut wall_reach = [if solver.boundary().ghost_nodes().is_some() {
                (0..p.len())
                    .filter(|&i| p.kind[i] == ParticleKind::Boundary)
                    .map(|i| p.normal[i].norm())
                    .fold(0.0, f64::max)
            } else {
                0.0
            }];
            comm.all_reduce(&mut wall_reach, Reduce::Max);
            let [wall_reach] = wall_reach;
            let halo = Halo::<D>::new(
                comm.clone(),
                radius,
                Halo::<D>::width_for(radius, wall_reach),
                solver.params().periodicity,
            )?;
            // a message that did not decode on one rank stops every rank here
            solver = failure_agreement(&*comm, solver.with_exchange(Box::new(halo)))?;
            let (summary, gathered) =
                run_distributed(scene, opts, &mut solver, comm, inspect.is_some())?;
            // rank 0 inspects every rank's particles, by id
            if let (Some(f), Some(g)) = (inspect, gathered) {
                f(&g.particles);
            }
            return Ok(summary);
        }
        let summary = run_simulation(scene, opts, &mut solver)?;
        if let Some(f) = inspect {
            f(solver.particles());
        }
        Ok(summary)
    }
}

impl RunFloat for f32 {
    fn from_f64_particles<const D: usize>(p: Particles<f64, D>) -> Particles<f32, D> {
        p.cast()
    }
    fn run<K: Kernel, S: FluidScheme<f32, D>, const D: usize>(
        scene: &Scene,
        opts: RunOptions<'_>,
        solver: Solver<f32, D, K, S>,
        inspect: Option<&mut Inspect<'_, D>>,
    ) -> SphResult<Summary> {
        // one rank (several are refused in `Dispatch::run`): the ordinary program
        let mut sim = Widened::new(solver);
        let summary = run_simulation(scene, opts, &mut sim)?;
        if let Some(f) = inspect {
            f(sim.host()?.particles);
        }
        Ok(summary)
    }
}
