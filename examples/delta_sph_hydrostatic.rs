//! δ-SPH in a hydrostatic tank (Adami et al. 2012 set-up), assembled from the crates: Fourtakas
//! density diffusion keeps the column at rest, and the bottom pressure settles to ρ0 g H.
//!
//! `cargo run --release --example delta_sph_hydrostatic`

use sph::boundary::{lattice_box, tank_walls, Dbc};
use sph::core::{ParticleKind, Particles, Vector};
use sph::kernels::WendlandC2;
use sph::schemes::{ArtificialViscosity, Fourtakas, Tait, Wcsph, Q2};
use sph::solver::{Solver, SolverParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (dp, rho0, g, depth): (f64, f64, f64, f64) = (0.04, 1000.0, 1.0, 0.9);
    let c0 = 10.0 * (g * depth).sqrt();
    let mass = rho0 * dp * dp;
    let mut p = Particles::<f64, 2>::new();
    for x in lattice_box(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(2.0, depth),
        dp,
    ) {
        p.push(x, Vector::zeros(), rho0, mass, ParticleKind::Fluid);
    }
    for x in tank_walls(
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(2.0, 1.2),
        dp,
        3,
    ) {
        p.push(x, Vector::zeros(), rho0, mass, ParticleKind::Boundary);
    }
    let h = 1.3 * dp;
    // linear equation of state (γ = 1), as in Adami et al.
    let scheme = Wcsph::<f64, 2, _, Q2, _, _>::new(
        Tait::new(rho0, c0, 1, 0.0),
        ArtificialViscosity::new(0.1, 0.0, 0.01),
        Fourtakas::new(0.1, rho0, g, c0),
        h,
    );
    let params = SolverParams {
        gravity: Vector::<f64, 2>::new(0.0, -g),
        gravity_ramp: Some(1.0),
        ..SolverParams::default()
    };
    let mut solver = Solver::<f64, 2, WendlandC2, _>::new(p, params, scheme, Dbc)?;
    while solver.time() < 3.0 {
        solver.step()?;
    }
    // mean pressure of the bottom fluid row, extrapolated to the floor with ρ0 g dp/2
    let bottom: Vec<f64> = (0..solver.particles().len())
        .filter(|&i| {
            solver.particles().kind[i] == ParticleKind::Fluid && solver.particles().pos[i].y < dp
        })
        .map(|i| solver.particles().pressure[i] + rho0 * g * solver.particles().pos[i].y)
        .collect();
    let p_bottom = bottom.iter().sum::<f64>() / bottom.len() as f64;
    println!(
        "t = {:.2} s: bottom pressure {:.1} Pa (ρ0 g H = {:.1} Pa), {} steps",
        solver.time(),
        p_bottom,
        rho0 * g * depth,
        solver.steps()
    );
    Ok(())
}
