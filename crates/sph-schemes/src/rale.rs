//! R-ALE-SPH (Vila 1999, Math. Models Methods Appl. Sci. 9:161; lecture, "R-ALE-SPH variants"):
//! an arbitrary-Lagrangian–Eulerian SPH in conservation form, with the flux between two
//! particles from a Riemann problem on a face that moves with the transport velocity v0.

use crate::reconstruct::Reconstruction;
use crate::riemann::{EulerState, RiemannSolver, RiemannState};
use crate::rsph::{mirrored_normal_velocity, pair_axis};
use crate::wcsph::{FluidScheme, PairData, PairRates, ParticleData};
use crate::{EquationOfState, NoViscosity, Viscosity};
use sph_core::{Real, Vector};

/// ∇̃_iW_ij·n, the component of the pair's kernel gradient ([`PairData::grad`]) along the pair
/// axis `n` = −x_ij/|x_ij|: r F for the uncorrected gradient −x_ij F.
#[inline(always)]
fn axial_gradient<T: Real, const D: usize>(pair: &PairData<T, D>, n: &Vector<T, D>) -> T {
    pair.grad.dot(n)
}

/// The transport velocity v0 with which particles (the discretisation points) move
/// (lecture, "R-ALE-SPH variants": dx_i/dt = v0_i). With the `serde` feature it (de)serialises as
/// the scene word (`lagrangian`, `eulerian`, `shifted`; scene key `physics.transport`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum Transport {
    /// v0 = v: the particles follow the fluid (every scheme but R-ALE-SPH moves this way).
    #[default]
    Lagrangian,
    /// v0 = 0: the particles stay where they are and the fluxes carry the fluid through them
    /// (a meshless finite-volume method; for flows without a free surface).
    Eulerian,
    /// v0 = v + δv, δv the Fickian shifting velocity −A h U ∇C computed by the solver (see
    /// `sph_solver::SolverParams::shifting`): particles keep a regular distribution and the ALE
    /// fluxes account for their motion relative to the fluid, so nothing is interpolated.
    Shifted,
}

impl Transport {
    /// Every transport velocity, in a fixed order.
    pub const ALL: [Transport; 3] = [Self::Lagrangian, Self::Eulerian, Self::Shifted];
}

/// The R-ALE-SPH scheme (name `rale-sph`) with Riemann solver `R` (its
/// [`ale_flux`](RiemannSolver::ale_flux) is the numerical flux G_E) and optional physical
/// viscosity `V`.
///
/// Unknowns per particle are the volume ω_i and the conserved ω_iΦ_i, Φ = (ρ, ρv): the mass
/// m_i = ω_iρ_i and the momentum m_i v_i. With the pair axis n_ij from i to j, ∇_iW_ij = n_ij r F,
/// the face velocity λ0 = v0(x̄_ij)·n_ij, v0(x̄_ij) = (v0_i + v0_j)/2, and
/// g_ij = G_E(Φ_L, Φ_R)·n_ij (L = i, R = j):
///
/// - dx_i/dt = v0_i;
/// - dω_i/dt = ω_i Σ_j ω_j (v0_j − v0_i)·∇_iW_ij;
/// - d(ω_iΦ_i)/dt = −ω_i Σ_j ω_j 2 G_E(Φ_i, Φ_j)·∇_iW_ij + ω_i ρ_i (0, g).
///
/// G_E is the flux F_E − v0 ⊗ Φ of the Euler equations evaluated at the Riemann solution on the
/// moving face. Because G_E(Φ_j, Φ_i)·n_ji = −G_E(Φ_i, Φ_j)·n_ij and ∇_jW_ji = −∇_iW_ij, each pair
/// exchanges mass and momentum antisymmetrically: Σ_i m_i and Σ_i m_i v_i change only by the
/// body force. The solver integrates ρ, v and m; their rates follow from the ones above:
/// Dρ_i/Dt = (ṁ_i − ρ_i ω̇_i)/ω_i and Dv_i/Dt = ((m_i v_i)˙ − v_i ṁ_i)/m_i, which are linear in
/// the pair contributions and so are returned per pair.
///
/// Special cases: with v0 = v and the centred flux ([`CentredRiemann`](crate::CentredRiemann))
/// the scheme is the q = 1 WCSPH scheme with continuity ρ_i Σ_j V_j v_ij·∇_iW_ij and conserves
/// energy; the Riemann dissipation of the other solvers adds a mass flux from high to low
/// pressure (a density diffusion) and the acoustic pressure jump (a viscosity).
///
/// Walls (dynamic boundary particles) are impermeable faces: no mass crosses them, and they
/// contribute the star pressure of the mirrored Riemann problem of R-SPH
/// ([`RiemannSph`](crate::RiemannSph)'s `wall_pair`: fluid velocity mirrored at the geometric
/// wall normal, see [`mirrored_normal_velocity`](crate::mirrored_normal_velocity), hydrostatic
/// wall pressure) as −2 ω_iω_j p* ∇_iW; the wall volume enters ω̇_i with the wall velocity. The
/// wall particles must fill the kernel support (the scene driver checks the tank's layers).
///
/// States are first order by default; [`with_reconstruction`](Self::with_reconstruction)
/// selects MUSCL reconstruction of ρ and the normal velocity with the solver's renormalised
/// gradients (fluid–fluid pairs).
#[derive(Clone, Copy, Debug)]
pub struct RaleSph<T: Real, const D: usize, E, R, V = NoViscosity> {
    eos: E,
    riemann: R,
    visc: V,
    h: T,
    transport: Transport,
    reconstruction: Reconstruction,
    hydrostatic: T,
}

impl<T, const D: usize, E, R, V> RaleSph<T, D, E, R, V>
where
    T: Real,
    E: EquationOfState<T>,
    R: RiemannSolver<T>,
    V: Viscosity<T, D>,
{
    /// Assemble the scheme at smoothing length `h` with first-order states.
    pub fn new(eos: E, riemann: R, visc: V, h: T, transport: Transport) -> Self {
        Self {
            eos,
            riemann,
            visc,
            h,
            transport,
            reconstruction: Reconstruction::FirstOrder,
            hydrostatic: T::zero(),
        }
    }

    /// The same scheme, well balanced for gravity (ρ0 g = `rho0_g`), as
    /// [`RiemannSph::with_hydrostatic`](crate::RiemannSph::with_hydrostatic): the Riemann problem
    /// sees p_j − ρ0 g z_ij, so a column at rest exchanges no mass, and the momentum flux gets
    /// ½ρ0 g z_ij n back.
    pub fn with_hydrostatic(mut self, rho0_g: T) -> Self {
        self.hydrostatic = rho0_g;
        self
    }

    /// The same scheme with MUSCL reconstruction of the left/right states.
    pub fn with_reconstruction(mut self, reconstruction: Reconstruction) -> Self {
        self.reconstruction = reconstruction;
        self
    }

    /// The Riemann solver.
    pub fn riemann(&self) -> &R {
        &self.riemann
    }

    /// The reconstruction of the left/right states.
    pub fn reconstruction(&self) -> Reconstruction {
        self.reconstruction
    }

    #[inline(always)]
    fn state(&self, a: &ParticleData<T, D>, rho: T, vel: Vector<T, D>) -> EulerState<T, D> {
        if rho == a.rho {
            EulerState {
                rho,
                vel,
                p: a.p,
                c: a.c,
            }
        } else {
            EulerState {
                rho,
                vel,
                p: self.eos.pressure(rho),
                c: self.eos.sound_speed(rho),
            }
        }
    }

    /// Left/right states of the pair: particle values, or MUSCL-reconstructed density and
    /// velocity (each component) at the pair midpoint.
    #[inline(always)]
    fn states(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> (EulerState<T, D>, EulerState<T, D>) {
        if self.reconstruction == Reconstruction::FirstOrder {
            return (self.state(i, i.rho, i.vel), self.state(j, j.rho, j.vel));
        }
        let rec = self.reconstruction;
        let (rho_l, rho_r) = rec.scalar(i.rho, j.rho, &i.grad_rho, &j.grad_rho, &pair.x_ij);
        // every velocity component, not only the normal one: with v0 ≠ v the flux carries the
        // tangential velocity of the upwind side, and a first-order tangential state is the
        // numerical viscosity u dp/2 of upwind advection
        let (mut vel_l, mut vel_r) = (i.vel, j.vel);
        for a in 0..D {
            let (gi, gj) = (i.grad_vel.row(a).transpose(), j.grad_vel.row(a).transpose());
            let (l, r) = rec.scalar(i.vel[a], j.vel[a], &gi, &gj, &pair.x_ij);
            vel_l[a] = l;
            vel_r[a] = r;
        }
        (self.state(i, rho_l, vel_l), self.state(j, rho_r, vel_r))
    }

    /// The normal flux g = G_E·n of the pair and the geometric factor r F (∇_iW = n r F).
    ///
    /// The geometric factor is the component ∇̃_iW_ij·n of the pair's kernel gradient
    /// [`PairData::grad`] along the pair axis, r F uncorrected (to round-off). The Riemann flux
    /// is one-dimensional, along n, so a kernel correction enters only through that component;
    /// its part normal to the axis has no flux to act on.
    #[inline(always)]
    fn flux(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> (crate::EulerVector<T, D>, Vector<T, D>, T) {
        let n = pair_axis(pair);
        let (l, mut r) = self.states(i, j, pair);
        let dp_h = self.hydrostatic * pair.z_ij;
        r.p -= dp_h;
        let lambda0 = (i.v0 + j.v0).dot(&n) * T::lit(0.5);
        let mut g = self.riemann.ale_flux(&l, &r, &n, lambda0);
        g.momentum += n * (T::lit(0.5) * dp_h);
        (g, n, axial_gradient(pair, &n))
    }

    /// Rates of particle `a` from the mass and momentum exchanges `dm`, `dp` and the volume
    /// rate `dw` of one pair.
    #[inline(always)]
    fn rates_of(a: &ParticleData<T, D>, dm: T, dp: Vector<T, D>, dw: T) -> (T, Vector<T, D>) {
        let omega = a.mass / a.rho;
        ((dm - a.rho * dw) / omega, (dp - a.vel * dm) / a.mass)
    }

    /// |μ_ij| of the acoustic–viscous time-step bound (as for R-SPH).
    #[inline(always)]
    fn mu(&self, i: &ParticleData<T, D>, j: &ParticleData<T, D>, pair: &PairData<T, D>) -> T {
        let h = self.h;
        let vx = (i.vel - j.vel).dot(&pair.x_ij);
        (h * vx / (pair.r2 + T::lit(0.01) * h * h)).abs()
    }
}

impl<T, const D: usize, E, R, V> FluidScheme<T, D> for RaleSph<T, D, E, R, V>
where
    T: Real,
    E: EquationOfState<T>,
    R: RiemannSolver<T>,
    V: Viscosity<T, D>,
{
    type Eos = E;
    const EVOLVES_MASS: bool = true;

    fn name(&self) -> &'static str {
        "rale-sph"
    }
    fn eos(&self) -> &E {
        &self.eos
    }
    fn h(&self) -> T {
        self.h
    }
    fn transport(&self) -> Transport {
        self.transport
    }
    fn gradients(&self) -> crate::Gradients {
        let on = self.reconstruction != Reconstruction::FirstOrder;
        crate::Gradients {
            density: on,
            velocity: on,
        }
    }

    #[inline(always)]
    fn fluid_pair(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> PairRates<T, D> {
        self.fluid_pair_both(i, j, pair).0
    }

    #[inline(always)]
    fn fluid_pair_both(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> (PairRates<T, D>, PairRates<T, D>) {
        let (g, n, rf) = self.flux(i, j, pair);
        let (w_i, w_j) = (i.mass / i.rho, j.mass / j.rho);
        let k = T::lit(2.0) * w_i * w_j * rf;
        // i loses −k g, j gains it (∇_jW_ji = −∇_iW_ij)
        let (dm, dp) = (-k * g.mass, g.momentum * (-k));
        // ω̇ is the same for both: ω_iω_j rF n·(v0_j − v0_i)
        let dw = w_i * w_j * rf * n.dot(&(j.v0 - i.v0));
        let (drho_i, acc_i) = Self::rates_of(i, dm, dp, dw);
        let (drho_j, acc_j) = Self::rates_of(j, -dm, -dp, dw);
        let (visc, mu_v) = self.visc.pair_term(i, j, pair, self.h);
        let mu = self.mu(i, j, pair).max(mu_v);
        (
            PairRates {
                drho: drho_i,
                acc: acc_i + visc * j.mass,
                mu,
                dmass: dm,
            },
            PairRates {
                drho: drho_j,
                acc: acc_j - visc * i.mass,
                mu,
                dmass: -dm,
            },
        )
    }

    #[inline(always)]
    fn wall_pair(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> PairRates<T, D> {
        let n = pair_axis(pair);
        let rf = axial_gradient(pair, &n);
        let left = RiemannState {
            rho: i.rho,
            u: i.vel.dot(&n),
            p: i.p,
            c: i.c,
        };
        let wall = ParticleData { vel: j.v0, ..*j };
        let right = RiemannState {
            u: mirrored_normal_velocity(i, &wall, &n),
            ..left
        };
        let p_star =
            self.riemann.solve(&left, &right).p + T::lit(0.5) * self.hydrostatic * pair.z_ij;
        let (w_i, w_j) = (i.mass / i.rho, j.mass / j.rho);
        let k = T::lit(2.0) * w_i * w_j * rf;
        // an impermeable wall: no mass crosses it, only the star pressure acts
        let (dm, dp) = (T::zero(), n * (-k * p_star));
        let dw = w_i * w_j * rf * n.dot(&(j.v0 - i.v0));
        let (drho, acc) = Self::rates_of(i, dm, dp, dw);
        let (visc, mu_v) = self.visc.accel(i, j, pair, self.h);
        PairRates {
            drho,
            acc: acc + visc,
            mu: self.mu(i, j, pair).max(mu_v),
            dmass: dm,
        }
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
