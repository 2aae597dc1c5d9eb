//! R-ALE-SPH conservation properties on random particle clouds (lecture, "R-ALE-SPH variants"):
//! the pair fluxes exchange mass and momentum antisymmetrically for every Riemann solver, every
//! transport velocity and every reconstruction, and with the centred (dissipation-free) flux on
//! Lagrangian particles the semi-discrete energy is conserved; the acoustic dissipation of the
//! linearised solver only removes energy.
//!
//! Tolerances are round-off bounds: a few hundred ulp (f64 ε ≈ 2.2e-16) of the sum of the
//! magnitudes of the terms that cancel.

use proptest::prelude::*;
use sph_core::{Matrix, Vector};
use sph_kernels::{ScaledKernel, WendlandC2};
use sph_schemes::{
    AnyRiemann, CentredRiemann, EquationOfState, FluidScheme, Hllc, LaminarViscosity, LinearEos,
    LinearisedRiemann, LowDissipationRiemann, NoViscosity, PairData, PairRates, ParticleData,
    RaleSph, Reconstruction, RiemannSolver, Transport, Viscosity,
};

type V2 = Vector<f64, 2>;
const EPS: f64 = f64::EPSILON;
const H: f64 = 0.013;

/// A cloud of particles within one kernel support of each other.
#[derive(Clone, Debug)]
struct Cloud {
    pos: Vec<V2>,
    data: Vec<ParticleData<f64, 2>>,
}

fn cloud(eos: LinearEos<f64>) -> impl Strategy<Value = Cloud> {
    let one = (
        (0.0..0.03f64, 0.0..0.03f64),
        (-2.0..2.0f64, -2.0..2.0f64),
        (-2.0..2.0f64, -2.0..2.0f64),
        990.0..1010.0f64,
        0.08..0.12f64,
        (-0.5..0.5f64, -0.5..0.5f64, -0.5..0.5f64, -0.5..0.5f64),
        -20.0..20.0f64,
    );
    prop::collection::vec(one, 6..14).prop_map(move |ps| {
        let mut pos = Vec::new();
        let mut data = Vec::new();
        for ((x, y), (u, v), (du, dv), rho, mass, (a, b, c, d), gr) in ps {
            pos.push(V2::new(x, y));
            let vel = V2::new(u, v);
            let mut p = ParticleData::new(vel, rho, eos.pressure(rho), mass, eos.sound_speed(rho));
            p.v0 = vel + V2::new(du, dv) * 0.1;
            p.grad_vel = Matrix::<f64, 2>::new(a, b, c, d) * 100.0;
            p.grad_rho = V2::new(gr, -gr) * 100.0;
            data.push(p);
        }
        Cloud { pos, data }
    })
}

/// Sum over all ordered pairs within the support of the rates of `s`, per particle.
fn rates<S: FluidScheme<f64, 2>>(s: &S, c: &Cloud) -> Vec<PairRates<f64, 2>> {
    let k = ScaledKernel::<WendlandC2, f64, 2>::new(H);
    let n = c.pos.len();
    let mut out = vec![PairRates::default(); n];
    for i in 0..n {
        for j in 0..n {
            let x = c.pos[i] - c.pos[j];
            let r = x.norm();
            if i == j || r >= k.radius() || r < 1e-9 {
                continue;
            }
            let pair = PairData::new(x, r * r, k.f(r), x.y);
            let rij = s.fluid_pair(&c.data[i], &c.data[j], &pair);
            out[i].drho += rij.drho;
            out[i].acc += rij.acc;
            out[i].dmass += rij.dmass;
        }
    }
    out
}

/// (Σ ṁ, Σ (m a + v ṁ), scale of the terms).
fn totals(c: &Cloud, r: &[PairRates<f64, 2>]) -> (f64, V2, f64, f64) {
    let (mut dm, mut dp, mut sm, mut sp) = (0.0, V2::zeros(), 0.0, 0.0);
    for (a, ra) in c.data.iter().zip(r) {
        dm += ra.dmass;
        sm += ra.dmass.abs();
        let d = ra.acc * a.mass + a.vel * ra.dmass;
        dp += d;
        sp += d.norm();
    }
    (dm, dp, sm, sp)
}

fn check_conservation<R: RiemannSolver<f64>, V: Viscosity<f64, 2>>(
    riemann: R,
    visc: V,
    transport: Transport,
    rec: Reconstruction,
    c: &Cloud,
) -> Result<(), TestCaseError> {
    let eos = LinearEos::new(1000.0, 20.0, 0.0);
    let s =
        RaleSph::<f64, 2, _, _, _>::new(eos, riemann, visc, H, transport).with_reconstruction(rec);
    let mut c = c.clone();
    for p in &mut c.data {
        match transport {
            Transport::Lagrangian => p.v0 = p.vel,
            Transport::Eulerian => p.v0 = V2::zeros(),
            Transport::Shifted => {}
        }
    }
    let r = rates(&s, &c);
    let (dm, dp, sm, sp) = totals(&c, &r);
    prop_assert!(
        dm.abs() <= 512.0 * EPS * sm + 1e-300,
        "Σ ṁ = {dm} (scale {sm})"
    );
    prop_assert!(
        dp.norm() <= 512.0 * EPS * sp + 1e-300,
        "Σ (mv)˙ = {dp:?} (scale {sp})"
    );
    Ok(())
}

/// dE/dt = Σ m_i v_i·a_i + Σ ṁ_i (v_i²/2 + e_i) + Σ m_i (p_i/ρ_i²) ρ̇_i, with the specific
/// internal energy e(ρ) of the equation of state (de/dρ = p/ρ²; only its derivative enters
/// when ṁ = 0). Returns (dE/dt, scale).
fn energy_rate(c: &Cloud, r: &[PairRates<f64, 2>]) -> (f64, f64) {
    let (mut e, mut s) = (0.0, 0.0);
    for (a, ra) in c.data.iter().zip(r) {
        let kin = a.mass * a.vel.dot(&ra.acc);
        let int = a.mass * a.p / (a.rho * a.rho) * ra.drho;
        e += kin + int;
        s += kin.abs() + int.abs();
    }
    (e, s)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn mass_and_momentum_are_conserved(c in cloud(LinearEos::new(1000.0, 20.0, 0.0))) {
        for t in [Transport::Lagrangian, Transport::Eulerian, Transport::Shifted] {
            for rec in [Reconstruction::FirstOrder, Reconstruction::Minmod, Reconstruction::VanLeer] {
                check_conservation(LinearisedRiemann, NoViscosity, t, rec, &c)?;
                check_conservation(Hllc, NoViscosity, t, rec, &c)?;
                check_conservation(LowDissipationRiemann::default(), NoViscosity, t, rec, &c)?;
                check_conservation(AnyRiemann::Hllc, LaminarViscosity::new(1e-3, 0.01), t, rec, &c)?;
            }
        }
    }

    /// Centred flux, Lagrangian particles: no mass moves and the energy rate vanishes (the
    /// scheme is then q = 1 WCSPH, whose pair terms conserve energy exactly).
    #[test]
    fn centred_lagrangian_conserves_energy(c in cloud(LinearEos::new(1000.0, 20.0, 0.0))) {
        let eos = LinearEos::new(1000.0, 20.0, 0.0);
        let s = RaleSph::<f64, 2, _, _, _>::new(eos, CentredRiemann, NoViscosity, H, Transport::Lagrangian);
        let mut c = c;
        for p in &mut c.data {
            p.v0 = p.vel;
        }
        let r = rates(&s, &c);
        for ra in &r {
            prop_assert!(ra.dmass.abs() <= 1e-12 * ra.drho.abs().max(1.0));
        }
        let (e, scale) = energy_rate(&c, &r);
        prop_assert!(e.abs() <= 512.0 * EPS * scale, "dE/dt = {e} (scale {scale})");
    }

    /// The acoustic dissipation ½ρ̄c̄(u_L − u_R) of the linearised and low-dissipation solvers
    /// removes energy: with equal pressures (no mass flux) dE/dt = −Σ_pairs ω_iω_j |∇W| ρ̄ c̄
    /// (u_L − u_R)² (times a positive factor) ≤ 0.
    #[test]
    fn riemann_dissipation_removes_energy(c in cloud(LinearEos::new(1000.0, 20.0, 0.0))) {
        let eos = LinearEos::new(1000.0, 20.0, 0.0);
        let mut c = c;
        for p in &mut c.data {
            p.rho = 1000.0;
            p.p = eos.pressure(p.rho);
            p.c = eos.sound_speed(p.rho);
            p.v0 = p.vel;
        }
        let check = |s: &dyn Fn(&Cloud) -> Vec<PairRates<f64, 2>>| {
            let r = s(&c);
            energy_rate(&c, &r)
        };
        let lin = RaleSph::<f64, 2, _, _, _>::new(eos, LinearisedRiemann, NoViscosity, H, Transport::Lagrangian);
        let low = RaleSph::<f64, 2, _, _, _>::new(eos, LowDissipationRiemann::default(), NoViscosity, H, Transport::Lagrangian);
        for (e, scale) in [check(&|c| rates(&lin, c)), check(&|c| rates(&low, c))] {
            prop_assert!(e <= 512.0 * EPS * scale, "dE/dt = {e} > 0 (scale {scale})");
        }
    }
}

/// Walls: a fluid particle moving with a wall exchanges no mass with it and feels its own
/// pressure only (the mirrored state has no jump); approaching the wall raises the star pressure.
#[test]
fn wall_pair_mirrors_the_fluid() {
    let eos = LinearEos::new(1000.0, 20.0, 0.0);
    for riemann in [AnyRiemann::Linearised, AnyRiemann::Hllc] {
        let s =
            RaleSph::<f64, 2, _, _, _>::new(eos, riemann, NoViscosity, H, Transport::Lagrangian);
        let rho = 1002.0;
        let fluid = ParticleData::new(V2::new(0.3, 0.0), rho, eos.pressure(rho), 0.1, 20.0);
        let wall = ParticleData::new(V2::new(0.3, 0.0), 1000.0, 0.0, 0.1, 20.0);
        // wall particle below the fluid particle
        let x = V2::new(0.0, 0.01);
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(H);
        let pair = PairData::new(x, 1e-4, k.f(0.01), 0.01);
        let r = s.wall_pair(&fluid, &wall, &pair);
        assert!(r.dmass.abs() < 1e-15, "mass through the wall: {}", r.dmass);
        // −2 ω_iω_j p_i ∇_iW / m_i: pushes the fluid up, away from the wall
        let w = (0.1 / rho) * (0.1 / 1000.0);
        let expect = pair.grad_w() * (-2.0 * w * fluid.p / fluid.mass);
        assert!(
            (r.acc - expect).norm() <= 1e-12 * expect.norm(),
            "{:?} vs {expect:?}",
            r.acc
        );
        assert!(r.acc.y > 0.0);
        let falling = ParticleData {
            vel: V2::new(0.3, -0.5),
            v0: V2::new(0.3, -0.5),
            ..fluid
        };
        let rf = s.wall_pair(&falling, &wall, &pair);
        assert!(rf.acc.y > r.acc.y, "approach raises p*");
        assert!(rf.drho > 0.0, "approach compresses");
    }
}

/// Name, transport and the gradients the solver must provide.
#[test]
fn scheme_name_and_transport() {
    let eos = LinearEos::new(1000.0, 20.0, 0.0);
    let s = RaleSph::<f64, 2, _, _, _>::new(eos, Hllc, NoViscosity, H, Transport::Eulerian);
    assert_eq!(s.name(), "rale-sph");
    assert_eq!(s.transport(), Transport::Eulerian);
    assert!(!s.gradients().density);
    let s = s.with_reconstruction(Reconstruction::VanLeer);
    assert!(s.gradients().density && s.gradients().velocity);
}
