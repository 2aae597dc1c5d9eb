//! [`GpuWcsph`]: the whole WCSPH / δ-SPH time step with DBC walls on the device.

use crate::constants::{KIND_BOUNDARY, KIND_FLUID, MAX_CELLS, NO_PARTICLE, WORKGROUP_SIZE};
use crate::kernels::forces::{ForceConfig, ForceKernels, GpuKernel, GpuViscosity};
use crate::kernels::gather::{Elem, Gather};
use crate::kernels::grid::{Grid, GridConfig, GridGeometry};
use crate::kernels::integrate::{IntegrateConfig, IntegrateKernels};
use crate::kernels::{encoder, read_back, real_bytes, reals_from, storage, upload, Kernel};
use crate::{GpuContext, Precision};
use sph_core::{ParticleKind, Particles, SphError, SphResult, Vector};
use sph_solver::{
    BoundaryName, DensityMode, DiffusionName, EosName, HostState, Integrator, KernelCorrection,
    PressureOffset, Scene, SchemeName, Simulation, TransportVelocity, ViscosityName, WallVelocity,
};
use std::sync::Arc;

/// Integrators available on the device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GpuIntegrator {
    Verlet,
    Symplectic,
}

/// The scene options the device path supports, or an error naming the first key it does not.
pub(crate) fn check_scene(scene: &Scene) -> SphResult<()> {
    let unsupported = |key: &str, what: &str| {
        Err(SphError::invalid(
            key,
            format!("{what} is not available on device = \"gpu\"; use device = \"cpu\""),
        ))
    };
    match scene.scheme {
        SchemeName::Wcsph | SchemeName::DeltaSph => {}
        s @ (SchemeName::Rsph | SchemeName::RaleSph) => {
            return unsupported("scheme", &format!("`{s}` (wcsph, delta-sph are)"))
        }
    }
    match scene.boundary {
        BoundaryName::Dbc => {}
        b @ BoundaryName::Mdbc => return unsupported("boundary", &format!("`{b}` (dbc is)")),
    }
    match scene.physics.density {
        DensityMode::Continuity => {}
        d @ DensityMode::Summation => {
            return unsupported("physics.density", &format!("`{d}` (continuity is)"))
        }
    }
    match scene.time.integrator {
        Integrator::Verlet | Integrator::Symplectic => {}
        i @ Integrator::PredictorCorrector => {
            return unsupported(
                "time.integrator",
                &format!("`{i}` (verlet, symplectic are)"),
            )
        }
    }
    match scene.physics.diffusion {
        DiffusionName::None | DiffusionName::Molteni | DiffusionName::Fourtakas => {}
        x @ DiffusionName::Antuono => {
            return unsupported(
                "physics.diffusion",
                &format!("`{x}` (none, molteni, fourtakas are)"),
            )
        }
    }
    // every viscosity runs on the device (a new one must be added here and below), the
    // laminar one with Morris' ε = 0.01 only (the shaders share one ε with μ_ij)
    match scene.physics.viscosity {
        ViscosityName::Laminar if scene.physics.morris_epsilon != 0.01 => {
            return unsupported(
                "physics.morris_epsilon",
                &format!("{} (0.01 is)", scene.physics.morris_epsilon),
            )
        }
        ViscosityName::Artificial | ViscosityName::Laminar | ViscosityName::None => {}
    }
    if scene.dimension != 2 && scene.dimension != 3 {
        return unsupported("dimension", &format!("{}", scene.dimension));
    }
    if scene.periodic_axes().iter().any(|p| *p) {
        return unsupported("domain.periodic", "a periodic axis");
    }
    match scene.physics.wall_velocity {
        WallVelocity::Prescribed => {}
        w @ (WallVelocity::NoSlip | WallVelocity::FreeSlip) => {
            return unsupported("physics.wall_velocity", &format!("`{w}` (wall is)"))
        }
    }
    if scene.physics.shifting != 0.0 {
        return unsupported("physics.shifting", "particle shifting");
    }
    match scene.physics.transport_velocity {
        TransportVelocity::None => {}
        t @ TransportVelocity::Adami => {
            return unsupported(
                "physics.transport_velocity",
                &format!(
                    "`{t}` (none is; the transport-velocity formulation runs on the CPU solver)"
                ),
            )
        }
    }
    match scene.physics.kernel_correction {
        KernelCorrection::None => {}
        c @ (KernelCorrection::Shepard | KernelCorrection::Mls) => {
            return unsupported(
                "physics.kernel_correction",
                &format!("`{c}` (none is; kernel corrections run on the CPU solver)"),
            )
        }
    }
    match scene.physics.pressure_offset {
        PressureOffset::None => {}
        o @ PressureOffset::LocalMean => {
            return unsupported(
                "physics.pressure_offset",
                &format!("`{o}` (none is; the pressure offset runs on the CPU solver)"),
            )
        }
    }
    if scene.wall.iter().any(|w| w.velocity.is_some()) {
        return unsupported("wall.velocity", "a moving wall");
    }
    if !scene.inlet.is_empty() || !scene.outlet.is_empty() {
        return unsupported("inlet/outlet", "open boundaries");
    }
    GpuKernel::of(scene.kernel)?;
    Ok(())
}

/// A WCSPH / δ-SPH simulation whose particle arrays stay on the device.
///
/// Each step, in one command submission: grid (counting sort), reorder every particle array by
/// cell (gather), p(ρ), the pair pass, the Δt reduction, the integrator and the state check.
/// The host reads back four reals and four integers per step (Δt, the maxima, the divergence
/// flag); [`Simulation::host`] copies the state back only when output asks for it.
pub struct GpuWcsph<const D: usize> {
    ctx: Arc<GpuContext>,
    scheme_name: &'static str,
    kernel_name: &'static str,
    n: u32,
    integrator: GpuIntegrator,
    verlet_interval: u64,
    gravity: [f64; 3],
    gravity_ramp: Option<f64>,
    // device arrays
    pos: wgpu::Buffer,
    vel: wgpu::Buffer,
    rho: wgpu::Buffer,
    press: wgpu::Buffer,
    ids: wgpu::Buffer,
    ctrl: wgpu::Buffer,
    res: wgpu::Buffer,
    cur: wgpu::Buffer,
    flags: wgpu::Buffer,
    grid: Grid,
    cells: u32,
    gather: Gather,
    /// (element kind, bind group, array, scratch) of each reordered array.
    permute: Vec<(Elem, wgpu::BindGroup, wgpu::Buffer, wgpu::Buffer)>,
    forces: ForceKernels,
    integrate: IntegrateKernels,
    bg_forces: wgpu::BindGroup,
    bg_density: wgpu::BindGroup,
    bg_integrate: wgpu::BindGroup,
    // host side
    mass0: Vec<f64>,
    kind0: Vec<ParticleKind>,
    host: Particles<f64, D>,
    host_ids: Vec<u32>,
    host_valid: bool,
    time: f64,
    steps: u64,
    force_evaluations: u64,
    have_rates: bool,
    next_dt: f64,
    rho0: f64,
}

impl<const D: usize> GpuWcsph<D> {
    /// Upload `particles` (from `sph_solver::build_particles`) and build the kernels for
    /// `scene`. Unsupported scene options are errors naming the key.
    pub fn new(
        ctx: Arc<GpuContext>,
        scene: &Scene,
        particles: Particles<f64, D>,
    ) -> SphResult<Self> {
        check_scene(scene)?;
        if scene.dimension != D {
            return Err(SphError::invalid(
                "dimension",
                format!("scene has {}, simulation built for {D}", scene.dimension),
            ));
        }
        particles.validate()?;
        particles.check_finite()?;
        let n = u32::try_from(particles.len())
            .ok()
            .filter(|&n| n < NO_PARTICLE)
            .ok_or_else(|| SphError::invalid("particles", "too many particles for the GPU path"))?;
        let b = ctx.precision.bytes();
        let vec_bytes = b * D as u64 * u64::from(n);
        if vec_bytes > ctx.max_binding() {
            return Err(SphError::invalid(
                "dp",
                format!(
                    "{n} particles need {vec_bytes} bytes per GPU buffer, the adapter allows {} \
                     (coarsen dp or use device = \"cpu\")",
                    ctx.max_binding()
                ),
            ));
        }
        let p = &scene.physics;
        let h = scene.h();
        let kernel = GpuKernel::of(scene.kernel)?;
        let g = scene.gravity();
        let gnorm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        let mut gravity = [0.0; 3];
        let mut up = [0.0; 3];
        for k in 0..D {
            gravity[k] = g[k];
            up[k] = if gnorm > 0.0 { -g[k] / gnorm } else { 0.0 };
        }
        let grid_cfg = GridConfig {
            precision: ctx.precision,
            dim: D,
            periodic: [false; 3],
            lo: [0.0; 3],
            len: [1.0; 3],
        };
        let viscosity = match p.viscosity {
            ViscosityName::Artificial => GpuViscosity::Artificial,
            ViscosityName::Laminar => GpuViscosity::Laminar,
            ViscosityName::None => GpuViscosity::None,
        };
        let diffusion = match p.diffusion {
            DiffusionName::None => 0,
            DiffusionName::Molteni => 1,
            DiffusionName::Fourtakas => 2,
            DiffusionName::Antuono => {
                return Err(SphError::invalid(
                    "physics.diffusion",
                    "antuono is not available on device = \"gpu\"",
                ))
            }
        };
        let fcfg = ForceConfig {
            grid: grid_cfg.clone(),
            kernel,
            h,
            rho0: p.rho0,
            c0: scene.c0(),
            gamma: match p.eos {
                EosName::Linear => 1,
                EosName::Tait => p.gamma,
            },
            p0: p.p0,
            viscosity,
            alpha: p.alpha,
            beta: p.beta,
            nu: scene.morris_nu(),
            epsilon: 0.01,
            diffusion,
            delta: p.delta,
            gravity_norm: gnorm,
            up,
            pressure_q: p.pressure_q,
        };
        let icfg = IntegrateConfig {
            precision: ctx.precision,
            dim: D,
            h,
            rho0: p.rho0,
            cfl: scene.time.cfl,
            dt_limit: (viscosity == GpuViscosity::Laminar)
                .then(|| 0.125 * h * h / scene.morris_nu()),
            dt_fixed: scene.time.dt_fixed,
        };
        // Fixed grid over the initial particles (walls bound the tank) plus two cells; particles
        // leaving it are clamped into edge cells, which keeps every pair (see `kernels::grid`).
        let radius = kernel.support() * h;
        let mut lo = [0.0f64; 3];
        let mut hi = [0.0f64; 3];
        let mut m = 0.0f64;
        for k in 0..D {
            lo[k] = particles
                .pos
                .iter()
                .map(|x| x[k])
                .fold(f64::INFINITY, f64::min);
            hi[k] = particles
                .pos
                .iter()
                .map(|x| x[k])
                .fold(f64::NEG_INFINITY, f64::max);
            m = m.max(lo[k].abs()).max(hi[k].abs());
            lo[k] -= 2.0 * radius;
            hi[k] += 2.0 * radius;
        }
        let eps = ctx.precision.epsilon();
        let min_cell = (radius + 16.0 * eps * m) * (1.0 + 1e-3);
        let max_cells = (4 * u64::from(n)).clamp(4096, u64::from(MAX_CELLS));
        let geom = GridGeometry::new(&grid_cfg, lo, hi, min_cell, max_cells);
        let cells = geom.cells();

        let flat = |v: &[Vector<f64, D>]| -> Vec<f64> {
            v.iter().flat_map(|x| x.iter().copied()).collect()
        };
        let prec = ctx.precision;
        let vbuf = |label: &str, data: &[f64]| {
            let buf = storage(&ctx, label, vec_bytes);
            upload(&ctx, &buf, &real_bytes(prec, data));
            buf
        };
        let sbytes = b * u64::from(n);
        let sbuf = |label: &str, data: &[f64]| {
            let buf = storage(&ctx, label, sbytes);
            upload(&ctx, &buf, &real_bytes(prec, data));
            buf
        };
        let ubuf = |label: &str, data: &[u32]| {
            let buf = storage(&ctx, label, 4 * u64::from(n));
            upload(&ctx, &buf, bytemuck::cast_slice(data));
            buf
        };
        let pos = vbuf("pos", &flat(&particles.pos));
        let vel = vbuf("vel", &flat(&particles.vel));
        let vel_prev = vbuf("vel_prev", &flat(&particles.vel));
        let rho = sbuf("rho", &particles.rho);
        let rho_prev = sbuf("rho_prev", &particles.rho);
        let mass = sbuf("mass", &particles.mass);
        let press = storage(&ctx, "press", sbytes);
        let sound = storage(&ctx, "sound", sbytes);
        let drho = storage(&ctx, "drho", sbytes);
        let acc = storage(&ctx, "acc", vec_bytes);
        let kinds: Vec<u32> = particles
            .kind
            .iter()
            .map(|k| {
                if *k == ParticleKind::Fluid {
                    KIND_FLUID
                } else {
                    KIND_BOUNDARY
                }
            })
            .collect();
        let kind = ubuf("kind", &kinds);
        let ids_host: Vec<u32> = (0..n).collect();
        let ids = ubuf("ids", &ids_host);
        let groups = n.div_ceil(WORKGROUP_SIZE);
        let partials = storage(&ctx, "partials", 3 * b * u64::from(groups));
        let ctrl = storage(&ctx, "ctrl", 4 * b);
        let res = storage(&ctx, "res", 4 * b);
        let cur = storage(&ctx, "cur", 4 * b);
        let flags = storage(&ctx, "flags", 16);
        let count = storage(&ctx, "count", 16);
        upload(&ctx, &count, bytemuck::cast_slice(&[n, 0, 0, 0]));

        let grid = Grid::new(&ctx, &grid_cfg, &pos, n, cells)?;
        grid.set_geometry(&ctx, &geom, 0.0, 0.0);
        let gather = Gather::new(&ctx, D)?;
        let mut permute = Vec::new();
        for (e, buf) in [
            (Elem::Vector, pos.clone()),
            (Elem::Vector, vel.clone()),
            (Elem::Vector, vel_prev.clone()),
            (Elem::Real, rho.clone()),
            (Elem::Real, rho_prev.clone()),
            (Elem::Real, mass.clone()),
            (Elem::Uint, kind.clone()),
            (Elem::Uint, ids.clone()),
        ] {
            let tmp = storage(&ctx, "permute scratch", buf.size());
            let bg = gather
                .kernel(e)
                .bind(&ctx, &[&grid.order, &buf, &tmp, &count]);
            permute.push((e, bg, buf, tmp));
        }
        let forces = ForceKernels::new(&ctx, &fcfg)?;
        let force_buffers = [
            &pos,
            &vel,
            &rho,
            &press,
            &sound,
            &mass,
            &kind,
            &grid.gridf,
            &grid.gridu,
            &grid.start,
            &ctrl,
            &acc,
            &drho,
            &partials,
        ];
        let bg_forces = forces.forces.bind(&ctx, &force_buffers);
        let bg_density = forces.density.bind(&ctx, &force_buffers);
        let integrate = IntegrateKernels::new(&ctx, &icfg)?;
        let bg_integrate = integrate.reduce.bind(
            &ctx,
            &[
                &pos, &vel, &rho, &vel_prev, &rho_prev, &acc, &drho, &kind, &ids, &partials, &res,
                &cur, &flags,
            ],
        );
        let integrator = match scene.time.integrator {
            Integrator::Symplectic => GpuIntegrator::Symplectic,
            Integrator::Verlet => GpuIntegrator::Verlet,
            Integrator::PredictorCorrector => {
                return Err(SphError::invalid(
                    "time.integrator",
                    "predictor-corrector is not available on device = \"gpu\"",
                ))
            }
        };
        Ok(Self {
            scheme_name: if diffusion == 0 { "wcsph" } else { "delta-sph" },
            kernel_name: if kernel == GpuKernel::WendlandC2 {
                "wendland-c2"
            } else {
                "wendland-c4"
            },
            n,
            integrator,
            verlet_interval: u64::from(scene.time.verlet_interval.max(1)),
            gravity,
            gravity_ramp: p.gravity_ramp,
            pos,
            vel,
            rho,
            press,
            ids,
            ctrl,
            res,
            cur,
            flags,
            grid,
            cells,
            gather,
            permute,
            forces,
            integrate,
            bg_forces,
            bg_density,
            bg_integrate,
            mass0: particles.mass.clone(),
            kind0: particles.kind.clone(),
            host_ids: ids_host,
            host: particles,
            host_valid: true,
            time: 0.0,
            steps: 0,
            force_evaluations: 0,
            have_rates: false,
            next_dt: 0.0,
            rho0: p.rho0,
            ctx,
        })
    }

    /// The device this simulation runs on.
    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    fn gravity_at(&self, t: f64) -> [f64; 3] {
        let s = match self.gravity_ramp {
            Some(td) if t < td => 0.5 * (((t / td) - 0.5) * std::f64::consts::PI).sin() + 0.5,
            _ => 1.0,
        };
        self.gravity.map(|g| g * s)
    }

    fn write_controls(&self, t_force: f64, euler: bool) {
        let g = self.gravity_at(t_force);
        upload(
            &self.ctx,
            &self.ctrl,
            &real_bytes(self.ctx.precision, &[g[0], g[1], g[2], 0.0]),
        );
        let groups = self.n.div_ceil(WORKGROUP_SIZE);
        upload(
            &self.ctx,
            &self.flags,
            bytemuck::cast_slice(&[NO_PARTICLE, u32::from(euler), self.n, groups]),
        );
    }

    /// Grid and reorder of every particle array by cell.
    fn encode_rebuild(&self, enc: &mut wgpu::CommandEncoder) {
        self.grid.encode(&self.ctx, enc, self.cells);
        for (e, bg, buf, tmp) in &self.permute {
            self.gather.kernel(*e).dispatch(enc, bg, self.n);
            enc.copy_buffer_to_buffer(tmp, 0, buf, 0, buf.size());
        }
    }

    /// p(ρ), the pair pass and the Δt reduction into `res`.
    fn encode_forces(&self, enc: &mut wgpu::CommandEncoder) {
        let k = &self.forces;
        k.eos.dispatch(enc, &self.bg_forces, self.n);
        k.forces.dispatch(enc, &self.bg_forces, self.n);
        self.integrate.reduce.dispatch(enc, &self.bg_integrate, 1);
    }

    fn copy_dt(&self, enc: &mut wgpu::CommandEncoder) {
        enc.copy_buffer_to_buffer(&self.res, 0, &self.cur, 0, self.res.size());
    }

    fn dispatch(&self, enc: &mut wgpu::CommandEncoder, k: &Kernel) {
        k.dispatch(enc, &self.bg_integrate, self.n);
    }

    /// Submit and read back Δt used, the next Δt and the divergence flag.
    fn finish(&mut self, enc: wgpu::CommandEncoder) -> SphResult<(f64, f64, u32)> {
        let b = self.ctx.precision.bytes();
        let out = read_back(
            &self.ctx,
            &[(&self.cur, 4 * b), (&self.res, 4 * b), (&self.flags, 16)],
            enc,
        )?;
        let cur = reals_from(self.ctx.precision, &out[0]);
        let res = reals_from(self.ctx.precision, &out[1]);
        let flags: Vec<u32> = bytemuck::pod_collect_to_vec(&out[2]);
        self.host_valid = false;
        Ok((cur[0], res[0], flags[0]))
    }

    fn diverged(&mut self, id: u32) -> SphError {
        let (step, time) = (self.steps, self.time);
        let reason = match self.host() {
            Ok(h) => match h.ids.iter().position(|&i| i == id) {
                Some(s) => {
                    let p = h.particles;
                    let (x, rho) = (p.pos[s], p.rho[s]);
                    if !rho.is_finite() || !x.iter().all(|c| c.is_finite()) {
                        format!(
                            "non-finite state (density {rho}, position {:?})",
                            x.as_slice()
                        )
                    } else {
                        format!(
                            "density {rho} outside [{}, {}] (ρ0 = {}): the run is unstable, \
                             reduce time.cfl or dp",
                            0.5 * self.rho0,
                            2.0 * self.rho0,
                            self.rho0
                        )
                    }
                }
                None => "unstable state".into(),
            },
            Err(e) => format!("unstable state ({e})"),
        };
        SphError::Diverged {
            step,
            time,
            index: id as usize,
            reason,
        }
    }
}

impl<const D: usize> Simulation<D> for GpuWcsph<D> {
    fn scheme_name(&self) -> &'static str {
        self.scheme_name
    }
    fn kernel_name(&self) -> &'static str {
        self.kernel_name
    }
    fn boundary_name(&self) -> &'static str {
        "dbc"
    }
    fn precision(&self) -> Precision {
        self.ctx.precision
    }
    fn time(&self) -> f64 {
        self.time
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn force_evaluations(&self) -> u64 {
        self.force_evaluations
    }

    fn step(&mut self) -> SphResult<f64> {
        let (dt, bad) = match self.integrator {
            GpuIntegrator::Verlet => {
                let euler = self.steps.is_multiple_of(self.verlet_interval);
                self.write_controls(self.time, euler);
                let mut enc = encoder(&self.ctx);
                self.encode_rebuild(&mut enc);
                self.encode_forces(&mut enc);
                self.copy_dt(&mut enc);
                self.dispatch(&mut enc, &self.integrate.verlet);
                self.force_evaluations += 1;
                let (dt, _, bad) = self.finish(enc)?;
                (dt, bad)
            }
            GpuIntegrator::Symplectic => {
                if !self.have_rates {
                    self.write_controls(self.time, false);
                    let mut enc = encoder(&self.ctx);
                    self.encode_rebuild(&mut enc);
                    self.encode_forces(&mut enc);
                    self.force_evaluations += 1;
                    let (_, next, _) = self.finish(enc)?;
                    self.next_dt = next;
                    self.have_rates = true;
                }
                self.write_controls(self.time + self.next_dt, false);
                let mut enc = encoder(&self.ctx);
                self.copy_dt(&mut enc);
                self.dispatch(&mut enc, &self.integrate.kick_drift);
                // acc is consumed by the kick–drift before the reorder and recomputed after it
                self.encode_rebuild(&mut enc);
                self.forces
                    .density
                    .dispatch(&mut enc, &self.bg_density, self.n);
                self.dispatch(&mut enc, &self.integrate.rho_update);
                self.encode_forces(&mut enc);
                self.dispatch(&mut enc, &self.integrate.kick);
                self.force_evaluations += 1;
                let (dt, next, bad) = self.finish(enc)?;
                self.next_dt = next;
                (dt, bad)
            }
        };
        if !(dt > 0.0) || !dt.is_finite() {
            return Err(SphError::Diverged {
                step: self.steps,
                time: self.time,
                index: 0,
                reason: format!("time step {dt} is not positive and finite"),
            });
        }
        self.time += dt;
        self.steps += 1;
        if bad != NO_PARTICLE {
            return Err(self.diverged(bad));
        }
        Ok(dt)
    }

    fn host(&mut self) -> SphResult<HostState<'_, D>> {
        if !self.host_valid {
            let prec = self.ctx.precision;
            let b = prec.bytes();
            let n = u64::from(self.n);
            let out = read_back(
                &self.ctx,
                &[
                    (&self.pos, b * D as u64 * n),
                    (&self.vel, b * D as u64 * n),
                    (&self.rho, b * n),
                    (&self.press, b * n),
                    (&self.ids, 4 * n),
                ],
                encoder(&self.ctx),
            )?;
            let pos = reals_from(prec, &out[0]);
            let vel = reals_from(prec, &out[1]);
            let rho = reals_from(prec, &out[2]);
            let press = reals_from(prec, &out[3]);
            let ids: Vec<u32> = bytemuck::pod_collect_to_vec(&out[4]);
            let h = &mut self.host;
            for s in 0..self.n as usize {
                let id = ids[s] as usize;
                h.pos[s] = Vector::<f64, D>::from_fn(|k, _| pos[s * D + k]);
                h.vel[s] = Vector::<f64, D>::from_fn(|k, _| vel[s * D + k]);
                h.rho[s] = rho[s];
                h.pressure[s] = press[s];
                h.mass[s] = self.mass0[id];
                h.kind[s] = self.kind0[id];
            }
            self.host_ids = ids;
            self.host_valid = true;
        }
        Ok(HostState {
            particles: &self.host,
            ids: &self.host_ids,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kernel corrections and the pressure offset are CPU-solver options: the device path
    /// refuses them before it starts, naming the key (no device needed for the check).
    #[test]
    fn kernel_corrections_are_refused_naming_the_key() {
        let scene = |set: &str| {
            let sets = ["boundary=dbc", "tank.layers=1"].map(String::from);
            let mut sets = sets.to_vec();
            sets.push(set.to_string());
            Scene::load("dam_break_2d", &sets).unwrap()
        };
        check_scene(&scene("physics.kernel_correction=none")).unwrap();
        check_scene(&scene("physics.pressure_offset=none")).unwrap();
        for (key, word) in [
            ("physics.kernel_correction", "shepard"),
            ("physics.kernel_correction", "mls"),
            ("physics.pressure_offset", "local-mean"),
        ] {
            let e = check_scene(&scene(&format!("{key}={word}")))
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{e}");
        }
    }
}
