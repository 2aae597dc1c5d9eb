//! The symmetric pair loop: every pair (i, j) of neighbours once, from its lower index, with
//! both particles receiving their share. The force evaluation ([`pair_rates`](super::pairs::pair_rates)),
//! the support sums ([`support_pass`](super::support::support_pass)) and summation density
//! ([`summation_density`](super::density::summation_density)) all run through it: each pair's
//! kernel is evaluated once, and the neighbour search visits half the pairs of a per-particle
//! loop.
//!
//! Particles are split into contiguous blocks, one rayon task each. A block accumulates into
//! its own slice of the per-particle sums and spills what it owes to particles after its end
//! into chunk buffers of its own ([`Spill`]); a second parallel pass adds every block's spills
//! to the later blocks' slices in block order, so threads never write to the same memory. The
//! partition depends on the particle count alone ([`pair_block_len`]): each particle's sum is
//! then taken in a fixed order (the pairs of its own block in particle order, then the spills
//! of the blocks before it, in block order), and the result is bit-identical for any number of
//! threads.

use super::each_block;
use rayon::prelude::*;
use sph_core::{Real, Vector};
use sph_neighbors::NeighborVisitor;

/// A per-particle sum of the symmetric pair loop: what one particle receives from its pairs.
pub(crate) trait PairSum: Copy + Send + Sync {
    /// `self += other`: a spilled share, or a particle's own pairs, into its sum.
    fn merge(&mut self, other: &Self);
}

impl PairSum for f64 {
    #[inline(always)]
    fn merge(&mut self, other: &Self) {
        *self += *other;
    }
}

impl PairSum for f32 {
    #[inline(always)]
    fn merge(&mut self, other: &Self) {
        *self += *other;
    }
}

/// Particles per spill chunk ([`Spill`]): the granularity at which a block keeps the shares it
/// owes to later particles. Small enough that a block's chunks hold few particles it never
/// touches, large enough that the chunk table stays small (one `u32` per chunk per block:
/// 4 bytes per particle over 64 blocks).
const SPILL_CHUNK: usize = 64;

/// No spill chunk ([`Spill::chunk_of`]).
const NO_CHUNK: u32 = u32::MAX;

/// Particles per block for small runs ([`pair_block_len`]): small enough that a run of a
/// thousand particles still has a block per thread and some to balance (at 1024 such runs had
/// one block, a serial pair loop, and took 1.6× the wall time on 2 threads); a block of 128
/// particles is still some 4,000 pair evaluations per task.
const PAIR_BLOCK: usize = 128;

/// Most blocks ([`pair_block_len`]).
const MAX_PAIR_BLOCKS: usize = 64;

/// The length of the blocks the symmetric loop splits `n` particles into: a function of the
/// particle count alone, never of the thread count (so the sums are thread-count independent).
/// About one block per [`PAIR_BLOCK`] particles, at most [`MAX_PAIR_BLOCKS`] (enough tasks for
/// rayon to balance 16 threads), and a whole number of [`SPILL_CHUNK`]s, so that no chunk
/// straddles two blocks.
pub(crate) fn pair_block_len(n: usize) -> usize {
    let nblocks = (n / PAIR_BLOCK).clamp(1, MAX_PAIR_BLOCKS);
    n.div_ceil(nblocks).max(1).next_multiple_of(SPILL_CHUNK)
}

/// One block's spill buffers: the shares it owes to particles after its end, in dense chunks
/// of [`SPILL_CHUNK`] particles allocated on first touch.
///
/// A block's later neighbours lie in the cells after its own: in 2D the next rows of cells, in
/// 3D also the next plane of cells, a plane's worth of particles away in index. Chunks follow
/// the particles a block touches wherever they are, so the buffers hold about what the block
/// owes (a fixed window behind the block misses most of them in 3D).
#[derive(Clone, Debug)]
pub(crate) struct Spill<A> {
    /// The slot in `sums` of each chunk of the owned particles, or [`NO_CHUNK`].
    chunk_of: Vec<u32>,
    /// The chunks this block touched, in order of first touch (slot k is `touched[k]`).
    touched: Vec<u32>,
    sums: Vec<A>,
    /// The largest value `visit` returned in this block (and 0).
    largest: f64,
}

impl<A> Default for Spill<A> {
    fn default() -> Self {
        Self {
            chunk_of: Vec::new(),
            touched: Vec::new(),
            sums: Vec::new(),
            largest: 0.0,
        }
    }
}

impl<A: PairSum> Spill<A> {
    /// Forget the last loop's chunks, for `nchunks` chunks of owned particles.
    fn reset(&mut self, nchunks: usize) {
        if self.chunk_of.len() == nchunks {
            for &c in &self.touched {
                self.chunk_of[c as usize] = NO_CHUNK;
            }
        } else {
            self.chunk_of.clear();
            self.chunk_of.resize(nchunks, NO_CHUNK);
        }
        self.touched.clear();
        self.sums.clear();
    }

    /// The sum this block keeps for particle `j`, its chunk allocated (`zero`) on first touch.
    #[inline(always)]
    fn slot(&mut self, j: usize, zero: A) -> &mut A {
        let c = j / SPILL_CHUNK;
        let mut k = self.chunk_of[c];
        if k == NO_CHUNK {
            k = self.new_chunk(c, zero);
        }
        &mut self.sums[k as usize * SPILL_CHUNK + j % SPILL_CHUNK]
    }

    /// Allocate (`zero`) the buffer of chunk `c`; returns its slot.
    #[cold]
    #[inline(never)]
    fn new_chunk(&mut self, c: usize, zero: A) -> u32 {
        let k = self.touched.len() as u32;
        self.touched.push(c as u32);
        self.chunk_of[c] = k;
        self.sums.resize((k as usize + 1) * SPILL_CHUNK, zero);
        k
    }

    /// The sums this block keeps for chunk `c` ([`SPILL_CHUNK`] entries), if it touched it.
    #[inline]
    fn chunk(&self, c: usize) -> Option<&[A]> {
        match self.chunk_of.get(c) {
            Some(&k) if k != NO_CHUNK => {
                let k = k as usize * SPILL_CHUNK;
                Some(&self.sums[k..k + SPILL_CHUNK])
            }
            _ => None,
        }
    }
}

/// What the symmetric loop keeps between calls: every block's [`Spill`] (allocated once,
/// reused by every evaluation).
#[derive(Clone, Debug)]
pub(crate) struct SymmetricScratch<A> {
    blocks: Vec<Spill<A>>,
}

impl<A> Default for SymmetricScratch<A> {
    fn default() -> Self {
        Self { blocks: Vec::new() }
    }
}

/// The symmetric pair loop over the `owned` first particles of `pos` (a domain-decomposed run's
/// halo follows them): for every pair (i, j) of neighbours with i < j and i < `owned`, once,
/// `visit(&p_i, j, x_ij, r², sum_i, sum_j)` adds the pair's shares to particle i's and j's
/// sums, where `p_i = particle(i)` is what the pairs of i read of it (gathered once per i),
/// and returns a value of the pair whose largest over all pairs (and 0) the loop returns (the
/// force evaluation's |μ_ij|; a pass without one returns 0). Kept per block, it takes no
/// per-particle storage.
/// Each particle's sum starts at `init(i)` (its self term, or `zero`, which adds nothing:
/// [`PairSum::merge`]); a halo particle's share goes nowhere (its owner computes it), so its
/// entry stays `init(i)`. Then `finish(first, sums, out)` runs once per block, in parallel,
/// with the block's first particle, its finished sums and its item of `outs` (one item per
/// block of [`pair_block_len`] particles, such as `par_chunks_mut` of an output array), while
/// they are in cache. `sums` (resized to `pos.len()`) keeps the totals.
///
/// `sum_i` starts at `zero` for each i and is merged into i's entry after i's pairs, so that
/// i's total is (the shares of the particles before it in its block) + (its own pairs) + (the
/// spills of earlier blocks, in block order): an order fixed by the particle count.
#[allow(clippy::too_many_arguments)]
pub(crate) fn symmetric_pairs<T, const D: usize, N, A, P, O>(
    nb: &N,
    pos: &[Vector<T, D>],
    owned: usize,
    sums: &mut Vec<A>,
    scratch: &mut SymmetricScratch<A>,
    zero: A,
    init: impl Fn(usize) -> A + Sync,
    particle: impl Fn(usize) -> P + Sync,
    visit: impl Fn(&P, usize, Vector<T, D>, T, &mut A, &mut A) -> T + Sync,
    outs: O,
    finish: impl Fn(usize, &[A], O::Item) + Sync,
) -> T
where
    T: Real,
    N: NeighborVisitor<T, D>,
    A: PairSum,
    O: IndexedParallelIterator,
{
    let n = pos.len();
    if sums.len() != n {
        sums.clear();
        sums.resize(n, zero);
    }
    let block_len = pair_block_len(n);
    let nblocks = n.div_ceil(block_len);
    // a shorter `outs` would end the merge pass early (zip), leaving later blocks unmerged
    assert_eq!(outs.len(), nblocks, "one output item per block");
    let nchunks = owned.div_ceil(SPILL_CHUNK);
    let blocks = &mut scratch.blocks;
    if blocks.len() < nblocks {
        blocks.resize_with(nblocks, Spill::default);
    }
    let items = sums.par_chunks_mut(block_len).zip(blocks.par_iter_mut());
    each_block(items, |b, (own, spill)| {
        let start = b * block_len;
        let end = start + own.len();
        for (k, s) in own.iter_mut().enumerate() {
            *s = init(start + k);
        }
        spill.reset(nchunks);
        let mut largest = T::zero();
        // a pair of two halo particles is its owners' (j > i, and the halo comes last)
        for i in start..end.min(owned) {
            let p_i = particle(i);
            let mut sum_i = zero;
            // where a halo particle's share goes (nobody reads it)
            let mut halo = zero;
            nb.for_each_neighbor_after(&pos[i], i, |j, x_ij, r2| {
                // one call of `visit`, so that it is inlined into the neighbour loop once
                let sum_j = if j >= owned {
                    &mut halo
                } else if j < end {
                    &mut own[j - start]
                } else {
                    spill.slot(j, zero)
                };
                largest = largest.max(visit(&p_i, j, x_ij, r2, &mut sum_i, sum_j));
            });
            own[i - start].merge(&sum_i);
        }
        spill.largest = largest.to_f64();
    });
    // Each block adds what the blocks before it owe its particles, chunk by chunk, in block
    // order (the fixed summation order that makes the sums thread-count independent).
    let sources = &blocks[..nblocks];
    each_block(sums.par_chunks_mut(block_len).zip(outs), |t, (own, out)| {
        let start = t * block_len;
        let len = own.len().min(owned.saturating_sub(start));
        for source in &sources[..t] {
            for (c, first) in (start..start + len).step_by(SPILL_CHUNK).enumerate() {
                let Some(chunk) = source.chunk(first / SPILL_CHUNK) else {
                    continue;
                };
                let local = c * SPILL_CHUNK;
                let m = SPILL_CHUNK.min(len - local);
                for (a, s) in own[local..local + m].iter_mut().zip(chunk) {
                    a.merge(s);
                }
            }
        }
        finish(start, own, out);
    });
    // f32 → f64 → f32 is exact, and max is exact in any order
    T::lit(sources.iter().fold(0.0, |m, s| m.max(s.largest)))
}

/// One item per block of [`symmetric_pairs`] for a pass without block outputs.
pub(crate) fn no_outputs(n: usize) -> impl IndexedParallelIterator<Item = ()> {
    rayon::iter::repeat_n((), n.div_ceil(pair_block_len(n)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_neighbors::{CellLinkedList, Periodicity};

    type V2 = Vector<f64, 2>;

    /// Particles on a jittered lattice, many enough for several blocks and spill chunks.
    fn cloud(n_side: usize) -> Vec<V2> {
        let mut x = Vec::new();
        for a in 0..n_side {
            for b in 0..n_side {
                let jitter = ((a * 31 + b * 17) % 7) as f64 * 0.03;
                x.push(V2::new(a as f64 + jitter, b as f64 - jitter));
            }
        }
        x
    }

    /// The symmetric loop gives every particle the sums of a per-particle loop over all its
    /// neighbours: the neighbour count (exact integers) and Σ_j f(r_ij) x_ij for an f that
    /// makes shares unequal (round-off: ~20 terms of size 1, 1e-12 relative); a halo particle's
    /// entry is left as it was, and the owned ones still see their halo neighbours; the value
    /// the loop returns is the largest of the pairs' values.
    #[test]
    fn every_pair_reaches_both_particles_once() {
        let pos = cloud(40);
        let n = pos.len();
        let radius = 2.5;
        let mut nb = CellLinkedList::<f64, 2>::new(radius, Periodicity::none());
        nb.build(&pos).unwrap();
        for owned in [n, n - 97] {
            let mut sums = Vec::new();
            let mut scratch = SymmetricScratch::default();
            let mut counts = vec![0.0; n];
            let mut largest = 0.0;
            for _ in 0..2 {
                // twice: the buffers of the first call are reused
                largest = symmetric_pairs(
                    &nb,
                    &pos,
                    owned,
                    &mut sums,
                    &mut scratch,
                    (0.0, V2::zeros()),
                    |i| (if i >= owned { -7.0 } else { 0.0 }, V2::zeros()),
                    |_| (),
                    |_, _, x_ij, r2, si, sj| {
                        si.0 += 1.0;
                        sj.0 += 1.0;
                        si.1 += x_ij * r2;
                        sj.1 -= x_ij * r2;
                        r2
                    },
                    counts.par_chunks_mut(pair_block_len(n)),
                    |first, sums, out| {
                        for (o, s) in out.iter_mut().zip(sums) {
                            *o = s.0;
                        }
                        assert_eq!(out.len(), sums.len(), "block at {first}");
                    },
                );
            }
            // the largest r² of the pairs an owned particle owns (j > i), exactly
            let mut r2_max = 0.0f64;
            for i in 0..owned {
                nb.for_each_neighbor_after(&pos[i], i, |_, _, r2| r2_max = r2_max.max(r2));
            }
            assert_eq!(largest, r2_max, "{owned} owned");
            for i in 0..owned {
                let (mut count, mut f) = (0.0, V2::zeros());
                nb.for_each_neighbor(&pos[i], i, |_, x_ij, r2| {
                    count += 1.0;
                    f += x_ij * r2;
                });
                assert_eq!(sums[i].0, count, "particle {i} of {owned} owned");
                assert_eq!(counts[i], count, "the block outputs");
                assert!(
                    (sums[i].1 - f).norm() <= 1e-12 * (1.0 + f.norm()),
                    "particle {i}"
                );
            }
            if owned < n {
                assert_eq!(sums[n - 1].0, -7.0, "a halo entry stays its starting value");
            }
        }
    }

    impl PairSum for (f64, V2) {
        fn merge(&mut self, o: &Self) {
            self.0 += o.0;
            self.1 += o.1;
        }
    }

    /// The sums do not depend on the thread count: the same bits on 1 and 2 threads.
    #[test]
    fn the_sums_are_the_same_bits_on_any_thread_count() {
        let pos = cloud(50);
        let mut nb = CellLinkedList::<f64, 2>::new(2.5, Periodicity::none());
        nb.build(&pos).unwrap();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut sums = Vec::new();
                symmetric_pairs(
                    &nb,
                    &pos,
                    pos.len(),
                    &mut sums,
                    &mut SymmetricScratch::default(),
                    0.0f64,
                    |i| i as f64,
                    |_| (),
                    |_, _, x_ij, r2, si, sj| {
                        *si += x_ij[0].sin() / (1.0 + r2);
                        *sj += x_ij[1].cos() / (3.0 + r2);
                        0.0
                    },
                    no_outputs(pos.len()),
                    |_, _, ()| {},
                );
                sums
            })
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(3));
    }
}
