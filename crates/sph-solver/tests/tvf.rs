//! The transport-velocity formulation (`physics.transport_velocity = "adami"`; Adami, Hu &
//! Adams 2013) on the 2D Taylor–Green vortex (Re = 100), measured as issue 16 defines it: the
//! field error L1 = mean| |v| − |v_e| | / mean|v_e| (of the speed, as PySPH's
//! examples/taylor_green.py) over the particles at t_end, with
//! v_e(x, t) = e^{bt} v(x, 0), b = −8π²/Re and the scene's initial field u = −U cos kx sin ky,
//! v = U sin kx cos ky (k = 2π), and the decay-rate error of ln max|v|: the least-squares
//! slope over the run against b.

use sph_core::{ParticleKind, Particles};
use sph_io::{read_csv, RunStatus};
use sph_solver::{run_scene_inspect, Inspector, RunOptions, Scene};
use std::f64::consts::PI;

const RE: f64 = 100.0;

struct Tgv {
    l1: f64,
    /// |slope of ln max|v| / b − 1|.
    decay_error: f64,
    wall_s: f64,
}

/// L1 of the particles against the exact field at time t (unit box, U = 1).
fn l1(p: &Particles<f64, 2>, t: f64) -> f64 {
    let (b, k) = (-8.0 * PI * PI / RE, 2.0 * PI);
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..p.len() {
        if p.kind[i] != ParticleKind::Fluid {
            continue;
        }
        let (x, y) = (p.pos[i][0], p.pos[i][1]);
        let e = (b * t).exp();
        let (ue, ve) = (
            -e * (k * x).cos() * (k * y).sin(),
            e * (k * x).sin() * (k * y).cos(),
        );
        // PySPH's definition (examples/taylor_green.py): the error of the speed |v|
        let speed_e = (ue * ue + ve * ve).sqrt();
        num += (p.vel[i].norm() - speed_e).abs();
        den += speed_e;
    }
    if std::env::var("TVF_DIAG").is_ok() {
        let n = p.len();
        let mut dmin = f64::INFINITY;
        let mut mom = [0.0, 0.0];
        let mut rho = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..n {
            mom[0] += p.vel[i][0];
            mom[1] += p.vel[i][1];
            rho = (rho.0.min(p.rho[i]), rho.1.max(p.rho[i]));
            for j in 0..i {
                let mut d = p.pos[i] - p.pos[j];
                for a in 0..2 {
                    d[a] -= d[a].round();
                }
                dmin = dmin.min(d.norm());
            }
        }
        eprintln!(
            "diag: min distance {:.3} dp, mean velocity {:?}, rho {:?}",
            dmin * (n as f64).sqrt(),
            [mom[0] / n as f64, mom[1] / n as f64],
            rho
        );
    }
    num / den
}

/// Run the scene with `sets` after c0 = 10 U, the speed of sound these measurements were made
/// with (the scene's 20 U is its Eulerian set-up's).
fn run(sets: &[&str]) -> Tgv {
    let c0_first: Vec<String> = std::iter::once("physics.c0=10")
        .chain(sets.iter().copied())
        .map(String::from)
        .collect();
    let scene = Scene::load("taylor_green_2d", &c0_first).unwrap();
    let dir = crate::fresh_dir(&format!(
        "tvf_{}",
        sets.join("_").replace(['=', '.', '"'], "")
    ));
    let mut opts = RunOptions::new(&dir);
    opts.write_frames = false;
    let mut field = f64::NAN;
    let t_end = scene.t_end;
    let s = run_scene_inspect(&scene, opts, Inspector::Two(&mut |p| field = l1(p, t_end))).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{sets:?}: {:?}", s.error);
    let csv = read_csv(dir.join("decay.csv")).unwrap();
    let (t, um) = (csv.column("t").unwrap(), csv.column("max_speed").unwrap());
    // least-squares slope of ln u_max(t) over t > 0 (the first samples carry the start-up
    // acoustic transient of the weakly compressible start; the fit averages it)
    let pts: Vec<(f64, f64)> = t.iter().zip(&um).map(|(t, u)| (*t, u.ln())).collect();
    let n = pts.len() as f64;
    let (st, sl) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mt, ml) = (st / n, sl / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (t, l) in &pts {
        sxy += (t - mt) * (l - ml);
        sxx += (t - mt) * (t - mt);
    }
    let b = -8.0 * PI * PI / RE;
    let d = Tgv {
        l1: field,
        decay_error: (sxy / sxx / b - 1.0).abs(),
        wall_s: s.wall_seconds,
    };
    eprintln!(
        "TGV {sets:?}: L1 {:.4}, decay error {:.4}, wall {:.1} s",
        d.l1, d.decay_error, d.wall_s
    );
    d
}

/// R-ALE-SPH whose shifted transport takes its δv from the background pressure
/// (`physics.transport_velocity = "adami"`, p_b = 10 ρ0 c0²) must beat PySPH's best published
/// Taylor–Green figures at nx = 50, EDAC + TVF: L1 0.036 and a 6.4 % decay-rate error (issue 16),
/// already at nx = 25 (measured 0.017 and 2.5 %, docs/accuracy.md). At Adami's p_b = ρ0 c0² the
/// same run does not (L1 0.24): the bound separates a transport that keeps the vortex from
/// one that does not.
#[test]
fn tvf_transport_of_rale_sph_beats_pysph_edac_at_nx_25() {
    let d = run(&[
        "scheme=rale-sph",
        "dp=0.04",
        "physics.reconstruction=van-leer",
        "physics.shifting=0",
        "physics.transport_velocity=adami",
        "physics.background_pressure=1000",
        // the scene's rale-sph is Eulerian, with the normalised Morris term
        "physics.transport=shifted",
        "physics.morris_normalisation=none",
    ]);
    assert!(d.l1 < 0.036, "L1 = {}", d.l1);
    assert!(d.decay_error < 0.064, "decay error {}", d.decay_error);
}

/// The measurement table of docs/accuracy.md ("Transport-velocity formulation"): every scheme
/// with and without the transport-velocity formulation, nx = 25, 50, 100. Slow (minutes);
/// `cargo test --release -p sph-solver --test integration tvf:: -- --ignored --nocapture`.
#[test]
#[ignore]
fn measurement_table() {
    let nx: Vec<usize> = std::env::var("TVF_NX")
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![25, 50, 100]);
    let extra: Vec<String> = std::env::var("TVF_SETS")
        .map(|s| s.split_whitespace().map(String::from).collect())
        .unwrap_or_default();
    let schemes: Vec<String> = std::env::var("TVF_SCHEMES")
        .map(|s| s.split(',').map(String::from).collect())
        .unwrap_or_else(|_| {
            ["wcsph", "delta-sph", "rsph", "rale-sph"]
                .map(String::from)
                .to_vec()
        });
    for scheme in &schemes {
        let scheme = scheme.as_str();
        for &n in &nx {
            let dp = format!("dp={}", 1.0 / n as f64);
            // the table's models: the scene's rale-sph is Eulerian with the normalised Morris
            // term
            let transport = match scheme {
                "rale-sph" => "physics.transport=shifted",
                _ => "physics.transport=lagrangian",
            };
            let mut sets = vec![
                format!("scheme={scheme}"),
                dp,
                transport.into(),
                "physics.morris_normalisation=none".into(),
            ];
            if scheme == "delta-sph" {
                sets.push("physics.diffusion=molteni".into());
            }
            if scheme == "rsph" || scheme == "rale-sph" {
                sets.push("physics.reconstruction=van-leer".into());
            }
            sets.extend(extra.iter().cloned());
            let refs: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
            run(&refs);
        }
    }
}

/// The mechanism itself, on a fluid at rest in a periodic box whose lattice is perturbed by up
/// to ±0.15 dp: without the transport velocity nothing moves (equal densities, no pressure
/// force: the disorder stays, min distance ≈ 0.7 dp), with it the background pressure drives the
/// particles back towards the lattice, the configuration whose Σ_j ∇W_ij vanishes for every
/// particle. The bound: the closest pair must recover at least half of its missing distance
/// (min distance > 0.85 dp) within 400 steps, ≈ 16 relaxation times (the relaxation time of a
/// displacement mode under ã is of order dp²/(Δt² p_b/ρ · κ), κ ≈ 2 the kernel-sum stiffness
/// at h = 1.3 dp, i.e. ≈ 25 steps at CFL 0.2). The fluid velocity stays exactly zero: ã moves
/// the particles only, and at rest the continuity rates and the stress A = ρ v (ṽ − v) vanish.
#[test]
fn background_pressure_restores_a_perturbed_lattice_and_is_off_by_default() {
    use sph_core::Vector;
    use sph_kernels::WendlandC2;
    use sph_neighbors::Periodicity;
    use sph_schemes::{LaminarViscosity, NoDiffusion, Tait, Wcsph, Q2};
    use sph_solver::{
        DensityMode, Integrator, KernelCorrection, Solver, SolverParams, WallVelocity,
    };

    fn min_distance(p: &Particles<f64, 2>) -> f64 {
        let mut d = f64::INFINITY;
        for i in 0..p.len() {
            for j in 0..i {
                let mut x = p.pos[i] - p.pos[j];
                for a in 0..2 {
                    x[a] -= x[a].round();
                }
                d = d.min(x.norm());
            }
        }
        d
    }
    let run = |tvf: bool| {
        let (n, rho0, c0) = (24, 1.0, 10.0);
        let dp = 1.0 / n as f64;
        let mut p = Particles::<f64, 2>::new();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for a in 0..n {
            for b in 0..n {
                let x = Vector::<f64, 2>::new(
                    (a as f64 + 0.5 + 0.3 * rnd()) * dp,
                    (b as f64 + 0.5 + 0.3 * rnd()) * dp,
                );
                p.push(
                    x,
                    Vector::zeros(),
                    rho0,
                    rho0 * dp * dp,
                    ParticleKind::Fluid,
                );
            }
        }
        let params = SolverParams {
            gravity: Vector::zeros(),
            gravity_ramp: None,
            cfl: 0.2,
            integrator: Integrator::Symplectic,
            verlet_interval: 40,
            dt_fixed: None,
            density: DensityMode::Continuity,
            periodicity: Periodicity::new(
                [true, true],
                Vector::<f64, 2>::zeros(),
                Vector::<f64, 2>::new(1.0, 1.0),
            )
            .unwrap(),
            resort_interval: 20,
            surface_shepard: 0.0,
            wall_velocity: WallVelocity::Prescribed,
            shifting: 0.0,
            shifting_surface: Default::default(),
            kernel_correction: KernelCorrection::None,
            background_pressure: tvf.then_some(rho0 * c0 * c0),
            pressure_offset: sph_solver::PressureOffset::None,
        };
        let scheme = Wcsph::<f64, 2, _, Q2, _, _>::new(
            Tait::new(rho0, c0, 1, 0.0),
            LaminarViscosity::new(0.01, 0.01),
            NoDiffusion,
            1.3 * dp,
        )
        .with_transport_velocity(tvf);
        let mut s =
            Solver::<f64, 2, WendlandC2, _>::new(p, params, scheme, sph_boundary::Dbc).unwrap();
        let before = min_distance(s.particles()) / dp;
        for _ in 0..400 {
            s.step().unwrap();
        }
        let p = s.particles();
        let vmax = p.vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
        (before, min_distance(p) / dp, vmax)
    };
    let (before, off, v_off) = run(false);
    let (_, on, v_on) = run(true);
    eprintln!("min distance / dp: {before:.3} at the start, {off:.3} without, {on:.3} with TVF; max speed {v_off:.2e}, {v_on:.2e}");
    assert!(
        before < 0.75,
        "the perturbation must bring pairs closer: {before}"
    );
    assert!(
        (off - before).abs() < 1e-12,
        "at rest without the option: {before} → {off}"
    );
    assert!(
        on > 0.85,
        "the background pressure must restore the lattice: {before} → {on}"
    );
    assert_eq!((v_off, v_on), (0.0, 0.0), "the fluid must stay at rest");
}
