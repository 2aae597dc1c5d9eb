//! The passes of a step that evaluate the kernel or the scheme's pair terms, behind one object:
//! [`KernelScheme`] (the kernel at h and the scheme, the type parameters of a run) implements
//! [`Discretisation`] once, generically, and the step ([`SolverCore`](super::SolverCore),
//! compiled once per `T, D, N`) calls it through `&dyn`, one virtual call per pass, never per
//! pair.

use super::SolverParams;
use crate::models::{PressureOffset, WallVelocity};
use crate::passes::density::{lattice_kappa, summation_density, update_pressure};
use crate::passes::open::OpenFlow;
use crate::passes::pairs::{self, PairInputs, PairRatesOf};
use crate::passes::shifting::shift_particles;
use crate::passes::support::{support_pass, SupportModels};
use crate::passes::walls::{dbc_wall_velocities, ghost_nodes};
use crate::passes::PairBuffers;
use crate::state::ParticleState;
use sph_boundary::AnyBoundary;
use sph_core::{Particles, Real, SphResult, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::{NeighborVisitor, Periodicity};
use sph_operators::{FickianShift, Shift};
use sph_schemes::{EquationOfState, FluidScheme, Transport};

/// The kernel at h and the scheme's pair terms: what of a run is a type parameter.
pub(super) struct KernelScheme<T: Real, const D: usize, K: Kernel, S> {
    pub(super) kernel: ScaledKernel<K, T, D>,
    pub(super) scheme: S,
}

/// The passes that evaluate a kernel or a pair term, as the step calls them: implemented once,
/// generically, by [`KernelScheme`], and called through `&dyn` from [`SolverCore`](super::SolverCore).
pub(super) trait Discretisation<T: Real, const D: usize, N>: Sync {
    fn h(&self) -> T;
    fn rho0(&self) -> T;
    fn c0(&self) -> T;
    fn transport(&self) -> Transport;
    fn evolves_mass(&self) -> bool;
    fn dt_limit(&self) -> T;
    fn update_pressure(&self, p: &mut Particles<T, D>, sound: &mut [T]);
    /// κ of summation density for fluid particles of mass `m` (`None`: no fluid).
    fn lattice_kappa(&self, m: Option<T>) -> T;
    #[allow(clippy::too_many_arguments)]
    fn summation_density(
        &self,
        nb: &N,
        p: &Particles<T, D>,
        owned: usize,
        kappa: T,
        surface_shepard: T,
        out: &mut Vec<T>,
        buffers: &mut PairBuffers<T, D>,
    );
    #[allow(clippy::too_many_arguments)]
    fn ghost_nodes(
        &self,
        nb: &N,
        p: &Particles<T, D>,
        boundary: &AnyBoundary,
        threshold: T,
        mode: WallVelocity,
        rho_out: &mut Vec<T>,
        vel_out: &mut [Vector<T, D>],
    );
    fn buffer_values(
        &self,
        open: &mut OpenFlow<T, D>,
        nb: &N,
        p: &mut Particles<T, D>,
        zone: &[u8],
        gravity: T,
    );
    /// The support pass ([`support_pass`]) with the models of `params`; the largest fluid
    /// speed `u_max` scales the Fickian shift. `offset_acc` receives the pressure offset's
    /// accelerations when `params.pressure_offset` asks for them; `None` skips them (a
    /// density-rate pass, whose pair terms do not read them).
    #[allow(clippy::too_many_arguments)]
    fn support_pass(
        &self,
        nb: &N,
        s: &mut ParticleState<T, D>,
        owned: usize,
        params: &SolverParams<T, D>,
        u_max: T,
        offset_acc: Option<&mut Vec<Vector<T, D>>>,
        buffers: &mut PairBuffers<T, D>,
    );
    fn dbc_wall_velocities(
        &self,
        nb: &N,
        p: &Particles<T, D>,
        mode: WallVelocity,
        out: &mut [Vector<T, D>],
    );
    /// The symmetric pair loop ([`pairs::pair_rates`]): the rates of a force evaluation and the
    /// largest |μ_ij|, or the density and mass rates alone (and zero).
    #[allow(clippy::too_many_arguments)]
    fn pair_rates(
        &self,
        nb: &N,
        s: &mut ParticleState<T, D>,
        rates: PairRatesOf,
        up: Vector<T, D>,
        walls_evolve: bool,
        drift_scale: T,
        owned: usize,
        buffers: &mut PairBuffers<T, D>,
    ) -> T;
    #[allow(clippy::too_many_arguments)]
    fn shift_particles(
        &self,
        nb: &N,
        p: &mut Particles<T, D>,
        shifting: FickianShift<T>,
        periodicity: &Periodicity<T, D>,
        shifts: &mut Vec<Shift<T, D>>,
    ) -> SphResult<()>;
}

impl<T, const D: usize, K, S, N> Discretisation<T, D, N> for KernelScheme<T, D, K, S>
where
    T: Real,
    K: Kernel,
    S: FluidScheme<T, D>,
    N: NeighborVisitor<T, D>,
{
    fn h(&self) -> T {
        self.kernel.h()
    }
    fn rho0(&self) -> T {
        self.scheme.eos().rho0()
    }
    fn c0(&self) -> T {
        self.scheme.eos().c0()
    }
    fn transport(&self) -> Transport {
        self.scheme.transport()
    }
    fn evolves_mass(&self) -> bool {
        S::EVOLVES_MASS
    }
    fn dt_limit(&self) -> T {
        self.scheme.dt_limit()
    }
    fn update_pressure(&self, p: &mut Particles<T, D>, sound: &mut [T]) {
        update_pressure(p, sound, self.scheme.eos());
    }
    fn lattice_kappa(&self, m: Option<T>) -> T {
        lattice_kappa(&self.kernel, m, self.scheme.eos().rho0())
    }
    fn summation_density(
        &self,
        nb: &N,
        p: &Particles<T, D>,
        owned: usize,
        kappa: T,
        surface_shepard: T,
        out: &mut Vec<T>,
        buffers: &mut PairBuffers<T, D>,
    ) {
        let rho0 = self.scheme.eos().rho0();
        let b = (&mut buffers.density, &mut buffers.density_spill);
        summation_density(
            nb,
            &self.kernel,
            p,
            owned,
            kappa,
            surface_shepard,
            rho0,
            out,
            b,
        );
    }
    fn ghost_nodes(
        &self,
        nb: &N,
        p: &Particles<T, D>,
        boundary: &AnyBoundary,
        threshold: T,
        mode: WallVelocity,
        rho_out: &mut Vec<T>,
        vel_out: &mut [Vector<T, D>],
    ) {
        ghost_nodes(
            nb,
            &self.kernel,
            p,
            boundary,
            threshold,
            self.scheme.eos().rho0(),
            mode,
            rho_out,
            vel_out,
        );
    }
    fn buffer_values(
        &self,
        open: &mut OpenFlow<T, D>,
        nb: &N,
        p: &mut Particles<T, D>,
        zone: &[u8],
        gravity: T,
    ) {
        open.buffer_values(nb, &self.kernel, p, zone, self.scheme.eos(), gravity);
    }
    fn support_pass(
        &self,
        nb: &N,
        s: &mut ParticleState<T, D>,
        owned: usize,
        params: &SolverParams<T, D>,
        u_max: T,
        offset_acc: Option<&mut Vec<Vector<T, D>>>,
        buffers: &mut PairBuffers<T, D>,
    ) {
        let shifted = self.scheme.transport() == Transport::Shifted;
        let background_pressure = params.background_pressure.filter(|_| shifted);
        let shift_scale = (shifted && background_pressure.is_none())
            .then(|| params.shifting * self.kernel.h() * u_max);
        let models = SupportModels {
            correction: params.kernel_correction,
            gradients: self.scheme.gradients(),
            shift_scale,
            surface: params.shifting_surface,
            background_pressure,
            pressure_offset: params.pressure_offset == PressureOffset::LocalMean
                && offset_acc.is_some(),
        };
        support_pass(
            nb,
            &self.kernel,
            &s.particles,
            owned,
            &models,
            (&mut buffers.support, &mut buffers.support_spill),
            &mut s.corr,
            &mut s.grads,
            &mut s.shift_dv,
            offset_acc.unwrap_or(&mut Vec::new()),
        );
    }
    fn dbc_wall_velocities(
        &self,
        nb: &N,
        p: &Particles<T, D>,
        mode: WallVelocity,
        out: &mut [Vector<T, D>],
    ) {
        dbc_wall_velocities(nb, &self.kernel, p, mode, out);
    }
    fn pair_rates(
        &self,
        nb: &N,
        s: &mut ParticleState<T, D>,
        rates: PairRatesOf,
        up: Vector<T, D>,
        walls_evolve: bool,
        drift_scale: T,
        owned: usize,
        buffers: &mut PairBuffers<T, D>,
    ) -> T {
        let inputs = PairInputs {
            nb,
            kernel: &self.kernel,
            scheme: &self.scheme,
            up,
            walls_evolve,
            drift_scale,
            owned,
        };
        let (sums, spill) = (&mut buffers.rates, &mut buffers.rate_spill);
        match rates {
            PairRatesOf::Forces => {
                pairs::pair_rates::<T, D, K, S, N, true>(&inputs, s, sums, spill)
            }
            PairRatesOf::Density => {
                pairs::pair_rates::<T, D, K, S, N, false>(&inputs, s, sums, spill)
            }
        }
    }
    fn shift_particles(
        &self,
        nb: &N,
        p: &mut Particles<T, D>,
        shifting: FickianShift<T>,
        periodicity: &Periodicity<T, D>,
        shifts: &mut Vec<Shift<T, D>>,
    ) -> SphResult<()> {
        shift_particles(nb, &self.kernel, p, &shifting, periodicity, shifts)
    }
}
