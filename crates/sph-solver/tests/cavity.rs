//! The lid-driven cavity at Re = 100 against Ghia, Ghia & Shin (1982): u on the vertical centre
//! line and v on the horizontal one (data/reference/ghia_1982_re100_{u,v}.csv), compared by
//! `sph_io::compare::ghia_error`, the comparison the accuracy benchmark uses too.

use sph_io::compare::{ghia_error, CavityError};
use sph_io::{read_csv, read_csv_str, RunStatus, Summary};
use sph_solver::{run_scene, RunOptions, Scene};

const GHIA_U: &str = include_str!("../../../data/reference/ghia_1982_re100_u.csv");
const GHIA_V: &str = include_str!("../../../data/reference/ghia_1982_re100_v.csv");

/// Run the cavity at `n` particles across, to `t_end`, with the lid at speed `lid` and the
/// scene settings `extra`; the errors against Ghia in units of U = 1 (the Ghia profiles scaled
/// by the scene's lid speed 1). Also returns the relative change of the kinetic energy over the
/// last time unit L/U and the largest fluid speed of the run.
fn cavity(
    name: &str,
    n: u32,
    t_end: f64,
    lid: f64,
    extra: &[&str],
) -> (CavityError, f64, f64, Summary) {
    let dp = 1.0 / n as f64;
    let mut sets = vec![
        format!("dp={dp}"),
        format!("t_end={t_end}"),
        "output.frame_interval=0".into(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let mut scene = Scene::load("lid_driven_cavity_2d", &sets).unwrap();
    scene.rebuild_cavity_walls(3);
    for v in scene.wall.iter_mut().filter_map(|w| w.velocity.as_mut()) {
        v[0] = lid;
    }
    scene.validate().unwrap();
    let dir = crate::fresh_dir(&format!("cavity_{name}"));
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{name}: {:?}", s.error);
    assert_eq!(s.fluid_particles, (n * n) as usize);
    let e = ghia_error(
        &read_csv(dir.join("centerline_u.csv")).unwrap(),
        &read_csv(dir.join("centerline_v.csv")).unwrap(),
        &read_csv_str(GHIA_U).unwrap(),
        &read_csv_str(GHIA_V).unwrap(),
        1.0,
    )
    .unwrap();
    // every interior Ghia point is compared (the two on the walls of each line are imposed)
    assert_eq!((e.u.points, e.v.points), (15, 15), "{name}");
    let decay = read_csv(dir.join("decay.csv")).unwrap();
    let (t, ke) = (
        decay.column("t").unwrap(),
        decay.column("kinetic_energy").unwrap(),
    );
    let max_speed = decay
        .column("max_speed")
        .unwrap()
        .iter()
        .fold(0.0, |a: f64, &b| a.max(b));
    let last = *ke.last().unwrap();
    let k1 = t.iter().position(|&t| t >= t_end - 1.0 - 1e-9).unwrap();
    let change = if last > 0.0 {
        (last - ke[k1]).abs() / last
    } else {
        0.0
    };
    eprintln!(
        "{name}: n = {n}, t = {t_end}: u max {:.4} rms {:.4}, v max {:.4} rms {:.4}; \
         E_kin(t_end) = {last:.5} (change over the last L/U {change:.4}), max speed \
         {max_speed:.3}; {} steps, {:.1} s, {:.3e} particle-steps/s",
        e.u.max, e.u.rms, e.v.max, e.v.rms, s.steps, s.wall_seconds, s.particle_steps_per_second
    );
    (e, change, max_speed, s)
}

// Tolerances, in units of the lid speed U, at L/25.
//
// The shipped model (R-ALE-SPH on a fixed lattice, MUSCL states, Wendland C2 at h = 1.3 dp, mDBC
// walls, the lid over the whole top) to the scene's t = 10: issue 16's target is a max error of
// 0.010 at L/50; a scheme of first order or better has at most twice that at L/25, 0.020.
// Measured (docs/accuracy.md, "Lid-driven cavity"): u, v max 0.0198, 0.0188 at L/25 and 0.0083,
// 0.0052 at L/50 (orders 1.3 and 1.9). Eulerian particles carry no particle noise: the snapshots
// at t = 9, 10 and 12 differ by under 0.002.
const MAX_TOL: f64 = 0.020;
// The transport-velocity set-up of the Lagrangian schemes (`--set scheme=wcsph`: summation
// density, the quintic spline at h = dp) at t = 5 (u, v RMS; u, v max): L/25: 0.030, 0.021;
// 0.042, 0.058. L/50: 0.010, 0.012; 0.024, 0.025. At L/25 the errors of successive snapshots
// spread by ±0.01 in RMS and ±0.03 in max (particle noise: 25 particles across; measured on the
// δ-SPH scene before). The tolerances are the largest values measured (RMS 0.030, max 0.058)
// rounded up by that spread. The δ-SPH scene before (Molteni, shifting A = 2, Wendland C2 at
// h = 1.3 dp: RMS 0.069, 0.068; max 0.102, 0.119 at L/25) fails them.
const LAGRANGIAN_RMS_TOL: f64 = 0.04;
const LAGRANGIAN_MAX_TOL: f64 = 0.09;
// Steady state: over the last L/U the kinetic energy changes by 0.1 % for the shipped model at
// L/25 to t = 10 and by 1.1 % for the Lagrangian set-up at L/25 to t = 5 (3.6 % at L/50, where
// it rises by 9.6 % over 2 ≤ t ≤ 3 while the vortex still spins up). 5 % admits the steady
// state's noise and rejects a run stopped during the spin-up.
const STEADY_TOL: f64 = 0.05;

#[test]
fn centre_lines_match_ghia_and_a_lid_at_rest_does_not() {
    let (e, change, _, s) = cavity("lid", 25, 10.0, 1.0, &[]);
    assert_eq!(s.scheme, "rale-sph");
    assert!(change < STEADY_TOL, "not steady: E_kin changes by {change}");
    assert!(
        e.u.max <= MAX_TOL && e.v.max <= MAX_TOL,
        "max errors u {} v {}",
        e.u.max,
        e.v.max
    );
    // the Lagrangian schemes' set-up
    let (e, change, _, _) = cavity("lid_wcsph", 25, 5.0, 1.0, &["scheme=wcsph"]);
    assert!(
        change < STEADY_TOL,
        "wcsph: not steady: E_kin changes by {change}"
    );
    assert!(
        e.u.rms < LAGRANGIAN_RMS_TOL && e.v.rms < LAGRANGIAN_RMS_TOL,
        "wcsph: RMS errors u {} v {}",
        e.u.rms,
        e.v.rms
    );
    assert!(
        e.u.max < LAGRANGIAN_MAX_TOL && e.v.max < LAGRANGIAN_MAX_TOL,
        "wcsph: max errors u {} v {}",
        e.u.max,
        e.v.max
    );
    // The same comparison fails for fluid at rest (a lid at rest leaves the fluid still), on
    // each line on its own.
    let (rest, _, _, _) = cavity("rest", 25, 0.5, 0.0, &[]);
    for (line, p) in [("u", &rest.u), ("v", &rest.v)] {
        assert!(
            p.rms > LAGRANGIAN_RMS_TOL && p.max > LAGRANGIAN_MAX_TOL,
            "{line}: a cavity at rest must not match Ghia: {p:?}"
        );
    }
}

/// The Reynolds number the SPH literature also runs this cavity at (Adami, Hu & Adams 2013:
/// Re = 100, 1000, 10000): ν = 0.001 at L/25 to t = 5. The run completes (with DBC walls it
/// stops: a wall particle reaches 2 ρ0), and no fluid moves faster than the lid. In Ghia's
/// Re = 1000 solution the speed is largest on the lid itself (interior values up to 0.66 U just
/// below it, `data/reference/ghia_1982_re1000_u.csv`), so a speed above U is a spurious corner
/// jet: the transport-velocity set-up reaches 2.9 U at L/50. At L/25 none of the set-ups tried
/// does (0.69 U shipped, 0.81 U WCSPH, 0.77 U R-ALE-SPH with the shifted transport); the
/// shipped model measures 0.85 U at L/50 to t = 40 (docs/accuracy.md).
#[test]
fn a_lower_viscosity_runs_without_outpacing_the_lid() {
    let (_, _, max_speed, s) = cavity("re1000", 25, 5.0, 1.0, &["physics.nu=0.001"]);
    assert_eq!(s.scheme, "rale-sph");
    assert!(max_speed <= 1.0, "Re 1000: fluid at {max_speed} U");
}
