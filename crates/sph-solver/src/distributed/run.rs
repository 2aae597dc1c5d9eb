//! The run loop of a domain-decomposed run: rank 0 runs [`run_simulation`] on the particles
//! gathered from every rank; the others step when it steps and send their particles when it
//! observes or writes a checkpoint.

use super::{Communicator, Reduce};
use crate::checkpoint::io_err;
use crate::observe::{Measurement, Measures, Partials};
use crate::run::{frame_of, run_simulation, HostState, RunOptions, Simulation};
use crate::scene::Scene;
use crate::state::{ParticleState, StateScratch};
use sph_core::{Particles, SphError, SphResult};
use sph_io::{CheckpointWriter, Encoding, Frame, FrameWriter, Summary};
use std::path::PathBuf;
use std::sync::Arc;

/// What rank 0 tells the others to do next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
enum Command {
    Step = 1,
    Gather = 2,
    Stop = 3,
    Checkpoint = 4,
    Frame = 5,
    Measure = 6,
}

/// Run `sim` (this rank's solver, already split by a [`Halo`](super::Halo)) as one rank of
/// `comm`. Rank 0 writes every output file except the frame pieces (each rank writes its own)
/// and returns the run's summary, with the rank count, each rank's particle count and the time
/// spent in communication, and, with `gather`, every rank's final particles ordered by id; the
/// other ranks return the same summary fields and no particles. Observables, probes and the
/// summary's totals are measured by every rank of its own particles and reduced
/// ([`Simulation::measure`]): particles leave their rank only for a checkpoint and for the
/// final `gather`. A rank whose step fails ends the run on every rank with its message
/// (`rank k: …`) and a `failed` summary.
pub fn run_distributed<const D: usize>(
    scene: &Scene,
    opts: RunOptions<'_>,
    sim: &mut dyn Simulation<D>,
    comm: Arc<dyn Communicator>,
    gather: bool,
) -> SphResult<(Summary, Option<ParticleState<f64, D>>)> {
    let mut ranks = Ranks {
        sim,
        comm,
        out: opts.out_dir.clone(),
        gathered: ParticleState::new(Particles::new()),
        scratch: StateScratch::default(),
        measures: None,
        gathers: 0,
    };
    if ranks.comm.rank() != 0 {
        // what rank 0 measures, this rank measures of its own particles
        let measures = Measures::new(scene);
        let measures = ranks.agree(measures)?;
        ranks.measures = Some(measures);
        // a failed step is rank 0's to report (its summary says failed): this rank ends
        // normally, so that `mpirun` does not abort rank 0 before it has written it
        let followed = ranks.follow();
        let mut summary = Summary::default();
        ranks.add_statistics(&mut summary);
        if let Err(e) = followed {
            summary.status = sph_io::RunStatus::Failed;
            summary.error = Some(e.to_string());
        }
        return Ok((summary, None));
    }
    let out = opts.out_dir.clone();
    // the others build their measures now (run_simulation builds rank 0's): one agreement
    ranks.agree(Ok(()))?;
    let result = run_simulation(scene, opts, &mut ranks);
    let gathered = if gather {
        ranks.command(Command::Gather);
        ranks.gather()
    } else {
        Ok(())
    };
    ranks.command(Command::Stop);
    let mut summary = Summary::default();
    ranks.add_statistics(&mut summary);
    let mut s = result?;
    for (k, v) in summary.extra {
        s.set_extra(k, v);
    }
    s.write(&out).map_err(|e| SphError::Other(e.to_string()))?;
    gathered?;
    Ok((s, gather.then_some(ranks.gathered)))
}

struct Ranks<'s, const D: usize> {
    sim: &'s mut dyn Simulation<D>,
    comm: Arc<dyn Communicator>,
    /// The output directory (every rank writes its frame pieces there).
    out: PathBuf,
    /// Rank 0: every rank's particles as of the last gather, by particle id.
    gathered: ParticleState<f64, D>,
    scratch: StateScratch<f64, D>,
    /// The other ranks: what they measure of their own particles when rank 0 says so.
    measures: Option<Measures<D>>,
    /// Rank 0: how often the run loop asked for every particle ([`Simulation::host`]).
    gathers: u64,
}

impl<const D: usize> Ranks<'_, D> {
    /// Rank 0 says what comes next: one reduction (the others add 0).
    fn command(&self, c: Command) {
        let mut v = [c as u8 as f64];
        self.comm.all_reduce(&mut v, Reduce::Max);
    }

    fn next_command(&self) -> u8 {
        let mut v = [0.0];
        self.comm.all_reduce(&mut v, Reduce::Max);
        v[0] as u8
    }

    /// The other ranks' loop: do what rank 0 says until it says stop (after a failed step
    /// too: rank 0 writes the failed summary, then stops every rank).
    fn follow(&mut self) -> SphResult<()> {
        let mut failed = Ok(());
        loop {
            let c = self.next_command();
            let r = match c {
                x if x == Command::Step as u8 => self.step_all().map(|_| ()),
                x if x == Command::Gather as u8 => self.gather(),
                // rank 0 writes the checkpoint; this rank sends its particles
                x if x == Command::Checkpoint as u8 => self
                    .sim
                    .save_checkpoint(&mut CheckpointWriter::new(8, D as u8)),
                x if x == Command::Frame as u8 => self.frame_piece(None).map(|_| ()),
                x if x == Command::Measure as u8 => self.measure_all(None).map(|_| ()),
                _ => return failed,
            };
            if let Err(e) = r {
                failed = Err(e);
            }
        }
    }

    /// One step on every rank; a failure on any rank fails it on all, with that rank's message.
    fn step_all(&mut self) -> SphResult<f64> {
        let r = self.sim.step();
        self.agree(r)
    }

    /// This rank's piece of a frame: rank 0 passes the frames' writer (and sends the frame's
    /// number, time and encoding), the others receive them. Every rank writes its owned
    /// particles; the result is agreed, so a piece that cannot be written fails every rank
    /// with that rank's message. Returns this rank's piece (rank 0 declares the `.pvtu`'s
    /// fields from it).
    fn frame_piece(&mut self, frames: Option<(&FrameWriter, f64)>) -> SphResult<Frame> {
        let mut msg = Vec::with_capacity(17);
        if let Some((fw, t)) = frames {
            msg.extend_from_slice(&(fw.next_index() as u64).to_le_bytes());
            msg.extend_from_slice(&t.to_le_bytes());
            msg.push((fw.encoding() == Encoding::Ascii) as u8);
        }
        let msg = self.comm.broadcast(0, msg);
        let piece = (|| {
            let bad = || SphError::Other("a frame command of the wrong length".into());
            let index = u64::from_le_bytes(msg.get(0..8).ok_or_else(bad)?.try_into().unwrap());
            let t = f64::from_le_bytes(msg.get(8..16).ok_or_else(bad)?.try_into().unwrap());
            let encoding = match msg.get(16).ok_or_else(bad)? {
                1 => Encoding::Ascii,
                _ => Encoding::Base64,
            };
            let mine = self.owned_particles()?;
            let f = frame_of(&mine.particles, &mine.ids, t).map_err(io_err)?;
            let path = self
                .out
                .join(sph_io::piece_name(index as usize, self.comm.rank()));
            f.write_vtu(&path, encoding).map_err(io_err)?;
            Ok(f)
        })();
        self.agree(piece)
    }

    /// A measurement on every rank, each of its own particles, the shares reduced on every
    /// rank (sums added, maxima the largest): rank 0 passes its measures, the measurement and
    /// its time (and sends the last two), the others receive them and take their own measures.
    /// A rank whose share fails fails every rank with its message.
    fn measure_all(
        &mut self,
        mine: Option<(&mut Measures<D>, Measurement, f64)>,
    ) -> SphResult<Partials> {
        let mut msg = Vec::with_capacity(9);
        if let Some((_, what, t)) = &mine {
            msg.push(*what as u8);
            msg.extend_from_slice(&t.to_le_bytes());
        }
        let msg = self.comm.broadcast(0, msg);
        let Ranks {
            sim,
            measures,
            comm,
            ..
        } = self;
        let share = (|| {
            let bad = || SphError::Other("a measure command of the wrong form".into());
            let what = msg
                .first()
                .and_then(|&v| Measurement::from_u8(v))
                .ok_or_else(bad)?;
            let t = f64::from_le_bytes(msg.get(1..9).ok_or_else(bad)?.try_into().unwrap());
            let m = match mine {
                Some((m, ..)) => m,
                None => measures.as_mut().ok_or_else(bad)?,
            };
            let (state, owned) = sim.particle_state().ok_or_else(|| {
                SphError::Other("this simulation cannot run on several ranks".into())
            })?;
            m.partials(what, &state.particles, owned, t)
        })();
        let mut r = failure_agreement(&**comm, share)?;
        comm.all_reduce(&mut r.sums, Reduce::Sum);
        comm.all_reduce(&mut r.maxes, Reduce::Max);
        Ok(r)
    }

    /// [`failure_agreement`] over this run's ranks.
    fn agree<R>(&self, r: SphResult<R>) -> SphResult<R> {
        failure_agreement(&*self.comm, r)
    }

    /// A copy of this rank's owned particles (the halo left out).
    fn owned_particles(&self) -> SphResult<ParticleState<f64, D>> {
        let (state, owned) = self
            .sim
            .particle_state()
            .ok_or_else(|| SphError::Other("this simulation cannot run on several ranks".into()))?;
        let idx: Vec<u32> = (0..owned as u32).collect();
        Ok(state.select(&idx))
    }

    /// Every rank's owned particles to rank 0, ordered by particle id there.
    fn gather(&mut self) -> SphResult<()> {
        let Some(mut g) = self.sim.gather_owned()? else {
            return Ok(());
        };
        let mut order: Vec<u32> = (0..g.len() as u32).collect();
        order.sort_by_key(|&i| g.ids[i as usize]);
        g.permute(&order, &mut self.scratch)?;
        self.gathered = g;
        Ok(())
    }

    /// The rank count, each rank's particle count, how often rank 0 gathered every particle
    /// during the run (`gathers`), and the exchange's cost (the largest
    /// communication time over the ranks, the mean halo, bytes and messages sent, the most
    /// neighbouring subdomains of a rank), into `summary`'s extra
    /// fields on every rank.
    fn add_statistics(&mut self, summary: &mut Summary) {
        let (me, size) = (self.comm.rank(), self.comm.size());
        let owned = self.sim.particle_state().map_or(0, |(_, n)| n);
        let st = self.sim.exchange_stats().unwrap_or_default();
        let mut counts = vec![0.0; size];
        counts[me] = owned as f64;
        self.comm.all_reduce(&mut counts, Reduce::Sum);
        let mut sums = [
            st.halo_particles as f64 / self.sim.steps().max(1) as f64,
            st.bytes_sent as f64,
            st.migrated as f64,
            st.messages as f64,
            st.distribution_bytes as f64,
        ];
        self.comm.all_reduce(&mut sums, Reduce::Sum);
        let mut comm_time = [
            st.comm_time.as_secs_f64(),
            st.rebalances as f64,
            st.peers_max as f64,
        ];
        self.comm.all_reduce(&mut comm_time, Reduce::Max);
        let mut comm_min = [st.comm_time.as_secs_f64()];
        self.comm.all_reduce(&mut comm_min, Reduce::Min);
        let steps = self.sim.steps().max(1) as f64;
        summary.set_extra("ranks", size as f64);
        summary.set_extra("rank_particles", counts);
        // every measurement is reduced from the ranks' shares: 0 unless a simulation asks the
        // run loop for its particles
        summary.set_extra("gathers", self.gathers as f64);
        summary.set_extra("halo_particles_per_rank", sums[0] / size as f64);
        summary.set_extra(
            "bytes_sent_per_rank_per_step",
            sums[1] / size as f64 / steps,
        );
        summary.set_extra("migrated_particles", sums[2]);
        // moving the ranks' shares of the scene to their subdomains, before the first step
        summary.set_extra("distribution_bytes_per_rank", sums[4] / size as f64);
        summary.set_extra("messages_per_rank_per_step", sums[3] / size as f64 / steps);
        summary.set_extra("halo_peers_max", comm_time[2]);
        // the largest and the smallest over the ranks: waiting for a slower rank counts here,
        // so the spread shows the load imbalance
        summary.set_extra("communication_seconds", comm_time[0]);
        summary.set_extra("communication_seconds_min", comm_min[0]);
        summary.set_extra("rebalances", comm_time[1]);
    }
}

impl<const D: usize> Simulation<D> for Ranks<'_, D> {
    fn scheme_name(&self) -> &'static str {
        self.sim.scheme_name()
    }
    fn kernel_name(&self) -> &'static str {
        self.sim.kernel_name()
    }
    fn boundary_name(&self) -> &'static str {
        self.sim.boundary_name()
    }
    fn time(&self) -> f64 {
        self.sim.time()
    }
    fn steps(&self) -> u64 {
        self.sim.steps()
    }
    fn force_evaluations(&self) -> u64 {
        self.sim.force_evaluations()
    }
    fn step(&mut self) -> SphResult<f64> {
        self.command(Command::Step);
        self.step_all()
    }
    fn save_checkpoint(&self, w: &mut CheckpointWriter) -> SphResult<()> {
        self.command(Command::Checkpoint);
        self.sim.save_checkpoint(w)
    }
    fn frames_in_pieces(&self) -> bool {
        true
    }
    fn write_frame_pieces(&mut self, frames: &mut FrameWriter, t: f64) -> SphResult<()> {
        self.command(Command::Frame);
        let piece = self.frame_piece(Some((frames, t)))?;
        frames
            .add_pieces(&piece, self.comm.size())
            .map_err(io_err)?;
        Ok(())
    }
    fn measure(
        &mut self,
        measures: &mut Measures<D>,
        what: Measurement,
        t: f64,
    ) -> SphResult<Partials> {
        self.command(Command::Measure);
        self.measure_all(Some((measures, what, t)))
    }
    fn host(&mut self) -> SphResult<HostState<'_, D>> {
        self.gathers += 1;
        self.command(Command::Gather);
        self.gather()?;
        Ok(HostState {
            particles: &self.gathered.particles,
            ids: &self.gathered.ids,
        })
    }
    fn open_flux(&self) -> Option<(f64, f64)> {
        // every rank holds the masses summed over the ranks (Solver::step)
        self.sim.open_flux()
    }
}

/// `r` on every rank if it is `Ok` on every rank; otherwise, on every rank, the error of the
/// first rank that failed, as `rank k: …`. One reduction (the same one every exchange call of
/// a [`Halo`](super::Halo) starts with, so a rank that failed in the middle of a step meets the
/// others at their next exchange), then the failed rank's message to all. A rank that was
/// stopped by that announcement ([`SphError::RankFailed`]) has had its reduction already.
pub(crate) fn failure_agreement<R>(comm: &dyn Communicator, r: SphResult<R>) -> SphResult<R> {
    let me = comm.rank();
    let src = match &r {
        Err(SphError::RankFailed { rank }) => *rank,
        _ => {
            let mut first = [if r.is_err() { me as f64 } else { f64::INFINITY }];
            comm.all_reduce(&mut first, Reduce::Min);
            if !first[0].is_finite() {
                return r;
            }
            first[0] as usize
        }
    };
    let msg = match &r {
        Err(e) if me == src => e.to_string().into_bytes(),
        _ => Vec::new(),
    };
    let msg = comm.broadcast(src, msg);
    Err(SphError::Other(format!(
        "rank {src}: {}",
        String::from_utf8_lossy(&msg)
    )))
}
