//! The support pass: the sums over each fluid particle's support that the models ask for
//! ([`SupportSums`]), computed in one neighbour pass per evaluation, and what is derived from
//! them: the kernel correction L_i, the renormalised ∇ρ and ∇v, and the shifting velocity of
//! the shifted transport.

use super::each_particle;
use super::symmetric::{no_outputs, symmetric_pairs, PairSum, SymmetricScratch};
use crate::KernelCorrection;
use rayon::iter::Either;
use rayon::prelude::*;
use sph_core::{Matrix, ParticleKind, Particles, Real, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::NeighborVisitor;
use sph_operators::{
    RenormalizationConfig, SupportPair, SupportRequest, SupportSums, SurfaceShifting,
};
use sph_schemes::Gradients;

/// What the models of a run ask of the support pass.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SupportModels<T> {
    /// The kernel correction of the pair terms (lecture, "kernel corrections").
    pub correction: KernelCorrection,
    /// The renormalised gradients of the scheme ([`FluidScheme::gradients`](sph_schemes::FluidScheme::gradients)).
    pub gradients: Gradients,
    /// The shifted transport velocity's δv_i = −A h U ∇C_i: `Some(A h U)`.
    pub shift_scale: Option<T>,
    /// What the shifted transport does at a truncated support ([`SurfaceShifting`]).
    pub surface: SurfaceShifting,
    /// The transport-velocity formulation's background pressure p_b: `shift_dv` is then the
    /// acceleration ã_i = −(p_b/m_i) Σ_j (V_i² + V_j²) ∇_iW_ij
    /// ([`SupportSums::background_pressure_acceleration`](sph_operators::SupportSums::background_pressure_acceleration))
    /// instead of the Fickian velocity.
    pub background_pressure: Option<T>,
    /// The pressure offset of Basa, Quinlan & Lastiwka 2009
    /// ([`SupportSums::pressure_offset_acceleration`]).
    pub pressure_offset: bool,
}

impl<T> SupportModels<T> {
    fn request(&self) -> SupportRequest {
        SupportRequest {
            // MLS needs γ_i too, to skip truncated supports (`kernel_correction`)
            shepard: self.correction != KernelCorrection::None
                || self.shift_scale.is_some()
                || self.background_pressure.is_some()
                || self.pressure_offset,
            moment: self.correction == KernelCorrection::Mls
                || (self.shift_scale.is_some() && self.surface == SurfaceShifting::Tangential),
            density_gradient: self.gradients.density,
            velocity_gradient: self.gradients.velocity,
            background_pressure: self.background_pressure.is_some() || self.pressure_offset,
            mean_pressure: self.pressure_offset,
        }
    }
}

/// The support sums of a pass ([`symmetric_pairs`]).
impl<T: Real, const D: usize> PairSum for SupportSums<T, D> {
    #[inline(always)]
    fn merge(&mut self, o: &Self) {
        SupportSums::merge(self, o);
    }
}

/// The sums of `request` over the support of every fluid particle ([`SupportSums`]) into
/// `sums`: all neighbours (fluid, buffer, wall), volumes m_j/ρ_j, the self term V_i W(0) in the
/// Shepard sum and p_i in the mean pressure. Each pair is visited once ([`symmetric_pairs`])
/// and gives i its share (V_j, ∇_iW_ij, x_ij, ρ_j − ρ_i, v_j − v_i) and j the mirrored one
/// (V_i, ∇_jW_ji = −∇_iW_ij, x_ji = −x_ij, ...); a pair of two non-fluid particles is skipped.
/// The entries of the halo and of non-fluid particles are not sums of a whole support.
#[allow(clippy::too_many_arguments)]
pub(crate) fn support_sums<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    nb: &N,
    k: &ScaledKernel<K, T, D>,
    p: &Particles<T, D>,
    owned: usize,
    request: SupportRequest,
    sums: &mut Vec<SupportSums<T, D>>,
    scratch: &mut SymmetricScratch<SupportSums<T, D>>,
) {
    let (pos, vel, rho, mass, kind, pressure) =
        (&p.pos, &p.vel, &p.rho, &p.mass, &p.kind, &p.pressure);
    let w0 = k.w(T::zero());
    symmetric_pairs(
        nb,
        pos,
        owned,
        sums,
        scratch,
        SupportSums::new(request, T::zero()),
        |i| {
            let mut s = SupportSums::new(request, mass[i] / rho[i] * w0);
            s.add_pressure(pressure[i]);
            s
        },
        |i| {
            let k = kind[i];
            (
                i,
                k == ParticleKind::Fluid,
                k == ParticleKind::Boundary,
                mass[i] / rho[i],
            )
        },
        |&(i, fluid_i, wall_i, vol_i), j, x_ij, r2, sum_i, sum_j| {
            let fluid_j = kind[j] == ParticleKind::Fluid;
            if !fluid_i && !fluid_j {
                return T::zero();
            }
            let r = r2.sqrt();
            let pair = SupportPair {
                w: k.w(r),
                grad: x_ij * (-k.f(r)),
                x_ij,
                vol: [vol_i, mass[j] / rho[j]],
                wall: [wall_i, kind[j] == ParticleKind::Boundary],
                pressure: [pressure[i], pressure[j]],
                rho_ji: rho[j] - rho[i],
                vel_ji: vel[j] - vel[i],
            };
            SupportSums::add_pair(fluid_i.then_some(sum_i), fluid_j.then_some(sum_j), &pair);
            T::zero()
        },
        no_outputs(p.len()),
        |_, _, ()| {},
    );
}

/// An optional per-particle output: the array's entries, or nothing for an empty array.
fn optional<X: Send>(v: &mut [X], n: usize) -> impl IndexedParallelIterator<Item = Option<&mut X>> {
    if v.is_empty() {
        Either::Left(rayon::iter::repeat_n((), n).map(|()| None))
    } else {
        Either::Right(v.par_iter_mut().map(Some))
    }
}

/// Fill the per-particle fields `models` ask for from the support sums of the `owned` first
/// particles ([`support_sums`]; the halo's entries are its owners' to compute): `corr` (L_i;
/// the identity for non-fluid particles), `grads` (⟨∇ρ⟩^L, ⟨∇v⟩^L; zero for non-fluid), `shift_dv` (−A h U ∇C_i, or
/// the background-pressure acceleration of the transport-velocity formulation) and
/// `offset_acc` (the pressure offset's acceleration); the last two zero at a truncated
/// support and for non-fluid. Arrays of fields nobody asks for stay as they
/// are (empty); nothing runs when no field is asked for.
#[allow(clippy::too_many_arguments)]
pub(crate) fn support_pass<T: Real, const D: usize, K: Kernel, N: NeighborVisitor<T, D>>(
    nb: &N,
    k: &ScaledKernel<K, T, D>,
    p: &Particles<T, D>,
    owned: usize,
    models: &SupportModels<T>,
    buffers: (
        &mut Vec<SupportSums<T, D>>,
        &mut SymmetricScratch<SupportSums<T, D>>,
    ),
    corr: &mut Vec<Matrix<T, D>>,
    grads: &mut Vec<(Vector<T, D>, Matrix<T, D>)>,
    shift_dv: &mut Vec<Vector<T, D>>,
    offset_acc: &mut Vec<Vector<T, D>>,
) {
    let request = models.request();
    if !request.any() {
        return;
    }
    let n = p.len();
    let correction = models.correction;
    let want_grads = models.gradients.density || models.gradients.velocity;
    if correction != KernelCorrection::None {
        corr.resize(n, Matrix::identity());
    }
    if want_grads {
        grads.resize(n, (Vector::zeros(), Matrix::zeros()));
    }
    if models.shift_scale.is_some() || models.background_pressure.is_some() {
        shift_dv.resize(n, Vector::zeros());
    }
    if models.pressure_offset {
        offset_acc.resize(n, Vector::zeros());
    }
    let scale = models.shift_scale.unwrap_or_else(T::zero);
    let cfg = RenormalizationConfig::default();
    let (sums, scratch) = buffers;
    support_sums(nb, k, p, owned, request, sums, scratch);
    let sums = &sums[..];
    let kind = &p.kind;
    let outs = optional(corr, n)
        .zip(optional(grads, n))
        .zip(optional(shift_dv, n))
        .zip(optional(offset_acc, n));
    each_particle(outs, |i, (((corr, grads), dv), offset)| {
        // the halo's fields come from its owners (the sums of its support are not whole here)
        let fluid = kind[i] == ParticleKind::Fluid && i < owned;
        let sums = fluid.then_some(&sums[i]);
        if let Some(c) = corr {
            *c = sums.map_or_else(Matrix::identity, |s| kernel_correction(s, correction, &cfg));
        }
        if let Some(g) = grads {
            *g = sums.map_or((Vector::zeros(), Matrix::zeros()), |s| {
                s.renormalized_gradients(&cfg)
            });
        }
        if let Some(dv) = dv {
            *dv = sums
                .and_then(|s| match models.background_pressure {
                    Some(p_b) => {
                        let m = p.mass[i];
                        s.background_pressure_acceleration(p_b, m, m / p.rho[i])
                    }
                    None => s.fickian_shift_at(scale, models.surface, &cfg),
                })
                .unwrap_or_else(Vector::zeros);
        }
        if let Some(a) = offset {
            *a = sums
                .and_then(|s| {
                    let m = p.mass[i];
                    s.pressure_offset_acceleration(m, m / p.rho[i])
                })
                .unwrap_or_else(Vector::zeros);
        }
    });
}

/// The kernel correction L_i of a fluid particle from its support sums (lecture, "kernel
/// corrections"): the identity, Shepard's I/γ_i, or MLS's M_i⁻¹ where the support is full.
/// Where it is truncated (γ_i < [`TRUNCATED_SUPPORT`](sph_operators::TRUNCATED_SUPPORT): the
/// free surface, splashes) M_i is near-singular in the missing direction and M_i⁻¹ amplifies
/// the gradient there, which tore the a/20 dam break apart at t ≈ 0.78 s (the density of a
/// splash particle fell to 120): those particles keep the plain gradient.
#[inline(always)]
fn kernel_correction<T: Real, const D: usize>(
    s: &SupportSums<T, D>,
    mode: KernelCorrection,
    cfg: &RenormalizationConfig<T>,
) -> Matrix<T, D> {
    match mode {
        KernelCorrection::None => Matrix::identity(),
        KernelCorrection::Shepard => s.shepard_correction(),
        KernelCorrection::Mls if s.truncated() => Matrix::identity(),
        KernelCorrection::Mls => s.mls_correction(cfg),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_kernels::WendlandC2;

    /// L_i of `mode` from the sums, as [`support_pass`] takes it.
    fn correction(s: &SupportSums<f64, 2>, mode: KernelCorrection) -> Matrix<f64, 2> {
        kernel_correction(s, mode, &RenormalizationConfig::default())
    }

    type V2 = Vector<f64, 2>;

    /// A square lattice of spacing `dp` filling y ≤ 0 (a flat free surface at the top row),
    /// wide and deep enough that the particles checked below see only the surface truncation.
    fn half_plane(dp: f64) -> Vec<V2> {
        let mut x = Vec::new();
        for i in -8..=8 {
            for j in -8..=0 {
                x.push(V2::new(i as f64 * dp, j as f64 * dp));
            }
        }
        x
    }

    /// The support sums of the particle at `xi` over the lattice `pos` with uniform volume `vol`.
    fn sums_at(
        k: &ScaledKernel<WendlandC2, f64, 2>,
        pos: &[V2],
        xi: V2,
        vol: f64,
    ) -> SupportSums<f64, 2> {
        let request = SupportRequest {
            shepard: true,
            moment: true,
            ..Default::default()
        };
        let mut s = SupportSums::new(request, vol * k.w(0.0));
        for xj in pos {
            let x_ij = xi - xj;
            let r = x_ij.norm();
            if r > 0.0 && r < k.radius() {
                let zero = V2::zeros();
                s.add(vol, k.w(r), &(x_ij * (-k.f(r))), &x_ij, false, 0.0, &zero);
            }
        }
        s
    }

    /// Σ_j V (f_j − f_i) L ∇_iW_ij for a field `f`.
    fn gradient_sum(
        k: &ScaledKernel<WendlandC2, f64, 2>,
        pos: &[V2],
        xi: V2,
        vol: f64,
        l: &Matrix<f64, 2>,
        f: impl Fn(&V2) -> f64,
    ) -> V2 {
        let mut g = V2::zeros();
        for xj in pos {
            let x_ij = xi - xj;
            let r = x_ij.norm();
            if r > 0.0 && r < k.radius() {
                g += l * (x_ij * (-k.f(r))) * ((f(xj) - f(&xi)) * vol);
            }
        }
        g
    }

    /// MLS (lecture, "SPH - Boundary conditions - kernel corrections"): for a linear field
    /// f = a + b·x, Σ_j V_j (f_j − f_i) ∇_iW_ij = M_i b exactly, M_i the moment matrix, so
    /// L_i = M_i⁻¹ returns b up to round-off, whatever the support: ~30 terms of size |b| dp F V
    /// times cond(M) ≲ 10 at a flat surface give errors of order 1e-14 |b|, bounded by 1e-12.
    /// Uncorrected, the surface row misses the upper half of its support: M_yy ≈ ½, the normal
    /// gradient is about half the true one (anything beyond 10 % would already show the
    /// truncation). The solver nevertheless applies M_i⁻¹ only over a full support
    /// ([`kernel_correction`]): checked at the end.
    #[test]
    fn mls_correction_reproduces_linear_gradients_at_a_free_surface() {
        let dp = 0.1;
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3 * dp);
        let pos = half_plane(dp);
        let vol = dp * dp;
        let b = V2::new(2.0, -5.0);
        let f = |x: &V2| 3.0 + b.dot(x);
        let surface = V2::zeros();
        let sums = sums_at(&k, &pos, surface, vol);
        let l = sums.mls_correction(&RenormalizationConfig::default());
        let corrected = gradient_sum(&k, &pos, surface, vol, &l, f);
        assert!(
            (corrected - b).norm() <= 1e-12 * b.norm(),
            "MLS-corrected gradient {corrected:?}, exact {b:?}"
        );
        let plain = gradient_sum(&k, &pos, surface, vol, &Matrix::identity(), f);
        let err = (plain - b).norm() / b.norm();
        eprintln!("surface row: uncorrected linear gradient off by {err:.3} (relative)");
        assert!(err > 0.1, "uncorrected surface gradient off by only {err}");
        // one row deeper the support is complete to within the kernel's reach (2h = 2.6 dp):
        // the correction is then only the lattice quadrature error (≈ 2.6 % for Wendland C2 at
        // h = 1.3 dp, docs/operators.md), and still exact for the linear field
        let deep = V2::new(0.0, -4.0 * dp);
        let l_deep = correction(&sums_at(&k, &pos, deep, vol), KernelCorrection::Mls);
        assert!((l_deep - Matrix::identity()).norm() < 0.05, "L = {l_deep}");
        let g_deep = gradient_sum(&k, &pos, deep, vol, &l_deep, f);
        assert!((g_deep - b).norm() <= 1e-12 * b.norm());
        // the solver applies M_i⁻¹ only over a full support: the surface row (γ < 0.95, half
        // its support empty) keeps the plain gradient, the deep particle takes the correction
        assert!(sums.truncated());
        assert_eq!(
            correction(&sums, KernelCorrection::Mls),
            Matrix::<f64, 2>::identity()
        );
        assert_eq!(
            l_deep,
            sums_at(&k, &pos, deep, vol).mls_correction(&RenormalizationConfig::default())
        );
        // no correction is the identity
        assert_eq!(
            correction(&sums, KernelCorrection::None),
            Matrix::<f64, 2>::identity()
        );
    }

    /// Shepard: L_i = I/γ_i with γ_i = Σ_j V_j W_ij, self term included (sum recomputed here
    /// term by term; the two agree to the round-off of ~30 positive terms, 1e-14 relative).
    /// At the surface row γ is well below 1 (about half the support is empty); in the bulk it
    /// is the full lattice sum.
    #[test]
    fn shepard_factor_is_the_inverse_shepard_sum() {
        let dp = 0.1;
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3 * dp);
        let pos = half_plane(dp);
        let vol = dp * dp;
        for (xi, truncated) in [(V2::zeros(), true), (V2::new(0.1, -0.4), false)] {
            let gamma: f64 = pos
                .iter()
                .map(|xj| (xi - xj).norm())
                .filter(|&r| r < k.radius())
                .map(|r| vol * k.w(r))
                .sum();
            let l = correction(&sums_at(&k, &pos, xi, vol), KernelCorrection::Shepard);
            let expect = Matrix::<f64, 2>::identity() / gamma;
            assert!(
                (l - expect).norm() <= 1e-14 * expect.norm(),
                "{l} vs {expect}"
            );
            eprintln!("γ = {gamma:.4} at {xi:?}");
            if truncated {
                assert!(gamma < 0.9, "surface γ = {gamma}");
            } else {
                // complete support: γ is the infinite-lattice sum Σ_k V W(|k| dp), self term
                // included (1.0105 for Wendland C2 at h = 1.3 dp: the lattice quadrature error
                // that the summation density's κ removes; without the self term it would be
                // lower by V W(0) ≈ 0.3)
                let lattice: f64 = (-4..=4)
                    .flat_map(|a| (-4..=4).map(move |b| V2::new(a as f64, b as f64) * dp))
                    .map(|x| vol * k.w(x.norm()))
                    .sum();
                assert!(
                    (gamma - lattice).abs() <= 1e-14,
                    "bulk γ = {gamma}, lattice {lattice}"
                );
            }
        }
    }
}
