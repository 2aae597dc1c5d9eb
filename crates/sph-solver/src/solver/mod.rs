//! The solver: the particle state, the models of a run, and the time step as the algorithm
//! reads (lecture, "WCSPH scheme"):
//!
//! 1. neighbours (re-sorting the state by cell when due);
//! 2. pre-passes: summation density, wall states (mDBC ghost nodes), open-boundary buffer
//!    states, the equation of state, the support sums (kernel corrections, renormalised
//!    gradients, shifted transport) and the no-slip/free-slip wall velocities;
//! 3. the symmetric pair loop (accelerations, density and mass rates);
//! 4. gravity and the CFL time step;
//! 5. the integrator's update;
//! 6. particle shifting, open-boundary events, the divergence check.
//!
//! Each pass lives in its own module under `passes`; only the pair loops are generic over the
//! scheme.

mod checkpoint;
mod discretisation;
mod split;

use crate::distributed::{Decomposition, DomainExchange};
use crate::models::{DensityMode, Integrator, KernelCorrection, PressureOffset, WallVelocity};
use crate::passes::checks::{check_state, At};
use crate::passes::integrate::{self, StepStart, Update};
use crate::passes::open::OpenFlow;
use crate::passes::pairs::PairRatesOf;
use crate::passes::timestep::{add_gravity, cfl_time_step, gravity_at};
use crate::passes::PairBuffers;
use crate::state::{ParticleState, StateFields, StateScratch, NO_ZONE};
use discretisation::{Discretisation, KernelScheme};
use sph_boundary::{AnyBoundary, BoundaryModel, OpenBoundary};
use sph_core::{Matrix, ParticleKind, Particles, Real, SphError, SphResult, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::{CellLinkedList, NeighborVisitor, Periodicity};
use sph_operators::{max_fluid_speed, FickianShift, Shift, SurfaceShifting};
use sph_schemes::{FluidScheme, Transport};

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
    /// Summation density: fluid particles whose Shepard sum Σ_j V_j W_ij is below this value
    /// count as free-surface particles and take max(ρ, ρ0) (0 disables the treatment, for flows
    /// without a free surface).
    pub surface_shepard: T,
    /// Velocity of wall particles in the pair terms.
    pub wall_velocity: WallVelocity,
    /// Particle shifting coefficient A (0: off): after every step each fluid particle moves by
    /// δx_i = −A h U Δt ∇C_i, ∇C_i = Σ_j V_j ∇_iW_ij, U the largest fluid speed (Fickian
    /// shifting as in Skillen et al. 2013 and DualSPHysics' coefficient −A, A = 2 usual, but
    /// with the global U of Sun et al. 2017's δ⁺-SPH rather than the local |v_i|: a local speed
    /// switches shifting off at stagnation points, where Lagrangian particles bunch worst).
    /// Particles whose Shepard sum Σ_j V_j W_ij is below 0.95 (a truncated support: free
    /// surface or a splash) are not shifted, so the surface is not pulled apart, or shifted
    /// along the surface alone ([`shifting_surface`](Self::shifting_surface)).
    pub shifting: T,
    /// Shifting at a truncated support: none, or the part along the free surface
    /// ([`SurfaceShifting`]; δ⁺-SPH, Sun et al. 2017). The shifted transport of R-ALE-SPH
    /// takes it too.
    pub shifting_surface: SurfaceShifting,
    /// Kernel-gradient correction of the pressure-gradient and continuity terms
    /// ([`KernelCorrection`]; default none).
    pub kernel_correction: KernelCorrection,
    /// The background pressure p_b of the transport-velocity formulation (Adami, Hu & Adams
    /// 2013; `sph_schemes::tvf`), or `None`. With a scheme whose transport is
    /// [`Transport::Shifted`], `Some(p_b)` makes the shifted velocity v0 = v + ½Δt ã_i with the
    /// background-pressure acceleration ã_i = −(p_b/m_i) Σ_j (V_i² + V_j²) ∇_iW_ij (Adami et
    /// al. eq. 13, walls included; zero at a truncated support), in place of the Fickian
    /// δv = −A h U ∇C. The ½Δt is that of their kick–drift–kick update: the particle drifts
    /// by ½Δt² ã, what ã would move it from rest in one step, whatever the integrator.
    pub background_pressure: Option<T>,
    /// Whether the pressure gradient sees p − p̄_i ([`PressureOffset`]; Basa, Quinlan &
    /// Lastiwka 2009): the support pass adds (p̄_i/m_i) Σ_j (V_i² + V_j²) ∇_iW_ij to each fluid
    /// particle's acceleration after the pair loop.
    pub pressure_offset: PressureOffset,
}

/// Time, step counts and the integrator's bookkeeping.
#[derive(Clone, Copy, Debug)]
struct Clock<T> {
    /// Simulated time, in f64 whatever `T`: an f32 clock would add Δt ≈ 1e-4 s to t ≈ 10 s with
    /// a rounding of 1e-6 s, a 1 % error per step.
    time: f64,
    steps: u64,
    force_evaluations: u64,
    last_dt: T,
    /// Kick–drift–kick: Δt for the next step, from the evaluation that ended this one.
    next_dt: T,
    /// Whether the rates in the state are those of the current state (kick–drift–kick).
    have_rates: bool,
    /// Whether the next neighbour refresh re-sorts the state by cell.
    needs_resort: bool,
    /// Whether the halo holds its owners' current state (`DomainExchange::begin_step` has just
    /// sent it, every array): the next neighbour refresh need not refresh it again.
    halo_current: bool,
}

/// Buffers a pass fills and reads within one step (nothing here survives a re-sort).
#[derive(Clone, Debug, Default)]
struct Scratch<T: Real, const D: usize> {
    state: StateScratch<T, D>,
    order: Vec<u32>,
    /// The symmetric loops' sums and spills.
    pairs: PairBuffers<T, D>,
    densities: Vec<T>,
    shifts: Vec<Shift<T, D>>,
    /// The pressure offset's accelerations of this evaluation ([`PressureOffset::LocalMean`]).
    pressure_offset: Vec<Vector<T, D>>,
    start: StepStart<T, D>,
}

/// A WCSPH-family solver generic over float `T`, dimension `D`, kernel `K`, scheme `S` (its
/// pair terms) and neighbour search `N` (the cell linked list by default; any
/// [`NeighborVisitor`]). The boundary model, integrator, corrections and open boundaries are
/// run-time values. All per-particle arrays are in one [`ParticleState`].
///
/// Only the passes that evaluate the kernel or the scheme's pair terms are compiled per kernel
/// and scheme (`KernelScheme`); the step itself, the integrators, open boundaries, re-sorting
/// and checks are compiled once per `T, D, N` (`SolverCore`) and reach those passes through
/// one virtual call per pass, never per pair.
pub struct Solver<
    T: Real,
    const D: usize,
    K: Kernel,
    S: FluidScheme<T, D>,
    N: NeighborVisitor<T, D> = CellLinkedList<T, D>,
> {
    core: SolverCore<T, D, N>,
    physics: KernelScheme<T, D, K, S>,
}

/// Everything of a run but the kernel and the scheme: the particle state, the run-time models,
/// the clock and the step, compiled once per `T, D, N`.
struct SolverCore<T: Real, const D: usize, N> {
    state: ParticleState<T, D>,
    params: SolverParams<T, D>,
    boundary: AnyBoundary,
    neighbors: N,
    open: OpenFlow<T, D>,
    clock: Clock<T>,
    scratch: Scratch<T, D>,
    /// Lattice calibration of summation density.
    summation_kappa: T,
    /// −g/|g| (zero without gravity): the vertical of the hydrostatic pair terms.
    up: Vector<T, D>,
    /// A domain-decomposed run: the halo and migration between ranks (`None`: one rank).
    exchange: Option<Box<dyn DomainExchange<T, D>>>,
    /// How a checkpoint of several ranks was split, for the exchange a restart attaches.
    resumed_decomposition: Option<Decomposition>,
    /// The state is this rank's share of the scene ([`Solver::with_share`]), not all of it.
    holds_share: bool,
}

impl<T, const D: usize, K, S> Solver<T, D, K, S>
where
    T: Real,
    K: Kernel + Default,
    S: FluidScheme<T, D>,
{
    /// Assemble a solver with the kernel type `K` and the cell linked list at its support
    /// radius. Validates the particle arrays and the parameters.
    pub fn new(
        particles: Particles<T, D>,
        params: SolverParams<T, D>,
        scheme: S,
        boundary: impl Into<AnyBoundary>,
    ) -> SphResult<Self> {
        Self::with_kernel(K::default(), particles, params, scheme, boundary)
    }
}

impl<T, const D: usize, K, S> Solver<T, D, K, S>
where
    T: Real,
    K: Kernel,
    S: FluidScheme<T, D>,
{
    /// [`new`](Self::new) with the kernel given as a value: a kernel type's, or a
    /// [`KernelName`](sph_kernels::KernelName) chosen at run time.
    pub fn with_kernel(
        kernel: K,
        particles: Particles<T, D>,
        params: SolverParams<T, D>,
        scheme: S,
        boundary: impl Into<AnyBoundary>,
    ) -> SphResult<Self> {
        let radius = ScaledKernel::<K, T, D>::with_kernel(kernel, scheme.h()).radius();
        let cll = CellLinkedList::new(radius, params.periodicity);
        Self::assemble(kernel, particles, params, scheme, boundary, cll)
    }
}

impl<T, const D: usize, K, S, N> Solver<T, D, K, S, N>
where
    T: Real,
    K: Kernel + Default,
    S: FluidScheme<T, D>,
    N: NeighborVisitor<T, D>,
{
    /// Assemble a solver around the neighbour search `neighbors`, whose radius must be the
    /// kernel support κh and whose periodicity that of `params`.
    pub fn with_neighbors(
        particles: Particles<T, D>,
        params: SolverParams<T, D>,
        scheme: S,
        boundary: impl Into<AnyBoundary>,
        neighbors: N,
    ) -> SphResult<Self> {
        Self::assemble(K::default(), particles, params, scheme, boundary, neighbors)
    }
}

impl<T, const D: usize, K, S, N> Solver<T, D, K, S, N>
where
    T: Real,
    K: Kernel,
    S: FluidScheme<T, D>,
    N: NeighborVisitor<T, D>,
{
    fn assemble(
        kernel: K,
        particles: Particles<T, D>,
        params: SolverParams<T, D>,
        scheme: S,
        boundary: impl Into<AnyBoundary>,
        neighbors: N,
    ) -> SphResult<Self> {
        let h = scheme.h();
        if !(h > T::zero()) {
            return Err(SphError::invalid("h", "smoothing length must be positive"));
        }
        let physics = KernelScheme {
            kernel: ScaledKernel::<K, T, D>::with_kernel(kernel, h),
            scheme,
        };
        let core = SolverCore::new(particles, params, boundary.into(), neighbors, &physics)?;
        Ok(Self { core, physics })
    }

    /// Add open boundaries (inlet and outlet buffer zones, [`OpenBoundary`]): every
    /// [`ParticleKind::Buffer`] particle must lie in one zone's buffer, and no fluid particle
    /// may. Storage for `reserve` more particles is set aside, so that a run whose particle
    /// count changes by up to that much never reallocates (it still works beyond it, amortised).
    pub fn with_open_boundaries(
        mut self,
        zones: Vec<OpenBoundary<T, D>>,
        reserve: usize,
    ) -> SphResult<Self> {
        let transport = self.physics.scheme.transport();
        self.core.add_open_boundaries(zones, reserve, transport)?;
        Ok(self)
    }

    /// Advance one time step; returns Δt. On instability the error names step, time and
    /// particle.
    pub fn step(&mut self) -> SphResult<T> {
        self.core.step(&self.physics)
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.core.clock.time
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.core.clock.steps
    }
    /// Force evaluations so far (two per step for the predictor–corrector).
    pub fn force_evaluations(&self) -> u64 {
        self.core.clock.force_evaluations
    }
    /// The last Δt.
    pub fn last_dt(&self) -> T {
        self.core.clock.last_dt
    }
    /// The particles, in the solver's current (cell) order.
    pub fn particles(&self) -> &Particles<T, D> {
        &self.core.state.particles
    }
    /// The original (scene) index of each particle, in the solver's current order.
    pub fn ids(&self) -> &[u32] {
        &self.core.state.ids
    }
    /// Every per-particle array of the run.
    pub fn state(&self) -> &ParticleState<T, D> {
        &self.core.state
    }
    /// The parameters.
    pub fn params(&self) -> &SolverParams<T, D> {
        &self.core.params
    }
    /// The scheme.
    pub fn scheme(&self) -> &S {
        &self.physics.scheme
    }
    /// The boundary model.
    pub fn boundary(&self) -> &AnyBoundary {
        &self.core.boundary
    }
    /// The smoothing kernel at h.
    pub fn kernel(&self) -> &ScaledKernel<K, T, D> {
        &self.physics.kernel
    }
    /// The neighbour search of the last force evaluation.
    pub fn neighbors(&self) -> &N {
        &self.core.neighbors
    }
    /// The kernel corrections L_i of the last force evaluation, in the current particle order
    /// ([`KernelCorrection`]; the identity for wall particles); empty when the option is off.
    pub fn kernel_corrections(&self) -> &[Matrix<T, D>] {
        &self.core.state.corr
    }
    /// The open boundaries.
    pub fn open_boundaries(&self) -> &[OpenBoundary<T, D>] {
        &self.core.open.zones
    }
    /// Fluid mass that has entered through the inlets so far (net of back flow).
    pub fn inflow_mass(&self) -> T {
        self.core.open.inflow_mass
    }
    /// Fluid mass that has left through the outlets so far (net of back flow).
    pub fn outflow_mass(&self) -> T {
        self.core.open.outflow_mass
    }
}

impl<T: Real, const D: usize, N: NeighborVisitor<T, D>> SolverCore<T, D, N> {
    fn new(
        particles: Particles<T, D>,
        params: SolverParams<T, D>,
        boundary: AnyBoundary,
        neighbors: N,
        m: &dyn Discretisation<T, D, N>,
    ) -> SphResult<Self> {
        particles.validate()?;
        particles.check_finite()?;
        if !(params.cfl > T::zero()) {
            return Err(SphError::invalid("time.cfl", "must be positive"));
        }
        match (m.transport(), params.background_pressure) {
            (Transport::Shifted, Some(p_b)) if !(p_b > T::zero()) => {
                return Err(SphError::invalid(
                    "physics.background_pressure",
                    "the transport-velocity formulation needs a positive background pressure",
                ));
            }
            (Transport::Shifted, None) if !(params.shifting > T::zero()) => {
                return Err(SphError::invalid(
                    "physics.shifting",
                    "the shifted transport velocity needs a positive shifting coefficient \
                     (or the background pressure of the transport-velocity formulation)",
                ));
            }
            (Transport::Lagrangian | Transport::Eulerian, Some(_)) => {
                return Err(SphError::invalid(
                    "physics.transport_velocity",
                    "the background pressure moves particles only with a shifted transport \
                     (a scheme in the transport-velocity formulation)",
                ));
            }
            _ => {}
        }
        let gnorm = params.gravity.norm();
        let up = if gnorm > T::zero() {
            -params.gravity / gnorm
        } else {
            Vector::zeros()
        };
        let n = particles.len();
        let mut state = ParticleState::new(particles);
        if m.evolves_mass() {
            state.mass_prev = state.particles.mass.clone();
        }
        let mut s = Self {
            // from the first fluid particle's mass
            summation_kappa: m.lattice_kappa(
                (0..n)
                    .find(|&i| state.particles.kind[i] == ParticleKind::Fluid)
                    .map(|i| state.particles.mass[i]),
            ),
            state,
            params,
            boundary,
            neighbors,
            open: OpenFlow::closed(n as u32),
            clock: Clock {
                time: 0.0,
                steps: 0,
                force_evaluations: 0,
                last_dt: T::zero(),
                next_dt: T::zero(),
                have_rates: false,
                needs_resort: true,
                halo_current: false,
            },
            scratch: Scratch::default(),
            up,
            exchange: None,
            resumed_decomposition: None,
            holds_share: false,
        };
        s.update_pressure(m);
        // Probes and observers may query the neighbour structure before the first step.
        s.neighbors.rebuild(&s.state.particles.pos)?;
        Ok(s)
    }

    /// [`Solver::with_open_boundaries`].
    fn add_open_boundaries(
        &mut self,
        zones: Vec<OpenBoundary<T, D>>,
        reserve: usize,
        transport: Transport,
    ) -> SphResult<()> {
        if zones.len() >= NO_ZONE as usize {
            return Err(SphError::invalid(
                "inlet/outlet",
                format!("at most {} open boundaries", NO_ZONE as usize - 1),
            ));
        }
        if transport == Transport::Eulerian {
            return Err(SphError::invalid(
                "physics.transport",
                "open boundaries need moving particles (a Lagrangian or shifted transport)",
            ));
        }
        let p = &self.state.particles;
        let mut zone = vec![NO_ZONE; p.len()];
        for i in 0..p.len() {
            let inside = zones.iter().position(|z| z.contains(&p.pos[i]));
            let at = || (self.state.ids[i], p.pos[i].as_slice().to_vec());
            match (p.kind[i], inside) {
                (ParticleKind::Buffer, Some(z)) => zone[i] = z as u8,
                (ParticleKind::Buffer, None) => {
                    let (id, x) = at();
                    return Err(SphError::invalid(
                        "inlet/outlet",
                        format!("buffer particle {id} at {x:?} lies in no open boundary's buffer"),
                    ));
                }
                (ParticleKind::Fluid, Some(z)) => {
                    let (id, x) = at();
                    return Err(SphError::invalid(
                        "inlet/outlet",
                        format!(
                            "fluid particle {id} at {x:?} lies in the buffer of open boundary {z}"
                        ),
                    ));
                }
                _ => {}
            }
        }
        self.state.zone = zone;
        self.open.zones = zones;
        self.state.reserve(reserve);
        Ok(())
    }

    fn at(&self) -> At<'_> {
        At {
            step: self.clock.steps,
            time: self.clock.time,
            ids: &self.state.ids,
        }
    }

    /// The end-of-step events of the open boundaries on this rank's own particles
    /// ([`OpenFlow::step_events`]; the halo is dropped first and chosen anew by the next
    /// step), with the passed mass summed over the ranks and the new particles numbered from
    /// the parents of every rank ([`OpenFlow::create_particles`]), so that every rank holds the
    /// same flux and id counter and the ids do not depend on the rank count. Returns whether
    /// this rank created particles.
    fn open_boundary_events(&mut self, dt: T, c0: T) -> SphResult<bool> {
        if !self.open.is_open() {
            return Ok(false);
        }
        let owned = self.owned();
        self.state.truncate(owned);
        let mut flux = self.open.step_events(&mut self.state, dt, c0)?;
        if let Some(ex) = &mut self.exchange {
            let mut masses = [flux.inflow, flux.outflow];
            ex.global_sum(&mut masses)?;
            [flux.inflow, flux.outflow] = masses;
            ex.gather_ids(&mut self.open.parents)?;
            self.open.parents.sort_unstable();
        }
        let created = self.open.create_particles(&mut self.state, flux)?;
        if let Some(ex) = &mut self.exchange {
            ex.set_owned(self.state.len());
        }
        Ok(created)
    }

    /// The largest fluid speed over the owned particles of every rank (U of shifting).
    fn fluid_speed(&mut self) -> SphResult<T> {
        let n = self.owned();
        let p = &self.state.particles;
        let mut u = [max_fluid_speed(&p.vel[..n], &p.kind[..n])];
        if let Some(ex) = &mut self.exchange {
            ex.global_max(&mut u)?;
        }
        Ok(u[0])
    }

    /// The time `dt` after the clock's, in the solver's float type (for the gravity ramp).
    fn time_at(&self, dt: T) -> T {
        T::lit(self.clock.time + dt.to_f64())
    }

    /// [`Solver::step`].
    fn step(&mut self, m: &dyn Discretisation<T, D, N>) -> SphResult<T> {
        if self.clock.steps == 0
            && !self.open.is_open()
            && self.state.particles.count(ParticleKind::Buffer) > 0
        {
            return Err(SphError::invalid(
                "inlet/outlet",
                "buffer particles without open boundaries (Solver::with_open_boundaries)",
            ));
        }
        let resort = self
            .clock
            .steps
            .is_multiple_of(self.params.resort_interval as u64);
        self.clock.needs_resort = resort;
        if let Some(ex) = &mut self.exchange {
            // migration, the re-sort of the owned particles and this step's halo
            ex.begin_step(&mut self.state, resort)
                .map_err(|e| self.at().name(e))?;
            self.clock.needs_resort = false;
            self.clock.halo_current = true;
        }
        let dt = match self.params.integrator {
            Integrator::Verlet => self.step_verlet(m)?,
            Integrator::Symplectic => self.step_symplectic(m)?,
            Integrator::PredictorCorrector => self.step_predictor_corrector(m)?,
        };
        if m.transport() == Transport::Lagrangian {
            self.shift(m, dt)?;
        }
        if self.open_boundary_events(dt, m.c0())? {
            self.update_pressure(m);
        }
        self.clock.time += dt.to_f64();
        self.clock.steps += 1;
        self.clock.last_dt = dt;
        check_state(
            &self.state.particles,
            self.owned(),
            m.rho0(),
            m.evolves_mass(),
            &self.at(),
        )?;
        Ok(dt)
    }

    /// Verlet: one force evaluation, then the leapfrog update ([`integrate::verlet`]).
    fn step_verlet(&mut self, m: &dyn Discretisation<T, D, N>) -> SphResult<T> {
        let dt = self.evaluate(m, self.time_at(T::zero()))?;
        let euler = self
            .clock
            .steps
            .is_multiple_of(self.params.verlet_interval as u64);
        let update = self.update(m, dt);
        integrate::verlet(&mut self.state, &update, dt, euler);
        self.wrap_positions();
        Ok(dt)
    }

    /// Kick–drift–kick: v^{n+½} = v^n + ½Δt a^n; x^{n+1} = x^n + Δt v^{n+½};
    /// ρ^{n+1} = ρ^n + Δt Dρ(x^{n+1}, v^{n+½}); a^{n+1} at (x^{n+1}, ρ^{n+1});
    /// v^{n+1} = v^{n+½} + ½Δt a^{n+1}. Density is drifted like a position, with the half-step
    /// velocity, so that the acoustic coupling of v and ρ stays staggered (drifting ρ with rates
    /// from the force evaluation instead made the dam break unstable at CFL 0.2). Costs one
    /// force evaluation plus one density-rate pass per step; with summation density (and fixed
    /// masses) ρ^{n+1} is the summation at x^{n+1} instead, and the density-rate pass is skipped.
    fn step_symplectic(&mut self, m: &dyn Discretisation<T, D, N>) -> SphResult<T> {
        if !self.clock.have_rates {
            self.clock.next_dt = self.evaluate(m, self.time_at(T::zero()))?;
        }
        let dt = self.clock.next_dt;
        let update = self.update(m, dt);
        integrate::kick_drift(&mut self.state, &update, dt);
        self.clock.halo_current = false;
        self.wrap_positions();
        self.refresh_neighbors()?;
        // summation density recomputes ρ from the new positions in the force pass: the drift
        // (a support pass and a neighbour pass) would be thrown away
        if self.params.density == DensityMode::Continuity || m.evolves_mass() {
            self.density_pass(m)?;
            integrate::drift_density(&mut self.state, &update, dt);
            // the halo drifted with its own rates, which are a truncated support's at its edge
            self.sync_halo(StateFields::DENSITY)?;
        }
        self.clock.next_dt = self.force_pass(m, self.time_at(dt))?;
        integrate::kick(&mut self.state, dt);
        Ok(dt)
    }

    /// Midpoint predictor–corrector (Monaghan 1989): forces at t^n, predictor to t^{n+½},
    /// forces there, corrector. Two force evaluations per step.
    fn step_predictor_corrector(&mut self, m: &dyn Discretisation<T, D, N>) -> SphResult<T> {
        let dt = self.evaluate(m, self.time_at(T::zero()))?;
        let update = self.update(m, dt);
        integrate::predict(&mut self.state, &update, dt, &mut self.scratch.start);
        self.wrap_positions();
        self.evaluate(m, self.time_at(T::lit(0.5) * dt))?;
        integrate::correct(&mut self.state, &update, dt, &self.scratch.start);
        self.wrap_positions();
        Ok(dt)
    }

    fn update(&self, m: &dyn Discretisation<T, D, N>, dt: T) -> Update<T> {
        Update {
            boundary: self.boundary,
            rho0: m.rho0(),
            transport: m.transport(),
            drift_scale: self.drift_scale(dt),
            evolves_mass: m.evolves_mass(),
        }
    }

    /// The scale s of the shifted transport velocity v0 = v + s δv for a step Δt = `dt`: ½Δt
    /// with the background pressure ([`SolverParams::background_pressure`]), whose δv is an
    /// acceleration, else 1.
    fn drift_scale(&self, dt: T) -> T {
        match self.params.background_pressure {
            Some(_) => T::lit(0.5) * dt,
            None => T::one(),
        }
    }

    fn wrap_positions(&mut self) {
        integrate::wrap_positions(&mut self.state.particles.pos, &self.params.periodicity);
    }

    fn update_pressure(&mut self, m: &dyn Discretisation<T, D, N>) {
        m.update_pressure(&mut self.state.particles, &mut self.state.sound);
    }

    /// One force evaluation at time `t`: neighbour search, then [`force_pass`](Self::force_pass).
    fn evaluate(&mut self, m: &dyn Discretisation<T, D, N>, t: T) -> SphResult<T> {
        self.refresh_neighbors()?;
        self.force_pass(m, t)
    }

    /// Rebuild the neighbour structure; when a re-sort is due, reorder the whole state by cell
    /// first (the memory locality of the pair loop).
    fn refresh_neighbors(&mut self) -> SphResult<()> {
        // the first refresh of a step follows begin_step's full halo (Verlet, the first
        // evaluations of the two-stage integrators): nothing has moved since
        if !std::mem::take(&mut self.clock.halo_current) {
            self.sync_halo(StateFields::STATE)?;
        }
        self.neighbors
            .rebuild(&self.state.particles.pos)
            .map_err(|e| self.at().name(e))?;
        if !std::mem::take(&mut self.clock.needs_resort) {
            return Ok(());
        }
        let Some(order) = self.neighbors.order() else {
            return Ok(());
        };
        self.scratch.order.clear();
        self.scratch.order.extend_from_slice(order);
        self.state
            .permute(&self.scratch.order, &mut self.scratch.state)?;
        // The cell structure already describes the permuted arrays.
        self.neighbors.mark_permuted();
        Ok(())
    }

    /// The pre-passes, the symmetric pair loop, gravity and the time step, at the current
    /// positions (the neighbour structure must be current). Returns the CFL Δt.
    fn force_pass(&mut self, m: &dyn Discretisation<T, D, N>, t: T) -> SphResult<T> {
        if self.params.density == DensityMode::Summation {
            let owned = self.owned();
            m.summation_density(
                &self.neighbors,
                &self.state.particles,
                owned,
                self.summation_kappa,
                self.params.surface_shepard,
                &mut self.scratch.densities,
                &mut self.scratch.pairs,
            );
            std::mem::swap(&mut self.state.particles.rho, &mut self.scratch.densities);
            self.sync_halo(StateFields::DENSITY)?;
        }
        // no halo refresh: the halo is wide enough (Halo::width_for) for its walls' ghost
        // nodes to see every fluid particle they need, so halo walls compute their own
        self.ghost_node_pass(m);
        m.buffer_values(
            &mut self.open,
            &self.neighbors,
            &mut self.state.particles,
            &self.state.zone,
            self.params.gravity.norm(),
        );
        if self.open.is_open() {
            // a halo buffer particle's ghost node may reach past this rank's halo: its owner's
            // values
            self.sync_halo(StateFields::STATE)?;
        }
        self.update_pressure(m);
        self.pair_fields(m, PairRatesOf::Forces)?;
        let walls_evolve = self.boundary.evolves_wall_density();
        // the TVF stress sees v0 − v = ½Δt ã with the last step's Δt (this one's comes from
        // the rates below)
        let drift_scale = self.drift_scale(self.clock.last_dt);
        let owned = self.owned();
        let mu_max = m.pair_rates(
            &self.neighbors,
            &mut self.state,
            PairRatesOf::Forces,
            self.up,
            walls_evolve,
            drift_scale,
            owned,
            &mut self.scratch.pairs,
        );
        let gravity = gravity_at(self.params.gravity, self.params.gravity_ramp, t);
        let n = self.owned();
        let s = &mut self.state;
        if !self.scratch.pressure_offset.is_empty() {
            for (a, da) in s.acc[..n].iter_mut().zip(&self.scratch.pressure_offset) {
                *a += *da;
            }
        }
        // the halo's rates are those of truncated supports: the maxima of the owned particles,
        // then the largest over the ranks
        let (acc_max, c_max) = add_gravity(
            &mut s.acc[..n],
            &s.sound[..n],
            &s.particles.kind[..n],
            gravity,
        );
        let mut maxima = [acc_max, c_max, mu_max];
        if let Some(ex) = &mut self.exchange {
            ex.global_max(&mut maxima)?;
        }
        let [acc_max, c_max, mu_max] = maxima;
        let dt = cfl_time_step(m.h(), acc_max, c_max, mu_max, self.params.cfl, m.dt_limit());
        self.clock.force_evaluations += 1;
        self.clock.have_rates = true;
        Ok(self.params.dt_fixed.unwrap_or(dt))
    }

    /// Density rates alone at the current positions and velocities (the neighbour structure
    /// must be current): the density drift of kick–drift–kick.
    fn density_pass(&mut self, m: &dyn Discretisation<T, D, N>) -> SphResult<()> {
        self.pair_fields(m, PairRatesOf::Density)?;
        let drift_scale = self.drift_scale(self.clock.last_dt);
        let owned = self.owned();
        m.pair_rates(
            &self.neighbors,
            &mut self.state,
            PairRatesOf::Density,
            self.up,
            self.boundary.evolves_wall_density(),
            drift_scale,
            owned,
            &mut self.scratch.pairs,
        );
        Ok(())
    }

    /// The per-particle fields the pair terms read besides the state: the support pass
    /// (kernel corrections, renormalised gradients, shifted-transport velocity or the
    /// background-pressure acceleration of the transport-velocity formulation) and the
    /// no-slip/free-slip velocities of DBC walls (mDBC sets them at its ghost nodes), for the
    /// pair rates `rates` (the pressure offset only for forces).
    fn pair_fields(
        &mut self,
        m: &dyn Discretisation<T, D, N>,
        rates: PairRatesOf,
    ) -> SphResult<()> {
        let shifted = m.transport() == Transport::Shifted;
        let u_max = if shifted && self.params.background_pressure.is_none() {
            self.fluid_speed()?
        } else {
            T::zero()
        };
        let owned = self.owned();
        m.support_pass(
            &self.neighbors,
            &mut self.state,
            owned,
            &self.params,
            u_max,
            (rates == PairRatesOf::Forces).then_some(&mut self.scratch.pressure_offset),
            &mut self.scratch.pairs,
        );
        let mode = self.params.wall_velocity;
        if mode != WallVelocity::Prescribed && self.boundary.ghost_nodes().is_none() {
            let s = &mut self.state;
            s.wall_vel.resize(s.len(), Vector::zeros());
            m.dbc_wall_velocities(&self.neighbors, &s.particles, mode, &mut s.wall_vel);
        }
        self.sync_halo(StateFields::SUPPORT)
    }

    /// mDBC ([`BoundaryModel::ghost_nodes`]): wall densities and, for no- or free-slip, wall
    /// velocities from the fluid at the ghost nodes ([`ghost_nodes`](crate::passes::walls::ghost_nodes)).
    fn ghost_node_pass(&mut self, m: &dyn Discretisation<T, D, N>) {
        let Some(threshold) = self.boundary.ghost_nodes() else {
            return;
        };
        let mode = self.params.wall_velocity;
        let s = &mut self.state;
        s.wall_vel.resize(s.len(), Vector::zeros());
        m.ghost_nodes(
            &self.neighbors,
            &s.particles,
            &self.boundary,
            T::lit(threshold),
            mode,
            &mut self.scratch.densities,
            &mut s.wall_vel,
        );
        let p = &mut s.particles;
        for (i, r) in self.scratch.densities.iter().enumerate() {
            if p.kind[i] == ParticleKind::Boundary {
                p.rho[i] = *r;
            }
        }
        if mode == WallVelocity::Prescribed {
            s.wall_vel.clear();
        }
    }

    /// Fickian particle shifting ([`SolverParams::shifting`]) at the positions after the step.
    fn shift(&mut self, m: &dyn Discretisation<T, D, N>, dt: T) -> SphResult<()> {
        let a = self.params.shifting;
        if !(a > T::zero()) {
            return Ok(());
        }
        self.sync_halo(StateFields::STATE)?;
        let u_max = self.fluid_speed()?;
        self.neighbors
            .rebuild(&self.state.particles.pos)
            .map_err(|e| self.at().name(e))?;
        let shifting = FickianShift {
            u_max: Some(u_max),
            surface: self.params.shifting_surface,
            ..FickianShift::new(a, dt)
        };
        m.shift_particles(
            &self.neighbors,
            &mut self.state.particles,
            shifting,
            &self.params.periodicity,
            &mut self.scratch.shifts,
        )
    }
}
