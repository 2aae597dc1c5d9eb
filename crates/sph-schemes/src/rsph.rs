//! R-SPH: the classical SPH equations with Riemann interface states in place of the pair
//! pressure and artificial viscosity (lecture, "R-SPH variant"; Vila 1999; Zhang, Hu & Adams
//! 2017).

use crate::reconstruct::Reconstruction;
use crate::riemann::{InterfaceState, RiemannSolver, RiemannState};
use crate::wcsph::{FluidScheme, PairData, PairRates, ParticleData};
use crate::{EquationOfState, NoViscosity, Transport, Viscosity};
use sph_core::{Real, Vector};

/// The pair axis n_ij = −x_ij/|x_ij|, pointing from i to j (zero for coincident particles,
/// where ∇W = 0 anyway).
#[inline(always)]
pub fn pair_axis<T: Real, const D: usize>(pair: &PairData<T, D>) -> Vector<T, D> {
    if pair.r2 > T::zero() {
        pair.x_ij * (-T::one() / pair.r2.sqrt())
    } else {
        Vector::zeros()
    }
}

/// First-order left/right states on the axis `n` (from i to j): the particle values with
/// u_L = v_i·n, u_R = v_j·n.
#[inline(always)]
pub fn first_order_states<T: Real, const D: usize>(
    i: &ParticleData<T, D>,
    j: &ParticleData<T, D>,
    n: &Vector<T, D>,
) -> (RiemannState<T>, RiemannState<T>) {
    let side = |a: &ParticleData<T, D>| RiemannState {
        rho: a.rho,
        u: a.vel.dot(n),
        p: a.p,
        c: a.c,
    };
    (side(i), side(j))
}

/// The normal velocity u_R of the mirrored wall state on the pair axis `n` (from fluid particle
/// i to wall particle j), so that the interface moves with the wall.
///
/// With a geometric wall normal n_w (the wall particle's [`ParticleData::normal`]) the fluid
/// velocity is reflected at the wall plane moving with the wall's own velocity v_w (its `v0`):
/// v_R = v_i − 2 ((v_i − v_w)·n_w) n_w and u_R = v_R·n, the ghost state of Zhang, Hu & Adams
/// (2017, sec. 3.3). Only the normal approach then makes a jump u_L − u_R; fluid sliding along
/// the wall sees none, so the wall exerts no Riemann drag on it (friction, where wanted, comes
/// from the viscous term).
///
/// A wall without geometry (zero normal) is reflected along the pair axis:
/// u_R = 2 v_j·n − v_i·n. For fluid sliding along such a wall the oblique pairs see a jump of
/// 2 (v_i·n) and so an acoustic drag of order ρ c |v|, which slows a dam-break front.
#[inline(always)]
pub fn mirrored_normal_velocity<T: Real, const D: usize>(
    i: &ParticleData<T, D>,
    j: &ParticleData<T, D>,
    n: &Vector<T, D>,
) -> T {
    let l2 = j.normal.norm_squared();
    if l2 > T::zero() {
        let n_w = j.normal * (T::one() / l2.sqrt());
        let v_r = i.vel - n_w * (T::lit(2.0) * (i.vel - j.v0).dot(&n_w));
        v_r.dot(n)
    } else {
        T::lit(2.0) * j.vel.dot(n) - i.vel.dot(n)
    }
}

/// The interface velocity v* = u* n + (v̄ − (v̄·n) n): the Riemann normal component along the
/// axis `n` and the tangential part of the mean velocity v̄ = (v_i + v_j)/2 (Zhang, Hu & Adams
/// 2017, eq. (9), with ū = v̄·n).
#[inline(always)]
pub fn interface_velocity<T: Real, const D: usize>(
    v_i: &Vector<T, D>,
    v_j: &Vector<T, D>,
    n: &Vector<T, D>,
    u_star: T,
) -> Vector<T, D> {
    let v_bar = (v_i + v_j) * T::lit(0.5);
    v_bar + n * (u_star - v_bar.dot(n))
}

/// The R-SPH scheme (name `rsph`) with Riemann solver `R` and optional physical viscosity `V`
/// (default [`NoViscosity`]; e.g. [`LaminarViscosity`](crate::LaminarViscosity) for
/// Taylor–Green). For the pair (i, j), with the interface state (u*, p*) of `R` on the axis
/// n_ij = −x_ij/|x_ij| (L = i, R = j, see [`crate::riemann`]) and v* from
/// [`interface_velocity`] (lecture, "R-SPH variant"):
///
/// - continuity Dρ_i/Dt = 2 ρ_i Σ_j (v_i − v*)·∇_iW_ij m_j/ρ_j;
/// - momentum Dv_i/Dt = −2 Σ_j p*/(ρ_iρ_j) ∇_iW_ij m_j + viscous terms (+ body force, added by
///   the solver).
///
/// ∇_iW_ij is the pair's [`PairData::grad`], the kernel-corrected gradient when the solver
/// applies a kernel correction (the Riemann problem itself stays on the pair axis n_ij); the
/// viscous term keeps the plain F.
///
/// There is no artificial viscosity: the Riemann solver's dissipation replaces it. For equal
/// pressures the linearised solver gives v* = v̄ and the continuity term becomes
/// ρ_i v_ij·∇_iW_ij m_j/ρ_j, which is the WCSPH term m_j v_ij·∇_iW_ij when ρ_i = ρ_j.
///
/// Walls (dynamic boundary particles, whose density and pressure evolve by continuity): for
/// fluid i and wall j [`wall_pair`](FluidScheme::wall_pair) uses the same formulas with the wall
/// particle's density, pressure, sound speed and (prescribed) velocity as the right state; the
/// wall density rate is the WCSPH one, Σ_j m_j v_ij·∇_iW_ij.
///
/// Time step: `mu` of the returned rates is |μ_ij| = h |v_ij·x_ij|/(|x_ij|² + 0.01 h²) (the
/// quantity of the acoustic–viscous CFL bound h/(c + max|μ_ij|), as for artificial viscosity),
/// or the viscosity's own value if larger.
///
/// The solver calls [`fluid_pair`](FluidScheme::fluid_pair), which is first order;
/// [`rates_from_states`](Self::rates_from_states) takes reconstructed states (e.g. from
/// [`muscl_scalar`](crate::muscl_scalar)) for a second-order solver that has gradients.
///
/// ```
/// use sph_core::Vector;
/// use sph_schemes::{FluidScheme, LinearEos, LowDissipationRiemann, NoViscosity, PairData};
/// use sph_schemes::{ParticleData, RiemannSph};
///
/// let eos = LinearEos::new(1000.0_f64, 20.0, 0.0);
/// let rsph = RiemannSph::<f64, 2, _, _, _>::new(eos, LowDissipationRiemann::default(), NoViscosity, 0.01);
/// assert_eq!(rsph.name(), "rsph");
/// // i sits at +x of j and moves towards it
/// let i = ParticleData::new(Vector::<f64, 2>::new(-1.0, 0.0), 1000.0, 0.0, 0.1, 20.0);
/// let j = ParticleData { vel: Vector::<f64, 2>::zeros(), ..i };
/// let pair = PairData::new(Vector::<f64, 2>::new(0.01, 0.0), 1e-4, 1.0e5, 0.0);
/// let r = rsph.fluid_pair(&i, &j, &pair);
/// // compression: p* > 0 pushes i back (+x) and raises its density
/// assert!(r.acc.x > 0.0 && r.drho > 0.0);
/// // separating particles see no Riemann dissipation with the low-dissipation limiter
/// let away = ParticleData { vel: -i.vel, ..i };
/// assert_eq!(rsph.interface(&away, &j, &pair).p, 0.0);
/// ```
#[derive(Clone, Copy, Debug)]
pub struct RiemannSph<T: Real, const D: usize, E, R, V = NoViscosity> {
    eos: E,
    riemann: R,
    visc: V,
    h: T,
    reconstruction: Reconstruction,
    /// ρ0 |g| of the hydrostatic balance (0 without gravity).
    hydrostatic: T,
    /// The transport-velocity formulation ([`crate::tvf`]).
    transport_velocity: bool,
}

impl<T, const D: usize, E, R, V> RiemannSph<T, D, E, R, V>
where
    T: Real,
    E: EquationOfState<T>,
    R: RiemannSolver<T>,
    V: Viscosity<T, D>,
{
    /// Assemble the scheme at smoothing length `h`.
    pub fn new(eos: E, riemann: R, visc: V, h: T) -> Self {
        Self {
            eos,
            riemann,
            visc,
            h,
            reconstruction: Reconstruction::FirstOrder,
            hydrostatic: T::zero(),
            transport_velocity: false,
        }
    }

    /// The same scheme in the transport-velocity formulation of Adami, Hu & Adams (2013), as
    /// [`Wcsph::with_transport_velocity`](crate::Wcsph::with_transport_velocity): particles
    /// drift with v0 and the pair terms add [`crate::tvf::transport_stress`] (the Riemann
    /// interface states stay those of the fluid velocities).
    pub fn with_transport_velocity(mut self, on: bool) -> Self {
        self.transport_velocity = on;
        self
    }

    /// The same scheme, well balanced for gravity of magnitude `g` (ρ0 g = `rho0_g`): the
    /// Riemann problem sees the pressure jump less its hydrostatic part ρ0 g z_ij, and p* gets
    /// the hydrostatic mean back, p* = p*(p_i, p_j − ρ0 g z_ij) + ½ρ0 g z_ij. At rest in a
    /// column the jump, and with it the interface velocity's pressure term u* − ū (a density
    /// diffusion) and the acoustic dissipation, vanish, as for Fourtakas' δ-SPH term; the
    /// pressure force keeps the mean (p_i + p_j)/2 that balances gravity. Walls get the
    /// hydrostatic correction of Zhang, Hu & Adams (2017), p_w = p_i + ρ0 g z_iw.
    pub fn with_hydrostatic(mut self, rho0_g: T) -> Self {
        self.hydrostatic = rho0_g;
        self
    }

    /// The same scheme with MUSCL-reconstructed left/right states (density, and pressure and
    /// sound speed from it through the equation of state; normal velocity) for fluid–fluid
    /// pairs, from the solver's renormalised gradients ([`FluidScheme::gradients`]).
    pub fn with_reconstruction(mut self, reconstruction: Reconstruction) -> Self {
        self.reconstruction = reconstruction;
        self
    }

    /// The reconstruction of the left/right states.
    pub fn reconstruction(&self) -> Reconstruction {
        self.reconstruction
    }

    /// Left/right states of a fluid–fluid pair on the axis `n`.
    #[inline(always)]
    fn pair_states(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
        n: &Vector<T, D>,
    ) -> (RiemannState<T>, RiemannState<T>) {
        let rec = self.reconstruction;
        if rec == Reconstruction::FirstOrder {
            return first_order_states(i, j, n);
        }
        let (rho_l, rho_r) = rec.scalar(i.rho, j.rho, &i.grad_rho, &j.grad_rho, &pair.x_ij);
        let (u_l, u_r) =
            rec.normal_velocity(&i.vel, &j.vel, &i.grad_vel, &j.grad_vel, &pair.x_ij, n);
        let side = |rho: T, u: T| RiemannState {
            rho,
            u,
            p: self.eos.pressure(rho),
            c: self.eos.sound_speed(rho),
        };
        (side(rho_l, u_l), side(rho_r, u_r))
    }

    /// The Riemann solver.
    pub fn riemann(&self) -> &R {
        &self.riemann
    }

    /// The viscosity model.
    pub fn viscosity(&self) -> &V {
        &self.visc
    }

    /// The interface state (u*, p*) of the pair from first-order states.
    #[inline(always)]
    pub fn interface(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> InterfaceState<T> {
        let n = pair_axis(pair);
        let (l, r) = first_order_states(i, j, &n);
        self.riemann.solve(&l, &r)
    }

    /// Pair rates of j on i with the given (e.g. MUSCL-reconstructed) left/right states on the
    /// axis [`pair_axis`]`(pair)`. The particle values ρ_i, ρ_j, m_j, v_i, v_j enter the
    /// formulas (see the type's docs); only (u*, p*) come from `left` and `right`.
    #[inline(always)]
    pub fn rates_from_states(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
        left: &RiemannState<T>,
        right: &RiemannState<T>,
    ) -> PairRates<T, D> {
        let n = pair_axis(pair);
        let star = self.riemann.solve(left, right);
        self.rates(i, j, pair, &n, star)
    }

    #[inline(always)]
    fn rates(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
        n: &Vector<T, D>,
        star: InterfaceState<T>,
    ) -> PairRates<T, D> {
        let two = T::lit(2.0);
        let v_star = interface_velocity(&i.vel, &j.vel, n, star.u);
        let grad = pair.grad_w();
        let vol_j = j.mass / j.rho;
        // 2 ρ_i (v_i − v*)·∇_iW m_j/ρ_j
        let drho = two * i.rho * vol_j * (i.vel - v_star).dot(&grad);
        // −2 p*/(ρ_iρ_j) ∇_iW m_j
        let mut acc = grad * (-two * star.p * j.mass / (i.rho * j.rho));
        let (visc, mu_v) = self.visc.accel(i, j, pair, self.h);
        acc += visc;
        let h = self.h;
        let vx = (i.vel - j.vel).dot(&pair.x_ij);
        let mu = (h * vx / (pair.r2 + T::lit(0.01) * h * h)).abs().max(mu_v);
        PairRates {
            drho,
            acc,
            mu,
            dmass: T::zero(),
        }
    }
}

impl<T, const D: usize, E, R, V> FluidScheme<T, D> for RiemannSph<T, D, E, R, V>
where
    T: Real,
    E: EquationOfState<T>,
    R: RiemannSolver<T>,
    V: Viscosity<T, D>,
{
    type Eos = E;

    fn name(&self) -> &'static str {
        "rsph"
    }
    fn transport(&self) -> Transport {
        if self.transport_velocity {
            Transport::Shifted
        } else {
            Transport::Lagrangian
        }
    }
    fn eos(&self) -> &E {
        &self.eos
    }
    fn h(&self) -> T {
        self.h
    }

    #[inline(always)]
    fn fluid_pair(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> PairRates<T, D> {
        let n = pair_axis(pair);
        let (l, mut r) = self.pair_states(i, j, pair, &n);
        let dp_h = self.hydrostatic * pair.z_ij;
        r.p -= dp_h;
        let mut star = self.riemann.solve(&l, &r);
        star.p += T::lit(0.5) * dp_h;
        let mut rates = self.rates(i, j, pair, &n, star);
        if self.transport_velocity {
            rates.acc += crate::tvf::transport_stress(i, j, pair) * j.mass;
        }
        rates
    }

    fn gradients(&self) -> crate::Gradients {
        let on = self.reconstruction != Reconstruction::FirstOrder;
        crate::Gradients {
            density: on,
            velocity: on,
        }
    }

    /// Fluid i against wall particle j: the wall's right state mirrors the fluid (Zhang, Hu &
    /// Adams 2017, sec. 3.3): ρ_R = ρ_i, c_R = c_i, p_R = p_i + ρ0 g z_ij (hydrostatic, see
    /// [`with_hydrostatic`](Self::with_hydrostatic)) and u_R the fluid velocity mirrored at the
    /// wall ([`mirrored_normal_velocity`]), so that u* is the wall's normal velocity and p*
    /// rises above the mean only when the fluid approaches the wall. A DBC wall's own (clamped)
    /// pressure would instead pull the fluid into the wall. The mirrored states act as ghost
    /// particles, so the wall particles must fill the kernel support (three layers for
    /// h = 1.4 dp with a Wendland kernel).
    #[inline(always)]
    fn wall_pair(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> PairRates<T, D> {
        let n = pair_axis(pair);
        let (l, _) = first_order_states(i, j, &n);
        let r = RiemannState {
            u: mirrored_normal_velocity(i, j, &n),
            ..l
        };
        let mut star = self.riemann.solve(&l, &r);
        star.p += T::lit(0.5) * self.hydrostatic * pair.z_ij;
        let mirrored = ParticleData {
            rho: i.rho,
            p: i.p,
            c: i.c,
            ..*j
        };
        let mut rates = self.rates(i, &mirrored, pair, &n, star);
        if self.transport_velocity {
            rates.acc += crate::tvf::transport_stress_wall(i, j, pair);
        }
        rates
    }

    #[inline(always)]
    fn wall_density_rate(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> T {
        j.mass * (i.vel - j.vel).dot(&pair.grad)
    }

    fn dt_limit(&self) -> T {
        self.visc.dt_limit(self.h)
    }
}
