//! The hydrostatic tank of Adami, Hu & Adams (2012) with DBC and mDBC walls, δ-SPH (Molteni,
//! Fourtakas) and the Riemann schemes: data/reference/hydrostatic_tank_adami2012.csv gives
//! p = ρ0 g (H − y), 900 Pa at the floor.

use sph_io::{read_csv, read_csv_str, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};

const REF: &str = include_str!("../../../data/reference/hydrostatic_tank_adami2012.csv");

/// Run the tank at dp = 0.05 with `extra` settings and apply the checks below.
fn check_tank(name: &str, extra: &[&str]) {
    let dir = std::env::temp_dir().join(format!("sph_hydro_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut sets: Vec<String> = vec!["dp=0.05".into(), "output.frame_interval=0".into()];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scene = Scene::load("hydrostatic_2d", &sets).unwrap();
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{name}: {:?}", s.error);
    let reference = read_csv_str(REF).unwrap();
    let p_floor = reference.column("p_exact").unwrap()[0];
    assert_eq!(p_floor, 900.0);
    let (rho0, g, depth, h) = (1000.0, 1.0, 0.9, scene.h());
    let t = read_csv(dir.join("hydrostatic.csv")).unwrap();
    let (time, p, level, ke) = (
        t.column("t").unwrap(),
        t.column("p_bottom").unwrap(),
        t.column("level").unwrap(),
        t.column("kinetic_energy").unwrap(),
    );
    let mass = rho0 * 2.0 * depth;
    for k in 0..time.len() {
        if time[k] < 2.0 {
            continue; // gravity ramps up over 1 s, then the column settles
        }
        // DBC puts the effective wall somewhere within one smoothing length of the wall
        // particles, which moves the floor pressure by up to ρ0 g h.
        assert!(
            (p[k] - p_floor).abs() <= rho0 * g * h,
            "{name}: t = {}: p_bottom = {}",
            time[k],
            p[k]
        );
        // free surface: no drift beyond one particle spacing
        assert!(
            (level[k] - depth).abs() <= scene.dp,
            "{name}: t = {}: level {}",
            time[k],
            level[k]
        );
        // spurious currents below 0.1 % of the column's potential energy ½ M g H
        assert!(
            ke[k] <= 1e-3 * 0.5 * mass * g * depth,
            "{name}: t = {}: E_kin = {}",
            time[k],
            ke[k]
        );
    }
}

#[test]
fn bottom_pressure_level_and_rest_after_settling() {
    check_tank("delta_sph", &[]);
}

/// R-SPH and R-ALE-SPH in the same tank with the same checks. The tank needs its acoustic mode
/// damped: the gravity ramp sets the column ringing at the quarter-wave period 4H/c0 = 0.38 s.
/// WCSPH/δ-SPH damp it with α = 0.1 and density diffusion; the Riemann schemes take no
/// artificial viscosity, so they run with the full dissipation ρc̄(u_L − u_R)/2 of the
/// linearised solver (HLLC gives the same in this subsonic case). The low-dissipation limiter
/// of Zhang, Hu & Adams (2017) scales it by β ∝ (u_L − u_R)/c̄, which leaves a ±65 Pa ringing
/// at t = 2–3 s (measured; docs/accuracy.md), so it is not the model for a tank at rest.
#[test]
fn riemann_schemes_hold_the_tank_like_wcsph() {
    for scheme in ["rsph", "rale-sph"] {
        check_tank(
            scheme,
            &[
                &format!("scheme={scheme}"),
                "physics.riemann=linearised",
                "physics.viscosity=none",
                "physics.diffusion=none",
                "time.integrator=symplectic",
            ],
        );
    }
}

/// Long run (20 sqrt(H/g) = 19 s) of the tank at `dp` and h = 1.5 dp: (max |p_bottom − ρ0 g H|
/// over t ≥ 5 s, largest level change relative to t = 5 s). Settling: the gravity ramp ends at
/// t = 1 s and the column rings at 4H/c0 = 0.38 s; by 5 s that ringing has decayed.
fn long_tank(name: &str, dp: f64, extra: &[&str]) -> (f64, f64) {
    let dir = std::env::temp_dir().join(format!("sph_hydro_long_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let t_end = 20.0 * (0.9f64 / 1.0).sqrt();
    let mut sets: Vec<String> = vec![
        format!("dp={dp}"),
        "physics.h_over_dp=1.5".into(),
        format!("t_end={t_end}"),
        "output.frame_interval=0".into(),
        "output.observe_interval=0.1".into(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scene = Scene::load("hydrostatic_2d", &sets).unwrap();
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{name}: {:?}", s.error);
    let t = read_csv(dir.join("hydrostatic.csv")).unwrap();
    let (time, p, level) = (
        t.column("t").unwrap(),
        t.column("p_bottom").unwrap(),
        t.column("level").unwrap(),
    );
    let p_floor = read_csv_str(REF).unwrap().column("p_exact").unwrap()[0];
    let k0 = time.iter().position(|&t| t >= 5.0).unwrap();
    assert!(
        time.last().unwrap() > &(t_end - 0.2),
        "{name}: ran to the end"
    );
    let dp_max = p[k0..]
        .iter()
        .map(|p| (p - p_floor).abs())
        .fold(0.0, f64::max);
    let drift = level[k0..]
        .iter()
        .map(|l| (l - level[k0]).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "{name}: max |p_bottom − 900| = {dp_max:.2} Pa, level drift {:.3} dp",
        drift / dp
    );
    (dp_max, drift / dp)
}

/// mDBC (issue 5): the floor pressure within 1 % of ρ0 g H = 900 Pa after settling, and the
/// free surface within 0.1 dp over 20 sqrt(H/g), at dp = H/36 with δ-SPH (Fourtakas).
///
/// Why h = 1.5 dp: in equilibrium the discrete pressure force balances gravity only up to the
/// lattice moment Σ_j V_j y_ji² F(r_ij) of the kernel, 0.974 for Wendland C2 at h = 1.3 dp and
/// 0.997 at 1.5 dp (computed from the kernel on the square lattice), so at 1.3 dp the column
/// needs a 2.7 % steeper pressure gradient whatever the wall model (measured: +3 %).
#[test]
fn mdbc_holds_the_floor_pressure_within_one_percent() {
    let (dp_max, drift) = long_tank("mdbc", 0.025, &["boundary=mdbc"]);
    assert!(dp_max <= 0.01 * 900.0, "p_bottom off by {dp_max} Pa");
    assert!(drift < 0.1, "level drift {drift} dp");
}

/// The level rise the lecture warns about ("δ-SPH: Molteni & Colagrossi"): Molteni's diffusion
/// term is not zero for the hydrostatic density gradient, so it carries mass upwards and the
/// surface rises; Fourtakas' term subtracts the hydrostatic part and the level holds. mDBC,
/// whose walls take the extrapolated fluid density instead of their own, halves the rise
/// (measured at dp = H/18: 0.11 dp with DBC, 0.063 dp with mDBC): below the 0.1 dp drift bound
/// of the mDBC test above, though not zero.
#[test]
fn molteni_raises_the_level_and_fourtakas_does_not() {
    let dp = 0.05;
    let (_, molteni) = long_tank("dbc_molteni", dp, &["physics.diffusion=molteni"]);
    let (_, fourtakas) = long_tank("dbc_fourtakas", dp, &["physics.diffusion=fourtakas"]);
    let (_, mdbc_molteni) = long_tank(
        "mdbc_molteni",
        dp,
        &["physics.diffusion=molteni", "boundary=mdbc"],
    );
    assert!(molteni > 0.1, "Molteni: level rose only {molteni} dp");
    assert!(fourtakas < 0.1, "Fourtakas: level drift {fourtakas} dp");
    assert!(
        mdbc_molteni < molteni,
        "mDBC + Molteni {mdbc_molteni} dp against DBC + Molteni {molteni} dp"
    );
    assert!(
        mdbc_molteni < 0.1,
        "mDBC + Molteni: level drift {mdbc_molteni} dp"
    );
}
