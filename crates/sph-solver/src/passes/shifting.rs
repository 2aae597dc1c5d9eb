//! Fickian particle shifting after a step ([`SolverParams::shifting`](crate::SolverParams)),
//! through the operator crate's [`Operators::fickian_shift`] (one implementation of the
//! physics for the solver and for users of the operators).

use super::UPDATE_TASK;
use rayon::prelude::*;
use sph_core::{Particles, Real, SphResult};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::{NeighborVisitor, Periodicity};
use sph_operators::{FickianShift, MassDensity, Operators, Shift};

/// Move every fluid particle by δx_i = −A h U Δt ∇C_i (at a truncated support what
/// `shifting.surface` says: none, or along the surface) and carry
/// its velocity and density to the new position by the first-order Taylor expansion with
/// renormalised gradients ([`Operators::fickian_shift`]; Xu et al. 2009; Lind et al. 2012).
/// Positions that leave a periodic box re-enter through the opposite face. The neighbour
/// structure must describe the current positions; `buf` is scratch.
#[allow(clippy::too_many_arguments)]
pub(crate) fn shift_particles<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    nb: &N,
    k: &ScaledKernel<K, T, D>,
    p: &mut Particles<T, D>,
    shifting: &FickianShift<T>,
    per: &Periodicity<T, D>,
    buf: &mut Vec<Shift<T, D>>,
) -> SphResult<()> {
    let q: &Particles<T, D> = p;
    buf.clear();
    buf.resize(q.len(), Shift::default());
    let vol = MassDensity {
        mass: &q.mass,
        rho: &q.rho,
    };
    Operators::new(*k, nb, &q.pos).fickian_shift(shifting, vol, &q.kind, &q.rho, &q.vel, buf)?;
    apply_shifts(p, per, buf);
    Ok(())
}

/// x += δx (wrapped into the periodic box), v += δv, ρ += δρ: the kernel plays no part, so
/// this is compiled once per dimension.
fn apply_shifts<T: Real, const D: usize>(
    p: &mut Particles<T, D>,
    per: &Periodicity<T, D>,
    buf: &[Shift<T, D>],
) {
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.rho.par_iter_mut())
        .zip(buf.par_iter())
        .with_min_len(4 * UPDATE_TASK)
        .for_each(|(((x, v), r), s)| {
            *x = per.wrap(&(*x + s.dx));
            *v += s.dv;
            *r += s.drho;
        });
}
