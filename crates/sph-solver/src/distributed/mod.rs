//! Runs split over several ranks by domain decomposition: the seam the solver steps through
//! ([`DomainExchange`]), the collectives it needs ([`Communicator`]; MPI in the `sph-mpi`
//! crate, threads in [`ThreadComm`]), recursive coordinate bisection ([`Subdomains`]), the
//! halo and migration ([`Halo`]) and the run loop of the ranks ([`run_distributed`]).
//!
//! Every rank builds the whole scene and the solver from it (so the summation-density
//! calibration and every model are the same on all ranks), then the first step keeps the
//! particles of its own subdomain. Each step, particles that left a subdomain move to their new
//! owner; each pass that writes a field another particle's next pass reads is followed by a
//! halo refresh, so every pass runs on a halo of one interaction radius (plus the mDBC ghost
//! reach and a skin) whose values are the owners'. The time step is the smallest over the
//! ranks, the shifting speed U the largest. Rank 0 runs the ordinary run loop on the gathered
//! particles (observables, frames, summary); the other ranks follow its commands.

mod comm;
mod halo;
mod rcb;
mod run;

pub use comm::{Communicator, Reduce, SingleRank, ThreadComm};
pub use halo::{Decomposition, Halo, HaloStats};
pub use rcb::Subdomains;
pub(crate) use run::failure_agreement;
pub use run::run_distributed;

use crate::state::{ParticleState, StateFields};
use sph_core::{Real, SphResult};

/// What every rank holds when a split run starts ([`DomainExchange::distribute`]).
#[derive(Clone, Copy, Debug)]
pub enum Holding<'a> {
    /// Its share of the scene ([`build_particle_share`](crate::build_particle_share)):
    /// together the ranks hold every particle once, each in ascending id.
    Share,
    /// The whole scene or checkpoint, the same on every rank, with the decomposition a
    /// checkpoint of several ranks recorded.
    Whole(Option<&'a Decomposition>),
}

/// What a solver running as one rank of several calls at the seams of its step. The state
/// holds the rank's own particles first ([`owned`](Self::owned) of them) and its halo after.
pub trait DomainExchange<T: Real, const D: usize>: Send {
    /// Once, before the first step (collective): cut space into the ranks' subdomains and
    /// leave this rank its particles. `holding` says what the ranks hold now: each its share
    /// of the scene, which moves to its owners; or every rank the whole scene (or checkpoint),
    /// of which each keeps its part. A checkpoint of several ranks records its decomposition:
    /// on as many ranks, each takes up its own part, subdomain and step count as they were
    /// (the run continues bit for bit); on another rank count the state is cut anew.
    fn distribute(
        &mut self,
        state: &mut ParticleState<T, D>,
        holding: Holding<'_>,
    ) -> SphResult<()>;
    /// Collective (every rank calls it): every rank's owned particles on rank 0, in rank order
    /// and in each rank's order, with the decomposition they came from (a checkpoint); `None`
    /// on the other ranks.
    fn gather_owned(
        &self,
        state: &ParticleState<T, D>,
    ) -> SphResult<Option<(ParticleState<T, D>, Decomposition)>>;
    /// Start of a step: drop the halo, move the particles that left this rank's subdomain to
    /// their owners, re-sort the owned particles by cell when `resort`, and choose this step's
    /// halo, which is appended to the state with every array.
    fn begin_step(&mut self, state: &mut ParticleState<T, D>, resort: bool) -> SphResult<()>;
    /// Overwrite `fields` of the halo (every particle after the owned ones) with the current
    /// values of the neighbouring ranks' particles chosen at [`begin_step`](Self::begin_step).
    fn refresh_halo(
        &mut self,
        state: &mut ParticleState<T, D>,
        fields: StateFields,
    ) -> SphResult<()>;
    /// Number of owned particles.
    fn owned(&self) -> usize;
    /// Each entry of `values` replaced by its largest value over the ranks.
    fn global_max(&mut self, values: &mut [T]) -> SphResult<()>;
    /// Each entry of `values` replaced by its sum over the ranks.
    fn global_sum(&mut self, values: &mut [T]) -> SphResult<()>;
    /// `ids` replaced by every rank's `ids`, concatenated in rank order (collective).
    fn gather_ids(&mut self, ids: &mut Vec<u32>) -> SphResult<()>;
    /// Between steps the owned particles changed in number (open boundaries created and
    /// removed some after the caller dropped the halo): the state holds `owned` particles and
    /// no halo until the next [`begin_step`](Self::begin_step).
    fn set_owned(&mut self, owned: usize);
    /// Halo size, bytes and communication time so far.
    fn stats(&self) -> HaloStats;
}
