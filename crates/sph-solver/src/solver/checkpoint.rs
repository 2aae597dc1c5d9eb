//! What a checkpoint holds of a solver, and how a solver takes it back
//! ([`crate::checkpoint`] holds the particle state's records).

use super::{Clock, Solver, SolverCore};
use crate::checkpoint::{io_err, put_state, take_state};
use crate::distributed::Decomposition;
use sph_core::{ParticleKind, Real, SphResult};
use sph_io::{CheckpointReader, CheckpointWriter};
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
    /// Append the solver's records to a checkpoint: every array of the [`ParticleState`](crate::ParticleState), the
    /// clock, the open-boundary counters (inflow and outflow masses, the next particle id) and
    /// the summation-density κ of the initial lattice. With
    /// [`load_checkpoint`](Self::load_checkpoint) on a solver built from the same scene, the
    /// run continues bit for bit.
    ///
    /// One rank of several ([`with_exchange`](Self::with_exchange)): every rank calls it, and
    /// rank 0's writer receives every rank's owned particles with the
    /// [`Decomposition`] (the other ranks' writers get the
    /// clock alone and are meant to be dropped). Such a checkpoint continues bit for bit on
    /// as many ranks, and to round-off on any other count (one included).
    pub fn save_checkpoint(&self, w: &mut CheckpointWriter) -> SphResult<()> {
        self.core.save_checkpoint(w)
    }

    /// Replace the solver's state by the one [`save_checkpoint`](Self::save_checkpoint)
    /// wrote (the solver must be built from the scene of the checkpoint: parameters, models
    /// and open zones are not in it). Errors name the file and the record or array that does
    /// not fit; the solver is unchanged then.
    pub fn load_checkpoint(&mut self, r: &mut CheckpointReader) -> SphResult<()> {
        self.core.load_checkpoint(r)
    }
}

impl<T: Real, const D: usize, N: NeighborVisitor<T, D>> SolverCore<T, D, N> {
    /// [`Solver::save_checkpoint`].
    pub(super) fn save_checkpoint(&self, w: &mut CheckpointWriter) -> SphResult<()> {
        let mut decomposition = None;
        match &self.exchange {
            None => put_state(w, &self.state),
            Some(_) => {
                if let Some((all, d)) = self.gather_owned()? {
                    put_state(w, &all);
                    decomposition = d;
                }
            }
        }
        // No `..`: a clock field added and not saved does not compile.
        let Clock {
            time,
            steps,
            force_evaluations,
            last_dt,
            next_dt,
            have_rates,
            needs_resort,
            halo_current: _,
        } = self.clock;
        w.f64s("clock", &[time, last_dt.to_f64(), next_dt.to_f64()]);
        w.u64s(
            "clock_counts",
            &[
                steps,
                force_evaluations,
                have_rates as u64,
                needs_resort as u64,
            ],
        );
        let o = &self.open;
        w.f64s(
            "open_masses",
            &[o.inflow_mass.to_f64(), o.outflow_mass.to_f64()],
        );
        w.u64s("open_counts", &[o.next_id as u64, o.zones.len() as u64]);
        w.f64s("summation_kappa", &[self.summation_kappa.to_f64()]);
        if let Some(d) = decomposition {
            d.put(w);
        }
        Ok(())
    }

    /// [`Solver::load_checkpoint`].
    pub(super) fn load_checkpoint(&mut self, r: &mut CheckpointReader) -> SphResult<()> {
        if r.float_bytes() as usize != std::mem::size_of::<T>() || r.dimension() as usize != D {
            return Err(io_err(r.error(format!(
                "written by a {}-byte-float {}D solver, this one is {}-byte {D}D",
                r.float_bytes(),
                r.dimension(),
                std::mem::size_of::<T>()
            ))));
        }
        let state = take_state::<T, D>(r)?;
        let [time, last_dt, next_dt] = r.f64_array::<3>("clock").map_err(io_err)?;
        let counts = r.u64s("clock_counts").map_err(io_err)?;
        let [steps, force_evaluations, have_rates, needs_resort] = counts[..] else {
            return Err(io_err(r.error("record `clock_counts` must hold 4 values")));
        };
        let [inflow, outflow] = r.f64_array::<2>("open_masses").map_err(io_err)?;
        let open = r.u64s("open_counts").map_err(io_err)?;
        let [next_id, zones] = open[..] else {
            return Err(io_err(r.error("record `open_counts` must hold 2 values")));
        };
        let [kappa] = r.f64_array::<1>("summation_kappa").map_err(io_err)?;
        let decomposition = Decomposition::take(r)?;
        if zones != self.open.zones.len() as u64 {
            return Err(io_err(r.error(format!(
                "{zones} open boundaries, the scene has {}",
                self.open.zones.len()
            ))));
        }
        let next_id = u32::try_from(next_id)
            .map_err(|_| io_err(r.error(format!("next particle id {next_id} exceeds u32"))))?;
        if self.open.is_open() == state.zone.is_empty() {
            return Err(io_err(r.error(
                "the open-boundary zones of the particles do not match the scene",
            )));
        }
        let extra = if self.open.is_open() {
            2 * state.particles.count(ParticleKind::Buffer)
        } else {
            0
        };
        self.state = state;
        self.state.reserve(extra);
        self.clock = Clock {
            time,
            steps,
            force_evaluations,
            last_dt: T::lit(last_dt),
            next_dt: T::lit(next_dt),
            have_rates: have_rates != 0,
            needs_resort: needs_resort != 0,
            halo_current: false,
        };
        self.open.inflow_mass = T::lit(inflow);
        self.open.outflow_mass = T::lit(outflow);
        self.open.next_id = next_id;
        self.summation_kappa = T::lit(kappa);
        self.resumed_decomposition = decomposition;
        // the whole checkpoint, whatever the solver was built from
        self.holds_share = false;
        // probes and observers may query the neighbour structure before the next step
        self.neighbors.rebuild(&self.state.particles.pos)?;
        Ok(())
    }
}
