//! Kernel corrections (`physics.kernel_correction`, lecture "SPH - Boundary conditions - kernel
//! corrections"): the hydrostatic tank and the dam break meet the tolerances of the
//! uncorrected runs (tests/hydrostatic.rs, tests/dam_break.rs) with Shepard and MLS corrections,
//! and the pair-averaged correction ½(L_i + L_j)∇W keeps the symmetric pair loop conserving
//! momentum.

use sph_core::{ParticleKind, Particles, Vector};
use sph_io::compare::{front_error, MARTIN_MOYCE_SHIFT};
use sph_io::{read_csv, read_csv_str, RunStatus};
use sph_kernels::{ScaledKernel, WendlandC2};
use sph_neighbors::Periodicity;
use sph_schemes::{ArtificialViscosity, NoDiffusion, Tait, Wcsph, Q2};
use sph_solver::{
    run_scene, DensityMode, Integrator, KernelCorrection, RunOptions, Scene, Solver, SolverParams,
    WallVelocity,
};

const HYDRO_REF: &str = include_str!("../../../data/reference/hydrostatic_tank_adami2012.csv");
const MM: &str = include_str!("../../../data/reference/martin_moyce_1952_n2_2_front.csv");

fn out_dir(name: &str) -> std::path::PathBuf {
    crate::fresh_dir(&format!("kc_{name}"))
}

/// The DBC tank of tests/hydrostatic.rs (dp = 0.05, h = 1.3 dp, δ-SPH with Fourtakas' term) with the
/// given correction, under the same checks; returns the mean p_bottom over t ≥ 2 s.
fn tank(correction: &str) -> f64 {
    let dir = out_dir(&format!("tank_{correction}"));
    let sets: Vec<String> = vec![
        "dp=0.05".into(),
        "t_end=3".into(),
        "boundary=dbc".into(),
        "physics.h_over_dp=1.3".into(),
        "output.frame_interval=3".into(),
        format!("physics.kernel_correction={correction}"),
    ];
    let scene = Scene::load("hydrostatic_2d", &sets).unwrap();
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(
        s.status,
        RunStatus::Completed,
        "{correction}: {:?}",
        s.error
    );
    let named = s.extra.get("kernel_correction").and_then(|v| v.as_str());
    assert_eq!(named, Some(correction), "the summary names the correction");
    let p_floor = read_csv_str(HYDRO_REF).unwrap().column("p_exact").unwrap()[0];
    let (rho0, g, depth, h) = (1000.0, 1.0, 0.9, scene.h());
    let t = read_csv(dir.join("hydrostatic.csv")).unwrap();
    let (time, p, level, ke) = (
        t.column("t").unwrap(),
        t.column("p_bottom").unwrap(),
        t.column("level").unwrap(),
        t.column("kinetic_energy").unwrap(),
    );
    let mass = rho0 * 2.0 * depth;
    let (mut sum, mut n, mut ke_max, mut dl_max) = (0.0, 0, 0.0f64, 0.0f64);
    for k in 0..time.len() {
        if time[k] < 2.0 {
            continue; // gravity ramps up over 1 s, then the column settles
        }
        // the tolerances of tests/hydrostatic.rs: DBC places the effective wall within h of the
        // wall particles (±ρ0 g h at the floor), the surface holds to one spacing, spurious
        // currents stay below 0.1 % of ½ M g H
        assert!(
            (p[k] - p_floor).abs() <= rho0 * g * h,
            "{correction}: t = {}: p_bottom = {}",
            time[k],
            p[k]
        );
        assert!(
            (level[k] - depth).abs() <= scene.dp,
            "{correction}: t = {}: level {}",
            time[k],
            level[k]
        );
        assert!(
            ke[k] <= 1e-3 * 0.5 * mass * g * depth,
            "{correction}: t = {}: E_kin = {}",
            time[k],
            ke[k]
        );
        sum += p[k];
        n += 1;
        ke_max = ke_max.max(ke[k]);
        dl_max = dl_max.max((level[k] - depth).abs());
    }
    let mean = sum / n as f64;
    // the pressure of the top rows at t = 3 s against ρ0 g (level − y), in the middle of the
    // tank (|x − 1| < 0.5, away from the side walls)
    let pvd = sph_io::read_pvd(dir.join("frames.pvd")).unwrap();
    let f = sph_io::read_frame(dir.join(&pvd.last().unwrap().file)).unwrap();
    let (kind, pr) = (f.scalar("kind").unwrap(), f.scalar("pressure").unwrap());
    let mid: Vec<(f64, f64)> = (0..f.len())
        .filter(|&i| kind[i] == 0.0 && (f.points[i][0] - 1.0).abs() < 0.5)
        .map(|i| (f.points[i][1], pr[i]))
        .collect();
    let top = mid.iter().map(|q| q.0).fold(f64::NEG_INFINITY, f64::max);
    let rows: Vec<String> = (0..3)
        .map(|row| {
            let y = top - row as f64 * scene.dp;
            let sel: Vec<f64> = mid
                .iter()
                .filter(|q| (q.0 - y).abs() < 0.5 * scene.dp)
                .map(|q| q.1 - rho0 * g * (top + 0.5 * scene.dp - q.0))
                .collect();
            format!("{:+.2}", sel.iter().sum::<f64>() / sel.len() as f64)
        })
        .collect();
    eprintln!(
        "tank {correction}: t = 3 s, top three rows p − ρ0 g (level − y) = {} Pa \
         (ρ0 g dp/2 = {} Pa at the top row)",
        rows.join(", "),
        0.5 * rho0 * g * scene.dp
    );
    eprintln!(
        "tank {correction}: mean p_bottom {mean:.2} Pa (exact {p_floor}), max |level − H| \
         {:.3} dp, max E_kin {ke_max:.2e} J, {} steps",
        dl_max / scene.dp,
        s.steps
    );
    mean
}

/// The tank holds with either correction, and each moves the floor pressure the way its bulk
/// value of L predicts. In equilibrium the discrete pressure force balances gravity only up to
/// the lattice moment m = Σ_j V_j y_ji² F(r_ij) of the kernel (0.974 for Wendland C2 at
/// h = 1.3 dp, tests/hydrostatic.rs), so the uncorrected column needs a 1/m steeper pressure
/// gradient: ρ0 g H/m ≈ 924 Pa of the measured 925 Pa. MLS makes L_i M_i = I, which removes
/// that excess: the floor pressure must come closer to ρ0 g H than half the uncorrected
/// excess (what remains is DBC's wall offset). Shepard divides the gradient by the bulk
/// γ = Σ_j V_j W_ij > 1 (the lattice sum, 1.0105), so the column needs a γ times steeper
/// gradient and the floor pressure rises.
#[test]
fn hydrostatic_tank_holds_with_shepard_and_mls() {
    let dp = 0.05;
    let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3 * dp);
    let (mut moment, mut gamma) = (0.0, 0.0);
    for a in -4..=4 {
        for b in -4..=4 {
            let x = Vector::<f64, 2>::new(a as f64, b as f64) * dp;
            let r = x.norm();
            if r < k.radius() {
                moment += dp * dp * x.y * x.y * k.f(r);
                gamma += dp * dp * k.w(r);
            }
        }
    }
    let exact = 1000.0 * 1.0 * 0.9;
    let plain = tank("none");
    let shepard = tank("shepard");
    let mls = tank("mls");
    eprintln!(
        "lattice moment m = {moment:.4} (ρ0 g H/m = {:.1} Pa), bulk γ = {gamma:.4}; p_bottom: \
         none {plain:.2}, shepard {shepard:.2} ({:+.2}), mls {mls:.2} ({:+.2}) Pa",
        exact / moment,
        shepard - plain,
        mls - plain
    );
    assert!(
        moment < 1.0 && gamma > 1.0,
        "the lattice errors this test relies on"
    );
    assert!(
        (mls - exact).abs() < 0.5 * (plain - exact).abs(),
        "MLS p_bottom {mls} Pa, uncorrected {plain} Pa"
    );
    assert!(
        shepard > plain,
        "Shepard p_bottom {shepard} Pa, uncorrected {plain} Pa"
    );
}

/// The dam break of tests/dam_break.rs (dp = a/20, WCSPH, one DBC wall layer) with the given
/// correction: (mean, max) |ΔZ| of the front against Martin & Moyce.
fn dam_break(correction: &str) -> (f64, f64) {
    let dir = out_dir(&format!("dam_{correction}"));
    let sets: Vec<String> = vec![
        "dp=0.05".into(),
        "t_end=0.8".into(),
        "output.frame_interval=0".into(),
        // WCSPH on one DBC layer, whatever the scene's shipped models
        "scheme=wcsph".into(),
        "physics.diffusion=none".into(),
        "boundary=dbc".into(),
        "tank.layers=1".into(),
        format!("physics.kernel_correction={correction}"),
    ];
    let scene = Scene::load("dam_break_2d", &sets).unwrap();
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(
        s.status,
        RunStatus::Completed,
        "{correction}: {:?}",
        s.error
    );
    // particle masses never change in WCSPH: the fluid mass is conserved exactly
    assert_eq!(s.mass_error, 0.0);
    let a = s.extra_f64("column_width").unwrap();
    let g = s.extra_f64("gravity").unwrap();
    let sim = read_csv(dir.join("front.csv")).unwrap();
    let e = front_error(&sim, &read_csv_str(MM).unwrap(), a, g, MARTIN_MOYCE_SHIFT).unwrap();
    assert_eq!(e.points, 15, "every experimental point is covered");
    eprintln!(
        "dam break {correction}: mean |ΔZ| = {:.4}, max {:.4}, {} steps",
        e.mean, e.max, s.steps
    );
    (e.mean, e.max)
}

/// The tolerances of tests/dam_break.rs: digitisations of the experiment differ by up to 0.065
/// in Z and the front is resolved to one spacing, 0.05 in Z at dp = a/20; their sum bounds the
/// mean error, twice it the largest.
#[test]
fn dam_break_front_matches_martin_moyce_with_shepard_and_mls() {
    const MEAN_TOL: f64 = 0.065 + 0.05;
    const MAX_TOL: f64 = 2.0 * (0.065 + 0.05);
    let (plain_mean, _) = dam_break("none");
    for c in ["shepard", "mls"] {
        let (mean, max) = dam_break(c);
        eprintln!(
            "dam break {c}: mean |ΔZ| {:+.4} against none",
            mean - plain_mean
        );
        assert!(
            mean < MEAN_TOL && max < MAX_TOL,
            "{c}: mean {mean}, max {max}"
        );
    }
}

type Scheme = Wcsph<f64, 2, Tait<f64>, Q2, ArtificialViscosity<f64>, NoDiffusion>;

/// A wall-free, gravity-free periodic box [0, 1]² holding a trapezoidal blob of fluid (no
/// mirror symmetry, so the corrections of its free surface do not cancel by symmetry) with a
/// swirling, translating velocity field and a density perturbation, so that pressures and
/// their corrections vary along the surface.
fn blob(correction: KernelCorrection) -> Solver<f64, 2, WendlandC2, Scheme> {
    let (dp, rho0, c0) = (0.02, 1000.0, 20.0);
    let eos = Tait::new(rho0, c0, 7, 0.0);
    let mut p = Particles::<f64, 2>::new();
    for a in 0..20 {
        for b in 0..14 {
            let x =
                Vector::<f64, 2>::new(0.3 + (a as f64 + 0.5) * dp, 0.35 + (b as f64 + 0.5) * dp);
            if x.x + 0.8 * x.y > 0.95 {
                continue;
            }
            let (u, w) = ((x.x - 0.5) * 12.0, (x.y - 0.5) * 12.0);
            let v = Vector::<f64, 2>::new(0.3 - 0.8 * w.sin(), -0.2 + 0.6 * u.sin());
            let rho = rho0 * (1.0 + 0.004 * (u + 0.5 * w).cos());
            p.push(x, v, rho, rho0 * dp * dp, ParticleKind::Fluid);
        }
    }
    let params = SolverParams {
        gravity: Vector::zeros(),
        gravity_ramp: None,
        cfl: 0.2,
        integrator: Integrator::Verlet,
        verlet_interval: 40,
        dt_fixed: None,
        density: DensityMode::Continuity,
        periodicity: Periodicity::new(
            [true, true],
            Vector::<f64, 2>::zeros(),
            Vector::<f64, 2>::new(1.0, 1.0),
        )
        .unwrap(),
        resort_interval: 20,
        surface_shepard: 0.0,
        wall_velocity: WallVelocity::Prescribed,
        shifting: 0.0,
        shifting_surface: Default::default(),
        kernel_correction: correction,
        background_pressure: None,
        pressure_offset: sph_solver::PressureOffset::None,
    };
    let scheme = Wcsph::new(
        eos,
        ArtificialViscosity::new(0.1, 0.0, 0.01),
        NoDiffusion,
        1.3 * dp,
    );
    Solver::new(p, params, scheme, sph_boundary::Dbc).unwrap()
}

/// Σ_i m_i v_i.
fn momentum(s: &Solver<f64, 2, WendlandC2, Scheme>) -> Vector<f64, 2> {
    let p = s.particles();
    p.vel.iter().zip(&p.mass).map(|(v, m)| v * *m).sum()
}

/// Pressure-force sums over all pairs of the current state with the solver's last corrections
/// L: (Σ_i Σ_j m_i m_j |P_ij| |½(L_i + L_j)∇W_ij|, |Σ_i Σ_j m_i m_j P_ij ½(L_i + L_j)∇W_ij|,
/// |Σ_i Σ_j m_i m_j P_ij L_i ∇W_ij|): the scale of the pair forces, the net force of the
/// pair-averaged correction the solver uses, and the net force a one-sided correction L_i∇W_ij
/// would exert.
fn pressure_sums(s: &Solver<f64, 2, WendlandC2, Scheme>) -> (f64, f64, f64) {
    let p = s.particles();
    let l = s.kernel_corrections();
    let k = s.kernel();
    let per = Periodicity::new(
        [true, true],
        Vector::<f64, 2>::zeros(),
        Vector::<f64, 2>::new(1.0, 1.0),
    )
    .unwrap();
    let (mut scale, mut avg, mut one) = (0.0, Vector::<f64, 2>::zeros(), Vector::zeros());
    for i in 0..p.len() {
        for j in 0..p.len() {
            let x_ij = per.displacement(&p.pos[i], &p.pos[j]);
            let r = x_ij.norm();
            if i == j || r >= k.radius() {
                continue;
            }
            let g = x_ij * (-k.f(r));
            let p_ij =
                p.pressure[i] / (p.rho[i] * p.rho[i]) + p.pressure[j] / (p.rho[j] * p.rho[j]);
            let mm = p.mass[i] * p.mass[j];
            let g_avg = (l[i] * g + l[j] * g) * 0.5;
            scale += mm * p_ij.abs() * g_avg.norm();
            avg += g_avg * (mm * p_ij);
            one += l[i] * g * (mm * p_ij);
        }
    }
    (scale, avg.norm(), one.norm())
}

/// Momentum conservation with the correction on. The pair-averaged gradient ½(L_i + L_j)∇W_ij
/// is antisymmetric, so each pair's forces cancel in the symmetric loop, and Verlet's
/// v^{n+1} = v^{n−1} + 2Δt a^n carries Σ m a = 0 over to Σ m v: the total momentum of the
/// wall-free, gravity-free box changes by round-off only. Bound: per step, each particle's
/// accumulated acceleration and velocity update round at relative ε (f64, 2.2e-16) over its
/// ~20 pair terms, so |ΔP| ≤ steps · 64 ε (2Δt F + Σ m|v|), F = Σ m_i m_j |P_ij ∇̃W_ij| the
/// pressure pair-force scale (viscous forces are smaller here; factor 64 covers them and the
/// term count). The same sums with a one-sided correction L_i∇W_ij show a net force many
/// orders above that bound: the test would catch a non-antisymmetric correction.
#[test]
fn momentum_is_conserved_with_shepard_and_mls() {
    for c in [KernelCorrection::Shepard, KernelCorrection::Mls] {
        let mut s = blob(c);
        let p0 = momentum(&s);
        let steps = 300;
        let (mut f_max, mut v_max, mut one_sided, mut t) = (0.0f64, 0.0f64, 0.0f64, 0.0);
        for k in 0..steps {
            t += s.step().unwrap();
            if k % 50 == 0 || k + 1 == steps {
                let (scale, net, one) = pressure_sums(&s);
                // the pair-averaged form cancels pair by pair, to the round-off of the sum
                assert!(
                    net <= 1e-12 * scale,
                    "{c:?}: net pair force {net} of {scale}"
                );
                f_max = f_max.max(scale);
                one_sided = one_sided.max(one);
                let mv: f64 = s
                    .particles()
                    .vel
                    .iter()
                    .zip(&s.particles().mass)
                    .map(|(v, m)| v.norm() * m)
                    .sum();
                v_max = v_max.max(mv);
            }
        }
        assert!(
            s.kernel_corrections()
                .iter()
                .any(|l| (l - sph_core::Matrix::<f64, 2>::identity()).norm() > 0.2),
            "{c:?}: the free surface is corrected"
        );
        let dp = (momentum(&s) - p0).norm();
        let dt = s.last_dt();
        let bound = steps as f64 * 64.0 * f64::EPSILON * (2.0 * dt * f_max + v_max);
        eprintln!(
            "{c:?}: |ΔP| = {dp:.2e} after {steps} steps (t = {t:.3} s), bound {bound:.2e}; \
             one-sided correction: net force {one_sided:.2e} N, × t = {:.2e}",
            one_sided * t
        );
        assert!(
            dp <= bound,
            "{c:?}: momentum changed by {dp}, bound {bound}"
        );
        assert!(
            one_sided * t > 1e3 * bound,
            "{c:?}: the one-sided form would conserve too"
        );
    }
}
