//! The time integrators' updates of the state from the rates of a force evaluation (lecture,
//! "WCSPH scheme"). Fluid particles move; wall particles only update their density, clamped by
//! the boundary model; buffer particles are moved by their open boundary.

use super::UPDATE_TASK;
use crate::state::ParticleState;
use rayon::prelude::*;
use sph_boundary::{AnyBoundary, BoundaryModel};
use sph_core::{ParticleKind, Real, Vector};
use sph_neighbors::Periodicity;
use sph_schemes::Transport;

/// The velocity with which a fluid particle is drifted ([`Transport`]).
#[derive(Clone, Copy)]
pub(crate) struct Drift<'a, T: Real, const D: usize> {
    transport: Transport,
    shift_dv: &'a [Vector<T, D>],
    /// s of the shifted transport v0 = v + s `shift_dv`: 1 when `shift_dv` is the Fickian
    /// shifting velocity, ½Δt when it is the background-pressure acceleration of the
    /// transport-velocity formulation ([`SolverParams::background_pressure`](crate::SolverParams::background_pressure)).
    scale: T,
}

impl<'a, T: Real, const D: usize> Drift<'a, T, D> {
    pub fn new(transport: Transport, shift_dv: &'a [Vector<T, D>], scale: T) -> Self {
        Self {
            transport,
            shift_dv,
            scale,
        }
    }

    /// v0 of particle `i` with fluid velocity `v`; `None` when particles do not move.
    #[inline(always)]
    pub fn velocity(&self, i: usize, v: &Vector<T, D>) -> Option<Vector<T, D>> {
        match self.transport {
            Transport::Lagrangian => Some(*v),
            Transport::Eulerian => None,
            Transport::Shifted => Some(
                v + self
                    .shift_dv
                    .get(i)
                    .map_or_else(Vector::zeros, |dv| dv * self.scale),
            ),
        }
    }
}

/// What the updates need besides the state: the boundary model's wall-density correction, ρ0,
/// the transport (with the scale of its shifted velocity, see [`Drift`]) and whether masses
/// evolve (R-ALE-SPH).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Update<T> {
    pub boundary: AnyBoundary,
    pub rho0: T,
    pub transport: Transport,
    pub drift_scale: T,
    pub evolves_mass: bool,
}

/// Bring positions that left the periodic box back in through the opposite face.
pub(crate) fn wrap_positions<T: Real, const D: usize>(
    pos: &mut [Vector<T, D>],
    per: &Periodicity<T, D>,
) {
    if per.any() {
        pos.par_iter_mut()
            .with_min_len(4096)
            .for_each(|x| *x = per.wrap(x));
    }
}

/// Verlet (Verlet 1967, as in DualSPHysics): x^{n+1} = x^n + Δt v0 + ½Δt² a^n,
/// v^{n+1} = v^{n−1} + 2Δt a^n, ρ^{n+1} = ρ^{n−1} + 2Δt Dρ^n, or the Euler step from v^n, ρ^n
/// when `euler` (every `verlet_interval` steps, which couples the two leapfrog chains).
pub(crate) fn verlet<T: Real, const D: usize>(
    s: &mut ParticleState<T, D>,
    u: &Update<T>,
    dt: T,
    euler: bool,
) {
    let two_dt = dt + dt;
    let half_dt2 = T::lit(0.5) * dt * dt;
    let (b, rho0) = (u.boundary, u.rho0);
    let ParticleState {
        particles: p,
        acc,
        drho,
        dmass,
        vel_prev,
        rho_prev,
        mass_prev,
        shift_dv,
        ..
    } = s;
    if u.evolves_mass {
        p.mass
            .par_iter_mut()
            .zip(mass_prev.par_iter_mut())
            .enumerate()
            .with_min_len(UPDATE_TASK)
            .for_each(|(i, (m, mp))| {
                let m_old = *m;
                *m = if euler {
                    *m + dmass[i] * dt
                } else {
                    *mp + dmass[i] * two_dt
                };
                *mp = m_old;
            });
    }
    let drift = Drift::new(u.transport, shift_dv, u.drift_scale);
    let kind = &p.kind;
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.rho.par_iter_mut())
        .zip(vel_prev.par_iter_mut())
        .zip(rho_prev.par_iter_mut())
        .enumerate()
        .with_min_len(UPDATE_TASK)
        .for_each(|(i, ((((x, v), rho), vp), rp))| {
            let (a, d) = (acc[i], drho[i]);
            let (v_old, rho_old) = (*v, *rho);
            if kind[i] == ParticleKind::Fluid {
                if let Some(v0) = drift.velocity(i, v) {
                    *x += v0 * dt + a * half_dt2;
                }
                *v = if euler { *v + a * dt } else { *vp + a * two_dt };
                *rho = if euler {
                    *rho + d * dt
                } else {
                    *rp + d * two_dt
                };
            } else if kind[i] == ParticleKind::Boundary {
                let r = if euler {
                    *rho + d * dt
                } else {
                    *rp + d * two_dt
                };
                *rho = b.correct_wall_density(r, rho0);
            }
            *vp = v_old;
            *rp = rho_old;
        });
}

/// Kick–drift–kick, first half: v^{n+½} = v^n + ½Δt a^n, x^{n+1} = x^n + Δt v0^{n+½}.
pub(crate) fn kick_drift<T: Real, const D: usize>(
    s: &mut ParticleState<T, D>,
    u: &Update<T>,
    dt: T,
) {
    let half = T::lit(0.5) * dt;
    let ParticleState {
        particles: p,
        acc,
        shift_dv,
        ..
    } = s;
    let drift = Drift::new(u.transport, shift_dv, u.drift_scale);
    let kind = &p.kind;
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .enumerate()
        .with_min_len(UPDATE_TASK)
        .for_each(|(i, (x, v))| {
            if kind[i] == ParticleKind::Fluid {
                *v += acc[i] * half;
                if let Some(v0) = drift.velocity(i, v) {
                    *x += v0 * dt;
                }
            }
        });
}

/// Kick–drift–kick, density drift: ρ^{n+1} = ρ^n + Δt Dρ(x^{n+1}, v^{n+½}) (walls clamped by
/// the boundary model), and the masses likewise.
pub(crate) fn drift_density<T: Real, const D: usize>(
    s: &mut ParticleState<T, D>,
    u: &Update<T>,
    dt: T,
) {
    let (b, rho0) = (u.boundary, u.rho0);
    let ParticleState {
        particles: p,
        drho,
        dmass,
        ..
    } = s;
    let kind = &p.kind;
    p.rho
        .par_iter_mut()
        .enumerate()
        .with_min_len(UPDATE_TASK)
        .for_each(|(i, rho)| {
            let r = *rho + drho[i] * dt;
            *rho = if kind[i] == ParticleKind::Boundary {
                b.correct_wall_density(r, rho0)
            } else {
                r
            };
        });
    if u.evolves_mass {
        p.mass
            .par_iter_mut()
            .zip(dmass.par_iter())
            .with_min_len(UPDATE_TASK)
            .for_each(|(m, dm)| *m += *dm * dt);
    }
}

/// Kick–drift–kick, last half: v^{n+1} = v^{n+½} + ½Δt a^{n+1}.
pub(crate) fn kick<T: Real, const D: usize>(s: &mut ParticleState<T, D>, dt: T) {
    let half = T::lit(0.5) * dt;
    let ParticleState {
        particles: p, acc, ..
    } = s;
    let kind = &p.kind;
    p.vel
        .par_iter_mut()
        .enumerate()
        .with_min_len(UPDATE_TASK)
        .for_each(|(i, v)| {
            if kind[i] == ParticleKind::Fluid {
                *v += acc[i] * half;
            }
        });
}

/// The state at the start of a predictor–corrector step.
#[derive(Clone, Debug, Default)]
pub(crate) struct StepStart<T: Real, const D: usize> {
    pos: Vec<Vector<T, D>>,
    vel: Vec<Vector<T, D>>,
    rho: Vec<T>,
    mass: Vec<T>,
}

/// Midpoint predictor (Monaghan 1989): remember the state, then advance it by ½Δt with the
/// rates at t^n.
pub(crate) fn predict<T: Real, const D: usize>(
    s: &mut ParticleState<T, D>,
    u: &Update<T>,
    dt: T,
    start: &mut StepStart<T, D>,
) {
    let half = T::lit(0.5) * dt;
    let (b, rho0) = (u.boundary, u.rho0);
    start.pos.clone_from(&s.particles.pos);
    start.vel.clone_from(&s.particles.vel);
    start.rho.clone_from(&s.particles.rho);
    let ParticleState {
        particles: p,
        acc,
        drho,
        dmass,
        shift_dv,
        ..
    } = s;
    if u.evolves_mass {
        start.mass.clone_from(&p.mass);
        p.mass
            .par_iter_mut()
            .zip(dmass.par_iter())
            .with_min_len(UPDATE_TASK)
            .for_each(|(m, dm)| *m += *dm * half);
    }
    let drift = Drift::new(u.transport, shift_dv, u.drift_scale);
    let kind = &p.kind;
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.rho.par_iter_mut())
        .enumerate()
        .with_min_len(UPDATE_TASK)
        .for_each(|(i, ((x, v), rho))| {
            if kind[i] == ParticleKind::Fluid {
                if let Some(v0) = drift.velocity(i, v) {
                    *x += v0 * half;
                }
                *v += acc[i] * half;
                *rho += drho[i] * half;
            } else if kind[i] == ParticleKind::Boundary {
                *rho = b.correct_wall_density(*rho + drho[i] * half, rho0);
            }
        });
}

/// Midpoint corrector: the full step from the remembered state with the rates at t^{n+½};
/// positions advance with the mean of the old and new velocities.
pub(crate) fn correct<T: Real, const D: usize>(
    s: &mut ParticleState<T, D>,
    u: &Update<T>,
    dt: T,
    start: &StepStart<T, D>,
) {
    let (b, rho0) = (u.boundary, u.rho0);
    let ParticleState {
        particles: p,
        acc,
        drho,
        dmass,
        shift_dv,
        ..
    } = s;
    if u.evolves_mass {
        p.mass
            .par_iter_mut()
            .zip(dmass.par_iter())
            .zip(start.mass.par_iter())
            .with_min_len(UPDATE_TASK)
            .for_each(|((m, dm), m0)| *m = *m0 + *dm * dt);
    }
    let drift = Drift::new(u.transport, shift_dv, u.drift_scale);
    let kind = &p.kind;
    let (x0, v0, r0) = (&start.pos, &start.vel, &start.rho);
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.rho.par_iter_mut())
        .enumerate()
        .with_min_len(UPDATE_TASK)
        .for_each(|(i, ((x, v), rho))| {
            if kind[i] == ParticleKind::Fluid {
                *v = v0[i] + acc[i] * dt;
                let v_mid = (v0[i] + *v) * T::lit(0.5);
                if let Some(w) = drift.velocity(i, &v_mid) {
                    *x = x0[i] + w * dt;
                }
                *rho = r0[i] + drho[i] * dt;
            } else if kind[i] == ParticleKind::Boundary {
                *rho = b.correct_wall_density(r0[i] + drho[i] * dt, rho0);
            }
        });
}
