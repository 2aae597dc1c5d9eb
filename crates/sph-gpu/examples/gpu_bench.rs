//! CPU vs GPU particle-steps per second on the dam breaks at several sizes.
//!
//! `cargo run --release -p sph-gpu --example gpu_bench -- [SIZES...]` (default 1e4 1e5), with
//! `WGPU_BACKEND=vulkan` for lavapipe. Each case runs the scene for a fixed number of steps'
//! worth of simulated time, three times on each device; the table gives the medians of the
//! particle-steps per second that `summary.json` reports (all particles, fluid and walls).

use sph_gpu::{run_scene, DeviceUsed, GpuBackend, Precision};
use sph_solver::{RunOptions, Scene};

fn scene(name: &str, dp: f64, device: &str, t_end: f64) -> Scene {
    let mut sets = vec![
        format!("dp={dp}"),
        format!("t_end={t_end}"),
        "output.frame_interval=0".to_string(),
        format!("output.observe_interval={t_end}"),
        format!("device=\"{device}\""),
    ];
    if name == "dam_break_2d" {
        // the device path runs DBC walls: the same physics on both sides (the scene ships mDBC)
        for s in ["boundary=dbc", "tank.layers=1"] {
            sets.push(s.to_string());
        }
    }
    Scene::load(name, &sets).expect("built-in scene")
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let sizes: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("sizes are numbers, e.g. 1e4"))
        .collect();
    let sizes = if sizes.is_empty() {
        vec![1e4, 1e5]
    } else {
        sizes
    };
    let backend = GpuBackend::new(Precision::F32);
    let adapter = match backend.context() {
        Ok(c) => c.describe(),
        Err(e) => {
            eprintln!("no GPU: {e}");
            return;
        }
    };
    println!("adapter: {adapter}, CPU threads: {}", rayon_threads());
    println!(
        "| scene | particles | steps | CPU f64 (p-steps/s) | GPU f32 (p-steps/s) | GPU / CPU |"
    );
    println!("|---|---|---|---|---|---|");
    for name in ["dam_break_2d", "dam_break_3d"] {
        for &n in &sizes {
            // fluid volume 2 m² (2D) and 1 m³ (3D): dp from the target fluid particle count
            let dp = if name.ends_with("2d") {
                (2.0 / n).sqrt()
            } else {
                (1.0 / n).cbrt()
            };
            let h_over_dp = if name.ends_with("2d") { 1.414 } else { 1.3 };
            // ~20 steps: Δt ≈ 0.2 h / c0 with c0 ≈ 88.6 m/s
            let t_end = 20.0 * 0.2 * h_over_dp * dp / 88.6;
            let tmp = tempfile::tempdir().expect("temp dir");
            let mut cpu = Vec::new();
            let mut gpu = Vec::new();
            let (mut particles, mut steps) = (0, 0);
            for rep in 0..3 {
                let s = sph_solver::run_scene(
                    &scene(name, dp, "cpu", t_end),
                    RunOptions::new(tmp.path().join(format!("cpu{rep}"))),
                )
                .expect("cpu run");
                cpu.push(s.particle_steps_per_second);
                let (s, used) = run_scene(
                    &scene(name, dp, "gpu", t_end),
                    RunOptions::new(tmp.path().join(format!("gpu{rep}"))),
                    &backend,
                    &mut |m| eprintln!("{m}"),
                )
                .expect("gpu run");
                assert!(matches!(used, DeviceUsed::Gpu(_)));
                gpu.push(s.particle_steps_per_second);
                particles = s.fluid_particles + s.boundary_particles;
                steps = s.steps;
            }
            let (c, g) = (median(cpu), median(gpu));
            println!(
                "| {name} | {particles} | {steps} | {c:.3e} | {g:.3e} | {:.2} |",
                g / c
            );
        }
    }
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
