//! The particle state is reordered by cell every step (`time.resort_interval = 1`, the default)
//! and compacted and extended when open boundaries change the particle count. Neither may change
//! the physics: a run that re-sorts every step and the same run that never re-sorts must follow
//! the same trajectory, particle by particle (matched by id), up to the round-off of summing
//! the pair terms in another order.
//!
//! The cases are the ones where a per-particle array left out of the permutation would show:
//! mDBC walls with no-slip wall velocities (a per-particle array of the wall-velocity pre-pass)
//! advanced by kick–drift–kick (whose density drift reads that array after the re-sort), and the
//! open channel, whose particle count changes every few steps.

use sph_io::{read_frame, read_pvd, Frame, RunStatus};
use sph_solver::{run_scene, RunOptions, Scene};
use std::collections::HashMap;
use std::path::PathBuf;

/// Run `scene` with `sets` and return the last frame.
fn last_frame(scene: &str, tag: &str, sets: &[&str]) -> Frame {
    let dir: PathBuf = crate::fresh_dir(&format!("state_{tag}"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let mut scene = Scene::load(scene, &sets).unwrap();
    if scene.name == "lid_driven_cavity_2d" {
        // its walls as three layers of the set dp
        scene.rebuild_cavity_walls(3);
    }
    let summary = run_scene(&scene, RunOptions::new(&dir)).unwrap();
    assert_eq!(summary.status, RunStatus::Completed, "{:?}", summary.error);
    assert!(
        summary.steps > 50,
        "too short to test: {} steps",
        summary.steps
    );
    let pvd = read_pvd(dir.join("frames.pvd")).unwrap();
    let frame = read_frame(dir.join(&pvd.last().unwrap().file)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    frame
}

/// Largest |Δx| and |Δv| between the particles of `a` and `b` with the same id; the two frames
/// must hold the same ids.
fn trajectory_difference(a: &Frame, b: &Frame) -> (f64, f64) {
    let ids = |f: &Frame| -> HashMap<u64, usize> {
        f.scalar("id")
            .unwrap()
            .iter()
            .enumerate()
            .map(|(k, &id)| (id as u64, k))
            .collect()
    };
    let (ia, ib) = (ids(a), ids(b));
    assert_eq!(ia.len(), a.len(), "ids are unique");
    let mut a_ids: Vec<_> = ia.keys().copied().collect();
    let mut b_ids: Vec<_> = ib.keys().copied().collect();
    a_ids.sort_unstable();
    b_ids.sort_unstable();
    assert_eq!(a_ids, b_ids, "both runs hold the same particles");
    let (va, vb) = (a.vector("velocity").unwrap(), b.vector("velocity").unwrap());
    let dist = |p: &[f64; 3], q: &[f64; 3]| {
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    };
    let (mut dx, mut dv) = (0.0f64, 0.0f64);
    for (id, &ka) in &ia {
        let kb = ib[id];
        dx = dx.max(dist(&a.points[ka], &b.points[kb]));
        dv = dv.max(dist(&va[ka], &vb[kb]));
    }
    (dx, dv)
}

/// mDBC walls with no-slip velocities, kick–drift–kick (`lid_driven_cavity_2d` runs the
/// symplectic integrator), re-sorted every step and never. The lid drives the fluid across
/// cells, so the cell order changes from step to step: WCSPH, whose particles move (the scene's
/// R-ALE-SPH keeps them on a fixed lattice).
#[test]
fn resorting_every_step_keeps_the_mdbc_no_slip_trajectory() {
    let base = [
        "scheme=wcsph",
        "boundary=mdbc",
        "dp=0.05",
        "t_end=0.2",
        "output.frame_interval=0.2",
    ];
    let run = |tag: &str, resort: &str| {
        let mut sets = base.to_vec();
        sets.push(resort);
        last_frame("lid_driven_cavity_2d", tag, &sets)
    };
    let sorted = run("cavity_sorted", "time.resort_interval=1");
    let unsorted = run("cavity_unsorted", "time.resort_interval=1000000");
    let (dx, dv) = trajectory_difference(&sorted, &unsorted);
    // Round-off: the pair sums are added in another order, O(1e-16) relative per step, over a
    // few hundred steps of a laminar (Re = 100) flow. The scales are dp = 0.05 m and the lid
    // speed 1 m/s; a wall velocity taken from the wrong particle is an O(1) error.
    assert!(dx < 1e-9 * 0.05, "positions differ by {dx:e} m");
    assert!(dv < 1e-9, "velocities differ by {dv:e} m/s");
}

/// The open channel: the inlet creates particles and the outlet removes them, so the arrays
/// are compacted and extended; with and without re-sorting the same particles exist at the end
/// and follow the same trajectories.
#[test]
fn resorting_every_step_keeps_the_open_channel_trajectory() {
    let base = ["t_end=0.3", "output.frame_interval=0.3"];
    let run = |tag: &str, resort: &str| {
        let mut sets = base.to_vec();
        sets.push(resort);
        last_frame("channel_inlet_outlet_2d", tag, &sets)
    };
    let sorted = run("chan_sorted", "time.resort_interval=1");
    let unsorted = run("chan_unsorted", "time.resort_interval=1000000");
    let (dx, dv) = trajectory_difference(&sorted, &unsorted);
    // dp = 0.05 m, U = 1 m/s; round-off as above (a few hundred steps, shifting and diffusion
    // on, which are smooth in the state).
    assert!(dx < 1e-9 * 0.05, "positions differ by {dx:e} m");
    assert!(dv < 1e-9, "velocities differ by {dv:e} m/s");
}
