//! What the scene driver's run-time model choice costs: the same δ-SPH dam break (Fourtakas
//! diffusion, artificial viscosity, q = 2, Wendland C2, Verlet) stepped by a solver whose models
//! are types (`Wcsph<Q2, ArtificialViscosity, Fourtakas>`, what a library user writes) and by
//! the one `sph run` builds (`Wcsph<PressureForm, AnyViscosity, AnyDiffusion>`, one match per
//! model and pair). Same particles, same parameters; the two are stepped in alternation, and
//! the medians of the repeats and their ratio are printed.
//!
//! `cargo run --release --example dispatch_cost -- [dp] [steps] [repeats]`

use sph::boundary::Dbc;
use sph::core::Vector;
use sph::kernels::WendlandC2;
use sph::schemes::{
    AnyDiffusion, AnyViscosity, ArtificialViscosity, FluidScheme, Fourtakas, PressureForm, Tait,
    Wcsph, Q2,
};
use sph::solver::{build_particles, Scene, Solver, SolverParams};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dp: f64 = args.first().map_or(Ok(0.01), |s| s.parse())?;
    let steps: usize = args.get(1).map_or(Ok(200), |s| s.parse())?;
    let repeats: usize = args.get(2).map_or(Ok(5), |s| s.parse())?;
    let scene = Scene::load(
        "dam_break_2d",
        &[format!("dp={dp}"), "tank.max=[4.0,3.0]".into()],
    )?;
    let (rho0, g) = (scene.physics.rho0, 9.81);
    let c0 = scene.c0();
    let eos = Tait::new(rho0, c0, 7, 0.0);
    let h = scene.h();
    let (alpha, delta) = (scene.physics.alpha, 0.1);
    let params = SolverParams {
        gravity: Vector::<f64, 2>::new(0.0, -g),
        cfl: scene.time.cfl,
        verlet_interval: scene.time.verlet_interval,
        resort_interval: scene.time.resort_interval,
        ..SolverParams::default()
    };
    let typed = Wcsph::<f64, 2, _, Q2, _, _>::new(
        eos,
        ArtificialViscosity::new(alpha, 0.0, 0.01),
        Fourtakas::new(delta, rho0, g, c0),
        h,
    );
    let runtime = Wcsph::<f64, 2, _, PressureForm, _, _>::new(
        eos,
        AnyViscosity::Artificial(ArtificialViscosity::new(alpha, 0.0, 0.01)),
        AnyDiffusion::Fourtakas(Fourtakas::new(delta, rho0, g, c0)),
        h,
    );
    let mut a =
        Solver::<f64, 2, WendlandC2, _>::new(build_particles::<2>(&scene)?, params, typed, Dbc)?;
    let mut b =
        Solver::<f64, 2, WendlandC2, _>::new(build_particles::<2>(&scene)?, params, runtime, Dbc)?;
    let n = a.particles().len();
    println!(
        "dam break dp = {dp}: {n} particles, {steps} steps per repeat, {repeats} repeats ({} / {})",
        a.scheme().name(),
        b.scheme().name()
    );
    fn time<S: FluidScheme<f64, 2>>(
        s: &mut Solver<f64, 2, WendlandC2, S>,
        steps: usize,
    ) -> Result<f64, Box<dyn std::error::Error>> {
        let t = Instant::now();
        for _ in 0..steps {
            s.step()?;
        }
        Ok(t.elapsed().as_secs_f64())
    }
    let (mut ta, mut tb) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        ta.push(time(&mut a, steps)?);
        tb.push(time(&mut b, steps)?);
    }
    let (ma, mb) = (median(ta), median(tb));
    let rate = |t: f64| (n * steps) as f64 / t;
    println!(
        "typed models:    median {ma:.3} s, {:.3e} particle-steps/s",
        rate(ma)
    );
    println!(
        "run-time models: median {mb:.3} s, {:.3e} particle-steps/s",
        rate(mb)
    );
    println!("run-time / typed time: {:.3}", mb / ma);
    // both solvers did the same physics: their states agree to round-off
    let dx = a
        .particles()
        .pos
        .iter()
        .zip(&b.particles().pos)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    println!("largest position difference after the run: {dx:.3e} m");
    Ok(())
}
