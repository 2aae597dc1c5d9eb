//! A solver as one rank of a split run: built from its share of the scene, attached to the
//! exchange that moves particles between the ranks and keeps the halo current, and what the
//! step asks of that exchange.

use super::discretisation::Discretisation;
use super::{Solver, SolverCore};
use crate::distributed::{Decomposition, DomainExchange, Holding};
use crate::state::{ParticleState, StateFields};
use sph_core::{Real, SphError, SphResult};
use sph_kernels::Kernel;
use sph_neighbors::NeighborVisitor;
use sph_schemes::FluidScheme;

impl<T, const D: usize, K, S, N> Solver<T, D, K, S, N>
where
    T: Real,
    K: Kernel,
    S: FluidScheme<T, D>,
    N: NeighborVisitor<T, D>,
{
    /// Built from one rank's share of a split run's scene
    /// ([`build_particle_share`](crate::build_particle_share)) rather than the whole scene:
    /// `ids` are the particles' places in the whole scene, which holds `total` particles and
    /// whose first fluid particle has the mass `first_fluid_mass`. The particles a run creates
    /// are numbered after the whole scene's, and summation density's lattice normalisation κ is
    /// the whole scene's, so the run is the one every rank building the whole scene would
    /// make; [`with_exchange`](Self::with_exchange) then moves the shares to their subdomains.
    pub fn with_share(
        mut self,
        ids: Vec<u32>,
        total: usize,
        first_fluid_mass: T,
    ) -> SphResult<Self> {
        let core = &mut self.core;
        let n = core.state.len();
        let ascending = ids.windows(2).all(|w| w[0] < w[1]);
        let within = ids.last().is_none_or(|&last| (last as usize) < total);
        if core.exchange.is_some() {
            return Err(SphError::invalid(
                "share",
                "a solver already split between ranks (with_exchange) holds no share of the scene",
            ));
        }
        if ids.len() != n || !ascending || !within || total >= u32::MAX as usize {
            return Err(SphError::invalid(
                "share",
                format!(
                    "{} ids for {n} particles must ascend below the scene's {total} particles",
                    ids.len()
                ),
            ));
        }
        core.state.ids = ids;
        core.open.next_id = total as u32;
        core.summation_kappa =
            Discretisation::<T, D, N>::lattice_kappa(&self.physics, Some(first_fluid_mass));
        core.holds_share = true;
        Ok(self)
    }

    /// Run this solver as one rank of a domain-decomposed run: `exchange` moves particles
    /// between the ranks' subdomains and keeps this rank's halo current
    /// ([`DomainExchange`]). Every rank builds its solver from its share of the scene
    /// ([`with_share`](Self::with_share)), or from the whole scene, or loads the whole state of
    /// a checkpoint; this moves the shares to their owners, or keeps the rank's own part of
    /// the whole ([`DomainExchange::distribute`]; collective).
    pub fn with_exchange(mut self, exchange: Box<dyn DomainExchange<T, D>>) -> SphResult<Self> {
        let mut exchange = exchange;
        let core = &mut self.core;
        let resumed = core.resumed_decomposition.take();
        let holding = if core.holds_share {
            Holding::Share
        } else {
            Holding::Whole(resumed.as_ref())
        };
        exchange.distribute(&mut core.state, holding)?;
        core.holds_share = false;
        core.neighbors.rebuild(&core.state.particles.pos)?;
        core.exchange = Some(exchange);
        Ok(self)
    }

    /// The halo's statistics when [`with_exchange`](Self::with_exchange) split the run.
    pub fn exchange_stats(&self) -> Option<crate::distributed::HaloStats> {
        self.core.exchange.as_ref().map(|e| e.stats())
    }

    /// The particles this rank owns: the first `owned_len()` of [`state`](Self::state) (all
    /// of them unless [`with_exchange`](Self::with_exchange) split the run; the rest are the
    /// halo).
    pub fn owned_len(&self) -> usize {
        self.core.owned()
    }

    /// Every rank's owned particles on rank 0, rank after rank and each in its rank's order,
    /// with how the run is split ([`DomainExchange::gather_owned`]; collective: every rank of
    /// a split run calls it, and the others get `None`). One rank: its whole state.
    pub fn gather_owned(&self) -> SphResult<Option<(ParticleState<T, D>, Option<Decomposition>)>> {
        self.core.gather_owned()
    }
}

impl<T: Real, const D: usize, N: NeighborVisitor<T, D>> SolverCore<T, D, N> {
    /// [`Solver::gather_owned`].
    pub(super) fn gather_owned(
        &self,
    ) -> SphResult<Option<(ParticleState<T, D>, Option<Decomposition>)>> {
        match &self.exchange {
            None => Ok(Some((self.state.clone(), None))),
            Some(ex) => Ok(ex.gather_owned(&self.state)?.map(|(s, d)| (s, Some(d)))),
        }
    }

    /// The particles this rank owns: the first `owned()` of the state (all of them in a run of
    /// one rank; the rest are the halo).
    pub(super) fn owned(&self) -> usize {
        self.exchange
            .as_ref()
            .map_or(self.state.len(), |ex| ex.owned().min(self.state.len()))
    }

    /// A domain-decomposed run: the halo's values from their owners, after a pass that
    /// changed a field the next pass reads of a neighbour.
    pub(super) fn sync_halo(&mut self, fields: StateFields) -> SphResult<()> {
        match &mut self.exchange {
            Some(ex) => ex.refresh_halo(&mut self.state, fields),
            None => Ok(()),
        }
    }
}
