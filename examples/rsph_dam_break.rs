//! An R-SPH dam break (Riemann solver in place of artificial viscosity) assembled directly from the crates, as a user embedding the library in
//! their own solver would: geometry from `sph-boundary`, physics from `sph-schemes`, the kernel
//! chosen as a type, and the generic `Solver` stepping it.
//!
//! `cargo run --release --example rsph_dam_break`

use sph::boundary::{lattice_box, tank_wall_normal, tank_walls, Dbc};
use sph::core::{ParticleKind, Particles, Vector};
use sph::kernels::WendlandC2;
use sph::schemes::{EquationOfState, LowDissipationRiemann, NoViscosity, RiemannSph, Tait};
use sph::solver::{Integrator, Solver, SolverParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (dp, rho0, g): (f64, f64, f64) = (0.04, 1000.0, 9.81);
    let (a, height): (f64, f64) = (1.0, 2.0);
    let c0 = 20.0 * (g * height).sqrt();
    let eos = Tait::new(rho0, c0, 7, 0.0);
    let mass = rho0 * dp * dp;
    let mut p = Particles::<f64, 2>::new();
    for x in lattice_box(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(a, height),
        dp,
    ) {
        // hydrostatic initial density, so the column starts in equilibrium vertically
        let rho = eos.density(rho0 * g * (height - x.y));
        p.push(x, Vector::zeros(), rho, mass, ParticleKind::Fluid);
    }
    // Three layers fill the kernel support 2h = 2.83 dp: the Riemann walls are mirrored ghost
    // states on the wall particles, and a thinner wall lets the fluid leak through. Each wall
    // particle carries its geometric normal, at which the fluid state is mirrored.
    let (lo, hi) = (Vector::<f64, 2>::zeros(), Vector::<f64, 2>::new(5.0, 3.0));
    for x in tank_walls(lo, hi, dp, 3) {
        let n = tank_wall_normal(&x, &lo, &hi);
        p.push_wall(x, Vector::zeros(), rho0, mass, n);
    }
    let h = 1.414 * dp;
    let scheme =
        RiemannSph::<f64, 2, _, _, _>::new(eos, LowDissipationRiemann::default(), NoViscosity, h);
    let params = SolverParams {
        gravity: Vector::<f64, 2>::new(0.0, -g),
        // the Verlet leapfrog is unstable with the Riemann dissipation
        integrator: Integrator::Symplectic,
        ..SolverParams::default()
    };
    let mut solver = Solver::<f64, 2, WendlandC2, _>::new(p, params, scheme, Dbc)?;
    let mut next = 0.0;
    while solver.time() < 0.6 {
        solver.step()?;
        if solver.time() >= next {
            let front = solver
                .particles()
                .pos
                .iter()
                .zip(&solver.particles().kind)
                .filter(|(_, k)| **k == ParticleKind::Fluid)
                .map(|(x, _)| x.x)
                .fold(0.0, f64::max);
            println!(
                "t = {:.3} s  T = {:.2}  front Z = {:.3}",
                solver.time(),
                solver.time() * (2.0 * g / a).sqrt(),
                (front + 0.5 * dp) / a
            );
            next += 0.1;
        }
    }
    println!("{} steps", solver.steps());
    Ok(())
}
