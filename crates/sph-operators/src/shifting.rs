//! Fickian particle shifting with a free-surface treatment.

use crate::linalg::min_symmetric_eigenvalue;
use crate::operators::MIN_LEN;
use crate::{check_len, check_scalars, pair, Neighborhood, Operators, Scalars};
use rayon::prelude::*;
use sph_core::{Matrix, Real, SphResult, Vector};
use sph_kernels::Kernel;

/// The diffusion coefficient D of δx_i = −D ∇C_i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShiftCoefficient<T> {
    /// Constant D = c h² (Lind et al. 2012, J. Comput. Phys. 231, who use a constant D of order
    /// h²/2; the shift is then independent of the velocity and the time step).
    Constant(T),
    /// D = A h |v_i| Δt (Skillen et al. 2013, Comput. Methods Appl. Mech. Eng. 265; A ≈ 1–6,
    /// 2 is common): the shift scales with the distance a particle travels per step.
    Velocity {
        /// Dimensionless A.
        a: T,
        /// Time step Δt.
        dt: T,
    },
}

/// How free-surface particles are detected (lecture, "particle shifting techniques"; a shift
/// along the surface normal would pull particles out of the fluid, where ∇C is not zero even
/// for a perfectly regular distribution).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FreeSurfaceDetector<T> {
    /// No detection: every particle is shifted (fully immersed or periodic flows).
    None,
    /// Surface where the divergence of position ∇·r_i = Σ_j (x_j − x_i)·∇_iW_ij V_j, ≈ D in
    /// the bulk, is below `threshold` (Lee et al. 2008; Lind et al. 2012 use 1.5 in 2D, 2.2 in
    /// 3D: [`FreeSurfaceDetector::divergence_default`]).
    DivergencePosition {
        /// Threshold on ∇·r.
        threshold: T,
    },
    /// Surface where the smallest eigenvalue of the renormalisation moment matrix (≈ 1 in the
    /// bulk) is below `threshold` (Marrone et al. 2010, J. Comput. Phys. 229: 0.2 for the
    /// surface itself, 0.75 to include the layer below it).
    Eigenvalue {
        /// Threshold on λ_min.
        threshold: T,
    },
}

impl<T: Real> FreeSurfaceDetector<T> {
    /// Divergence-of-position detection with the thresholds of Lind et al. 2012: 1.5 in 2D, 2.2
    /// in 3D (0.75 in 1D).
    pub fn divergence_default(dim: usize) -> Self {
        let threshold = match dim {
            1 => 0.75,
            2 => 1.5,
            _ => 2.2,
        };
        Self::DivergencePosition {
            threshold: T::lit(threshold),
        }
    }
}

/// What happens to a particle detected at the free surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceTreatment {
    /// Not shifted at all.
    Skip,
    /// Only the tangential part is kept: δx ← (I − n⊗n) δx with the outward normal
    /// n = −∇C/|∇C| (Lind et al. 2012).
    SuppressNormal,
}

/// Parameters of [`Operators::particle_shift`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShiftParams<T> {
    /// The diffusion coefficient.
    pub coefficient: ShiftCoefficient<T>,
    /// Free-surface detection.
    pub detector: FreeSurfaceDetector<T>,
    /// Treatment of detected particles.
    pub treatment: SurfaceTreatment,
    /// If set, |δx_i| is capped at this fraction of h (0.1–0.2 is usual, for robustness in
    /// strongly disordered regions).
    pub max_shift: Option<T>,
}

impl<T: Real> ShiftParams<T> {
    /// Lind et al. 2012 in dimension `dim`: D = h²/2, divergence-of-position detection with
    /// the default threshold, normal component suppressed at the surface, |δx| ≤ 0.2 h.
    pub fn lind(dim: usize) -> Self {
        Self {
            coefficient: ShiftCoefficient::Constant(T::lit(0.5)),
            detector: FreeSurfaceDetector::divergence_default(dim),
            treatment: SurfaceTreatment::SuppressNormal,
            max_shift: Some(T::lit(0.2)),
        }
    }
}

impl<K: Kernel, T: Real, const D: usize, N: Neighborhood<T, D>> Operators<K, T, D, N> {
    /// Concentration gradient ∇C_i = Σ_j V_j ∇_iW_ij (lecture, "particle shifting techniques").
    pub fn concentration_gradient<S: Scalars<T>>(
        &self,
        vol: S,
        out: &mut [Vector<T, D>],
    ) -> SphResult<()> {
        check_scalars("vol", &vol, self.len())?;
        let k = *self.kernel();
        self.each("out", out, |i, o| {
            let mut g = Vector::zeros();
            self.neighborhood().for_each_neighbor(i, |j, x_ij, r2| {
                g += x_ij * (-k.f(r2.sqrt()) * vol.get(j));
            });
            *o = g;
        })
    }

    /// Fickian particle shift δx_i = −D ∇C_i (Lind et al. 2012), with D from
    /// [`ShiftParams::coefficient`], free-surface particles detected by
    /// [`ShiftParams::detector`] and treated by [`ShiftParams::treatment`]. Writes δx to `out`
    /// and the detection result to `surface`; `vel` is read only for
    /// [`ShiftCoefficient::Velocity`]. One pass: ∇C, ∇·r and (if needed) the moment matrix
    /// are accumulated together.
    pub fn particle_shift<S: Scalars<T>>(
        &self,
        vol: S,
        vel: &[Vector<T, D>],
        params: &ShiftParams<T>,
        out: &mut [Vector<T, D>],
        surface: &mut [bool],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("vel", vel.len(), n)?;
        check_len("out", out.len(), n)?;
        check_len("surface", surface.len(), n)?;
        let k = *self.kernel();
        let h = k.h();
        let nbrs = self.neighborhood();
        let want_m = matches!(params.detector, FreeSurfaceDetector::Eigenvalue { .. });
        out.par_iter_mut()
            .zip(surface.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(|(i, (dx, is_surface))| {
                let mut grad_c = Vector::<T, D>::zeros();
                let mut div_r = T::zero();
                let mut m = Matrix::<T, D>::zeros();
                nbrs.for_each_neighbor(i, |j, x_ij, r2| {
                    let f = k.f(r2.sqrt());
                    let vj = vol.get(j);
                    let g = x_ij * (-f);
                    grad_c += g * vj;
                    div_r += r2 * f * vj;
                    if want_m {
                        m += pair::renormalization_moment(&g, &x_ij, vj);
                    }
                });
                let surf = match params.detector {
                    FreeSurfaceDetector::None => false,
                    FreeSurfaceDetector::DivergencePosition { threshold } => div_r < threshold,
                    FreeSurfaceDetector::Eigenvalue { threshold } => {
                        min_symmetric_eigenvalue(&m) < threshold
                    }
                };
                *is_surface = surf;
                let d = match params.coefficient {
                    ShiftCoefficient::Constant(c) => c * h * h,
                    ShiftCoefficient::Velocity { a, dt } => a * h * vel[i].norm() * dt,
                };
                let mut shift = grad_c * (-d);
                if surf {
                    match params.treatment {
                        SurfaceTreatment::Skip => shift = Vector::zeros(),
                        SurfaceTreatment::SuppressNormal => {
                            let gn = grad_c.norm();
                            if gn > T::zero() {
                                let nrm = grad_c * (-T::one() / gn);
                                shift -= nrm * nrm.dot(&shift);
                            }
                        }
                    }
                }
                if let Some(cap) = params.max_shift {
                    let limit = cap * h;
                    let len = shift.norm();
                    if len > limit {
                        shift *= limit / len;
                    }
                }
                *dx = shift;
            });
        Ok(())
    }
}
