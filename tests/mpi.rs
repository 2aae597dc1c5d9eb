//! `mpirun -n 2 sph run SCENE` (the `mpi` feature; `.ci/run` runs these with Open MPI on
//! loopback): the same run as on one rank to round-off, one set of output files written by
//! rank 0, a failure on any rank ending every rank with its message, a checkpoint of a
//! one-rank run continued on two ranks, and a 2-rank run stopped by Ctrl-C continued bit for
//! bit.
#![cfg(feature = "mpi")]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// One `mpirun` at a time: the ranks poll for messages while they wait, so two runs of 2 ranks
/// each on a 2-core machine take turns slowly (the six tests: 45 s side by side, 19 s one
/// after another). Each test holds this for its whole length; a failed test does not block the
/// others (a poisoned lock is still taken).
fn one_mpirun_at_a_time() -> MutexGuard<'static, ()> {
    static MPIRUN: Mutex<()> = Mutex::new(());
    MPIRUN.lock().unwrap_or_else(|e| e.into_inner())
}

/// `mpirun` with what a root CI container needs: loopback shared memory, more ranks than
/// cores allowed.
fn mpirun() -> Option<Command> {
    let ok = Command::new("mpirun").arg("--version").output().is_ok();
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "mpirun not found: .ci/run installs Open MPI (openmpi-bin)"
        );
        eprintln!("SKIPPED: mpirun not found");
        return None;
    }
    let mut c = Command::new("mpirun");
    c.args([
        "--allow-run-as-root",
        "--oversubscribe",
        "--mca",
        "btl",
        "self,vader",
    ]);
    Some(c)
}

/// Run to completion or kill after `limit` (a hung rank fails the test instead of CI).
fn finish(mut c: Command, limit: Duration) -> (i32, String, String) {
    let mut child = c
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("no exit within {limit:?}: a rank hangs");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph_mpi_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn sph_args(out: &Path, sets: &[&str]) -> Vec<String> {
    scene_args("dam_break_2d", out, sets)
}

fn scene_args(scene: &str, out: &Path, sets: &[&str]) -> Vec<String> {
    let mut a = vec![
        "run".to_string(),
        scene.into(),
        "--quiet".into(),
        "--threads".into(),
        "1".into(),
        "--out".into(),
        out.display().to_string(),
    ];
    for s in sets {
        a.push("--set".into());
        a.push(s.to_string());
    }
    a
}

fn on_ranks(ranks: usize, out: &Path, sets: &[&str]) -> Option<(i32, String, String)> {
    scene_on_ranks("dam_break_2d", ranks, out, sets)
}

fn scene_on_ranks(
    scene: &str,
    ranks: usize,
    out: &Path,
    sets: &[&str],
) -> Option<(i32, String, String)> {
    let mut c = mpirun()?;
    c.args(["-n", &ranks.to_string(), env!("CARGO_BIN_EXE_sph")]);
    c.args(scene_args(scene, out, sets));
    Some(finish(c, Duration::from_secs(300)))
}

fn one_rank(out: &Path, sets: &[&str]) -> (i32, String, String) {
    scene_on_one_rank("dam_break_2d", out, sets)
}

fn scene_on_one_rank(scene: &str, out: &Path, sets: &[&str]) -> (i32, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sph"));
    c.args(scene_args(scene, out, sets));
    finish(c, Duration::from_secs(300))
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Rows of a CSV file as numbers (header dropped).
fn rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// The largest relative difference of two tables of the same shape.
fn max_relative(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len(), "row counts");
    let mut m = 0.0f64;
    for (ra, rb) in a.iter().zip(b) {
        for (x, y) in ra.iter().zip(rb) {
            m = m.max((x - y).abs() / x.abs().max(y.abs()).max(1e-300));
        }
    }
    m
}

/// A dam break on mDBC walls (δ-SPH, Verlet), about 4,500 particles and 600 steps.
const DAM: &[&str] = &[
    "dp=0.025",
    "t_end=0.05",
    "output.frame_interval=0.025",
    "output.observe_interval=0.005",
    "observables.decay=true",
];

/// A shallow layer along a long tank on 4 MPI ranks: the bisection cuts 4 strips, and each
/// strip's halo goes point to point to the strips beside it alone (a strip at the end has one
/// neighbour, one in the middle two); the run is the one-rank run to round-off (the bound of
/// the two-rank test below).
#[test]
fn four_strips_on_four_ranks_exchange_with_their_neighbours_alone() {
    let _one = one_mpirun_at_a_time();
    const STRIPS: &[&str] = &[
        "dp=0.025",
        "t_end=0.02",
        "tank.max=[5.0, 1.0]",
        "fluid=[{ min = [0.0, 0.0], max = [5.0, 0.25] }]",
        "output.frame_interval=0",
        "output.observe_interval=0.005",
        "observables.decay=true",
    ];
    let (one, four) = (tmp("strips_one"), tmp("strips_four"));
    let (code, _, err) = one_rank(&one, STRIPS);
    assert_eq!(code, 0, "{err}");
    let Some((code, _, err)) = on_ranks(4, &four, STRIPS) else {
        return;
    };
    assert_eq!(code, 0, "{err}");
    let (s1, s4) = (summary(&one), summary(&four));
    assert_eq!(s1["steps"], s4["steps"]);
    assert_eq!(s4["ranks"], 4.0);
    assert_eq!(s4["halo_peers_max"], 2.0, "{s4}");
    for csv in ["front.csv", "decay.csv"] {
        let d = max_relative(&rows(&one.join(csv)), &rows(&four.join(csv)));
        assert!(d < 1e-9, "{csv}: relative difference {d:e}");
    }
    for d in [&one, &four] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn two_ranks_give_the_one_rank_run_to_round_off() {
    let _one = one_mpirun_at_a_time();
    let (one, two) = (tmp("one"), tmp("two"));
    let (code, _, err) = one_rank(&one, DAM);
    assert_eq!(code, 0, "{err}");
    let Some((code, stdout, err)) = on_ranks(2, &two, DAM) else {
        return;
    };
    assert_eq!(code, 0, "{err}");
    // rank 0 alone prints
    assert_eq!(stdout.matches("completed").count(), 1, "{stdout}");
    let (s1, s2) = (summary(&one), summary(&two));
    assert_eq!(s1["steps"], s2["steps"]);
    assert_eq!(s2["ranks"], 2.0);
    let counts: Vec<f64> = s2["rank_particles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_f64().unwrap())
        .collect();
    let total =
        s1["fluid_particles"].as_f64().unwrap() + s1["boundary_particles"].as_f64().unwrap();
    assert_eq!(counts.iter().sum::<f64>(), total);
    assert!(
        counts.iter().all(|&c| c > 0.3 * total),
        "balance: {counts:?}"
    );
    // the front and the kinetic energy: sums over the same particles in another order, so
    // the runs differ by round-off grown over 600 steps (measured 1e-13 dp in positions with
    // the thread ranks of sph-solver's distributed tests); 1e-9 relative is far below any
    // missing pair term
    for csv in ["front.csv", "decay.csv"] {
        let d = max_relative(&rows(&one.join(csv)), &rows(&two.join(csv)));
        assert!(d < 1e-9, "{csv}: relative difference {d:e}");
    }
    // one frame series, written once
    let pvd = std::fs::read_to_string(two.join("frames.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 3, "{pvd}");
    for d in [&one, &two] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The channel with an inlet and an outlet on 2 MPI ranks: the same particles created and
/// removed (the ranks sum the passed masses and number new particles by their parents' ids,
/// sph-solver's distributed tests), so `flux.csv` (masses and fluid particle count) and the
/// final counts are the one-rank run's to round-off (measured 1e-13 dp in positions with
/// thread ranks).
#[test]
fn an_open_channel_on_two_ranks_gives_the_one_rank_flux() {
    let _one = one_mpirun_at_a_time();
    let (one, two) = (tmp("open_one"), tmp("open_two"));
    let sets = [
        "t_end=0.3",
        "output.frame_interval=0",
        "output.observe_interval=0.05",
    ];
    let channel = "channel_inlet_outlet_2d";
    let (code, _, err) = scene_on_one_rank(channel, &one, &sets);
    assert_eq!(code, 0, "{err}");
    let Some((code, _, err)) = scene_on_ranks(channel, 2, &two, &sets) else {
        return;
    };
    assert_eq!(code, 0, "{err}");
    let (s1, s2) = (summary(&one), summary(&two));
    assert_eq!(s1["steps"], s2["steps"]);
    assert_eq!(s1["fluid_particles_end"], s2["fluid_particles_end"]);
    let inflow = s2["inflow_mass"].as_f64().unwrap();
    assert!(inflow > 0.0, "{s2}");
    assert!((inflow - s1["inflow_mass"].as_f64().unwrap()).abs() < 1e-9 * inflow);
    let d = max_relative(&rows(&one.join("flux.csv")), &rows(&two.join("flux.csv")));
    assert!(d < 1e-9, "flux.csv: relative difference {d:e}");
    for d in [&one, &two] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_diverging_run_fails_on_every_rank_with_its_message() {
    let _one = one_mpirun_at_a_time();
    let out = tmp("diverge");
    // a fixed step about 100 times the CFL one: the state explodes within a few steps
    let sets = [
        "dp=0.05",
        "t_end=0.5",
        "time.dt_fixed=0.01",
        "output.frame_interval=0",
    ];
    let Some((code, _, err)) = on_ranks(2, &out, &sets) else {
        return;
    };
    assert_ne!(code, 0, "{err}");
    let s = summary(&out);
    assert_eq!(s["status"], "failed", "{s}");
    let msg = s["error"].as_str().unwrap();
    assert!(msg.starts_with("rank "), "{msg}");
    assert!(err.contains(msg), "the message is printed: {err}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_bad_scene_ends_every_rank_with_one_message() {
    let _one = one_mpirun_at_a_time();
    let out = tmp("bad");
    let Some((code, _, err)) = on_ranks(2, &out, &["physics.alfa=0.1"]) else {
        return;
    };
    assert_ne!(code, 0, "{err}");
    // rank 0 alone prints it
    assert_eq!(err.matches("unknown field `alfa`").count(), 1, "{err}");
    assert!(!out.join("summary.json").exists());
    // f32 runs on one rank only: refused on every rank before the run, one message
    let Some((code, _, err)) = on_ranks(2, &out, &["precision=f32"]) else {
        return;
    };
    assert_ne!(code, 0, "{err}");
    assert_eq!(
        err.matches("several ranks are f64 runs").count(),
        1,
        "{err}"
    );
    assert!(err.contains("precision"), "{err}");
}

#[test]
fn a_one_rank_checkpoint_continues_on_two_ranks() {
    let _one = one_mpirun_at_a_time();
    let (straight, split) = (tmp("straight"), tmp("split"));
    let base = [
        "dp=0.025",
        "output.frame_interval=0",
        "output.observe_interval=0.005",
    ];
    let mut sets = base.to_vec();
    sets.push("t_end=0.04");
    let (code, _, err) = one_rank(&straight, &sets);
    assert_eq!(code, 0, "{err}");
    let mut first = base.to_vec();
    first.extend(["t_end=0.02", "output.checkpoint_interval=0.01"]);
    let (code, _, err) = one_rank(&split, &first);
    assert_eq!(code, 0, "{err}");
    let Some(mut c) = mpirun() else {
        return;
    };
    c.args([
        "-n",
        "2",
        env!("CARGO_BIN_EXE_sph"),
        "run",
        "--quiet",
        "--threads",
        "1",
    ]);
    c.args(["--restart", split.to_str().unwrap()]);
    c.args([
        "--set",
        "t_end=0.04",
        "--set",
        "output.checkpoint_interval=0",
    ]);
    let (code, _, err) = finish(c, Duration::from_secs(300));
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary(&split)["ranks"], 2.0);
    assert_eq!(summary(&split)["steps"], summary(&straight)["steps"]);
    let d = max_relative(
        &rows(&straight.join("front.csv")),
        &rows(&split.join("front.csv")),
    );
    assert!(d < 1e-9, "front.csv: relative difference {d:e}");
    for d in [&straight, &split] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Ctrl-C to `mpirun` (SIGINT, passed on to every rank) stops a 2-rank run at the end of a
/// step with a checkpoint (rank 0 gathers every rank's particles and their cut) and an
/// `interrupted` summary; the run continued from it on 2 ranks writes the same frames and
/// front, byte for byte, as the run that was never stopped.
#[test]
fn a_two_rank_run_stopped_by_ctrl_c_continues_bit_for_bit_on_two_ranks() {
    let _one = one_mpirun_at_a_time();
    let (straight, split) = (tmp("ctrl_c_straight"), tmp("ctrl_c_split"));
    // about 2,100 particles and 4,000 steps: seconds, and long enough to be stopped midway
    let sets = [
        "dp=0.04",
        "t_end=0.5",
        "output.frame_interval=0.05",
        "output.observe_interval=0.01",
    ];
    let Some((code, _, err)) = on_ranks(2, &straight, &sets) else {
        return;
    };
    assert_eq!(code, 0, "{err}");
    let mut c = mpirun().unwrap();
    c.args(["-n", "2", env!("CARGO_BIN_EXE_sph")]);
    c.args(sph_args(&split, &sets));
    let child = c
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !split.join("frame_00001.pvtu").exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no frame");
        std::thread::sleep(Duration::from_millis(10));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    // one rank exits with 130; `mpirun`, stopped by the signal, reports 1
    assert_ne!(out.status.code(), Some(0), "a stopped run is not a success");
    let s = summary(&split);
    assert_eq!(s["status"], "interrupted", "{s}");
    let t_stop = s["t_reached"].as_f64().unwrap();
    assert!(t_stop < 0.5, "stopped at t = {t_stop}, after the end");
    let mut c = mpirun().unwrap();
    c.args(["-n", "2", env!("CARGO_BIN_EXE_sph"), "run", "--quiet"]);
    c.args(["--threads", "1", "--restart", split.to_str().unwrap()]);
    let (code, _, err) = finish(c, Duration::from_secs(300));
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary(&split)["steps"], summary(&straight)["steps"]);
    // frames in pieces: one .vtu per rank, the .pvtu listing them
    let frames = std::fs::read_dir(&straight)
        .unwrap()
        .filter(|e| {
            let name = e.as_ref().unwrap().file_name();
            name.to_string_lossy().ends_with(".pvtu")
        })
        .count();
    assert_eq!(frames, 11);
    for k in 0..frames {
        for f in [
            format!("frame_{k:05}.pvtu"),
            format!("frame_{k:05}_0.vtu"),
            format!("frame_{k:05}_1.vtu"),
        ] {
            let (a, b) = (straight.join(&f), split.join(&f));
            let same = std::fs::read(a).unwrap() == std::fs::read(b).unwrap();
            assert!(same, "{f} differs after the restart at t = {t_stop}");
        }
    }
    assert_eq!(
        std::fs::read_to_string(straight.join("front.csv")).unwrap(),
        std::fs::read_to_string(split.join("front.csv")).unwrap()
    );
    for d in [&straight, &split] {
        let _ = std::fs::remove_dir_all(d);
    }
}
