//! `sph-bench accuracy --quick` (what CI runs): the table, CSV and plots are written, every run
//! known to complete does, and its error stays within the documented value.
//!
//! The quick grid (`Grid::quick`: Wendland C2, DBC, the scene's h/dx) is deterministic: where a
//! configuration coincides with the documented sweep (dam break at a/10, Poiseuille at L/10)
//! the errors are the sweep's to every printed digit (docs/accuracy_sweep.csv). The values of
//! the other runs (shorter t_end than the sweep) are in docs/accuracy.md, "The quick grid".

use std::process::Command;

/// Where the bound of a case comes from.
///
/// Bounds are the documented value plus 25 % unless a theoretical bound applies. The margin:
/// the runs reproduce exactly on one build, but a legitimate change of summation order (neighbour
/// order, thread blocks, an operator rewritten) perturbs a free-surface or vortical flow
/// chaotically; errors of neighbouring configurations in the sweep differ by about 10 % (dam
/// break: Molteni 0.125 against Fourtakas 0.122, h/dx 1.3 against 1.414: 0.151 against 0.165).
/// 25 % tolerates that, while a regression that doubles an error, or a run that stops, fails.
const MARGIN: f64 = 1.25;

/// The bounds of documented errors: each plus the margin.
fn documented(errors: &[f64]) -> Vec<f64> {
    errors.iter().map(|e| MARGIN * e).collect()
}

/// (case, scheme, largest error of each of its runs in the grid's dp order), for every run of
/// the quick grid that completes (docs/accuracy.md). Each listed run must complete.
fn expected() -> Vec<(&'static str, &'static str, Vec<f64>)> {
    vec![
        // Taylor–Green to t = 0.2 at dp = 1/10, 1/16, 1/20, the L1 of the speed at t_end
        // (documented in docs/accuracy.md).
        ("taylor_green", "wcsph", documented(&[0.284, 0.135, 0.093])),
        (
            "taylor_green",
            "delta-sph",
            documented(&[0.283, 0.134, 0.086]),
        ),
        (
            "taylor_green",
            "rale-sph",
            documented(&[0.321, 0.166, 0.123]),
        ),
        // Dam break, mean |ΔZ| against Martin & Moyce at dp = a/10: documented 0.165, 0.122 and
        // 0.032 (sweep). The dam-break test's tolerance, the experiment's scatter plus one
        // spacing (0.065 + dp/a = 0.165), is met by WCSPH only to 0.1 %, so the documented
        // values set the bounds.
        ("dam_break", "wcsph", documented(&[0.165])),
        ("dam_break", "delta-sph", documented(&[0.122])),
        ("dam_break", "rale-sph", documented(&[0.032])),
        // Poiseuille at L/10 (the scene's h = 1.5 dp, the sweep's ε = 0.01): theory
        // (crates/sph-solver/tests/channels.rs) bounds the start-up profile error by the
        // O(dp/L) position of the no-slip plane, 1/10; documented 0.031 (WCSPH, δ-SPH) and
        // 0.019 (R-ALE-SPH).
        ("poiseuille", "wcsph", vec![0.1]),
        ("poiseuille", "delta-sph", vec![0.1]),
        ("poiseuille", "rale-sph", vec![0.1]),
        // Hydrostatic tank at dp = 0.1 to t = 2.5, at the scene's h = 1.5 dp: DBC puts the
        // effective wall within one smoothing length of the wall particles, so p_bottom is off
        // by O(ρ0 g h), relative h/H = 1.5 · 0.1 / 0.9 = 0.167 (docs/accuracy.md, convergence
        // table); documented 0.059 (WCSPH), 0.037 (δ-SPH). R-ALE-SPH with the low-dissipation
        // Riemann solver keeps the tank's acoustic mode ringing (docs/accuracy.md: errors
        // 0.10–0.30 at the sweep's t_end at h = 1.3 dp; 0.089 at t = 2.5): documented value
        // plus the margin.
        ("hydrostatic", "wcsph", vec![1.5 * 0.1 / 0.9]),
        ("hydrostatic", "delta-sph", vec![1.5 * 0.1 / 0.9]),
        ("hydrostatic", "rale-sph", documented(&[0.0887])),
        // Lid-driven cavity at L/20 to t = 3 (not yet steady), RMS error against Ghia et al.:
        // documented 0.138 (WCSPH) and 0.084 (δ-SPH). R-ALE-SPH on DBC walls is not listed:
        // it diverges at t ≈ 0.3 (docs/accuracy.md, a wall particle reaches 2 ρ0).
        ("cavity", "wcsph", documented(&[0.138])),
        ("cavity", "delta-sph", documented(&[0.084])),
    ]
}

#[test]
fn quick_sweep_completes_within_the_documented_errors() {
    let out = std::env::temp_dir().join(format!("sph_bench_quick_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let st = Command::new(env!("CARGO_BIN_EXE_sph-bench"))
        .args(["accuracy", "--quick", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let csv = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let mut failures = Vec::new();
    for (case, scheme, bounds) in expected() {
        let runs: Vec<&Vec<&str>> = rows
            .iter()
            .filter(|r| r[col("case")] == case && r[col("scheme")] == scheme)
            .collect();
        // three Taylor–Green resolutions (for the convergence fit), one of every other case
        assert_eq!(runs.len(), bounds.len(), "{case} {scheme}: runs {runs:?}");
        let mut errors = Vec::new();
        for (r, &bound) in runs.iter().zip(&bounds) {
            if r[col("status")] != "completed" {
                failures.push(format!("{case} {scheme}: status {:?}", r.join(",")));
                continue;
            }
            let e: f64 = r[col("error")].parse().unwrap();
            let mem: f64 = r[col("peak_rss_mib")].parse().unwrap();
            let pst: f64 = r[col("particle_steps_per_s")].parse().unwrap();
            assert!(e.is_finite() && e >= 0.0 && pst > 0.0, "{case}: {r:?}");
            // a child process holds at least its binary and particle arrays: more than 1 MiB
            assert!(mem > 1.0, "{case}: peak memory {mem} MiB");
            eprintln!(
                "{case} {scheme} dp={}: error {e:.4} (bound {bound:.4})",
                r[col("dp")]
            );
            if e > bound {
                failures.push(format!(
                    "{case} {scheme} dp={}: error {e} above {bound}",
                    r[col("dp")]
                ));
            }
            errors.push(e);
        }
        // The quick Taylor–Green resolutions converge (errors documented above fall by 1.35–2.1×
        // per refinement, order 1.4–1.7 at these coarse dp): each refinement must lower the
        // error.
        if case == "taylor_green"
            && errors.len() == 3
            && !(errors[0] > errors[1] && errors[1] > errors[2])
        {
            failures.push(format!(
                "{case} {scheme}: errors {errors:?} do not fall with dp"
            ));
        }
    }
    // the one run known to diverge must say where, as every failed row does
    for r in rows.iter().filter(|r| r[col("status")] == "failed") {
        let m = r[col("message")];
        assert!(
            m.contains("step") && m.contains("particle"),
            "a failed row must name step and particle: {r:?}"
        );
    }
    assert!(failures.is_empty(), "{failures:#?}");
    for case in [
        "taylor_green",
        "dam_break",
        "poiseuille",
        "hydrostatic",
        "cavity",
    ] {
        assert!(out.join(format!("accuracy_{case}.png")).exists());
    }
    let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
    assert!(md.contains("★") && md.contains("Measured order"), "{md}");
}
