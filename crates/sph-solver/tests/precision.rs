//! `precision = "f32"`: the CPU solver in single precision against the same run in f64, on the
//! three cases issue 19 names (the dam-break front, the hydrostatic floor pressure and the
//! Taylor–Green decay), and the scenes f32 refuses.
//!
//! How far apart the two may be: f32 rounds a density to ε32 ρ0 (ε32 = 1.2e-7), which the
//! equation of state turns into δp = c0² ε32 ρ0 (dp/dρ = c0² at ρ0, Tait or linear). Rounded
//! once per step, independently, that is a random walk: after N steps δp ≈ c0² ε32 ρ0 √N. The
//! bounds below are three times that (3σ), or one particle spacing for the front, which is a
//! particle's position and is resolved to one spacing.

use sph_io::{read_csv, RunStatus, Summary};
use sph_solver::{run_scene, RunOptions, Scene};
use std::path::PathBuf;

/// Run `scene` with `sets`, in f64 and in f32: (summary, output folder) of each.
fn run_both(scene: &str, sets: &[&str]) -> [(Summary, PathBuf); 2] {
    ["f64", "f32"].map(|p| {
        let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        all.push(format!("precision={p}"));
        let scene = Scene::load(scene, &all).unwrap();
        let dir = crate::fresh_dir(&format!("precision_{}_{p}", scene.name));
        let mut opts = RunOptions::new(&dir);
        opts.write_frames = false;
        let s = run_scene(&scene, opts).unwrap();
        assert_eq!(s.status, RunStatus::Completed, "{p}: {:?}", s.error);
        assert_eq!(s.extra.get("precision").and_then(|v| v.as_str()), Some(p));
        (s, dir)
    })
}

/// The random-walk bound of the header on a pressure: 3 c0² ε32 ρ0 √N.
fn pressure_rounding(scene: &Scene, steps: u64) -> f64 {
    let c0 = scene.c0();
    3.0 * c0 * c0 * f32::EPSILON as f64 * scene.physics.rho0 * (steps as f64).sqrt()
}

/// The shipped dam break (δ-SPH with Fourtakas' diffusion on mDBC walls) at dp = a/20: the f32
/// front meets the Martin & Moyce bounds of the f64 tests, and stays within one spacing of the
/// f64 front at every observation (measured: the same mean |ΔZ|, fronts 0.009 m apart at most
/// at dp = 0.02).
#[test]
fn f32_dam_break_front_follows_f64_within_a_spacing() {
    let [(s64, d64), (s32, d32)] = run_both("dam_break_2d", &["dp=0.05", "t_end=0.8"]);
    let (mean, max) = crate::dam_break::front_error(&d32, &s32);
    assert!(
        mean < crate::dam_break::MEAN_TOL && max < crate::dam_break::MAX_TOL,
        "f32: mean |ΔZ| {mean}, max {max}"
    );
    let (f64_mean, _) = crate::dam_break::front_error(&d64, &s64);
    let (a, b) = (
        read_csv(d64.join("front.csv")).unwrap(),
        read_csv(d32.join("front.csv")).unwrap(),
    );
    let (ta, tb) = (a.column("t").unwrap(), b.column("t").unwrap());
    let (xa, xb) = (a.column("front").unwrap(), b.column("front").unwrap());
    assert_eq!(ta.len(), tb.len(), "the same observation times");
    let dp = 0.05;
    let worst = xa
        .iter()
        .zip(xb)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "dam break f32: mean |ΔZ| {mean:.4} (f64 {f64_mean:.4}), fronts {worst:.4} m apart at most"
    );
    assert!(worst <= dp, "f32 and f64 fronts {worst} m apart");
}

/// The shipped tank's models (δ-SPH on mDBC walls, MLS correction) at dp = H/18 to t = 5 s:
/// the f32 floor pressure follows the f64 one within the random-walk bound of the header at
/// every observation (measured 0.14 Pa; the bound is about 1 Pa, 0.1 % of ρ0 g H).
#[test]
fn f32_hydrostatic_floor_pressure_follows_f64() {
    let sets = ["dp=0.05", "t_end=5", "output.observe_interval=0.1"];
    let [(s64, d64), (s32, d32)] = run_both("hydrostatic_2d", &sets);
    let scene = Scene::load("hydrostatic_2d", &sets.map(String::from)).unwrap();
    let (a, b) = (
        read_csv(d64.join("hydrostatic.csv")).unwrap(),
        read_csv(d32.join("hydrostatic.csv")).unwrap(),
    );
    let (pa, pb) = (a.column("p_bottom").unwrap(), b.column("p_bottom").unwrap());
    assert_eq!(pa.len(), pb.len(), "the same observation times");
    let worst = pa
        .iter()
        .zip(pb)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let bound = pressure_rounding(&scene, s64.steps.max(s32.steps));
    eprintln!("hydrostatic f32: floor pressures {worst:.3} Pa apart at most (bound {bound:.3})");
    assert!(
        worst <= bound,
        "floor pressures {worst} Pa apart, bound {bound} Pa"
    );
}

/// Taylor–Green with `--set scheme=wcsph` (its `[per_scheme.wcsph]` table) at nx = 25, t = 1:
/// the L1 speed error and the decay-rate error of f32 are those of f64 within the header's
/// bound taken relative to the dynamic pressure ρ0 U²: 3 (c0/U)² ε32 √N (measured: L1 0.0429
/// and 0.0428, rate errors −2.03 % and −2.09 %).
#[test]
fn f32_taylor_green_decays_like_f64() {
    let sets = ["dp=0.04", "scheme=wcsph"];
    let [(s64, d64), (s32, d32)] = run_both("taylor_green_2d", &sets);
    let scene = Scene::load("taylor_green_2d", &sets.map(String::from)).unwrap();
    let decay = |d: &PathBuf| {
        let c = read_csv(d.join("decay.csv")).unwrap();
        let (t, u, l1) = (
            c.column("t").unwrap(),
            c.column("max_speed").unwrap(),
            c.column("l1").unwrap(),
        );
        let rate = crate::taylor_green::decay_rate_error(&t, &u);
        (*l1.last().unwrap(), rate)
    };
    let ((l64, r64), (l32, r32)) = (decay(&d64), decay(&d32));
    // U = 1: the dynamic pressure is ρ0
    let bound = pressure_rounding(&scene, s64.steps.max(s32.steps)) / scene.physics.rho0;
    eprintln!(
        "Taylor–Green f32: L1 {l32:.5} (f64 {l64:.5}), rate error {r32:+.4} (f64 {r64:+.4}), \
         bound {bound:.1e}"
    );
    assert!((l32 - l64).abs() <= bound, "L1 {l32} against {l64}");
    assert!((r32 - r64).abs() <= bound, "rate error {r32} against {r64}");
}

/// The dam break moved 1e4 m along x.
const FAR: [&str; 4] = [
    "tank.min=[10000.0,0.0]",
    "tank.max=[10005.0,3.0]",
    "fluid[0].min=[10000.0,0.0]",
    "fluid[0].max=[10001.0,2.0]",
];

/// What f32 refuses, before the run: the Riemann schemes (f64 only, to keep the build to two
/// more solvers), and a scene so far from the origin that f32 positions would round by more
/// than 1e-4 dp a step (docs/stability.md: at 1e4 m an f32 coordinate moves in steps of
/// 0.01 dp).
#[test]
fn f32_refuses_riemann_schemes_and_far_scenes_by_key() {
    for (scene, sets, expect) in [
        (
            "dam_break_2d",
            vec!["scheme=rsph", "precision=f32"],
            "--set precision=f64",
        ),
        (
            "dam_break_2d",
            [FAR.as_slice(), &["precision=f32"]].concat(),
            "nearer the origin",
        ),
    ] {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let err = Scene::load(scene, &sets)
            .and_then(|s| s.validate().map(|_| s))
            .unwrap_err()
            .to_string();
        assert!(err.contains("precision") && err.contains(expect), "{err}");
    }
    // the same far scene in f64 is accepted
    let far: Vec<String> = FAR.map(String::from).to_vec();
    assert!(Scene::load("dam_break_2d", &far).is_ok_and(|s| s.validate().is_ok()));
}
