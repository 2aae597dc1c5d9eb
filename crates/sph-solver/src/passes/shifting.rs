//! Fickian particle shifting after a step ([`SolverParams::shifting`](crate::SolverParams)).

use super::support::support_sums;
use super::{each_particle, UPDATE_TASK};
use rayon::prelude::*;
use sph_core::{ParticleKind, Particles, Real, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::{NeighborVisitor, Periodicity};
use sph_operators::{RenormalizationConfig, SupportRequest};

/// A shift δx and the first-order corrections δv, δρ of one particle.
pub(crate) type Shift<T, const D: usize> = (Vector<T, D>, Vector<T, D>, T);

/// Move every fluid particle by δx_i = −`scale` ∇C_i (`scale` = A h U Δt; none at a truncated
/// support, [`SupportSums::fickian_shift`](sph_operators::SupportSums::fickian_shift)) and carry
/// its velocity and density to the new position by the Taylor expansion φ(x + δx) ≈ φ + δx·∇φ
/// with the renormalised gradients of the fluid around it (Xu et al. 2009; Lind et al. 2012),
/// so that shifting moves the particle without dragging its velocity and density along. The
/// neighbour structure must describe the current positions; `buf` is scratch.
pub(crate) fn shift_particles<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    nb: &N,
    k: &ScaledKernel<K, T, D>,
    p: &mut Particles<T, D>,
    scale: T,
    per: &Periodicity<T, D>,
    buf: &mut Vec<Shift<T, D>>,
) {
    let request = SupportRequest {
        shepard: true,
        moment: false,
        density_gradient: true,
        velocity_gradient: true,
    };
    let cfg = RenormalizationConfig::default();
    let zero = Vector::<T, D>::zeros();
    let q: &Particles<T, D> = p;
    buf.clear();
    buf.resize(q.len(), (zero, zero, T::zero()));
    each_particle(buf.par_iter_mut(), |i, out| {
        if q.kind[i] != ParticleKind::Fluid {
            return;
        }
        let sums = support_sums(nb, k, q, i, request);
        if let Some(dx) = sums.fickian_shift(scale) {
            let (grad_rho, grad_vel) = sums.renormalized_gradients(&cfg);
            *out = (dx, grad_vel * dx, grad_rho.dot(&dx));
        }
    });
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.rho.par_iter_mut())
        .zip(buf.par_iter())
        .with_min_len(4 * UPDATE_TASK)
        .for_each(|(((x, v), r), (dx, dv, drho))| {
            *x = per.wrap(&(*x + *dx));
            *v += *dv;
            *r += *drho;
        });
}
