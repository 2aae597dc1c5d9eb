//! The run loop: a running simulation ([`Simulation`]) stepped to the end time, with its frames,
//! observables, checkpoints, progress and `summary.json`; and the options of a run.

use crate::checkpoint::{io_err, LoopState};
use crate::distributed::{Communicator, HaloStats};
use crate::models::{word, Device, Precision};
use crate::observe::{Measurement, Measures, Observer, Partials};
use crate::scene::Scene;
use crate::solver::Solver;
use crate::state::ParticleState;
use sph_boundary::BoundaryModel;
use sph_core::{Particles, Real, SphError, SphResult};
use sph_io::{CheckpointReader, CheckpointWriter, PvdEntry, CHECKPOINT_NAME};
use sph_io::{CsvWriter, Frame, FrameWriter, RunStatus, Summary};
use sph_kernels::Kernel;
use sph_neighbors::NeighborVisitor;
use sph_schemes::FluidScheme;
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
    /// calls [`run_scene`](crate::run_scene) with the same scene; rank 0 writes the output.
    pub comm: Option<Arc<dyn Communicator>>,
    /// The checkpoint a restart continues from, read up to the solver's records.
    pub(crate) resume: Option<CheckpointReader>,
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
/// [`run_scene`](crate::run_scene) (or [`run_scene_inspect`](crate::run_scene_inspect)); the run appends to the CSV files (rows after the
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
    let mut w = CheckpointWriter::new(sim.precision().bytes() as u8, D as u8);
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

/// What the run loop needs of a running simulation: the CPU [`Solver`], or a device
/// implementation behind [`DeviceBackend`](crate::DeviceBackend). Observables and output are
/// computed from the host copy of the particles (a split run's from every rank's own,
/// [`measure`](Self::measure)), so every implementation writes the same files.
pub trait Simulation<const D: usize> {
    /// Scheme name (`wcsph`, `delta-sph`, `rsph`, …).
    fn scheme_name(&self) -> &'static str;
    /// Kernel name.
    fn kernel_name(&self) -> &'static str;
    /// Boundary model name.
    fn boundary_name(&self) -> &'static str;
    /// The float type the simulation computes in (`summary.json`'s `precision`).
    fn precision(&self) -> Precision {
        Precision::F64
    }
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
    /// `what` of `measures` at time `t` over every particle, as sums and maxima. One
    /// simulation measures its host particles; a split run has every rank measure its own and
    /// reduces the shares, so no rank gathers particles to measure.
    fn measure(
        &mut self,
        measures: &mut Measures<D>,
        what: Measurement,
        t: f64,
    ) -> SphResult<Partials> {
        let h = self.host()?;
        measures.partials(what, h.particles, h.particles.len(), t)
    }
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
    /// ([`run_distributed`](crate::distributed::run_distributed)). Otherwise the run loop writes the host particles as one frame.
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

/// A CPU solver in f32 (`precision = "f32"`), seen by the run loop through f64 host arrays:
/// the particles are widened, exactly, when the run loop asks for them (observables, frames,
/// probes), at most once per step, so observables and output are those of an f64 run of the
/// same particles. Checkpoints hold the f32 values widened, so a restart continues bit for bit.
pub(crate) struct Widened<const D: usize, K: Kernel, S: FluidScheme<f32, D>> {
    solver: Solver<f32, D, K, S>,
    host: Particles<f64, D>,
    /// The step the host arrays hold (`None`: not filled yet).
    host_step: Option<u64>,
}

impl<const D: usize, K: Kernel, S: FluidScheme<f32, D>> Widened<D, K, S> {
    pub(crate) fn new(solver: Solver<f32, D, K, S>) -> Self {
        Self {
            solver,
            host: Particles::new(),
            host_step: None,
        }
    }
}

impl<const D: usize, K: Kernel, S: FluidScheme<f32, D>> Simulation<D> for Widened<D, K, S> {
    fn scheme_name(&self) -> &'static str {
        FluidScheme::<f32, D>::name(self.solver.scheme())
    }
    fn kernel_name(&self) -> &'static str {
        self.solver.kernel().kernel().name()
    }
    fn boundary_name(&self) -> &'static str {
        self.solver.boundary().name()
    }
    fn precision(&self) -> Precision {
        Precision::F32
    }
    fn time(&self) -> f64 {
        self.solver.time()
    }
    fn steps(&self) -> u64 {
        self.solver.steps()
    }
    fn force_evaluations(&self) -> u64 {
        self.solver.force_evaluations()
    }
    fn step(&mut self) -> SphResult<f64> {
        self.solver.step().map(f32::to_f64)
    }
    fn host(&mut self) -> SphResult<HostState<'_, D>> {
        let step = self.solver.steps();
        if self.host_step != Some(step) {
            self.solver.particles().cast_into(&mut self.host);
            self.host_step = Some(step);
        }
        Ok(HostState {
            particles: &self.host,
            ids: self.solver.ids(),
        })
    }
    fn open_flux(&self) -> Option<(f64, f64)> {
        (!self.solver.open_boundaries().is_empty()).then(|| {
            (
                self.solver.inflow_mass().to_f64(),
                self.solver.outflow_mass().to_f64(),
            )
        })
    }
    fn save_checkpoint(&self, w: &mut CheckpointWriter) -> SphResult<()> {
        self.solver.save_checkpoint(w)
    }
    fn load_checkpoint(&mut self, r: &mut CheckpointReader) -> SphResult<()> {
        self.host_step = None;
        self.solver.load_checkpoint(r)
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
    let mut measures = Measures::<D>::new(scene)?;
    let mut observer = Observer {
        front: None,
        hydro: None,
        decay: None,
        profile: None,
        profile_due,
        flux: None,
        flux_last: resume.as_ref().map_or((0.0, 0.0, 0.0), |r| r.flux_last),
    };
    if scene.observables.flux {
        observer.flux = Some(csv(
            "flux.csv",
            &["t", "inflow", "outflow", "fluid_particles"],
        )?);
    }
    if scene.observables.decay {
        observer.decay = Some(csv(
            "decay.csv",
            if measures.taylor_green.is_some() {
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
        let t = sim
            .measure(&mut measures, Measurement::Totals, sim.time())?
            .totals();
        (
            t.fluid,
            t.particles - t.fluid - t.buffers,
            t.buffers,
            t.fluid_mass,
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
    summary.set_extra("pressure_offset", word(&scene.physics.pressure_offset));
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
                let r = sim.measure(&mut measures, Measurement::Profile, t)?;
                observer.write_profile(&measures, &r, t)?;
            }
            if probes.due(t) {
                let r = sim.measure(&mut measures, Measurement::Probes, t)?;
                probes.write(&measures.places, &r.sums, t)?;
            }
            let obs_due = t >= next_obs - 1e-12;
            let frame_due = frames.is_some() && t >= next_frame - 1e-12;
            // a split run writes its frames as pieces, one per rank, without gathering them
            let in_pieces = frame_due && sim.frames_in_pieces();
            if obs_due {
                let steps = sim.steps();
                let flux_now = sim.open_flux();
                let r = sim.measure(&mut measures, Measurement::Observables, t)?;
                let counts = observer.observe(&measures, &r, t)?;
                if let (Some(w), Some((fin, fout))) = (&mut observer.flux, flux_now) {
                    let (t0, in0, out0) = observer.flux_last;
                    if t > t0 {
                        w.write_row(&[
                            t,
                            (fin - in0) / (t - t0),
                            (fout - out0) / (t - t0),
                            counts.fluid as f64,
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
                        particles: counts.particles,
                        particle_steps_per_second: counts.particles as f64 * steps as f64 / wall,
                    });
                }
            }
            if let Some(fw) = frames.as_mut().filter(|_| frame_due && !in_pieces) {
                let host = sim.host()?;
                fw.write(&frame_of(host.particles, host.ids, t).map_err(io_err)?)
                    .map_err(io_err)?;
            }
            if let Some(fw) = frames.as_mut().filter(|_| in_pieces) {
                sim.write_frame_pieces(fw, t)?;
            }
            if frame_due {
                next_frame += scene.output.frame_interval;
            }
            if done {
                if measures.centerline.is_some() {
                    let r = sim.measure(&mut measures, Measurement::Centerlines, t)?;
                    observer.write_centerlines(&measures, &r, &out)?;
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
    summary.set_extra("precision", sim.precision().as_str());
    let totals = sim
        .measure(&mut measures, Measurement::Totals, sim.time())
        .map(|r| r.totals());
    let mass = totals.as_ref().map_or(f64::NAN, |t| t.fluid_mass);
    // with open boundaries the fluid mass changes by what crossed them
    let (fin, fout) = sim.open_flux().unwrap_or((0.0, 0.0));
    summary.mass_error = ((mass - mass0 - fin + fout) / mass0).abs();
    if sim.open_flux().is_some() {
        summary.set_extra("inflow_mass", fin);
        summary.set_extra("outflow_mass", fout);
        summary.set_extra(
            "fluid_particles_end",
            totals.as_ref().map_or(f64::NAN, |t| t.fluid as f64),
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
