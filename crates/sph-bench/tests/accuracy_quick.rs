//! `sph-bench accuracy --quick` (what CI runs): every case runs, the table, CSV and plots are
//! written, a scheme this build lacks is a skipped row rather than an abort.

use std::process::Command;

#[test]
fn quick_sweep_writes_csv_markdown_and_plots() {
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
    for case in [
        "taylor_green",
        "dam_break",
        "poiseuille",
        "hydrostatic",
        "cavity",
    ] {
        let done: Vec<&Vec<&str>> = rows
            .iter()
            .filter(|r| r[col("case")] == case && r[col("status")] == "completed")
            .collect();
        assert!(!done.is_empty(), "{case}: no completed run");
        for r in done {
            let e: f64 = r[col("error")].parse().unwrap();
            let mem: f64 = r[col("peak_rss_mib")].parse().unwrap();
            let pst: f64 = r[col("particle_steps_per_s")].parse().unwrap();
            assert!(e.is_finite() && e >= 0.0 && pst > 0.0, "{case}: {r:?}");
            // a child process holds at least its binary and particle arrays: more than 1 MiB
            assert!(mem > 1.0, "{case}: peak memory {mem} MiB");
        }
        assert!(out.join(format!("accuracy_{case}.png")).exists());
    }
    // the scheme still being added is recorded, not fatal: skipped until it lands, then run
    assert!(rows.iter().any(|r| r[col("scheme")] == "rale-sph"
        && ["skipped", "completed", "failed"].contains(&r[col("status")])));
    let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
    assert!(md.contains("★") && md.contains("Measured order"), "{md}");
}
