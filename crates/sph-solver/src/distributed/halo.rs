//! The halo and migration of a rank ([`Halo`], the [`DomainExchange`] of the CPU solver).

use super::{Communicator, DomainExchange, Holding, Reduce, Subdomains};
use crate::checkpoint::{decode_state, encode_state, io_err};
use crate::state::{ParticleState, StateFields, StateScratch};
use sph_core::{Particles, SphError, SphResult, Vector};
use sph_io::{CheckpointReader, CheckpointWriter};
use sph_neighbors::{CellLinkedList, NeighborVisitor, Periodicity};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Steps between two checks of the load balance.
const BALANCE_INTERVAL: u64 = 50;

/// What the halo has cost so far (summed over the steps of this rank).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HaloStats {
    /// Halo particles received, summed over the steps.
    pub halo_particles: u64,
    /// Halo refreshes.
    pub refreshes: u64,
    /// Bytes this rank sent (halo and migration).
    pub bytes_sent: u64,
    /// Particles that moved to another rank.
    pub migrated: u64,
    /// Times the subdomains were cut anew for balance.
    pub rebalances: u64,
    /// Messages this rank sent to other ranks (halo, refreshes and migration; an all-to-all
    /// counts one per other rank).
    pub messages: u64,
    /// The most neighbouring subdomains this rank had at the start of a step: the ranks its
    /// halo messages went to ([`Subdomains::neighbors`]).
    pub peers_max: u64,
    /// Wall time in the exchange (encoding, messages, waiting for the other ranks, decoding;
    /// not the re-sort), the first distribution included.
    pub comm_time: Duration,
    /// Bytes this rank sent before the first step, to move its share of the scene to the
    /// particles' owners ([`Holding::Share`]; not in the counts of the steps above).
    pub distribution_bytes: u64,
}

/// How a run of several ranks was split when its checkpoint was written: the checkpoint's
/// particles are the ranks' owned particles, rank after rank, each rank's in its own order;
/// `counts[r]` of them are rank r's. A restart on as many ranks gives each its share, its
/// subdomain and its exchange's step count back, so the run continues bit for bit.
#[derive(Clone, Debug, PartialEq)]
pub struct Decomposition {
    /// Owned particles of each rank.
    pub counts: Vec<u64>,
    /// Each rank's subdomain: the D coordinates of its low corner, then those of its high one
    /// (±∞ on the outer faces).
    pub boxes: Vec<f64>,
    /// Steps the exchange has taken (the load-balance checks fall every
    /// `BALANCE_INTERVAL` of them).
    pub steps: u64,
}

impl Decomposition {
    /// Append the decomposition to a checkpoint (after the solver's records).
    pub fn put(&self, w: &mut CheckpointWriter) {
        w.u64s("rank_particles", &self.counts);
        w.f64s("rank_boxes", &self.boxes);
        w.u64s("rank_exchange_steps", &[self.steps]);
    }

    /// The decomposition if the checkpoint's next records hold one (a checkpoint of several
    /// ranks), `None` if not (one rank).
    pub fn take(r: &mut CheckpointReader) -> SphResult<Option<Self>> {
        if !r.next_is("rank_particles") {
            return Ok(None);
        }
        let counts = r.u64s("rank_particles").map_err(io_err)?;
        let boxes = r.f64s("rank_boxes").map_err(io_err)?;
        let [steps] = r.u64s("rank_exchange_steps").map_err(io_err)?[..] else {
            return Err(io_err(
                r.error("record `rank_exchange_steps` must hold 1 value"),
            ));
        };
        Ok(Some(Self {
            counts,
            boxes,
            steps,
        }))
    }
}

/// The fewest particles a rank sends per round of the first distribution
/// ([`Holding::Share`]).
const DISTRIBUTION_ROUND: usize = 1 << 16;

/// One rank's share of a domain-decomposed run: its subdomain (recursive coordinate
/// bisection by particle count, cut anew when the largest rank holds more than `imbalance`
/// times the mean), the particles it sends to each neighbour as their halo, and the exchange.
///
/// The halo of a rank is every particle of another rank within `width` of its box: one
/// interaction radius, plus the reach of an mDBC ghost node (twice the largest wall
/// distance |n_i|: a wall's density comes from the fluid around its mirror point), plus a skin
/// for the motion within one step (the halo is chosen at the start of a step and refreshed,
/// field by field and in the same order, after every pass that writes what a neighbour reads:
/// [`Halo::width_for`]).
pub struct Halo<const D: usize> {
    comm: Arc<dyn Communicator>,
    domains: Option<Subdomains<D>>,
    periodicity: Periodicity<f64, D>,
    width: f64,
    imbalance: f64,
    owned: usize,
    send: Vec<Vec<u32>>,
    /// The ranks whose subdomains lie within the halo width of this one's, ascending: the
    /// halo's messages go to and come from them alone ([`Subdomains::neighbors`]).
    peers: Vec<usize>,
    /// Halo particles from each rank, in rank order after the owned ones.
    recv: Vec<usize>,
    steps: u64,
    /// A cell list over the owned particles, for their re-sort.
    cells: CellLinkedList<f64, D>,
    order: Vec<u32>,
    scratch: StateScratch<f64, D>,
    /// Per step: the owned particles that left, by new owner, and the keep mask of the rest.
    leaving: Vec<Vec<u32>>,
    keep: Vec<bool>,
    /// The reduction buffer of [`gather_ids`](DomainExchange::gather_ids).
    gathered: Vec<f64>,
    stats: HaloStats,
}

impl<const D: usize> Halo<D> {
    /// The exchange of rank `comm.rank()`: interaction radius `radius`, halo `width` (at
    /// least the radius), the run's periodicity.
    pub fn new(
        comm: Arc<dyn Communicator>,
        radius: f64,
        width: f64,
        periodicity: Periodicity<f64, D>,
    ) -> SphResult<Self> {
        if !(radius > 0.0 && width >= radius && width.is_finite()) {
            return Err(SphError::invalid(
                "halo",
                format!("the halo width {width} must be at least the interaction radius {radius}"),
            ));
        }
        Ok(Self {
            send: vec![Vec::new(); comm.size()],
            peers: Vec::new(),
            recv: vec![0; comm.size()],
            comm,
            domains: None,
            periodicity,
            width,
            imbalance: 1.1,
            owned: 0,
            steps: 0,
            cells: CellLinkedList::new(radius, periodicity),
            order: Vec::new(),
            scratch: StateScratch::default(),
            leaving: Vec::new(),
            keep: Vec::new(),
            gathered: Vec::new(),
            stats: HaloStats::default(),
        })
    }

    /// The halo width of a solver with interaction radius `radius` whose mDBC ghost nodes
    /// reach `max_wall_distance` = max|n_i| (0 without ghost nodes): radius + 2 max|n_i| + a
    /// skin of a quarter radius. The skin covers the motion of two particles within a step:
    /// at CFL ≤ 0.4 a particle moves at most 0.4 h |v|/c, far below R/8 for Ma ≤ 0.3.
    pub fn width_for(radius: f64, max_wall_distance: f64) -> f64 {
        1.25 * radius + 2.0 * max_wall_distance
    }

    /// The current subdomains (after the first step).
    pub fn subdomains(&self) -> Option<&Subdomains<D>> {
        self.domains.as_ref()
    }

    fn reduce(&self, v: &mut [f64], op: Reduce) {
        self.comm.all_reduce(v, op);
    }

    /// The first collective of every exchange call: whether a rank failed in the middle of
    /// this step. A rank whose pass fails skips the rest of its step and announces the
    /// failure with the same reduction (the first of `run::failure_agreement`), so the ranks
    /// still in their step stop here with [`SphError::RankFailed`] instead of waiting in a
    /// collective the failed rank never joins.
    fn peers_alive(&self) -> SphResult<()> {
        let mut first = [f64::INFINITY];
        self.comm.all_reduce(&mut first, Reduce::Min);
        if first[0].is_finite() {
            return Err(SphError::RankFailed {
                rank: first[0] as usize,
            });
        }
        Ok(())
    }

    /// Send the particles at `out[r]` to rank r, drop them here, append what arrives.
    fn migrate(&mut self, state: &mut ParticleState<f64, D>, out: &[Vec<u32>]) -> SphResult<()> {
        let me = self.comm.rank();
        let mut msgs = Vec::with_capacity(out.len());
        for (r, idx) in out.iter().enumerate() {
            if r == me || idx.is_empty() {
                msgs.push(Vec::new());
            } else {
                let m = encode_state(&state.select(idx));
                self.stats.bytes_sent += m.len() as u64;
                self.stats.migrated += idx.len() as u64;
                msgs.push(m);
            }
        }
        let mut keep = std::mem::take(&mut self.keep);
        keep.clear();
        keep.resize(state.len(), true);
        for (r, idx) in out.iter().enumerate() {
            if r != me {
                for &i in idx {
                    keep[i as usize] = false;
                }
            }
        }
        // A particle moves less than the halo's skin in a step, so its new owner is a peer; one
        // that jumped farther, or a step whose subdomains were cut anew, takes the
        // all-to-all (decided by every rank together: the ranks must call the same exchange).
        let far = out
            .iter()
            .enumerate()
            .any(|(r, idx)| r != me && !idx.is_empty() && self.peers.binary_search(&r).is_err());
        let mut any_far = [f64::from(u8::from(far))];
        self.reduce(&mut any_far, Reduce::Max);
        let recv = if any_far[0] > 0.0 {
            self.stats.messages += self.comm.size() as u64 - 1;
            self.comm.all_to_all(msgs)
        } else {
            self.stats.messages += self.peers.len() as u64;
            self.comm.exchange(&self.peers, msgs)
        };
        if keep.iter().any(|k| !k) {
            state.retain(&keep)?;
        }
        self.keep = keep;
        self.append_from(state, recv, "migration")
    }

    fn append_from(
        &mut self,
        state: &mut ParticleState<f64, D>,
        recv: Vec<Vec<u8>>,
        what: &str,
    ) -> SphResult<()> {
        for (r, m) in recv.into_iter().enumerate() {
            if m.is_empty() {
                continue;
            }
            let s = decode_state::<f64, D>(m, &format!("<{what} message from rank {r}>"))?;
            state.append(s)?;
        }
        Ok(())
    }

    /// [`DomainExchange::distribute`] from the ranks' shares of the scene: the bisection of
    /// all of them together (the histograms summed over the ranks: integer counts, so the
    /// cuts of the whole scene's bisection), every particle sent to its owner (all to all),
    /// and the owned particles put in the order of their ids, which is the order of the whole
    /// scene's particles that a rank holding all of them keeps: the run is the same.
    fn gather_share(&mut self, state: &mut ParticleState<f64, D>) -> SphResult<()> {
        self.peers_alive()?;
        let start = Instant::now();
        let (me, size) = (self.comm.rank(), self.comm.size());
        let comm = self.comm.clone();
        let d = Subdomains::bisect(
            &state.particles.pos,
            size,
            self.periodicity,
            &mut |v, op| comm.all_reduce(v, op),
        );
        // no peers yet: the migration goes all to all; the steps' counts leave it out
        self.peers.clear();
        let before = self.stats;
        // in rounds of at most an eighth of the share per rank, so that the messages in
        // flight (encoded, sent, received, decoded) stay a fraction of the share
        let budget = (state.len() / 8).max(DISTRIBUTION_ROUND);
        let mut out = vec![Vec::new(); size];
        loop {
            out.iter_mut().for_each(Vec::clear);
            let mut sent = 0;
            for (i, x) in state.particles.pos.iter().enumerate() {
                let o = d.owner(x);
                if o != me {
                    out[o].push(i as u32);
                    sent += 1;
                    if sent == budget {
                        break;
                    }
                }
            }
            let mut sending = [f64::from(u8::from(sent > 0))];
            self.reduce(&mut sending, Reduce::Max);
            if sending[0] == 0.0 {
                break;
            }
            self.migrate(state, &out)?;
            self.peers_alive()?;
        }
        self.stats = HaloStats {
            distribution_bytes: self.stats.bytes_sent - before.bytes_sent,
            comm_time: self.stats.comm_time,
            ..before
        };
        self.domains = Some(d);
        let mut order: Vec<u32> = (0..state.len() as u32).collect();
        order.sort_unstable_by_key(|&i| state.ids[i as usize]);
        state.permute(&order, &mut self.scratch)?;
        self.owned = state.len();
        self.stats.comm_time += start.elapsed();
        Ok(())
    }

    /// [`DomainExchange::distribute`] from a checkpoint of as many ranks: this rank's share
    /// of the checkpoint's particles, its subdomain and step count as they were.
    fn take_up(&mut self, state: &mut ParticleState<f64, D>, dec: &Decomposition) -> SphResult<()> {
        let (me, size) = (self.comm.rank(), self.comm.size());
        let total: u64 = dec.counts.iter().sum();
        if total != state.len() as u64 || dec.boxes.len() != size * 2 * D {
            return Err(SphError::Other(format!(
                "checkpoint: the decomposition of {size} ranks holds {total} particles and {} \
                 box coordinates; the state has {} particles, {size} boxes need {}",
                dec.boxes.len(),
                state.len(),
                size * 2 * D
            )));
        }
        let from = dec.counts[..me].iter().sum::<u64>() as usize;
        let to = from + dec.counts[me] as usize;
        let keep: Vec<bool> = (0..state.len()).map(|i| (from..to).contains(&i)).collect();
        state.retain(&keep)?;
        let boxes = dec
            .boxes
            .chunks_exact(2 * D)
            .map(|c| {
                (
                    Vector::<f64, D>::from_column_slice(&c[..D]),
                    Vector::<f64, D>::from_column_slice(&c[D..]),
                )
            })
            .collect();
        self.domains = Some(Subdomains::from_boxes(boxes, self.periodicity));
        self.steps = dec.steps;
        self.owned = state.len();
        Ok(())
    }

    /// Re-sort the owned particles by cell (the memory locality of the pair loop), in the
    /// order of the cell list's counting sort.
    fn sort_by_cell(&mut self, state: &mut ParticleState<f64, D>) -> SphResult<()> {
        NeighborVisitor::rebuild(&mut self.cells, &state.particles.pos)?;
        let Some(order) = NeighborVisitor::order(&self.cells) else {
            return Ok(());
        };
        self.order.clear();
        self.order.extend_from_slice(order);
        state.permute(&self.order, &mut self.scratch)
    }
}

impl<const D: usize> DomainExchange<f64, D> for Halo<D> {
    fn distribute(
        &mut self,
        state: &mut ParticleState<f64, D>,
        holding: Holding<'_>,
    ) -> SphResult<()> {
        let (me, size) = (self.comm.rank(), self.comm.size());
        let resume = match holding {
            Holding::Share => return self.gather_share(state),
            Holding::Whole(resume) => resume,
        };
        if let Some(dec) = resume.filter(|dec| dec.counts.len() == size) {
            return self.take_up(state, dec);
        }
        let d = Subdomains::bisect(
            &state.particles.pos,
            self.comm.size(),
            self.periodicity,
            &mut |_, _| {},
        );
        let keep: Vec<bool> = state
            .particles
            .pos
            .iter()
            .map(|x| d.owner(x) == me)
            .collect();
        state.retain(&keep)?;
        self.domains = Some(d);
        self.owned = state.len();
        Ok(())
    }

    fn gather_owned(
        &self,
        state: &ParticleState<f64, D>,
    ) -> SphResult<Option<(ParticleState<f64, D>, Decomposition)>> {
        let owned = self.owned.min(state.len());
        let idx: Vec<u32> = (0..owned as u32).collect();
        let all = self.comm.gather(encode_state(&state.select(&idx)));
        if self.comm.rank() != 0 {
            return Ok(None);
        }
        let d = self.domains.as_ref().ok_or_else(|| {
            SphError::Other("a checkpoint of several ranks before distribute".into())
        })?;
        let mut g = ParticleState::new(Particles::new());
        let mut counts = Vec::with_capacity(all.len());
        for (r, m) in all.into_iter().enumerate() {
            let s = decode_state(m, &format!("<checkpoint particles of rank {r}>"))?;
            counts.push(s.len() as u64);
            g.append(s)?;
        }
        let boxes = d
            .boxes
            .iter()
            .flat_map(|(lo, hi)| lo.iter().chain(hi.iter()).copied())
            .collect();
        let dec = Decomposition {
            counts,
            boxes,
            steps: self.steps,
        };
        Ok(Some((g, dec)))
    }

    fn begin_step(&mut self, state: &mut ParticleState<f64, D>, resort: bool) -> SphResult<()> {
        self.peers_alive()?;
        let start = Instant::now();
        let (me, size) = (self.comm.rank(), self.comm.size());
        if self.domains.is_none() {
            return Err(SphError::Other(
                "DomainExchange::distribute must run before the first step".into(),
            ));
        }
        state.truncate(self.owned);
        if self.steps.is_multiple_of(BALANCE_INTERVAL) {
            let mut counts = vec![0.0; size];
            counts[me] = state.len() as f64;
            self.reduce(&mut counts, Reduce::Sum);
            let mean = counts.iter().sum::<f64>() / size as f64;
            let max = counts.iter().copied().fold(0.0, f64::max);
            if max > self.imbalance * mean {
                let comm = self.comm.clone();
                self.domains = Some(Subdomains::bisect(
                    &state.particles.pos,
                    size,
                    self.periodicity,
                    &mut |v, op| comm.all_reduce(v, op),
                ));
                self.stats.rebalances += 1;
            }
        }
        let d = self.domains.as_ref().expect("checked above");
        self.peers = d.neighbors(me, self.width);
        self.stats.peers_max = self.stats.peers_max.max(self.peers.len() as u64);
        // the particles that left, by their new owner (buffers kept from step to step)
        let mut out = std::mem::take(&mut self.leaving);
        out.resize_with(size, Vec::new);
        out.iter_mut().for_each(Vec::clear);
        for (i, x) in state.particles.pos.iter().enumerate() {
            let o = d.owner(x);
            if o != me {
                out[o].push(i as u32);
            }
        }
        self.migrate(state, &out)?;
        self.leaving = out;
        // a rank whose migration message did not decode has stopped here
        self.peers_alive()?;
        // the re-sort is the solver's work, not communication
        let mut sort_time = Duration::ZERO;
        if resort {
            let t = Instant::now();
            self.sort_by_cell(state)?;
            sort_time = t.elapsed();
        }
        self.owned = state.len();
        let d = self.domains.as_ref().expect("subdomains set above");
        for (r, list) in self.send.iter_mut().enumerate() {
            list.clear();
            // an owned particle lies in this rank's box, so none is within the width of a
            // box farther away than that
            if self.peers.binary_search(&r).is_err() {
                continue;
            }
            list.extend(
                state
                    .particles
                    .pos
                    .iter()
                    .enumerate()
                    .filter(|(_, x)| d.distance(x, r) < self.width)
                    .map(|(i, _)| i as u32),
            );
        }
        // this step's halo, every array of it; the refreshes after the passes send only the
        // fields a pass wrote
        let msgs: Vec<Vec<u8>> = self
            .send
            .iter()
            .map(|idx| {
                if idx.is_empty() {
                    Vec::new()
                } else {
                    encode_state(&state.select(idx))
                }
            })
            .collect();
        self.stats.bytes_sent += msgs.iter().map(|m| m.len() as u64).sum::<u64>();
        self.stats.messages += self.peers.len() as u64;
        let recv = self.comm.exchange(&self.peers, msgs);
        for (r, m) in recv.into_iter().enumerate() {
            let before = state.len();
            if !m.is_empty() {
                let s = decode_state::<f64, D>(m, &format!("<halo message from rank {r}>"))?;
                state.append(s)?;
            }
            self.recv[r] = state.len() - before;
        }
        self.stats.halo_particles += (state.len() - self.owned) as u64;
        self.steps += 1;
        self.stats.comm_time += start.elapsed().saturating_sub(sort_time);
        Ok(())
    }

    fn refresh_halo(
        &mut self,
        state: &mut ParticleState<f64, D>,
        fields: StateFields,
    ) -> SphResult<()> {
        if !state.packs_any(fields) {
            return Ok(());
        }
        self.peers_alive()?;
        let start = Instant::now();
        let halo: usize = self.recv.iter().sum();
        if state.len() != self.owned + halo {
            return Err(SphError::Other(format!(
                "halo refresh: {} particles, expected {} owned + {halo} halo",
                state.len(),
                self.owned
            )));
        }
        let msgs: Vec<Vec<u8>> = self
            .send
            .iter()
            .map(|idx| {
                let mut m = Vec::new();
                state.pack(idx, fields, &mut m);
                m
            })
            .collect();
        self.stats.bytes_sent += msgs.iter().map(|m| m.len() as u64).sum::<u64>();
        self.stats.messages += self.peers.len() as u64;
        let recv = self.comm.exchange(&self.peers, msgs);
        let mut at = self.owned;
        for (r, m) in recv.iter().enumerate() {
            state
                .unpack(at, self.recv[r], fields, m)
                .map_err(|e| SphError::Other(format!("halo refresh from rank {r}: {e}")))?;
            at += self.recv[r];
        }
        self.stats.refreshes += 1;
        self.stats.comm_time += start.elapsed();
        Ok(())
    }

    fn owned(&self) -> usize {
        self.owned
    }

    fn global_max(&mut self, values: &mut [f64]) -> SphResult<()> {
        self.peers_alive()?;
        self.reduce(values, Reduce::Max);
        Ok(())
    }

    fn global_sum(&mut self, values: &mut [f64]) -> SphResult<()> {
        self.peers_alive()?;
        self.reduce(values, Reduce::Sum);
        Ok(())
    }

    fn gather_ids(&mut self, ids: &mut Vec<u32>) -> SphResult<()> {
        self.peers_alive()?;
        let (me, size) = (self.comm.rank(), self.comm.size());
        // the counts, then every rank's ids in its slot (u32 is exact in f64)
        let mut buf = std::mem::take(&mut self.gathered);
        buf.clear();
        buf.resize(size, 0.0);
        buf[me] = ids.len() as f64;
        self.reduce(&mut buf, Reduce::Sum);
        let total = buf.iter().sum::<f64>() as usize;
        let start = buf[..me].iter().sum::<f64>() as usize;
        if total > 0 {
            buf.clear();
            buf.resize(total, 0.0);
            for (slot, &id) in buf[start..].iter_mut().zip(ids.iter()) {
                *slot = f64::from(id);
            }
            self.reduce(&mut buf, Reduce::Sum);
        }
        ids.clear();
        ids.extend(buf.iter().take(total).map(|&x| x as u32));
        self.gathered = buf;
        Ok(())
    }

    fn set_owned(&mut self, owned: usize) {
        self.owned = owned;
        self.recv.iter_mut().for_each(|r| *r = 0);
    }

    fn stats(&self) -> HaloStats {
        self.stats
    }
}
