//! The 2D dam break against Martin & Moyce (1952), and the 3D path.
//!
//! Reference: data/reference/martin_moyce_1952_n2_2_front.csv (Z = x/a against
//! T = t·sqrt(2g/a)). Time shift: the experiment lags simulations because the gate takes time to
//! lift (shared refdata README); as several codes do, the simulated front is compared at
//! T − 0.175, i.e. Z_sim(T − 0.175) against Z_exp(T).

use sph_core::ParticleKind;
use sph_io::compare::{front_error as front_error_of, MARTIN_MOYCE_SHIFT};
use sph_io::{kind_code, read_csv, read_csv_str, read_frame, read_pvd, Frame, RunStatus, Summary};
use sph_solver::{run_scene, RunOptions, Scene};
use std::path::PathBuf;

const MM: &str = include_str!("../../../data/reference/martin_moyce_1952_n2_2_front.csv");
const SHIFT: f64 = MARTIN_MOYCE_SHIFT;

fn out_dir(name: &str) -> PathBuf {
    crate::fresh_dir(&format!("solver_test_{name}"))
}

/// Mean and max |Z_sim(T − shift) − Z_exp(T)| over the experimental points after T = 0 (the
/// comparison lives in `sph_io::compare`, shared with the accuracy benchmark `sph-bench`).
pub(crate) fn front_error(dir: &std::path::Path, summary: &Summary) -> (f64, f64) {
    let a = summary.extra_f64("column_width").unwrap();
    let g = summary.extra_f64("gravity").unwrap();
    let sim = read_csv(dir.join("front.csv")).unwrap();
    let reference = read_csv_str(MM).unwrap();
    let e = front_error_of(&sim, &reference, a, g, SHIFT).unwrap();
    assert_eq!(e.points, 15, "every experimental point is covered");
    (e.mean, e.max)
}

/// Σ m and Σ m/ρ over the fluid particles of a frame.
fn fluid_mass_and_volume(f: &Frame) -> (f64, f64) {
    let (m, rho, kind) = (
        f.scalar("mass").unwrap(),
        f.scalar("density").unwrap(),
        f.scalar("kind").unwrap(),
    );
    (0..f.len())
        .filter(|&i| kind[i] == kind_code(ParticleKind::Fluid))
        .fold((0.0, 0.0), |(mass, vol), i| {
            (mass + m[i], vol + m[i] / rho[i])
        })
}

fn dam_break(name: &str, extra: &[&str]) -> (f64, f64, Summary) {
    // one frame at t = 0 and one at t_end, for the mass and volume checks
    let mut sets: Vec<String> = ["dp=0.05", "t_end=0.8", "output.frame_interval=0.8"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    sets.extend(extra.iter().map(|s| s.to_string()));
    let scene = Scene::load("dam_break_2d", &sets).unwrap();
    let dir = out_dir(name);
    let summary = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(summary.status, RunStatus::Completed, "{:?}", summary.error);
    assert_eq!(summary.fluid_particles, 800);
    assert_eq!(summary.extra_f64("column_height"), Some(2.0));
    let pvd = read_pvd(dir.join("frames.pvd")).unwrap();
    let last = pvd.last().unwrap();
    // the run stops at the first step reaching t_end, and writes its frame there
    assert!(
        last.time >= 0.8 - 1e-12 && pvd.len() == 2,
        "frames at {:?}",
        pvd.iter().map(|e| e.time).collect::<Vec<_>>()
    );
    let (mass, volume) = fluid_mass_and_volume(&read_frame(&last.file).unwrap());
    // The column a × H = 1 m × 2 m at rest density: the set-up gives each of the N = a H / dp²
    // = 800 particles the mass ρ0 dp², so Σ m = ρ0 a H = 2000 kg. WCSPH, δ-SPH and R-SPH never
    // change a particle's mass: Σ m(t_end) is that sum of 800 equal terms, exact to rounding
    // (800 additions, relative 800 ε = 2e-13). R-ALE-SPH particles exchange mass pairwise
    // (antisymmetric fluxes, impermeable walls), so Σ m changes only by the round-off of those
    // exchanges, a few ulp per step relative to the total (f64 ε = 2.2e-16, ~1e4 steps): 1e-11,
    // which summary.json's mass error (the same sum against t = 0) must also meet.
    let column_mass = 1000.0 * 1.0 * 2.0;
    let bound = if summary.scheme == "rale-sph" {
        1e-11
    } else {
        1e-12
    };
    assert!(
        (mass / column_mass - 1.0).abs() <= bound && summary.mass_error.abs() <= bound,
        "{name}: fluid mass {mass} kg against ρ0 a H = {column_mass} kg, mass error {}",
        summary.mass_error
    );
    // Volume Σ m/ρ: the flow is weakly compressible with c0 = 20 sqrt(g H), so densities stay
    // within Ma² of ρ0, Ma = U/c0 with the surge speed U ≤ 2 sqrt(g H) (Ritter's dam-break
    // front): |ρ − ρ0|/ρ0 ≲ (2/20)² = 1 %, and the fluid occupies a H = 2 m² within 1 %. A
    // continuity equation or density update with a wrong sign or factor drifts ρ, and the
    // volume, far beyond that.
    let column_area = 1.0 * 2.0;
    let dv = volume / column_area - 1.0;
    eprintln!("{name}: Σ m = {mass} kg, Σ m/ρ = {volume} m² ({dv:+.2e})");
    assert!(
        dv.abs() <= 0.01,
        "{name}: fluid volume {volume} m² at t_end, a H = {column_area} m² ({dv:+.3e})"
    );
    let (mean, max) = front_error(&dir, &summary);
    (mean, max, summary)
}

// Tolerances: the published Martin & Moyce front data differ between digitisations by up to
// 0.065 in Z (refdata README, cross-check 4), and at the test resolution dp = a/20 the front is
// resolved to one spacing, 0.05 in Z; their sum bounds the mean error, twice it the largest.
pub(crate) const MEAN_TOL: f64 = 0.065 + 0.05;
pub(crate) const MAX_TOL: f64 = 2.0 * (0.065 + 0.05);

#[test]
fn front_matches_martin_moyce_with_each_integrator() {
    for (name, extra) in [
        ("verlet", "time.integrator=verlet"),
        ("symplectic", "time.integrator=symplectic"),
        ("pc", "time.integrator=predictor-corrector"),
    ] {
        let (mean, max, s) = dam_break(name, &[extra]);
        eprintln!(
            "{name}: mean |ΔZ| = {mean:.4}, max {max:.4}, {} steps",
            s.steps
        );
        assert!(
            mean < MEAN_TOL && max < MAX_TOL,
            "{name}: mean {mean}, max {max}"
        );
        // force evaluations per step: two for the predictor–corrector, one for Verlet, one
        // plus the start-up evaluation for kick–drift–kick
        let expect = match name {
            "pc" => 2 * s.steps,
            "symplectic" => s.steps + 1,
            _ => s.steps,
        };
        assert_eq!(s.force_evaluations, expect, "{name}");
    }
}

/// The models the variants below start from (the scene's shipped defaults are δ-SPH on mDBC,
/// which `front_matches_martin_moyce_with_each_integrator` runs): plain WCSPH on one layer of
/// DBC, so that each variant changes one model.
const WCSPH_DBC: [&str; 4] = [
    "scheme=wcsph",
    "physics.diffusion=none",
    "boundary=dbc",
    "tank.layers=1",
];

fn on_wcsph_dbc<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    WCSPH_DBC.iter().chain(extra).copied().collect()
}

#[test]
fn front_matches_with_delta_sph_and_other_kernels() {
    for (name, extra) in [
        (
            "fourtakas",
            vec!["scheme=delta-sph", "physics.diffusion=fourtakas"],
        ),
        (
            "molteni_q1",
            vec![
                "scheme=delta-sph",
                "physics.diffusion=molteni",
                "physics.pressure_q=1",
            ],
        ),
        (
            "quintic",
            vec!["kernel=quintic-spline", "physics.h_over_dp=1.2"],
        ),
        (
            "antuono",
            vec!["scheme=delta-sph", "physics.diffusion=antuono"],
        ),
        ("summation", vec!["physics.density=summation"]),
    ] {
        let (mean, max, s) = dam_break(name, &on_wcsph_dbc(&extra));
        eprintln!("{name}: mean |ΔZ| = {mean:.4}, max {max:.4}");
        assert!(
            mean < MEAN_TOL && max < MAX_TOL,
            "{name}: mean {mean}, max {max}"
        );
        assert_eq!(
            s.kernel,
            if name == "quintic" {
                "quintic-spline"
            } else {
                "wendland-c2"
            }
        );
    }
}

/// R-SPH and R-ALE-SPH against the same experiment and tolerances as WCSPH. Both run inviscid
/// (the Riemann solver's dissipation is the only one) with the kick–drift–kick integrator and
/// first-order states, the scene's defaults for them; the walls mirror the fluid state at the
/// geometric wall normal, so the floor exerts no acoustic drag on the surge. Their walls are
/// mirrored ghost states and must fill the kernel support: three layers (2h = 2.83 dp) where
/// the scene's DBC floor has one (the scene driver rejects fewer).
#[test]
fn riemann_schemes_match_martin_moyce_like_wcsph() {
    for scheme in ["rsph", "rale-sph"] {
        let scheme_set = format!("scheme={scheme}");
        let (mean, max, s) = dam_break(
            scheme,
            &on_wcsph_dbc(&[
                &scheme_set,
                "physics.viscosity=none",
                "time.integrator=symplectic",
                "tank.layers=3",
            ]),
        );
        eprintln!(
            "{scheme}: mean |ΔZ| = {mean:.4}, max {max:.4}, {} steps",
            s.steps
        );
        assert_eq!(s.scheme, scheme);
        assert!(
            mean < MEAN_TOL && max < MAX_TOL,
            "{scheme}: mean {mean}, max {max}"
        );
    }
}

#[test]
fn dam_break_3d_runs_and_the_front_advances() {
    let scene = Scene::load("dam_break_3d", &["dp=0.1".into(), "t_end=0.3".into()]).unwrap();
    let dir = out_dir("3d");
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{:?}", s.error);
    assert_eq!(s.dimension, 3);
    assert_eq!(s.fluid_particles, 10 * 5 * 20);
    let front = read_csv(dir.join("front.csv"))
        .unwrap()
        .column("front")
        .unwrap();
    // free fall of the column edge: in 0.3 s the front must have moved, but by less than the
    // ballistic bound sqrt(2 g H) t = 1.9 m
    let moved = front.last().unwrap() - front[0];
    assert!(moved > 0.2 && moved < 1.9, "front moved {moved} m");
    // frames were written and are readable
    let pvd = sph_io::read_pvd(dir.join("frames.pvd")).unwrap();
    assert!(pvd.len() >= 6);
    let f = sph_io::read_frame(dir.join(&pvd.last().unwrap().file)).unwrap();
    assert_eq!(f.len(), s.fluid_particles + s.boundary_particles);
}

#[test]
fn an_unstable_run_fails_cleanly_and_keeps_its_frames() {
    // A fixed step 50× above the acoustic CFL limit blows up within a few steps.
    let scene = Scene::load(
        "dam_break_2d",
        &[
            "dp=0.05".into(),
            "t_end=0.5".into(),
            "time.dt_fixed=0.004".into(),
            "output.frame_interval=0.008".into(),
        ],
    )
    .unwrap();
    let dir = out_dir("unstable");
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Failed);
    let err = s.error.clone().unwrap();
    assert!(err.contains("step") && err.contains("particle"), "{err}");
    assert!(s.t_reached < 0.5);
    // summary.json on disk says the same, and every frame written so far reads back
    let disk = Summary::read(&dir).unwrap();
    assert_eq!(disk.status, RunStatus::Failed);
    assert_eq!(disk.error, s.error);
    let pvd = sph_io::read_pvd(dir.join("frames.pvd")).unwrap();
    assert!(!pvd.is_empty());
    for e in pvd {
        sph_io::read_frame(dir.join(&e.file)).unwrap();
    }
}

/// `physics.shifting_surface = "tangential"` reaches the solver and acts at the free surface
/// alone: one step of the column (fixed Δt, shifting A = 2, U = g Δt after the step), once with
/// the truncated supports left alone and once shifted along the surface. The force evaluation
/// is the same, and so is the shift of every particle with a full support, so the two runs
/// differ exactly in the particles within the support radius 2h = 2.6 dp of the column's free
/// faces (top y = 2, right x = 1; the walls fill the others): some of them, and none further in.
#[test]
fn surface_shifting_moves_only_the_particles_at_the_free_surface() {
    let one_step = |name: &str, surface: &str| {
        let sets = [
            "dp=0.05".to_string(),
            "time.dt_fixed=1e-3".into(),
            "t_end=1e-3".into(),
            "output.frame_interval=1e-3".into(),
            "physics.shifting=2".into(),
            format!("physics.shifting_surface={surface}"),
        ];
        let scene = Scene::load("dam_break_2d", &sets).unwrap();
        let dir = out_dir(name);
        let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
        assert_eq!(
            (s.status, s.steps),
            (RunStatus::Completed, 1),
            "{:?}",
            s.error
        );
        let pvd = read_pvd(dir.join("frames.pvd")).unwrap();
        let f = read_frame(&pvd.last().unwrap().file).unwrap();
        let ids = f.scalar("id").unwrap().to_vec();
        let mut by_id: Vec<(u64, [f64; 3])> = ids
            .iter()
            .zip(&f.points)
            .map(|(&id, &x)| (id as u64, x))
            .collect();
        by_id.sort_by_key(|e| e.0);
        by_id
    };
    let none = one_step("surface_none", "none");
    let tangential = one_step("surface_tangential", "tangential");
    assert_eq!(none.len(), tangential.len());
    let reach = 2.6 * 0.05;
    let mut moved = 0;
    for ((id, a), (_, b)) in none.iter().zip(&tangential) {
        if a == b {
            continue;
        }
        moved += 1;
        let near_surface = a[1] > 2.0 - reach || a[0] > 1.0 - reach;
        assert!(near_surface, "particle {id} at {a:?} moved to {b:?}");
    }
    assert!(moved > 0, "no particle shifted along the surface");
    eprintln!("{moved} particles shifted along the surface");
}
