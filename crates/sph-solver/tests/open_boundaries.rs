//! The open channel (`channel_inlet_outlet_2d`): a velocity inlet and a pressure outlet
//! (`sph_boundary::OpenBoundary`). At steady state the outflow matches the prescribed inflow
//! ρ0 U H, the particle count stays level, and the developed profile is plane Poiseuille flow
//! with the inlet's flux, u(y) = 6 U y (H − y) / H².

use sph_io::{read_csv, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};

const H: f64 = 1.0;
const U: f64 = 1.0;
const RHO0: f64 = 1000.0;

fn run(extra: &[&str]) -> (std::path::PathBuf, sph_io::Summary, Scene) {
    let tag = extra.join("_").replace(['=', '.', '"', '[', ']', ','], "-");
    let dir = crate::fresh_dir(&format!("open_{tag}"));
    let mut sets = vec!["output.frame_interval=0".to_string()];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scene = Scene::load("channel_inlet_outlet_2d", &sets).unwrap();
    let summary = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    (dir, summary, scene)
}

#[test]
fn channel_fluxes_balance_and_the_profile_is_poiseuille() {
    let (dir, summary, scene) = run(&[]);
    assert_eq!(summary.status, RunStatus::Completed, "{:?}", summary.error);
    let dp = scene.dp;
    let mass = RHO0 * dp * dp;
    let n0 = (3.0 * H / dp).round() * (H / dp).round();

    // Mass accounting: the fluid mass at the end is the initial one plus what the inlet created
    // minus what the outlet took, to round-off (each conversion moves one particle's mass).
    assert!(
        summary.mass_error < 1e-12,
        "mass balance {}",
        summary.mass_error
    );

    let flux = read_csv(dir.join("flux.csv")).unwrap();
    let (t, fin, fout, count) = (
        flux.column("t").unwrap(),
        flux.column("inflow").unwrap(),
        flux.column("outflow").unwrap(),
        flux.column("fluid_particles").unwrap(),
    );
    // Steady state from t = 3 s: three viscous times H²/(π² ν) ≈ 1 s after the start, and a
    // flow-through time L/U = 3 s.
    let window: Vec<usize> = (0..t.len()).filter(|&k| t[k] > 3.0 + 1e-9).collect();
    assert!(window.len() > 20);
    let span = t[*window.last().unwrap()] - t[window[0] - 1];
    let mean = |v: &[f64]| window.iter().map(|&k| v[k]).sum::<f64>() / window.len() as f64;
    let q = RHO0 * U * H;
    // The inlet buffer is a rigid lattice moving at U: its flux is ρ0 U H up to one column of
    // H/dp particles per averaging window.
    let column = (H / dp) * mass / span;
    assert!(
        (mean(&fin) - q).abs() <= column,
        "inflow {} against ρ0 U H = {q}",
        mean(&fin)
    );
    // The outflow may differ from the inflow by the change of the mass stored in the channel:
    // at most the weakly compressible density range Δp/c0² (the pressure drop 12 ρ0 ν U L/H² of
    // Poiseuille flow, 0.9 % of ρ0 c0²) over the channel's mass, plus one column crossing the
    // outlet interface, per window.
    let c0 = scene.c0();
    let dp_drop = 12.0 * RHO0 * scene.physics.nu * U * 3.0 * H / (H * H);
    let stored = dp_drop / (c0 * c0) * 3.0 * H * H;
    let tol = column + stored / span;
    let out = mean(&fout);
    assert!(
        (out - q).abs() <= tol,
        "outflow {out} against inflow {q} (tolerance {tol})"
    );
    // The particle count stays within the same bounds of its initial value.
    let band = (H / dp) + dp_drop / (RHO0 * c0 * c0) * n0;
    for &k in &window {
        assert!(
            (count[k] - n0).abs() <= band,
            "fluid particles {} at t = {} (initial {n0}, band {band})",
            count[k],
            t[k]
        );
    }

    // Developed profile over 2 H ≤ x ≤ 2.6 H, downstream of the entrance length 0.84 H at
    // Re = 10 (Durst et al. 2005): within dp/H of u_max, the first-order wall error of the
    // Poiseuille and Couette tests (tests/channels.rs).
    let prof = read_csv(dir.join("profile.csv")).unwrap();
    let (pt, py, pu) = (
        prof.column("t").unwrap(),
        prof.column("y").unwrap(),
        prof.column("u").unwrap(),
    );
    let t_last = pt.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let u_max = 1.5 * U;
    let mut worst: f64 = 0.0;
    let mut layers = 0;
    for k in 0..pt.len() {
        if (pt[k] - t_last).abs() < 1e-12 {
            let exact = 6.0 * U * py[k] * (H - py[k]) / (H * H);
            worst = worst.max((pu[k] - exact).abs() / u_max);
            layers += 1;
        }
    }
    assert_eq!(layers, (H / dp).round() as usize);
    assert!(worst < dp / H, "max |u − u_Poiseuille| / u_max = {worst}");
    println!(
        "open channel dp = {dp}: inflow {:.2}, outflow {out:.2} (tolerance {tol:.2}), profile error {worst:.4}",
        mean(&fin)
    );
}

const SCENE: &str = include_str!("../../../scenes/channel_inlet_outlet_2d.toml");

#[test]
fn a_water_level_caps_the_inflow() {
    // Free-surface inflow control: with the inlet's water level at H/2 no buffer particle
    // exists above it, so the inflow is ρ0 U H/2 (up to one buffer column per window) where the
    // full inlet gives ρ0 U H.
    let text = SCENE.replace(
        "pressure = \"extrapolated\"",
        "pressure = \"extrapolated\"\nwater_level = 0.5",
    );
    assert_ne!(text, SCENE);
    let dir = crate::fresh_dir("open_level");
    let scene = Scene::parse(
        &text,
        &["t_end=0.5".into(), "output.frame_interval=0".into()],
    )
    .unwrap();
    let summary = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(summary.status, RunStatus::Completed, "{:?}", summary.error);
    let flux = read_csv(dir.join("flux.csv")).unwrap();
    let fin = flux.column("inflow").unwrap();
    let t = flux.column("t").unwrap();
    let span = t[t.len() - 1];
    let mean = fin.iter().sum::<f64>() / fin.len() as f64;
    let dp = scene.dp;
    let column = (0.5 * H / dp) * RHO0 * dp * dp / span;
    assert!(
        (mean - RHO0 * U * 0.5 * H).abs() <= column,
        "inflow {mean} against ρ0 U H/2 = {}",
        RHO0 * U * 0.5 * H
    );
}

#[test]
fn bad_open_boundaries_name_the_field() {
    let err = |from: &str, to: &str| {
        let text = SCENE.replacen(from, to, 1);
        assert_ne!(text, SCENE, "{from}");
        Scene::parse(&text, &[]).unwrap_err().to_string()
    };
    // a buffer thinner than the kernel support (2.6 dp = 0.13 m)
    let e = err("min = [-0.2, 0.0]", "min = [-0.1, 0.0]");
    assert!(e.contains("inlet[0].min") && e.contains("support"), "{e}");
    let e = err("velocity = [1.0, 0.0]\npressure", "pressure");
    assert!(e.contains("inlet[0].velocity"), "{e}");
    let e = err("normal = [1.0, 0.0]", "normal = [0.6, 0.8]");
    assert!(e.contains("inlet[0].normal"), "{e}");
    let e = err("pressure = 0.0", "pressure = \"hydrostatic\"");
    assert!(
        e.contains("outlet[0].pressure") && e.contains("water_level"),
        "{e}"
    );
    let e = err("pressure = 0.0", "pressure = \"fixed\"");
    assert!(e.contains("outlet[0].pressure"), "{e}");
    // a fluid block reaching into a buffer is refused when the solver is assembled
    let text = SCENE.replacen(
        "min = [0.0, 0.0]\nmax = [3.0, 1.0]",
        "min = [0.0, 0.0]\nmax = [3.1, 1.0]",
        1,
    );
    assert_ne!(text, SCENE);
    let scene = Scene::parse(
        &text,
        &["t_end=0.01".into(), "output.frame_interval=0".into()],
    )
    .unwrap();
    let dir = crate::fresh_dir("open_bad");
    let e = run_scene(&scene, RunOptions::new(&dir))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("inlet/outlet") && e.contains("fluid particle"),
        "{e}"
    );
}
