//! R-SPH and R-ALE-SPH on the free-surface scenes with walls: the dam break and the
//! hydrostatic tank run to completion, the column collapses, and mass is conserved: exactly for
//! R-SPH (particle masses are constant) and to round-off for R-ALE-SPH, whose particles exchange
//! mass pairwise (antisymmetric fluxes, impermeable walls). Their accuracy against Martin &
//! Moyce is not yet that of WCSPH (see the closing notes of issue 6), so the front check of
//! `dam_break.rs` is not applied here.

use sph_io::{read_csv, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};

fn run(scene: &str, scheme: &str, sets: &[&str]) -> (sph_io::Summary, std::path::PathBuf) {
    let mut all: Vec<String> = vec![
        format!("scheme={scheme}"),
        "physics.viscosity=none".into(),
        "physics.diffusion=none".into(),
        "time.integrator=symplectic".into(),
        "output.frame_interval=0".into(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    let sc = Scene::load(scene, &all).unwrap();
    let dir = std::env::temp_dir().join(format!(
        "sph_riemann_{scene}_{scheme}_{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    let mut opts = RunOptions::new(&dir);
    opts.write_frames = false;
    let s = run_scene(&sc, opts).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{scheme}: {:?}", s.error);
    assert_eq!(s.scheme, scheme);
    (s, dir)
}

#[test]
fn riemann_schemes_run_the_dam_break_and_conserve_mass() {
    for scheme in ["rsph", "rale-sph"] {
        let (s, dir) = run("dam_break_2d", scheme, &["dp=0.05", "t_end=0.3"]);
        // R-SPH: masses never change; R-ALE-SPH: Σ m changes only by round-off of the pair
        // exchanges, a few ulp per step relative to the total (f64 ε = 2.2e-16, ~3e3 steps)
        let bound = if scheme == "rsph" { 0.0 } else { 1e-11 };
        assert!(
            s.mass_error.abs() <= bound,
            "{scheme}: mass error {}",
            s.mass_error
        );
        // the column collapses: by t = 0.3 s (T = 0.74) the front has left the column (Z > 1.1)
        // but not outrun Ritter's inviscid shallow-water front, x = a + 2 sqrt(g H) t
        // (a = 1 m, H = 2 m), the fastest a dam-break front can move
        let front = read_csv(dir.join("front.csv")).unwrap();
        let z = *front.column("front").unwrap().last().unwrap();
        let ritter = 1.0 + 2.0 * (9.81_f64 * 2.0).sqrt() * 0.3;
        assert!(z > 1.1 && z < ritter, "{scheme}: front at {z}");
    }
}
