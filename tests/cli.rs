//! The `sph` program as a user runs it: bad input ends before the run with a message naming the
//! key; a good run writes the documented output.

use std::path::PathBuf;
use std::process::Command;

fn sph(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sph"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sph_cli_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn bad_input_names_the_key_and_runs_nothing() {
    let out = tmp("bad");
    let o = out.to_str().unwrap();
    for (sets, key) in [
        (vec!["--set", "dp=0"], "dp"),
        (vec!["--set", "dp=-1"], "dp"),
        (vec!["--set", "physics.alfa=0.1"], "alfa"),
        (vec!["--set", "kernel=wendland"], "kernel"),
        (vec!["--set", "scheme=isph"], "scheme"),
        (vec!["--set", "boundary=ghost"], "boundary"),
        (vec!["--set", "dp"], "--set"),
        (vec!["--set", "=3"], "--set"),
        (vec!["--set", "fluid=3"], "fluid"),
    ] {
        let mut args = vec!["run", "dam_break_2d", "--quiet", "--out", o];
        args.extend(sets.iter().copied());
        let (code, _, err) = sph(&args);
        assert_eq!(code, 2, "{sets:?}: {err}");
        assert!(
            err.contains(key),
            "{sets:?}: message `{err}` does not name `{key}`"
        );
        assert!(!out.join("summary.json").exists(), "nothing may run");
    }
    // a scene file with a missing key, and one with a block outside the tank
    let text = include_str!("../scenes/dam_break_2d.toml");
    let dir = tmp("scenes");
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("missing.toml");
    std::fs::write(&missing, text.replace("t_end = 1.0", "")).unwrap();
    let (code, _, err) = sph(&["run", missing.to_str().unwrap(), "--quiet", "--out", o]);
    assert_eq!(code, 2);
    assert!(err.contains("t_end"), "{err}");
    let outside = dir.join("outside.toml");
    std::fs::write(
        &outside,
        text.replace("max = [1.0, 2.0]", "max = [6.0, 2.0]"),
    )
    .unwrap();
    let (code, _, err) = sph(&["run", outside.to_str().unwrap(), "--quiet", "--out", o]);
    assert_eq!(code, 2);
    assert!(err.contains("fluid[0]") && err.contains("outside"), "{err}");
    let (code, _, err) = sph(&["run", "no_such_scene", "--quiet"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("dam_break_2d"),
        "lists the built-in scenes: {err}"
    );
}

/// The bad input of a new user (issue 15, item 8): each stops before the run with exit code 2
/// and a message that says what to change.
#[test]
fn bad_input_says_what_to_change() {
    let out = tmp("advice");
    let o = out.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["run", "dam_break_2d", "--quiet", "--out", o];
        args.extend(extra);
        let (code, _, err) = sph(&args);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(!out.join("summary.json").exists(), "nothing may run");
        err
    };
    // a runaway dp: refused before allocating, with the count, the memory and the override
    let err = run(&["--set", "dp=1e-7"]);
    assert!(
        err.contains("`dp`") && err.contains("2.00e14 fluid") && err.contains("PiB"),
        "{err}"
    );
    assert!(
        err.contains("--max-particles") && !err.contains("memory allocation"),
        "{err}"
    );
    let err = run(&["--max-particles", "1000"]);
    assert!(err.contains("limit is 1000 particles"), "{err}");
    // an unknown model name lists the valid ones
    let err = run(&["--set", "physics.wall_velocity=slip"]);
    assert!(
        err.contains("`physics.wall_velocity`")
            && err.contains("`no-slip`")
            && err.contains("`free-slip`"),
        "{err}"
    );
    // rsph on the dam break (δ-SPH on three layers of mDBC): every key to change, in one message
    let err = run(&["--set", "scheme=rsph"]);
    for fix in [
        "time.integrator=symplectic",
        "physics.viscosity=none",
        "physics.diffusion=none",
    ] {
        assert!(err.contains(&format!("--set {fix}")), "{fix}: {err}");
    }
    // a TOML syntax error names the file, line and column
    let dir = tmp("syntax");
    std::fs::create_dir_all(&dir).unwrap();
    let broken = dir.join("broken.toml");
    let text = include_str!("../scenes/dam_break_2d.toml").replacen("[physics]", "[physics", 1);
    std::fs::write(&broken, &text).unwrap();
    let line = text.lines().position(|l| l == "[physics").unwrap() + 1;
    let b = broken.to_str().unwrap();
    let (code, _, err) = sph(&["run", b, "--quiet", "--out", o]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("{b}:{line}:9: TOML syntax error")),
        "{err}"
    );
}

#[test]
fn a_short_run_writes_summary_frames_and_csv_and_plots() {
    let out = tmp("run");
    let o = out.to_str().unwrap();
    let (code, stdout, err) = sph(&[
        "run",
        "dam_break_2d",
        "--quiet",
        "--threads",
        "2",
        "--out",
        o,
        "--set",
        "dp=0.1",
        "--set",
        "t_end=0.1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("completed"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "scene",
        "scheme",
        "kernel",
        "boundary",
        "dimension",
        "dp",
        "h",
        "fluid_particles",
        "boundary_particles",
        "steps",
        "t_end",
        "wall_seconds",
        "particle_steps_per_second",
        "mass_error",
        "status",
        "column_width",
        "column_height",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks `{key}`");
    }
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["fluid_particles"], 200);
    let front = std::fs::read_to_string(out.join("front.csv")).unwrap();
    assert!(front.starts_with("t,front\n"));
    assert!(out.join("frames.pvd").exists() && out.join("frame_00000.vtu").exists());
    let (code, stdout, err) = sph(&["plot", o]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("front_martin_moyce.png"), "{stdout}");
    assert!(out.join("plots").join("front_martin_moyce.png").exists());
    let (code, _, err) = sph(&["plot", tmp("nothing").to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("summary.json"), "{err}");
    let (code, stdout, _) = sph(&["scenes"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("dam_break_2d") && stdout.contains("hydrostatic_2d"));
}

/// Ctrl-C (SIGINT) stops a run at the end of a step: it writes a checkpoint and `summary.json`
/// with `status: interrupted`, leaves its frames readable, and `--restart` finishes the run.
#[cfg(unix)]
#[test]
fn sigint_stops_with_a_checkpoint_and_restart_completes_the_run() {
    let out = tmp("sigint");
    let o = out.to_str().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sph"))
        .args(["run", "dam_break_2d", "--quiet", "--out", o])
        .args(["--set", "dp=0.05", "--set", "t_end=100"])
        .args(["--set", "output.frame_interval=0.005"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // wait until the run is under way (its second frame is written), then interrupt it
    let start = std::time::Instant::now();
    while !out.join("frame_00001.vtu").exists() {
        assert!(start.elapsed().as_secs() < 60, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    // it stops at the end of the step; never hang the test suite if it does not
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed().as_secs() > 120 {
            let _ = child.kill();
            panic!("the run did not stop on SIGINT");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert_eq!(
        status.code(),
        Some(130),
        "exit status of an interrupted run"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted", "{summary}");
    let t_stop = summary["t_reached"].as_f64().unwrap();
    assert!(t_stop > 0.0 && t_stop < 100.0, "{t_stop}");
    assert!(out.join("checkpoint.bin").is_file());
    let frames = sph_io::read_pvd(out.join("frames.pvd")).unwrap();
    assert!(frames.len() >= 2);
    for f in &frames {
        sph_io::read_frame(&f.file).unwrap();
    }
    // continue a little past the stop
    let t_end = format!("t_end={}", t_stop + 0.01);
    let (code, stdout, err) = sph(&["run", "--restart", o, "--quiet", "--set", &t_end]);
    assert_eq!(code, 0, "{stdout}{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed", "{summary}");
    assert!(summary["t_reached"].as_f64().unwrap() >= t_stop + 0.01);
    let after = sph_io::read_pvd(out.join("frames.pvd")).unwrap();
    assert!(after.len() > frames.len(), "the frame series goes on");
    assert_eq!(
        after[..frames.len()],
        frames[..],
        "the frames before the stop stay"
    );
    let _ = std::fs::remove_dir_all(&out);
}
