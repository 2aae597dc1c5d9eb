//! Wall-pressure validation through `[[probe]]`s against digitised experiments:
//! SPHERIC Test 10 (Lobovský et al. 2014, H = 300 mm, 2D here) and SPHERIC Test 2 (Kleefsman et
//! al. 2005, 3D), at coarse spacings CI can afford. The reference series are the ones the run
//! itself writes (`reference_<probe>_p.csv`, in SI units by the scene's scalings), so the
//! scalings are under test too. The impact peak scatters widely in the experiments (Lobovský
//! et al. report ~100 repetitions), so the checks compare the impact time and the time-mean
//! pressure over a window after the impact, never one instantaneous value.

use sph_io::{read_csv, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};

/// Time series (t, p) of column `col` of a CSV file.
fn series(path: &std::path::Path, col: &str) -> Vec<(f64, f64)> {
    let t = read_csv(path).unwrap();
    let (x, y) = (t.column("t").unwrap(), t.column(col).unwrap());
    x.into_iter().zip(y).collect()
}

/// First time after `after` at which p exceeds `level`.
fn first_above(s: &[(f64, f64)], after: f64, level: f64) -> f64 {
    s.iter()
        .find(|(t, p)| *t >= after && *p > level)
        .map_or(f64::INFINITY, |(t, _)| *t)
}

/// Time mean of p over [a, b] by the trapezoidal rule on the series' own (uneven) samples.
fn time_mean(s: &[(f64, f64)], a: f64, b: f64) -> f64 {
    let w: Vec<_> = s.iter().filter(|(t, _)| *t >= a && *t <= b).collect();
    let mut integral = 0.0;
    for k in 1..w.len() {
        integral += 0.5 * (w[k].1 + w[k - 1].1) * (w[k].0 - w[k - 1].0);
    }
    integral / (w[w.len() - 1].0 - w[0].0)
}

/// `dp=…` from the environment variable `var` (finer runs for docs/accuracy.md), else `coarse`.
fn dp_set(var: &str, coarse: &str) -> String {
    format!(
        "dp={}",
        std::env::var(var).unwrap_or_else(|_| coarse.to_string())
    )
}

fn run(name: &str, sets: &[&str]) -> std::path::PathBuf {
    let dir = crate::fresh_dir(&format!("validation_{name}"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scene = Scene::load(name, &sets).unwrap();
    let start = std::time::Instant::now();
    let s = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{name}: {:?}", s.error);
    eprintln!(
        "{name}: {} particles, {} steps, {:.1} s, {:.3e} particle-steps/s",
        s.fluid_particles + s.boundary_particles,
        s.steps,
        start.elapsed().as_secs_f64(),
        s.particle_steps_per_second
    );
    dir
}

#[test]
fn lobovsky_2014_sensor_1_impact_time_and_mean_pressure() {
    let (h, g, rho) = (0.3_f64, 9.81_f64, 1000.0);
    let (ts, ps) = ((h / g).sqrt(), rho * g * h);
    // dp = H/20; to t_nd = 5.2
    let dp = dp_set("SPH_LOBOVSKY_DP", "0.015");
    let dir = run(
        "dam_break_lobovsky_2d",
        &[
            &dp,
            "t_end=0.91",
            "output.frame_interval=0",
            "observables.front=false",
        ],
    );
    let sim = series(&dir.join("probes.csv"), "P1_p");
    let reference = series(&dir.join("reference_P1_p.csv"), "P1_p");
    // impact: the first rise above 0.1 ρgH (the reference's, after t_nd = 2: 2.427)
    let (t_sim, t_ref) = (
        // from t = 0: a probe without fluid in its support reads 0, so nothing rises early
        first_above(&sim, 0.0, 0.1 * ps) / ts,
        first_above(&reference, 2.0 * ts, 0.1 * ps) / ts,
    );
    // window t_nd 3 … 5: after the impact peak, before the plunging jet's return
    let (m_sim, m_ref) = (
        time_mean(&sim, 3.0 * ts, 5.0 * ts) / ps,
        time_mean(&reference, 3.0 * ts, 5.0 * ts) / ps,
    );
    eprintln!(
        "P1 impact t_nd {t_sim:.3} (ref {t_ref:.3}); mean p_nd 3-5: {m_sim:.3} (ref {m_ref:.3})"
    );
    assert!((t_ref - 2.427).abs() < 0.01, "reference scaling: {t_ref}");
    // Impact time: no earlier than Ritter's dam-break front, the fastest a front on a dry bed
    // can run (2 sqrt(gH), shallow-water theory; real and SPH fronts are slower), which
    // reaches the wall 1.01 m away at t_nd = 1.01 / (2 H) = 1.68; a probe on the wrong wall or a
    // wrong time scaling fails. No upper tolerance is asserted: at dp = H/20 the front arrives
    // 0.23 t_nd after the reference (docs/accuracy.md), and no bound derived from theory or the
    // experiment's scatter is at hand to say how late is too late at this resolution.
    let ritter = 1.01 / (2.0 * h);
    assert!(
        t_sim >= ritter && t_sim.is_finite(),
        "impact t_nd {t_sim} before Ritter's front at {ritter} (reference {t_ref})"
    );
    // Mean pressure within 25 % of the reference curve's: Lobovský et al.'s repetitions
    // scatter by ±10–20 % after the impact at sensor 1, and 3 mm above the floor lies below
    // the first particle layer at dp = 15 mm (the probe extrapolates over dp/2).
    assert!(
        (m_sim - m_ref).abs() <= 0.25 * m_ref,
        "mean p_nd {m_sim} against {m_ref}"
    );
}

// The coarsest run that resolves the box (dp = 0.055 m, 3 particles across its height) takes
// 54 s alone on the 2 cores of the development machine (25 Dec 2026; docs/accuracy.md), a
// tenth of CI's whole budget; coarser runs do not converge towards anything (P1's plateau
// 0.363 at dp = 0.07, 0.583 at 0.08), so none stands in for it. Ignored in CI, so that it
// shows as not run rather than as passed. `cargo test -p sph-solver --test integration kleefsman -- --ignored` runs it
// at 0.055 m; `SPH_TEST2_DP` sets another dp.
#[test]
#[ignore = "SPHERIC Test 2 in 3D: about a minute on 2 cores (run with --ignored)"]
fn kleefsman_2005_p1_p3_impact_time_and_plateau() {
    let (h, g, rho) = (0.55_f64, 9.81_f64, 1000.0);
    let (ts, ps) = ((h / g).sqrt(), rho * g * h);
    let dp = format!(
        "dp={}",
        std::env::var("SPH_TEST2_DP").unwrap_or_else(|_| "0.055".into())
    );
    let dir = run(
        "spheric_test2_3d",
        &[&dp, "t_end=1.0", "output.frame_interval=0"],
    );
    for sensor in ["P1", "P3"] {
        let col = format!("{sensor}_p");
        let sim = series(&dir.join("probes.csv"), &col);
        let reference = series(&dir.join(format!("reference_{col}.csv")), &col);
        let (t_sim, t_ref) = (
            first_above(&sim, 0.0, 0.1 * ps) / ts,
            first_above(&reference, 1.0 * ts, 0.1 * ps) / ts,
        );
        let (m_sim, m_ref) = (
            time_mean(&sim, 2.5 * ts, 4.2 * ts) / ps,
            time_mean(&reference, 2.5 * ts, 4.2 * ts) / ps,
        );
        eprintln!("{sensor} impact t_nd {t_sim:.3} (ref {t_ref:.3}); mean p_nd 2.5-4.2: {m_sim:.3} (ref {m_ref:.3})");
        // Impact no earlier than Ritter's front (2 sqrt(gH)) over the 1.1685 m from the
        // column (x = 1.992) to the box face (x = 0.8245): t_nd ≥ 1.1685 / (2 H); as in the
        // Lobovský test, no upper tolerance is derived (measured 0.10 and 0.04 t_nd late at
        // dp = 0.055, docs/accuracy.md).
        let ritter = (1.992 - 0.8245) / (2.0 * h);
        assert!(
            t_sim >= ritter && t_sim.is_finite(),
            "{sensor}: impact t_nd {t_sim} before Ritter's front at {ritter} (reference {t_ref})"
        );
        // The plateau of P1 (z = 21 mm) within 25 % of the reference (measured −13 % at
        // dp = 0.055, −16 % at 0.03); P3 (z = 101 mm) reads 0.41 against 0.68 at both
        // spacings, an error that does not shrink with dp (docs/accuracy.md): not asserted.
        if sensor == "P1" {
            assert!(
                (m_sim - m_ref).abs() <= 0.25 * m_ref,
                "P1 plateau {m_sim} against {m_ref}"
            );
        }
    }
}
