//! Domain decomposition: a scene run on 2 and 3 ranks (threads through `ThreadComm`, the same
//! collectives the MPI build uses) gives the particles of the same scene on one rank, to
//! round-off, for walls (mDBC ghost nodes), periodic axes, shifting and every integrator.

use sph_core::Particles;
use sph_io::{read_frame, read_pvd, RunStatus, Summary};
use sph_solver::distributed::ThreadComm;
use sph_solver::{run_scene_inspect, Inspector, RunOptions, Scene};
use std::path::PathBuf;
use std::sync::Arc;

fn dir(tag: &str) -> PathBuf {
    crate::fresh_dir(&format!("dist_{tag}"))
}

/// The scene `name` with `sets`; the cavity's walls rebuilt as three layers of the set dp.
fn scene(name: &str, sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let mut scene = Scene::load(name, &sets).unwrap();
    if name == "lid_driven_cavity_2d" {
        scene.rebuild_cavity_walls(3);
    }
    scene
}

/// Run `scene` on `ranks` thread ranks; rank 0's summary and every particle, by id.
fn run_on(scene: &Scene, ranks: usize, tag: &str) -> (Summary, Particles<f64, 2>) {
    let out = dir(tag);
    let got = run_ranks(ranks, tag, &|| (scene.clone(), RunOptions::new(&out)));
    let _ = std::fs::remove_dir_all(&out);
    got
}

/// Run on `ranks` thread ranks, each with the scene and options `make` gives it (every rank
/// builds its own, as every MPI rank does); rank 0's summary and every particle, by id.
fn run_ranks(
    ranks: usize,
    tag: &str,
    make: &(dyn Fn() -> (Scene, RunOptions<'static>) + Sync),
) -> (Summary, Particles<f64, 2>) {
    let results: Vec<(Summary, Option<Particles<f64, 2>>)> = std::thread::scope(|s| {
        let handles: Vec<_> = ThreadComm::world(ranks)
            .into_iter()
            .map(|c| {
                s.spawn(move || {
                    let (scene, mut opts) = make();
                    opts.comm = Some(Arc::new(c));
                    let mut got = None;
                    let mut inspect = |p: &Particles<f64, 2>| got = Some(p.clone());
                    let summary = run_scene_inspect(&scene, opts, Inspector::Two(&mut inspect))
                        .unwrap_or_else(|e| panic!("{tag}: {e}"));
                    (summary, got)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut it = results.into_iter();
    let (summary, particles) = it.next().unwrap();
    for (_, p) in it {
        assert!(p.is_none(), "only rank 0 hands over the particles");
    }
    assert_eq!(
        summary.status,
        RunStatus::Completed,
        "{tag}: {:?}",
        summary.error
    );
    (summary, particles.expect("rank 0 has every particle"))
}

/// Positions, velocities, densities and pressures equal bit for bit.
fn bit_identical(a: &Particles<f64, 2>, b: &Particles<f64, 2>) -> bool {
    let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
    let same_vec = |x: &sph_core::Vector<f64, 2>, y: &sph_core::Vector<f64, 2>| {
        x.iter().zip(y.iter()).all(|(p, q)| same(*p, *q))
    };
    a.len() == b.len()
        && (0..a.len()).all(|i| {
            same_vec(&a.pos[i], &b.pos[i])
                && same_vec(&a.vel[i], &b.vel[i])
                && same(a.rho[i], b.rho[i])
                && same(a.pressure[i], b.pressure[i])
        })
}

/// The largest |Δx| over the particles, in units of `dp`, and the largest |Δρ|/ρ.
fn difference(a: &Particles<f64, 2>, b: &Particles<f64, 2>, dp: f64) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let dx = (0..a.len())
        .map(|i| (a.pos[i] - b.pos[i]).norm() / dp)
        .fold(0.0, f64::max);
    let drho = (0..a.len())
        .map(|i| ((a.rho[i] - b.rho[i]) / a.rho[i]).abs())
        .fold(0.0, f64::max);
    (dx, drho)
}

/// One scene on 1, 2 and 3 ranks. The bound: the ranks sum the same pair terms in another
/// order, so the runs differ by round-off (ε ≈ 1e-16 per operation) amplified by the steps;
/// 1e-9 dp leaves six orders of magnitude for that growth over a few hundred steps, and a
/// missing neighbour (one pair term of ~1e-3 of the sum) moves a particle by far more.
fn ranks_agree(name: &str, sets: &[&str], min_steps: u64) {
    ranks_agree_on(name, sets, min_steps, &[2, 3]);
}

fn ranks_agree_on(name: &str, sets: &[&str], min_steps: u64, rank_counts: &[usize]) -> Summary {
    scene_agrees_on(&scene(name, sets), name, min_steps, rank_counts)
}

fn scene_agrees_on(sc: &Scene, name: &str, min_steps: u64, rank_counts: &[usize]) -> Summary {
    let (s1, p1) = run_on(sc, 1, &format!("{name}_1"));
    assert!(s1.steps >= min_steps, "{name}: {} steps", s1.steps);
    let steps = s1.steps;
    // the masses passed through open boundaries, where the scene has them: summed over the
    // ranks in another order, so equal to round-off
    let flux = |s: &Summary| {
        ["inflow_mass", "outflow_mass"].map(|k| s.extra.get(k).and_then(|v| v.as_f64()))
    };
    let flux1 = flux(&s1);
    let mut last = s1;
    for &ranks in rank_counts {
        let (s, p) = run_on(sc, ranks, &format!("{name}_{ranks}"));
        assert_eq!(s.steps, steps, "{name} on {ranks} ranks");
        let (dx, drho) = difference(&p1, &p, sc.dp);
        eprintln!("{name}, {ranks} ranks: max |dx| = {dx:.2e} dp, max |drho|/rho = {drho:.2e}");
        assert!(
            dx < 1e-9 && drho < 1e-9,
            "{name} on {ranks} ranks: |dx| {dx:e} dp, |drho|/rho {drho:e}"
        );
        for (a, b) in flux1.iter().zip(flux(&s)) {
            if let (Some(a), Some(b)) = (a, b) {
                assert!(
                    (a - b).abs() <= 1e-12 * a.abs().max(1.0),
                    "{name} on {ranks} ranks: passed mass {b} against {a}"
                );
            }
        }
        let counts = s.extra["rank_particles"].as_array().unwrap();
        assert_eq!(counts.len(), ranks);
        let total: f64 = counts.iter().map(|c| c.as_f64().unwrap()).sum();
        assert_eq!(
            total as usize,
            p1.len(),
            "{name}: every particle on one rank"
        );
        // every rank built its share of the scene, not the whole, and sent what it built of
        // the other subdomains to their owners before the first step
        let distributed = s.extra["distribution_bytes_per_rank"].as_f64().unwrap();
        assert!(
            ranks == 1 || distributed > 0.0,
            "{name} on {ranks} ranks: {distributed} bytes distributed"
        );
        last = s;
    }
    last
}

#[test]
fn a_dam_break_on_mdbc_walls_agrees_on_1_2_and_3_ranks() {
    ranks_agree(
        "dam_break_2d",
        &[
            "dp=0.025",
            "t_end=0.05",
            "output.frame_interval=0",
            "output.observe_interval=0.01",
        ],
        100,
    );
}

/// The surge moves a third of the fluid across the first cut: the subdomains are cut anew
/// (every 50 steps the counts are compared; 1.1× the mean triggers a new bisection) and the
/// particles migrate, with no effect on the result beyond round-off. Over these 3,219 steps
/// the round-off of the surge's front grows to 1.5e-10 dp (measured), still four orders of
/// magnitude below what one missing pair term gives in a single step.
#[test]
fn a_dam_break_whose_ranks_are_rebalanced_agrees_with_one_rank() {
    let s = ranks_agree_on(
        "dam_break_2d",
        &[
            "dp=0.04",
            "t_end=0.4",
            "output.frame_interval=0",
            "output.observe_interval=0.1",
        ],
        1000,
        &[2],
    );
    assert!(
        s.extra["rebalances"].as_f64().unwrap() >= 1.0,
        "{:?}",
        s.extra
    );
    assert!(s.extra["migrated_particles"].as_f64().unwrap() > 100.0);
}

/// The shipped channel's models with its geometry turned: 1 m along the flow and 2 m across,
/// so that the first cut of the bisection runs along the flow and splits the inlet and the
/// outlet between the ranks.
fn wide_channel(sets: &[&str]) -> Scene {
    let shipped = include_str!("../../../scenes/channel_inlet_outlet_2d.toml");
    let models = &shipped[..shipped.find("[domain]").unwrap()];
    let wide = format!(
        "{models}
[domain]
min = [-0.2, -0.15]
max = [1.2, 2.15]
[[fluid]]
min = [0.0, 0.0]
max = [1.0, 2.0]
velocity = [1.0, 0.0]
[[wall]]
min = [-0.2, -0.15]
max = [1.2, 0.0]
[[wall]]
min = [-0.2, 2.0]
max = [1.2, 2.15]
[[inlet]]
min = [-0.2, 0.0]
max = [0.0, 2.0]
normal = [1.0, 0.0]
velocity = [1.0, 0.0]
pressure = \"extrapolated\"
[[outlet]]
min = [1.0, 0.0]
max = [1.2, 2.0]
normal = [-1.0, 0.0]
velocity = \"zero-gradient\"
pressure = 0.0
[observables]
flux = true
"
    );
    let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    sets.push("name=channel_wide".into());
    Scene::parse(&wide, &sets).unwrap()
}

/// Open boundaries on ranks: each rank turns its own inlet buffer particles into fluid, creates
/// their replacements, turns fluid entering the outlet into buffer and removes what leaves; the
/// passed masses are summed over the ranks and the new particles are numbered from their
/// parents' ids, so every particle has the same id on any rank count (the comparison is by id:
/// one id assigned in another order moves a particle by at least dp). The shipped channel (its
/// inlet and outlet each inside one rank: the first cut is across the flow) and a wide one,
/// 1 m long and 2 m across, whose first cut runs along the flow, so that the inlet and outlet
/// are split between the ranks. By t = 0.3 s each inlet has created six columns (0.3 s at
/// 1 m/s over dp = 0.05 m).
#[test]
fn channels_with_an_inlet_and_an_outlet_agree_on_1_2_and_3_ranks() {
    let sets = [
        "t_end=0.3",
        "output.frame_interval=0",
        "output.observe_interval=0.1",
    ];
    let s = ranks_agree_on("channel_inlet_outlet_2d", &sets, 300, &[2, 3]);
    assert!(
        s.extra["inflow_mass"].as_f64().unwrap() > 0.0,
        "{:?}",
        s.extra
    );
    let sc = wide_channel(&sets);
    assert_eq!(
        sc.inlet[0].max[1], 2.0,
        "the wide channel's inlet spans y = 0 … 2"
    );
    let s = scene_agrees_on(&sc, "channel_wide", 300, &[2, 3]);
    assert!(
        s.extra["inflow_mass"].as_f64().unwrap() > 0.0,
        "{:?}",
        s.extra
    );
}

#[test]
fn a_periodic_shifted_vortex_agrees_on_1_2_and_3_ranks() {
    ranks_agree(
        "taylor_green_2d",
        &[
            "physics.transport=shifted",
            "dp=0.05",
            "t_end=0.1",
            "output.frame_interval=0",
            "output.observe_interval=0.05",
        ],
        20,
    );
}

#[test]
fn a_cavity_with_summation_density_and_transport_velocity_agrees_on_1_2_and_3_ranks() {
    ranks_agree(
        "lid_driven_cavity_2d",
        &[
            "scheme=wcsph", // the scene's set-up for it: summation density, transport velocity
            "dp=0.04",
            "t_end=0.05",
            "output.frame_interval=0",
            "output.observe_interval=0.05",
        ],
        20,
    );
}

/// The Riemann scheme with MUSCL states (the renormalised density and velocity gradients of the
/// support pass, refreshed in the halo) on DBC walls, with the predictor–corrector (two force
/// evaluations per step, the halo refreshed between them): the scheme and the integrator the
/// other tests leave out.
#[test]
fn a_riemann_dam_break_with_muscl_and_predictor_corrector_agrees_on_2_ranks() {
    ranks_agree_on(
        "dam_break_2d",
        &[
            "dp=0.04",
            "t_end=0.05",
            "scheme=rsph",
            "boundary=dbc",
            "physics.diffusion=none",
            "physics.viscosity=none",
            "physics.reconstruction=minmod",
            "time.integrator=predictor-corrector",
            "output.frame_interval=0",
            "output.observe_interval=0.05",
        ],
        100,
        &[2],
    );
}

/// A checkpoint written by 2 ranks (rank 0 gathers every rank's particles with the cut they
/// came from) continues on 2 ranks exactly as the straight 2-rank run goes on, bit for bit: each
/// rank takes up its particles, in their order, and its subdomain. On 1 and 3 ranks the
/// particles are cut anew and the run agrees to round-off (the bound of `ranks_agree_on`).
#[test]
fn a_two_rank_checkpoint_continues_bit_for_bit_on_two_ranks_and_on_one_and_three() {
    let base = [
        "dp=0.025",
        "output.frame_interval=0",
        "output.observe_interval=0.01",
        "output.checkpoint_interval=0.015",
    ];
    let with = |t_end: &str| {
        let mut v = base.to_vec();
        v.push(t_end);
        scene("dam_break_2d", &v)
    };
    checkpoint_continues("ck", &with, ["t_end=0.03", "t_end=0.06"], 0.025);
}

/// The same with open boundaries split between the ranks: the checkpoint holds the passed
/// masses and the next particle id, which every rank has alike, so the restart creates the same
/// particles with the same ids.
#[test]
fn a_two_rank_checkpoint_with_open_boundaries_continues_on_two_ranks_and_on_one_and_three() {
    let base = [
        "output.frame_interval=0",
        "output.observe_interval=0.05",
        "output.checkpoint_interval=0.1",
    ];
    let with = |t_end: &str| {
        let mut v = base.to_vec();
        v.push(t_end);
        wide_channel(&v)
    };
    checkpoint_continues("ck_open", &with, ["t_end=0.15", "t_end=0.3"], 0.05);
}

/// A run of 2 ranks to `t_end[0]` restarted to `t_end[1]` on 2 ranks (bit for bit against the
/// straight run), and on 1 and 3 (to round-off).
fn checkpoint_continues(tag: &str, with: &dyn Fn(&str) -> Scene, t_end: [&str; 2], dp: f64) {
    let (s_want, want) = run_on(&with(t_end[1]), 2, &format!("{tag}_straight"));
    let first = dir(&format!("{tag}_first"));
    let sc = with(t_end[0]);
    run_ranks(2, &format!("{tag}_first"), &|| {
        (sc.clone(), RunOptions::new(&first))
    });
    let ck = sph_io::CHECKPOINT_NAME;
    for ranks in [2, 1, 3] {
        let d = dir(&format!("{tag}_restart_{ranks}"));
        std::fs::create_dir_all(&d).unwrap();
        for e in std::fs::read_dir(&first).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), d.join(e.file_name())).unwrap();
        }
        assert!(d.join(ck).is_file());
        let tag = format!("{tag}: restart on {ranks}");
        let (s, got) = run_ranks(ranks, &tag, &|| {
            sph_solver::prepare_restart(&d, &[t_end[1].to_string()]).unwrap()
        });
        assert_eq!(s.steps, s_want.steps, "{tag}");
        if ranks == 2 {
            assert!(
                bit_identical(&got, &want),
                "{tag}: the restarted run differs from the straight one"
            );
        } else {
            let (dx, drho) = difference(&want, &got, dp);
            eprintln!("{tag}: max |dx| = {dx:.2e} dp, max |drho|/rho = {drho:.2e}");
            assert!(
                dx < 1e-9 && drho < 1e-9,
                "{tag}: |dx| {dx:e} dp, |drho|/rho {drho:e}"
            );
        }
        let _ = std::fs::remove_dir_all(&d);
    }
    let _ = std::fs::remove_dir_all(&first);
}

/// On several ranks each rank writes its own particles as one piece of a frame
/// (`frame_NNNNN_R.vtu`), and rank 0 the `.pvtu` that lists the pieces in `frames.pvd`: the
/// pieces hold every particle once, as many as the ranks own, and read together they give the
/// one-rank frame to round-off.
#[test]
fn frames_of_several_ranks_are_pieces_of_one_data_set() {
    let sc = scene(
        "dam_break_2d",
        &[
            "dp=0.04",
            "t_end=0.02",
            "output.frame_interval=0.01",
            "output.observe_interval=0.01",
        ],
    );
    let frames_of = |ranks: usize| {
        let out = dir(&format!("pieces_{ranks}"));
        let (s, _) = run_ranks(ranks, "pieces", &|| (sc.clone(), RunOptions::new(&out)));
        let pvd = read_pvd(out.join("frames.pvd")).unwrap();
        let frames: Vec<_> = pvd.iter().map(|e| read_frame(&e.file).unwrap()).collect();
        (s, pvd, frames, out)
    };
    let (_, pvd1, one, out1) = frames_of(1);
    let (s3, pvd3, three, out3) = frames_of(3);
    assert_eq!(pvd1.len(), 3);
    assert_eq!(pvd3.len(), 3);
    let counts: Vec<f64> = s3.extra["rank_particles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_f64().unwrap())
        .collect();
    for (k, (e, f)) in pvd3.iter().zip(&three).enumerate() {
        assert!(
            e.file.extension().unwrap() == "pvtu",
            "{}",
            e.file.display()
        );
        // Δt follows the largest acceleration, the same to round-off
        assert!((e.time - pvd1[k].time).abs() < 1e-12, "frame {k} time");
        // the last frame's pieces hold what each rank owns at the end
        if k == 2 {
            for (r, &c) in counts.iter().enumerate() {
                let piece = read_frame(out3.join(sph_io::piece_name(k, r))).unwrap();
                assert_eq!(piece.len() as f64, c, "piece {r} of frame {k}");
            }
        }
        // by particle id, the pieces' particles are the one-rank frame's
        let by_id = |f: &sph_io::Frame| {
            let ids = f.scalar("id").unwrap();
            let mut order: Vec<usize> = (0..f.len()).collect();
            order.sort_by(|&a, &b| ids[a].total_cmp(&ids[b]));
            order
        };
        let (o1, o3) = (by_id(&one[k]), by_id(f));
        assert_eq!(o1.len(), o3.len(), "frame {k}: every particle once");
        let dx = o1
            .iter()
            .zip(&o3)
            .map(|(&a, &b)| {
                let (p, q) = (one[k].points[a], f.points[b]);
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() / 0.04
            })
            .fold(0.0, f64::max);
        assert!(dx < 1e-9, "frame {k}: |dx| {dx:e} dp");
    }
    for d in [out1, out3] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A solver owns its exchange; it stays `Send` (users move solvers into threads), which the
/// MPI communicator allows by holding no MPI handle.
#[test]
fn a_solver_is_send() {
    fn is_send<X: Send>() {}
    use super::neighbor_seam::Scheme;
    is_send::<sph_solver::Solver<f64, 2, sph_kernels::WendlandC2, Scheme>>();
}

/// Rank 1 of two fails in the middle of a step (its third halo refresh returns an error
/// before it exchanges anything) while rank 0 goes on to that refresh: rank 0 stops at the
/// refresh, where rank 1 announces its failure, and both end with rank 1's message; rank 0
/// writes the `failed` summary. Without the announcement the ranks would meet in different
/// collectives (with MPI, a hang).
#[test]
fn a_rank_that_fails_in_the_middle_of_a_step_ends_every_rank_with_its_message() {
    use super::neighbor_seam::{params, scheme, Scheme};
    use sph_solver::distributed::{
        run_distributed, Communicator, Decomposition, DomainExchange, Halo, HaloStats, Holding,
    };
    use sph_solver::state::{ParticleState, StateFields};

    /// The halo of a rank, whose `fail_at`-th refresh fails on rank 1.
    struct FailingHalo {
        inner: Halo<2>,
        rank: usize,
        refreshes: u64,
        fail_at: u64,
    }
    impl DomainExchange<f64, 2> for FailingHalo {
        fn distribute(
            &mut self,
            s: &mut ParticleState<f64, 2>,
            h: Holding<'_>,
        ) -> sph_core::SphResult<()> {
            self.inner.distribute(s, h)
        }
        fn gather_owned(
            &self,
            s: &ParticleState<f64, 2>,
        ) -> sph_core::SphResult<Option<(ParticleState<f64, 2>, Decomposition)>> {
            self.inner.gather_owned(s)
        }
        fn begin_step(
            &mut self,
            s: &mut ParticleState<f64, 2>,
            r: bool,
        ) -> sph_core::SphResult<()> {
            self.inner.begin_step(s, r)
        }
        fn refresh_halo(
            &mut self,
            s: &mut ParticleState<f64, 2>,
            f: StateFields,
        ) -> sph_core::SphResult<()> {
            self.refreshes += 1;
            if self.rank == 1 && self.refreshes == self.fail_at {
                return Err(sph_core::SphError::Other("injected failure".into()));
            }
            self.inner.refresh_halo(s, f)
        }
        fn owned(&self) -> usize {
            self.inner.owned()
        }
        fn global_max(&mut self, v: &mut [f64]) -> sph_core::SphResult<()> {
            self.inner.global_max(v)
        }
        fn global_sum(&mut self, v: &mut [f64]) -> sph_core::SphResult<()> {
            self.inner.global_sum(v)
        }
        fn gather_ids(&mut self, ids: &mut Vec<u32>) -> sph_core::SphResult<()> {
            self.inner.gather_ids(ids)
        }
        fn set_owned(&mut self, owned: usize) {
            self.inner.set_owned(owned)
        }
        fn stats(&self) -> HaloStats {
            self.inner.stats()
        }
    }

    let sc = scene(
        "dam_break_2d",
        &["dp=0.05", "t_end=0.05", "output.frame_interval=0"],
    );
    let (tx, rx) = std::sync::mpsc::channel();
    for c in ThreadComm::world(2) {
        let (sc, tx) = (sc.clone(), tx.clone());
        std::thread::spawn(move || {
            let rank = c.rank();
            let comm: Arc<dyn Communicator> = Arc::new(c);
            let (params, scheme) = (params(&sc), scheme(&sc));
            let p = sph_solver::build_particles::<2>(&sc).unwrap();
            let solver = sph_solver::Solver::<f64, 2, sph_kernels::WendlandC2, Scheme>::new(
                p,
                params,
                scheme,
                sph_boundary::Dbc,
            )
            .unwrap();
            let radius = solver.kernel().radius();
            let halo = Halo::<2>::new(
                comm.clone(),
                radius,
                Halo::<2>::width_for(radius, 0.0),
                sph_neighbors::Periodicity::none(),
            )
            .unwrap();
            let failing = FailingHalo {
                inner: halo,
                rank,
                refreshes: 0,
                fail_at: 3,
            };
            let mut solver = solver.with_exchange(Box::new(failing)).unwrap();
            let out = dir(&format!("mid_step_{rank}"));
            std::fs::create_dir_all(&out).unwrap();
            let r = run_distributed(&sc, RunOptions::new(&out), &mut solver, comm, true);
            let _ = tx.send((rank, r.map(|(s, _)| s), out));
        });
    }
    let mut results: Vec<_> = (0..2)
        .map(|_| {
            rx.recv_timeout(std::time::Duration::from_secs(120))
                .expect("a rank hangs")
        })
        .collect();
    results.sort_by_key(|r| r.0);
    for (rank, r, out) in results {
        let s = r.unwrap_or_else(|e| panic!("rank {rank}: {e}"));
        assert_eq!(s.status, RunStatus::Failed, "rank {rank}");
        let msg = s.error.unwrap_or_default();
        assert!(
            msg.starts_with("rank 1: injected failure"),
            "rank {rank}: {msg}"
        );
        if rank == 0 {
            let written = std::fs::read_to_string(out.join("summary.json")).unwrap();
            assert!(written.contains("injected failure"), "{written}");
        }
        let _ = std::fs::remove_dir_all(out);
    }
}

/// A shallow layer along a long tank, on 4 ranks: the bisection cuts it into 4 strips, and
/// each strip's halo goes point to point to the strips beside it alone (`ThreadComm` checks,
/// in builds with debug assertions, that nothing is sent to or from any other rank), with the
/// one-rank result to round-off.
#[test]
fn four_strips_exchange_their_halos_with_their_neighbours_alone() {
    let sets = [
        "dp=0.025",
        "t_end=0.02",
        "tank.max=[5.0, 1.0]",
        "fluid=[{ min = [0.0, 0.0], max = [5.0, 0.25] }]",
        "output.frame_interval=0",
        "output.observe_interval=0.01",
    ];
    let s = ranks_agree_on("dam_break_2d", &sets, 40, &[4]);
    assert_eq!(
        s.extra["halo_peers_max"].as_f64(),
        Some(2.0),
        "a strip's neighbours are the strips beside it"
    );
    // an all-to-all sends 3 messages per exchange on 4 ranks; the end strips send 1, the
    // middle ones 2
    let per_step = s.extra["messages_per_rank_per_step"].as_f64().unwrap();
    assert!(per_step > 0.0, "{per_step}");
    let exchanges = per_step / 1.5;
    assert!(
        (exchanges - exchanges.round()).abs() < 1e-9,
        "{per_step} messages per rank and step: not 1.5 per exchange"
    );
}

/// The probe tank of `tests/probes.rs` (a box held by its wall shell, point and line probes, a
/// gauge, the force on the box) with its water a column that collapses onto the box under
/// g = 9.81, and every observable on: measured every way a scene can.
fn measured_collapse() -> Scene {
    let text = crate::probes::TANK
        .replace(
            "[[fluid]]\nmin = [0.0, 0.0]\nmax = [2.0, 0.9]",
            "[[fluid]]\nmin = [0.0, 0.0]\nmax = [0.6, 0.9]",
        )
        .replace(
            "[observables]\nhydrostatic = true",
            "[observables]\nhydrostatic = true\nfront = true\ndecay = true\nprofile = true\n\
             profile_times = [0.1, 0.2]\ncenterline = true",
        );
    assert!(text.contains("max = [0.6, 0.9]") && text.contains("centerline = true"));
    let sets = [
        "t_end=0.3",
        "physics.gravity=[0.0,-9.81]",
        "output.observe_interval=0.02",
        "output.probe_interval=0.02",
    ];
    Scene::parse(&text, &sets.map(String::from)).unwrap()
}

/// Every measurement of a split run is reduced from each rank's share of its own particles,
/// and no particle is gathered to measure: the CSV files of 2 and 3 ranks hold the one-rank
/// values. Bound: the ranks' particles agree with one rank's to 1e-9 (the other tests here),
/// the shares are summed in another order, and the MLS fits of the probes amplify both by
/// their condition number (below 1e2 at these supports), so every value is within 1e-7 of the
/// largest magnitude in its column; a share left out (a rank's particles missing from a
/// sum) is of order one.
#[test]
fn measurements_of_a_split_run_are_the_ranks_shares_reduced() {
    let sc = measured_collapse();
    let files = [
        "probes.csv",
        "gauges.csv",
        "forces.csv",
        "front.csv",
        "decay.csv",
        "hydrostatic.csv",
        "profile.csv",
        "centerline_u.csv",
        "centerline_v.csv",
    ];
    let run = |ranks: usize| {
        let out = dir(&format!("measured_{ranks}"));
        let (s, _) = run_ranks(ranks, "measured", &|| (sc.clone(), RunOptions::new(&out)));
        let tables: Vec<_> = files
            .iter()
            .map(|f| sph_io::read_csv(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}")))
            .collect();
        let _ = std::fs::remove_dir_all(&out);
        (s, tables)
    };
    let (_, one) = run(1);
    for ranks in [2, 3] {
        let (s, split) = run(ranks);
        assert_eq!(s.extra["gathers"].as_f64(), Some(0.0), "{ranks} ranks");
        for ((name, a), b) in files.iter().zip(&one).zip(&split) {
            assert_eq!(a.header, b.header, "{name}");
            assert_eq!(a.rows.len(), b.rows.len(), "{name} on {ranks} ranks");
            assert!(!a.rows.is_empty(), "{name}: no rows");
            for c in 0..a.header.len() {
                let (ca, cb) = (a.column_at(c).unwrap(), b.column_at(c).unwrap());
                let scale = ca.iter().fold(1e-30f64, |m, v| m.max(v.abs()));
                for (k, (x, y)) in ca.iter().zip(&cb).enumerate() {
                    // (no fluid at the floor probe yet: NaN, and a level of −∞, in both)
                    assert!(
                        x == y || (x - y).abs() <= 1e-7 * scale || (x.is_nan() && y.is_nan()),
                        "{name} `{}` row {k} on {ranks} ranks: {y} against {x}",
                        a.header[c]
                    );
                }
            }
        }
    }
}

/// Every rank builds its own share of the scene (every other particle on 2 ranks), so a check
/// of the particles can fail on one rank alone: here fluid particle 1201, the second of a
/// block reaching into the outlet's buffer, is rank 1's. Every rank then ends with rank 1's
/// message, and none waits for the others in the first exchange.
#[test]
fn a_share_that_fails_to_build_on_one_rank_ends_every_rank_with_its_message() {
    let sc = scene(
        "channel_inlet_outlet_2d",
        &[
            "fluid=[{ min = [0.0, 0.0], max = [3.0, 1.0], velocity = [1.0, 0.0] }, \
             { min = [2.95, 0.5], max = [3.05, 0.55] }]",
            "t_end=0.01",
        ],
    );
    let out = dir("share_fails");
    let (tx, rx) = std::sync::mpsc::channel();
    for c in ThreadComm::world(2) {
        let (sc, tx, out) = (sc.clone(), tx.clone(), out.clone());
        std::thread::spawn(move || {
            let rank = sph_solver::distributed::Communicator::rank(&c);
            let mut opts = RunOptions::new(&out);
            opts.comm = Some(Arc::new(c));
            let r = sph_solver::run_scene(&sc, opts).map_err(|e| e.to_string());
            let _ = tx.send((rank, r));
        });
    }
    for _ in 0..2 {
        let (rank, r) = rx
            .recv_timeout(std::time::Duration::from_secs(120))
            .expect("a rank hangs");
        let e = r.expect_err("the share of rank 1 does not build");
        assert!(
            e.contains("fluid particle 1201") && e.contains("open boundary 1"),
            "rank {rank}: {e}"
        );
        if rank == 0 {
            assert!(e.starts_with("rank 1: "), "rank 0 names rank 1: {e}");
        }
    }
}
