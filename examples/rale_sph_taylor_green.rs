//! The Taylor–Green vortex with R-ALE-SPH (Vila 1999), assembled from the crates: a periodic
//! unit box at Re = 100, the HLLC flux on faces moving with the transport velocity, and the
//! generic `Solver`. The argument picks the transport velocity v0: `shifted` (v0 = v + δv, the
//! default), `eulerian` (v0 = 0: the particles stay on their lattice) or `lagrangian` (v0 = v).
//! It prints the maximum speed against the exact decay U e^{−8π²t/Re}.
//!
//! `cargo run --release --example rale_sph_taylor_green -- eulerian`

use sph::core::{ParticleKind, Particles, Vector};
use sph::kernels::WendlandC2;
use sph::neighbors::Periodicity;
use sph::schemes::{EquationOfState, Hllc, LaminarViscosity, LinearEos, RaleSph, Transport};
use sph::solver::{Integrator, Solver, SolverParams};
use std::f64::consts::PI;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let transport = match std::env::args().nth(1).as_deref() {
        None => Transport::Shifted,
        // the scene word, as `physics.transport` reads it; an unknown one lists the valid words
        Some(name) => sph::solver::from_word::<Transport>("transport", name)?,
    };
    let (nx, u0, re) = (50usize, 1.0_f64, 100.0_f64);
    let dp = 1.0 / nx as f64;
    let (rho0, c0) = (1.0, 10.0 * u0);
    let eos = LinearEos::new(rho0, c0, 0.0);
    let k = 2.0 * PI;
    let mut p = Particles::<f64, 2>::new();
    for ix in 0..nx {
        for iy in 0..nx {
            let (x, y) = ((ix as f64 + 0.5) * dp, (iy as f64 + 0.5) * dp);
            let v = Vector::<f64, 2>::new(
                -u0 * (k * x).cos() * (k * y).sin(),
                u0 * (k * x).sin() * (k * y).cos(),
            );
            // the exact pressure field, turned into density by the equation of state
            let pr = -0.25 * rho0 * u0 * u0 * ((2.0 * k * x).cos() + (2.0 * k * y).cos());
            let rho = eos.density(pr);
            p.push(
                Vector::<f64, 2>::new(x, y),
                v,
                rho,
                rho0 * dp * dp,
                ParticleKind::Fluid,
            );
        }
    }
    let h = 1.3 * dp;
    let visc = LaminarViscosity::new(u0 / re, 0.01);
    let scheme = RaleSph::<f64, 2, _, _, _>::new(eos, Hllc, visc, h, transport);
    let params = SolverParams {
        integrator: Integrator::Symplectic,
        periodicity: Periodicity::new(
            [true, true],
            Vector::zeros(),
            Vector::<f64, 2>::new(1.0, 1.0),
        )?,
        resort_interval: 10,
        // the shifting coefficient A of δv = −A h U ∇C (used by `shifted` only)
        shifting: 10.0,
        ..SolverParams::default()
    };
    let mut solver = Solver::<f64, 2, WendlandC2, _>::new(p, params, scheme, sph::boundary::Dbc)?;
    let decay = -8.0 * PI * PI / re;
    let mut next = 0.0;
    while solver.time() < 1.0 {
        solver.step()?;
        if solver.time() >= next {
            let t = solver.time();
            let u_max = solver
                .particles()
                .vel
                .iter()
                .map(|v| v.norm())
                .fold(0.0, f64::max);
            let exact = u0 * (decay * t).exp();
            println!(
                "t = {t:.2}  max|u| = {u_max:.4}  exact {exact:.4}  error {:+.2} %",
                100.0 * (u_max / exact - 1.0)
            );
            next += 0.1;
        }
    }
    let mass: f64 = solver.particles().mass.iter().sum();
    println!(
        "{} steps; total mass {mass:.12} (initial {:.12})",
        solver.steps(),
        rho0
    );
    Ok(())
}
