//! The hydrostatic tank of Adami, Hu & Adams (2012) with DBC walls and δ-SPH (Fourtakas):
//! data/reference/hydrostatic_tank_adami2012.csv gives p = ρ0 g (H − y), 900 Pa at the floor.

use sph_io::{read_csv, read_csv_str, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};

const REF: &str = include_str!("../../../data/reference/hydrostatic_tank_adami2012.csv");

#[test]
fn bottom_pressure_level_and_rest_after_settling() {
    let dir = std::env::temp_dir().join(format!("sph_hydro_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = Scene::load(
        "hydrostatic_2d",
        &["dp=0.05".into(), "output.frame_interval=0".into()],
    )
    .unwrap();
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{:?}", s.error);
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
            "t = {}: p_bottom = {}",
            time[k],
            p[k]
        );
        // free surface: no drift beyond one particle spacing
        assert!(
            (level[k] - depth).abs() <= scene.dp,
            "t = {}: level {}",
            time[k],
            level[k]
        );
        // spurious currents below 0.1 % of the column's potential energy ½ M g H
        assert!(
            ke[k] <= 1e-3 * 0.5 * mass * g * depth,
            "t = {}: E_kin = {}",
            time[k],
            ke[k]
        );
    }
}
