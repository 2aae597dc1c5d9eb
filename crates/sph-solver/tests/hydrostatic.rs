//! The hydrostatic tank of Adami, Hu & Adams (2012) with DBC and mDBC walls, δ-SPH (Molteni,
//! Fourtakas) and the Riemann schemes: data/reference/hydrostatic_tank_adami2012.csv gives
//! p = ρ0 g (H − y), 900 Pa at the floor.

use sph_io::{read_csv, read_csv_str, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};

const REF: &str = include_str!("../../../data/reference/hydrostatic_tank_adami2012.csv");

/// Run the tank on DBC walls at dp = 0.05, h = 1.3 dp, to t = 3 s, with `extra` settings and
/// apply the checks below (the shipped scene, mDBC with MLS, is the long test further down).
fn check_tank(name: &str, extra: &[&str]) {
    let dir = crate::fresh_dir(&format!("hydro_{name}"));
    let mut sets: Vec<String> = [
        "dp=0.05",
        "t_end=3",
        "boundary=dbc",
        "physics.h_over_dp=1.3",
        "physics.kernel_correction=none",
        "output.frame_interval=0",
    ]
    .map(String::from)
    .to_vec();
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

/// Long run (20 sqrt(H/g) = 19 s, the scene's t_end) of the tank at `dp` with `extra`
/// settings over the scene's (h = 1.5 dp): (max |p_bottom − ρ0 g H| over t ≥ 5 s, largest
/// level change relative to t = 5 s). Settling: the gravity ramp ends at t = 1 s and the
/// column rings at 4H/c0 = 0.38 s; by 5 s that ringing has decayed.
fn long_tank(name: &str, dp: f64, extra: &[&str]) -> (f64, f64) {
    let dir = crate::fresh_dir(&format!("hydro_long_{name}"));
    let t_end = 20.0 * (0.9f64 / 1.0).sqrt();
    let mut sets: Vec<String> = vec![
        format!("dp={dp}"),
        "output.frame_interval=0".into(),
        "output.observe_interval=0.1".into(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scene = Scene::load("hydrostatic_2d", &sets).unwrap();
    assert!(
        (scene.t_end - t_end).abs() < 0.01,
        "the scene runs 20 sqrt(H/g)"
    );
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

/// The shipped scene (δ-SPH/Fourtakas on mDBC walls, MLS kernel correction, h = 1.5 dp,
/// dp = H/36) over 20 sqrt(H/g): issue 16's targets, the floor pressure within 0.5 % of
/// ρ0 g H = 900 Pa after settling and the free surface moving less than 0.05 dp.
///
/// Why each part: in equilibrium the discrete pressure force balances gravity only up to the
/// lattice moment Σ_j V_j y_ji² F(r_ij) of the kernel, 0.974 for Wendland C2 at h = 1.3 dp and
/// 0.997 at 1.5 dp (computed from the kernel on the square lattice), so at 1.3 dp the column
/// needs a 2.7 % steeper pressure gradient whatever the wall model (measured: +3 %); MLS
/// (L_i M_i = I) removes what is left of it, and mDBC puts the wall where the wall is, where DBC
/// leaves an offset of up to ρ0 g h (the DBC checks above).
#[test]
fn the_shipped_tank_holds_the_floor_pressure_within_half_a_percent() {
    let (dp_max, drift) = long_tank("shipped", 0.025, &[]);
    assert!(dp_max <= 0.005 * 900.0, "p_bottom off by {dp_max} Pa");
    assert!(drift < 0.05, "level drift {drift} dp");
}

/// The level rise the lecture warns about ("δ-SPH: Molteni & Colagrossi"): Molteni's diffusion
/// term is not zero for the hydrostatic density gradient, so it carries mass upwards and the
/// surface rises; Fourtakas' term subtracts the hydrostatic part and the level holds. mDBC,
/// whose walls take the extrapolated fluid density instead of their own, halves the rise
/// (measured at dp = H/18: 0.11 dp with DBC, 0.063 dp with mDBC): below a tenth of a spacing,
/// though not zero. All three without kernel correction.
#[test]
fn molteni_raises_the_level_and_fourtakas_does_not() {
    let dp = 0.05;
    let dbc = ["boundary=dbc", "physics.kernel_correction=none"];
    let (_, molteni) = long_tank(
        "dbc_molteni",
        dp,
        &[&dbc[..], &["physics.diffusion=molteni"]].concat(),
    );
    let (_, fourtakas) = long_tank(
        "dbc_fourtakas",
        dp,
        &[&dbc[..], &["physics.diffusion=fourtakas"]].concat(),
    );
    let (_, mdbc_molteni) = long_tank(
        "mdbc_molteni",
        dp,
        &[
            "physics.diffusion=molteni",
            "physics.kernel_correction=none",
        ],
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
