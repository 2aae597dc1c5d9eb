//! Fickian particle shifting as the solver runs it (`physics.shifting`): the displacement
//! −A h U Δt ∇C_i, no shift for a truncated support, and the first-order Taylor correction of
//! velocity and density to the new position, all from one particle's [`SupportSums`].

use crate::support::{Shift, SupportRequest, SupportSums, SurfaceShifting};
use crate::{check_len, check_scalars, Operators, RenormalizationConfig, Scalars};
use rayon::prelude::*;
use sph_core::{ParticleKind, Real, SphResult, Vector};
use sph_kernels::Kernel;
use sph_neighbors::NeighborVisitor;

/// Parameters of [`Operators::fickian_shift`]: δx_i = −A h U Δt ∇C_i (Skillen et al. 2013,
/// Comput. Methods Appl. Mech. Eng. 265, with the largest fluid speed U for |v_i|, as Sun et
/// al. 2017 do, so that slow regions are regularised too).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FickianShift<T: Real> {
    /// Dimensionless A (`physics.shifting`; 1–6, 2 is common).
    pub a: T,
    /// Time step Δt.
    pub dt: T,
    /// The renormalisation of the gradients of the Taylor correction.
    pub renormalization: RenormalizationConfig<T>,
    /// U given by the caller (a domain-decomposed run: the largest speed over every rank),
    /// or `None` for the largest fluid speed of the particles passed in.
    pub u_max: Option<T>,
    /// What happens at a truncated support (free surface): no shift, or along the surface.
    pub surface: SurfaceShifting,
}

impl<T: Real> FickianShift<T> {
    /// Coefficient A and time step Δt, default renormalisation.
    pub fn new(a: T, dt: T) -> Self {
        Self {
            a,
            dt,
            renormalization: RenormalizationConfig::default(),
            u_max: None,
            surface: SurfaceShifting::None,
        }
    }

    /// The scale A h U Δt of δx = −scale ∇C ([`SupportSums::fickian_shift`]) for smoothing
    /// length `h` and largest fluid speed `u_max`.
    #[inline]
    pub fn scale(&self, h: T, u_max: T) -> T {
        self.a * h * u_max * self.dt
    }
}

/// The largest speed |v_i| of the fluid particles (zero without fluid): U of [`FickianShift`].
pub fn max_fluid_speed<T: Real, const D: usize>(vel: &[Vector<T, D>], kind: &[ParticleKind]) -> T {
    vel.par_iter()
        .zip(kind.par_iter())
        .filter(|(_, k)| **k == ParticleKind::Fluid)
        .map(|(v, _)| v.norm())
        .reduce(T::zero, T::max)
}

/// The support sums Fickian shifting needs: γ and ∇C, and the non-wall moment matrix with the
/// raw ∇ρ and ∇v of the Taylor correction.
pub const SHIFT_REQUEST: SupportRequest = SupportRequest {
    shepard: true,
    moment: false,
    density_gradient: true,
    velocity_gradient: true,
    background_pressure: false,
    mean_pressure: false,
};

impl<K: Kernel, T: Real, const D: usize, N: NeighborVisitor<T, D>> Operators<'_, K, T, D, N> {
    /// Concentration gradient ∇C_i = Σ_j V_j ∇_iW_ij (lecture, "particle shifting techniques"),
    /// over all neighbours: [`SupportSums::grad_c`].
    pub fn concentration_gradient<S: Scalars<T>>(
        &self,
        vol: S,
        out: &mut [Vector<T, D>],
    ) -> SphResult<()> {
        check_scalars("vol", &vol, self.len())?;
        let k = *self.kernel();
        let request = SupportRequest {
            shepard: true,
            ..Default::default()
        };
        let zero = Vector::zeros();
        self.each("out", out, |i, o| {
            let mut s = SupportSums::new(request, T::zero());
            self.for_each_neighbor(i, |j, x_ij, r2| {
                let r = r2.sqrt();
                s.add(
                    vol.get(j),
                    k.w(r),
                    &(x_ij * (-k.f(r))),
                    &x_ij,
                    false,
                    T::zero(),
                    &zero,
                );
            });
            *o = s.grad_c;
        })
    }

    /// Fickian particle shifting of the fluid particles, as the solver's `physics.shifting`:
    /// δx_i = −A h U Δt ∇C_i with U the largest fluid speed ([`max_fluid_speed`]) and
    /// ∇C_i = Σ_j V_j ∇_iW_ij over every neighbour (walls fill the support); no shift where the
    /// Shepard sum γ_i = Σ_j V_j W_ij (self term included) is below
    /// [`TRUNCATED_SUPPORT`](crate::support::TRUNCATED_SUPPORT) (free surface, splash), or the
    /// shift along the surface alone ([`FickianShift::surface`]); then
    /// the first-order Taylor correction to the new position, δv_i = ⟨∇v⟩^L_i δx_i and
    /// δρ_i = ⟨∇ρ⟩^L_i·δx_i, with gradients renormalised over the non-wall neighbours
    /// ([`SupportSums::renormalized_gradients`]; Xu et al. 2009, Lind et al. 2012), so that
    /// shifting moves a particle without dragging its velocity and density along.
    ///
    /// Writes one [`Shift`] per particle (zero for non-fluid and truncated particles); the
    /// caller adds δx to the positions (wrapping periodic ones), δv and δρ to the fields.
    pub fn fickian_shift<S: Scalars<T>>(
        &self,
        params: &FickianShift<T>,
        vol: S,
        kind: &[ParticleKind],
        rho: &[T],
        vel: &[Vector<T, D>],
        out: &mut [Shift<T, D>],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("kind", kind.len(), n)?;
        check_len("rho", rho.len(), n)?;
        check_len("vel", vel.len(), n)?;
        let k = *self.kernel();
        let w0 = k.w(T::zero());
        let u_max = params.u_max.unwrap_or_else(|| max_fluid_speed(vel, kind));
        let scale = params.scale(k.h(), u_max);
        let cfg = params.renormalization;
        let request = SupportRequest {
            moment: params.surface == SurfaceShifting::Tangential,
            ..SHIFT_REQUEST
        };
        self.each("out", out, |i, o| {
            *o = Shift::default();
            if kind[i] != ParticleKind::Fluid {
                return;
            }
            let mut sums = SupportSums::new(request, vol.get(i) * w0);
            let (ri, vi) = (rho[i], vel[i]);
            self.for_each_neighbor(i, |j, x_ij, r2| {
                let r = r2.sqrt();
                sums.add(
                    vol.get(j),
                    k.w(r),
                    &(x_ij * (-k.f(r))),
                    &x_ij,
                    kind[j] == ParticleKind::Boundary,
                    rho[j] - ri,
                    &(vel[j] - vi),
                );
            });
            if let Some(s) = sums.fickian_shift_corrected(scale, params.surface, &cfg) {
                *o = s;
            }
        })
    }
}
