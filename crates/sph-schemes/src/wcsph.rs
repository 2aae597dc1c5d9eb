//! WCSPH and δ-SPH pair physics, and the scheme seam the solver calls.

use crate::{DensityDiffusion, EquationOfState, Gradients, Transport, Viscosity};
use sph_core::{Matrix, Real, Vector};

/// What the pair physics reads of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleData<T: Real, const D: usize> {
    /// Velocity.
    pub vel: Vector<T, D>,
    /// Density.
    pub rho: T,
    /// Pressure.
    pub p: T,
    /// Mass.
    pub mass: T,
    /// Local speed of sound.
    pub c: T,
    /// Renormalised density gradient ⟨∇ρ⟩^L_i, filled by the solver only for schemes with
    /// [`FluidScheme::NEEDS_DENSITY_GRADIENT`] (Antuono's δ-SPH); zero otherwise.
    pub grad_rho: Vector<T, D>,
    /// Renormalised velocity gradient (∇v)_ab = ∂v_a/∂x_b, filled only for schemes whose
    /// [`FluidScheme::gradients`] ask for it (MUSCL reconstruction); zero otherwise.
    pub grad_vel: Matrix<T, D>,
    /// Transport velocity v0 (the particle's own velocity for Lagrangian schemes, see
    /// [`FluidScheme::transport`]; a wall particle's prescribed velocity).
    pub v0: Vector<T, D>,
    /// Geometric wall normal of a wall particle: the vector to the nearest point of the wall
    /// surface, pointing into the fluid ([`sph_core::Particles::normal`]); zero for fluid
    /// particles and for walls without geometry.
    pub normal: Vector<T, D>,
}

impl<T: Real, const D: usize> ParticleData<T, D> {
    /// A particle moving with the fluid (v0 = v), without gradients.
    pub fn new(vel: Vector<T, D>, rho: T, p: T, mass: T, c: T) -> Self {
        Self {
            vel,
            rho,
            p,
            mass,
            c,
            grad_rho: Vector::zeros(),
            grad_vel: Matrix::zeros(),
            v0: vel,
            normal: Vector::zeros(),
        }
    }
}

/// Geometry of one pair (i, j), computed once by the solver's neighbour loop.
///
/// Two kernel derivatives are carried. [`grad`](Self::grad) is the (possibly corrected) kernel
/// gradient ∇̃_iW_ij of the first-derivative terms: the pressure gradient and the continuity /
/// velocity-divergence terms of every scheme use it. [`f`](Self::f) is the plain radial factor
/// F of ∇_iW_ij = −x_ij F, kept by the Laplacian-type terms (Morris and artificial viscosity)
/// and the δ-SPH density diffusion: those are second-derivative approximations built from
/// x_ij·∇W/|x_ij|² = F, whose consistency a gradient correction L_i does not restore (lecture,
/// "SPH - Boundary conditions - kernel corrections" corrects ∇W of the first derivatives).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairData<T: Real, const D: usize> {
    /// x_ij = x_i − x_j (minimum image).
    pub x_ij: Vector<T, D>,
    /// |x_ij|².
    pub r2: T,
    /// F(r) with ∇_iW_ij = −x_ij F (see `sph_kernels::Kernel::f`).
    pub f: T,
    /// Height of i above j along the direction opposite to gravity (for hydrostatic terms).
    pub z_ij: T,
    /// The kernel gradient ∇̃_iW_ij of the pressure-gradient and continuity terms: −x_ij F
    /// uncorrected ([`PairData::new`]); with a kernel correction (solver option
    /// `physics.kernel_correction`) the pair-averaged ½(L_i + L_j) ∇_iW_ij, which stays
    /// antisymmetric in i ↔ j ([`reversed`](Self::reversed) negates it).
    pub grad: Vector<T, D>,
}

impl<T: Real, const D: usize> PairData<T, D> {
    /// The uncorrected pair: `grad` = ∇_iW_ij = −x_ij F.
    #[inline(always)]
    pub fn new(x_ij: Vector<T, D>, r2: T, f: T, z_ij: T) -> Self {
        Self {
            x_ij,
            r2,
            f,
            z_ij,
            grad: x_ij * (-f),
        }
    }

    /// The same pair seen from j: x_ji = −x_ij, z_ji = −z_ij, ∇̃_jW_ji = −∇̃_iW_ij.
    #[inline(always)]
    pub fn reversed(&self) -> Self {
        Self {
            x_ij: -self.x_ij,
            z_ij: -self.z_ij,
            grad: -self.grad,
            ..*self
        }
    }

    /// ∇̃_iW_ij, the kernel gradient of the first-derivative terms ([`grad`](Self::grad)).
    #[inline(always)]
    pub fn grad_w(&self) -> Vector<T, D> {
        self.grad
    }
}

/// Contributions of one neighbour to particle i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairRates<T: Real, const D: usize> {
    /// To Dρ_i/Dt.
    pub drho: T,
    /// To Dv_i/Dt.
    pub acc: Vector<T, D>,
    /// |μ_ij| for the viscous time-step criterion.
    pub mu: T,
    /// To dm_i/dt (only schemes with [`FluidScheme::EVOLVES_MASS`]; zero otherwise).
    pub dmass: T,
}

impl<T: Real, const D: usize> Default for PairRates<T, D> {
    fn default() -> Self {
        Self {
            drho: T::zero(),
            acc: Vector::zeros(),
            mu: T::zero(),
            dmass: T::zero(),
        }
    }
}

/// The pressure term P_ij of the momentum equation (lecture, q-form of ⟨∇p/ρ⟩).
pub trait PressureGradient: Copy + Send + Sync + std::fmt::Debug + Default {
    /// The q of the form.
    fn q(&self) -> u32;
    /// P_ij.
    fn coefficient<T: Real>(&self, p_i: T, rho_i: T, p_j: T, rho_j: T) -> T;
}

/// q = 1: P_ij = (p_i + p_j)/(ρ_i ρ_j) ([`sph_operators::pair::q1_coefficient`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Q1;
/// q = 2: P_ij = p_i/ρ_i² + p_j/ρ_j² (the variational form of the lecture's WCSPH scheme;
/// [`sph_operators::pair::q2_coefficient`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Q2;

impl PressureGradient for Q1 {
    fn q(&self) -> u32 {
        1
    }
    #[inline(always)]
    fn coefficient<T: Real>(&self, p_i: T, rho_i: T, p_j: T, rho_j: T) -> T {
        sph_operators::pair::q1_coefficient(p_i, p_j, rho_i, rho_j)
    }
}

impl PressureGradient for Q2 {
    fn q(&self) -> u32 {
        2
    }
    #[inline(always)]
    fn coefficient<T: Real>(&self, p_i: T, rho_i: T, p_j: T, rho_j: T) -> T {
        sph_operators::pair::q2_coefficient(p_i, p_j, rho_i, rho_j)
    }
}

/// The q-form chosen at run time (scene key `physics.pressure_q`): the scene driver compiles
/// WCSPH once for both forms; the match is one predictable branch per pair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PressureForm {
    /// [`Q1`].
    Q1,
    /// [`Q2`] (the default).
    #[default]
    Q2,
}

impl PressureForm {
    /// The form of a given q (1 or 2).
    pub fn of_q(q: u32) -> Option<Self> {
        match q {
            1 => Some(Self::Q1),
            2 => Some(Self::Q2),
            _ => None,
        }
    }
}

impl PressureGradient for PressureForm {
    fn q(&self) -> u32 {
        match self {
            Self::Q1 => 1,
            Self::Q2 => 2,
        }
    }
    #[inline(always)]
    fn coefficient<T: Real>(&self, p_i: T, rho_i: T, p_j: T, rho_j: T) -> T {
        match self {
            Self::Q1 => Q1.coefficient(p_i, rho_i, p_j, rho_j),
            Self::Q2 => Q2.coefficient(p_i, rho_i, p_j, rho_j),
        }
    }
}

/// The seam between the solver's neighbour loop and a scheme's physics.
///
/// The solver calls [`fluid_pair`](Self::fluid_pair) for every fluid–fluid pair,
/// [`wall_pair`](Self::wall_pair) for fluid particle i and wall particle j, and
/// [`wall_density_rate`](Self::wall_density_rate) for wall particle i and fluid particle j (DBC
/// evolves wall densities by continuity). A Riemann-based scheme (R-SPH) implements the same
/// three functions with interface states p*, v* in place of P_ij and Π_ij.
pub trait FluidScheme<T: Real, const D: usize>: Send + Sync {
    /// The equation of state.
    type Eos: EquationOfState<T>;
    /// Whether the pair terms read [`ParticleData::grad_rho`]: the solver then computes the
    /// renormalised density gradient of every particle before the pair loop (one extra
    /// neighbour pass), and skips it otherwise.
    const NEEDS_DENSITY_GRADIENT: bool = false;
    /// Whether particle masses evolve (R-ALE-SPH, where m_i = ω_iρ_i exchanges mass with its
    /// neighbours): the solver then integrates [`PairRates::dmass`]. Compile-time, so other
    /// schemes carry no mass update.
    const EVOLVES_MASS: bool = false;
    /// The per-particle gradients the pair terms read ([`ParticleData::grad_rho`],
    /// [`ParticleData::grad_vel`]); the solver computes them in one neighbour pass before the
    /// pair loop, and only those asked for.
    fn gradients(&self) -> Gradients {
        Gradients {
            density: Self::NEEDS_DENSITY_GRADIENT,
            ..Gradients::default()
        }
    }
    /// How particles move ([`Transport`]): with the fluid for every scheme but R-ALE-SPH.
    fn transport(&self) -> Transport {
        Transport::Lagrangian
    }
    /// Scheme name (`wcsph`, `delta-sph`, …).
    fn name(&self) -> &'static str;
    /// The equation of state.
    fn eos(&self) -> &Self::Eos;
    /// Smoothing length h.
    fn h(&self) -> T;
    /// Contribution of fluid neighbour j to fluid particle i.
    fn fluid_pair(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> PairRates<T, D>;
    /// Both halves of a fluid–fluid pair at once: (contribution of j to i, of i to j). `pair`
    /// is seen from i (x_ij = x_i − x_j). The default evaluates [`fluid_pair`](Self::fluid_pair)
    /// twice; schemes with pairwise-symmetric terms override it to share the work, which lets the
    /// solver visit each pair once.
    #[inline(always)]
    fn fluid_pair_both(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> (PairRates<T, D>, PairRates<T, D>) {
        (
            self.fluid_pair(i, j, pair),
            self.fluid_pair(j, i, &pair.reversed()),
        )
    }
    /// Contribution of wall particle j to fluid particle i.
    fn wall_pair(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> PairRates<T, D>;
    /// Density rate of wall particle i due to fluid particle j.
    fn wall_density_rate(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> T;
    /// Time-step bound of the scheme's own terms (viscous), or infinity.
    fn dt_limit(&self) -> T;
}

/// Weakly compressible SPH with a choice of pressure form `P`, viscosity `V` and density
/// diffusion `Dd`. With [`NoDiffusion`](crate::NoDiffusion) this is the lecture's WCSPH scheme;
/// with a diffusion term it is δ-SPH.
#[derive(Clone, Copy, Debug)]
pub struct Wcsph<T: Real, const D: usize, E, P, V, Dd> {
    eos: E,
    visc: V,
    diffusion: Dd,
    h: T,
    /// 2 δ h c0, the diffusion prefactor.
    diff_coef: T,
    pressure: P,
    /// The transport-velocity formulation ([`crate::tvf`]): particles move with v0 and the
    /// momentum equation carries the stress A = ρ v (v0 − v).
    transport_velocity: bool,
}

impl<T, const D: usize, E, P, V, Dd> Wcsph<T, D, E, P, V, Dd>
where
    T: Real,
    E: EquationOfState<T>,
    P: PressureGradient,
    V: Viscosity<T, D>,
    Dd: DensityDiffusion<T>,
{
    /// Assemble the scheme at smoothing length `h`.
    pub fn new(eos: E, visc: V, diffusion: Dd, h: T) -> Self {
        let diff_coef = T::lit(2.0) * diffusion.delta() * h * eos.c0();
        Self {
            eos,
            visc,
            diffusion,
            h,
            diff_coef,
            pressure: P::default(),
            transport_velocity: false,
        }
    }

    /// The same scheme in the transport-velocity formulation of Adami, Hu & Adams (2013)
    /// ([`crate::tvf`]): [`FluidScheme::transport`] becomes [`Transport::Shifted`] (the solver
    /// drifts particles with v0 = v + ½Δt ã, ã its background-pressure acceleration) and the
    /// pair terms add the stress term [`crate::tvf::transport_stress`]. One predictable branch
    /// per pair when off.
    pub fn with_transport_velocity(mut self, on: bool) -> Self {
        self.transport_velocity = on;
        self
    }

    /// The same scheme with the pressure form `pressure` (for a run-time [`PressureForm`]).
    pub fn with_pressure_form(mut self, pressure: P) -> Self {
        self.pressure = pressure;
        self
    }

    /// The pressure form.
    pub fn pressure_form(&self) -> &P {
        &self.pressure
    }

    /// Continuity, pressure and viscous terms of neighbour j on particle i (the fluid–fluid
    /// term without density diffusion, and the fluid–wall term), without the TVF stress.
    #[inline(always)]
    fn pair_core(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> PairRates<T, D> {
        let v_ij = i.vel - j.vel;
        // Σ m_j v_ij·∇̃_iW (uncorrected −m_j F (v_ij·x_ij))
        let drho = j.mass * v_ij.dot(&pair.grad);
        // −m_j P_ij ∇̃_iW (uncorrected m_j P_ij F x_ij)
        let p_ij = self.pressure.coefficient(i.p, i.rho, j.p, j.rho);
        let mut acc = pair.grad * (-j.mass * p_ij);
        let (visc, mu) = self.visc.accel(i, j, pair, self.h);
        acc += visc;
        PairRates {
            drho,
            acc,
            mu,
            dmass: T::zero(),
        }
    }

    /// The viscosity model.
    pub fn viscosity(&self) -> &V {
        &self.visc
    }

    /// The diffusion model.
    pub fn diffusion(&self) -> &Dd {
        &self.diffusion
    }
}

impl<T, const D: usize, E, P, V, Dd> FluidScheme<T, D> for Wcsph<T, D, E, P, V, Dd>
where
    T: Real,
    E: EquationOfState<T>,
    P: PressureGradient,
    V: Viscosity<T, D>,
    Dd: DensityDiffusion<T>,
{
    type Eos = E;
    const NEEDS_DENSITY_GRADIENT: bool = Dd::NEEDS_GRADIENT;

    fn name(&self) -> &'static str {
        if self.diffusion.is_active() {
            "delta-sph"
        } else {
            "wcsph"
        }
    }
    fn gradients(&self) -> Gradients {
        Gradients {
            density: self.diffusion.needs_gradient(),
            ..Gradients::default()
        }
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
        let mut r = self.pair_core(i, j, pair);
        if self.transport_velocity {
            r.acc += crate::tvf::transport_stress(i, j, pair) * j.mass;
        }
        if Dd::ACTIVE {
            // δ h c0 · 2 ψ_ij F_ij V_j (x_ij·∇_jW/|x_ij|² = F exactly)
            let psi = self.diffusion.psi(i, j, pair);
            r.drho += self.diff_coef * psi * pair.f * j.mass / j.rho;
        }
        r
    }

    #[inline(always)]
    fn fluid_pair_both(
        &self,
        i: &ParticleData<T, D>,
        j: &ParticleData<T, D>,
        pair: &PairData<T, D>,
    ) -> (PairRates<T, D>, PairRates<T, D>) {
        let v_ij = i.vel - j.vel;
        // continuity: both particles see m v_ij·∇̃_iW_ij with the other's mass (v_ji = −v_ij,
        // ∇̃_jW_ji = −∇̃_iW_ij); uncorrected −m F (v_ij·x_ij)
        let c = v_ij.dot(&pair.grad);
        let (mut drho_i, mut drho_j) = (j.mass * c, i.mass * c);
        // momentum: a_i = m_j G, a_j = −m_i G with G = −P_ij ∇̃_iW_ij + viscous G_ij
        let p_ij = self.pressure.coefficient(i.p, i.rho, j.p, j.rho);
        let (visc, mu) = self.visc.pair_term(i, j, pair, self.h);
        let mut g = pair.grad * (-p_ij) + visc;
        if self.transport_velocity {
            g += crate::tvf::transport_stress(i, j, pair);
        }
        if Dd::ACTIVE {
            // ψ_ji = −ψ_ij: δ h c0 · 2 ψ F V for both
            let k = self.diff_coef * self.diffusion.psi(i, j, pair) * pair.f;
            drho_i += k * j.mass / j.rho;
            drho_j -= k * i.mass / i.rho;
        }
        (
            PairRates {
                drho: drho_i,
                acc: g * j.mass,
                mu,
                dmass: T::zero(),
            },
            PairRates {
                drho: drho_j,
                acc: g * (-i.mass),
                mu,
                dmass: T::zero(),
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
        let mut r = self.pair_core(i, j, pair);
        if self.transport_velocity {
            r.acc += crate::tvf::transport_stress_wall(i, j, pair);
        }
        r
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ArtificialViscosity, Fourtakas, LaminarViscosity, Molteni, NoDiffusion, Tait};

    fn data(v: [f64; 2], rho: f64, eos: &Tait<f64>) -> ParticleData<f64, 2> {
        ParticleData::new(
            Vector::<f64, 2>::new(v[0], v[1]),
            rho,
            eos.pressure(rho),
            0.4 + rho * 1e-4,
            eos.sound_speed(rho),
        )
    }

    /// Newton's third law per pair: m_i a_ij = −m_j a_ji for pressure, artificial and laminar
    /// viscosity, for both q-forms; density diffusion is antisymmetric in ψ with V_j weights.
    fn check_antisymmetry<P: PressureGradient, V: Viscosity<f64, 2>>(visc: V) {
        let eos = Tait::new(1000.0, 30.0, 7, 0.0);
        let s = Wcsph::<f64, 2, _, P, _, _>::new(eos, visc, NoDiffusion, 0.02);
        let a = data([0.3, -0.1], 1003.0, &eos);
        let b = data([-0.2, 0.4], 998.0, &eos);
        let x = Vector::<f64, 2>::new(0.011, -0.007);
        let pij = PairData::new(x, x.norm_squared(), 3.0e5, x.y);
        let pji = PairData::new(-x, x.norm_squared(), 3.0e5, -x.y);
        let rij = s.fluid_pair(&a, &b, &pij);
        let rji = s.fluid_pair(&b, &a, &pji);
        let net = rij.acc * a.mass + rji.acc * b.mass;
        assert!(
            net.norm() < 1e-12 * (rij.acc * a.mass).norm(),
            "net pair force {net:?}"
        );
    }

    #[test]
    fn both_halves_equal_two_one_sided_evaluations() {
        let eos = Tait::new(1000.0, 30.0, 7, 0.0);
        let s = Wcsph::<f64, 2, _, Q2, _, _>::new(
            eos,
            ArtificialViscosity::new(0.1, 0.2, 0.01),
            Fourtakas::new(0.1, 1000.0, 9.81, 30.0),
            0.02,
        );
        let a = data([0.3, -0.1], 1003.0, &eos);
        let b = data([-0.2, 0.4], 998.0, &eos);
        let x = Vector::<f64, 2>::new(0.011, -0.007);
        let pij = PairData::new(x, x.norm_squared(), 3.0e5, x.y);
        let pji = PairData::new(-x, x.norm_squared(), 3.0e5, -x.y);
        let (ri, rj) = s.fluid_pair_both(&a, &b, &pij);
        let (ei, ej) = (s.fluid_pair(&a, &b, &pij), s.fluid_pair(&b, &a, &pji));
        // same formulas, regrouped: equal to a few ulps of the terms
        for (x, y) in [(ri, ei), (rj, ej)] {
            assert!((x.drho - y.drho).abs() <= 1e-12 * y.drho.abs().max(1.0));
            assert!((x.acc - y.acc).norm() <= 1e-12 * y.acc.norm().max(1.0));
        }
    }

    #[test]
    fn pair_forces_are_antisymmetric() {
        check_antisymmetry::<Q1, _>(ArtificialViscosity::new(0.1, 0.2, 0.01));
        check_antisymmetry::<Q2, _>(ArtificialViscosity::new(0.1, 0.2, 0.01));
        check_antisymmetry::<Q2, _>(LaminarViscosity::new(1e-3, 0.01));
    }

    #[test]
    fn diffusion_conserves_mass_pairwise_and_names_the_scheme() {
        let eos = Tait::new(1000.0, 30.0, 7, 0.0);
        let visc = ArtificialViscosity::new(0.0, 0.0, 0.01);
        let m = Wcsph::<f64, 2, _, Q2, _, _>::new(eos, visc, Molteni::new(0.1), 0.02);
        let f = Wcsph::<f64, 2, _, Q2, _, _>::new(
            eos,
            visc,
            Fourtakas::new(0.1, 1000.0, 9.81, 30.0),
            0.02,
        );
        assert_eq!(FluidScheme::<f64, 2>::name(&m), "delta-sph");
        let a = ParticleData {
            vel: Vector::<f64, 2>::zeros(),
            ..data([0.0, 0.0], 1004.0, &eos)
        };
        let b = ParticleData {
            mass: a.mass,
            ..data([0.0, 0.0], 1000.0, &eos)
        };
        let x = Vector::<f64, 2>::new(0.0, 0.012);
        let pij = PairData::new(x, x.norm_squared(), 2.0e5, x.y);
        let pji = PairData::new(-x, x.norm_squared(), 2.0e5, -x.y);
        for (rij, rji) in [
            (
                m.fluid_pair(&a, &b, &pij).drho,
                m.fluid_pair(&b, &a, &pji).drho,
            ),
            (
                f.fluid_pair(&a, &b, &pij).drho,
                f.fluid_pair(&b, &a, &pji).drho,
            ),
        ] {
            // m_i dρ_i V_i + m_j dρ_j V_j: with equal masses the volume-weighted rates cancel
            let net = rij / a.rho + rji / b.rho;
            assert!(net.abs() < 1e-9 * rij.abs(), "net {net}");
            assert!(rij < 0.0, "the denser particle loses density");
        }
        let plain = Wcsph::<f64, 2, _, Q2, _, _>::new(eos, NoViscosity, NoDiffusion, 0.02);
        assert_eq!(FluidScheme::<f64, 2>::name(&plain), "wcsph");
        assert_eq!(plain.fluid_pair(&a, &b, &pij).drho, 0.0);
    }

    use crate::NoViscosity;
}
