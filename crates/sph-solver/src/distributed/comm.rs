//! The collective operations a distributed run needs, as an object-safe trait: MPI implements
//! it in the `sph-mpi` crate, [`ThreadComm`] runs several ranks as threads of one process (the
//! tests, and a check of the decomposition on a machine without MPI).

use std::sync::{Arc, Barrier, Mutex};

/// How [`Communicator::all_reduce`] combines the ranks' values, element by element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reduce {
    /// Sum (of counts, exact in f64 in any order, and of the measurements' shares, whose
    /// order is the ranks').
    Sum,
    /// Minimum.
    Min,
    /// Maximum.
    Max,
}

impl Reduce {
    /// `a` combined with `b`.
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Reduce::Sum => a + b,
            Reduce::Min => a.min(b),
            Reduce::Max => a.max(b),
        }
    }
}

/// The ranks of a distributed run and the collectives between them. Every method is
/// collective: all ranks call it, in the same order. `Send + Sync` so that a solver holding one
/// stays `Send`; an implementation may still require its calls from one thread (MPI's does).
pub trait Communicator: Send + Sync {
    /// This rank, 0..size.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Combine `values` over the ranks in place; every rank gets the result.
    fn all_reduce(&self, values: &mut [f64], op: Reduce);
    /// Send `send[r]` to rank r (one message per rank, this one included); returns the message
    /// from each rank, by rank.
    fn all_to_all(&self, send: Vec<Vec<u8>>) -> Vec<Vec<u8>>;
    /// Send `send[r]` to each rank r of `peers` and receive one message from each of them: the
    /// halo's exchange between neighbouring subdomains, a message per neighbour rather than
    /// per rank. `peers` is symmetric (rank r lists this rank exactly when this rank lists r)
    /// and ascending, without this rank; `send` holds one entry per rank, empty for every rank
    /// outside `peers`. Returns the message from each rank, by rank (empty from the others).
    /// By default an [`all_to_all`](Self::all_to_all), which gives the same result.
    fn exchange(&self, peers: &[usize], send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let _ = peers;
        self.all_to_all(send)
    }
    /// Rank 0 gets every rank's `data`, by rank; the others get an empty list.
    fn gather(&self, data: Vec<u8>) -> Vec<Vec<u8>>;
    /// Every rank gets rank `root`'s `data`.
    fn broadcast(&self, root: usize, data: Vec<u8>) -> Vec<u8>;
}

/// One rank of a run: the whole program as the only rank.
#[derive(Clone, Copy, Debug, Default)]
pub struct SingleRank;

impl Communicator for SingleRank {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn all_reduce(&self, _values: &mut [f64], _op: Reduce) {}
    fn all_to_all(&self, send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        send
    }
    fn gather(&self, data: Vec<u8>) -> Vec<Vec<u8>> {
        vec![data]
    }
    fn broadcast(&self, _root: usize, data: Vec<u8>) -> Vec<u8> {
        data
    }
}

/// The mailboxes the threads of a [`ThreadComm`] share.
struct Hub {
    size: usize,
    barrier: Barrier,
    /// `slots[from][to]`
    slots: Mutex<Vec<Vec<Vec<u8>>>>,
    values: Mutex<Vec<Vec<f64>>>,
}

/// Ranks as threads of one process, through shared mailboxes and a barrier: the same
/// collectives as MPI, for tests and machines without it. [`ThreadComm::world`] makes one
/// communicator per rank; move each into its thread.
pub struct ThreadComm {
    rank: usize,
    hub: Arc<Hub>,
}

impl ThreadComm {
    /// Communicators for `size` ranks (rank k at index k).
    pub fn world(size: usize) -> Vec<ThreadComm> {
        let size = size.max(1);
        let hub = Arc::new(Hub {
            size,
            barrier: Barrier::new(size),
            slots: Mutex::new(vec![vec![Vec::new(); size]; size]),
            values: Mutex::new(vec![Vec::new(); size]),
        });
        (0..size)
            .map(|rank| ThreadComm {
                rank,
                hub: hub.clone(),
            })
            .collect()
    }

    fn slots(&self) -> std::sync::MutexGuard<'_, Vec<Vec<Vec<u8>>>> {
        // a rank that panicked poisons the lock; the data is still whole
        self.hub.slots.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Communicator for ThreadComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.hub.size
    }
    fn all_reduce(&self, values: &mut [f64], op: Reduce) {
        self.hub.values.lock().unwrap_or_else(|e| e.into_inner())[self.rank] = values.to_vec();
        self.hub.barrier.wait();
        {
            let all = self.hub.values.lock().unwrap_or_else(|e| e.into_inner());
            for (k, v) in values.iter_mut().enumerate() {
                *v = all[0][k];
                for r in all.iter().skip(1) {
                    *v = op.apply(*v, r[k]);
                }
            }
        }
        self.hub.barrier.wait();
    }
    fn all_to_all(&self, send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        assert_eq!(
            send.len(),
            self.hub.size,
            "all_to_all: one message per rank"
        );
        self.slots()[self.rank] = send;
        self.hub.barrier.wait();
        let recv = {
            let mut s = self.slots();
            (0..self.hub.size)
                .map(|from| std::mem::take(&mut s[from][self.rank]))
                .collect()
        };
        self.hub.barrier.wait();
        recv
    }
    /// An [`all_to_all`](Communicator::all_to_all) that checks, in builds with debug
    /// assertions (the tests), that no message goes to or comes from a rank outside `peers`:
    /// what a point-to-point exchange would lose.
    fn exchange(&self, peers: &[usize], send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let outside = |r: usize| r != self.rank && peers.binary_search(&r).is_err();
        debug_assert!(
            (0..send.len()).all(|r| !outside(r) || send[r].is_empty()),
            "rank {}: a message to a rank outside its peers {peers:?}",
            self.rank
        );
        let recv = self.all_to_all(send);
        debug_assert!(
            (0..recv.len()).all(|r| !outside(r) || recv[r].is_empty()),
            "rank {}: a message from a rank outside its peers {peers:?}",
            self.rank
        );
        recv
    }
    fn gather(&self, data: Vec<u8>) -> Vec<Vec<u8>> {
        let mut send = vec![Vec::new(); self.hub.size];
        send[0] = data;
        let recv = self.all_to_all(send);
        if self.rank == 0 {
            recv
        } else {
            Vec::new()
        }
    }
    fn broadcast(&self, root: usize, data: Vec<u8>) -> Vec<u8> {
        let send = if self.rank == root {
            vec![data; self.hub.size]
        } else {
            vec![Vec::new(); self.hub.size]
        };
        let mut recv = self.all_to_all(send);
        std::mem::take(&mut recv[root])
    }
}
