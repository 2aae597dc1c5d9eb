//! The generic solver: neighbour search, pair loop, integrator, time-step control.

use crate::models::{DensityMode, Integrator, KernelCorrection, WallVelocity};
use rayon::prelude::*;
use sph_boundary::{
    BoundaryModel, GhostFit, GhostMoments, OpenBoundary, OpenEvent, OpenKind, OpenPressure,
    OpenVelocity,
};
use sph_core::{
    Matrix, ParticleKind, Particles, PermuteScratch, Real, SphError, SphResult, Vector,
};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::{CellLinkedList, NeighborVisitor, Periodicity};
use sph_operators::{pair, Renormalization, RenormalizationConfig};
use sph_schemes::{EquationOfState, FluidScheme, PairData, PairRates, ParticleData, Transport};

/// The support sums of one fluid particle's kernel correction ([`KernelCorrection`]): the
/// Shepard sum γ_i = Σ_j V_j W_ij (self term included) and the moment matrix
/// M_i = Σ_j V_j ∇_iW_ij ⊗ (x_j − x_i) ([`pair::renormalization_moment`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct CorrectionSums<T: Real, const D: usize> {
    gamma: T,
    moment: Matrix<T, D>,
}

impl<T: Real, const D: usize> CorrectionSums<T, D> {
    /// Start from the self term V_i W(0) (∇W(0) = 0 adds nothing to M_i).
    #[inline(always)]
    pub(crate) fn new(self_term: T) -> Self {
        Self {
            gamma: self_term,
            moment: Matrix::zeros(),
        }
    }

    /// Add neighbour j: volume V_j, W_ij, ∇_iW_ij and x_ij = x_i − x_j.
    #[inline(always)]
    pub(crate) fn add(&mut self, vol: T, w: T, grad: &Vector<T, D>, x_ij: &Vector<T, D>) {
        self.gamma += vol * w;
        self.moment += pair::renormalization_moment(grad, x_ij, vol);
    }

    /// L_i of `mode`.
    #[inline(always)]
    pub(crate) fn matrix(
        &self,
        mode: KernelCorrection,
        cfg: &RenormalizationConfig<T>,
    ) -> Matrix<T, D> {
        match mode {
            KernelCorrection::None => Matrix::identity(),
            KernelCorrection::Shepard => Matrix::identity() * (T::one() / self.gamma),
            KernelCorrection::Mls => Renormalization::from_moment(&self.moment, cfg).matrix,
        }
    }
}

/// ∇̃_iW_ij of the pair (i, j) from the plain gradient `grad` = ∇_iW_ij and the per-particle
/// corrections `corr` ([`KernelCorrection`]): `grad` itself when `corr` is empty (no
/// correction), ½(L_i + L_j) ∇_iW_ij for two fluid particles, and the fluid particle's L for a
/// fluid–wall pair. Exactly antisymmetric: swapping i and j with −`grad` negates the result.
#[inline(always)]
fn pair_gradient<T: Real, const D: usize>(
    corr: &[Matrix<T, D>],
    i: usize,
    j: usize,
    fluid_i: bool,
    fluid_j: bool,
    grad: Vector<T, D>,
) -> Vector<T, D> {
    if corr.is_empty() {
        return grad;
    }
    match (fluid_i, fluid_j) {
        (true, true) => (corr[i] * grad + corr[j] * grad) * T::lit(0.5),
        (true, false) => corr[i] * grad,
        (false, true) => corr[j] * grad,
        (false, false) => grad,
    }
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
    /// surface or a splash) are not shifted, so the surface is not pulled apart.
    pub shifting: T,
    /// Kernel-gradient correction of the pressure-gradient and continuity terms
    /// ([`KernelCorrection`]; default none).
    pub kernel_correction: KernelCorrection,
}

/// What the pair physics reads of the particles: the state arrays and the optional per-particle
/// fields of the pre-passes (each empty unless the scheme or the parameters use it).
struct DataView<'a, T: Real, const D: usize> {
    p: &'a Particles<T, D>,
    sound: &'a [T],
    /// (⟨∇ρ⟩^L, ⟨∇v⟩^L) per particle.
    grads: &'a [(Vector<T, D>, Matrix<T, D>)],
    /// Shifting velocity δv of the shifted transport.
    shift_dv: &'a [Vector<T, D>],
    /// No-slip wall velocities.
    wall_vel: &'a [Vector<T, D>],
    transport: Transport,
}

impl<T: Real, const D: usize> DataView<'_, T, D> {
    /// Particle `i` as the pair physics sees it.
    #[inline(always)]
    fn get(&self, i: usize) -> ParticleData<T, D> {
        let p = self.p;
        let vel = p.vel[i];
        let fluid = p.kind[i] == ParticleKind::Fluid;
        let wall = p.kind[i] == ParticleKind::Boundary;
        let v0 = if !fluid {
            vel
        } else {
            match self.transport {
                Transport::Lagrangian => vel,
                Transport::Eulerian => Vector::zeros(),
                Transport::Shifted => {
                    vel + self.shift_dv.get(i).copied().unwrap_or_else(Vector::zeros)
                }
            }
        };
        let (grad_rho, grad_vel) = self
            .grads
            .get(i)
            .copied()
            .unwrap_or((Vector::zeros(), Matrix::zeros()));
        ParticleData {
            vel: if wall {
                self.wall_vel.get(i).copied().unwrap_or(vel)
            } else {
                vel
            },
            rho: p.rho[i],
            p: p.pressure[i],
            mass: p.mass[i],
            c: self.sound[i],
            grad_rho,
            grad_vel,
            v0,
            normal: p.normal[i],
        }
    }
}

/// The velocity with which a fluid particle is drifted ([`Transport`]).
#[derive(Clone, Copy)]
struct Drift<'a, T: Real, const D: usize> {
    transport: Transport,
    shift_dv: &'a [Vector<T, D>],
}

impl<'a, T: Real, const D: usize> Drift<'a, T, D> {
    fn new(transport: Transport, shift_dv: &'a [Vector<T, D>]) -> Self {
        Self {
            transport,
            shift_dv,
        }
    }

    /// v0 of particle `i` with fluid velocity `v`; `None` when particles do not move.
    #[inline(always)]
    fn velocity(&self, i: usize, v: &Vector<T, D>) -> Option<Vector<T, D>> {
        match self.transport {
            Transport::Lagrangian => Some(*v),
            Transport::Eulerian => None,
            Transport::Shifted => {
                Some(v + self.shift_dv.get(i).copied().unwrap_or_else(Vector::zeros))
            }
        }
    }
}

/// The velocity a wall particle with own velocity `v_w` and geometric normal `normal` carries
/// in the pair terms, given the fluid velocity `v_f` seen at the wall ([`WallVelocity`]).
#[inline(always)]
fn seen_wall_velocity<T: Real, const D: usize>(
    mode: WallVelocity,
    v_w: &Vector<T, D>,
    v_f: &Vector<T, D>,
    normal: &Vector<T, D>,
) -> Vector<T, D> {
    match mode {
        WallVelocity::Prescribed => *v_w,
        WallVelocity::NoSlip => v_w * T::lit(2.0) - v_f,
        WallVelocity::FreeSlip => {
            let l2 = normal.norm_squared();
            if l2 > T::zero() {
                let n = normal * (T::one() / l2.sqrt());
                v_f - n * (T::lit(2.0) * (v_f - v_w).dot(&n))
            } else {
                *v_w
            }
        }
    }
}

/// The sums of Fickian particle shifting for one particle ([`SolverParams::shifting`]), shared
/// by the post-step shift and the shifted transport velocity: ∇C_i = Σ_j V_j ∇_iW_ij and the
/// Shepard sum Σ_j V_j W_ij (self term included). A particle whose Shepard sum is below
/// [`ShiftSums::TRUNCATED`] has a truncated support (free surface, splash) and is not shifted,
/// so that the surface is not pulled apart.
#[derive(Clone, Copy)]
struct ShiftSums<T: Real, const D: usize> {
    grad_c: Vector<T, D>,
    shepard: T,
}

impl<T: Real, const D: usize> ShiftSums<T, D> {
    /// Shepard sums below this mark a truncated support.
    const TRUNCATED: f64 = 0.95;

    /// Start from the self term V_i W(0).
    #[inline(always)]
    fn new(self_term: T) -> Self {
        Self {
            grad_c: Vector::zeros(),
            shepard: self_term,
        }
    }

    /// Add neighbour j: volume V_j, W_ij and ∇_iW_ij.
    #[inline(always)]
    fn add(&mut self, vol: T, w: T, grad: &Vector<T, D>) {
        self.grad_c += grad * vol;
        self.shepard += vol * w;
    }

    /// −`scale` ∇C_i, or `None` for a truncated support.
    #[inline(always)]
    fn try_shift(&self, scale: T) -> Option<Vector<T, D>> {
        (self.shepard >= T::lit(Self::TRUNCATED)).then(|| self.grad_c * (-scale))
    }

    /// −`scale` ∇C_i, zero for a truncated support.
    #[inline(always)]
    fn shift(&self, scale: T) -> Vector<T, D> {
        self.try_shift(scale).unwrap_or_else(Vector::zeros)
    }
}

/// The largest fluid speed.
fn max_fluid_speed<T: Real, const D: usize>(p: &Particles<T, D>) -> T {
    p.vel
        .par_iter()
        .zip(p.kind.par_iter())
        .filter(|(_, k)| **k == ParticleKind::Fluid)
        .map(|(v, _)| v.norm())
        .reduce(T::zero, T::max)
}

/// Per-block buffers of the symmetric pair loop: contributions to particles after the block
/// (a window of them, and the rare ones beyond it) and the block's largest |μ_ij|.
#[derive(Clone, Debug)]
struct BlockScratch<T: Real, const D: usize> {
    acc: Vec<Vector<T, D>>,
    drho: Vec<T>,
    dmass: Vec<T>,
    overflow: Vec<(u32, Vector<T, D>, T, T)>,
    mu: T,
}

impl<T: Real, const D: usize> Default for BlockScratch<T, D> {
    fn default() -> Self {
        Self {
            acc: Vec::new(),
            drho: Vec::new(),
            dmass: Vec::new(),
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
    /// dm/dt (zero unless the scheme evolves masses).
    dmass: Vec<T>,
}

/// The first-order moments ([`GhostMoments`]) of the fluid particles around a point x_g: an
/// mDBC ghost node or an open-boundary buffer particle's mirror node (English et al. 2021),
/// volumes m_j/ρ_j with the given densities.
fn fluid_moments_at<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    cll: &N,
    k: &ScaledKernel<K, T, D>,
    x_g: &Vector<T, D>,
    kind: &[ParticleKind],
    mass: &[T],
    rho: &[T],
    vel: &[Vector<T, D>],
) -> GhostMoments<T, D> {
    let mut g = GhostMoments::<T, D>::default();
    cll.for_each_near_point(x_g, |j, d, r2| {
        if kind[j] != ParticleKind::Fluid {
            return;
        }
        let r = r2.sqrt();
        // d = x_g − x_j, ∇_gW_gj = −d f(r) in the kernel's sign convention
        g.add(
            mass[j] / rho[j],
            mass[j],
            &vel[j],
            k.w(r),
            &(d * (-k.f(r))),
            &(-d),
        );
    });
    g
}

/// A particle an inlet creates at the back of its buffer in the current step: position,
/// velocity, density, mass and the index of its open boundary.
type Spawn<T, const D: usize> = (Vector<T, D>, Vector<T, D>, T, T, u8);

/// A WCSPH-family solver generic over float `T`, dimension `D`, kernel `K`, scheme `S`,
/// boundary model `B` and neighbour search `N` (the cell linked list by default; any
/// [`NeighborVisitor`]). The step reads like the algorithm: search, pressure, pair loop,
/// integrate.
pub struct Solver<
    T: Real,
    const D: usize,
    K: Kernel,
    S: FluidScheme<T, D>,
    B: BoundaryModel,
    N: NeighborVisitor<T, D> = CellLinkedList<T, D>,
> {
    /// Particle state (fluid and walls).
    pub particles: Particles<T, D>,
    /// Original index of each particle (particles are reordered by cell).
    pub ids: Vec<u32>,
    params: SolverParams<T, D>,
    kernel: ScaledKernel<K, T, D>,
    scheme: S,
    boundary: B,
    cll: N,
    sound: Vec<T>,
    /// Wall velocities of the no-slip extrapolation (empty unless used).
    wall_vel: Vec<Vector<T, D>>,
    /// (⟨∇ρ⟩^L, ⟨∇v⟩^L) per particle, only for schemes whose `gradients()` ask for them.
    grads: Vec<(Vector<T, D>, Matrix<T, D>)>,
    /// Shifting velocity δv per particle, only for the shifted transport of R-ALE-SPH.
    shift_dv: Vec<Vector<T, D>>,
    /// Kernel correction L_i per particle ([`KernelCorrection`]; the identity for walls), empty
    /// when the option is off.
    corr: Vec<Matrix<T, D>>,
    rates: Rates<T, D>,
    // integrator state
    vel_prev: Vec<Vector<T, D>>,
    rho_prev: Vec<T>,
    /// Verlet: masses one step back (schemes that evolve masses).
    mass_prev: Vec<T>,
    pos0: Vec<Vector<T, D>>,
    vel0: Vec<Vector<T, D>>,
    rho0_state: Vec<T>,
    mass0: Vec<T>,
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
    /// Particle shifting: (δx, δv, δρ) per particle.
    shift_buf: Vec<(Vector<T, D>, Vector<T, D>, T)>,
    tmp_scalar: Vec<T>,
    tmp_ids: Vec<u32>,
    order: Vec<u32>,
    needs_resort: bool,
    blocks: Vec<BlockScratch<T, D>>,
    /// Lattice calibration of summation density.
    summation_kappa: T,
    /// Open boundaries (inlet/outlet zones); empty for closed domains.
    open: Vec<OpenBoundary<T, D>>,
    /// Zone of each buffer particle ([`NO_ZONE`] for the others); empty without open zones.
    zone: Vec<u8>,
    zone_tmp: Vec<u8>,
    /// Id of the next particle an inlet creates.
    next_id: u32,
    /// Fluid mass that entered through inlets and left through outlets so far.
    inflow_mass: T,
    outflow_mass: T,
    /// Per-step scratch of the open boundaries: which particles stay, which are created.
    open_keep: Vec<bool>,
    open_spawn: Vec<Spawn<T, D>>,
    open_values: Vec<(Vector<T, D>, T)>,
}

/// [`Solver`]'s zone index of particles that are not in a buffer.
const NO_ZONE: u8 = u8::MAX;

impl<T, const D: usize, K, S, B> Solver<T, D, K, S, B>
where
    T: Real,
    K: Kernel,
    S: FluidScheme<T, D>,
    B: BoundaryModel,
{
    /// Assemble a solver with the cell linked list at the kernel's support radius. Validates the
    /// particle arrays and the parameters.
    pub fn new(
        particles: Particles<T, D>,
        params: SolverParams<T, D>,
        scheme: S,
        boundary: B,
    ) -> SphResult<Self> {
        let radius = ScaledKernel::<K, T, D>::new(scheme.h()).radius();
        let cll = CellLinkedList::new(radius, params.periodicity);
        Self::with_neighbors(particles, params, scheme, boundary, cll)
    }
}

impl<T, const D: usize, K, S, B, N> Solver<T, D, K, S, B, N>
where
    T: Real,
    K: Kernel,
    S: FluidScheme<T, D>,
    B: BoundaryModel,
    N: NeighborVisitor<T, D>,
{
    /// Assemble a solver around the neighbour search `neighbors`, whose radius must be the
    /// kernel support κh and whose periodicity that of `params`.
    pub fn with_neighbors(
        particles: Particles<T, D>,
        params: SolverParams<T, D>,
        scheme: S,
        boundary: B,
        neighbors: N,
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
        if scheme.transport() == Transport::Shifted && !(params.shifting > T::zero()) {
            return Err(SphError::invalid(
                "physics.shifting",
                "the shifted transport velocity needs a positive shifting coefficient",
            ));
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
            cll: neighbors,
            kernel,
            params,
            scheme,
            boundary,
            sound: vec![T::zero(); n],
            wall_vel: Vec::new(),
            grads: Vec::new(),
            shift_dv: Vec::new(),
            corr: Vec::new(),
            rates: Rates {
                acc: vec![Vector::zeros(); n],
                drho: vec![T::zero(); n],
                dmass: vec![T::zero(); n],
            },
            vel_prev: particles.vel.clone(),
            rho_prev: particles.rho.clone(),
            mass_prev: if S::EVOLVES_MASS {
                particles.mass.clone()
            } else {
                Vec::new()
            },
            pos0: Vec::new(),
            vel0: Vec::new(),
            rho0_state: Vec::new(),
            mass0: Vec::new(),
            have_rates: false,
            up,
            time: T::zero(),
            steps: 0,
            force_evaluations: 0,
            last_dt: T::zero(),
            next_dt: T::zero(),
            scratch: PermuteScratch::default(),
            tmp_vec: Vec::new(),
            shift_buf: Vec::new(),
            tmp_scalar: Vec::new(),
            tmp_ids: Vec::new(),
            order: Vec::new(),
            needs_resort: true,
            blocks: Vec::new(),
            summation_kappa: T::one(),
            open: Vec::new(),
            zone: Vec::new(),
            zone_tmp: Vec::new(),
            next_id: n as u32,
            inflow_mass: T::zero(),
            outflow_mass: T::zero(),
            open_keep: Vec::new(),
            open_spawn: Vec::new(),
            open_values: Vec::new(),
            particles,
        };
        s.summation_kappa = s.lattice_kappa();
        s.update_pressure();
        // Probes and observers may query the neighbour structure before the first step.
        s.cll.rebuild(&s.particles.pos)?;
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
    /// The boundary model.
    pub fn boundary(&self) -> &B {
        &self.boundary
    }
    /// The smoothing kernel at h.
    pub fn kernel(&self) -> &ScaledKernel<K, T, D> {
        &self.kernel
    }
    /// The neighbour search of the last force evaluation.
    pub fn neighbors(&self) -> &N {
        &self.cll
    }
    /// The kernel corrections L_i of the last force evaluation, in the current particle order
    /// ([`KernelCorrection`]; the identity for wall particles); empty when the option is off.
    pub fn kernel_corrections(&self) -> &[Matrix<T, D>] {
        &self.corr
    }

    /// Add open boundaries (inlet and outlet buffer zones, [`OpenBoundary`]): every
    /// [`ParticleKind::Buffer`] particle must lie in one zone's buffer, and no fluid particle
    /// may. Storage for `reserve` more particles is set aside, so that a run whose particle count
    /// changes by up to that much never reallocates (it still works beyond it, amortised).
    pub fn with_open_boundaries(
        mut self,
        zones: Vec<OpenBoundary<T, D>>,
        reserve: usize,
    ) -> SphResult<Self> {
        if zones.len() >= NO_ZONE as usize {
            return Err(SphError::invalid(
                "inlet/outlet",
                format!("at most {} open boundaries", NO_ZONE as usize - 1),
            ));
        }
        if self.scheme.transport() == Transport::Eulerian {
            return Err(SphError::invalid(
                "physics.transport",
                "open boundaries need moving particles (a Lagrangian or shifted transport)",
            ));
        }
        let p = &self.particles;
        let mut zone = vec![NO_ZONE; p.len()];
        for i in 0..p.len() {
            let inside = zones.iter().position(|z| z.contains(&p.pos[i]));
            match (p.kind[i], inside) {
                (ParticleKind::Buffer, Some(z)) => zone[i] = z as u8,
                (ParticleKind::Buffer, None) => {
                    return Err(SphError::invalid(
                        "inlet/outlet",
                        format!(
                            "buffer particle {} at {:?} lies in no open boundary's buffer",
                            self.ids[i],
                            p.pos[i].as_slice()
                        ),
                    ))
                }
                (ParticleKind::Fluid, Some(z)) => {
                    return Err(SphError::invalid(
                        "inlet/outlet",
                        format!(
                            "fluid particle {} at {:?} lies in the buffer of open boundary {z}",
                            self.ids[i],
                            p.pos[i].as_slice()
                        ),
                    ))
                }
                _ => {}
            }
        }
        self.zone = zone;
        self.open = zones;
        let n = self.particles.len() + reserve;
        let pa = &mut self.particles;
        for v in [&mut pa.rho, &mut pa.mass, &mut pa.pressure] {
            v.reserve(n.saturating_sub(v.len()));
        }
        for v in [&mut pa.pos, &mut pa.vel, &mut pa.normal] {
            v.reserve(n.saturating_sub(v.len()));
        }
        pa.kind.reserve(n.saturating_sub(pa.kind.len()));
        for v in [
            &mut self.rates.drho,
            &mut self.rates.dmass,
            &mut self.rho_prev,
            &mut self.sound,
        ] {
            v.reserve(n.saturating_sub(v.len()));
        }
        for v in [&mut self.rates.acc, &mut self.vel_prev] {
            v.reserve(n.saturating_sub(v.len()));
        }
        self.ids.reserve(n.saturating_sub(self.ids.len()));
        self.zone.reserve(n.saturating_sub(self.zone.len()));
        Ok(self)
    }

    /// The open boundaries.
    pub fn open_boundaries(&self) -> &[OpenBoundary<T, D>] {
        &self.open
    }

    /// Fluid mass that has entered through the inlets so far (net of back flow).
    pub fn inflow_mass(&self) -> T {
        self.inflow_mass
    }

    /// Fluid mass that has left through the outlets so far (net of back flow).
    pub fn outflow_mass(&self) -> T {
        self.outflow_mass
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
            .rebuild(&self.particles.pos)
            .map_err(|e| self.name_error(e))?;
        let Some(order) = self.cll.order() else {
            return Ok(());
        };
        self.order.clear();
        self.order.extend_from_slice(order);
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
        gather(&mut self.mass_prev, order, &mut self.tmp_scalar);
        gather(&mut self.rates.drho, order, &mut self.tmp_scalar);
        gather(&mut self.rates.dmass, order, &mut self.tmp_scalar);
        gather(&mut self.sound, order, &mut self.tmp_scalar);
        gather(&mut self.zone, order, &mut self.zone_tmp);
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

    /// Summation density for fluid particles (self term included), free-surface form:
    /// ρ_i = κ Σ_j m_j W_ij, where κ = ρ0 / (m Σ_k W(|k| dp)) over the infinite square lattice at
    /// the initial spacing dp = (m/ρ0)^{1/D}. κ removes the lattice-sum error of the kernel
    /// (O(0.1–1 %) at h/dp ≈ 1.3, which the Tait law would turn into a pressure offset of order
    /// c0² Δρ, larger than the hydrostatic pressure of a dam break). A particle whose support is
    /// truncated by a free surface (Shepard sum Σ_j V_j W_ij below
    /// [`SolverParams::surface_shepard`]) takes max(ρ_i, ρ0):
    /// its missing neighbours would otherwise read as tension and glue the surface together.
    fn summation_density(&mut self) {
        let k = self.kernel;
        let kappa = self.summation_kappa;
        let threshold = self.params.surface_shepard;
        let rho0 = self.scheme.eos().rho0();
        let cll = &self.cll;
        let p = &self.particles;
        let w0 = k.w(T::zero());
        let (pos, mass, rho, kind) = (&p.pos, &p.mass, &p.rho, &p.kind);
        self.tmp_scalar.clear();
        self.tmp_scalar.resize(p.len(), T::zero());
        self.tmp_scalar
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, out)| {
                if kind[i] != ParticleKind::Fluid {
                    *out = rho[i];
                    return;
                }
                let mut sum = mass[i] * w0;
                let mut shepard = mass[i] / rho[i] * w0;
                cll.for_each_neighbor(&pos[i], i, |j, _, r2| {
                    let w = k.w(r2.sqrt());
                    sum += mass[j] * w;
                    shepard += mass[j] / rho[j] * w;
                });
                let r = kappa * sum;
                *out = if shepard < threshold { r.max(rho0) } else { r };
            });
        std::mem::swap(&mut self.particles.rho, &mut self.tmp_scalar);
    }

    /// κ of [`summation_density`](Self::summation_density) from the first fluid particle's mass.
    fn lattice_kappa(&self) -> T {
        let rho0 = self.scheme.eos().rho0();
        let p = &self.particles;
        let Some(i) = (0..p.len()).find(|&i| p.kind[i] == ParticleKind::Fluid) else {
            return T::one();
        };
        let m = p.mass[i];
        let dp = (m / rho0).powf(T::one() / T::lit(D as f64));
        let reach = (self.kernel.radius() / dp).ceil().to_f64() as i64;
        let mut sum = T::zero();
        let mut idx = [-reach; D];
        loop {
            let r2 = idx
                .iter()
                .map(|&c| T::lit(c as f64) * dp)
                .fold(T::zero(), |a, x| a + x * x);
            sum += self.kernel.w(r2.sqrt());
            let mut d = 0;
            while d < D {
                idx[d] += 1;
                if idx[d] <= reach {
                    break;
                }
                idx[d] = -reach;
                d += 1;
            }
            if d == D {
                break;
            }
        }
        rho0 / (m * sum)
    }

    /// No-slip or free-slip wall velocities of DBC walls ([`WallVelocity`]); mDBC sets them in
    /// [`ghost_node_pass`](Self::ghost_node_pass).
    fn wall_velocity_pass(&mut self) {
        if self.params.wall_velocity == WallVelocity::Prescribed
            || self.boundary.ghost_nodes().is_some()
        {
            return;
        }
        let mode = self.params.wall_velocity;
        let normal = &self.particles.normal;
        let k = self.kernel;
        let cll = &self.cll;
        let p = &self.particles;
        let (pos, vel, kind) = (&p.pos, &p.vel, &p.kind);
        self.wall_vel.resize(p.len(), Vector::zeros());
        self.wall_vel
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, out)| {
                if kind[i] != ParticleKind::Boundary {
                    return;
                }
                let (mut sw, mut sv) = (T::zero(), Vector::<T, D>::zeros());
                cll.for_each_neighbor(&pos[i], i, |j, _, r2| {
                    if kind[j] == ParticleKind::Fluid {
                        let w = k.w(r2.sqrt());
                        sw += w;
                        sv += vel[j] * w;
                    }
                });
                *out = if sw > T::zero() {
                    seen_wall_velocity(mode, &vel[i], &(sv / sw), &normal[i])
                } else {
                    vel[i]
                };
            });
    }

    /// mDBC ([`BoundaryModel::ghost_nodes`]): each wall particle takes the density of the fluid
    /// at its ghost node x_g = x_w + 2 n_w extrapolated to x_w by the first-order fit of
    /// [`GhostMoments`] (English et al. 2021), clamped by the model, and for no- or free-slip
    /// the ghost-node velocity mirrored about the wall ([`WallVelocity`]). A wall without a normal (geometry unknown) or without fluid
    /// around its ghost rests at ρ0 with its own velocity. One point query per wall particle.
    fn ghost_node_pass(&mut self) {
        let Some(threshold) = self.boundary.ghost_nodes() else {
            return;
        };
        let threshold = T::lit(threshold);
        let rho0 = self.scheme.eos().rho0();
        let mode = self.params.wall_velocity;
        let k = self.kernel;
        let cll = &self.cll;
        let boundary = self.boundary;
        let p = &mut self.particles;
        let (pos, vel, mass, kind, normal) = (&p.pos, &p.vel, &p.mass, &p.kind, &p.normal);
        let rho_now: &[T] = &p.rho;
        self.tmp_scalar.clear();
        self.tmp_scalar.resize(pos.len(), T::zero());
        self.wall_vel.resize(pos.len(), Vector::zeros());
        self.tmp_scalar
            .par_iter_mut()
            .zip(self.wall_vel.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, (rho_out, vel_out))| {
                *rho_out = rho_now[i];
                *vel_out = vel[i];
                if kind[i] != ParticleKind::Boundary {
                    return;
                }
                *rho_out = rho0;
                if normal[i].norm_squared() == T::zero() {
                    return;
                }
                let x_g = pos[i] + normal[i] * T::lit(2.0);
                let g = fluid_moments_at(cll, &k, &x_g, kind, mass, rho_now, vel);
                if let Some((rho_w, v_g)) = g.extrapolate(&(pos[i] - x_g), threshold) {
                    *rho_out = boundary.correct_wall_density(rho_w, rho0);
                    *vel_out = seen_wall_velocity(mode, &vel[i], &v_g, &normal[i]);
                }
            });
        for (i, r) in self.tmp_scalar.iter().enumerate() {
            if kind[i] == ParticleKind::Boundary {
                p.rho[i] = *r;
            }
        }
        if mode == WallVelocity::Prescribed {
            self.wall_vel.clear();
        }
    }

    /// Open boundaries ([`OpenBoundary`]): the velocity and density of every buffer particle,
    /// fixed or from the first-order fit of the fluid at its ghost node x_g = x − 2 d n_b (the
    /// [`GhostMoments`] of mDBC; Tafuni et al. 2018), before the pressure is computed. A fixed
    /// gauge pressure p becomes ρ = ρ(p + p0) by the equation of state; the hydrostatic one
    /// p = ρ0 |g| (z_level − z). Where no fluid is near the ghost node the particle keeps its
    /// state. One point query per buffer particle that needs the fit.
    fn open_boundary_values(&mut self) {
        if self.open.is_empty() {
            return;
        }
        // the determinant threshold of mDBC's fit (English et al. 2021)
        let threshold = T::lit(1e-3);
        let eos = *self.scheme.eos();
        let rho0 = eos.rho0();
        let p0 = eos.pressure(rho0);
        let g = self.params.gravity.norm();
        let k = self.kernel;
        let cll = &self.cll;
        let open = &self.open;
        let zone = &self.zone;
        let p = &self.particles;
        let (pos, vel, rho, mass, kind) = (&p.pos, &p.vel, &p.rho, &p.mass, &p.kind);
        self.open_values.clear();
        self.open_values
            .resize(p.len(), (Vector::zeros(), T::zero()));
        self.open_values
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, out)| {
                *out = (vel[i], rho[i]);
                if kind[i] != ParticleKind::Buffer {
                    return;
                }
                let z = &open[zone[i] as usize];
                let x = pos[i];
                let fixed_v = matches!(z.velocity, OpenVelocity::Fixed(_));
                let fixed_p = matches!(
                    z.pressure,
                    OpenPressure::Fixed(_) | OpenPressure::Hydrostatic
                );
                let x_g = z.ghost(&x);
                let fit: Option<GhostFit<T, D>> = if fixed_v && fixed_p {
                    None
                } else {
                    fluid_moments_at(cll, &k, &x_g, kind, mass, rho, vel).fit(threshold)
                };
                let v = z.velocity_at(&x, fit.as_ref(), &vel[i]);
                let r = match (z.pressure, fit) {
                    (OpenPressure::Fixed(pg), _) => eos.density(pg + p0),
                    (OpenPressure::Hydrostatic, _) => {
                        let depth = z.water_level.map_or(T::zero(), |l| l - x[z.level_axis]);
                        eos.density(rho0 * g * depth.max(T::zero()) + p0)
                    }
                    (OpenPressure::ZeroGradient, Some(f)) => f.rho,
                    (OpenPressure::Extrapolated, Some(f)) => f.rho + f.grad_rho.dot(&(x - x_g)),
                    (_, None) => rho[i],
                };
                *out = (v, r);
            });
        let p = &mut self.particles;
        for (i, (v, r)) in self.open_values.iter().enumerate() {
            if p.kind[i] == ParticleKind::Buffer {
                p.vel[i] = *v;
                p.rho[i] = *r;
            }
        }
    }

    /// The end-of-step events of the open boundaries ([`OpenBoundary::classify`]): buffer
    /// particles advance with their velocity; inlet buffer particles that crossed the interface
    /// become fluid and are replaced at the back of the buffer; fluid entering an outlet becomes
    /// buffer; particles leaving a buffer's far side (or flowing back into an inlet) are removed.
    /// Every per-particle array is compacted and extended in place, so storage grows only when
    /// the particle count exceeds its largest value so far.
    fn open_boundary_step(&mut self, dt: T) {
        if self.open.is_empty() {
            return;
        }
        let n = self.particles.len();
        {
            let p = &mut self.particles;
            for i in 0..n {
                if p.kind[i] == ParticleKind::Buffer {
                    let v = p.vel[i];
                    p.pos[i] += v * dt;
                }
            }
        }
        self.open_keep.clear();
        self.open_keep.resize(n, true);
        self.open_spawn.clear();
        let mut removed = false;
        let p = &mut self.particles;
        for i in 0..n {
            match p.kind[i] {
                ParticleKind::Buffer => {
                    let z = &self.open[self.zone[i] as usize];
                    match z.classify(&p.pos[i], true) {
                        OpenEvent::EnterFluid => {
                            p.kind[i] = ParticleKind::Fluid;
                            // the leapfrog history of the new fluid particle is its own state
                            self.vel_prev[i] = p.vel[i];
                            self.rho_prev[i] = p.rho[i];
                            if let Some(m) = self.mass_prev.get_mut(i) {
                                *m = p.mass[i];
                            }
                            match z.kind {
                                OpenKind::Inlet => {
                                    self.inflow_mass += p.mass[i];
                                    let x = z.spawn_position(&p.pos[i]);
                                    if z.below_level(&x) {
                                        self.open_spawn.push((
                                            x,
                                            p.vel[i],
                                            p.rho[i],
                                            p.mass[i],
                                            self.zone[i],
                                        ));
                                    }
                                }
                                OpenKind::Outlet => self.outflow_mass -= p.mass[i],
                            }
                            self.zone[i] = NO_ZONE;
                        }
                        OpenEvent::Remove => {
                            self.open_keep[i] = false;
                            removed = true;
                        }
                        OpenEvent::Stay | OpenEvent::EnterBuffer => {}
                    }
                }
                ParticleKind::Fluid => {
                    for (zi, z) in self.open.iter().enumerate() {
                        match z.classify(&p.pos[i], false) {
                            OpenEvent::EnterBuffer => {
                                p.kind[i] = ParticleKind::Buffer;
                                self.zone[i] = zi as u8;
                                self.outflow_mass += p.mass[i];
                                break;
                            }
                            OpenEvent::Remove => {
                                self.open_keep[i] = false;
                                removed = true;
                                self.inflow_mass -= p.mass[i];
                                break;
                            }
                            _ => {}
                        }
                    }
                }
                ParticleKind::Boundary => {}
            }
        }
        if removed {
            let keep = &self.open_keep;
            p.retain_mask(keep);
            // arrays not in use (empty, or sized by another scheme) are left alone
            fn compact<X>(v: &mut Vec<X>, keep: &[bool]) {
                if v.len() == keep.len() {
                    sph_core::retain_by_mask(v, keep);
                }
            }
            compact(&mut self.ids, keep);
            compact(&mut self.zone, keep);
            compact(&mut self.sound, keep);
            compact(&mut self.vel_prev, keep);
            compact(&mut self.rho_prev, keep);
            compact(&mut self.mass_prev, keep);
            compact(&mut self.rates.acc, keep);
            compact(&mut self.rates.drho, keep);
            compact(&mut self.rates.dmass, keep);
        }
        let c0 = self.scheme.eos().c0();
        for &(x, v, rho, m, z) in &self.open_spawn {
            p.push(x, v, rho, m, ParticleKind::Buffer);
            self.ids.push(self.next_id);
            self.next_id = self.next_id.wrapping_add(1);
            self.zone.push(z);
            self.sound.push(c0);
            self.vel_prev.push(v);
            self.rho_prev.push(rho);
            if S::EVOLVES_MASS {
                self.mass_prev.push(m);
            }
            self.rates.acc.push(Vector::zeros());
            self.rates.drho.push(T::zero());
            self.rates.dmass.push(T::zero());
        }
        if !self.open_spawn.is_empty() {
            self.update_pressure();
        }
    }

    /// Renormalised gradients of the fluid particles, those the scheme asks for
    /// ([`FluidScheme::gradients`]): ⟨∇ρ⟩^L_i = L_i Σ_j (ρ_j − ρ_i) ∇_iW_ij V_j (Antuono et al.
    /// 2010) and ⟨∇v⟩^L_i with rows L_i Σ_j (v_j − v_i)_a ∇_iW_ij V_j, where
    /// L_i = [Σ_j V_j ∇_iW_ij ⊗ (x_j − x_i)]⁻¹ over fluid neighbours (lecture, "MLS /
    /// renormalisation"); where that moment matrix is singular or ill-conditioned (isolated or
    /// splashing particles) L_i falls back to the identity ([`Renormalization::from_moment`]).
    /// One neighbour pass for both.
    fn gradient_pass(&mut self) {
        let need = self.scheme.gradients();
        if !need.density && !need.velocity {
            return;
        }
        let k = self.kernel;
        let cll = &self.cll;
        let p = &self.particles;
        let (pos, vel, rho, mass, kind) = (&p.pos, &p.vel, &p.rho, &p.mass, &p.kind);
        let cfg = RenormalizationConfig::default();
        self.grads
            .resize(p.len(), (Vector::zeros(), Matrix::zeros()));
        self.grads
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, out)| {
                *out = (Vector::zeros(), Matrix::zeros());
                if kind[i] != ParticleKind::Fluid {
                    return;
                }
                let mut m = Matrix::<T, D>::zeros();
                let mut g = Vector::<T, D>::zeros();
                let mut gv = Matrix::<T, D>::zeros();
                cll.for_each_neighbor(&pos[i], i, |j, x_ij, r2| {
                    // buffer particles carry fluid states; only walls are left out
                    if kind[j] == ParticleKind::Boundary {
                        return;
                    }
                    let grad = x_ij * (-k.f(r2.sqrt()));
                    let vol = mass[j] / rho[j];
                    m += pair::renormalization_moment(&grad, &x_ij, vol);
                    if need.density {
                        g += grad * ((rho[j] - rho[i]) * vol);
                    }
                    if need.velocity {
                        gv += grad * (vel[j] - vel[i]).transpose() * vol;
                    }
                });
                let l = Renormalization::from_moment(&m, &cfg).matrix;
                *out = (l * g, (l * gv).transpose());
            });
    }

    /// The kernel corrections L_i of the fluid particles ([`KernelCorrection`], lecture "SPH -
    /// Boundary conditions - kernel corrections") from the current positions and volumes, over
    /// all neighbours (fluid and wall) and, for Shepard, the self term. Skipped, with `corr`
    /// left empty, when the option is off; the buffer is reused from step to step.
    fn correction_pass(&mut self) {
        let mode = self.params.kernel_correction;
        if mode == KernelCorrection::None {
            return;
        }
        let k = self.kernel;
        let cll = &self.cll;
        let p = &self.particles;
        let (pos, rho, mass, kind) = (&p.pos, &p.rho, &p.mass, &p.kind);
        let w0 = k.w(T::zero());
        let cfg = RenormalizationConfig::default();
        self.corr.resize(p.len(), Matrix::identity());
        self.corr
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, out)| {
                *out = Matrix::identity();
                if kind[i] != ParticleKind::Fluid {
                    return;
                }
                let mut sums = CorrectionSums::new(mass[i] / rho[i] * w0);
                cll.for_each_neighbor(&pos[i], i, |j, x_ij, r2| {
                    let r = r2.sqrt();
                    sums.add(mass[j] / rho[j], k.w(r), &(x_ij * (-k.f(r))), &x_ij);
                });
                *out = sums.matrix(mode, &cfg);
            });
    }

    /// The shifting velocity of the shifted transport (R-ALE-SPH, [`Transport::Shifted`]):
    /// δv_i = −A h U ∇C_i, ∇C_i = Σ_j V_j ∇_iW_ij, U the largest fluid speed (the displacement of
    /// [`SolverParams::shifting`] per unit time); zero where the Shepard sum is below 0.95
    /// (free surface).
    fn transport_pass(&mut self) {
        if self.scheme.transport() != Transport::Shifted {
            return;
        }
        let k = self.kernel;
        let cll = &self.cll;
        let p = &self.particles;
        let (pos, rho, mass, kind) = (&p.pos, &p.rho, &p.mass, &p.kind);
        let u_max = max_fluid_speed(p);
        let scale = self.params.shifting * k.h() * u_max;
        let w0 = k.w(T::zero());
        self.shift_dv.resize(p.len(), Vector::zeros());
        self.shift_dv
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, out)| {
                *out = Vector::zeros();
                if kind[i] != ParticleKind::Fluid {
                    return;
                }
                let mut sums = ShiftSums::new(mass[i] / rho[i] * w0);
                cll.for_each_neighbor(&pos[i], i, |j, x_ij, r2| {
                    let r = r2.sqrt();
                    sums.add(mass[j] / rho[j], k.w(r), &(x_ij * (-k.f(r))));
                });
                *out = sums.shift(scale);
            });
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
                .rebuild(&self.particles.pos)
                .map_err(|e| self.name_error(e))
        }
    }

    /// Density rates Dρ/Dt only, at the current positions and velocities (the cell list must be
    /// current). Used by the kick–drift–kick integrator to drift ρ with the half-step velocity.
    fn density_pass(&mut self) {
        self.gradient_pass();
        self.transport_pass();
        self.wall_velocity_pass();
        self.correction_pass();
        let corr = &self.corr;
        let kernel = self.kernel;
        let scheme = &self.scheme;
        let cll = &self.cll;
        let up = self.up;
        let walls_evolve = self.boundary.evolves_wall_density();
        let view = DataView {
            p: &self.particles,
            sound: &self.sound,
            grads: &self.grads,
            shift_dv: &self.shift_dv,
            wall_vel: &self.wall_vel,
            transport: scheme.transport(),
        };
        let (pos, kind) = (&self.particles.pos, &self.particles.kind);
        self.rates
            .drho
            .par_iter_mut()
            .zip(self.rates.dmass.par_iter_mut())
            .enumerate()
            .with_min_len(128)
            .for_each(|(i, (drho, dmass))| {
                let pi = view.get(i);
                let (mut d, mut dm) = (T::zero(), T::zero());
                let fluid_i = kind[i] == ParticleKind::Fluid;
                if fluid_i || (walls_evolve && kind[i] == ParticleKind::Boundary) {
                    cll.for_each_neighbor(&pos[i], i, |j, x_ij, r2| {
                        let fluid_j = kind[j] == ParticleKind::Fluid;
                        let f = kernel.f(r2.sqrt());
                        let pair = PairData {
                            x_ij,
                            r2,
                            f,
                            z_ij: x_ij.dot(&up),
                            grad: pair_gradient(corr, i, j, fluid_i, fluid_j, x_ij * (-f)),
                        };
                        let pj = view.get(j);
                        use ParticleKind::{Boundary, Buffer, Fluid};
                        let r = match (kind[i], kind[j]) {
                            (Fluid, Fluid | Buffer) => scheme.fluid_pair(&pi, &pj, &pair),
                            (Fluid, Boundary) => scheme.wall_pair(&pi, &pj, &pair),
                            (Boundary, Fluid) => PairRates {
                                drho: scheme.wall_density_rate(&pi, &pj, &pair),
                                ..PairRates::default()
                            },
                            _ => PairRates::default(),
                        };
                        d += r.drho;
                        if S::EVOLVES_MASS {
                            dm += r.dmass;
                        }
                    });
                }
                *drho = d;
                *dmass = dm;
            });
    }

    /// Pressure, then the fused pair loop for accelerations and density rates (the cell list must
    /// be current). Returns the CFL time step.
    fn force_pass(&mut self, t: T) -> SphResult<T> {
        if self.params.density == DensityMode::Summation {
            self.summation_density();
        }
        self.ghost_node_pass();
        self.open_boundary_values();
        self.update_pressure();
        self.gradient_pass();
        self.transport_pass();
        self.wall_velocity_pass();
        self.correction_pass();
        let corr = &self.corr;
        let gravity = self.gravity_at(t);
        let kernel = self.kernel;
        let scheme = &self.scheme;
        let cll = &self.cll;
        let p = &self.particles;
        let sound = &self.sound;
        let up = self.up;
        let walls_evolve = self.boundary.evolves_wall_density();
        let (pos, kind) = (&p.pos, &p.kind);
        let view = DataView {
            p,
            sound,
            grads: &self.grads,
            shift_dv: &self.shift_dv,
            wall_vel: &self.wall_vel,
            transport: scheme.transport(),
        };
        let data = |i: usize| view.get(i);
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
            .zip(self.rates.dmass.par_chunks_mut(block_len))
            .zip(self.blocks.par_iter_mut())
            .enumerate()
            .for_each(|(b, (((acc, drho), dmass), scratch))| {
                let start = b * block_len;
                let end = start + acc.len();
                let spill_len = window.min(n - end);
                acc.fill(zero);
                drho.fill(T::zero());
                dmass.fill(T::zero());
                scratch.acc.clear();
                scratch.acc.resize(spill_len, zero);
                scratch.drho.clear();
                scratch.drho.resize(spill_len, T::zero());
                scratch.dmass.clear();
                if S::EVOLVES_MASS {
                    scratch.dmass.resize(spill_len, T::zero());
                }
                scratch.overflow.clear();
                scratch.mu = T::zero();
                for i in start..end {
                    // a wall particle i still owns its pairs with fluid j > i (they give j
                    // its wall term) even when wall densities do not evolve (mDBC)
                    let fluid_i = kind[i] == ParticleKind::Fluid;
                    let pi = data(i);
                    let (mut a_i, mut d_i, mut m_i, mut mu) =
                        (zero, T::zero(), T::zero(), scratch.mu);
                    cll.for_each_neighbor_after(&pos[i], i, |j, x_ij, r2| {
                        let fluid_j = kind[j] == ParticleKind::Fluid;
                        if !fluid_i && !fluid_j {
                            return;
                        }
                        let f = kernel.f(r2.sqrt());
                        let pair = PairData {
                            x_ij,
                            r2,
                            f,
                            z_ij: x_ij.dot(&up),
                            grad: pair_gradient(corr, i, j, fluid_i, fluid_j, x_ij * (-f)),
                        };
                        let pj = data(j);
                        let back = || pair.reversed();
                        use ParticleKind::{Boundary, Buffer, Fluid};
                        let (ri, rj) = match (kind[i], kind[j]) {
                            (Fluid, Fluid) => scheme.fluid_pair_both(&pi, &pj, &pair),
                            // a buffer particle acts on the fluid as a fluid neighbour; its own
                            // state is imposed by the open boundary
                            (Fluid, Buffer) => (
                                scheme.fluid_pair_both(&pi, &pj, &pair).0,
                                PairRates::default(),
                            ),
                            (Buffer, Fluid) => (
                                PairRates::default(),
                                scheme.fluid_pair_both(&pi, &pj, &pair).1,
                            ),
                            (Fluid, _) => {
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
                                        ..PairRates::default()
                                    },
                                )
                            }
                            (Boundary, _) => {
                                let rj = scheme.wall_pair(&pj, &pi, &back());
                                let di = if walls_evolve {
                                    scheme.wall_density_rate(&pi, &pj, &pair)
                                } else {
                                    T::zero()
                                };
                                (
                                    PairRates {
                                        drho: di,
                                        mu: rj.mu,
                                        ..PairRates::default()
                                    },
                                    rj,
                                )
                            }
                            (Buffer, _) => return,
                        };
                        a_i += ri.acc;
                        d_i += ri.drho;
                        mu = mu.max(ri.mu);
                        if S::EVOLVES_MASS {
                            m_i += ri.dmass;
                        }
                        if j < end {
                            acc[j - start] += rj.acc;
                            drho[j - start] += rj.drho;
                            if S::EVOLVES_MASS {
                                dmass[j - start] += rj.dmass;
                            }
                        } else if j - end < spill_len {
                            scratch.acc[j - end] += rj.acc;
                            scratch.drho[j - end] += rj.drho;
                            if S::EVOLVES_MASS {
                                scratch.dmass[j - end] += rj.dmass;
                            }
                        } else {
                            scratch.overflow.push((j as u32, rj.acc, rj.drho, rj.dmass));
                        }
                    });
                    acc[i - start] += a_i;
                    drho[i - start] += d_i;
                    dmass[i - start] += m_i;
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
            for (k, m) in scratch.dmass.iter().enumerate() {
                self.rates.dmass[end + k] += *m;
            }
            for &(j, a, d, m) in &scratch.overflow {
                self.rates.acc[j as usize] += a;
                self.rates.drho[j as usize] += d;
                self.rates.dmass[j as usize] += m;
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
        if self.steps == 0 && self.open.is_empty() && self.particles.count(ParticleKind::Buffer) > 0
        {
            return Err(SphError::invalid(
                "inlet/outlet",
                "buffer particles without open boundaries (Solver::with_open_boundaries)",
            ));
        }
        self.needs_resort = self
            .steps
            .is_multiple_of(self.params.resort_interval as u64);
        let rho0 = self.scheme.eos().rho0();
        let dt = match self.params.integrator {
            Integrator::Verlet => self.step_verlet(rho0)?,
            Integrator::Symplectic => self.step_symplectic(rho0)?,
            Integrator::PredictorCorrector => self.step_predictor_corrector(rho0)?,
        };
        if self.scheme.transport() == Transport::Lagrangian {
            self.shift_particles(dt)?;
        }
        self.open_boundary_step(dt);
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
        if S::EVOLVES_MASS {
            let p = &mut self.particles;
            let rates = &self.rates;
            p.mass
                .par_iter_mut()
                .zip(self.mass_prev.par_iter_mut())
                .enumerate()
                .with_min_len(1024)
                .for_each(|(i, (m, mp))| {
                    let m_old = *m;
                    *m = if euler {
                        *m + rates.dmass[i] * dt
                    } else {
                        *mp + rates.dmass[i] * two_dt
                    };
                    *mp = m_old;
                });
        }
        let drift = Drift::new(self.scheme.transport(), &self.shift_dv);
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
                    if let Some(v0) = drift.velocity(i, v) {
                        *x += v0 * dt + a * half_dt2;
                    }
                    *v = if euler { *v + a * dt } else { *vp + a * two_dt };
                    *rho = if euler {
                        *rho + d * dt
                    } else {
                        *rp + d * two_dt
                    };
                } else if p.kind[i] == ParticleKind::Boundary {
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
        self.wrap_positions();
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
            let drift = Drift::new(self.scheme.transport(), &self.shift_dv);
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
                        if let Some(v0) = drift.velocity(i, v) {
                            *x += v0 * dt;
                        }
                    }
                });
        }
        self.wrap_positions();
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
                    *rho = if p.kind[i] == ParticleKind::Boundary {
                        b.correct_wall_density(r, rho0)
                    } else {
                        r
                    };
                });
            if S::EVOLVES_MASS {
                p.mass
                    .par_iter_mut()
                    .zip(rates.dmass.par_iter())
                    .with_min_len(1024)
                    .for_each(|(m, dm)| *m += *dm * dt);
            }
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
        if S::EVOLVES_MASS {
            self.mass0.clone_from(&self.particles.mass);
            let p = &mut self.particles;
            p.mass
                .par_iter_mut()
                .zip(self.rates.dmass.par_iter())
                .with_min_len(1024)
                .for_each(|(m, dm)| *m += *dm * half);
        }
        {
            let drift = Drift::new(self.scheme.transport(), &self.shift_dv);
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
                        if let Some(v0) = drift.velocity(i, v) {
                            *x += v0 * half;
                        }
                        *v += rates.acc[i] * half;
                        *rho += rates.drho[i] * half;
                    } else if p.kind[i] == ParticleKind::Boundary {
                        *rho = b.correct_wall_density(*rho + rates.drho[i] * half, rho0);
                    }
                });
        }
        self.wrap_positions();
        self.evaluate(self.time + half)?;
        if S::EVOLVES_MASS {
            let p = &mut self.particles;
            p.mass
                .par_iter_mut()
                .zip(self.rates.dmass.par_iter())
                .zip(self.mass0.par_iter())
                .with_min_len(1024)
                .for_each(|((m, dm), m0)| *m = *m0 + *dm * dt);
        }
        let drift = Drift::new(self.scheme.transport(), &self.shift_dv);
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
                    let v_mid = (v0[i] + *v) * T::lit(0.5);
                    if let Some(u) = drift.velocity(i, &v_mid) {
                        *x = x0[i] + u * dt;
                    }
                    *rho = r0[i] + rates.drho[i] * dt;
                } else if p.kind[i] == ParticleKind::Boundary {
                    *rho = b.correct_wall_density(r0[i] + rates.drho[i] * dt, rho0);
                }
            });
        self.wrap_positions();
        Ok(dt)
    }

    /// Fickian particle shifting ([`SolverParams::shifting`]), at the positions after the step.
    fn shift_particles(&mut self, dt: T) -> SphResult<()> {
        let a = self.params.shifting;
        if !(a > T::zero()) {
            return Ok(());
        }
        self.cll
            .rebuild(&self.particles.pos)
            .map_err(|e| self.name_error(e))?;
        let k = self.kernel;
        let h = k.h();
        let cll = &self.cll;
        let p = &self.particles;
        let (pos, vel, rho, mass, kind) = (&p.pos, &p.vel, &p.rho, &p.mass, &p.kind);
        let w0 = k.w(T::zero());
        let u_max = max_fluid_speed(p);
        let scale = a * h * u_max * dt;
        let cfg = RenormalizationConfig::default();
        let zero = Vector::<T, D>::zeros();
        self.shift_buf.clear();
        self.shift_buf.resize(p.len(), (zero, zero, T::zero()));
        self.shift_buf
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, out)| {
                if kind[i] != ParticleKind::Fluid {
                    return;
                }
                let mut sums = ShiftSums::new(mass[i] / rho[i] * w0);
                let mut moment = Matrix::<T, D>::zeros();
                let mut dv = Matrix::<T, D>::zeros();
                let mut drho = Vector::<T, D>::zeros();
                cll.for_each_neighbor(&pos[i], i, |j, x_ij, r2| {
                    let r = r2.sqrt();
                    let vol = mass[j] / rho[j];
                    let grad = x_ij * (-k.f(r));
                    sums.add(vol, k.w(r), &grad);
                    if kind[j] != ParticleKind::Boundary {
                        moment += pair::renormalization_moment(&grad, &x_ij, vol);
                        dv += grad * (vel[j] - vel[i]).transpose() * vol;
                        drho += grad * ((rho[j] - rho[i]) * vol);
                    }
                });
                if let Some(dx) = sums.try_shift(scale) {
                    // Taylor correction to the new position (Xu et al. 2009; Lind et al. 2012):
                    // φ(x + δx) ≈ φ + δx·∇φ with renormalised gradients, so that shifting moves
                    // the particle without dragging its velocity and density along.
                    let l = Renormalization::from_moment(&moment, &cfg).matrix;
                    let grad_v = l * dv;
                    *out = (dx, grad_v.transpose() * dx, (l * drho).dot(&dx));
                }
            });
        let per = self.params.periodicity;
        let shift = &self.shift_buf;
        let p = &mut self.particles;
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.rho.par_iter_mut())
            .zip(shift.par_iter())
            .with_min_len(4096)
            .for_each(|(((x, v), r), (dx, dv, drho))| {
                *x = per.wrap(&(*x + *dx));
                *v += *dv;
                *r += *drho;
            });
        Ok(())
    }

    /// Bring positions that left the periodic box back in through the opposite face.
    fn wrap_positions(&mut self) {
        let per = self.params.periodicity;
        if per.any() {
            self.particles
                .pos
                .par_iter_mut()
                .with_min_len(4096)
                .for_each(|x| *x = per.wrap(x));
        }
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
            // R-ALE-SPH exchanges mass between particles; a particle emptied of it has no volume
            let mass_ok = !S::EVOLVES_MASS || p.mass[i] > T::zero();
            !(finite && mass_ok && p.rho[i] >= lo && p.rho[i] <= hi)
        });
        if let Some(i) = bad {
            let reason = if !(p.mass[i] > T::zero()) {
                format!("mass {} is no longer positive", p.mass[i])
            } else if !p.rho[i].is_finite() || !p.pos[i].iter().all(|c| c.is_finite()) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use sph_kernels::WendlandC2;

    type V2 = Vector<f64, 2>;

    /// A square lattice of spacing `dp` filling y ≤ 0 (a flat free surface at the top row),
    /// wide and deep enough that the particles checked below see only the surface truncation.
    fn half_plane(dp: f64) -> Vec<V2> {
        let mut x = Vec::new();
        for i in -8..=8 {
            for j in -8..=0 {
                x.push(V2::new(i as f64 * dp, j as f64 * dp));
            }
        }
        x
    }

    /// The support sums of the particle at `xi` over the lattice `pos` with uniform volume `vol`.
    fn sums_at(
        k: &ScaledKernel<WendlandC2, f64, 2>,
        pos: &[V2],
        xi: V2,
        vol: f64,
    ) -> CorrectionSums<f64, 2> {
        let mut s = CorrectionSums::new(vol * k.w(0.0));
        for xj in pos {
            let x_ij = xi - xj;
            let r = x_ij.norm();
            if r > 0.0 && r < k.radius() {
                s.add(vol, k.w(r), &(x_ij * (-k.f(r))), &x_ij);
            }
        }
        s
    }

    /// Σ_j V (f_j − f_i) L ∇_iW_ij for a field `f`.
    fn gradient_sum(
        k: &ScaledKernel<WendlandC2, f64, 2>,
        pos: &[V2],
        xi: V2,
        vol: f64,
        l: &Matrix<f64, 2>,
        f: impl Fn(&V2) -> f64,
    ) -> V2 {
        let mut g = V2::zeros();
        for xj in pos {
            let x_ij = xi - xj;
            let r = x_ij.norm();
            if r > 0.0 && r < k.radius() {
                g += l * (x_ij * (-k.f(r))) * ((f(xj) - f(&xi)) * vol);
            }
        }
        g
    }

    /// MLS (lecture, "SPH - Boundary conditions - kernel corrections"): for a linear field
    /// f = a + b·x, Σ_j V_j (f_j − f_i) ∇_iW_ij = M_i b exactly, M_i the moment matrix, so
    /// L_i = M_i⁻¹ returns b up to round-off, whatever the support: ~30 terms of size |b| dp F V
    /// times cond(M) ≲ 10 at a flat surface give errors of order 1e-14 |b|, bounded by 1e-12.
    /// Uncorrected, the surface row misses the upper half of its support: M_yy ≈ ½, the normal
    /// gradient is about half the true one (anything beyond 10 % would already show the
    /// truncation).
    #[test]
    fn mls_correction_reproduces_linear_gradients_at_a_free_surface() {
        let dp = 0.1;
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3 * dp);
        let pos = half_plane(dp);
        let vol = dp * dp;
        let b = V2::new(2.0, -5.0);
        let f = |x: &V2| 3.0 + b.dot(x);
        let cfg = RenormalizationConfig::default();
        let surface = V2::zeros();
        let sums = sums_at(&k, &pos, surface, vol);
        let l = sums.matrix(KernelCorrection::Mls, &cfg);
        let corrected = gradient_sum(&k, &pos, surface, vol, &l, f);
        assert!(
            (corrected - b).norm() <= 1e-12 * b.norm(),
            "MLS-corrected gradient {corrected:?}, exact {b:?}"
        );
        let plain = gradient_sum(&k, &pos, surface, vol, &Matrix::identity(), f);
        let err = (plain - b).norm() / b.norm();
        eprintln!("surface row: uncorrected linear gradient off by {err:.3} (relative)");
        assert!(err > 0.1, "uncorrected surface gradient off by only {err}");
        // one row deeper the support is complete to within the kernel's reach (2h = 2.6 dp):
        // the correction is then only the lattice quadrature error (≈ 2.6 % for Wendland C2 at
        // h = 1.3 dp, docs/operators.md), and still exact for the linear field
        let deep = V2::new(0.0, -4.0 * dp);
        let l_deep = sums_at(&k, &pos, deep, vol).matrix(KernelCorrection::Mls, &cfg);
        assert!((l_deep - Matrix::identity()).norm() < 0.05, "L = {l_deep}");
        let g_deep = gradient_sum(&k, &pos, deep, vol, &l_deep, f);
        assert!((g_deep - b).norm() <= 1e-12 * b.norm());
        // no correction is the identity
        assert_eq!(
            sums.matrix(KernelCorrection::None, &cfg),
            Matrix::<f64, 2>::identity()
        );
    }

    /// Shepard: L_i = I/γ_i with γ_i = Σ_j V_j W_ij, self term included (sum recomputed here
    /// term by term; the two agree to the round-off of ~30 positive terms, 1e-14 relative).
    /// At the surface row γ is well below 1 (about half the support is empty); in the bulk it
    /// is the full lattice sum.
    #[test]
    fn shepard_factor_is_the_inverse_shepard_sum() {
        let dp = 0.1;
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3 * dp);
        let pos = half_plane(dp);
        let vol = dp * dp;
        let cfg = RenormalizationConfig::default();
        for (xi, truncated) in [(V2::zeros(), true), (V2::new(0.1, -0.4), false)] {
            let gamma: f64 = pos
                .iter()
                .map(|xj| (xi - xj).norm())
                .filter(|&r| r < k.radius())
                .map(|r| vol * k.w(r))
                .sum();
            let l = sums_at(&k, &pos, xi, vol).matrix(KernelCorrection::Shepard, &cfg);
            let expect = Matrix::<f64, 2>::identity() / gamma;
            assert!(
                (l - expect).norm() <= 1e-14 * expect.norm(),
                "{l} vs {expect}"
            );
            eprintln!("γ = {gamma:.4} at {xi:?}");
            if truncated {
                assert!(gamma < 0.9, "surface γ = {gamma}");
            } else {
                // complete support: γ is the infinite-lattice sum Σ_k V W(|k| dp), self term
                // included (1.0105 for Wendland C2 at h = 1.3 dp: the lattice quadrature error
                // that the summation density's κ removes; without the self term it would be
                // lower by V W(0) ≈ 0.3)
                let lattice: f64 = (-4..=4)
                    .flat_map(|a| (-4..=4).map(move |b| V2::new(a as f64, b as f64) * dp))
                    .map(|x| vol * k.w(x.norm()))
                    .sum();
                assert!(
                    (gamma - lattice).abs() <= 1e-14,
                    "bulk γ = {gamma}, lattice {lattice}"
                );
            }
        }
    }

    /// The pair gradient is exactly antisymmetric (i ↔ j with −∇W negates it), which is what
    /// lets the symmetric pair loop conserve momentum with the correction on; without
    /// corrections it is the plain gradient, bit for bit.
    #[test]
    fn pair_gradient_is_antisymmetric_and_plain_without_corrections() {
        let corr = [
            Matrix::<f64, 2>::new(1.7, 0.2, -0.1, 0.9),
            Matrix::<f64, 2>::new(1.1, -0.3, 0.05, 2.2),
        ];
        let g = V2::new(0.37, -1.3);
        for (fi, fj) in [(true, true), (true, false), (false, true)] {
            let ij = pair_gradient(&corr, 0, 1, fi, fj, g);
            let ji = pair_gradient(&corr, 1, 0, fj, fi, -g);
            assert_eq!(ij, -ji, "fluid {fi}, {fj}");
            assert_ne!(ij, g, "the correction acts");
        }
        // a fluid–wall pair uses the fluid particle's L
        assert_eq!(pair_gradient(&corr, 0, 1, true, false, g), corr[0] * g);
        assert_eq!(pair_gradient(&[], 0, 1, true, true, g), g);
    }
}
