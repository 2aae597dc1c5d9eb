//! The solver's integration tests, one module per file of this folder, built as one test binary
//! (`cargo test -p sph-solver --test integration [MODULE::]`): each test file compiled and
//! linked on its own cost CI a minute of build for solver code instantiated again and again.
//! `autotests = false` in Cargo.toml, so a file must be listed here to run:
//! `every_test_file_is_listed` fails for one that is not.

mod cavity;
mod channels;
mod checkpoint;
mod dam_break;
mod distributed;
mod geometry;
mod hydrostatic;
mod kernel_correction;
mod neighbor_seam;
mod open_boundaries;
mod particle_state;
mod precision;
mod probes;
mod taylor_green;
mod tvf;
mod validation_probes;

/// A fresh, empty output folder for one run, `sph_TAG_PID_K` in the temporary folder, with `K`
/// counting the calls: the tests of this binary run at once in one process, and two of them
/// may run the same scene with the same settings (two once shared a folder named after their
/// scene, and one's run rewrote the other's `front.csv` while it was being read).
pub fn fresh_dir(tag: &str) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static CALLS: AtomicUsize = AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("sph_{tag}_{}_{call}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Every `.rs` file beside this one is a module above (with `autotests = false` an unlisted
/// file would be compiled by nobody and its tests would silently never run).
#[test]
fn every_test_file_is_listed() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let main = std::fs::read_to_string(dir.join("main.rs")).unwrap();
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        if path.extension().is_some_and(|e| e == "rs")
            && stem != "main"
            && !main.contains(&format!("\nmod {stem};"))
        {
            missing.push(stem.to_string());
        }
    }
    assert!(
        missing.is_empty(),
        "tests/{missing:?}.rs not listed in tests/main.rs"
    );
}
