//! Densities and pressures: the equation of state and summation density.

use super::symmetric::{pair_block_len, symmetric_pairs, PairSum, SymmetricScratch};
use rayon::prelude::*;
use sph_core::{ParticleKind, Particles, Real};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::NeighborVisitor;
use sph_schemes::EquationOfState;

/// p_i = p(ρ_i) and c_i = c(ρ_i) by the equation of state, for every particle.
pub(crate) fn update_pressure<T: Real, const D: usize, E: EquationOfState<T>>(
    p: &mut Particles<T, D>,
    sound: &mut [T],
    eos: &E,
) {
    p.pressure
        .par_iter_mut()
        .zip(sound.par_iter_mut())
        .zip(p.rho.par_iter())
        .with_min_len(super::UPDATE_TASK)
        .for_each(|((pr, c), &rho)| {
            *pr = eos.pressure(rho);
            *c = eos.sound_speed(rho);
        });
}

/// What summation density sums over a fluid particle's support: Σ_j m_j W_ij and the Shepard
/// sum Σ_j V_j W_ij, self terms included.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct DensitySums<T> {
    mass: T,
    shepard: T,
}

impl<T: Real> PairSum for DensitySums<T> {
    #[inline(always)]
    fn merge(&mut self, o: &Self) {
        self.mass += o.mass;
        self.shepard += o.shepard;
    }
}

/// Summation density for fluid particles (self term included), free-surface form:
/// ρ_i = κ Σ_j m_j W_ij, where κ = ρ0 / (m Σ_k W(|k| dp)) over the infinite square lattice at
/// the initial spacing dp = (m/ρ0)^{1/D} ([`lattice_kappa`]). κ removes the lattice-sum error of
/// the kernel (O(0.1–1 %) at h/dp ≈ 1.3, which the Tait law would turn into a pressure offset of
/// order c0² Δρ, larger than the hydrostatic pressure of a dam break). A particle whose support
/// is truncated by a free surface (Shepard sum Σ_j V_j W_ij below `surface_shepard`) takes
/// max(ρ_i, ρ0): its missing neighbours would otherwise read as tension and glue the surface
/// together. Other particles keep their density. `out` receives the new densities of the
/// `owned` first particles (the halo's, its owners' to compute, are its own); each pair is
/// visited once ([`symmetric_pairs`]), `buffers` kept between calls.
#[allow(clippy::too_many_arguments)]
pub(crate) fn summation_density<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    nb: &N,
    k: &ScaledKernel<K, T, D>,
    p: &Particles<T, D>,
    owned: usize,
    kappa: T,
    surface_shepard: T,
    rho0: T,
    out: &mut Vec<T>,
    buffers: (
        &mut Vec<DensitySums<T>>,
        &mut SymmetricScratch<DensitySums<T>>,
    ),
) {
    let w0 = k.w(T::zero());
    let (pos, mass, rho, kind) = (&p.pos, &p.mass, &p.rho, &p.kind);
    let (sums, scratch) = buffers;
    let zero = DensitySums {
        mass: T::zero(),
        shepard: T::zero(),
    };
    out.resize(p.len(), T::zero());
    let outs = out.par_chunks_mut(pair_block_len(p.len()));
    symmetric_pairs(
        nb,
        pos,
        owned,
        sums,
        scratch,
        zero,
        |i| DensitySums {
            mass: mass[i] * w0,
            shepard: mass[i] / rho[i] * w0,
        },
        |i| (kind[i] == ParticleKind::Fluid, mass[i], mass[i] / rho[i]),
        |&(fluid_i, m_i, vol_i), j, _, r2, sum_i, sum_j| {
            let fluid_j = kind[j] == ParticleKind::Fluid;
            if !fluid_i && !fluid_j {
                return T::zero();
            }
            let w = k.w(r2.sqrt());
            if fluid_i {
                sum_i.mass += mass[j] * w;
                sum_i.shepard += mass[j] / rho[j] * w;
            }
            if fluid_j {
                sum_j.mass += m_i * w;
                sum_j.shepard += vol_i * w;
            }
            T::zero()
        },
        outs,
        |first, sums, out| {
            for (k, (o, s)) in out.iter_mut().zip(sums).enumerate() {
                let i = first + k;
                *o = if kind[i] != ParticleKind::Fluid || i >= owned {
                    rho[i]
                } else if s.shepard < surface_shepard {
                    (kappa * s.mass).max(rho0)
                } else {
                    kappa * s.mass
                };
            }
        },
    );
}

/// κ of [`summation_density`] for fluid particles of mass `m` (1 without fluid): the lattice
/// of spacing dp = (m/ρ0)^{1/D} summed with the kernel.
pub(crate) fn lattice_kappa<T: Real, const D: usize, K: Kernel>(
    k: &ScaledKernel<K, T, D>,
    m: Option<T>,
    rho0: T,
) -> T {
    let Some(m) = m else {
        return T::one();
    };
    let dp = (m / rho0).powf(T::one() / T::lit(D as f64));
    let reach = (k.radius() / dp).ceil().to_f64() as i64;
    let mut sum = T::zero();
    let mut idx = [-reach; D];
    loop {
        let r2 = idx
            .iter()
            .map(|&c| T::lit(c as f64) * dp)
            .fold(T::zero(), |a, x| a + x * x);
        sum += k.w(r2.sqrt());
        let mut d = 0;
        while d < D {
            idx[d] += 1;
            if idx[d] <= reach {
                break;
            }
            idx[d] = -reach;
            d += 1;
        }
        if d == D {
            break;
        }
    }
    rho0 / (m * sum)
}
