//! Probes, gauges and forces (`probes.csv`, `gauges.csv`, `forces.csv`) in the hydrostatic tank
//! of Adami et al. (2012) with a submerged box: the probe pressure against p = ρ0 g (H − y),
//! the gauge against the water depth, and the pressure force on the box against Archimedes'
//! buoyancy ρ0 g V. The scene's input checks name the key.

use sph_io::{read_csv, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};

/// The tank of `scenes/hydrostatic_2d.toml` (Lx = 2, H = 0.9, g = 1, ρ0 = 1000) on mDBC walls,
/// started hydrostatic (no gravity ramp), with a box obstacle [0.8, 1.2] × [0.3, 0.5] held
/// by the wall particles of its 3-layer shell.
pub(crate) const TANK: &str = r#"
name = "probe_tank"
dimension = 2
dp = 0.05
t_end = 2.0
scheme = "delta-sph"
kernel = "wendland-c2"
boundary = "mdbc"

[physics]
rho0 = 1000.0
gravity = [0.0, -1.0]
h_over_dp = 1.3
c0_coefficient = 10.0
eos = "linear"
viscosity = "artificial"
alpha = 0.1
diffusion = "fourtakas"
delta = 0.1

[time]
integrator = "verlet"
cfl = 0.2

[output]
frame_interval = 0.0
observe_interval = 0.1
probe_interval = 0.1

[tank]
min = [0.0, 0.0]
max = [2.0, 1.2]
layers = 3

[[fluid]]
min = [0.0, 0.0]
max = [2.0, 0.9]

[[obstacle]]
min = [0.8, 0.3]
max = [1.2, 0.5]
layers = 3

[[probe]]
name = "deep"
point = [0.4, 0.2]

[[probe]]
name = "col"
from = [1.6, 0.1]
to = [1.6, 0.7]
count = 4

[[probe]]
name = "air"
point = [0.4, 1.1]

[[gauge]]
name = "g1"
x = [0.4]

[[force]]
name = "box"
obstacle = 0

[observables]
hydrostatic = true
"#;

fn run(name: &str, text: &str) -> (std::path::PathBuf, Scene) {
    let dir = crate::fresh_dir(&format!("probes_{name}"));
    let scene = Scene::parse(text, &[]).unwrap();
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{name}: {:?}", s.error);
    (dir, scene)
}

#[test]
fn hydrostatic_probes_gauge_and_buoyancy() {
    let (dir, scene) = run("tank", TANK);
    let (rho0, g, depth, dp) = (1000.0, 1.0, 0.9, scene.dp);
    let probes = read_csv(dir.join("probes.csv")).unwrap();
    assert_eq!(
        probes.header[..6],
        ["t", "deep_p", "deep_u", "deep_v", "deep_rho", "col_0_p"]
    );
    assert!(probes.header.contains(&"col_3_rho".to_string()));
    let gauges = read_csv(dir.join("gauges.csv")).unwrap();
    assert_eq!(gauges.header, ["t", "g1"]);
    let forces = read_csv(dir.join("forces.csv")).unwrap();
    assert_eq!(forces.header, ["t", "box_fx", "box_fy", "box_mz"]);
    let t = probes.column("t").unwrap();
    assert!(t.len() == 21 && t[20] >= 2.0, "{t:?}");
    // Pressure tolerance 7.5 % of ρ0 g H: with Wendland C2 at h/dx = 1.3 the kernel's lattice
    // moment Σ V_j y_ji² F is 0.974, so the column settles with a steeper pressure gradient;
    // docs/accuracy.md measures the mDBC floor pressure of hydrostatic_2d 4.6 % high at
    // dp = 0.05, and this hydrostatic start (no gravity ramp) adds the acoustic oscillation.
    let tol = 0.075;
    let level = gauges.column("g1").unwrap();
    let (mut f_mean, mut grad_mean, mut n) = (0.0, 0.0, 0.0);
    for k in 0..t.len() {
        // the gauge: the ½ level of the fluid fraction at the initial surface, within dp/2
        // (the column compresses by ρ0 g H / c0² ≈ 1 % of H ≈ dp/5, and particles jitter)
        assert!(
            (level[k] - depth).abs() <= 0.5 * dp,
            "t = {}: gauge {} against {depth}",
            t[k],
            level[k]
        );
        let p = |c: &str| probes.column(c).unwrap()[k];
        for (c, y) in [
            ("deep_p", 0.2),
            ("col_0_p", 0.1),
            ("col_1_p", 0.3),
            ("col_2_p", 0.5),
        ] {
            let exact = rho0 * g * (depth - y);
            assert!(
                (p(c) - exact).abs() <= tol * rho0 * g * depth,
                "t = {}: {c} = {} against {exact}",
                t[k],
                p(c)
            );
        }
        // the density follows the pressure by the linear EOS p = c0² (ρ − ρ0)
        let c0 = scene.c0();
        assert!((p("deep_rho") - rho0 - p("deep_p") / (c0 * c0)).abs() < 1e-3 * rho0);
        // no fluid within reach of the probe in the air: p = 0, ρ = 0 (the documented marker)
        assert_eq!((p("air_p"), p("air_rho")), (0.0, 0.0));
        let fx = forces.column("box_fx").unwrap()[k];
        let mz = forces.column("box_mz").unwrap()[k];
        // symmetric about x = 1: no horizontal force and no moment beyond noise
        assert!(
            fx.abs() <= 0.01 * rho0 * g * 0.08,
            "t = {}: fx = {fx}",
            t[k]
        );
        assert!(
            mz.abs() <= 0.01 * rho0 * g * 0.08 * 0.2,
            "t = {}: M = {mz}",
            t[k]
        );
        if t[k] >= 0.5 {
            f_mean += forces.column("box_fy").unwrap()[k];
            grad_mean += (p("col_0_p") - p("col_2_p")) / 0.4;
            n += 1.0;
        }
    }
    let (f_mean, grad_mean) = (f_mean / n, grad_mean / n);
    let volume = 0.4 * 0.2;
    // Archimedes: ∮ p n dA = ∫ ∇p dV, so the mean force is the measured mean gradient (the line
    // probe, in the same run) times the volume, exactly for a linear field and the box's
    // midpoint quadrature; 3 % for the non-linear part of the field next to the body and what
    // the mean over 16 samples leaves of the ±10 % acoustic oscillation of the hydrostatic
    // start. The gradient itself is ρ0 g within the pressure tolerance.
    assert!(
        (f_mean - grad_mean * volume).abs() <= 0.03 * grad_mean * volume,
        "mean F_y = {f_mean} against ∇p V = {}",
        grad_mean * volume
    );
    assert!(
        (grad_mean - rho0 * g).abs() <= tol * rho0 * g
            && (f_mean - rho0 * g * volume).abs() <= (tol + 0.03) * rho0 * g * volume,
        "∇p = {grad_mean}, F_y = {f_mean} against ρ0 g V = {}",
        rho0 * g * volume
    );
}

fn err(extra: &str) -> String {
    let base = TANK.replace("[observables]\nhydrostatic = true\n", "");
    match Scene::parse(&format!("{base}\n{extra}"), &[]) {
        Ok(_) => panic!("accepted: {extra}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_probe_gauge_and_force_entries_name_the_key() {
    let e = err("[[probe]]\nname = \"deep\"\npoint = [0.1, 0.1]\n");
    assert!(e.contains("probe[3].name") && e.contains("taken"), "{e}");
    let e = err("[[probe]]\nname = \"a-b\"\npoint = [0.1, 0.1]\n");
    assert!(e.contains("probe[3].name"), "{e}");
    let e = err("[[probe]]\nname = \"p3\"\npoint = [0.1, 0.1, 0.1]\n");
    assert!(
        e.contains("probe[3].point") && e.contains("2 coordinates"),
        "{e}"
    );
    let e = err("[[probe]]\nname = \"l\"\nfrom = [0.1, 0.1]\nto = [0.2, 0.1]\ncount = 1\n");
    assert!(e.contains("probe[3].count"), "{e}");
    let e = err("[[probe]]\nname = \"l\"\npoint = [0.1, 0.1]\nfrom = [0.1, 0.1]\n");
    assert!(e.contains("probe[3]"), "{e}");
    let e = err("[[probe]]\nname = \"r\"\npoint = [0.1, 0.1]\nreference = \"x.csv\"\n");
    assert!(e.contains("probe[3].reference_column"), "{e}");
    let e = err("[[gauge]]\nname = \"g2\"\nx = [0.1, 0.2]\n");
    assert!(e.contains("gauge[1].x"), "{e}");
    let e = err("[[gauge]]\nname = \"g2\"\nx = [0.1]\nbottom = 1.0\ntop = 0.5\n");
    assert!(e.contains("gauge[1].top"), "{e}");
    let e = err("[[force]]\nname = \"f2\"\nobstacle = 3\n");
    assert!(
        e.contains("force[1].obstacle") && e.contains("1 [[obstacle]]"),
        "{e}"
    );
    let e = err("[[force]]\nname = \"f2\"\n");
    assert!(e.contains("force[1]"), "{e}");
    let e = err("[[force]]\nname = \"f2\"\nobstacle = 0\nmin = [0.0, 0.0]\n");
    assert!(e.contains("force[1].obstacle"), "{e}");
    let e = err("[output]\nprobe_interval = -1.0\n");
    assert!(e.contains("probe_interval") || e.contains("output"), "{e}");
}

#[test]
fn a_missing_reference_file_is_an_error_before_the_run() {
    let text = TANK.replace(
        "name = \"air\"\npoint = [0.4, 1.1]\n",
        "name = \"air\"\npoint = [0.4, 1.1]\nreference = \"no/such/file.csv\"\nreference_column = \"p\"\n",
    );
    let scene = Scene::parse(&text, &[]).unwrap();
    let dir = crate::fresh_dir("probes_noref");
    let e = run_scene(&scene, RunOptions::new(&dir))
        .unwrap_err()
        .to_string();
    assert!(e.contains("air") && e.contains("no/such/file.csv"), "{e}");
}
