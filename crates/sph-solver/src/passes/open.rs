//! Open boundaries ([`OpenBoundary`]): the state of the buffer particles before each force
//! evaluation, and the end-of-step events that turn buffer into fluid, fluid into buffer, and
//! create and remove particles.

use super::each_particle;
use super::walls::fluid_moments_at;
use crate::state::{NewParticle, ParticleState, NO_ZONE};
use rayon::prelude::*;
use sph_boundary::{GhostFit, OpenBoundary, OpenEvent, OpenKind, OpenPressure, OpenVelocity};
use sph_core::{ParticleKind, Particles, Real, SphResult, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::NeighborVisitor;
use sph_schemes::EquationOfState;

/// The fluid mass the open boundaries passed in one step, on one rank (inflow through inlets,
/// outflow through outlets, both net of back flow).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct StepFlux<T: Real> {
    pub inflow: T,
    pub outflow: T,
}

/// The open boundaries of a run and the mass they have passed.
#[derive(Clone, Debug, Default)]
pub(crate) struct OpenFlow<T: Real, const D: usize> {
    /// The zones; empty for closed domains.
    pub zones: Vec<OpenBoundary<T, D>>,
    /// Id of the next particle an inlet creates.
    pub next_id: u32,
    /// Fluid mass that entered through inlets so far (net of back flow).
    pub inflow_mass: T,
    /// Fluid mass that left through outlets so far (net of back flow).
    pub outflow_mass: T,
    /// Per-step scratch: which particles stay, which are created, the buffer values.
    keep: Vec<bool>,
    spawn: Vec<NewParticle<T, D>>,
    /// The ids of the particles whose replacements are created this step, ascending: this
    /// rank's after [`step_events`](Self::step_events), every rank's once the caller has
    /// gathered them.
    pub parents: Vec<u32>,
    values: Vec<(Vector<T, D>, T)>,
}

impl<T: Real, const D: usize> OpenFlow<T, D> {
    /// No open boundaries; new particles are numbered from `next_id`.
    pub fn closed(next_id: u32) -> Self {
        Self {
            zones: Vec::new(),
            next_id,
            inflow_mass: T::zero(),
            outflow_mass: T::zero(),
            keep: Vec::new(),
            spawn: Vec::new(),
            parents: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Whether the domain has open boundaries.
    pub fn is_open(&self) -> bool {
        !self.zones.is_empty()
    }

    /// The velocity and density of every buffer particle, fixed or from the first-order fit of
    /// the fluid at its ghost node x_g = x − 2 d n_b (the [`GhostMoments`](sph_boundary::GhostMoments)
    /// of mDBC; Tafuni et al. 2018), before the pressure is computed. A fixed gauge pressure p
    /// becomes ρ = ρ(p + p0) by the equation of state; the hydrostatic one p = ρ0 |g| (z_level −
    /// z). Where no fluid is near the ghost node the particle keeps its state. One point query
    /// per buffer particle that needs the fit.
    pub fn buffer_values<K: Kernel, N: NeighborVisitor<T, D>, E: EquationOfState<T>>(
        &mut self,
        nb: &N,
        k: &ScaledKernel<K, T, D>,
        p: &mut Particles<T, D>,
        zone: &[u8],
        eos: &E,
        gravity: T,
    ) {
        if !self.is_open() {
            return;
        }
        // the determinant threshold of mDBC's fit (English et al. 2021)
        let threshold = T::lit(1e-3);
        let rho0 = eos.rho0();
        let p0 = eos.pressure(rho0);
        let open = &self.zones;
        let q: &Particles<T, D> = p;
        let (pos, vel, rho, kind) = (&q.pos, &q.vel, &q.rho, &q.kind);
        self.values.clear();
        self.values.resize(q.len(), (Vector::zeros(), T::zero()));
        each_particle(self.values.par_iter_mut(), |i, out| {
            *out = (vel[i], rho[i]);
            if kind[i] != ParticleKind::Buffer {
                return;
            }
            let z = &open[zone[i] as usize];
            let x = pos[i];
            let fixed_v = matches!(z.velocity, OpenVelocity::Fixed(_));
            let fixed_p = matches!(
                z.pressure,
                OpenPressure::Fixed(_) | OpenPressure::Hydrostatic
            );
            let x_g = z.ghost(&x);
            let fit: Option<GhostFit<T, D>> = if fixed_v && fixed_p {
                None
            } else {
                fluid_moments_at(nb, k, &x_g, q).fit(threshold)
            };
            let v = z.velocity_at(&x, fit.as_ref(), &vel[i]);
            let r = match (z.pressure, fit) {
                (OpenPressure::Fixed(pg), _) => eos.density(pg + p0),
                (OpenPressure::Hydrostatic, _) => {
                    let depth = z.water_level.map_or(T::zero(), |l| l - x[z.level_axis]);
                    eos.density(rho0 * gravity * depth.max(T::zero()) + p0)
                }
                (OpenPressure::ZeroGradient, Some(f)) => f.rho,
                (OpenPressure::Extrapolated, Some(f)) => f.rho + f.grad_rho.dot(&(x - x_g)),
                (_, None) => rho[i],
            };
            *out = (v, r);
        });
        for (i, (v, r)) in self.values.iter().enumerate() {
            if p.kind[i] == ParticleKind::Buffer {
                p.vel[i] = *v;
                p.rho[i] = *r;
            }
        }
    }

    /// The end-of-step events ([`OpenBoundary::classify`]) of the particles in `s` (a rank's
    /// own particles: the caller drops its halo first): buffer particles advance with their
    /// velocity; inlet buffer particles that crossed the interface become fluid (their leapfrog
    /// history their own state) and are to be replaced at the back of the buffer; fluid
    /// entering an outlet becomes buffer; particles leaving a buffer's far side (or flowing back
    /// into an inlet) are removed. The state is compacted in place. Returns this step's flux;
    /// the replacements wait for [`create_particles`](Self::create_particles), their parents in
    /// [`parents`](Self::parents).
    pub fn step_events(
        &mut self,
        s: &mut ParticleState<T, D>,
        dt: T,
        c0: T,
    ) -> SphResult<StepFlux<T>> {
        let mut flux = StepFlux::default();
        self.spawn.clear();
        self.parents.clear();
        if !self.is_open() {
            return Ok(flux);
        }
        let n = s.len();
        {
            let p = &mut s.particles;
            for i in 0..n {
                if p.kind[i] == ParticleKind::Buffer {
                    let v = p.vel[i];
                    p.pos[i] += v * dt;
                }
            }
        }
        self.keep.clear();
        self.keep.resize(n, true);
        let mut removed = false;
        for i in 0..n {
            let p = &mut s.particles;
            match p.kind[i] {
                ParticleKind::Buffer => {
                    let z = &self.zones[s.zone[i] as usize];
                    match z.classify(&p.pos[i], true) {
                        OpenEvent::EnterFluid => {
                            p.kind[i] = ParticleKind::Fluid;
                            // the leapfrog history of the new fluid particle is its own state
                            s.vel_prev[i] = p.vel[i];
                            s.rho_prev[i] = p.rho[i];
                            if let Some(m) = s.mass_prev.get_mut(i) {
                                *m = p.mass[i];
                            }
                            match z.kind {
                                OpenKind::Inlet => {
                                    flux.inflow += p.mass[i];
                                    let x = z.spawn_position(&p.pos[i]);
                                    if z.below_level(&x) {
                                        // `id` holds the parent's id until the new particle
                                        // gets its own
                                        self.spawn.push(NewParticle {
                                            pos: x,
                                            vel: p.vel[i],
                                            rho: p.rho[i],
                                            mass: p.mass[i],
                                            kind: ParticleKind::Buffer,
                                            id: s.ids[i],
                                            sound: c0,
                                            zone: s.zone[i],
                                        });
                                    }
                                }
                                OpenKind::Outlet => flux.outflow -= p.mass[i],
                            }
                            s.zone[i] = NO_ZONE;
                        }
                        OpenEvent::Remove => {
                            self.keep[i] = false;
                            removed = true;
                        }
                        OpenEvent::Stay | OpenEvent::EnterBuffer => {}
                    }
                }
                ParticleKind::Fluid => {
                    for (zi, z) in self.zones.iter().enumerate() {
                        match z.classify(&p.pos[i], false) {
                            OpenEvent::EnterBuffer => {
                                p.kind[i] = ParticleKind::Buffer;
                                s.zone[i] = zi as u8;
                                flux.outflow += p.mass[i];
                                break;
                            }
                            OpenEvent::Remove => {
                                self.keep[i] = false;
                                removed = true;
                                flux.inflow -= p.mass[i];
                                break;
                            }
                            _ => {}
                        }
                    }
                }
                ParticleKind::Boundary => {}
            }
        }
        if removed {
            s.retain(&self.keep)?;
        }
        // in the order of the parents' ids, as `create_particles` numbers them
        self.spawn.sort_unstable_by_key(|q| q.id);
        self.parents.extend(self.spawn.iter().map(|q| q.id));
        Ok(flux)
    }

    /// Add this step's `flux` (of every rank) to the passed masses and append the replacements
    /// [`step_events`](Self::step_events) found. [`parents`](Self::parents) must hold the
    /// parents of every rank's replacements, ascending: each new particle is numbered
    /// `next_id` + the rank of its parent among them, so the ids do not depend on how the
    /// particles are split over ranks or ordered in memory. Returns whether particles were
    /// created here (their pressure is then due).
    pub fn create_particles(
        &mut self,
        s: &mut ParticleState<T, D>,
        flux: StepFlux<T>,
    ) -> SphResult<bool> {
        self.inflow_mass += flux.inflow;
        self.outflow_mass += flux.outflow;
        let parents = &self.parents;
        for q in &self.spawn {
            let rank = parents.binary_search(&q.id).map_err(|_| {
                sph_core::SphError::Other(format!(
                    "open boundary: particle {} spawned a replacement no rank announced",
                    q.id
                ))
            })?;
            s.push(NewParticle {
                id: self.next_id.wrapping_add(rank as u32),
                ..*q
            });
        }
        self.next_id = self.next_id.wrapping_add(parents.len() as u32);
        Ok(!self.spawn.is_empty())
    }
}
