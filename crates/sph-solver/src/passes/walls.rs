//! Wall states: the velocity wall particles carry in the pair terms (no-slip, free-slip) and
//! the mDBC ghost-node density and velocity.

use super::each_particle;
use crate::WallVelocity;
use rayon::prelude::*;
use sph_boundary::{AnyBoundary, BoundaryModel, GhostMoments};
use sph_core::{ParticleKind, Particles, Real, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::NeighborVisitor;

/// The velocity a wall particle with own velocity `v_w` and geometric normal `normal` carries
/// in the pair terms, given the fluid velocity `v_f` seen at the wall ([`WallVelocity`]).
#[inline(always)]
pub(crate) fn seen_wall_velocity<T: Real, const D: usize>(
    mode: WallVelocity,
    v_w: &Vector<T, D>,
    v_f: &Vector<T, D>,
    normal: &Vector<T, D>,
) -> Vector<T, D> {
    match mode {
        WallVelocity::Prescribed => *v_w,
        WallVelocity::NoSlip => v_w * T::lit(2.0) - v_f,
        WallVelocity::FreeSlip => {
            let l2 = normal.norm_squared();
            if l2 > T::zero() {
                let n = normal * (T::one() / l2.sqrt());
                v_f - n * (T::lit(2.0) * (v_f - v_w).dot(&n))
            } else {
                *v_w
            }
        }
    }
}

/// No-slip or free-slip velocities of DBC walls ([`WallVelocity`]) from the Shepard average of
/// the fluid velocity over each wall particle's support, Σ_f v_f W_wf / Σ_f W_wf (Adami, Hu &
/// Adams 2012, eq. 22); a wall without fluid around keeps its own velocity. `out` has one entry
/// per particle; fluid entries are left as they are.
pub(crate) fn dbc_wall_velocities<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    nb: &N,
    k: &ScaledKernel<K, T, D>,
    p: &Particles<T, D>,
    mode: WallVelocity,
    out: &mut [Vector<T, D>],
) {
    let (pos, vel, kind, normal) = (&p.pos, &p.vel, &p.kind, &p.normal);
    each_particle(out.par_iter_mut(), |i, out| {
        if kind[i] != ParticleKind::Boundary {
            return;
        }
        let (mut sw, mut sv) = (T::zero(), Vector::<T, D>::zeros());
        nb.for_each_neighbor(&pos[i], i, |j, _, r2| {
            if kind[j] == ParticleKind::Fluid {
                let w = k.w(r2.sqrt());
                sw += w;
                sv += vel[j] * w;
            }
        });
        *out = if sw > T::zero() {
            seen_wall_velocity(mode, &vel[i], &(sv / sw), &normal[i])
        } else {
            vel[i]
        };
    });
}

/// The first-order moments ([`GhostMoments`]) of the fluid particles around a point x_g: an
/// mDBC ghost node or an open-boundary buffer particle's mirror node (English et al. 2021),
/// volumes m_j/ρ_j with the given densities.
pub(crate) fn fluid_moments_at<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    nb: &N,
    k: &ScaledKernel<K, T, D>,
    x_g: &Vector<T, D>,
    p: &Particles<T, D>,
) -> GhostMoments<T, D> {
    let (kind, mass, rho, vel) = (&p.kind, &p.mass, &p.rho, &p.vel);
    let mut g = GhostMoments::<T, D>::default();
    nb.for_each_near_point(x_g, |j, d, r2| {
        if kind[j] != ParticleKind::Fluid {
            return;
        }
        let r = r2.sqrt();
        // d = x_g − x_j, ∇_gW_gj = −d f(r) in the kernel's sign convention
        g.add(
            mass[j] / rho[j],
            mass[j],
            &vel[j],
            k.w(r),
            &(d * (-k.f(r))),
            &(-d),
        );
    });
    g
}

/// mDBC ([`BoundaryModel::ghost_nodes`]): each wall particle takes the density of the fluid at
/// its ghost node x_g = x_w + 2 n_w extrapolated to x_w by the first-order fit of
/// [`GhostMoments`] (English et al. 2021), clamped by the model, and for no- or free-slip the
/// ghost-node velocity mirrored about the wall ([`WallVelocity`]). A wall without a normal
/// (geometry unknown) or without fluid around its ghost rests at ρ0 with its own velocity. One
/// point query per wall particle. `rho_out` receives every particle's density (walls' new,
/// others' unchanged) and `vel_out` the velocity each carries in the pair terms.
#[allow(clippy::too_many_arguments)]
pub(crate) fn ghost_nodes<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    nb: &N,
    k: &ScaledKernel<K, T, D>,
    p: &Particles<T, D>,
    boundary: &AnyBoundary,
    threshold: T,
    rho0: T,
    mode: WallVelocity,
    rho_out: &mut Vec<T>,
    vel_out: &mut [Vector<T, D>],
) {
    let (pos, vel, kind, normal, rho) = (&p.pos, &p.vel, &p.kind, &p.normal, &p.rho);
    rho_out.clear();
    rho_out.resize(p.len(), T::zero());
    each_particle(
        rho_out.par_iter_mut().zip(vel_out.par_iter_mut()),
        |i, (rho_out, vel_out)| {
            *rho_out = rho[i];
            *vel_out = vel[i];
            if kind[i] != ParticleKind::Boundary {
                return;
            }
            *rho_out = rho0;
            if normal[i].norm_squared() == T::zero() {
                return;
            }
            let x_g = pos[i] + normal[i] * T::lit(2.0);
            let g = fluid_moments_at(nb, k, &x_g, p);
            if let Some((rho_w, v_g)) = g.extrapolate(&(pos[i] - x_g), threshold) {
                *rho_out = boundary.correct_wall_density(rho_w, rho0);
                *vel_out = seen_wall_velocity(mode, &vel[i], &v_g, &normal[i]);
            }
        },
    );
}
