//! The generic solver: neighbour search, pair loop, integrator, time-step control.

use rayon::prelude::*;
use sph_boundary::BoundaryModel;
use sph_core::{ParticleKind, Particles, PermuteScratch, Real, SphError, SphResult, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::{CellLinkedList, Periodicity};
use sph_schemes::{EquationOfState, FluidScheme, PairData, PairRates, ParticleData};

/// Time integrators (lecture, "WCSPH scheme"; DualSPHysics' Verlet).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// Verlet (Verlet 1967, as in DualSPHysics): v^{n+1} = v^{n−1} + 2Δt a^n, with an Euler step
    /// every `verlet_interval` steps to couple the two leapfrog chains. One force evaluation.
    Verlet,
    /// Kick–drift–kick leapfrog: half kick, drift, forces at the new positions, half kick. One
    /// force evaluation per step (the last one is reused).
    Symplectic,
    /// Midpoint predictor–corrector (Monaghan 1989): forces at t^n, predictor to t^{n+½},
    /// forces there, corrector. Two force evaluations per step.
    PredictorCorrector,
}

impl Integrator {
    /// Parse a scene name.
    pub fn parse(name: &str) -> SphResult<Self> {
        match name {
            "verlet" => Ok(Self::Verlet),
            "symplectic" => Ok(Self::Symplectic),
            "predictor-corrector" => Ok(Self::PredictorCorrector),
            x => Err(SphError::invalid(
                "time.integrator",
                format!("unknown `{x}`"),
            )),
        }
    }
}

/// How fluid density is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DensityMode {
    /// Dρ/Dt by the continuity equation (with the scheme's diffusion term).
    Continuity,
    /// ρ_i = Σ_j m_j W_ij, recomputed before every force evaluation.
    Summation,
}

/// Solver parameters (plain data, documented defaults in the scene module).
#[derive(Clone, Copy, Debug)]
pub struct SolverParams<T: Real, const D: usize> {
    /// Gravity vector.
    pub gravity: Vector<T, D>,
    /// Gravity ramp time (Adami et al. 2012), if any.
    pub gravity_ramp: Option<T>,
    /// CFL number.
    pub cfl: T,
    /// Integrator.
    pub integrator: Integrator,
    /// Verlet correction interval.
    pub verlet_interval: u32,
    /// Fixed Δt instead of the CFL-based one.
    pub dt_fixed: Option<T>,
    /// Density evaluation.
    pub density: DensityMode,
    /// Periodic directions.
    pub periodicity: Periodicity<T, D>,
    /// Reorder particles by cell every N steps.
    pub resort_interval: u32,
}

/// What the pair physics reads of particle `i`.
#[inline(always)]
fn particle_data<T: Real, const D: usize>(
    p: &Particles<T, D>,
    sound: &[T],
    i: usize,
) -> ParticleData<T, D> {
    ParticleData {
        vel: p.vel[i],
        rho: p.rho[i],
        p: p.pressure[i],
        mass: p.mass[i],
        c: sound[i],
    }
}

/// Per-block buffers of the symmetric pair loop: contributions to particles after the block
/// (a window of them, and the rare ones beyond it) and the block's largest |μ_ij|.
#[derive(Clone, Debug)]
struct BlockScratch<T: Real, const D: usize> {
    acc: Vec<Vector<T, D>>,
    drho: Vec<T>,
    overflow: Vec<(u32, Vector<T, D>, T)>,
    mu: T,
}

impl<T: Real, const D: usize> Default for BlockScratch<T, D> {
    fn default() -> Self {
        Self {
            acc: Vec::new(),
            drho: Vec::new(),
            overflow: Vec::new(),
            mu: T::zero(),
        }
    }
}

/// One force evaluation's rates and the time-step information it yields.
#[derive(Clone, Debug, Default)]
struct Rates<T: Real, const D: usize> {
    acc: Vec<Vector<T, D>>,
    drho: Vec<T>,
}

/// A WCSPH-family solver generic over float `T`, dimension `D`, kernel `K`, scheme `S` and
/// boundary model `B`. The step reads like the algorithm: search, pressure, pair loop, integrate.
pub struct Solver<T: Real, const D: usize, K: Kernel, S: FluidScheme<T, D>, B: BoundaryModel> {
    /// Particle state (fluid and walls).
    pub particles: Particles<T, D>,
    /// Original index of each particle (particles are reordered by cell).
    pub ids: Vec<u32>,
    params: SolverParams<T, D>,
    kernel: ScaledKernel<K, T, D>,
    scheme: S,
    boundary: B,
    cll: CellLinkedList<T, D>,
    sound: Vec<T>,
    rates: Rates<T, D>,
    // integrator state
    vel_prev: Vec<Vector<T, D>>,
    rho_prev: Vec<T>,
    pos0: Vec<Vector<T, D>>,
    vel0: Vec<Vector<T, D>>,
    rho0_state: Vec<T>,
    have_rates: bool,
    up: Vector<T, D>,
    time: T,
    steps: u64,
    force_evaluations: u64,
    last_dt: T,
    /// Symplectic: Δt for the next step, from the evaluation that ended this one.
    next_dt: T,
    scratch: PermuteScratch<T, D>,
    tmp_vec: Vec<Vector<T, D>>,
    tmp_scalar: Vec<T>,
    tmp_ids: Vec<u32>,
    order: Vec<u32>,
    needs_resort: bool,
    blocks: Vec<BlockScratch<T, D>>,
}

impl<T, const D: usize, K, S, B> Solver<T, D, K, S, B>
where
    T: Real,
    K: Kernel,
    S: FluidScheme<T, D>,
    B: BoundaryModel,
{
    /// Assemble a solver. Validates the particle arrays and the parameters.
    pub fn new(
        particles: Particles<T, D>,
        params: SolverParams<T, D>,
        scheme: S,
        boundary: B,
    ) -> SphResult<Self> {
        particles.validate()?;
        particles.check_finite()?;
        if !(params.cfl > T::zero()) {
            return Err(SphError::invalid("time.cfl", "must be positive"));
        }
        let h = scheme.h();
        if !(h > T::zero()) {
            return Err(SphError::invalid("h", "smoothing length must be positive"));
        }
        let kernel = ScaledKernel::<K, T, D>::new(h);
        let n = particles.len();
        let gnorm = params.gravity.norm();
        let up = if gnorm > T::zero() {
            -params.gravity / gnorm
        } else {
            Vector::zeros()
        };
        let mut s = Self {
            ids: (0..n as u32).collect(),
            cll: CellLinkedList::new(kernel.radius(), params.periodicity),
            kernel,
            params,
            scheme,
            boundary,
            sound: vec![T::zero(); n],
            rates: Rates {
                acc: vec![Vector::zeros(); n],
                drho: vec![T::zero(); n],
            },
            vel_prev: particles.vel.clone(),
            rho_prev: particles.rho.clone(),
            pos0: Vec::new(),
            vel0: Vec::new(),
            rho0_state: Vec::new(),
            have_rates: false,
            up,
            time: T::zero(),
            steps: 0,
            force_evaluations: 0,
            last_dt: T::zero(),
            next_dt: T::zero(),
            scratch: PermuteScratch::default(),
            tmp_vec: Vec::new(),
            tmp_scalar: Vec::new(),
            tmp_ids: Vec::new(),
            order: Vec::new(),
            needs_resort: true,
            blocks: Vec::new(),
            particles,
        };
        s.update_pressure();
        // Probes and observers may query the neighbour structure before the first step.
        s.cll.build(&s.particles.pos)?;
        Ok(s)
    }

    /// Simulated time.
    pub fn time(&self) -> T {
        self.time
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Force evaluations so far (two per step for the predictor–corrector).
    pub fn force_evaluations(&self) -> u64 {
        self.force_evaluations
    }
    /// The last Δt.
    pub fn last_dt(&self) -> T {
        self.last_dt
    }
    /// The scheme.
    pub fn scheme(&self) -> &S {
        &self.scheme
    }
    /// The smoothing kernel at h.
    pub fn kernel(&self) -> &ScaledKernel<K, T, D> {
        &self.kernel
    }
    /// The cell list of the last force evaluation (for probes).
    pub fn cell_list(&self) -> &CellLinkedList<T, D> {
        &self.cll
    }

    fn gravity_at(&self, t: T) -> Vector<T, D> {
        match self.params.gravity_ramp {
            Some(td) if t < td => {
                let pi = T::lit(std::f64::consts::PI);
                let s = T::lit(0.5) * (((t / td) - T::lit(0.5)) * pi).sin() + T::lit(0.5);
                self.params.gravity * s
            }
            _ => self.params.gravity,
        }
    }

    fn update_pressure(&mut self) {
        let eos = *self.scheme.eos();
        let p = &mut self.particles;
        p.pressure
            .par_iter_mut()
            .zip(self.sound.par_iter_mut())
            .zip(p.rho.par_iter())
            .with_min_len(1024)
            .for_each(|((pr, c), &rho)| {
                *pr = eos.pressure(rho);
                *c = eos.sound_speed(rho);
            });
    }

    /// Reorder every per-particle array by cell (cache locality of the pair loop).
    fn resort(&mut self) -> SphResult<()> {
        self.cll
            .build(&self.particles.pos)
            .map_err(|e| self.name_error(e))?;
        self.order.clear();
        self.order.extend_from_slice(self.cll.order());
        let order = &self.order;
        self.particles.permute(order, &mut self.scratch)?;
        fn gather<X: Copy>(v: &mut Vec<X>, order: &[u32], tmp: &mut Vec<X>) {
            if v.len() == order.len() {
                tmp.clear();
                tmp.extend(order.iter().map(|&o| v[o as usize]));
                std::mem::swap(v, tmp);
            }
        }
        gather(&mut self.ids, order, &mut self.tmp_ids);
        gather(&mut self.vel_prev, order, &mut self.tmp_vec);
        gather(&mut self.rates.acc, order, &mut self.tmp_vec);
        gather(&mut self.rho_prev, order, &mut self.tmp_scalar);
        gather(&mut self.rates.drho, order, &mut self.tmp_scalar);
        gather(&mut self.sound, order, &mut self.tmp_scalar);
        // The cell structure already describes the permuted arrays.
        self.cll.mark_permuted();
        Ok(())
    }

    fn name_error(&self, e: SphError) -> SphError {
        match e {
            SphError::NonFinite {
                index,
                field,
                value,
            } => SphError::Diverged {
                step: self.steps,
                time: self.time.to_f64(),
                index: self.ids.get(index).copied().unwrap_or(index as u32) as usize,
                reason: format!("{field} is not finite ({value})"),
            },
            e => e,
        }
    }

    /// Summation density ρ_i = Σ_j m_j W_ij (self term included) for fluid particles.
    fn summation_density(&mut self) {
        let k = self.kernel;
        let cll = &self.cll;
        let p = &self.particles;
        let w0 = k.w(T::zero());
        let (pos, mass, kind) = (&p.pos, &p.mass, &p.kind);
        self.tmp_scalar.clear();
        self.tmp_scalar.resize(p.len(), T::zero());
        self.tmp_scalar
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, out)| {
                if kind[i] != ParticleKind::Fluid {
                    return;
                }
                let mut rho = mass[i] * w0;
                cll.for_each_neighbor(&pos[i], i, |j, _, r2| rho += mass[j] * k.w(r2.sqrt()));
                *out = rho;
            });
        let p = &mut self.particles;
        for (i, r) in self.tmp_scalar.iter().enumerate() {
            if p.kind[i] == ParticleKind::Fluid {
                p.rho[i] = *r;
            }
        }
    }

    /// One force evaluation at time `t`: neighbour search, pressure, pair loop. Returns the
    /// CFL time step (DualSPHysics' criteria: force sqrt(h/|a|) and acoustic–viscous
    /// h/(c + max|μ_ij|)).
    fn evaluate(&mut self, t: T) -> SphResult<T> {
        self.refresh_neighbors()?;
        self.force_pass(t)
    }

    /// Rebuild the cell list, reordering all particle arrays by cell when a resort is due.
    fn refresh_neighbors(&mut self) -> SphResult<()> {
        if std::mem::take(&mut self.needs_resort) {
            self.resort()
        } else {
            self.cll
                .build(&self.particles.pos)
                .map_err(|e| self.name_error(e))
        }
    }

    /// Density rates Dρ/Dt only, at the current positions and velocities (the cell list must be
    /// current). Used by the kick–drift–kick integrator to drift ρ with the half-step velocity.
    fn density_pass(&mut self) {
        let kernel = self.kernel;
        let scheme = &self.scheme;
        let cll = &self.cll;
        let p = &self.particles;
        let sound = &self.sound;
        let up = self.up;
        let walls_evolve = self.boundary.evolves_wall_density();
        let (pos, kind) = (&p.pos, &p.kind);
        let data = |i: usize| particle_data(p, sound, i);
        self.rates
            .drho
            .par_iter_mut()
            .enumerate()
            .with_min_len(128)
            .for_each(|(i, drho)| {
                let pi = data(i);
                let mut d = T::zero();
                if kind[i] == ParticleKind::Fluid || walls_evolve {
                    cll.for_each_neighbor(&pos[i], i, |j, x_ij, r2| {
                        let pair = PairData {
                            x_ij,
                            r2,
                            f: kernel.f(r2.sqrt()),
                            z_ij: x_ij.dot(&up),
                        };
                        let pj = data(j);
                        d += match (
                            kind[i] == ParticleKind::Fluid,
                            kind[j] == ParticleKind::Fluid,
                        ) {
                            (true, true) => scheme.fluid_pair(&pi, &pj, &pair).drho,
                            (true, false) => scheme.wall_pair(&pi, &pj, &pair).drho,
                            (false, true) => scheme.wall_density_rate(&pi, &pj, &pair),
                            (false, false) => T::zero(),
                        };
                    });
                }
                *drho = d;
            });
    }

    /// Pressure, then the fused pair loop for accelerations and density rates (the cell list must
    /// be current). Returns the CFL time step.
    fn force_pass(&mut self, t: T) -> SphResult<T> {
        if self.params.density == DensityMode::Summation {
            self.summation_density();
        }
        self.update_pressure();
        let gravity = self.gravity_at(t);
        let kernel = self.kernel;
        let scheme = &self.scheme;
        let cll = &self.cll;
        let p = &self.particles;
        let sound = &self.sound;
        let up = self.up;
        let walls_evolve = self.boundary.evolves_wall_density();
        let (pos, kind) = (&p.pos, &p.kind);
        let data = |i: usize| particle_data(p, sound, i);
        // Symmetric pair loop: every pair is evaluated once, from its lower index, and both
        // particles receive their share (Newton's third law by construction). Particles are
        // split into contiguous blocks; a block owns its slice of the rate arrays and spills
        // contributions to later particles into its own window buffer, merged afterwards, so
        // threads never write to the same memory.
        let n = p.len();
        let threads = rayon::current_num_threads().max(1);
        let nblocks = (4 * threads).min(n / 512).max(1);
        let block_len = n.div_ceil(nblocks).max(1);
        let window = 2 * block_len;
        if self.blocks.len() < nblocks {
            self.blocks.resize_with(nblocks, BlockScratch::default);
        }
        let zero = Vector::<T, D>::zeros();
        self.rates
            .acc
            .par_chunks_mut(block_len)
            .zip(self.rates.drho.par_chunks_mut(block_len))
            .zip(self.blocks.par_iter_mut())
            .enumerate()
            .for_each(|(b, ((acc, drho), scratch))| {
                let start = b * block_len;
                let end = start + acc.len();
                let spill_len = window.min(n - end);
                acc.fill(zero);
                drho.fill(T::zero());
                scratch.acc.clear();
                scratch.acc.resize(spill_len, zero);
                scratch.drho.clear();
                scratch.drho.resize(spill_len, T::zero());
                scratch.overflow.clear();
                scratch.mu = T::zero();
                for i in start..end {
                    let fluid_i = kind[i] == ParticleKind::Fluid;
                    if !fluid_i && !walls_evolve {
                        continue;
                    }
                    let pi = data(i);
                    let (mut a_i, mut d_i, mut mu) = (zero, T::zero(), scratch.mu);
                    cll.for_each_neighbor_after(&pos[i], i, |j, x_ij, r2| {
                        let fluid_j = kind[j] == ParticleKind::Fluid;
                        if !fluid_i && !fluid_j {
                            return;
                        }
                        let pair = PairData {
                            x_ij,
                            r2,
                            f: kernel.f(r2.sqrt()),
                            z_ij: x_ij.dot(&up),
                        };
                        let pj = data(j);
                        let back = || PairData {
                            x_ij: -x_ij,
                            z_ij: -pair.z_ij,
                            ..pair
                        };
                        let (ri, rj) = match (fluid_i, fluid_j) {
                            (true, true) => scheme.fluid_pair_both(&pi, &pj, &pair),
                            (true, false) => {
                                let ri = scheme.wall_pair(&pi, &pj, &pair);
                                let dj = if walls_evolve {
                                    scheme.wall_density_rate(&pj, &pi, &back())
                                } else {
                                    T::zero()
                                };
                                (
                                    ri,
                                    PairRates {
                                        drho: dj,
                                        acc: zero,
                                        mu: T::zero(),
                                    },
                                )
                            }
                            _ => {
                                let rj = scheme.wall_pair(&pj, &pi, &back());
                                let di = scheme.wall_density_rate(&pi, &pj, &pair);
                                (
                                    PairRates {
                                        drho: di,
                                        acc: zero,
                                        mu: rj.mu,
                                    },
                                    rj,
                                )
                            }
                        };
                        a_i += ri.acc;
                        d_i += ri.drho;
                        mu = mu.max(ri.mu);
                        if j < end {
                            acc[j - start] += rj.acc;
                            drho[j - start] += rj.drho;
                        } else if j - end < spill_len {
                            scratch.acc[j - end] += rj.acc;
                            scratch.drho[j - end] += rj.drho;
                        } else {
                            scratch.overflow.push((j as u32, rj.acc, rj.drho));
                        }
                    });
                    acc[i - start] += a_i;
                    drho[i - start] += d_i;
                    scratch.mu = mu;
                }
            });
        let mut mu_max = T::zero();
        for (b, scratch) in self.blocks.iter().take(nblocks).enumerate() {
            let end = ((b + 1) * block_len).min(n);
            for (k, (a, d)) in scratch.acc.iter().zip(&scratch.drho).enumerate() {
                self.rates.acc[end + k] += *a;
                self.rates.drho[end + k] += *d;
            }
            for &(j, a, d) in &scratch.overflow {
                self.rates.acc[j as usize] += a;
                self.rates.drho[j as usize] += d;
            }
            mu_max = mu_max.max(scratch.mu);
        }
        let (acc_max, c_max) = self
            .rates
            .acc
            .par_iter_mut()
            .zip(sound.par_iter())
            .zip(kind.par_iter())
            .with_min_len(1024)
            .map(|((a, &c), k)| {
                if *k == ParticleKind::Fluid {
                    *a += gravity;
                    (a.norm(), c)
                } else {
                    *a = zero;
                    (T::zero(), c)
                }
            })
            .reduce(
                || (T::zero(), T::zero()),
                |x, y| (x.0.max(y.0), x.1.max(y.1)),
            );
        self.force_evaluations += 1;
        self.have_rates = true;
        let h = self.kernel.h();
        let dt_f = if acc_max > T::zero() {
            (h / acc_max).sqrt()
        } else {
            T::lit(f64::INFINITY)
        };
        let dt_cv = h / (c_max + mu_max);
        let dt = self.params.cfl * dt_f.min(dt_cv).min(self.scheme.dt_limit());
        Ok(self.params.dt_fixed.unwrap_or(dt))
    }

    /// Advance one time step; returns Δt. On instability the error names step, time and particle.
    pub fn step(&mut self) -> SphResult<T> {
        self.needs_resort = self
            .steps
            .is_multiple_of(self.params.resort_interval as u64);
        let rho0 = self.scheme.eos().rho0();
        let dt = match self.params.integrator {
            Integrator::Verlet => self.step_verlet(rho0)?,
            Integrator::Symplectic => self.step_symplectic(rho0)?,
            Integrator::PredictorCorrector => self.step_predictor_corrector(rho0)?,
        };
        self.time += dt;
        self.steps += 1;
        self.last_dt = dt;
        self.check_state(rho0)?;
        Ok(dt)
    }

    fn step_verlet(&mut self, rho0: T) -> SphResult<T> {
        let dt = self.evaluate(self.time)?;
        let euler = self
            .steps
            .is_multiple_of(self.params.verlet_interval as u64);
        let two_dt = dt + dt;
        let half_dt2 = T::lit(0.5) * dt * dt;
        let b = self.boundary;
        let p = &mut self.particles;
        let rates = &self.rates;
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.rho.par_iter_mut())
            .zip(self.vel_prev.par_iter_mut())
            .zip(self.rho_prev.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, ((((x, v), rho), vp), rp))| {
                let (a, d) = (rates.acc[i], rates.drho[i]);
                let (v_old, rho_old) = (*v, *rho);
                if p.kind[i] == ParticleKind::Fluid {
                    *x += *v * dt + a * half_dt2;
                    *v = if euler { *v + a * dt } else { *vp + a * two_dt };
                    *rho = if euler {
                        *rho + d * dt
                    } else {
                        *rp + d * two_dt
                    };
                } else {
                    let r = if euler {
                        *rho + d * dt
                    } else {
                        *rp + d * two_dt
                    };
                    *rho = b.correct_wall_density(r, rho0);
                }
                *vp = v_old;
                *rp = rho_old;
            });
        Ok(dt)
    }

    /// Kick–drift–kick: v^{n+½} = v^n + ½Δt a^n; x^{n+1} = x^n + Δt v^{n+½};
    /// ρ^{n+1} = ρ^n + Δt Dρ(x^{n+1}, v^{n+½}); a^{n+1} at (x^{n+1}, ρ^{n+1});
    /// v^{n+1} = v^{n+½} + ½Δt a^{n+1}. Density is drifted like a position, with the half-step
    /// velocity, so that the acoustic coupling of v and ρ stays staggered (drifting ρ with rates
    /// from the force evaluation instead made the dam break unstable at CFL 0.2). Costs one force
    /// evaluation plus one density-rate pass per step.
    fn step_symplectic(&mut self, rho0: T) -> SphResult<T> {
        if !self.have_rates {
            self.next_dt = self.evaluate(self.time)?;
        }
        let dt = self.next_dt;
        let half = T::lit(0.5) * dt;
        let b = self.boundary;
        {
            let p = &mut self.particles;
            let rates = &self.rates;
            p.pos
                .par_iter_mut()
                .zip(p.vel.par_iter_mut())
                .enumerate()
                .with_min_len(1024)
                .for_each(|(i, (x, v))| {
                    if p.kind[i] == ParticleKind::Fluid {
                        *v += rates.acc[i] * half;
                        *x += *v * dt;
                    }
                });
        }
        self.refresh_neighbors()?;
        self.density_pass();
        {
            let p = &mut self.particles;
            let rates = &self.rates;
            p.rho
                .par_iter_mut()
                .enumerate()
                .with_min_len(1024)
                .for_each(|(i, rho)| {
                    let r = *rho + rates.drho[i] * dt;
                    *rho = if p.kind[i] == ParticleKind::Fluid {
                        r
                    } else {
                        b.correct_wall_density(r, rho0)
                    };
                });
        }
        self.next_dt = self.force_pass(self.time + dt)?;
        let p = &mut self.particles;
        let rates = &self.rates;
        p.vel
            .par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, v)| {
                if p.kind[i] == ParticleKind::Fluid {
                    *v += rates.acc[i] * half;
                }
            });
        Ok(dt)
    }

    fn step_predictor_corrector(&mut self, rho0: T) -> SphResult<T> {
        let dt = self.evaluate(self.time)?;
        let half = T::lit(0.5) * dt;
        let b = self.boundary;
        self.pos0.clone_from(&self.particles.pos);
        self.vel0.clone_from(&self.particles.vel);
        self.rho0_state.clone_from(&self.particles.rho);
        {
            let p = &mut self.particles;
            let rates = &self.rates;
            p.pos
                .par_iter_mut()
                .zip(p.vel.par_iter_mut())
                .zip(p.rho.par_iter_mut())
                .enumerate()
                .with_min_len(1024)
                .for_each(|(i, ((x, v), rho))| {
                    if p.kind[i] == ParticleKind::Fluid {
                        *x += *v * half;
                        *v += rates.acc[i] * half;
                        *rho += rates.drho[i] * half;
                    } else {
                        *rho = b.correct_wall_density(*rho + rates.drho[i] * half, rho0);
                    }
                });
        }
        self.evaluate(self.time + half)?;
        let p = &mut self.particles;
        let rates = &self.rates;
        let (x0, v0, r0) = (&self.pos0, &self.vel0, &self.rho0_state);
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.rho.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, ((x, v), rho))| {
                if p.kind[i] == ParticleKind::Fluid {
                    *v = v0[i] + rates.acc[i] * dt;
                    *x = x0[i] + (v0[i] + *v) * half;
                    *rho = r0[i] + rates.drho[i] * dt;
                } else {
                    *rho = b.correct_wall_density(r0[i] + rates.drho[i] * dt, rho0);
                }
            });
        Ok(dt)
    }

    /// Stop with a named particle when the state is no longer physical: non-finite values, or a
    /// density outside [ρ0/2, 2ρ0] (a weakly compressible run keeps |Δρ/ρ0| near 1%).
    fn check_state(&self, rho0: T) -> SphResult<()> {
        let p = &self.particles;
        let lo = rho0 * T::lit(0.5);
        let hi = rho0 * T::lit(2.0);
        let bad = (0..p.len()).into_par_iter().find_first(|&i| {
            let finite = p.pos[i]
                .iter()
                .chain(p.vel[i].iter())
                .all(|c| c.is_finite());
            !(finite && p.rho[i] >= lo && p.rho[i] <= hi)
        });
        if let Some(i) = bad {
            let reason = if !p.rho[i].is_finite() || !p.pos[i].iter().all(|c| c.is_finite()) {
                format!(
                    "non-finite state (density {}, position {:?})",
                    p.rho[i],
                    p.pos[i].as_slice()
                )
            } else {
                format!(
                    "density {} outside [{lo}, {hi}] (ρ0 = {rho0}): the run is unstable, reduce \
                     time.cfl or dp",
                    p.rho[i]
                )
            };
            return Err(SphError::Diverged {
                step: self.steps,
                time: self.time.to_f64(),
                index: self.ids[i] as usize,
                reason,
            });
        }
        Ok(())
    }
}
