//! [`SphCommunicator`] (`sph_solver`'s `Communicator`) over rsmpi.

use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;
use sph_solver::distributed::{Communicator as SphCommunicator, Reduce};

/// The collectives of a distributed run over MPI's world communicator. All calls come from
/// the thread that initialised MPI (`Threading::Funneled`): the solver's rayon threads never
/// call MPI. It holds no MPI handle (each call takes `MPI_COMM_WORLD` anew, a constant), so it
/// is `Send` and `Sync` and a solver holding it stays `Send`; create it after MPI is initialised
/// ([`world`](crate::world)).
#[derive(Clone, Copy, Debug, Default)]
pub struct MpiComm;

impl MpiComm {
    /// The world communicator (MPI must be initialised).
    pub fn world() -> Self {
        Self
    }
}

/// The tag of the halo's point-to-point messages ([`SphCommunicator::exchange`]).
const HALO_TAG: mpi::Tag = 17;

fn world() -> SimpleCommunicator {
    SimpleCommunicator::world()
}

/// Message lengths as MPI counts. A message of 2 GiB or more (a halo of tens of millions of
/// particles on one rank pair) would not fit MPI's `int` count: MPI is aborted with a message
/// rather than sending a truncated one.
fn count(world: &SimpleCommunicator, n: usize) -> Count {
    Count::try_from(n).unwrap_or_else(|_| {
        eprintln!("error: an MPI message of {n} bytes exceeds MPI's 2 GiB count limit");
        world.abort(2)
    })
}

fn displacements(counts: &[Count]) -> Vec<Count> {
    let mut d = Vec::with_capacity(counts.len());
    let mut at: Count = 0;
    for c in counts {
        d.push(at);
        at += c;
    }
    d
}

fn split(buf: Vec<u8>, counts: &[Count]) -> Vec<Vec<u8>> {
    let mut out = Vec::with_capacity(counts.len());
    let mut at = 0usize;
    for &c in counts {
        out.push(buf[at..at + c as usize].to_vec());
        at += c as usize;
    }
    out
}

impl SphCommunicator for MpiComm {
    fn rank(&self) -> usize {
        world().rank() as usize
    }

    fn size(&self) -> usize {
        world().size() as usize
    }

    fn all_reduce(&self, values: &mut [f64], op: Reduce) {
        let send = values.to_vec();
        match op {
            Reduce::Sum => world().all_reduce_into(&send[..], values, SystemOperation::sum()),
            Reduce::Min => world().all_reduce_into(&send[..], values, SystemOperation::min()),
            Reduce::Max => world().all_reduce_into(&send[..], values, SystemOperation::max()),
        }
    }

    fn all_to_all(&self, send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let send_counts: Vec<Count> = send.iter().map(|m| count(&world(), m.len())).collect();
        let mut recv_counts = vec![0 as Count; send_counts.len()];
        world().all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        // one spare byte each: two empty buffers share the dangling address of an empty Vec,
        // and Open MPI refuses a send buffer equal to the receive buffer (MPI_ERR_ARG)
        let mut flat: Vec<u8> = send.concat();
        flat.push(0);
        let total = recv_counts.iter().map(|&c| c as usize).sum::<usize>();
        let mut buf = vec![0u8; total + 1];
        {
            let sd = displacements(&send_counts);
            let rd = displacements(&recv_counts);
            let sp = Partition::new(&flat[..], &send_counts[..], &sd[..]);
            let mut rp = PartitionMut::new(&mut buf[..], &recv_counts[..], &rd[..]);
            world().all_to_all_varcount_into(&sp, &mut rp);
        }
        split(buf, &recv_counts)
    }

    /// Point to point: a non-blocking send to each peer, then a blocking receive from each
    /// (its length from a probe), so a step's halo costs one message per neighbouring
    /// subdomain instead of one per rank. Messages between two ranks with the same tag arrive
    /// in the order sent, so successive exchanges never mix.
    fn exchange(&self, peers: &[usize], send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let w = world();
        for &p in peers {
            count(&w, send[p].len());
        }
        let mut recv = vec![Vec::new(); send.len()];
        mpi::request::scope(|scope| {
            let sends: Vec<_> = peers
                .iter()
                .map(|&p| {
                    w.process_at_rank(p as i32).immediate_send_with_tag(
                        scope,
                        &send[p][..],
                        HALO_TAG,
                    )
                })
                .collect();
            for &p in peers {
                let (m, _) = w
                    .process_at_rank(p as i32)
                    .receive_vec_with_tag::<u8>(HALO_TAG);
                recv[p] = m;
            }
            for s in sends {
                s.wait();
            }
        });
        recv
    }

    fn gather(&self, data: Vec<u8>) -> Vec<Vec<u8>> {
        let w = world();
        let root = w.process_at_rank(0);
        let n = count(&w, data.len());
        if w.rank() == 0 {
            let mut counts = vec![0 as Count; self.size()];
            root.gather_into_root(&n, &mut counts[..]);
            let total = counts.iter().map(|&c| c as usize).sum::<usize>();
            let mut buf = vec![0u8; total + 1];
            {
                let d = displacements(&counts);
                let mut part = PartitionMut::new(&mut buf[..], &counts[..], &d[..]);
                root.gather_varcount_into_root(&data[..], &mut part);
            }
            split(buf, &counts)
        } else {
            root.gather_into(&n);
            root.gather_varcount_into(&data[..]);
            Vec::new()
        }
    }

    fn broadcast(&self, root: usize, data: Vec<u8>) -> Vec<u8> {
        let w = world();
        let r = w.process_at_rank(root as i32);
        let mut len = data.len() as u64;
        r.broadcast_into(&mut len);
        let mut buf = if self.rank() == root {
            data
        } else {
            vec![0u8; len as usize]
        };
        r.broadcast_into(&mut buf[..]);
        buf
    }
}
