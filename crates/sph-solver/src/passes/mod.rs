//! The passes of a time step, one module per kind of pass. Each is a function of the particle
//! state and the models it needs; the [`Solver`](crate::Solver) calls them in the order of the
//! algorithm (see its `step`).
//!
//! Generic parameters follow what a pass evaluates: the neighbour passes and pair loops take
//! the kernel `K`, the neighbour visitor `N` and, for the pair physics, the scheme `S`; the rest
//! (integrators, open-boundary events, checks) take only the float type and the dimension, so
//! they are compiled once per dimension however many kernels and schemes a build holds.

pub(crate) mod checks;
pub(crate) mod density;
pub(crate) mod integrate;
pub(crate) mod open;
pub(crate) mod pairs;
pub(crate) mod shifting;
pub(crate) mod support;
pub(crate) mod symmetric;
pub(crate) mod timestep;
pub(crate) mod walls;

use density::DensitySums;
use pairs::RateSums;
use rayon::prelude::*;
use sph_core::Real;
use sph_operators::SupportSums;
use symmetric::SymmetricScratch;

/// The buffers of the symmetric loops ([`symmetric::symmetric_pairs`]), kept between
/// evaluations: each loop's per-particle sums and its blocks' spills.
#[derive(Clone, Debug)]
pub(crate) struct PairBuffers<T: Real, const D: usize> {
    pub(crate) rates: Vec<RateSums<T, D>>,
    pub(crate) rate_spill: SymmetricScratch<RateSums<T, D>>,
    pub(crate) support: Vec<SupportSums<T, D>>,
    pub(crate) support_spill: SymmetricScratch<SupportSums<T, D>>,
    pub(crate) density: Vec<DensitySums<T>>,
    pub(crate) density_spill: SymmetricScratch<DensitySums<T>>,
}

impl<T: Real, const D: usize> Default for PairBuffers<T, D> {
    fn default() -> Self {
        Self {
            rates: Vec::new(),
            rate_spill: SymmetricScratch::default(),
            support: Vec::new(),
            support_spill: SymmetricScratch::default(),
            density: Vec::new(),
            density_spill: SymmetricScratch::default(),
        }
    }
}

/// Particles per rayon task of the neighbour passes (a neighbour visit costs a few hundred
/// flops, so smaller tasks only add scheduling).
const NEIGHBOUR_TASK: usize = 256;

/// Particles per rayon task of the per-particle updates without neighbours.
pub(crate) const UPDATE_TASK: usize = 1024;

/// The per-particle loop of every neighbour pass: `f(i, out_i)` for each particle i in
/// parallel, where `outs` yields particle i's outputs (one array's entry, a zip of several, or
/// optional ones); `f` visits the neighbours of i itself through the visitor, so a pass reads
/// like its formula.
///
/// `f` is called through `&dyn Fn`, once per particle (a particle's neighbour loop inside `f`
/// stays static and inlined): rayon's scheduling code is then compiled once per kind of output
/// rather than once per pass, kernel and scheme, which was a third of the solver's code.
#[inline]
pub(crate) fn each_particle<I, F>(outs: I, f: F)
where
    I: IndexedParallelIterator,
    F: Fn(usize, I::Item) + Sync + Send,
{
    each_particle_dyn(outs, &f);
}

fn each_particle_dyn<I: IndexedParallelIterator>(outs: I, f: &(dyn Fn(usize, I::Item) + Sync)) {
    outs.enumerate()
        .with_min_len(NEIGHBOUR_TASK)
        .for_each(|(i, o)| f(i, o));
}

/// `f(b, item_b)` for each item of `items` in parallel, `f` called through `&dyn Fn` (as in
/// [`each_particle`]): for loops over a few large blocks, such as the pair loop's.
pub(crate) fn each_block<I, F>(items: I, f: F)
where
    I: IndexedParallelIterator,
    F: Fn(usize, I::Item) + Sync + Send,
{
    each_block_dyn(items, &f);
}

fn each_block_dyn<I: IndexedParallelIterator>(items: I, f: &(dyn Fn(usize, I::Item) + Sync)) {
    items.enumerate().for_each(|(b, o)| f(b, o));
}
