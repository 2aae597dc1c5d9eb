//! The pair loop: the symmetric loop, every pair once, of a force evaluation (accelerations,
//! density and mass rates) and of the density rates alone (kick–drift–kick). It is the only
//! code generic over the scheme: everything a pair needs of the particles is gathered by
//! [`PairView`], and what a pair of kinds contributes is decided in one match.

use super::integrate::Drift;
use super::symmetric::{pair_block_len, symmetric_pairs, PairSum, SymmetricScratch};
use crate::state::ParticleState;
use rayon::prelude::*;
use sph_core::{Matrix, ParticleKind, Particles, Real, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::NeighborVisitor;
use sph_schemes::{FluidScheme, PairData, PairRates, ParticleData, Transport};

/// What the pair physics reads of the particles: the state arrays and the optional
/// per-particle fields of the pre-passes (each empty unless a model uses it).
pub(crate) struct PairView<'a, T: Real, const D: usize> {
    p: &'a Particles<T, D>,
    sound: &'a [T],
    grads: &'a [(Vector<T, D>, Matrix<T, D>)],
    wall_vel: &'a [Vector<T, D>],
    corr: &'a [Matrix<T, D>],
    /// v0 of fluid particles: the integrators' drift velocity.
    drift: Drift<'a, T, D>,
}

/// Split the state into the pair loop's view and its rate arrays (acc, drho, dmass).
#[allow(clippy::type_complexity)]
fn split<T: Real, const D: usize>(
    s: &mut ParticleState<T, D>,
    transport: Transport,
    drift_scale: T,
) -> (
    PairView<'_, T, D>,
    (&mut [Vector<T, D>], &mut [T], &mut [T]),
) {
    let ParticleState {
        particles,
        sound,
        grads,
        shift_dv,
        wall_vel,
        corr,
        acc,
        drho,
        dmass,
        ..
    } = s;
    (
        PairView {
            p: particles,
            sound,
            grads,
            wall_vel,
            corr,
            drift: Drift::new(transport, shift_dv, drift_scale),
        },
        (acc, drho, dmass),
    )
}

impl<T: Real, const D: usize> PairView<'_, T, D> {
    /// Particle `i` as the pair physics sees it.
    #[inline(always)]
    fn get(&self, i: usize) -> ParticleData<T, D> {
        let (s, p) = (self, self.p);
        let vel = p.vel[i];
        let fluid = p.kind[i] == ParticleKind::Fluid;
        let wall = p.kind[i] == ParticleKind::Boundary;
        // a wall's or buffer particle's v0 is its velocity; Eulerian fluid does not move
        let v0 = if fluid {
            s.drift.velocity(i, &vel).unwrap_or_else(Vector::zeros)
        } else {
            vel
        };
        let (grad_rho, grad_vel) = s
            .grads
            .get(i)
            .copied()
            .unwrap_or((Vector::zeros(), Matrix::zeros()));
        ParticleData {
            vel: if wall {
                s.wall_vel.get(i).copied().unwrap_or(vel)
            } else {
                vel
            },
            rho: p.rho[i],
            p: p.pressure[i],
            mass: p.mass[i],
            c: s.sound[i],
            grad_rho,
            grad_vel,
            v0,
            normal: p.normal[i],
        }
    }

    /// The pair data of (i, j), with the kernel gradient of [`pair_gradient`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn pair(
        &self,
        i: usize,
        j: usize,
        x_ij: Vector<T, D>,
        r2: T,
        f: T,
        up: &Vector<T, D>,
        fluid: (bool, bool),
    ) -> PairData<T, D> {
        PairData {
            x_ij,
            r2,
            f,
            z_ij: x_ij.dot(up),
            grad: pair_gradient(self.corr, i, j, fluid.0, fluid.1, x_ij * (-f)),
        }
    }
}

/// ∇̃_iW_ij of the pair (i, j) ([`PairData::grad`]) from the plain gradient `grad` = ∇_iW_ij
/// and the per-particle kernel corrections `corr` ([`KernelCorrection`](crate::KernelCorrection)):
/// `grad` itself when `corr` is empty (no correction), ½(L_i + L_j) ∇_iW_ij for two fluid
/// particles, and the fluid particle's L for a fluid–wall pair. Exactly antisymmetric:
/// swapping i and j with −`grad` negates the result, so the symmetric loop still conserves
/// momentum.
#[inline(always)]
pub(crate) fn pair_gradient<T: Real, const D: usize>(
    corr: &[Matrix<T, D>],
    i: usize,
    j: usize,
    fluid_i: bool,
    fluid_j: bool,
    grad: Vector<T, D>,
) -> Vector<T, D> {
    if corr.is_empty() {
        return grad;
    }
    match (fluid_i, fluid_j) {
        (true, true) => (corr[i] * grad + corr[j] * grad) * T::lit(0.5),
        (true, false) => corr[i] * grad,
        (false, true) => corr[j] * grad,
        (false, false) => grad,
    }
}

/// What the symmetric pair loop computes ([`pair_rates`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PairRatesOf {
    /// A force evaluation: accelerations, density and mass rates, the largest |μ_ij|.
    Forces,
    /// The density and mass rates alone (the density drift of kick–drift–kick).
    Density,
}

/// What the symmetric pair loop reads besides the state ([`pair_rates`]).
pub(crate) struct PairInputs<'a, T: Real, const D: usize, K: Kernel, S, N> {
    pub nb: &'a N,
    pub kernel: &'a ScaledKernel<K, T, D>,
    pub scheme: &'a S,
    /// The unit vector up (the hydrostatic terms' z_ij).
    pub up: Vector<T, D>,
    /// Whether wall densities evolve (DBC).
    pub walls_evolve: bool,
    /// The scale of the shifted transport velocity ([`Drift`]).
    pub drift_scale: T,
    /// The particles this rank owns (the halo follows them).
    pub owned: usize,
}

/// A particle's rates as the pair loop sums them ([`symmetric_pairs`]): Dv/Dt, Dρ/Dt and
/// dm/dt (the largest |μ_ij| is the loop's per-block maximum, not a per-particle sum).
#[derive(Clone, Copy, Debug)]
pub(crate) struct RateSums<T: Real, const D: usize> {
    acc: Vector<T, D>,
    drho: T,
    dmass: T,
}

impl<T: Real, const D: usize> Default for RateSums<T, D> {
    fn default() -> Self {
        Self {
            acc: Vector::zeros(),
            drho: T::zero(),
            dmass: T::zero(),
        }
    }
}

impl<T: Real, const D: usize> PairSum for RateSums<T, D> {
    #[inline(always)]
    fn merge(&mut self, o: &Self) {
        self.acc += o.acc;
        self.drho += o.drho;
        self.dmass += o.dmass;
    }
}

/// `FORCES = true`: the rates of a force evaluation into `s.acc`, `s.drho`, `s.dmass` (gravity
/// not yet added); returns the largest |μ_ij| for the time step. `drift_scale` is the scale of the
/// shifted transport velocity (see [`Drift`]). `rates` and `scratch` are the loop's buffers,
/// kept between calls.
///
/// Every pair is evaluated once, from its lower index, and both particles receive their share
/// (Newton's third law by construction), through the symmetric loop ([`symmetric_pairs`]),
/// whose partition makes the rates the same bits for any thread count.
///
/// The kinds: fluid–fluid pairs take the scheme's fluid term both ways; a buffer particle acts
/// on the fluid as a fluid neighbour (its own state is imposed by its open boundary); a
/// fluid–wall pair takes the scheme's wall term for the fluid and, when `walls_evolve` (DBC),
/// the wall's density rate. A wall particle still owns its pairs with later fluid particles
/// even when wall densities do not evolve (mDBC), since they give the fluid its wall term.
///
/// `FORCES = false`: the density (and mass) rates alone, into `s.drho` and `s.dmass`, with
/// `s.acc` left as it is and the returned maximum zero: the density drift of the
/// kick–drift–kick integrator, which drifts ρ with the half-step velocity. Same pairs and
/// kinds, every pair once (as a one-sided loop over each particle's neighbours it took more
/// time than the whole force evaluation: 43 % against 40 % of an R-SPH dam break); the
/// accelerations it does not accumulate are not computed where the compiler sees them unused.
pub(crate) fn pair_rates<T, const D: usize, K, S, N, const FORCES: bool>(
    inputs: &PairInputs<'_, T, D, K, S, N>,
    s: &mut ParticleState<T, D>,
    rates: &mut Vec<RateSums<T, D>>,
    scratch: &mut SymmetricScratch<RateSums<T, D>>,
) -> T
where
    T: Real,
    K: Kernel,
    S: FluidScheme<T, D>,
    N: NeighborVisitor<T, D>,
{
    let PairInputs {
        nb,
        kernel,
        scheme,
        up,
        walls_evolve,
        drift_scale,
        owned,
    } = *inputs;
    let n = s.len();
    let (view, (acc_out, drho_out, dmass_out)) = split(s, scheme.transport(), drift_scale);
    let kind = &view.p.kind;
    let zero = RateSums::default();
    let block_len = pair_block_len(n);
    let outs = acc_out
        .par_chunks_mut(block_len)
        .zip(drho_out.par_chunks_mut(block_len))
        .zip(dmass_out.par_chunks_mut(block_len));
    let mu = symmetric_pairs(
        nb,
        &view.p.pos,
        owned,
        rates,
        scratch,
        zero,
        |_| zero,
        |i| (i, kind[i] == ParticleKind::Fluid, view.get(i)),
        |&(i, fluid_i, ref pi), j, x_ij, r2, sum_i, sum_j| {
            let fluid_j = kind[j] == ParticleKind::Fluid;
            if !fluid_i && !fluid_j {
                return T::zero();
            }
            let f = kernel.f(r2.sqrt());
            let pair = view.pair(i, j, x_ij, r2, f, &up, (fluid_i, fluid_j));
            let pj = view.get(j);
            let back = || pair.reversed();
            use ParticleKind::{Boundary, Buffer, Fluid};
            let (ri, rj) = match (kind[i], kind[j]) {
                (Fluid, Fluid) => scheme.fluid_pair_both(pi, &pj, &pair),
                (Fluid, Buffer) => (
                    scheme.fluid_pair_both(pi, &pj, &pair).0,
                    PairRates::default(),
                ),
                (Buffer, Fluid) => (
                    PairRates::default(),
                    scheme.fluid_pair_both(pi, &pj, &pair).1,
                ),
                (Fluid, _) => {
                    let ri = scheme.wall_pair(pi, &pj, &pair);
                    let dj = if walls_evolve {
                        scheme.wall_density_rate(&pj, pi, &back())
                    } else {
                        T::zero()
                    };
                    (
                        ri,
                        PairRates {
                            drho: dj,
                            ..PairRates::default()
                        },
                    )
                }
                (Boundary, _) => {
                    let rj = scheme.wall_pair(&pj, pi, &back());
                    let di = if walls_evolve {
                        scheme.wall_density_rate(pi, &pj, &pair)
                    } else {
                        T::zero()
                    };
                    (
                        PairRates {
                            drho: di,
                            mu: rj.mu,
                            ..PairRates::default()
                        },
                        rj,
                    )
                }
                (Buffer, _) => return T::zero(),
            };
            if FORCES {
                sum_i.acc += ri.acc;
                sum_j.acc += rj.acc;
            }
            sum_i.drho += ri.drho;
            sum_j.drho += rj.drho;
            if S::EVOLVES_MASS {
                sum_i.dmass += ri.dmass;
                sum_j.dmass += rj.dmass;
            }
            if FORCES {
                ri.mu
            } else {
                T::zero()
            }
        },
        outs,
        |_, sums, ((acc, drho), dmass)| {
            for (k, r) in sums.iter().enumerate() {
                if FORCES {
                    acc[k] = r.acc;
                }
                drho[k] = r.drho;
                dmass[k] = r.dmass;
            }
        },
    );
    mu
}

#[cfg(test)]
mod tests {
    use super::*;

    type V2 = Vector<f64, 2>;

    /// The pair gradient is exactly antisymmetric (i ↔ j with −∇W negates it), which is what
    /// lets the symmetric pair loop conserve momentum with the correction on; without
    /// corrections it is the plain gradient, bit for bit.
    #[test]
    fn pair_gradient_is_antisymmetric_and_plain_without_corrections() {
        let corr = [
            Matrix::<f64, 2>::new(1.7, 0.2, -0.1, 0.9),
            Matrix::<f64, 2>::new(1.1, -0.3, 0.05, 2.2),
        ];
        let g = V2::new(0.37, -1.3);
        for (fi, fj) in [(true, true), (true, false), (false, true)] {
            let ij = pair_gradient(&corr, 0, 1, fi, fj, g);
            let ji = pair_gradient(&corr, 1, 0, fj, fi, -g);
            assert_eq!(ij, -ji, "fluid {fi}, {fj}");
            assert_ne!(ij, g, "the correction acts");
        }
        // a fluid–wall pair uses the fluid particle's L
        assert_eq!(pair_gradient(&corr, 0, 1, true, false, g), corr[0] * g);
        assert_eq!(pair_gradient(&[], 0, 1, true, true, g), g);
    }
}
