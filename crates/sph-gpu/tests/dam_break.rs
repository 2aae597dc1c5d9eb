//! The dam break on the CPU solver (f64) and on the device (f32 by default): the surge front and
//! the fluid mass must agree (issue 8: "a test runs the dam break on both and compares").

mod common;

use sph_gpu::{run_scene, DeviceUsed, GpuBackend, Precision};
use sph_solver::{RunOptions, Scene};
use std::path::Path;

fn front(dir: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(dir.join("front.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let mut it = l.split(',').map(|x| x.trim().parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect()
}

fn scene(device: &str, integrator: &str, extra: &[&str]) -> Scene {
    let mut sets: Vec<String> = [
        "dp=0.05",
        "t_end=0.3",
        "output.frame_interval=0",
        "output.observe_interval=0.02",
        // the models the device path runs (the scene ships δ-SPH on mDBC)
        "scheme=wcsph",
        "physics.diffusion=none",
        "boundary=dbc",
        "tank.layers=1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.push(format!("device=\"{device}\""));
    sets.push(format!("time.integrator=\"{integrator}\""));
    sets.extend(extra.iter().map(|s| s.to_string()));
    Scene::load("dam_break_2d", &sets).unwrap()
}

/// Largest |front_gpu − front_cpu| / dp over the run, and the two mass errors.
fn compare(integrator: &str, extra: &[&str], precision: Precision) -> Option<(f64, f64, f64)> {
    let ctx = common::device(precision, "dam break")?;
    let tmp = tempfile::tempdir().unwrap();
    let (cpu_dir, gpu_dir) = (tmp.path().join("cpu"), tmp.path().join("gpu"));
    let cpu =
        sph_solver::run_scene(&scene("cpu", integrator, extra), RunOptions::new(&cpu_dir)).unwrap();
    let backend = GpuBackend::new(precision);
    let (gpu, used) = run_scene(
        &scene("gpu", integrator, extra),
        RunOptions::new(&gpu_dir),
        &backend,
        &mut |m| panic!("unexpected fallback: {m}"),
    )
    .unwrap();
    assert_eq!(used, DeviceUsed::Gpu(ctx.describe()));
    assert!(
        cpu.error.is_none() && gpu.error.is_none(),
        "{:?} {:?}",
        cpu.error,
        gpu.error
    );
    assert_eq!(cpu.fluid_particles, gpu.fluid_particles);
    assert_eq!(gpu.device, "gpu");
    assert_eq!(
        gpu.extra.get("precision").and_then(|v| v.as_str()),
        Some(precision.as_str())
    );
    let (fc, fg) = (front(&cpu_dir), front(&gpu_dir));
    let dp = 0.05;
    // Observations fall on the first step past each interval, so the two runs observe at times
    // up to one Δt apart: compare the GPU front with the CPU front interpolated to its time.
    let at = |t: f64| {
        let k = fc.partition_point(|r| r.0 < t).clamp(1, fc.len() - 1);
        let (a, b) = (fc[k - 1], fc[k]);
        a.1 + (b.1 - a.1) * ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
    };
    assert!(fc.len() > 10 && fg.len() > 10);
    let worst = fg
        .iter()
        .map(|g| (g.1 - at(g.0)).abs() / dp)
        .fold(0.0, f64::max);
    let moved = fc.last().unwrap().1 - fc[0].1;
    eprintln!(
        "{integrator} {}: front moved {moved:.3} m, max |Δfront| = {worst:.2e} dp, mass error cpu {:.2e} gpu {:.2e}, steps cpu {} gpu {}",
        precision.as_str(), cpu.mass_error, gpu.mass_error, cpu.steps, gpu.steps
    );
    assert!(
        moved > 0.3,
        "the column must collapse (front moved {moved} m)"
    );
    Some((worst, cpu.mass_error, gpu.mass_error))
}

/// The bound. Both runs start from the same particles and integrate the same equations; f32
/// round-off (ε ≈ 6e−8 relative) perturbs particle paths, and by t = 0.3 s the perturbations
/// have grown to particle-scale reordering near the tip. The front is the position of the
/// leading particle plus dp/2, so it is quantised by which particle leads: a disagreement of one
/// to two particle spacings is the resolution of the observable itself, while a physics error
/// (a wrong term, a lost wall pair) moves the front by many dp over 0.3 s (the front moves ≈ 0.5 m
/// = 10 dp). Mass is carried by fixed particle masses: both must conserve it to round-off.
const FRONT_BOUND_DP: f64 = 2.0;
const MASS_BOUND: f64 = 1e-6;

#[test]
fn dam_break_verlet_matches_cpu() {
    if let Some((worst, mc, mg)) = compare("verlet", &[], Precision::F32) {
        assert!(worst <= FRONT_BOUND_DP, "front differs by {worst} dp");
        assert!(
            mc <= MASS_BOUND && mg <= MASS_BOUND,
            "mass errors {mc} {mg}"
        );
    }
}

#[test]
fn delta_sph_symplectic_matches_cpu() {
    let extra = ["scheme=\"delta-sph\"", "physics.diffusion=\"fourtakas\""];
    if let Some((worst, mc, mg)) = compare("symplectic", &extra, Precision::F32) {
        assert!(worst <= FRONT_BOUND_DP, "front differs by {worst} dp");
        assert!(
            mc <= MASS_BOUND && mg <= MASS_BOUND,
            "mass errors {mc} {mg}"
        );
    }
}

/// A scene's `precision` key picks the device's float type over the backend's default, and
/// `summary.json` records the one that ran.
#[test]
fn the_scene_precision_key_picks_the_device_float_type() {
    if common::device(Precision::F64, "precision key").is_none() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let backend = GpuBackend::new(Precision::F32);
    let sc = scene("gpu", "verlet", &["t_end=0.01", "precision=f64"]);
    let (s, _) = run_scene(&sc, RunOptions::new(tmp.path()), &backend, &mut |m| {
        panic!("unexpected fallback: {m}")
    })
    .unwrap();
    assert_eq!(
        s.extra.get("precision").and_then(|v| v.as_str()),
        Some("f64")
    );
}
