//! Running a scene: build particles, choose the monomorphised solver, write output.

use crate::checkpoint::{io_err, LoopState};
use crate::distributed::{run_distributed, Communicator, Halo, HaloStats};
use crate::models::{
    word, BoundaryName, Device, DiffusionName, EosName, RiemannName, SchemeName, ViscosityName,
};
use crate::observe::{Observer, TaylorGreen};
use crate::scene::{
    OpenPressureRule, OpenPressureSpec, OpenSpec, OpenVelocityRule, OpenVelocitySpec, Scene,
};
use crate::solver::{Solver, SolverParams};
use crate::state::ParticleState;
use sph_boundary::{
    box_wall_normal, lattice_box, tank_wall_normal, tank_walls, AnyBoundary, BoundaryModel, Dbc,
    Mdbc, OpenBoundary, OpenKind, OpenPressure, OpenVelocity,
};
use sph_core::{ParticleKind, Particles, SphError, SphResult, Vector};
use sph_io::{CheckpointReader, CheckpointWriter, PvdEntry, CHECKPOINT_NAME};
use sph_io::{CsvWriter, Frame, FrameWriter, RunStatus, Summary};
use sph_kernels::{Kernel, KernelName, ScaledKernel, WendlandC2};
use sph_neighbors::{NeighborVisitor, Periodicity};
use sph_schemes::{
    Antuono, AnyDiffusion, AnyRiemann, AnyViscosity, ArtificialViscosity, EquationOfState,
    FluidScheme, Fourtakas, LaminarViscosity, LowDissipationRiemann, Molteni, PressureForm,
    RaleSph, Reconstruction, RiemannSph, Tait, Transport, Wcsph,
};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Progress of a running simulation, for progress bars.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Simulated time (s).
    pub time: f64,
    /// End time (s).
    pub t_end: f64,
    /// Steps so far.
    pub steps: u64,
    /// Particles (fluid + walls).
    pub particles: usize,
    /// Particle-steps per second of wall time so far.
    pub particle_steps_per_second: f64,
}

/// Where and how to run. Built with [`RunOptions::new`] (a restart with [`prepare_restart`]),
/// then its public fields set.
pub struct RunOptions<'a> {
    /// Output directory (created).
    pub out_dir: PathBuf,
    /// Called after every observation interval.
    pub progress: Option<&'a mut (dyn FnMut(&Progress) + Send)>,
    /// Write VTK frames (the scene's `output.frame_interval` sets how often).
    pub write_frames: bool,
    /// Set (by a signal handler, say) to stop the run at the end of the current step: it
    /// writes a checkpoint and `summary.json` with `status: interrupted`.
    pub stop: Option<Arc<AtomicBool>>,
    /// The ranks of a domain-decomposed run (MPI through `sph-mpi`, or
    /// [`ThreadComm`](crate::distributed::ThreadComm)); `None`: the ordinary run. Every rank
    /// calls [`run_scene`] with the same scene; rank 0 writes the output.
    pub comm: Option<Arc<dyn Communicator>>,
    /// The checkpoint a restart continues from, read up to the solver's records.
    resume: Option<CheckpointReader>,
}

impl RunOptions<'_> {
    /// Options writing everything into `out_dir`, without progress reporting.
    pub fn new(out_dir: impl AsRef<Path>) -> Self {
        Self {
            out_dir: out_dir.as_ref().to_path_buf(),
            progress: None,
            write_frames: true,
            stop: None,
            comm: None,
            resume: None,
        }
    }
}

/// The scene and the options that continue the run whose checkpoint (`checkpoint.bin`) is in
/// `dir`, in `dir` itself: the scene is the one the checkpoint holds (as it was run, `--set`
/// overrides included), with `overrides` applied on top (for a later `t_end`, say: a key
/// that changes the models or the particles makes a different run). Pass both to
/// [`run_scene`] (or [`run_scene_inspect`]); the run appends to the CSV files (rows after the
/// checkpoint's time are dropped first) and continues the frame numbering and `frames.pvd`.
///
/// Errors name the file: a missing checkpoint, another format version, a truncated or
/// corrupted file, a scene that no longer parses.
pub fn prepare_restart<'a>(
    dir: impl AsRef<Path>,
    overrides: &[String],
) -> SphResult<(Scene, RunOptions<'a>)> {
    let dir = dir.as_ref();
    let path = dir.join(CHECKPOINT_NAME);
    let mut r = CheckpointReader::open(&path).map_err(io_err)?;
    let text = r.text("scene").map_err(io_err)?;
    let base = r.text("base_dir").map_err(io_err)?;
    let base = (!base.is_empty()).then(|| PathBuf::from(base));
    let source = format!("scene of {}", path.display());
    let mut scene = Scene::parse_from_dir(&text, &source, overrides, base.as_deref())?;
    scene.base_dir = base;
    if scene.dimension != r.dimension() as usize || scene.device != Device::Cpu {
        return Err(SphError::Other(format!(
            "{}: checkpoint of a {}D run, the scene it holds is {}D on `{}`",
            path.display(),
            r.dimension(),
            scene.dimension,
            scene.device
        )));
    }
    let mut opts = RunOptions::new(dir);
    opts.resume = Some(r);
    Ok((scene, opts))
}

/// Write `checkpoint.bin` into `out` atomically: the scene as run, the simulation's records
/// and the run loop's.
fn write_checkpoint<const D: usize>(
    out: &Path,
    scene: &Scene,
    sim: &dyn Simulation<D>,
    state: &LoopState,
) -> SphResult<()> {
    let text = toml::to_string(scene)
        .map_err(|e| SphError::Other(format!("checkpoint: cannot write the scene: {e}")))?;
    let mut w = CheckpointWriter::new(8, D as u8);
    w.bytes("scene", text.as_bytes());
    let base = scene
        .base_dir
        .as_ref()
        .map(|b| b.to_string_lossy().into_owned())
        .unwrap_or_default();
    w.bytes("base_dir", base.as_bytes());
    sim.save_checkpoint(&mut w)?;
    state.put(&mut w);
    w.write(out.join(CHECKPOINT_NAME)).map_err(io_err)
}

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
    /// call, so the build compiles two solvers per scheme and dimension instead of five.
    fn run(self) -> SphResult<Summary> {
        match self.scene.kernel {
            KernelName::WendlandC2 => {
                choose_models(WendlandC2, self.scene, self.opts, self.inspect)
            }
            named => choose_models(named, self.scene, self.opts, self.inspect),
        }
    }
}

fn vec_of<const D: usize>(v: &[f64]) -> Vector<f64, D> {
    Vector::<f64, D>::from_fn(|k, _| v[k])
}

/// Particles of the scene: fluid blocks (hydrostatic density if asked) and tank walls.
pub fn build_particles<const D: usize>(scene: &Scene) -> SphResult<Particles<f64, D>> {
    let dp = scene.dp;
    let rho0 = scene.physics.rho0;
    let mass = rho0 * dp.powi(D as i32);
    let g = scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt();
    let eos = eos_of(scene);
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
    for (n, x) in &geom.fluid {
        let f = &fields[*n];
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
    for z in open_zones_of::<D>(scene)? {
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
    let per = periodicity_of::<D>(scene)?;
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

/// The scene's `[[inlet]]` and `[[outlet]]` zones (validated by the scene).
pub fn open_zones_of<const D: usize>(scene: &Scene) -> SphResult<Vec<OpenBoundary<f64, D>>> {
    let zone = |kind: OpenKind, z: &OpenSpec| -> SphResult<OpenBoundary<f64, D>> {
        // defaults: an outlet's velocity is zero-gradient (an inlet must name one; validated),
        // an inlet's pressure extrapolated and an outlet's 0
        let velocity = match &z.velocity {
            Some(OpenVelocitySpec::Fixed(v)) => OpenVelocity::Fixed(vec_of::<D>(v)),
            Some(OpenVelocitySpec::Rule(OpenVelocityRule::Extrapolated)) => {
                OpenVelocity::Extrapolated
            }
            Some(OpenVelocitySpec::Rule(OpenVelocityRule::ZeroGradient)) | None => {
                OpenVelocity::ZeroGradient
            }
        };
        let pressure = match (&z.pressure, kind) {
            (Some(OpenPressureSpec::Fixed(p)), _) => OpenPressure::Fixed(*p),
            (Some(OpenPressureSpec::Rule(OpenPressureRule::Hydrostatic)), _) => {
                OpenPressure::Hydrostatic
            }
            (Some(OpenPressureSpec::Rule(OpenPressureRule::ZeroGradient)), _) => {
                OpenPressure::ZeroGradient
            }
            (Some(OpenPressureSpec::Rule(OpenPressureRule::Extrapolated)), _)
            | (None, OpenKind::Inlet) => OpenPressure::Extrapolated,
            (None, OpenKind::Outlet) => OpenPressure::Fixed(0.0),
        };
        let b = OpenBoundary::new(
            kind,
            vec_of::<D>(&z.min),
            vec_of::<D>(&z.max),
            vec_of::<D>(&z.normal),
            velocity,
            pressure,
        )?;
        Ok(match z.water_level {
            Some(l) => b.with_water_level(l, D - 1),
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

pub(crate) fn periodicity_of<const D: usize>(scene: &Scene) -> SphResult<Periodicity<f64, D>> {
    let axes = scene.periodic_axes();
    match &scene.domain {
        Some(d) if axes.iter().any(|p| *p) => Periodicity::new(
            std::array::from_fn(|k| axes[k]),
            vec_of::<D>(&d.min),
            vec_of::<D>(&d.max),
        ),
        _ => Ok(Periodicity::none()),
    }
}

fn eos_of(scene: &Scene) -> Tait<f64> {
    let gamma = match scene.physics.eos {
        EosName::Linear => 1,
        EosName::Tait => scene.physics.gamma,
    };
    Tait::new(scene.physics.rho0, scene.c0(), gamma, scene.physics.p0)
}

/// The viscosity of the scene (validated), as a run-time choice.
fn viscosity_of(scene: &Scene) -> AnyViscosity<f64> {
    let p = &scene.physics;
    match p.viscosity {
        ViscosityName::Artificial => {
            AnyViscosity::Artificial(ArtificialViscosity::new(p.alpha, p.beta, 0.01))
        }
        ViscosityName::Laminar => {
            AnyViscosity::Laminar(LaminarViscosity::new(scene.morris_nu(), p.morris_epsilon))
        }
        ViscosityName::None => AnyViscosity::None,
    }
}

/// The density diffusion of the scene (validated), as a run-time choice.
fn diffusion_of(scene: &Scene) -> AnyDiffusion<f64> {
    let p = &scene.physics;
    let g = scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt();
    match p.diffusion {
        DiffusionName::Molteni => AnyDiffusion::Molteni(Molteni::new(p.delta)),
        DiffusionName::Antuono => AnyDiffusion::Antuono(Antuono::new(p.delta)),
        DiffusionName::Fourtakas => {
            AnyDiffusion::Fourtakas(Fourtakas::new(p.delta, p.rho0, g, scene.c0()))
        }
        DiffusionName::None => AnyDiffusion::None,
    }
}

/// The Riemann solver and reconstruction of `rsph` / `rale-sph` (validated by the scene).
fn riemann_of(scene: &Scene) -> (AnyRiemann<f64>, Reconstruction) {
    let p = &scene.physics;
    let riemann = match p.riemann {
        RiemannName::LowDissipation => AnyRiemann::LowDissipation(LowDissipationRiemann::default()),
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

/// One compiled solver per scheme family, kernel type and dimension: the models inside a scheme
/// (viscosity, diffusion, q-form, Riemann solver, limiter) are run-time choices, one
/// predictable branch per pair, which keeps the build to twelve solver instances (three
/// families, Wendland C2 or the run-time [`KernelName`], 2D or 3D).
fn choose_models<K: Kernel, const D: usize>(
    kernel: K,
    scene: &Scene,
    opts: RunOptions<'_>,
    inspect: Option<&mut Inspect<'_, D>>,
) -> SphResult<Summary> {
    let h = scene.h();
    let visc = viscosity_of(scene);
    // the stress term of the transport-velocity formulation (rale-sph's ALE fluxes need none)
    let tvf = scene.background_pressure().is_some();
    match scene.scheme {
        SchemeName::Rsph | SchemeName::RaleSph => {
            let (riemann, rec) = riemann_of(scene);
            let g = scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt();
            let rho0_g = scene.physics.rho0 * g;
            if scene.scheme == SchemeName::RaleSph {
                let s = RaleSph::<f64, D, _, _, _>::new(
                    eos_of(scene),
                    riemann,
                    visc,
                    h,
                    transport_of(scene),
                );
                drive::<K, D, _>(
                    kernel,
                    scene,
                    opts,
                    inspect,
                    s.with_reconstruction(rec).with_hydrostatic(rho0_g),
                )
            } else {
                let s = RiemannSph::<f64, D, _, _, _>::new(eos_of(scene), riemann, visc, h);
                drive::<K, D, _>(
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
            let s = Wcsph::<f64, D, _, PressureForm, _, _>::new(
                eos_of(scene),
                visc,
                diffusion_of(scene),
                h,
            )
            .with_pressure_form(PressureForm::of_q(scene.physics.pressure_q).unwrap_or_default())
            .with_transport_velocity(tvf);
            drive::<K, D, _>(kernel, scene, opts, inspect, s)
        }
    }
}

/// What a solver of the scene is built from, whatever its kernel and scheme: the particles,
/// the parameters, the boundary model and the open boundaries.
struct SolverInputs<const D: usize> {
    particles: Particles<f64, D>,
    params: SolverParams<f64, D>,
    boundary: AnyBoundary,
    zones: Vec<OpenBoundary<f64, D>>,
}

// Not inlined into `drive`: it is compiled once per dimension rather than per kernel and scheme.
#[inline(never)]
fn solver_inputs<const D: usize>(scene: &Scene) -> SphResult<SolverInputs<D>> {
    Ok(SolverInputs {
        particles: build_particles::<D>(scene)?,
        params: SolverParams {
            gravity: vec_of::<D>(&scene.gravity()),
            gravity_ramp: scene.physics.gravity_ramp,
            cfl: scene.time.cfl,
            integrator: scene.time.integrator,
            verlet_interval: scene.time.verlet_interval,
            dt_fixed: scene.time.dt_fixed,
            density: scene.physics.density,
            periodicity: periodicity_of::<D>(scene)?,
            resort_interval: scene.time.resort_interval,
            surface_shepard: scene.physics.surface_shepard,
            wall_velocity: scene.physics.wall_velocity,
            shifting: scene.physics.shifting,
            kernel_correction: scene.physics.kernel_correction,
            background_pressure: scene.background_pressure(),
        },
        boundary: match scene.boundary {
            BoundaryName::Dbc => AnyBoundary::Dbc(Dbc),
            BoundaryName::Mdbc => AnyBoundary::Mdbc(Mdbc::default()),
        },
        zones: open_zones_of::<D>(scene)?,
    })
}

/// Build the solver for one combination of models, and run it.
fn drive<K, const D: usize, S>(
    kernel: K,
    scene: &Scene,
    opts: RunOptions<'_>,
    inspect: Option<&mut Inspect<'_, D>>,
    scheme: S,
) -> SphResult<Summary>
where
    K: Kernel,
    S: FluidScheme<f64, D>,
{
    let SolverInputs {
        particles,
        params,
        boundary,
        zones,
    } = solver_inputs::<D>(scene)?;
    let buffers = particles.count(ParticleKind::Buffer);
    let mut solver =
        Solver::<f64, D, K, S>::with_kernel(kernel, particles, params, scheme, boundary)?;
    if !zones.is_empty() {
        // an inlet can fill the domain by its own buffer before the outlet drains anything
        solver = solver.with_open_boundaries(zones, 2 * buffers)?;
    }
    let mut opts = opts;
    if let Some(r) = opts.resume.as_mut() {
        solver.load_checkpoint(r)?;
    }
    if let Some(comm) = opts.comm.clone() {
        let radius = solver.kernel().radius();
        let p = solver.particles();
        // mDBC: a wall's density comes from the fluid around its mirror point x + 2n
        let wall_reach = if solver.boundary().ghost_nodes().is_some() {
            (0..p.len())
                .filter(|&i| p.kind[i] == ParticleKind::Boundary)
                .map(|i| p.normal[i].norm())
                .fold(0.0, f64::max)
        } else {
            0.0
        };
        let halo = Halo::<D>::new(
            comm.clone(),
            radius,
            Halo::<D>::width_for(radius, wall_reach),
            solver.params().periodicity,
        )?;
        solver = solver.with_exchange(Box::new(halo))?;
        let (summary, gathered) = run_distributed(scene, opts, &mut solver, comm)?;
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

/// What the run loop needs of a running simulation: the CPU [`Solver`], or a device
/// implementation behind [`DeviceBackend`]. Observables and output are computed from the host
/// copy of the particles, so every implementation writes the same files.
pub trait Simulation<const D: usize> {
    /// Scheme name (`wcsph`, `delta-sph`, `rsph`, …).
    fn scheme_name(&self) -> &'static str;
    /// Kernel name.
    fn kernel_name(&self) -> &'static str;
    /// Boundary model name.
    fn boundary_name(&self) -> &'static str;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// Steps taken.
    fn steps(&self) -> u64;
    /// Force evaluations so far.
    fn force_evaluations(&self) -> u64;
    /// Advance one step; returns Δt. Errors name step, time and particle on divergence.
    fn step(&mut self) -> SphResult<f64>;
    /// The particle state in host memory as of the last step (a device copies it back first).
    fn host(&mut self) -> SphResult<HostState<'_, D>>;
    /// With open boundaries: the fluid mass that has entered and left so far.
    fn open_flux(&self) -> Option<(f64, f64)> {
        None
    }
    /// The whole particle state of a CPU solver, and how many of its particles this rank owns
    /// (the first ones; all of them on one rank). `None` for a device simulation.
    fn particle_state(&self) -> Option<(&ParticleState<f64, D>, usize)> {
        None
    }
    /// The halo's statistics of a rank of a domain-decomposed run.
    fn exchange_stats(&self) -> Option<HaloStats> {
        None
    }
    /// Collective on the ranks of a split run: every rank's owned particles on rank 0, rank
    /// after rank ([`Solver::gather_owned`]); `None` on the other ranks.
    fn gather_owned(&self) -> SphResult<Option<ParticleState<f64, D>>> {
        Err(SphError::Other(format!(
            "the `{}` simulation cannot run on several ranks",
            self.scheme_name()
        )))
    }
    /// Append everything a restart needs to continue bit for bit to a checkpoint (the CPU
    /// solver: [`Solver::save_checkpoint`]). By default checkpoints are not supported.
    fn save_checkpoint(&self, w: &mut CheckpointWriter) -> SphResult<()> {
        let _ = w;
        Err(SphError::Other(format!(
            "checkpoints are not supported by the `{}` simulation",
            self.scheme_name()
        )))
    }
    /// Whether frames are written in pieces, one per rank
    /// ([`write_frame_pieces`](Self::write_frame_pieces)): a run split over ranks
    /// ([`run_distributed`]). Otherwise the run loop writes the host particles as one frame.
    fn frames_in_pieces(&self) -> bool {
        false
    }
    /// Write the frame of time `t` as pieces, every rank its own particles, and add it to
    /// `frames` (a `.pvtu` listing the pieces).
    fn write_frame_pieces(&mut self, frames: &mut FrameWriter, t: f64) -> SphResult<()> {
        let _ = (frames, t);
        Err(SphError::Other(format!(
            "the `{}` simulation does not write frames in pieces",
            self.scheme_name()
        )))
    }
    /// Replace the state by the one [`save_checkpoint`](Self::save_checkpoint) wrote.
    fn load_checkpoint(&mut self, r: &mut CheckpointReader) -> SphResult<()> {
        let _ = r;
        Err(SphError::Other(format!(
            "checkpoints are not supported by the `{}` simulation",
            self.scheme_name()
        )))
    }
}

/// The output frame of `particles` at time `t`, with each particle's `id`.
pub(crate) fn frame_of<const D: usize>(
    particles: &Particles<f64, D>,
    ids: &[u32],
    t: f64,
) -> sph_io::IoResult<Frame> {
    let mut f = Frame::from_particles(particles, t);
    f.add_scalar("id", ids.iter().map(|&i| i as f64).collect())?;
    Ok(f)
}

/// A host view of the particle state: particles in the simulation's current order, and the
/// original index of each.
pub struct HostState<'a, const D: usize> {
    /// Particle arrays.
    pub particles: &'a Particles<f64, D>,
    /// Original (scene) index of each particle.
    pub ids: &'a [u32],
}

impl<const D: usize, K, S, N> Simulation<D> for Solver<f64, D, K, S, N>
where
    K: Kernel,
    S: FluidScheme<f64, D>,
    N: NeighborVisitor<f64, D>,
{
    fn scheme_name(&self) -> &'static str {
        FluidScheme::<f64, D>::name(self.scheme())
    }
    fn kernel_name(&self) -> &'static str {
        self.kernel().kernel().name()
    }
    fn boundary_name(&self) -> &'static str {
        self.boundary().name()
    }
    fn time(&self) -> f64 {
        Solver::time(self)
    }
    fn steps(&self) -> u64 {
        Solver::steps(self)
    }
    fn force_evaluations(&self) -> u64 {
        Solver::force_evaluations(self)
    }
    fn step(&mut self) -> SphResult<f64> {
        Solver::step(self)
    }
    fn host(&mut self) -> SphResult<HostState<'_, D>> {
        Ok(HostState {
            particles: self.particles(),
            ids: self.ids(),
        })
    }
    fn open_flux(&self) -> Option<(f64, f64)> {
        (!self.open_boundaries().is_empty()).then(|| (self.inflow_mass(), self.outflow_mass()))
    }
    fn particle_state(&self) -> Option<(&ParticleState<f64, D>, usize)> {
        Some((self.state(), self.owned_len()))
    }
    fn exchange_stats(&self) -> Option<HaloStats> {
        self.exchange_stats()
    }
    fn gather_owned(&self) -> SphResult<Option<ParticleState<f64, D>>> {
        Ok(Solver::gather_owned(self)?.map(|(s, _)| s))
    }
    fn save_checkpoint(&self, w: &mut CheckpointWriter) -> SphResult<()> {
        Solver::save_checkpoint(self, w)
    }
    fn load_checkpoint(&mut self, r: &mut CheckpointReader) -> SphResult<()> {
        Solver::load_checkpoint(self, r)
    }
}

/// Run any [`Simulation`] of `scene` to `t_end`: observables, VTK frames, progress and
/// `summary.json` (always written, with `status: failed` and the error if the run diverged).
/// The simulation is a trait object: the run loop is compiled once per dimension rather than
/// once per solver type, for one virtual call per step.
pub fn run_simulation<const D: usize>(
    scene: &Scene,
    mut opts: RunOptions<'_>,
    sim: &mut dyn Simulation<D>,
) -> SphResult<Summary> {
    let out = opts.out_dir.clone();
    let (lo, hi) = scene
        .bounds()
        .ok_or_else(|| SphError::invalid("tank", "missing"))?;
    // a restart: the run loop's state at the checkpoint (the simulation has loaded its own)
    let resume = match opts.resume.take() {
        Some(mut r) => {
            let state = LoopState::take(&mut r)?;
            r.finish().map_err(io_err)?;
            Some(state)
        }
        None => None,
    };
    // CSV files: created, or on a restart reopened with the rows after the checkpoint dropped
    let t_resume = resume.as_ref().map(|_| sim.time());
    let csv = |name: &str, header: &[&str]| -> SphResult<CsvWriter> {
        match t_resume {
            Some(t) => CsvWriter::resume(out.join(name), header, t),
            None => CsvWriter::create(out.join(name), header),
        }
        .map_err(io_err)
    };
    let mut profile_due: Vec<f64> = scene.observables.profile_times.clone();
    profile_due.sort_by(f64::total_cmp);
    if let Some(r) = &resume {
        profile_due.clone_from(&r.profile_due);
    }
    let mut observer = Observer::<D> {
        front: None,
        hydro: None,
        decay: None,
        taylor_green: TaylorGreen::of(scene),
        profile: None,
        profile_due,
        y_lo: lo[D - 1],
        x_wall: lo[0],
        centre: 0.5 * (lo[0] + hi[0]),
        y_floor: lo[D - 1],
        probe: ScaledKernel::new(scene.h()),
        centerline: None,
        flux: None,
        flux_last: resume.as_ref().map_or((0.0, 0.0, 0.0), |r| r.flux_last),
        profile_window: scene
            .observables
            .profile_window
            .as_ref()
            .map_or((f64::NEG_INFINITY, f64::INFINITY), |w| (w[0], w[1])),
    };
    if scene.observables.flux {
        observer.flux = Some(csv(
            "flux.csv",
            &["t", "inflow", "outflow", "fluid_particles"],
        )?);
    }
    if scene.observables.centerline {
        let (mut blo, mut bhi) = (
            Vector::<f64, D>::repeat(f64::INFINITY),
            Vector::<f64, D>::repeat(f64::NEG_INFINITY),
        );
        for (lo, hi) in scene.fluid_extents() {
            blo = blo.inf(&vec_of::<D>(&lo));
            bhi = bhi.sup(&vec_of::<D>(&hi));
        }
        observer.centerline = Some((blo, bhi));
    }
    if scene.observables.decay {
        observer.decay = Some(csv(
            "decay.csv",
            if observer.taylor_green.is_some() {
                &["t", "kinetic_energy", "max_speed", "l1"][..]
            } else {
                &["t", "kinetic_energy", "max_speed"][..]
            },
        )?);
    }
    if scene.observables.profile {
        observer.profile = Some(csv("profile.csv", &["t", "y", "u"])?);
    }
    if scene.observables.front {
        observer.front = Some(csv("front.csv", &["t", "front"])?);
    }
    if scene.observables.hydrostatic {
        observer.hydro = Some(csv(
            "hydrostatic.csv",
            &["t", "p_bottom", "level", "kinetic_energy"],
        )?);
    }
    let mut probes = crate::probes::Probes::<D>::new(
        scene,
        &out,
        periodicity_of::<D>(scene)?,
        &csv,
        resume.as_ref().map_or(0.0, |r| r.next_probe),
    )?;
    let mut frames = if opts.write_frames && scene.output.frame_interval > 0.0 {
        Some(
            match &resume {
                Some(r) => {
                    let entries = r.frames.iter().map(|(time, file)| PvdEntry {
                        time: *time,
                        file: PathBuf::from(file),
                    });
                    FrameWriter::resume(&out, entries.collect())
                }
                None => FrameWriter::create(&out),
            }
            .map_err(io_err)?,
        )
    } else {
        None
    };
    let (fluid, walls, buffers, mass0) = if let Some(r) = &resume {
        let [f, w, b] = r.counts.map(|c| c as usize);
        (f, w, b, r.mass0)
    } else {
        let h = sim.host()?;
        let fluid = h.particles.count(ParticleKind::Fluid);
        let buffers = h.particles.count(ParticleKind::Buffer);
        (
            fluid,
            h.particles.len() - fluid - buffers,
            buffers,
            h.particles.total_mass(ParticleKind::Fluid),
        )
    };
    let mut summary = Summary {
        scene: scene.name.clone(),
        scheme: sim.scheme_name().to_string(),
        kernel: sim.kernel_name().to_string(),
        boundary: sim.boundary_name().to_string(),
        device: word(&scene.device),
        dimension: D,
        dp: scene.dp,
        h: scene.h(),
        fluid_particles: fluid,
        boundary_particles: walls,
        t_end: scene.t_end,
        ..Summary::default()
    };
    summary.set_extra("c0", scene.c0());
    summary.set_extra("rho0", scene.physics.rho0);
    summary.set_extra(
        "gravity",
        scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt(),
    );
    summary.set_extra("integrator", word(&scene.time.integrator));
    summary.set_extra("diffusion", word(&scene.physics.diffusion));
    summary.set_extra("viscosity", word(&scene.physics.viscosity));
    summary.set_extra("kernel_correction", word(&scene.physics.kernel_correction));
    if scene.observables.front {
        if let Some((lo, hi)) = scene.fluid_extents().first() {
            summary.set_extra("column_width", hi[0] - lo[0]);
            summary.set_extra("column_height", hi[D - 1] - lo[D - 1]);
        }
    }
    if scene.observables.hydrostatic {
        summary.set_extra("water_depth", scene.fluid_height());
    }
    if buffers > 0 {
        summary.set_extra("buffer_particles", buffers as f64);
    }

    let n = fluid + walls + buffers;
    let start = Instant::now();
    let wall_before = resume.as_ref().map_or(0.0, |r| r.wall_seconds);
    let mut next_frame = resume.as_ref().map_or(0.0, |r| r.next_frame);
    let mut next_obs = resume.as_ref().map_or(0.0, |r| r.next_obs);
    // checkpoints: every `checkpoint_interval` of simulated time, and on a stop request
    let ck_interval = scene.output.checkpoint_interval;
    let mut next_ckpt = resume.as_ref().map_or(ck_interval, |r| r.next_checkpoint);
    let mut interrupted = false;
    let mut checkpoint_error = None;
    let result: SphResult<()> = (|| {
        loop {
            let t = sim.time();
            let done = t >= scene.t_end;
            if observer.profile_wanted(t, done) {
                let host = sim.host()?;
                observer.observe_profile(host.particles, t, scene.dp, done)?;
            }
            if probes.due(t) {
                probes.sample(sim.host()?.particles, t)?;
            }
            let obs_due = t >= next_obs - 1e-12;
            let frame_due = frames.is_some() && t >= next_frame - 1e-12;
            // a split run writes its frames as pieces, one per rank, without gathering them
            let in_pieces = frame_due && sim.frames_in_pieces();
            if obs_due || (frame_due && !in_pieces) {
                let steps = sim.steps();
                let flux_now = sim.open_flux();
                let host = sim.host()?;
                if obs_due {
                    observer.observe(host.particles, t, scene)?;
                    if let (Some(w), Some((fin, fout))) = (&mut observer.flux, flux_now) {
                        let (t0, in0, out0) = observer.flux_last;
                        if t > t0 {
                            let fluid = host.particles.count(ParticleKind::Fluid) as f64;
                            w.write_row(&[
                                t,
                                (fin - in0) / (t - t0),
                                (fout - out0) / (t - t0),
                                fluid,
                            ])
                            .map_err(io_err)?;
                        }
                        observer.flux_last = (t, fin, fout);
                    }
                    next_obs += scene.output.observe_interval;
                    if let Some(cb) = opts.progress.as_mut() {
                        let wall = start.elapsed().as_secs_f64().max(1e-9);
                        cb(&Progress {
                            time: t,
                            t_end: scene.t_end,
                            steps,
                            particles: host.particles.len(),
                            particle_steps_per_second: host.particles.len() as f64 * steps as f64
                                / wall,
                        });
                    }
                }
                if let Some(fw) = frames.as_mut().filter(|_| frame_due && !in_pieces) {
                    fw.write(&frame_of(host.particles, host.ids, t).map_err(io_err)?)
                        .map_err(io_err)?;
                }
            }
            if let Some(fw) = frames.as_mut().filter(|_| in_pieces) {
                sim.write_frame_pieces(fw, t)?;
            }
            if frame_due {
                next_frame += scene.output.frame_interval;
            }
            if done {
                if observer.centerline.is_some() {
                    let host = sim.host()?;
                    observer.write_centerlines(host.particles, scene.dp, &out)?;
                }
                break;
            }
            let stop = opts
                .stop
                .as_ref()
                .is_some_and(|s| s.load(Ordering::Relaxed));
            let ck_due = ck_interval > 0.0 && t >= next_ckpt - 1e-12;
            if ck_due || stop {
                while ck_interval > 0.0 && next_ckpt <= t + 1e-12 {
                    next_ckpt += ck_interval;
                }
                let state = LoopState {
                    next_frame,
                    next_obs,
                    next_checkpoint: next_ckpt,
                    next_probe: probes.next_sample(),
                    frames: frames.as_ref().map_or(Vec::new(), |fw| {
                        fw.entries()
                            .iter()
                            .map(|e| {
                                let name = e.file.file_name().unwrap_or(e.file.as_os_str());
                                (e.time, name.to_string_lossy().into_owned())
                            })
                            .collect()
                    }),
                    profile_due: observer.profile_due.clone(),
                    flux_last: observer.flux_last,
                    mass0,
                    counts: [fluid, walls, buffers].map(|c| c as u64),
                    wall_seconds: wall_before + start.elapsed().as_secs_f64(),
                };
                let written = write_checkpoint(&out, scene, &*sim, &state);
                if stop {
                    // stopped: the summary says interrupted, and why no checkpoint if none
                    checkpoint_error = written.err().map(|e| e.to_string());
                    interrupted = true;
                    break;
                }
                written?;
            }
            sim.step()?;
        }
        Ok(())
    })();
    let wall = wall_before + start.elapsed().as_secs_f64();
    let n = n as f64;
    summary.steps = sim.steps();
    summary.force_evaluations = sim.force_evaluations();
    summary.t_reached = sim.time();
    summary.wall_seconds = wall;
    summary.particle_steps_per_second = n * sim.steps() as f64 / wall.max(1e-9);
    summary.force_evaluations_per_second = n * sim.force_evaluations() as f64 / wall.max(1e-9);
    let mass = sim
        .host()
        .map(|h| h.particles.total_mass(ParticleKind::Fluid))
        .unwrap_or(f64::NAN);
    // with open boundaries the fluid mass changes by what crossed them
    let (fin, fout) = sim.open_flux().unwrap_or((0.0, 0.0));
    summary.mass_error = ((mass - mass0 - fin + fout) / mass0).abs();
    if sim.open_flux().is_some() {
        summary.set_extra("inflow_mass", fin);
        summary.set_extra("outflow_mass", fout);
        summary.set_extra(
            "fluid_particles_end",
            sim.host()
                .map(|h| h.particles.count(ParticleKind::Fluid) as f64)
                .unwrap_or(f64::NAN),
        );
    }
    match result {
        Ok(()) if interrupted => {
            summary.status = RunStatus::Interrupted;
            summary.error = checkpoint_error.map(|e| format!("no checkpoint written: {e}"));
        }
        Ok(()) => summary.status = RunStatus::Completed,
        Err(e) => {
            summary.status = RunStatus::Failed;
            summary.error = Some(e.to_string());
        }
    }
    summary.write(&out).map_err(io_err)?;
    Ok(summary)
}
