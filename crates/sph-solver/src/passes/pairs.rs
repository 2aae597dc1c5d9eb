//! The pair loop: the symmetric loop, every pair once, of a force evaluation (accelerations,
//! density and mass rates) and of the density rates alone (kick–drift–kick). It is the only
//! code generic over the scheme: everything a pair needs of the particles is gathered by
//! [`PairView`], and what a pair of kinds contributes is decided in one match.

use super::each_block;
use super::integrate::Drift;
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

/// Particles per spill chunk of the symmetric pair loop ([`BlockScratch`]): the granularity at
/// which a block keeps the rates it owes to later particles. Small enough that a block's chunks
/// hold few particles it never touches, large enough that the chunk table stays small (one `u32`
/// per chunk per block: 4 bytes per particle over 64 blocks).
const SPILL_CHUNK: usize = 64;

/// No spill chunk ([`BlockScratch::chunk_of`]).
const NO_CHUNK: u32 = u32::MAX;

/// Per-block buffers of the symmetric pair loop: the rates a block owes to particles after it,
/// kept in dense chunks of [`SPILL_CHUNK`] particles allocated on first touch, and the block's
/// largest |μ_ij|.
///
/// A block's later neighbours lie in the cells after its own: in 2D the next rows of cells, in
/// 3D also the next plane of cells, a plane's worth of particles away in index. Chunks follow
/// the particles a block touches wherever they are, so the buffers hold about what the block
/// owes (a fixed window behind the block misses most of them in 3D).
#[derive(Clone, Debug)]
pub(crate) struct BlockScratch<T: Real, const D: usize> {
    /// The slot in the chunk buffers of each chunk of the owned particles, or [`NO_CHUNK`].
    chunk_of: Vec<u32>,
    /// The chunks this block touched, in order of first touch (slot k is `touched[k]`).
    touched: Vec<u32>,
    acc: Vec<Vector<T, D>>,
    drho: Vec<T>,
    dmass: Vec<T>,
    mu: T,
}

impl<T: Real, const D: usize> Default for BlockScratch<T, D> {
    fn default() -> Self {
        Self {
            chunk_of: Vec::new(),
            touched: Vec::new(),
            acc: Vec::new(),
            drho: Vec::new(),
            dmass: Vec::new(),
            mu: T::zero(),
        }
    }
}

impl<T: Real, const D: usize> BlockScratch<T, D> {
    /// Forget the last evaluation's chunks, for `nchunks` chunks of owned particles.
    fn reset(&mut self, nchunks: usize) {
        if self.chunk_of.len() == nchunks {
            for &c in &self.touched {
                self.chunk_of[c as usize] = NO_CHUNK;
            }
        } else {
            self.chunk_of.clear();
            self.chunk_of.resize(nchunks, NO_CHUNK);
        }
        self.touched.clear();
        self.acc.clear();
        self.drho.clear();
        self.dmass.clear();
        self.mu = T::zero();
    }

    /// The index in the chunk buffers of particle `j`, its chunk allocated (zeroed) on first
    /// touch; `forces` and `mass` say which rate buffers are in use.
    #[inline(always)]
    fn slot(&mut self, j: usize, forces: bool, mass: bool) -> usize {
        let c = j / SPILL_CHUNK;
        let mut k = self.chunk_of[c];
        if k == NO_CHUNK {
            k = self.new_chunk(c, forces, mass);
        }
        k as usize * SPILL_CHUNK + j % SPILL_CHUNK
    }

    /// Allocate (zeroed) the buffers of chunk `c`; returns its slot.
    #[cold]
    #[inline(never)]
    fn new_chunk(&mut self, c: usize, forces: bool, mass: bool) -> u32 {
        let k = self.touched.len() as u32;
        self.touched.push(c as u32);
        self.chunk_of[c] = k;
        let len = (k as usize + 1) * SPILL_CHUNK;
        if forces {
            self.acc.resize(len, Vector::zeros());
        }
        self.drho.resize(len, T::zero());
        if mass {
            self.dmass.resize(len, T::zero());
        }
        k
    }

    /// The chunk buffers' entries for chunk `c`, if this block touched it.
    #[inline]
    fn chunk(&self, c: usize) -> Option<usize> {
        match self.chunk_of.get(c) {
            Some(&k) if k != NO_CHUNK => Some(k as usize * SPILL_CHUNK),
            _ => None,
        }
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

/// Particles per block of the symmetric pair loop, for small runs ([`pair_block_len`]): small
/// enough that a run of a thousand particles still has a block per thread and some to balance
/// (at 1024 such runs had one block, a serial pair loop, and took 1.6× the wall time on 2
/// threads); a block of 128 particles is still some 4,000 pair evaluations per task.
const PAIR_BLOCK: usize = 128;

/// Most blocks of the symmetric pair loop ([`pair_block_len`]).
const MAX_PAIR_BLOCKS: usize = 64;

/// The length of the blocks the symmetric pair loop splits `n` particles into: a function of
/// the particle count alone, never of the thread count. A particle's rates are summed in an
/// order fixed by the partition (its own block's pairs in particle order, then the spill chunks
/// of the blocks before it, in block order), so a fixed partition makes the rates, and the
/// whole run, bit-identical for any number of threads. About one block per [`PAIR_BLOCK`]
/// particles, at most [`MAX_PAIR_BLOCKS`] (enough tasks for rayon to balance 16 threads), and a
/// whole number of [`SPILL_CHUNK`]s, so that no chunk straddles two blocks.
pub(crate) fn pair_block_len(n: usize) -> usize {
    let nblocks = (n / PAIR_BLOCK).clamp(1, MAX_PAIR_BLOCKS);
    n.div_ceil(nblocks).max(1).next_multiple_of(SPILL_CHUNK)
}

/// `FORCES = true`: the rates of a force evaluation into `s.acc`, `s.drho`, `s.dmass` (gravity
/// not yet added); returns the largest |μ_ij| for the time step. `drift_scale` is the scale of the
/// shifted transport velocity (see [`Drift`]).
///
/// Every pair is evaluated once, from its lower index, and both particles receive their share
/// (Newton's third law by construction). Particles are split into contiguous blocks; a block
/// owns its slice of the rate arrays and spills contributions to later particles into its own
/// chunk buffers ([`BlockScratch`]), which a second parallel pass adds to each block's slice in
/// block order, so threads never write to the same memory. The partition depends on `n` alone
/// ([`pair_block_len`]), so the result does not depend on the thread count.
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
    blocks: &mut Vec<BlockScratch<T, D>>,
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
    let (pos, kind) = (&view.p.pos, &view.p.kind);
    let block_len = pair_block_len(n);
    let nblocks = n.div_ceil(block_len);
    let nchunks = owned.div_ceil(SPILL_CHUNK);
    if blocks.len() < nblocks {
        blocks.resize_with(nblocks, BlockScratch::default);
    }
    let zero = Vector::<T, D>::zeros();
    let items = acc_out
        .par_chunks_mut(block_len)
        .zip(drho_out.par_chunks_mut(block_len))
        .zip(dmass_out.par_chunks_mut(block_len))
        .zip(blocks.par_iter_mut());
    each_block(items, |b, (((acc, drho), dmass), scratch)| {
        let start = b * block_len;
        let end = start + acc.len();
        if FORCES {
            acc.fill(zero);
        }
        drho.fill(T::zero());
        dmass.fill(T::zero());
        scratch.reset(nchunks);
        // a pair of two halo particles is its owners' (j > i, and the halo comes last)
        for i in start..end.min(owned) {
            let fluid_i = kind[i] == ParticleKind::Fluid;
            let pi = view.get(i);
            let (mut a_i, mut d_i, mut m_i, mut mu) = (zero, T::zero(), T::zero(), scratch.mu);
            nb.for_each_neighbor_after(&pos[i], i, |j, x_ij, r2| {
                let fluid_j = kind[j] == ParticleKind::Fluid;
                if !fluid_i && !fluid_j {
                    return;
                }
                let f = kernel.f(r2.sqrt());
                let pair = view.pair(i, j, x_ij, r2, f, &up, (fluid_i, fluid_j));
                let pj = view.get(j);
                let back = || pair.reversed();
                use ParticleKind::{Boundary, Buffer, Fluid};
                let (ri, rj) = match (kind[i], kind[j]) {
                    (Fluid, Fluid) => scheme.fluid_pair_both(&pi, &pj, &pair),
                    (Fluid, Buffer) => (
                        scheme.fluid_pair_both(&pi, &pj, &pair).0,
                        PairRates::default(),
                    ),
                    (Buffer, Fluid) => (
                        PairRates::default(),
                        scheme.fluid_pair_both(&pi, &pj, &pair).1,
                    ),
                    (Fluid, _) => {
                        let ri = scheme.wall_pair(&pi, &pj, &pair);
                        let dj = if walls_evolve {
                            scheme.wall_density_rate(&pj, &pi, &back())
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
                        let rj = scheme.wall_pair(&pj, &pi, &back());
                        let di = if walls_evolve {
                            scheme.wall_density_rate(&pi, &pj, &pair)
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
                    (Buffer, _) => return,
                };
                if FORCES {
                    a_i += ri.acc;
                    mu = mu.max(ri.mu);
                }
                d_i += ri.drho;
                if S::EVOLVES_MASS {
                    m_i += ri.dmass;
                }
                if j >= owned {
                    // a halo particle: its rates are its owner's
                } else if j < end {
                    if FORCES {
                        acc[j - start] += rj.acc;
                    }
                    drho[j - start] += rj.drho;
                    if S::EVOLVES_MASS {
                        dmass[j - start] += rj.dmass;
                    }
                } else {
                    let k = scratch.slot(j, FORCES, S::EVOLVES_MASS);
                    if FORCES {
                        scratch.acc[k] += rj.acc;
                    }
                    scratch.drho[k] += rj.drho;
                    if S::EVOLVES_MASS {
                        scratch.dmass[k] += rj.dmass;
                    }
                }
            });
            if FORCES {
                acc[i - start] += a_i;
            }
            drho[i - start] += d_i;
            dmass[i - start] += m_i;
            scratch.mu = mu;
        }
    });
    // Each block adds what the blocks before it owe its particles, chunk by chunk, in block
    // order (the fixed summation order that makes the rates thread-count independent).
    let sources = &blocks[..nblocks];
    let items = acc_out
        .par_chunks_mut(block_len)
        .zip(drho_out.par_chunks_mut(block_len))
        .zip(dmass_out.par_chunks_mut(block_len));
    each_block(items, |t, ((acc, drho), dmass)| {
        let start = t * block_len;
        let len = acc.len().min(owned.saturating_sub(start));
        for source in &sources[..t] {
            for (c, first) in (start..start + len).step_by(SPILL_CHUNK).enumerate() {
                let Some(k) = source.chunk(first / SPILL_CHUNK) else {
                    continue;
                };
                let m = SPILL_CHUNK.min(len - c * SPILL_CHUNK);
                let local = c * SPILL_CHUNK;
                if FORCES {
                    for (a, s) in acc[local..local + m].iter_mut().zip(&source.acc[k..k + m]) {
                        *a += *s;
                    }
                }
                for (d, s) in drho[local..local + m]
                    .iter_mut()
                    .zip(&source.drho[k..k + m])
                {
                    *d += *s;
                }
                if S::EVOLVES_MASS {
                    for (d, s) in dmass[local..local + m]
                        .iter_mut()
                        .zip(&source.dmass[k..k + m])
                    {
                        *d += *s;
                    }
                }
            }
        }
    });
    sources.iter().fold(T::zero(), |mu, s| mu.max(s.mu))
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
