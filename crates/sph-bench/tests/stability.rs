//! Stability at the extremes (issue 7), summarised in docs/stability.md. Each test asserts a
//! bound whose justification is in the comment next to it, for every scheme in `SCHEMES`. A
//! scheme this build does not have (`rale-sph` until it lands) is reported as SKIPPED, so
//! adding it needs no change here for the scene-based tests and one match arm in
//! `with_scheme!` for the library-API ones.
//!
//! Each test prints `STABILITY <test> <scheme>: PASS|SKIPPED …` lines (run with
//! `--nocapture` to see them). `SPH_STABILITY_STEPS=100000` runs the long hydrostatic test at
//! the full length (about a minute per scheme in release mode). `SPH_STABILITY_FULL=1`
//! runs the Mach test at c0 = 40 too, the h/dx test at 1.5 and 2.5 too and the low-viscosity
//! test at Re = 1e5 too (the sets of
//! docs/stability.md's tables); CI runs the subsets, which keep both ends of each range.

use sph_bench::cases::scheme_overrides;
use sph_boundary::Dbc;
use sph_core::{ParticleKind, Particles, Real, Vector};
use sph_io::{read_csv, read_frame, read_pvd, RunStatus, Summary};
use sph_kernels::{Kernel, KernelName, KernelVisitor, ScaledKernel, WendlandC2};
use sph_neighbors::Periodicity;
use sph_schemes::{
    ArtificialViscosity, FluidScheme, LaminarViscosity, LowDissipationRiemann, Molteni,
    NoDiffusion, RaleSph, RiemannSph, Tait, Transport, Wcsph, Q2,
};
use sph_solver::{build_particles, run_scene, Integrator, RunOptions, Scene, Solver, SolverParams};
use std::path::PathBuf;

/// Every scheme with the diffusion it runs with here.
const SCHEMES: &[(&str, &str)] = &[
    ("wcsph", "none"),
    ("delta-sph", "molteni"),
    ("rsph", "none"),
    ("rale-sph", "none"),
];

/// `SPH_STABILITY_FULL` set: the full parameter sets of docs/stability.md.
fn full_sets() -> bool {
    std::env::var_os("SPH_STABILITY_FULL").is_some()
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph_stability_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The scene `name` for `scheme` with `sets`, or `None` (and a SKIPPED line) if this build
/// rejects the scheme before running. Any other rejection is a test failure.
fn scene_for(test: &str, name: &str, scheme: (&str, &str), sets: &[String]) -> Option<Scene> {
    // the documented suite's vortex: c0 = 10 U, shifted transport and the plain Morris term, the
    // Lagrangian schemes with the scene's shifting (the scene ships Eulerian R-ALE-SPH with the
    // normalised term, and per-scheme set-ups with the pressure offset, whose energy is not
    // bounded in this suite's range: docs/stability.md, "The pressure offset")
    let mut documented = Vec::new();
    if name == "taylor_green_2d" {
        // c0 = 10 U (the scene's 20 U is its Eulerian set-up's), before the test's own sets,
        // so that the Mach-number test's c0 wins
        documented.push("physics.c0=10".to_string());
    }
    documented.extend(sets.iter().cloned());
    if name == "taylor_green_2d" {
        documented.extend([
            "physics.transport=shifted".to_string(),
            "physics.morris_normalisation=none".to_string(),
            "per_scheme={}".to_string(),
        ]);
    }
    let sets = &documented[..];
    // the scene as set, or, where the sets do not suit the scene's own scheme (artificial
    // viscosity on the Taylor–Green scene's R-ALE-SPH), the same as WCSPH, which accepts every
    // viscosity, integrator and wall: `scheme_overrides` reads only those of it
    let base = Scene::load(name, sets).unwrap_or_else(|_| {
        let mut wcsph = sets.to_vec();
        wcsph.extend([
            "scheme=wcsph".to_string(),
            "physics.diffusion=none".to_string(),
            "physics.transport=lagrangian".to_string(),
        ]);
        Scene::load(name, &wcsph).unwrap()
    });
    let mut all: Vec<String> = sets.to_vec();
    let (s, d) = (
        sph_solver::from_word("scheme", scheme.0).unwrap(),
        sph_solver::from_word("physics.diffusion", scheme.1).unwrap(),
    );
    all.extend(scheme_overrides(s, d, &base));
    match Scene::load(name, &all) {
        Ok(s) => Some(s),
        Err(e) if e.to_string().contains("scheme") && e.to_string().contains("not available") => {
            println!("STABILITY {test} {}: SKIPPED ({e})", scheme.0);
            None
        }
        Err(e) => panic!("{test} {}: scene rejected: {e}", scheme.0),
    }
}

fn sets(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Columns of a CSV observable, all values checked finite (no silent NaN output).
fn finite_columns(dir: &std::path::Path, file: &str, cols: &[&str]) -> Vec<Vec<f64>> {
    let t = read_csv(dir.join(file)).unwrap_or_else(|e| panic!("{file} unreadable: {e}"));
    cols.iter()
        .map(|c| {
            let v = t.column(c).unwrap();
            assert!(v.iter().all(|x| x.is_finite()), "{file}: non-finite {c}");
            v
        })
        .collect()
}

/// A failed run must say where it failed and leave summary.json saying the same.
fn assert_reported(test: &str, dir: &std::path::Path, s: &Summary) {
    assert_eq!(s.status, RunStatus::Failed);
    let err = s.error.clone().unwrap_or_default();
    assert!(
        err.contains("step") && err.contains("particle"),
        "{test}: the error must name step and particle: {err}"
    );
    assert!(s.t_reached < s.t_end, "{test}: failed run claims t_end");
    let disk = Summary::read(dir).unwrap();
    assert_eq!(disk.status, RunStatus::Failed);
    assert_eq!(disk.error, s.error);
}

// ---------------------------------------------------------------------------------------------
// Mach number

#[test]
fn density_variation_scales_as_mach_squared() {
    // (a) Hydrostatic tank, c0 = 5, 10, 20, 40 × sqrt(gH) (the speed scale of the free-fall
    // flows it stands for): the settled column's density variation is the hydrostatic
    // ρ0 g H/(ρ0 c0²) = (sqrt(gH)/c0)² = Ma², so halving Ma divides it by 4. The linear EOS makes
    // this exact up to the transient left by the gravity ramp, which also scales as Ma²
    // (its pressure is hydrostatic-like, O(ρ0 g H)); we allow ±25 % around 4 for the DBC wall
    // layer and the ramp transient.
    // (b) Taylor–Green vortex, c0 = 5 … 40 U: δρ = δp/c0² with δp the incompressible O(ρ0U²)
    // pressure is Ma², but the acoustic noise that the discrete start-up emits has
    // δρ/ρ0 = δu/c0 ∝ Ma (a velocity error δu radiates δp = ρ0 c0 δu), so only a monotone decrease
    // is asserted; the measured ratios are in docs/stability.md.
    for &scheme in SCHEMES {
        let mut dev = Vec::new();
        let mut tgv = Vec::new();
        // c0 = 40 U takes as many steps as the other three together; CI keeps two halvings
        let ks: &[f64] = if full_sets() {
            &[5.0, 10.0, 20.0, 40.0]
        } else {
            &[5.0, 10.0, 20.0]
        };
        for &k in ks {
            let s = sets(&[
                "dp=0.1",
                "t_end=3.0",
                &format!("physics.c0_coefficient={k}"),
                "output.frame_interval=3.0",
            ]);
            let Some(scene) = scene_for("mach", "hydrostatic_2d", scheme, &s) else {
                break;
            };
            let dir = out_dir(&format!("mach_{}_{k}", scheme.0));
            let sum = run_scene(&scene, RunOptions::new(&dir)).unwrap();
            assert_eq!(sum.status, RunStatus::Completed, "{:?}", sum.error);
            dev.push((k, max_density_deviation(&dir, 1000.0)));
            let s = sets(&[
                "dp=0.04",
                "t_end=0.2",
                &format!("physics.c0={k}"),
                "output.frame_interval=0.2",
            ]);
            let scene = scene_for("mach", "taylor_green_2d", scheme, &s).unwrap();
            let dir = out_dir(&format!("mach_tgv_{}_{k}", scheme.0));
            let sum = run_scene(&scene, RunOptions::new(&dir)).unwrap();
            assert_eq!(sum.status, RunStatus::Completed, "{:?}", sum.error);
            tgv.push((k, max_density_deviation(&dir, 1.0)));
        }
        if dev.is_empty() {
            continue;
        }
        let ratios: Vec<f64> = dev.windows(2).map(|w| w[0].1 / w[1].1).collect();
        let tgv_ratios: Vec<f64> = tgv.windows(2).map(|w| w[0].1 / w[1].1).collect();
        for (w, r) in dev.windows(2).zip(&ratios) {
            assert!(
                (3.0..=5.0).contains(r),
                "mach {}: hydrostatic δρ ratio c0 = {} → {} is {r} (Ma² predicts 4); {dev:?}",
                scheme.0,
                w[0].0,
                w[1].0
            );
        }
        for r in &tgv_ratios {
            assert!(
                *r > 1.0,
                "mach {}: TGV δρ does not fall with Ma: {tgv:?}",
                scheme.0
            );
        }
        println!(
            "STABILITY mach {}: PASS hydrostatic max|δρ|/ρ0 {:?} ratios {:?}; TGV max|δρ|/ρ0 {:?} ratios {:?}",
            scheme.0,
            dev.iter().map(|d| format!("{:.2e}", d.1)).collect::<Vec<_>>(),
            ratios.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>(),
            tgv.iter().map(|d| format!("{:.2e}", d.1)).collect::<Vec<_>>(),
            tgv_ratios.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>(),
        );
    }
}

/// max |ρ − ρ0|/ρ0 over the fluid particles of the last frame in `dir`.
fn max_density_deviation(dir: &std::path::Path, rho0: f64) -> f64 {
    let pvd = read_pvd(dir.join("frames.pvd")).unwrap();
    let f = read_frame(dir.join(&pvd.last().unwrap().file)).unwrap();
    let rho = f.scalar("density").unwrap();
    let kind = f.scalar("kind").unwrap();
    rho.iter()
        .zip(kind)
        .filter(|(_, k)| **k == 0.0)
        .map(|(r, _)| (r - rho0).abs() / rho0)
        .fold(0.0, f64::max)
}

// ---------------------------------------------------------------------------------------------
// Low viscosity

#[test]
fn low_viscosity_taylor_green_completes_without_energy_growth() {
    // docs/stability.md ("Low viscosity"): at dp = 0.04 with the scene's shifting (A = 10) every
    // one of these runs completes, for every scheme, with E_kin(t) ≤ E_kin(0) throughout. So a
    // run that diverges fails the test (its error must still name step and particle), and so
    // does a scheme that skips: every configuration must have run.
    let mut completed = 0;
    let mut expected = 0;
    // CI: both ends of the range (this was the suite's longest test at 106 s on 2 cores, one
    // run per Reynolds number and scheme); SPH_STABILITY_FULL adds Re = 1e5
    let reynolds: &[f64] = if full_sets() {
        &[1e4, 1e5, 1e6]
    } else {
        &[1e4, 1e6]
    };
    for &scheme in SCHEMES {
        for &re in reynolds {
            for visc in ["laminar", "artificial"] {
                if visc == "artificial" && scheme.0.starts_with('r') {
                    // the Riemann schemes take no artificial viscosity (their dissipation is
                    // the Riemann solver's): only the laminar variant applies
                    continue;
                }
                expected += 1;
                let mut s = sets(&[
                    "dp=0.04",
                    "t_end=2.0",
                    "output.frame_interval=0",
                    &format!("physics.nu={}", 1.0 / re),
                ]);
                if visc == "artificial" {
                    s.push("physics.viscosity=artificial".into());
                    s.push("physics.alpha=0.05".into());
                }
                let scene = scene_for("low_viscosity", "taylor_green_2d", scheme, &s)
                    .unwrap_or_else(|| panic!("low_viscosity {}: scheme skipped", scheme.0));
                let dir = out_dir(&format!("lowvisc_{}_{re}_{visc}", scheme.0));
                let sum = run_scene(&scene, RunOptions::new(&dir)).unwrap();
                let cols = finite_columns(&dir, "decay.csv", &["t", "kinetic_energy"]);
                if sum.status != RunStatus::Completed {
                    assert_reported("low_viscosity", &dir, &sum);
                    panic!(
                        "low_viscosity {} Re={re:e} {visc}: diverged at t = {:.3} (docs/stability.md: every run completes): {}",
                        scheme.0,
                        sum.t_reached,
                        sum.error.unwrap_or_default()
                    );
                }
                let ke = &cols[1];
                let growth = ke.iter().cloned().fold(0.0, f64::max) / ke[0];
                // An unforced periodic flow cannot gain kinetic energy except from the
                // compressional energy, Ma²/8 = 0.1 % of E_kin(0) at c0 = 10 U; shifting
                // and the time integration are not exactly conservative, hence 5 %. A blow-up
                // grows E_kin exponentially, by orders of magnitude.
                assert!(
                    growth <= 1.05,
                    "{} Re={re} {visc}: E_kin grew ×{growth}",
                    scheme.0
                );
                completed += 1;
                println!(
                    "STABILITY low_viscosity {} Re={re:e} {visc}: PASS completed, max E/E0 = {growth:.4}, E(t_end)/E0 = {:.4}",
                    scheme.0,
                    ke.last().unwrap() / ke[0]
                );
            }
        }
    }
    assert_eq!(completed, expected, "every configuration completes");
}

// ---------------------------------------------------------------------------------------------
// Library-API runs (tensile instability, precision, coincident particles)

fn params<T: Real>(
    periodic: Option<(f64, f64)>,
    shifting: f64,
    dt: Option<f64>,
    g: f64,
) -> SolverParams<T, 2> {
    SolverParams {
        gravity: Vector::<T, 2>::new(T::zero(), T::lit(-g)),
        gravity_ramp: None,
        cfl: T::lit(0.2),
        integrator: Integrator::Symplectic,
        verlet_interval: 40,
        dt_fixed: dt.map(T::lit),
        density: sph_solver::DensityMode::Continuity,
        periodicity: match periodic {
            Some((lo, hi)) => Periodicity::new(
                [true, true],
                Vector::<T, 2>::new(T::lit(lo), T::lit(lo)),
                Vector::<T, 2>::new(T::lit(hi), T::lit(hi)),
            )
            .unwrap(),
            None => Periodicity::none(),
        },
        resort_interval: 1,
        surface_shepard: T::zero(),
        wall_velocity: sph_solver::WallVelocity::Prescribed,
        shifting: T::lit(shifting),
        shifting_surface: Default::default(),
        kernel_correction: sph_solver::KernelCorrection::None,
        background_pressure: None,
        pressure_offset: sph_solver::PressureOffset::None,
    }
}

/// Run `steps` steps (stopping at an error) and return the positions by original id, or the
/// error message.
fn run_lib<T: Real, S: FluidScheme<T, 2>>(
    p: Particles<T, 2>,
    prm: SolverParams<T, 2>,
    scheme: S,
    steps: usize,
) -> Result<Vec<[f64; 2]>, String> {
    let mut s =
        Solver::<T, 2, WendlandC2, S>::new(p, prm, scheme, Dbc).map_err(|e| e.to_string())?;
    for _ in 0..steps {
        s.step().map_err(|e| e.to_string())?;
    }
    let p = s.particles();
    for i in 0..p.len() {
        let ok = p.pos[i]
            .iter()
            .chain(p.vel[i].iter())
            .all(|x| x.is_finite())
            && p.rho[i].is_finite()
            && p.pressure[i].is_finite();
        assert!(ok, "a step returned Ok with a non-finite particle {i}");
    }
    let mut out = vec![[0.0; 2]; s.ids().len()];
    for (k, &id) in s.ids().iter().enumerate() {
        out[id as usize] = [p.pos[k][0].to_f64(), p.pos[k][1].to_f64()];
    }
    Ok(out)
}

/// Build the scheme named `$name` for float type `$T` and evaluate `$body` with it bound to
/// `$s`; `None` for a scheme without a constructor here (add R-ALE-SPH as one arm).
macro_rules! with_scheme {
    ($name:expr, $T:ty, $eos:expr, $h:expr, $nu:expr, |$s:ident| $body:expr) => {
        with_scheme!($name, $T, $eos, $h, $nu, Transport::Lagrangian, |$s| $body)
    };
    ($name:expr, $T:ty, $eos:expr, $h:expr, $nu:expr, $transport:expr, |$s:ident| $body:expr) => {
        match $name {
            "wcsph" => {
                let $s = Wcsph::<$T, 2, _, Q2, _, _>::new(
                    $eos,
                    LaminarViscosity::new(<$T>::lit($nu), <$T>::lit(0.01)),
                    NoDiffusion,
                    $h,
                );
                Some($body)
            }
            "delta-sph" => {
                let $s = Wcsph::<$T, 2, _, Q2, _, _>::new(
                    $eos,
                    LaminarViscosity::new(<$T>::lit($nu), <$T>::lit(0.01)),
                    Molteni::new(<$T>::lit(0.1)),
                    $h,
                );
                Some($body)
            }
            "rsph" => {
                let $s = RiemannSph::<$T, 2, _, _, _>::new(
                    $eos,
                    LowDissipationRiemann::default(),
                    LaminarViscosity::new(<$T>::lit($nu), <$T>::lit(0.01)),
                    $h,
                );
                Some($body)
            }
            "rale-sph" => {
                let $s = RaleSph::<$T, 2, _, _, _>::new(
                    $eos,
                    LowDissipationRiemann::default(),
                    LaminarViscosity::new(<$T>::lit($nu), <$T>::lit(0.01)),
                    $h,
                    $transport,
                );
                Some($body)
            }
            _ => None,
        }
    };
}

/// Deterministic pseudo-random numbers in [−1, 1] (a 64-bit LCG), for lattice perturbations.
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A periodic n × n lattice in the unit box, each particle displaced by up to `amp` dp.
fn lattice(n: usize, amp: f64, rho0: f64) -> Particles<f64, 2> {
    let dp = 1.0 / n as f64;
    let mut rng = Lcg(7);
    let mut p = Particles::<f64, 2>::new();
    for j in 0..n {
        for i in 0..n {
            let x = Vector::<f64, 2>::new(
                (i as f64 + 0.5 + amp * rng.uniform()) * dp,
                (j as f64 + 0.5 + amp * rng.uniform()) * dp,
            );
            p.push(
                x,
                Vector::zeros(),
                rho0,
                rho0 * dp * dp,
                ParticleKind::Fluid,
            );
        }
    }
    p
}

/// Smallest periodic (unit box) distance between two particles.
fn min_pair_distance(x: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let mut d2 = 0.0;
            for k in 0..2 {
                let mut d = (x[i][k] - x[j][k]).abs();
                d = d.min(1.0 - d);
                d2 += d * d;
            }
            best = f64::min(best, d2);
        }
    }
    best.sqrt()
}

/// Shifting coefficient of the tensile test: A = 2, the usual value (SolverParams::shifting).
const SHIFTING: f64 = 2.0;

/// Clumping threshold (in dp) of the smallest pair distance. Tensile clumping collapses pairs
/// (Swegle et al. 1995: the pairing mode grows until particles nearly coincide; measured here
/// 0.03–0.07 dp). A distribution kept regular by Fickian shifting is not a lattice but
/// blue-noise-like, with nearest-neighbour distances of order dp/2 (measured 0.39–0.59 dp: a
/// first bound of dp/2 was the wrong criterion for such a distribution, not for clumping).
/// dp/4 lies a factor ≥ 1.5 from both.
const CLUMPED: f64 = 0.25;

#[test]
fn tensile_instability_clumps_without_remedy_and_shifting_prevents_it() {
    // Uniform tension p = −0.1 ρ0 c0² on a lattice perturbed by 1 % of dp. Swegle et al.
    // (1995): the SPH momentum equation under tension amplifies particle-scale perturbations,
    // particles pair up; clumped = a pair closer than CLUMPED · dp.
    let (n, rho0, c0) = (25, 1.0, 10.0);
    let dp = 1.0 / n as f64;
    let h = 1.3 * dp;
    let steps = 1000; // t ≈ 1 s at Δt = 0.2 h / c0: ~80 growth times of sqrt(|p|/ρ0)/dp
    for &(name, _) in SCHEMES {
        let eos = Tait::new(rho0, c0, 1, -0.1 * rho0 * c0 * c0);
        let mut results = Vec::new();
        for shifting in [0.0, SHIFTING] {
            // R-ALE-SPH shifts through its transport velocity v0 = v + δv
            let transport = if shifting > 0.0 {
                Transport::Shifted
            } else {
                Transport::Lagrangian
            };
            let r = with_scheme!(name, f64, eos, h, 1e-3, transport, |s| run_lib(
                lattice(n, 0.01, rho0),
                params::<f64>(Some((0.0, 1.0)), shifting, None, 0.0),
                s,
                steps
            ));
            let Some(r) = r else { break };
            let dmin = match &r {
                Ok(x) => min_pair_distance(x) / dp,
                Err(_) => 0.0, // diverged: clumping reported as an error
            };
            results.push((shifting, dmin, r.err()));
        }
        if results.is_empty() {
            println!("STABILITY tensile {name}: SKIPPED (no library constructor in this build)");
            continue;
        }
        let (without, with) = (&results[0], &results[1]);
        // without remedy the instability is detected: a pair closer than CLUMPED · dp or a reported
        // divergence
        assert!(
            without.1 < CLUMPED,
            "tensile {name}: no clumping detected without shifting (min distance {} dp)",
            without.1
        );
        // with shifting the distribution stays regular: no pair closer than CLUMPED · dp, no error
        assert!(
            with.2.is_none() && with.1 >= CLUMPED,
            "tensile {name}: shifting did not prevent clumping: {with:?}"
        );
        println!(
            "STABILITY tensile {name}: PASS min pair distance {:.3} dp without shifting{}, {:.3} dp with A = {SHIFTING}",
            without.1,
            without.2.as_ref().map_or(String::new(), |e| format!(" (diverged: {e})")),
            with.1
        );
    }
}

#[test]
fn f32_far_from_the_origin_loses_precision_within_its_rounding_bound() {
    // The 2D dam break at dp = 0.1, 200 steps of 1e-4 s, at the origin and shifted by 1e4 m.
    let scene = Scene::load(
        "dam_break_2d",
        &sets(&["dp=0.1", "boundary=dbc", "tank.layers=1"]),
    )
    .unwrap();
    let (dp, h, c0) = (scene.dp, scene.h(), scene.c0());
    let steps = 200;
    let base = build_particles::<2>(&scene).unwrap();
    let shifted = |p: &Particles<f64, 2>, off: f64| {
        let mut q = p.clone();
        for x in &mut q.pos {
            x[0] += off;
            x[1] += off;
        }
        q
    };
    let to_f32 = |p: &Particles<f64, 2>| {
        let mut q = Particles::<f32, 2>::new();
        for i in 0..p.len() {
            q.push(
                Vector::<f32, 2>::new(p.pos[i][0] as f32, p.pos[i][1] as f32),
                Vector::<f32, 2>::new(p.vel[i][0] as f32, p.vel[i][1] as f32),
                p.rho[i] as f32,
                p.mass[i] as f32,
                p.kind[i],
            );
            q.normal[i] = Vector::<f32, 2>::new(p.normal[i][0] as f32, p.normal[i][1] as f32);
        }
        q
    };
    let off = 1.0e4;
    let diff = |a: &[[f64; 2]], b: &[[f64; 2]], shift: f64| {
        a.iter()
            .zip(b)
            .map(|(a, b)| ((a[0] - shift - b[0]).powi(2) + (a[1] - shift - b[1]).powi(2)).sqrt())
            .fold(0.0, f64::max)
    };
    // ulp of f32 at 1e4 (2^13 ≤ 1e4 < 2^14): 2^13 · 2^−23 = 9.8e-4 m
    let ulp32 = 2f64.powi(13 - 23);
    for &(name, _) in SCHEMES {
        let eos64 = Tait::new(1000.0, c0, 7, 0.0);
        let eos32 = Tait::new(1000.0f32, c0 as f32, 7, 0.0);
        let prm64 = || params::<f64>(None, 0.0, Some(1e-4), 9.81);
        let prm32 = || params::<f32>(None, 0.0, Some(1e-4), 9.81);
        let r64 = with_scheme!(name, f64, eos64, h, 1e-6, |s| run_lib(
            base.clone(),
            prm64(),
            s,
            steps
        ));
        let Some(r64) = r64 else {
            println!("STABILITY precision {name}: SKIPPED (no library constructor in this build)");
            continue;
        };
        let r64 = r64.unwrap();
        let r64_far = with_scheme!(name, f64, eos64, h, 1e-6, |s| run_lib(
            shifted(&base, off),
            prm64(),
            s,
            steps
        ))
        .unwrap()
        .unwrap();
        let r32 = with_scheme!(name, f32, eos32, h as f32, 1e-6, |s| run_lib(
            to_f32(&base),
            prm32(),
            s,
            steps
        ))
        .unwrap()
        .unwrap();
        let r32_far = with_scheme!(name, f32, eos32, h as f32, 1e-6, |s| run_lib(
            to_f32(&shifted(&base, off)),
            prm32(),
            s,
            steps
        ))
        .unwrap()
        .unwrap();
        let e64_far = diff(&r64_far, &r64, off) / dp;
        let e32 = diff(&r32, &r64, 0.0) / dp;
        let e32_far = diff(&r32_far, &r64, off) / dp;
        // f64 at 1e4 m: coordinates carry a rounding of ε64 · 1e4 = 2e-12 m = 2e-11 dp per
        // operation; over 200 smooth steps (no chaotic amplification yet) it stays many orders
        // below 1e-6 dp.
        assert!(
            e64_far < 1e-6,
            "{name}: f64 at 1e4 m differs by {e64_far} dp"
        );
        // f32 near the origin: coordinates ≤ 5 m round to ε32 · 5 = 6e-7 m = 6e-6 dp per step;
        // 200 steps accumulate at most 1.2e-3 dp.
        assert!(
            e32 < 1.2e-3,
            "{name}: f32 at the origin differs by {e32} dp"
        );
        // f32 at 1e4 m: every position update rounds to half an ulp (4.9e-4 m, while a step
        // moves a particle by at most |v| Δt ≈ 2e-4 m), so after N steps the error is at most
        // N ulp/2 — and it must be finite, not NaN.
        let bound = steps as f64 * ulp32 / 2.0 / dp;
        assert!(
            e32_far.is_finite() && e32_far <= bound,
            "{name}: f32 at 1e4 m differs by {e32_far} dp (bound {bound})"
        );
        println!(
            "STABILITY precision {name}: PASS after {steps} steps max |Δx|: f64 at 1e4 m {e64_far:.2e} dp, f32 at origin {e32:.2e} dp, f32 at 1e4 m {e32_far:.2e} dp (ulp = {:.3} dp)",
            ulp32 / dp
        );
    }
}

#[test]
fn coincident_particles_give_no_nan() {
    // Kernels at r = 0: W, dW/dr, F and ∇W are finite (F is evaluated without dividing by q).
    struct AtZero;
    impl KernelVisitor for AtZero {
        type Output = ();
        fn visit<K: Kernel>(self, kernel: K) {
            fn check<K: Kernel, T: Real>(kernel: K) {
                let k = ScaledKernel::<K, T, 2>::with_kernel(kernel, T::lit(0.013));
                let z = Vector::<T, 2>::zeros();
                let g = k.grad(&z, T::zero());
                assert!(
                    k.w(T::zero()).is_finite()
                        && k.f(T::zero()).is_finite()
                        && k.dw_dr(T::zero()).is_finite()
                        && g.iter().all(|x| x.is_finite()),
                    "{} at r = 0",
                    kernel.name()
                );
                // the Morris Laplacian weight F r²/(r² + 0.01 h²) is 0 at r = 0, and the
                // gradient form has a guarded denominator
                let h2 = T::lit(0.013 * 0.013);
                let w = sph_operators::pair::morris_weight(
                    T::zero(),
                    k.f(T::zero()),
                    T::lit(0.01) * h2,
                );
                assert!(w.is_finite() && w == T::zero());
                let wg = sph_operators::pair::morris_weight_grad(&z, &g, T::zero());
                assert!(wg.is_finite());
            }
            check::<K, f64>(kernel);
            check::<K, f32>(kernel);
        }
    }
    for k in KernelName::ALL {
        k.visit(AtZero);
    }
    println!("STABILITY coincident kernels: PASS W, dW/dr, F, ∇W, Morris weights finite at r = 0");

    // The solver with two particles at exactly the same place (a duplicated lattice particle)
    // in a periodic box: x_ij = 0 enters the pressure, viscous (Laplacian, artificial μ_ij) and
    // diffusion denominators. 50 steps must leave every state finite or stop with an error.
    let n = 20;
    let dp = 1.0 / n as f64;
    for &(name, _) in SCHEMES {
        let mut p = lattice(n, 0.0, 1.0);
        let (x, v) = (p.pos[n * n / 2 + n / 2], Vector::<f64, 2>::new(0.1, 0.0));
        p.vel[n * n / 2 + n / 2] = -v;
        p.push(x, v, 1.0, dp * dp, ParticleKind::Fluid);
        let eos = Tait::new(1.0, 10.0, 1, 0.0);
        let r = with_scheme!(name, f64, eos, 1.3 * dp, 1e-2, |s| run_lib(
            p.clone(),
            params::<f64>(Some((0.0, 1.0)), 0.0, None, 0.0),
            s,
            50
        ));
        let r = r.unwrap_or_else(|| panic!("coincident {name}: no library constructor"));
        // run_lib asserts every state finite after each Ok run. docs/stability.md: every state
        // stayed finite, for every scheme: the coincident pair separates (its x_ij = 0 terms are
        // guarded, zero rather than 0/0) and the 50 steps complete, so an error fails the test.
        if let Err(e) = &r {
            panic!("coincident {name}: the run stopped: {e}");
        }
        // and with artificial viscosity (μ_ij = h v_ij·x_ij/(r² + 0.01 h²)) for the WCSPH family
        if name != "rsph" {
            let s = Wcsph::<f64, 2, _, Q2, _, _>::new(
                eos,
                ArtificialViscosity::new(0.1, 0.0, 0.01),
                NoDiffusion,
                1.3 * dp,
            );
            let r2 = run_lib(
                p.clone(),
                params::<f64>(Some((0.0, 1.0)), 0.0, None, 0.0),
                s,
                50,
            );
            if let Err(e) = &r2 {
                panic!("coincident {name} artificial: the run stopped: {e}");
            }
        }
        println!("STABILITY coincident {name}: PASS 50 steps with a coincident pair: finite state");
    }
}

// ---------------------------------------------------------------------------------------------
// Long-time hydrostatic, h/dx, time step

#[test]
fn long_time_hydrostatic_has_no_drift_or_energy_growth() {
    let target_steps: f64 = std::env::var("SPH_STABILITY_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e4);
    // every scheme, and δ-SPH also with the scene's Fourtakas diffusion (the hydrostatic
    // correction of Molteni's term); failures are collected so that every scheme reports
    let mut failures = Vec::new();
    let schemes = SCHEMES.iter().copied().chain([("delta-sph", "fourtakas")]);
    for scheme in schemes {
        // Δt ≈ 0.2 h / c0 = 0.2 · 0.075 / 9.5 = 1.58e-3 s at dp = 0.05 and the scene's
        // h = 1.5 dp: t_end for the steps
        let t_end = (target_steps * 1.58e-3).max(3.0);
        let mut s = sets(&[
            "dp=0.05",
            &format!("t_end={t_end}"),
            "output.frame_interval=0",
            "output.observe_interval=0.1",
        ]);
        if matches!(scheme.0, "rsph" | "rale-sph") {
            // The scene's MLS kernel correction raises the Riemann schemes' spurious currents
            // in the tank above the bound below (E_kin/(½MgH) 1.3e-3 for R-SPH and 2.3e-3 for
            // R-ALE-SPH, against 2.7e-4 without; docs/stability.md): they run uncorrected.
            s.push("physics.kernel_correction=none".into());
        }
        let Some(scene) = scene_for("hydrostatic", "hydrostatic_2d", scheme, &s) else {
            continue;
        };
        let label = format!("{}/{}", scheme.0, scheme.1);
        let dir = out_dir(&format!("hydro_{}_{}", scheme.0, scheme.1));
        let sum = run_scene(&scene, RunOptions::new(&dir)).unwrap();
        if sum.status != RunStatus::Completed {
            // a divergence must be reported cleanly, and it fails the test
            assert_reported("hydrostatic", &dir, &sum);
            println!(
                "STABILITY hydrostatic {label}: FAIL diverged: {}",
                sum.error.clone().unwrap_or_default()
            );
            failures.push(format!("{label}: {:?}", sum.error));
            continue;
        }
        let c = finite_columns(&dir, "hydrostatic.csv", &["t", "level", "kinetic_energy"]);
        let (rho0, g, depth) = (1000.0, 1.0, 0.9);
        let mass = rho0 * 2.0 * depth;
        let (mut drift, mut ke_max) = (0.0f64, 0.0f64);
        for k in 0..c[0].len() {
            if c[0][k] < 2.0 {
                continue; // gravity ramps up over 1 s, then the column settles
            }
            drift = drift.max((c[1][k] - depth).abs());
            ke_max = ke_max.max(c[2][k]);
        }
        // as tests/hydrostatic.rs in sph-solver: the free surface moves by less than one
        // particle spacing, and spurious currents stay below 0.1 % of ½ M g H — at every
        // sample of the long run, so neither drift nor energy growth accumulates
        let ok = drift <= scene.dp && ke_max <= 1e-3 * 0.5 * mass * g * depth;
        if !ok {
            failures.push(format!("{label}: level drift {drift} m, E_kin {ke_max} J"));
        }
        println!(
            "STABILITY hydrostatic {label}: {} {} steps (t = {t_end:.1} s, wall {:.1} s): max level drift {:.3} dp, max E_kin / (½MgH) = {:.2e}",
            if ok { "PASS" } else { "FAIL" },
            sum.steps,
            sum.wall_seconds,
            drift / scene.dp,
            ke_max / (0.5 * mass * g * depth)
        );
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn every_kernel_from_h_over_dx_1_to_3_completes() {
    // docs/stability.md ("h/dx and kernels"): the Taylor–Green vortex at dp = 0.05 to t = 0.2
    // completes for every scheme, kernel and h/dx ∈ [1, 3] (25/25 per scheme), with no energy
    // growth and no NaN. A divergence, or a skipped scheme, fails the test.
    // CI: both ends and the middle of the range (a run costs ∝ (h/dx)², so 1.5 and 2.5 are over a
    // third of the time); SPH_STABILITY_FULL adds them
    let hdxs: &[f64] = if full_sets() {
        &[1.0, 1.5, 2.0, 2.5, 3.0]
    } else {
        &[1.0, 2.0, 3.0]
    };
    let mut completed = 0;
    for &scheme in SCHEMES {
        let mut line = Vec::new();
        for k in KernelName::ALL {
            for &hdx in hdxs {
                let s = sets(&[
                    "dp=0.05",
                    "t_end=0.2",
                    "output.frame_interval=0",
                    &format!("kernel={}", k.as_str()),
                    &format!("physics.h_over_dp={hdx}"),
                ]);
                let scene = scene_for("h_over_dx", "taylor_green_2d", scheme, &s)
                    .unwrap_or_else(|| panic!("h_over_dx {}: scheme skipped", scheme.0));
                let dir = out_dir(&format!("hdx_{}_{}_{hdx}", scheme.0, k.as_str()));
                let sum = run_scene(&scene, RunOptions::new(&dir)).unwrap();
                let c = finite_columns(&dir, "decay.csv", &["t", "kinetic_energy"]);
                if sum.status != RunStatus::Completed {
                    assert_reported("h_over_dx", &dir, &sum);
                    panic!(
                        "h_over_dx {} {} h/dx={hdx}: diverged at t = {:.3} (docs/stability.md: all complete): {}",
                        scheme.0,
                        k.as_str(),
                        sum.t_reached,
                        sum.error.unwrap_or_default()
                    );
                }
                let growth = c[1].iter().cloned().fold(0.0, f64::max) / c[1][0];
                // the energy bound of the low-viscosity test (no gain beyond the
                // compressional energy plus non-conservative shifting/integration)
                assert!(
                    growth <= 1.05,
                    "{} {} h/dx={hdx}: E_kin ×{growth}",
                    scheme.0,
                    k.as_str()
                );
                completed += 1;
                line.push(format!("{}@{hdx}:ok", k.as_str()));
            }
        }
        println!("STABILITY h_over_dx {}: PASS {}", scheme.0, line.join(" "));
    }
    assert_eq!(
        completed,
        SCHEMES.len() * KernelName::ALL.len() * hdxs.len()
    );
}

#[test]
fn time_steps_above_the_cfl_limit_are_reported_never_nan() {
    for &scheme in SCHEMES {
        let mut line = Vec::new();
        // CFL numbers 0.2 (the scene's), 1 and 2 (the largest a scene accepts), then a fixed step
        // of 5 h/c0 (marked as CFL 5)
        for cfl in [0.2, 1.0, 2.0, 5.0] {
            let mut s = sets(&[
                "dp=0.1",
                "t_end=0.3",
                "output.frame_interval=0.05",
                "boundary=dbc",
                "tank.layers=1",
            ]);
            if cfl <= 2.0 {
                s.push(format!("time.cfl={cfl}"));
            } else {
                let sc = Scene::load("dam_break_2d", &s).unwrap();
                s.push(format!("time.dt_fixed={}", cfl * sc.h() / sc.c0()));
            }
            let Some(scene) = scene_for("cfl", "dam_break_2d", scheme, &s) else {
                break;
            };
            let dir = out_dir(&format!("cfl_{}_{cfl}", scheme.0));
            let sum = run_scene(&scene, RunOptions::new(&dir)).unwrap();
            // whatever happened, every file written is readable and finite
            finite_columns(&dir, "front.csv", &["t", "front"]);
            for e in read_pvd(dir.join("frames.pvd")).unwrap() {
                let f = read_frame(dir.join(&e.file)).unwrap();
                assert!(
                    f.points.iter().flatten().all(|x| x.is_finite()),
                    "NaN in {}",
                    e.file.display()
                );
                assert!(f.scalar("density").unwrap().iter().all(|x| x.is_finite()));
            }
            if cfl <= 0.2 {
                // the scene's CFL number (acoustic Courant number 0.2, within the usual 0.25–0.4
                // of explicit SPH) must run
                assert_eq!(
                    sum.status,
                    RunStatus::Completed,
                    "{} cfl {cfl}: {:?}",
                    scheme.0,
                    sum.error
                );
            }
            if cfl >= 5.0 {
                // c0 Δt = 5 h: sound crosses the whole kernel support in one step, beyond the
                // stability limit of any explicit scheme (Courant number of order 1): the run
                // must stop and say where
                assert_reported("cfl", &dir, &sum);
            }
            if sum.status == RunStatus::Failed {
                assert_reported("cfl", &dir, &sum);
            }
            line.push(format!(
                "cfl={cfl}: {}",
                match sum.status {
                    RunStatus::Completed => "completed".to_string(),
                    _ => format!("reported at step {} ({:.4} s)", sum.steps, sum.t_reached),
                }
            ));
        }
        if !line.is_empty() {
            println!("STABILITY cfl {}: PASS {}", scheme.0, line.join("; "));
        }
    }
}
