//! Start-up Poiseuille and Couette flow with the parameters of Morris, Fox & Zhu (1997), against
//! their series solutions (data/reference/morris_1997_{poiseuille,couette}_series.csv; the
//! series are evaluated here and checked against those files first).

use sph_io::{read_csv, read_csv_str, RunStatus};
use sph_kernels::{KernelName, ScaledKernel};
use sph_solver::{run_scene, BoundaryName, RunOptions, Scene};
use std::f64::consts::PI;

const POISEUILLE: &str = include_str!("../../../data/reference/morris_1997_poiseuille_series.csv");
const COUETTE: &str = include_str!("../../../data/reference/morris_1997_couette_series.csv");
const L: f64 = 1e-3;
const NU: f64 = 1e-6;
const F: f64 = 1e-4;
const V0: f64 = 1.25e-5;
const TIMES: [f64; 5] = [0.0225, 0.045, 0.1125, 0.225, 0.45];

/// u(y, t) of start-up Poiseuille flow (Morris et al. 1997, eq. 21, physical sign).
fn poiseuille(y: f64, t: f64) -> f64 {
    let mut u = F / (2.0 * NU) * y * (L - y);
    for n in 0..200 {
        let k = (2 * n + 1) as f64;
        u -= 4.0 * F * L * L / (NU * PI.powi(3) * k.powi(3))
            * (k * PI * y / L).sin()
            * (-k * k * PI * PI * NU * t / (L * L)).exp();
    }
    u
}

/// u(y, t) of start-up Couette flow, upper plate at V0.
fn couette(y: f64, t: f64) -> f64 {
    let mut u = V0 * y / L;
    for n in 1..400 {
        let k = n as f64;
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        u += 2.0 * V0 / (k * PI)
            * sign
            * (k * PI * y / L).sin()
            * (-k * k * PI * PI * NU * t / (L * L)).exp();
    }
    u
}

/// The series above reproduce the reference tables (which were computed with 2000 terms) to
/// their printed precision plus the truncation of our shorter series.
fn check_series(text: &str, exact: fn(f64, f64) -> f64, scale: f64) {
    let r = read_csv_str(text).unwrap();
    let y = r.column("y_m").unwrap();
    for t in TIMES {
        let col = r.column(&format!("u_t{t}s")).unwrap();
        for (y, u) in y.iter().zip(&col) {
            assert!(
                (exact(*y, t) - u).abs() < 1e-4 * scale,
                "series at y = {y}, t = {t}: {} vs {u}",
                exact(*y, t)
            );
        }
    }
}

/// The Poiseuille resolution of these tests, L/20: the shipped L/30 (relative L1 0.2 %,
/// docs/accuracy.md) costs three times the CPU, and the bounds below hold at either.
const POISEUILLE_DP: f64 = L / 20.0;

/// Largest |u_SPH − u_exact| / scale over the profile layers at each profile time; `dp`, when
/// given, replaces the scene's spacing and rebuilds its plates as three layers of it (the
/// quintic spline's support 3h at h = dp).
fn run_profile(
    name: &str,
    exact: fn(f64, f64) -> f64,
    scale: f64,
    extra: &[&str],
    dp: Option<f64>,
) -> Vec<(f64, f64)> {
    let tag = extra.join("_").replace(['=', '.'], "-");
    let dir = crate::fresh_dir(&format!("{name}_{tag}"));
    let mut sets = vec!["output.frame_interval=0".to_string()];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let mut scene = Scene::load(name, &sets).unwrap();
    if let Some(dp) = dp {
        let thick = 3.0 * dp;
        scene.dp = dp;
        scene.wall[0].min[1] = -thick;
        scene.wall[1].max[1] = L + thick;
        let domain = scene.domain.as_mut().unwrap();
        domain.min[1] = -thick;
        domain.max[1] = L + thick;
        scene.validate().unwrap();
    }
    let layers = (L / scene.dp).round() as usize;
    assert_eq!(
        scene.boundary,
        if extra.contains(&"boundary=mdbc") {
            BoundaryName::Mdbc
        } else {
            BoundaryName::Dbc
        }
    );
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{:?}", s.error);
    let prof = read_csv(dir.join("profile.csv")).unwrap();
    let (t, y, u) = (
        prof.column("t").unwrap(),
        prof.column("y").unwrap(),
        prof.column("u").unwrap(),
    );
    let mut out = Vec::new();
    for target in TIMES.iter().copied().chain([scene.t_end]) {
        // rows of the first profile written at or after the target time
        let t0 = t.iter().copied().find(|&x| x >= target - 1e-12).unwrap();
        assert!(t0 - target < 1e-3, "profile at {t0} for {target}");
        let err = (0..t.len())
            .filter(|&k| t[k] == t0)
            .map(|k| (u[k] - exact(y[k], t0)).abs() / scale)
            .fold(0.0, f64::max);
        assert_eq!(
            (0..t.len()).filter(|&k| t[k] == t0).count(),
            layers,
            "one value per layer of dp"
        );
        eprintln!("{name} {tag}: t = {t0:.4}: max |Δu|/u_ref = {err:.4}");
        out.push((t0, err));
    }
    out
}

#[test]
fn poiseuille_profile_follows_the_series_solution() {
    let u_max = F * L * L / (8.0 * NU);
    check_series(POISEUILLE, poiseuille, u_max);
    let profile = run_profile("poiseuille_2d", poiseuille, u_max, &[], Some(POISEUILLE_DP));
    for &(t, err) in &profile {
        assert!(err < TOL, "t = {t}: error {err}");
    }
    // The Morris Laplacian of the parabola u(y) on the lattice is m u'' with the lattice moment
    // m below, so the steady speed comes out 1/m − 1 too high. The scene's (ε = 0: 1.0008 for
    // the quintic spline at h = dp) is near 1; Morris' ε = 0.01 would lower it to 0.994
    // (Wendland C2 at h = 1.5 dp: 0.985; at 1.3 dp: 0.963), 0.6 % or more. The profile at t_end
    // must be closer than that (measured 0.41 % at L/20; 0.70 % for Wendland C2 at h = 1.5 dp, ε = 0).
    let scene = Scene::load("poiseuille_2d", &[]).unwrap();
    let (kernel, h_over_dp) = (scene.kernel, scene.physics.h_over_dp);
    let m = lattice_moment(kernel, h_over_dp, scene.physics.morris_epsilon);
    let m_eps = lattice_moment(kernel, h_over_dp, 0.01);
    eprintln!("lattice moment {m:.4}, with ε = 0.01 {m_eps:.4}");
    let (t, err) = *profile.last().unwrap();
    assert!(err < 1.0 / m_eps - 1.0, "t = {t}: error {err}");
}

/// The lattice moment m = Σ_j V_j y_j² w_j of the Morris Laplacian on the square lattice of
/// unit spacing (V_j = 1), w = F r²/(r² + ε h²) (`sph_operators::pair::morris_weight`): the
/// operator 2 Σ_j V_j (f_j − f_i) w_j applied to f = y²/2 gives m instead of f'' = 1.
fn lattice_moment(kernel: KernelName, h_over_dp: f64, eps: f64) -> f64 {
    let h = h_over_dp;
    let k = ScaledKernel::<KernelName, f64, 2>::with_kernel(kernel, h);
    let reach = k.radius().ceil() as i64;
    let mut m = 0.0;
    for i in -reach..=reach {
        for j in -reach..=reach {
            let (x, y) = (i as f64, j as f64);
            let r2 = x * x + y * y;
            if r2 > 0.0 && r2 < k.radius2() {
                m += y * y * k.f(r2.sqrt()) * r2 / (r2 + eps * h * h);
            }
        }
    }
    m
}

#[test]
fn couette_profile_follows_the_series_solution() {
    check_series(COUETTE, couette, V0);
    for (t, err) in run_profile("couette_2d", couette, V0, &[], None) {
        assert!(err < TOL, "t = {t}: error {err}");
    }
}

/// The same channels on mDBC walls: the wall velocity mirrors the fluid velocity at each wall
/// particle's ghost node about the plate's (moving) velocity, which puts the no-slip plane on
/// the wall surface itself; the remaining error is the interpolation of the ghost value over a
/// one-sided support, bounded by the same dp/L as DBC's plane offset (measured in the sweep:
/// 0.040 for Poiseuille at L/20, as DBC).
#[test]
fn channels_with_mdbc_walls_follow_the_series_solutions() {
    let u_max = F * L * L / (8.0 * NU);
    for (t, err) in run_profile(
        "poiseuille_2d",
        poiseuille,
        u_max,
        &["boundary=mdbc"],
        Some(POISEUILLE_DP),
    ) {
        assert!(err < TOL, "Poiseuille, t = {t}: error {err}");
    }
    for (t, err) in run_profile("couette_2d", couette, V0, &["boundary=mdbc"], None) {
        assert!(err < TOL, "Couette, t = {t}: error {err}");
    }
}

/// Tolerance, relative to the reference speed: DBC walls with the no-slip extrapolation fix the
/// no-slip plane only to within a quarter spacing of the wall surface (the fluid and wall
/// lattices meet there, and the Shepard average is taken over a one-sided support). An offset
/// δ ≤ dp/4 at each plate widens the channel by 2δ; the Poiseuille speed scales with the width
/// squared, so its error is ≤ 4δ/L = dp/L, and the Couette slope changes by ≤ 2δ/L. Both are
/// bounded by dp/L = 1/20 at the scene's resolution (the Morris Laplacian's own O(h²) error is
/// an order smaller).
const TOL: f64 = 1.0 / 20.0;
