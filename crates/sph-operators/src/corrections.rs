//! Kernel corrections: renormalisation matrices and first-order MLS interpolation.

use crate::linalg::{min_symmetric_eigenvalue, try_inverse_conditioned};
use crate::mls::{MlsFit, MlsMoments};
use crate::pair;
use crate::{check_len, check_scalars, Operators, Scalars};
use rayon::prelude::*;
use sph_core::{Matrix, Real, SphResult, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::NeighborVisitor;

/// Thresholds for accepting a renormalisation matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenormalizationConfig<T: Real> {
    /// Largest accepted Frobenius condition number ‖M_i‖_F ‖M_i⁻¹‖_F (≥ D; ≈ D in the bulk,
    /// a few times D at a flat free surface, unbounded with too few or collinear neighbours).
    pub max_condition: T,
}

impl<T: Real> Default for RenormalizationConfig<T> {
    fn default() -> Self {
        Self {
            max_condition: T::lit(1.0e3),
        }
    }
}

/// The renormalisation of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Renormalization<T: Real, const D: usize> {
    /// L_i = M_i⁻¹ (or the identity, see `regular`).
    pub matrix: Matrix<T, D>,
    /// Smallest eigenvalue λ_i of the symmetric part of the moment matrix M_i: ≈ 1 with full
    /// support, → 0 at a free surface (Marrone et al. 2010 use λ ≤ 0.2 for "surface",
    /// λ ≤ 0.75 for "near the surface").
    pub min_eigenvalue: T,
    /// Whether M_i was invertible within [`RenormalizationConfig::max_condition`]. When false,
    /// `matrix` is the identity: the corrected gradient falls back to the plain difference
    /// gradient of that particle (documented fallback; first-order consistency is lost there).
    pub regular: bool,
}

impl<T: Real, const D: usize> Default for Renormalization<T, D> {
    fn default() -> Self {
        Self {
            matrix: Matrix::identity(),
            min_eigenvalue: T::one(),
            regular: true,
        }
    }
}

impl<T: Real, const D: usize> Renormalization<T, D> {
    /// The correction L_i = M_i⁻¹ alone of [`from_moment`](Self::from_moment) (the identity
    /// where M_i is ill-conditioned), without the smallest eigenvalue that only free-surface
    /// detection reads: the support pass calls this once or twice per fluid particle and
    /// evaluation, where the Jacobi sweeps of the eigenvalue took 3 % of an MLS tank's run.
    #[inline]
    pub fn matrix_of(m: &Matrix<T, D>, cfg: &RenormalizationConfig<T>) -> Matrix<T, D> {
        try_inverse_conditioned(m, cfg.max_condition).unwrap_or_else(Matrix::identity)
    }

    /// From an accumulated moment matrix M_i ([`pair::renormalization_moment`]).
    #[inline]
    pub fn from_moment(m: &Matrix<T, D>, cfg: &RenormalizationConfig<T>) -> Self {
        let min_eigenvalue = min_symmetric_eigenvalue(m);
        match try_inverse_conditioned(m, cfg.max_condition) {
            Some(l) => Self {
                matrix: l,
                min_eigenvalue,
                regular: true,
            },
            None => Self {
                matrix: Matrix::identity(),
                min_eigenvalue,
                regular: false,
            },
        }
    }
}

impl<K: Kernel, T: Real, const D: usize, N: NeighborVisitor<T, D>> Operators<'_, K, T, D, N> {
    /// Moment matrices M_i = Σ_j V_j ∇_iW_ij ⊗ (x_j − x_i) ([`pair::renormalization_moment`]).
    pub fn renormalization_moments<S: Scalars<T>>(
        &self,
        vol: S,
        out: &mut [Matrix<T, D>],
    ) -> SphResult<()> {
        check_scalars("vol", &vol, self.len())?;
        let k = *self.kernel();
        self.each("out", out, |i, o| {
            let mut m = Matrix::zeros();
            self.for_each_neighbor(i, |j, x_ij, r2| {
                let g = k.grad(&x_ij, r2.sqrt());
                m += pair::renormalization_moment(&g, &x_ij, vol.get(j));
            });
            *o = m;
        })
    }

    /// Kernel-gradient renormalisation L_i = M_i⁻¹ (lecture, "kernel corrections";
    /// Randles & Libersky 1996, Bonet & Lok 1999), with the eigenvalue used for free-surface
    /// detection and the fallback to the identity documented on [`Renormalization::regular`].
    pub fn renormalization<S: Scalars<T>>(
        &self,
        vol: S,
        cfg: &RenormalizationConfig<T>,
        out: &mut [Renormalization<T, D>],
    ) -> SphResult<()> {
        check_scalars("vol", &vol, self.len())?;
        let k = *self.kernel();
        self.each("out", out, |i, o| {
            let mut m = Matrix::zeros();
            self.for_each_neighbor(i, |j, x_ij, r2| {
                let g = k.grad(&x_ij, r2.sqrt());
                m += pair::renormalization_moment(&g, &x_ij, vol.get(j));
            });
            *o = Renormalization::from_moment(&m, cfg);
        })
    }

    /// First-order MLS fit ([`MlsMoments`]) of a scalar field `f` and a vector field `v` at
    /// every particle, self term included: exact for linear fields wherever the system is
    /// regular (|det| ≥ `threshold`), including truncated supports at boundaries; Shepard
    /// values otherwise ([`MlsStatus`](crate::MlsStatus)). `None` only where the particle has no
    /// weight at all (zero volume and no neighbour).
    pub fn mls_interpolate<S: Scalars<T>>(
        &self,
        vol: S,
        f: &[T],
        v: &[Vector<T, D>],
        threshold: T,
        out: &mut [Option<MlsFit<T, D>>],
    ) -> SphResult<()> {
        check_scalars("vol", &vol, self.len())?;
        check_len("f", f.len(), self.len())?;
        check_len("v", v.len(), self.len())?;
        let k = *self.kernel();
        let w0 = k.w(T::zero());
        let zero = Vector::<T, D>::zeros();
        self.each("out", out, |i, o| {
            let mut acc = MlsMoments::default();
            let vi = vol.get(i);
            acc.add(vi, vi * f[i], &v[i], w0, &zero, &zero);
            self.for_each_neighbor(i, |j, x_ij, r2| {
                // x_j − x_i = −x_ij; ∇_iW_ij = −x_ij F
                let r = r2.sqrt();
                let vj = vol.get(j);
                acc.add(vj, vj * f[j], &v[j], k.w(r), &(x_ij * (-k.f(r))), &(-x_ij));
            });
            *o = acc.fit(threshold);
        })
    }
}

/// First-order MLS fit ([`MlsMoments`]) of `f` and `v` (given at the particles) at arbitrary
/// `probes`, e.g. the ghost nodes of mDBC (English et al. 2021), in parallel over probes, with
/// the neighbours of each probe from [`NeighborVisitor::for_each_near_point`]. `None` for a
/// probe with no particle within reach.
#[allow(clippy::too_many_arguments)]
pub fn mls_at_probes<K, T, const D: usize, N, S>(
    kernel: &ScaledKernel<K, T, D>,
    nbrs: &N,
    vol: S,
    f: &[T],
    v: &[Vector<T, D>],
    probes: &[Vector<T, D>],
    threshold: T,
    out: &mut [Option<MlsFit<T, D>>],
) -> SphResult<()>
where
    K: Kernel,
    T: Real,
    N: NeighborVisitor<T, D>,
    S: Scalars<T>,
{
    if let Some(n) = nbrs.particle_count() {
        check_len("f", f.len(), n)?;
    }
    check_scalars("vol", &vol, f.len())?;
    check_len("v", v.len(), f.len())?;
    check_len("out", out.len(), probes.len())?;
    out.par_iter_mut()
        .zip(probes.par_iter())
        .with_min_len(crate::operators::MIN_LEN)
        .for_each(|(o, x)| {
            let mut acc = MlsMoments::default();
            nbrs.for_each_near_point(x, |j, d_xj, r2| {
                // d_xj = x − x_j: ∇_xW = −d_xj F, and the moments want x_j − x = −d_xj
                let r = r2.sqrt();
                let vj = vol.get(j);
                acc.add(
                    vj,
                    vj * f[j],
                    &v[j],
                    kernel.w(r),
                    &(d_xj * (-kernel.f(r))),
                    &(-d_xj),
                );
            });
            *o = acc.fit(threshold);
        });
    Ok(())
}
