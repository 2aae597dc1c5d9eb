//! The operator sums: one rayon-parallel pass over the particles per call.

use crate::{check_len, check_scalars, pair, FieldValue, Scalars};
use rayon::prelude::*;
use sph_core::{Matrix, Real, SphResult, Vector};
use sph_kernels::{Kernel, ScaledKernel};
use sph_neighbors::NeighborVisitor;

/// Minimum number of particles per rayon task.
pub(crate) const MIN_LEN: usize = 256;

/// Which member of the q-family of pressure-gradient forms (see [`pair::q_coefficient`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum QForm<T> {
    /// q = 1: Σ (f_i + f_j)/(ρ_i ρ_j) ∇_iW_ij m_j.
    One,
    /// q = 2: Σ (f_i/ρ_i² + f_j/ρ_j²) ∇_iW_ij m_j.
    Two,
    /// Any real q (uses `powf` per pair).
    General(T),
}

impl<T: Real> QForm<T> {
    /// The pair coefficient c_ij of this form.
    #[inline(always)]
    pub fn coefficient(&self, f_i: T, f_j: T, rho_i: T, rho_j: T) -> T {
        match *self {
            QForm::One => pair::q1_coefficient(f_i, f_j, rho_i, rho_j),
            QForm::Two => pair::q2_coefficient(f_i, f_j, rho_i, rho_j),
            QForm::General(q) => pair::q_coefficient(f_i, f_j, rho_i, rho_j, q),
        }
    }
}

/// The SPH operators for kernel `K`, float `T` and dimension `D` over the neighbours that a
/// [`NeighborVisitor`] `N` finds around the positions it was rebuilt for.
///
/// Holds only the kernel (with its cached h), the visitor and the positions; every method reads
/// input slices, writes a caller-provided output slice (one entry per particle) in one parallel
/// pass and allocates nothing. Length mismatches are reported as
/// [`SphError::LengthMismatch`](sph_core::SphError::LengthMismatch) before any work.
///
/// Any [`NeighborVisitor`] serves: the [`CellLinkedList`](sph_neighbors::CellLinkedList) visits
/// neighbours in place, and [`ListVisitor`](sph_neighbors::ListVisitor) turns any
/// [`NeighborSearch`](sph_neighbors::NeighborSearch) (octree, brute force, a precomputed CSR
/// list) into one. The calls are generic, so the closures are inlined.
pub struct Operators<'a, K: Kernel, T: Real, const D: usize, N: NeighborVisitor<T, D>> {
    kernel: ScaledKernel<K, T, D>,
    nbrs: &'a N,
    pos: &'a [Vector<T, D>],
}

impl<K: Kernel, T: Real, const D: usize, N: NeighborVisitor<T, D>> Clone
    for Operators<'_, K, T, D, N>
{
    fn clone(&self) -> Self {
        *self
    }
}

impl<K: Kernel, T: Real, const D: usize, N: NeighborVisitor<T, D>> Copy
    for Operators<'_, K, T, D, N>
{
}

impl<K: Kernel, T: Real, const D: usize, N: NeighborVisitor<T, D>> std::fmt::Debug
    for Operators<'_, K, T, D, N>
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Operators")
            .field("kernel", &self.kernel.kernel().name())
            .field("h", &self.kernel.h())
            .field("neighbors", &self.nbrs.name())
            .field("particles", &self.pos.len())
            .finish()
    }
}

impl<'a, K: Kernel, T: Real, const D: usize, N: NeighborVisitor<T, D>> Operators<'a, K, T, D, N> {
    /// Operators with kernel `kernel` over the visitor `nbrs`, last rebuilt
    /// ([`NeighborVisitor::rebuild`]) for the positions `pos`. The visitor's search radius must
    /// be at least the kernel support radius κh (a larger one only costs time: W and ∇W vanish
    /// beyond κh). Panics if the visitor knows its particle count and it differs from
    /// `pos.len()` (a programming error: it was rebuilt for other positions).
    pub fn new(kernel: ScaledKernel<K, T, D>, nbrs: &'a N, pos: &'a [Vector<T, D>]) -> Self {
        if let Some(n) = nbrs.particle_count() {
            assert_eq!(
                n,
                pos.len(),
                "the neighbour visitor was rebuilt for {n} particles but {} positions were given",
                pos.len()
            );
        }
        Self { kernel, nbrs, pos }
    }

    /// The kernel.
    pub fn kernel(&self) -> &ScaledKernel<K, T, D> {
        &self.kernel
    }

    /// The neighbour visitor.
    pub fn neighbors(&self) -> &'a N {
        self.nbrs
    }

    /// The positions.
    pub fn positions(&self) -> &'a [Vector<T, D>] {
        self.pos
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there is no particle.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Call `f(j, x_ij, |x_ij|²)` for every neighbour j ≠ i of particle `i`.
    #[inline(always)]
    pub(crate) fn for_each_neighbor<F: FnMut(usize, Vector<T, D>, T)>(&self, i: usize, f: F) {
        self.nbrs.for_each_neighbor(&self.pos[i], i, f);
    }

    /// Run `body(i, &mut out[i])` for every particle in parallel, after a length check.
    #[inline]
    pub(crate) fn each<O: Send, F>(
        &self,
        field: &'static str,
        out: &mut [O],
        body: F,
    ) -> SphResult<()>
    where
        F: Fn(usize, &mut O) + Sync + Send,
    {
        check_len(field, out.len(), self.len())?;
        each_dyn(out, &body);
        Ok(())
    }

    /// SPH interpolation ⟨f⟩_i = Σ_j f_j W_ij V_j, self term included (lecture, "how to
    /// discretize": ⟨f⟩_i = Σ f_j W(x_i − x_j, h) ΔV_j). Scalar or vector `f`.
    pub fn interpolate<V: FieldValue<T>, S: Scalars<T>>(
        &self,
        vol: S,
        f: &[V],
        out: &mut [V],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("f", f.len(), n)?;
        let k = &self.kernel;
        let w0 = k.w(T::zero());
        self.each("out", out, |i, o| {
            let mut acc = f[i] * (w0 * vol.get(i));
            self.for_each_neighbor(i, |j, _, r2| {
                acc += f[j] * (k.w(r2.sqrt()) * vol.get(j));
            });
            *o = acc;
        })
    }

    /// Shepard-normalised interpolation ⟨f⟩_i / γ_i with γ_i = Σ_j W_ij V_j (self term
    /// included; Shepard 1968). Exact for constant fields on any distribution.
    pub fn interpolate_shepard<V: FieldValue<T>, S: Scalars<T>>(
        &self,
        vol: S,
        f: &[V],
        out: &mut [V],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("f", f.len(), n)?;
        let k = &self.kernel;
        let w0 = k.w(T::zero());
        self.each("out", out, |i, o| {
            let wi = w0 * vol.get(i);
            let mut acc = f[i] * wi;
            let mut gamma = wi;
            self.for_each_neighbor(i, |j, _, r2| {
                let w = k.w(r2.sqrt()) * vol.get(j);
                acc += f[j] * w;
                gamma += w;
            });
            *o = acc * (T::one() / gamma);
        })
    }

    /// Shepard factor γ_i = Σ_j W_ij V_j, self term included (lecture, "kernel corrections":
    /// ⟨γ⟩_i; ≈ 1 with full support, < 1 near free surfaces and walls).
    pub fn shepard<S: Scalars<T>>(&self, vol: S, out: &mut [T]) -> SphResult<()> {
        check_scalars("vol", &vol, self.len())?;
        let k = &self.kernel;
        let w0 = k.w(T::zero());
        self.each("out", out, |i, o| {
            let mut g = w0 * vol.get(i);
            self.for_each_neighbor(i, |j, _, r2| {
                g += k.w(r2.sqrt()) * vol.get(j);
            });
            *o = g;
        })
    }

    /// Summation density ρ_i = Σ_j m_j W_ij, self term included (lecture, "density
    /// summation"). `mass` may be a slice or [`Uniform`](crate::Uniform).
    pub fn density_summation<S: Scalars<T>>(&self, mass: S, out: &mut [T]) -> SphResult<()> {
        self.shepard(mass, out)
    }

    /// Volume summation V_i = 1 / Σ_j W_ij, self term included (lecture, "density summation":
    /// V_i = 1/Σ W(x_i − x_j, h), then ρ_i = m_i/V_i).
    pub fn volume_summation(&self, out: &mut [T]) -> SphResult<()> {
        let k = &self.kernel;
        let w0 = k.w(T::zero());
        self.each("out", out, |i, o| {
            let mut s = w0;
            self.for_each_neighbor(i, |_, _, r2| {
                s += k.w(r2.sqrt());
            });
            *o = T::one() / s;
        })
    }

    /// Plain gradient ⟨∇f⟩_i = Σ_j f_j ∇_iW_ij V_j (the lecture's −Σ f_j ∇W(x − x_j) ΔV_j
    /// written with ∇_i). Not zero for constant f on disordered particles or near boundaries.
    pub fn gradient_plain<S: Scalars<T>>(
        &self,
        vol: S,
        f: &[T],
        out: &mut [Vector<T, D>],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("f", f.len(), n)?;
        let k = &self.kernel;
        self.each("out", out, |i, o| {
            let mut acc = Vector::zeros();
            self.for_each_neighbor(i, |j, x_ij, r2| {
                acc += x_ij * (-k.f(r2.sqrt()) * f[j] * vol.get(j));
            });
            *o = acc;
        })
    }

    /// Difference ("symmetric") gradient ⟨∇f⟩_i = Σ_j (f_j − f_i) ∇_iW_ij V_j (lecture, "how to
    /// discretize", from ∇1 = 0). Exactly zero for constant f on any distribution.
    pub fn gradient_difference<S: Scalars<T>>(
        &self,
        vol: S,
        f: &[T],
        out: &mut [Vector<T, D>],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("f", f.len(), n)?;
        let k = &self.kernel;
        self.each("out", out, |i, o| {
            let fi = f[i];
            let mut acc = Vector::zeros();
            self.for_each_neighbor(i, |j, x_ij, r2| {
                acc += x_ij * (-k.f(r2.sqrt()) * (f[j] - fi) * vol.get(j));
            });
            *o = acc;
        })
    }

    /// Renormalised gradient ⟨∇f⟩_i^L = L_i Σ_j (f_j − f_i) ∇_iW_ij V_j with L_i from
    /// [`renormalization`](Self::renormalization) (lecture, "kernel corrections",
    /// ∇W → L(x_i)∇W). Exact for linear f wherever L_i is regular.
    pub fn gradient_renormalized<S: Scalars<T>>(
        &self,
        vol: S,
        l: &[Matrix<T, D>],
        f: &[T],
        out: &mut [Vector<T, D>],
    ) -> SphResult<()> {
        check_len("l", l.len(), self.len())?;
        self.gradient_difference(vol, f, out)?;
        out.par_iter_mut()
            .zip(l.par_iter())
            .with_min_len(MIN_LEN)
            .for_each(|(g, l)| *g = l * *g);
        Ok(())
    }

    /// Plain divergence ⟨∇·v⟩_i = Σ_j v_j·∇_iW_ij V_j.
    pub fn divergence_plain<S: Scalars<T>>(
        &self,
        vol: S,
        v: &[Vector<T, D>],
        out: &mut [T],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("v", v.len(), n)?;
        let k = &self.kernel;
        self.each("out", out, |i, o| {
            let mut acc = T::zero();
            self.for_each_neighbor(i, |j, x_ij, r2| {
                acc -= v[j].dot(&x_ij) * k.f(r2.sqrt()) * vol.get(j);
            });
            *o = acc;
        })
    }

    /// Difference divergence ⟨∇·v⟩_i = Σ_j (v_j − v_i)·∇_iW_ij V_j; zero for uniform v. With
    /// v = x it is the "divergence of position" used for free-surface detection.
    pub fn divergence_difference<S: Scalars<T>>(
        &self,
        vol: S,
        v: &[Vector<T, D>],
        out: &mut [T],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("v", v.len(), n)?;
        let k = &self.kernel;
        self.each("out", out, |i, o| {
            let vi = v[i];
            let mut acc = T::zero();
            self.for_each_neighbor(i, |j, x_ij, r2| {
                acc -= (v[j] - vi).dot(&x_ij) * k.f(r2.sqrt()) * vol.get(j);
            });
            *o = acc;
        })
    }

    /// Renormalised divergence tr(L_i Σ_j (v_j − v_i) ⊗ ∇_iW_ij V_j)… written as
    /// Σ_j (v_j − v_i)·(L_i ∇_iW_ij) V_j; exact for linear v wherever L_i is regular.
    pub fn divergence_renormalized<S: Scalars<T>>(
        &self,
        vol: S,
        l: &[Matrix<T, D>],
        v: &[Vector<T, D>],
        out: &mut [T],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("v", v.len(), n)?;
        check_len("l", l.len(), n)?;
        let k = &self.kernel;
        self.each("out", out, |i, o| {
            let vi = v[i];
            let li = l[i];
            let mut acc = T::zero();
            self.for_each_neighbor(i, |j, x_ij, r2| {
                let g = li * (x_ij * (-k.f(r2.sqrt())));
                acc += (v[j] - vi).dot(&g) * vol.get(j);
            });
            *o = acc;
        })
    }

    /// The q-form ⟨∇f/ρ⟩_{i,q} = Σ_j c_ij ∇_iW_ij m_j with c_ij from
    /// [`pair::q_coefficient`] (lecture, "how to discretize", identity for ∇f/ρ). With f = p
    /// the pressure acceleration is −⟨∇p/ρ⟩_{i,q}; its pair forces are antisymmetric for any q,
    /// so Σ_i m_i a_i = 0.
    pub fn gradient_q_form<M: Scalars<T>>(
        &self,
        q: QForm<T>,
        mass: M,
        rho: &[T],
        f: &[T],
        out: &mut [Vector<T, D>],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("mass", &mass, n)?;
        check_len("rho", rho.len(), n)?;
        check_len("f", f.len(), n)?;
        let k = &self.kernel;
        self.each("out", out, |i, o| {
            let (fi, ri) = (f[i], rho[i]);
            let mut acc = Vector::zeros();
            self.for_each_neighbor(i, |j, x_ij, r2| {
                let c = q.coefficient(fi, f[j], ri, rho[j]);
                acc += x_ij * (-k.f(r2.sqrt()) * c * mass.get(j));
            });
            *o = acc;
        })
    }

    /// Morris Laplacian ⟨∇²f⟩_i = 2 Σ_j (f_j − f_i) w_ij V_j with the regularised weight
    /// w_ij = −x_ij·∇_iW_ij/(|x_ij|² + εh²) ([`pair::morris_weight`]; lecture, "2nd order
    /// derivatives", ⟨∇²f⟩^Mo; Morris et al. 1997). `eps` is ε (0.01 is usual; 0 gives the
    /// unregularised form, which is finite here because F(0) is). Scalar or vector `f`.
    pub fn laplacian<V: FieldValue<T>, S: Scalars<T>>(
        &self,
        vol: S,
        f: &[V],
        eps: T,
        out: &mut [V],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("vol", &vol, n)?;
        check_len("f", f.len(), n)?;
        let k = &self.kernel;
        let eps_h2 = eps * k.h() * k.h();
        self.each("out", out, |i, o| {
            let fi = f[i];
            let mut acc = V::zero();
            self.for_each_neighbor(i, |j, _, r2| {
                let w = pair::morris_weight(r2, k.f(r2.sqrt()), eps_h2);
                acc += pair::laplacian_term(fi, f[j], w, vol.get(j));
            });
            *o = acc;
        })
    }

    /// Viscous acceleration of Morris, Fox & Zhu 1997:
    /// a_i = Σ_j m_j (μ_i + μ_j)/(ρ_i ρ_j) · (x_ij·∇_iW_ij)/(|x_ij|² + εh²) · v_ij
    /// ([`pair::viscous_morris_term`]); `mu` is the dynamic viscosity (slice or
    /// [`Uniform`](crate::Uniform)). Pair forces are antisymmetric, so momentum is conserved.
    pub fn viscous_morris<M: Scalars<T>, U: Scalars<T>>(
        &self,
        mass: M,
        rho: &[T],
        mu: U,
        vel: &[Vector<T, D>],
        eps: T,
        out: &mut [Vector<T, D>],
    ) -> SphResult<()> {
        let n = self.len();
        check_scalars("mass", &mass, n)?;
        check_scalars("mu", &mu, n)?;
        check_len("rho", rho.len(), n)?;
        check_len("vel", vel.len(), n)?;
        let k = &self.kernel;
        let eps_h2 = eps * k.h() * k.h();
        self.each("out", out, |i, o| {
            let (ri, mi, vi) = (rho[i], mu.get(i), vel[i]);
            let mut acc = Vector::zeros();
            self.for_each_neighbor(i, |j, _, r2| {
                let w = pair::morris_weight(r2, k.f(r2.sqrt()), eps_h2);
                acc += pair::viscous_morris_term(
                    mi,
                    mu.get(j),
                    ri,
                    rho[j],
                    mass.get(j),
                    &(vi - vel[j]),
                    w,
                );
            });
            *o = acc;
        })
    }
}

/// The parallel loop of [`Operators::each`], with the body called through `&dyn Fn` once per
/// particle (its neighbour loop stays static): rayon's scheduling code is compiled once per
/// output type rather than once per operator, kernel and neighbour search.
fn each_dyn<O: Send>(out: &mut [O], body: &(dyn Fn(usize, &mut O) + Sync)) {
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_LEN)
        .for_each(|(i, o)| body(i, o));
}
