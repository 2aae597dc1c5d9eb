//! δ-SPH density diffusion, summed over the neighbours with the per-pair ψ of [`pair`] (the
//! same functions `sph_schemes`' diffusion terms call in the solver's pair loop).

use crate::pair::{self, Hydrostatic};
use crate::{check_len, check_scalars, Operators, Scalars};
use sph_core::{Real, SphResult, Vector};
use sph_kernels::Kernel;
use sph_neighbors::NeighborVisitor;

/// The density-diffusion variant, i.e. the choice of ψ_ij in
/// 𝒟_i = 2 Σ_j ψ_ij (x_ij·∇_jW_ij)/|x_ij|² V_j (lecture, "diffusive terms, δ-SPH").
#[derive(Clone, Copy, Debug)]
pub enum DensityDiffusion<'a, T: Real, const D: usize> {
    /// Molteni & Colagrossi 2009: ψ_ij = ρ_j − ρ_i ([`pair::psi_molteni`]). Does not preserve
    /// the hydrostatic solution (the lecture notes a spurious rise of the water level).
    Molteni,
    /// Antuono et al. 2010 ([`pair::psi_antuono`]) with the renormalised density gradients
    /// ⟨∇ρ⟩^L (one per particle, from
    /// [`Operators::gradient_renormalized`](crate::Operators::gradient_renormalized)).
    Antuono {
        /// ⟨∇ρ⟩_i^L for every particle.
        grad_rho: &'a [Vector<T, D>],
    },
    /// Fourtakas et al. 2019 ([`pair::psi_fourtakas`]): hydrostatic part removed.
    Fourtakas {
        /// The linearised hydrostatic density difference.
        hydro: Hydrostatic<T>,
        /// The unit vector ê_up against gravity: z_ij = x_ij·ê_up.
        up: Vector<T, D>,
    },
}

impl<K: Kernel, T: Real, const D: usize, N: NeighborVisitor<T, D>> Operators<'_, K, T, D, N> {
    /// δ-SPH density-diffusion rate δ h c0 𝒟_i, 𝒟_i = 2 Σ_j ψ_ij F(r_ij) V_j
    /// ([`pair::diffusion_term`]), to be added to Dρ_i/Dt. `delta` is δ (0.1 is usual) and `c0`
    /// the numerical speed of sound.
    ///
    /// Conservation: ψ_ji = −ψ_ij for every variant, so Σ_i V_i 𝒟_i = 0 up to round-off: the
    /// total mass Σ_i ρ_i V_i is unchanged by diffusion.
    pub fn density_diffusion<S: Scalars<T>>(
        &self,
        variant: DensityDiffusion<'_, T, D>,
        delta: T,
        c0: T,
        vol: S,
        rho: &[T],
        out: &mut [T],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("rho", rho.len(), n)?;
        if let DensityDiffusion::Antuono { grad_rho } = variant {
            check_len("grad_rho", grad_rho.len(), n)?;
        }
        let k = *self.kernel();
        let scale = delta * k.h() * c0;
        self.each("out", out, |i, o| {
            let ri = rho[i];
            let mut acc = T::zero();
            match variant {
                DensityDiffusion::Molteni => {
                    self.for_each_neighbor(i, |j, _, r2| {
                        let psi = pair::psi_molteni(ri, rho[j]);
                        acc += pair::diffusion_term(psi, k.f(r2.sqrt()), vol.get(j));
                    });
                }
                DensityDiffusion::Antuono { grad_rho } => {
                    let gi = grad_rho[i];
                    self.for_each_neighbor(i, |j, x_ij, r2| {
                        let psi = pair::psi_antuono(ri, rho[j], &gi, &grad_rho[j], &x_ij);
                        acc += pair::diffusion_term(psi, k.f(r2.sqrt()), vol.get(j));
                    });
                }
                DensityDiffusion::Fourtakas { hydro, up } => {
                    self.for_each_neighbor(i, |j, x_ij, r2| {
                        let psi = pair::psi_fourtakas(ri, rho[j], x_ij.dot(&up), &hydro);
                        acc += pair::diffusion_term(psi, k.f(r2.sqrt()), vol.get(j));
                    });
                }
            }
            *o = acc * scale;
        })
    }
}
