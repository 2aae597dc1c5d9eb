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
pub(crate) mod timestep;
pub(crate) mod walls;

use rayon::prelude::*;

/// Particles per rayon task of the neighbour passes (a neighbour visit costs a few hundred
/// flops, so smaller tasks only add scheduling).
const NEIGHBOUR_TASK: usize = 256;

/// Particles per rayon task of the per-particle updates without neighbours.
pub(crate) const UPDATE_TASK: usize = 1024;

/// The per-particle neighbour loop of every pre-pass: `f(i, &mut out[i])` for each particle
/// in parallel; `f` visits the neighbours of i itself (through the visitor), so a pass reads
/// like its formula.
#[inline]
pub(crate) fn each_particle<X, F>(out: &mut [X], f: F)
where
    X: Send,
    F: Fn(usize, &mut X) + Sync + Send,
{
    out.par_iter_mut()
        .enumerate()
        .with_min_len(NEIGHBOUR_TASK)
        .for_each(|(i, o)| f(i, o));
}

/// [`each_particle`] over two output arrays at once.
#[inline]
pub(crate) fn each_particle_zip<A, B, F>(a: &mut [A], b: &mut [B], f: F)
where
    A: Send,
    B: Send,
    F: Fn(usize, &mut A, &mut B) + Sync + Send,
{
    a.par_iter_mut()
        .zip(b.par_iter_mut())
        .enumerate()
        .with_min_len(NEIGHBOUR_TASK)
        .for_each(|(i, (a, b))| f(i, a, b));
}
