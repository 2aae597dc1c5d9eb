//! The 2D Taylor–Green vortex (Re = 100, periodic unit box) with all four schemes, against the
//! exact decay (data/reference/tgv_2d_analytic_decay.csv).
//!
//! # What the error should be
//!
//! Even on a perfect lattice the Morris viscous term is not the exact Laplacian: for the
//! vortex mode (|k|² = 8π²) it gives a decay rate λ b, b = −8π²/Re, where λ is the lattice sum
//! λ = Σ_j 2 V_j F(r_j) (1 − cos k·x_j) r_j²/(r_j² + 0.01h²) / |k|² over the initial lattice
//! (computed below from the kernel formula alone: at nx = 50, h = 1.3 dp, Wendland C2,
//! λ ≈ 0.959, i.e. 4 % too little viscosity, the smoothing error of fixed h/dp). The maximum
//! speed of a scheme that keeps the particles regular therefore follows U e^{λbt}, and its
//! ratio to the exact e^{bt} grows to e^{(λ−1)bt} ≈ 1.033 by t = 1. The tests compare with that
//! prediction. What remains is the error of the scheme itself: weak compressibility (O(Ma²),
//! Ma = U/c0: 1 % at c0 = 10 U, 0.25 % at the scene's 20 U), numerical dissipation (Riemann
//! solvers, shifting) and the particle disorder that Lagrangian particles develop near the
//! stagnation points.

use sph_io::{read_csv, read_csv_str, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};
use std::f64::consts::PI;

const DECAY: &str = include_str!("../../../data/reference/tgv_2d_analytic_decay.csv");
const RE: f64 = 100.0;

/// Wendland C2 in 2D: F(r) = −W'(r)/r, W = 7/(4πh²) (1 − q/2)⁴ (2q + 1), q = r/h.
fn wendland_c2_f(r: f64, h: f64) -> f64 {
    let q = r / h;
    if q >= 2.0 {
        return 0.0;
    }
    let ad = 7.0 / (4.0 * PI * h * h);
    5.0 * ad * q * (1.0 - 0.5 * q).powi(3) / (h * r)
}

/// λ: the Morris operator's decay rate over the exact one for the vortex mode on the lattice.
fn lattice_viscosity_ratio(nx: usize, h_over_dp: f64) -> f64 {
    let dp = 1.0 / nx as f64;
    let h = h_over_dp * dp;
    let (k, eta2) = (2.0 * PI, 0.01 * h * h);
    let reach = (2.0 * h / dp).ceil() as i64 + 1;
    let mut lam = 0.0;
    for i in -reach..=reach {
        for j in -reach..=reach {
            if i == 0 && j == 0 {
                continue;
            }
            let (x, y) = (i as f64 * dp, j as f64 * dp);
            let r2 = x * x + y * y;
            let f = wendland_c2_f(r2.sqrt(), h);
            lam += 2.0 * dp * dp * f * (1.0 - (k * x + k * y).cos()) * r2 / (r2 + eta2);
        }
    }
    lam / (8.0 * PI * PI)
}

/// m: the Morris operator's lattice moment, its λ for k → 0 (the lattice sum of a quadratic:
/// Σ_j V_j x_j² F(r_j) r_j²/(r_j² + 0.01h²), unit spacing), 0.963 at h = 1.3 dp.
fn lattice_moment(h_over_dp: f64) -> f64 {
    let h = h_over_dp;
    let reach = (2.0 * h).ceil() as i64 + 1;
    let mut m = 0.0;
    for i in -reach..=reach {
        for j in -reach..=reach {
            let (x, y) = (i as f64, j as f64);
            let r2 = x * x + y * y;
            if r2 > 0.0 {
                m += x * x * wendland_c2_f(r2.sqrt(), h) * r2 / (r2 + 0.01 * h * h);
            }
        }
    }
    m
}

/// The reference table is the exact decay (checked here against the formula), so the test below
/// may use e^{bt} at the output times.
#[test]
fn reference_table_is_the_exact_decay() {
    let r = read_csv_str(DECAY).unwrap();
    let b = -8.0 * PI * PI / RE;
    let t = r.column("t").unwrap();
    let u = r.column("umax_ratio_Re100").unwrap();
    assert!(t.len() > 10);
    for (t, u) in t.iter().zip(&u) {
        assert!(((b * t).exp() - u).abs() < 1e-6, "t = {t}: {u}");
    }
    // and the lattice sum is what the module docs say
    let lam = lattice_viscosity_ratio(50, 1.3);
    assert!((lam - 0.959).abs() < 1e-3, "λ = {lam}");
    let m = lattice_moment(1.3);
    assert!((m - 0.963).abs() < 1e-3, "m = {m}");
}

/// The decay-rate error of `decay.csv`'s columns `t`, `max_speed`: the least-squares slope of
/// ln u_max(t) over the exact rate b = −8π²/Re, minus one.
pub(crate) fn decay_rate_error(t: &[f64], um: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (mt, mu) = (
        t.iter().sum::<f64>() / n,
        um.iter().map(|u| u.ln()).sum::<f64>() / n,
    );
    let slope = t
        .iter()
        .zip(um)
        .map(|(t, u)| (t - mt) * (u.ln() - mu))
        .sum::<f64>()
        / t.iter().map(|t| (t - mt) * (t - mt)).sum::<f64>();
    slope / (-8.0 * PI * PI / RE) - 1.0
}

struct Decay {
    /// max over the run of |u_max / (U e^{λbt}) − 1|.
    err_vs_lattice: f64,
    /// max over the run of |u_max / (U e^{bt}) − 1|.
    err_vs_exact: f64,
    /// E_kin(t_end) / E_kin,exact(t_end).
    ke_ratio: f64,
    /// `decay.csv`'s `l1` at t_end.
    l1_end: f64,
}

fn run(scheme: &str, extra: &[&str], t_end: f64) -> Decay {
    run_nx(scheme, extra, t_end, 50)
}

/// Run the scene (its `dp` must be 1/nx) and measure the decay.
fn run_nx(scheme: &str, extra: &[&str], t_end: f64, nx: usize) -> Decay {
    let mut sets = vec![format!("scheme={scheme}"), format!("t_end={t_end}")];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scene = Scene::load("taylor_green_2d", &sets).unwrap();
    let dir = crate::fresh_dir(&format!(
        "tgv_{scheme}_{}",
        extra.join("_").replace(['=', '.', '"'], "")
    ));
    let mut opts = RunOptions::new(&dir);
    opts.write_frames = false;
    let s = run_scene(&scene, opts).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{scheme}: {:?}", s.error);
    let csv = read_csv(dir.join("decay.csv")).unwrap();
    let (t, ke, um) = (
        csv.column("t").unwrap(),
        csv.column("kinetic_energy").unwrap(),
        csv.column("max_speed").unwrap(),
    );
    let b = -8.0 * PI * PI / RE;
    let lam = lattice_viscosity_ratio(nx, 1.3);
    let mut d = Decay {
        err_vs_lattice: 0.0,
        err_vs_exact: 0.0,
        ke_ratio: 0.0,
        l1_end: *csv.column("l1").unwrap().last().unwrap(),
    };
    for k in 0..t.len() {
        d.err_vs_lattice = d
            .err_vs_lattice
            .max((um[k] / (lam * b * t[k]).exp() - 1.0).abs());
        d.err_vs_exact = d.err_vs_exact.max((um[k] / (b * t[k]).exp() - 1.0).abs());
    }
    let last = t.len() - 1;
    // E_kin(0) = ρ U² L²/4 = 0.25 for the unit box
    d.ke_ratio = ke[last] / (0.25 * (2.0 * b * t[last]).exp());
    eprintln!(
        "TGV {scheme} {extra:?}: max |u/u_lattice − 1| = {:.4}, max |u/u_exact − 1| = {:.4}, \
         E/E_exact(t_end) = {:.4}, L1(t_end) = {:.4}",
        d.err_vs_lattice, d.err_vs_exact, d.ke_ratio, d.l1_end
    );
    d
}

/// R-ALE-SPH with Eulerian transport keeps the particles on their lattice, so the lattice
/// prediction U e^{λbt} holds up to the weak compressibility error O(Ma²) = (U/c0)² = 1 % at
/// c0 = 10 U (set here: half the steps of the scene's 20 U): that is the bound. With MUSCL
/// states (van Leer) the Riemann dissipation is of higher order; from nx = 25 to 50 the error
/// must fall at least as fast as first order (MUSCL is second order in smooth flow).
#[test]
fn eulerian_rale_sph_follows_the_lattice_decay_and_converges() {
    // the plain Morris term, whose lattice decay λ this test predicts
    let common = [
        "physics.c0=10",
        "physics.transport=eulerian",
        "physics.reconstruction=van-leer",
        "physics.morris_normalisation=none",
    ];
    let fine = run("rale-sph", &common, 0.5);
    assert!(
        fine.err_vs_lattice <= 0.01,
        "max |u/u_lattice − 1| = {}",
        fine.err_vs_lattice
    );
    let mut coarse_sets = common.to_vec();
    coarse_sets.push("dp=0.04");
    // at nx = 25 the lattice ratio differs (λ = 0.948): compare with the exact decay there and
    // here, both corrected by their own λ
    let coarse = run_nx("rale-sph", &coarse_sets, 0.5, 25);
    assert!(
        fine.err_vs_lattice < 0.5 * coarse.err_vs_lattice,
        "nx 25 → 50: {} → {}",
        coarse.err_vs_lattice,
        fine.err_vs_lattice
    );
}

/// Lagrangian particles (WCSPH, δ-SPH, R-SPH, and R-ALE-SPH with v0 = v + δv) bunch along the
/// outflow lines of the stagnation points; without a remedy the vortex breaks up within
/// t ≈ 0.3 (max-speed error above 60 % at nx = 25 and E_kin ≈ 0.1 of the exact value by t = 1).
/// `--set scheme=X` runs each Lagrangian scheme with the scene's `[per_scheme.X]` set-up (the
/// transport-velocity formulation with the pressure offset), and R-ALE-SPH's shifted transport
/// keeps shifting: each must keep the vortex, at nx = 25 (R-SPH: L1 0.066, converging to 0.027
/// and 0.015 at nx = 50 and 100). This is a
/// breakdown detector, not an accuracy bound (L1 at t = 1 below a quarter of the mean speed,
/// and half the kinetic energy kept, far from the broken-up state); the accuracy is [`every_lagrangian_scheme_meets_pysph_edac`]'s and the sweep's
/// (docs/accuracy.md).
#[test]
fn every_scheme_keeps_the_vortex_with_its_set_up_and_loses_it_without() {
    const BREAKDOWN: f64 = 0.25;
    for (scheme, extra, nx) in [
        ("wcsph", vec![], 25),
        ("delta-sph", vec![], 25),
        ("rsph", vec![], 25),
        (
            "rale-sph",
            vec![
                "physics.transport=shifted",
                "physics.morris_normalisation=none",
            ],
            25,
        ),
    ] {
        let mut sets = extra.clone();
        let dp = format!("dp={}", 1.0 / nx as f64);
        sets.push(&dp);
        let d = run_nx(scheme, &sets, 1.0, nx);
        assert!(
            d.l1_end < BREAKDOWN && d.ke_ratio > 0.5,
            "{scheme}: L1 = {}, E/E_exact = {}",
            d.l1_end,
            d.ke_ratio
        );
    }
    // the plain Lagrangian WCSPH of the scene's base keys: no transport velocity, no shifting
    let broken = run_nx(
        "wcsph",
        &[
            "dp=0.04",
            "per_scheme={}",
            "physics.transport=lagrangian",
            "physics.shifting=0",
        ],
        1.0,
        25,
    );
    assert!(
        broken.l1_end > BREAKDOWN,
        "without the transport velocity (and no shifting) the vortex should break up (L1 {})",
        broken.l1_end
    );
}

/// `--set scheme=wcsph`, `delta-sph` and `rsph` (the scene's `[per_scheme.X]`: Lagrangian
/// particles with the transport-velocity formulation and the pressure offset of Basa, Quinlan &
/// Lastiwka 2009; WCSPH and R-SPH with summed densities at h = 2 dp, R-SPH's low-dissipation
/// limiter at η = 1; δ-SPH with the continuity equation and Antuono's diffusion at h = 2.5 dp)
/// at nx = 50, t = 1: L1 of the speed at most 0.036, PySPH's best at this resolution (EDAC with
/// the transport velocity and the same offset, Ramachandran & Puri 2019; 0.0356 measured with
/// PySPH 1.0b2, docs/accuracy.md) and the bound for every scheme; measured 0.035, 0.032
/// and 0.027. Without the offset WCSPH's set-up gives 0.24 (0.43 at h = 1.3 dp, where PySPH's
/// own TVF scheme gives 0.44), and R-SPH at Zhang, Hu & Adams' η = 3 gives 0.062, so the bound
/// fails if either is lost.
#[test]
fn every_lagrangian_scheme_meets_pysph_edac() {
    for scheme in ["wcsph", "delta-sph", "rsph"] {
        let d = run(scheme, &[], 1.0);
        assert!(d.l1_end <= 0.036, "{scheme}: L1 = {}", d.l1_end);
    }
}

/// `initial.reynolds` sets ν = U L / Re; it needs the laminar viscosity.
#[test]
fn reynolds_number_sets_the_viscosity() {
    let s = Scene::load("taylor_green_2d", &["initial.reynolds=400".into()]).unwrap();
    assert!((s.physics.nu - 1.0 / 400.0).abs() < 1e-15);
    let s = Scene::load("taylor_green_2d", &[]).unwrap();
    assert!((s.physics.nu - 1.0 / RE).abs() < 1e-15);
    for bad in [
        vec!["initial.reynolds=0".to_string()],
        vec![
            "initial.reynolds=100".into(),
            "physics.viscosity=none".into(),
        ],
    ] {
        let err = Scene::load("taylor_green_2d", &bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains("initial.reynolds"), "{err}");
    }
}

/// `decay.csv`'s `l1` column is PySPH's field error, Σ_i ||v_i| − |v_e(x_i, t)|| / Σ_i |v_e|,
/// v_e = U e^{bt} (−cos 2πx sin 2πy, sin 2πx cos 2πy) (Taylor & Green 1937): recomputed here
/// from the frames written at the same instants, with the formula written out independently.
/// Agreement to 1e-9 relative (the frames hold the particles in f64: only the summation order
/// differs). At t = 0 the field is the exact one, so l1 is 0 to round-off; at t = 0.2 the run
/// is not exact (decay errors of a few per cent, docs/accuracy.md), so l1 must be positive.
#[test]
fn decay_csv_l1_is_the_speed_error_against_the_exact_vortex() {
    let dir = crate::fresh_dir("tgv_l1");
    let sets: Vec<String> = [
        "dp=0.04",
        "t_end=0.2",
        "output.frame_interval=0.05",
        "output.observe_interval=0.05",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let scene = Scene::load("taylor_green_2d", &sets).unwrap();
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{:?}", s.error);
    let csv = read_csv(dir.join("decay.csv")).unwrap();
    let (t, l1) = (csv.column("t").unwrap(), csv.column("l1").unwrap());
    assert!(l1[0].abs() < 1e-12, "l1 at t = 0: {}", l1[0]);
    let b = -8.0 * PI * PI / RE;
    let mut compared = 0;
    for entry in sph_io::read_pvd(dir.join("frames.pvd")).unwrap() {
        let f = sph_io::read_frame(&entry.file).unwrap();
        let Some(k) = t.iter().position(|&tk| (tk - f.time).abs() < 1e-9) else {
            continue;
        };
        let (vel, kind) = (f.vector("velocity").unwrap(), f.scalar("kind").unwrap());
        let (mut err, mut norm) = (0.0, 0.0);
        for (i, x) in f.points.iter().enumerate() {
            if kind[i] != 0.0 {
                continue;
            }
            let a = (b * f.time).exp();
            let (ue, ve) = (
                -a * (2.0 * PI * x[0]).cos() * (2.0 * PI * x[1]).sin(),
                a * (2.0 * PI * x[0]).sin() * (2.0 * PI * x[1]).cos(),
            );
            let exact = ue.hypot(ve);
            err += (vel[i][0].hypot(vel[i][1]) - exact).abs();
            norm += exact;
        }
        let expected = err / norm;
        assert!(
            (l1[k] - expected).abs() <= 1e-9 * expected.max(1e-12),
            "t = {}: decay.csv l1 = {}, from the frame {expected}",
            f.time,
            l1[k]
        );
        compared += 1;
    }
    assert!(
        compared >= 4,
        "only {compared} frames matched a decay.csv row"
    );
    assert!(*l1.last().unwrap() > 1e-4, "l1 at t_end = {:?}", l1.last());
}

/// The shipped scene (Eulerian R-ALE-SPH, van Leer states, the Morris term divided by its
/// lattice moment m, c0 = 20 U; nx = 50, t = 1) against the targets of issue 16:
/// - L1 of the speed at t = 1 (`decay.csv` `l1`) at most 0.01, the target, under
///   PySPH's best at this resolution and at nx = 100 (0.036 and 0.015, EDAC with the
///   transport-velocity formulation, Ramachandran & Puri 2019); measured 0.0012. Without the
///   normalisation it is 0.031, so the bound fails if the normalisation is lost;
/// - the decay rate, the least-squares slope of ln u_max(t) over 0 ≤ t ≤ 1, within 1 % of
///   b = −8π²/Re (the target; measured −0.11 %), and within the error theory leaves
///   an Eulerian scheme with the normalised operator: the smoothing deficit |λ/m − 1| of the
///   vortex mode (λ, m from the kernel formula above) plus the weak compressibility
///   O(Ma²) = (U/c0)²;
/// - convergence: from nx = 25 to 50 the L1 falls at least at first order (the order
///   ≥ 1; measured 0.0039 → 0.0012, order 1.7; and 0.00072 at nx = 100, docs/accuracy.md).
///   With the plain Morris term the error is the viscosity's 4 % at any nx and does not fall.
#[test]
fn shipped_scene_beats_pysph_and_decays_within_the_lattice_bound() {
    let scene = Scene::load("taylor_green_2d", &["output.frame_interval=0".into()]).unwrap();
    assert_eq!(scene.dp, 0.02, "the scene runs nx = 50");
    let dir = crate::fresh_dir("tgv_shipped");
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{:?}", s.error);
    let csv = read_csv(dir.join("decay.csv")).unwrap();
    let (t, um, l1) = (
        csv.column("t").unwrap(),
        csv.column("max_speed").unwrap(),
        csv.column("l1").unwrap(),
    );
    let rate_error = decay_rate_error(&t, &um);
    let m = lattice_moment(1.3);
    // Ma = U/c0 with U = 1
    let mach = 1.0 / scene.physics.c0.expect("the scene sets c0");
    let bound = (lattice_viscosity_ratio(50, 1.3) / m - 1.0).abs() + mach * mach;
    let l1_end = *l1.last().unwrap();
    // the scene's scheme and end time, at nx = 25
    let l1_coarse = run_nx("rale-sph", &["dp=0.04"], 1.0, 25).l1_end;
    let order = (l1_coarse / l1_end).log2();
    eprintln!(
        "TGV shipped: L1(t = {:.3}) = {l1_end:.4} (nx 25: {l1_coarse:.4}, order {order:.2}), \
         decay-rate error {rate_error:+.4} (bound {bound:.4}), {:.1} s",
        t.last().unwrap(),
        s.wall_seconds
    );
    assert!(l1_end <= 0.01, "L1 = {l1_end}");
    assert!(
        rate_error.abs() <= bound.min(0.01),
        "decay-rate error {rate_error}"
    );
    assert!(order >= 1.0, "L1 {l1_coarse} → {l1_end}: order {order}");
}

/// With summed densities an initial pressure field lives in the masses: the vortex's
/// m_i = ρ_i dp² with ρ_i = ρ0 + p(x_i)/c0² (linear equation of state, p0 = 0) and the exact
/// p = −(ρ0 U²/4)(cos 4πx + cos 4πy), to round-off; with the continuity equation, and for the
/// hydrostatic initialisation of a summed dam break, every mass stays ρ0 dp^D.
#[test]
fn summed_densities_keep_the_vortex_pressure_in_the_masses() {
    let load = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        sph_solver::build_particles::<2>(&Scene::load("taylor_green_2d", &sets).unwrap()).unwrap()
    };
    let dp = 0.02;
    let summed = load(&["scheme=wcsph"]);
    let mut spread: f64 = 0.0;
    for (x, m) in summed.pos.iter().zip(&summed.mass) {
        let p = -0.25 * ((4.0 * PI * x[0]).cos() + (4.0 * PI * x[1]).cos());
        let want = (1.0 + p / 100.0) * dp * dp;
        assert!(
            (m - want).abs() <= 1e-12 * want,
            "m = {m} at {x:?}, want {want}"
        );
        spread = spread.max((m / (dp * dp) - 1.0).abs());
    }
    assert!(
        spread > 0.004,
        "the masses carry the ±0.5 % pressure field: {spread}"
    );
    let continuity = load(&["scheme=wcsph", "physics.density=continuity"]);
    assert!(continuity.mass.iter().all(|m| (m - dp * dp).abs() <= 1e-15));
    let dam = Scene::load("dam_break_2d", &["physics.density=summation".to_string()]).unwrap();
    let p = sph_solver::build_particles::<2>(&dam).unwrap();
    let m0 = dam.physics.rho0 * dam.dp * dam.dp;
    assert!(p.mass.iter().all(|m| (m - m0).abs() <= 1e-12 * m0));
}
