//! The hydrostatic tank of Adami, Hu & Adams (2012) with DBC walls and δ-SPH (Fourtakas):
//! data/reference/hydrostatic_tank_adami2012.csv gives p = ρ0 g (H − y), 900 Pa at the floor.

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
