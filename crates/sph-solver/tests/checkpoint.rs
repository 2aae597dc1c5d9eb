//! Reproducible runs: the same scene gives bit-identical particles for any thread count, and a
//! run restarted from a checkpoint continues bit for bit as the run that wrote it.
//!
//! Scenes are small (a few thousand particles, tens of steps) but large enough that the pair
//! loop splits them into several blocks: with a partition that followed the thread count (4
//! blocks per thread, as it once was), the 1-, 2- and 3-thread runs differ in the last bits.

use sph_core::Particles;
use sph_io::{read_csv, read_pvd, RunStatus, Summary, CHECKPOINT_NAME};
use sph_solver::{prepare_restart, run_scene_inspect, Inspector, RunOptions, Scene};
use std::path::{Path, PathBuf};

fn dir(tag: &str) -> PathBuf {
    crate::fresh_dir(&format!("ckpt_{tag}"))
}

fn scene(name: &str, sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(name, &sets).unwrap()
}

/// Every bit of every particle array, in the solver's order.
fn bits<const D: usize>(p: &Particles<f64, D>) -> Vec<u64> {
    let mut b = Vec::new();
    for v in [&p.pos, &p.vel, &p.normal] {
        b.extend(v.iter().flat_map(|x| x.iter().map(|c| c.to_bits())));
    }
    for v in [&p.rho, &p.mass, &p.pressure] {
        b.extend(v.iter().map(|c| c.to_bits()));
    }
    b.extend(p.kind.iter().map(|k| *k as u64));
    b
}

/// Run `scene` (with `opts`) and return the bits of its final particles and its summary.
fn run(scene: &Scene, opts: RunOptions<'_>) -> (Vec<u64>, Summary) {
    let mut out = Vec::new();
    let s = if scene.dimension == 3 {
        let mut inspect = |p: &Particles<f64, 3>| out = bits(p);
        run_scene_inspect(scene, opts, Inspector::Three(&mut inspect))
    } else {
        let mut inspect = |p: &Particles<f64, 2>| out = bits(p);
        run_scene_inspect(scene, opts, Inspector::Two(&mut inspect))
    }
    .unwrap();
    assert_eq!(s.status, RunStatus::Completed, "{:?}", s.error);
    (out, s)
}

fn in_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// A short δ-SPH dam break on mDBC walls (about 4,500 particles).
const DAM: &[&str] = &[
    "dp=0.025",
    "t_end=0.004",
    "output.frame_interval=0",
    "output.observe_interval=0.001",
];

/// The open channel (particles enter and leave; kick–drift–kick, shifting), about 4,600.
const CHANNEL: &[&str] = &[
    "dp=0.03",
    "t_end=0.04",
    "output.frame_interval=0",
    "output.observe_interval=0.01",
];

/// The 3D building dam break at dp 0.025 (about 10,000 particles): in 3D a block's later
/// neighbours lie a plane of cells away, in the pair loop's spill chunks rather than next to the
/// block.
const BUILDING: &[&str] = &[
    "dp=0.025",
    "t_end=0.01",
    "output.frame_interval=0",
    "output.observe_interval=0.01",
];

#[test]
fn particles_are_bit_identical_for_1_2_and_3_threads() {
    for (name, sets) in [
        ("dam_break_2d", DAM),
        ("channel_inlet_outlet_2d", CHANNEL),
        ("dam_break_building_3d", BUILDING),
    ] {
        let sc = scene(name, sets);
        let runs: Vec<(Vec<u64>, Summary)> = (1..=3)
            .map(|k| {
                let d = dir(&format!("threads_{name}_{k}"));
                let r = in_pool(k, || run(&sc, RunOptions::new(&d)));
                let _ = std::fs::remove_dir_all(&d);
                r
            })
            .collect();
        assert!(runs[0].1.steps > 20, "{name}: {} steps", runs[0].1.steps);
        for k in 1..3 {
            assert_eq!(runs[k].1.steps, runs[0].1.steps, "{name}");
            assert!(
                runs[k].0 == runs[0].0,
                "{name}: {} threads differ from 1 thread",
                k + 1
            );
        }
    }
}

/// A run started from a thread outside rayon's pool (this test's) runs on one of its workers
/// (`dispatch::on_worker`), so that every pass's parallel loop starts from a worker rather than
/// being handed over and waited for: the progress callback, which the run loop calls, sees a
/// worker's index; and the inspector, called at the end of the run, does too.
#[test]
fn a_run_started_outside_the_pool_runs_on_one_of_its_workers() {
    assert_eq!(rayon::current_thread_index(), None, "the test's own thread");
    let mut sets = DAM.to_vec();
    sets.push("output.observe_interval=0.001");
    let sc = scene("dam_break_2d", &sets);
    let d = dir("on_worker");
    let mut seen = Vec::new();
    let mut report = |_: &sph_solver::Progress| seen.push(rayon::current_thread_index());
    let mut opts = RunOptions::new(&d);
    opts.progress = Some(&mut report);
    let mut at_end = None;
    let mut inspect = |_: &Particles<f64, 2>| at_end = Some(rayon::current_thread_index());
    let s = run_scene_inspect(&sc, opts, Inspector::Two(&mut inspect)).unwrap();
    let _ = std::fs::remove_dir_all(&d);
    assert_eq!(s.status, RunStatus::Completed, "{:?}", s.error);
    assert!(seen.len() >= 3, "progress reported {} times", seen.len());
    assert!(seen.iter().all(Option::is_some), "progress on {seen:?}");
    assert!(matches!(at_end, Some(Some(_))), "inspector on {at_end:?}");
}

/// Run `sets` straight to t_end in one directory, and in another with a checkpoint at
/// `t_ckpt`; then restart the second from its checkpoint (its CSV rows and frames after the
/// checkpoint are there, as if it had been killed just before the end) and require the same
/// final particles, CSV files and frame series as the straight run.
fn restart_matches_straight_run(name: &str, sets: &[&str], t_ckpt: f64, csvs: &[&str]) {
    let straight = dir(&format!("straight_{name}"));
    let (want, s_want) = run(&scene(name, sets), RunOptions::new(&straight));
    assert!(s_want.steps > 20, "{name}: {} steps", s_want.steps);

    let split = dir(&format!("split_{name}"));
    let ck = format!("output.checkpoint_interval={t_ckpt}");
    let mut with_ck = sets.to_vec();
    with_ck.push(&ck);
    let (first, _) = run(&scene(name, &with_ck), RunOptions::new(&split));
    assert!(first == want, "{name}: writing checkpoints changed the run");
    assert!(split.join(CHECKPOINT_NAME).is_file());

    let (sc, opts) = prepare_restart(&split, &[]).unwrap();
    let (got, s_got) = run(&sc, opts);
    assert!(
        got == want,
        "{name}: the restarted run differs from the straight one"
    );
    assert_eq!(s_got.steps, s_want.steps, "{name}");
    assert_eq!(s_got.t_reached.to_bits(), s_want.t_reached.to_bits());
    for f in csvs {
        let (a, b) = (
            std::fs::read_to_string(straight.join(f)).unwrap(),
            std::fs::read_to_string(split.join(f)).unwrap(),
        );
        assert!(
            read_csv(split.join(f)).unwrap().rows.len() > 2,
            "{name}: {f}"
        );
        assert_eq!(a, b, "{name}: {f} differs (duplicate or missing rows?)");
    }
    if split.join("frames.pvd").is_file() {
        let times = |d: &Path| -> Vec<(u64, PathBuf)> {
            read_pvd(d.join("frames.pvd"))
                .unwrap()
                .into_iter()
                .map(|e| (e.time.to_bits(), e.file.file_name().unwrap().into()))
                .collect()
        };
        assert_eq!(times(&straight), times(&split), "{name}: frames.pvd");
        assert!(times(&split).len() > 2);
    }
    for d in [straight, split] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_restarted_dam_break_continues_bit_for_bit() {
    let sets = [DAM, &["output.frame_interval=0.0005"]].concat();
    restart_matches_straight_run("dam_break_2d", &sets, 0.0025, &["front.csv"]);
}

/// The open channel of the restart tests, to a time after particles entered and left.
const RESTART_CHANNEL: [&str; 5] = [
    "dp=0.05",
    "t_end=0.12",
    "output.frame_interval=0.03",
    "output.observe_interval=0.02",
    "observables.profile_times=[0.04, 0.1]",
];

#[test]
fn a_restarted_open_channel_continues_bit_for_bit() {
    // particles enter and leave between the checkpoint and the end
    restart_matches_straight_run(
        "channel_inlet_outlet_2d",
        &RESTART_CHANNEL,
        0.07,
        &["flux.csv", "profile.csv"],
    );
}

/// `precision = "f32"`: the checkpoint holds the f32 state widened to f64, exactly, so the
/// restart continues bit for bit too; the channel takes f32 through the open boundaries.
#[test]
fn a_restarted_f32_run_continues_bit_for_bit() {
    let sets = [DAM, &["output.frame_interval=0.0005", "precision=f32"]].concat();
    restart_matches_straight_run("dam_break_2d", &sets, 0.0025, &["front.csv"]);
    let sets = [RESTART_CHANNEL.as_slice(), &["precision=f32"]].concat();
    restart_matches_straight_run(
        "channel_inlet_outlet_2d",
        &sets,
        0.07,
        &["flux.csv", "profile.csv"],
    );
}

#[test]
fn a_restarted_riemann_dam_break_continues_bit_for_bit() {
    let sets = [
        DAM,
        &[
            "scheme=rsph",
            "physics.viscosity=none",
            "physics.diffusion=none",
            "time.integrator=symplectic",
            "output.frame_interval=0.001",
        ],
    ]
    .concat();
    restart_matches_straight_run("dam_break_2d", &sets, 0.002, &["front.csv"]);
}

#[test]
fn restarted_probes_and_gauges_continue_their_rows() {
    // SPHERIC Test 10's wall probes and gauge (a sample every 2 ms) across a checkpoint
    let sets = [
        "dp=0.03",
        "t_end=0.03",
        "output.frame_interval=0.01",
        "output.observe_interval=0.005",
    ];
    restart_matches_straight_run(
        "dam_break_lobovsky_2d",
        &sets,
        0.013,
        &["probes.csv", "gauges.csv"],
    );
}

#[test]
fn a_damaged_checkpoint_is_refused_with_what_is_wrong() {
    let d = dir("damaged");
    let sets = [
        "dp=0.05",
        "t_end=0.002",
        "output.frame_interval=0",
        "output.checkpoint_interval=0.001",
    ];
    run(&scene("dam_break_2d", &sets), RunOptions::new(&d));
    let path = d.join(CHECKPOINT_NAME);
    let good = std::fs::read(&path).unwrap();
    let refused = |bytes: &[u8]| -> String {
        std::fs::write(&path, bytes).unwrap();
        match prepare_restart(&d, &[]) {
            Ok(_) => panic!("a damaged checkpoint was accepted"),
            Err(e) => e.to_string(),
        }
    };
    let mut version = good.clone();
    version[8] = 99;
    let e = refused(&version);
    assert!(
        e.contains("format version 99") && e.contains(CHECKPOINT_NAME),
        "{e}"
    );
    let e = refused(&good[..good.len() - 100]);
    assert!(e.contains("truncated"), "{e}");
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x01;
    let e = refused(&flipped);
    assert!(e.contains("corrupted"), "{e}");
    std::fs::write(&path, &good).unwrap();
    assert!(prepare_restart(&d, &[]).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}
