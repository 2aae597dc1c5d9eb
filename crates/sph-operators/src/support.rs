//! The sums over one particle's kernel support that several corrections share: the Shepard sum,
//! the concentration gradient, the renormalisation moment matrix and the raw density and
//! velocity gradients. A solver computes them in one neighbour pass per force evaluation and
//! derives from them what its models ask for: the kernel correction L_i (Shepard or MLS), the
//! renormalised ∇ρ and ∇v of Antuono's δ-SPH and of MUSCL reconstruction, and the Fickian
//! shifting displacement.
//!
//! Walls count in the support (they fill it), but not in the gradients of the fluid fields:
//! wall densities and velocities are boundary data, not samples of the fluid's field, so the
//! moment matrix of the renormalised gradients runs over the non-wall neighbours only
//! ([`SupportSums::fluid_moment`]), and the one of the kernel correction over all of them
//! ([`SupportSums::moment`]).

use crate::pair::renormalization_moment;
use crate::{Renormalization, RenormalizationConfig};
use sph_core::{Matrix, Real, Vector};

/// Which support sums a pass needs (each is skipped, at no cost per neighbour beyond a
/// predictable branch, when not asked for).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SupportRequest {
    /// γ_i = Σ_j V_j W_ij (self term included) and ∇C_i = Σ_j V_j ∇_iW_ij, over all neighbours.
    pub shepard: bool,
    /// M_i = Σ_j V_j ∇_iW_ij ⊗ (x_j − x_i) over all neighbours (the MLS kernel correction).
    pub moment: bool,
    /// The moment matrix over non-wall neighbours, with the raw density gradient.
    pub density_gradient: bool,
    /// The moment matrix over non-wall neighbours, with the raw velocity gradient.
    pub velocity_gradient: bool,
    /// Σ_j ∇_iW_ij and Σ_j V_j² ∇_iW_ij over all neighbours: the background-pressure
    /// acceleration of the transport-velocity formulation
    /// ([`SupportSums::background_pressure_acceleration`]).
    pub background_pressure: bool,
    /// p̄_i, the mean pressure over the support (self included): the pressure offset of Basa,
    /// Quinlan & Lastiwka 2009 ([`SupportSums::pressure_offset_acceleration`]). Needs
    /// `background_pressure`'s sums.
    pub mean_pressure: bool,
}

impl SupportRequest {
    /// Whether any sum is asked for.
    pub fn any(&self) -> bool {
        self.shepard
            || self.moment
            || self.density_gradient
            || self.velocity_gradient
            || self.background_pressure
            || self.mean_pressure
    }

    fn fluid_gradients(&self) -> bool {
        self.density_gradient || self.velocity_gradient
    }
}

/// Shepard sums below this mark a truncated support (free surface, splash): Fickian shifting
/// leaves such particles where they are, or moves them along the surface alone
/// ([`SurfaceShifting`]), so that the surface is not pulled apart.
pub const TRUNCATED_SUPPORT: f64 = 0.95;

/// What Fickian shifting does where the support is truncated (γ_i < [`TRUNCATED_SUPPORT`]:
/// the free surface and the particles within about h of it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum SurfaceShifting {
    /// No shift there (Skillen et al. 2013's cut-off).
    #[default]
    None,
    /// The shift's part along the surface, −scale (I − n⊗n) ∇C_i, with the outward normal
    /// n = −L_i∇C_i/|L_i∇C_i| of the renormalised concentration gradient, L_i = M_i⁻¹ over
    /// all neighbours (Marrone et al. 2010's normal; Lind et al. 2012's free-surface
    /// correction, which Sun et al. 2017 take into δ⁺-SPH): the surface particles are
    /// regularised too, and none is pushed out of the fluid or into it. Needs M_i.
    Tangential,
}

/// One particle's Fickian shift with its Taylor correction ([`SupportSums::fickian_shift_corrected`]):
/// x_i += δx, v_i += δv, ρ_i += δρ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shift<T: Real, const D: usize> {
    /// δx_i.
    pub dx: Vector<T, D>,
    /// δv_i = ⟨∇v⟩^L_i δx_i.
    pub dv: Vector<T, D>,
    /// δρ_i = ⟨∇ρ⟩^L_i·δx_i.
    pub drho: T,
}

impl<T: Real, const D: usize> Default for Shift<T, D> {
    fn default() -> Self {
        Self {
            dx: Vector::zeros(),
            dv: Vector::zeros(),
            drho: T::zero(),
        }
    }
}

/// One pair (i, j) of a symmetric loop as [`SupportSums::add_pair`] takes it: index 0 is i,
/// 1 is j.
#[derive(Clone, Copy, Debug)]
pub struct SupportPair<T: Real, const D: usize> {
    /// W_ij.
    pub w: T,
    /// ∇_iW_ij.
    pub grad: Vector<T, D>,
    /// x_ij = x_i − x_j.
    pub x_ij: Vector<T, D>,
    /// (V_i, V_j).
    pub vol: [T; 2],
    /// Whether i, j are wall particles.
    pub wall: [bool; 2],
    /// (p_i, p_j).
    pub pressure: [T; 2],
    /// ρ_j − ρ_i.
    pub rho_ji: T,
    /// v_j − v_i.
    pub vel_ji: Vector<T, D>,
}

/// The support sums of one particle i (volumes V_j = m_j/ρ_j, ∇_iW_ij = −x_ij F(r)):
///
/// - γ_i = V_i W(0) + Σ_j V_j W_ij and ∇C_i = Σ_j V_j ∇_iW_ij (all neighbours);
/// - M_i = Σ_j V_j ∇_iW_ij ⊗ (x_j − x_i) (all neighbours; [`renormalization_moment`]);
/// - M^f_i, Σ_j (ρ_j − ρ_i) ∇_iW_ij V_j and Σ_j ∇_iW_ij ⊗ (v_j − v_i) V_j over the non-wall
///   neighbours (Antuono et al. 2010; lecture, "MLS / renormalisation");
/// - Σ_j ∇_iW_ij and Σ_j V_j² ∇_iW_ij (all neighbours; the transport-velocity formulation of
///   Adami, Hu & Adams 2013).
#[derive(Clone, Copy, Debug)]
pub struct SupportSums<T: Real, const D: usize> {
    request: SupportRequest,
    /// γ_i.
    pub shepard: T,
    /// ∇C_i.
    pub grad_c: Vector<T, D>,
    /// M_i.
    pub moment: Matrix<T, D>,
    /// M^f_i.
    pub fluid_moment: Matrix<T, D>,
    /// Σ_j (ρ_j − ρ_i) ∇_iW_ij V_j over non-wall neighbours.
    pub grad_rho: Vector<T, D>,
    /// Σ_j ∇_iW_ij (v_j − v_i)ᵀ V_j over non-wall neighbours (row a: ∇W_a, column b: v_b).
    pub grad_vel: Matrix<T, D>,
    /// Σ_j ∇_iW_ij (all neighbours).
    pub grad_w: Vector<T, D>,
    /// Σ_j V_j² ∇_iW_ij (all neighbours).
    pub grad_vol2: Vector<T, D>,
    /// Σ_j p_j over the support, self included ([`add_pressure`](Self::add_pressure)).
    pub pressure_sum: T,
    /// The number of particles in the support, self included.
    pub count: T,
}

impl<T: Real, const D: usize> SupportSums<T, D> {
    /// Start the sums of `request` for a particle with self term V_i W(0) (∇W(0) = 0 adds
    /// nothing to the others).
    #[inline(always)]
    pub fn new(request: SupportRequest, self_term: T) -> Self {
        Self {
            request,
            shepard: self_term,
            grad_c: Vector::zeros(),
            moment: Matrix::zeros(),
            fluid_moment: Matrix::zeros(),
            grad_rho: Vector::zeros(),
            grad_vel: Matrix::zeros(),
            grad_w: Vector::zeros(),
            grad_vol2: Vector::zeros(),
            pressure_sum: T::zero(),
            count: T::zero(),
        }
    }

    /// Add the sums of another part of the same support: a symmetric pair loop sums each
    /// particle's pairs in parts (those it owns, and the shares of the particles before it).
    /// Sums that were not asked for are zero in both and stay zero.
    #[inline(always)]
    pub fn merge(&mut self, o: &Self) {
        self.shepard += o.shepard;
        self.grad_c += o.grad_c;
        self.moment += o.moment;
        self.fluid_moment += o.fluid_moment;
        self.grad_rho += o.grad_rho;
        self.grad_vel += o.grad_vel;
        self.grad_w += o.grad_w;
        self.grad_vol2 += o.grad_vol2;
        self.pressure_sum += o.pressure_sum;
        self.count += o.count;
    }

    /// Add one pressure p_j of the support to the mean p̄_i (the self term p_i too).
    #[inline(always)]
    pub fn add_pressure(&mut self, p_j: T) {
        if self.request.mean_pressure {
            self.pressure_sum += p_j;
            self.count += T::one();
        }
    }

    /// p̄_i = (1/N_i) Σ_j p_j, the unweighted mean over the N_i particles of the support, self
    /// included (as PySPH's `ComputeAveragePressure`).
    #[inline(always)]
    pub fn mean_pressure(&self) -> T {
        if self.count > T::zero() {
            self.pressure_sum / self.count
        } else {
            T::zero()
        }
    }

    /// Add neighbour j: volume V_j, W_ij, ∇_iW_ij, x_ij = x_i − x_j, whether j is a wall
    /// particle, ρ_j − ρ_i and v_j − v_i.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        vol: T,
        w: T,
        grad: &Vector<T, D>,
        x_ij: &Vector<T, D>,
        wall: bool,
        rho_ji: T,
        vel_ji: &Vector<T, D>,
    ) {
        let r = self.request;
        if r.shepard {
            self.grad_c += grad * vol;
            self.shepard += vol * w;
        }
        if r.moment {
            self.moment += renormalization_moment(grad, x_ij, vol);
        }
        if r.background_pressure {
            self.grad_w += grad;
            self.grad_vol2 += grad * (vol * vol);
        }
        if r.fluid_gradients() && !wall {
            self.fluid_moment += renormalization_moment(grad, x_ij, vol);
            if r.velocity_gradient {
                self.grad_vel += grad * vel_ji.transpose() * vol;
            }
            if r.density_gradient {
                self.grad_rho += grad * (rho_ji * vol);
            }
        }
    }

    /// Add the shares of one pair (i, j) to both particles' sums, each where it is `Some` (a
    /// symmetric pair loop visits the pair once): i receives what [`add`](Self::add) gives it
    /// for neighbour j, and j the mirrored share (V_i, ∇_jW_ji = −∇_iW_ij, x_ji = −x_ij,
    /// ρ_i − ρ_j, v_i − v_j). The outer products ∇_iW_ij ⊗ x_ij and ∇_iW_ij ⊗ (v_j − v_i) are
    /// the same for both sides (both factors change sign) and are formed once.
    #[inline(always)]
    pub fn add_pair(sum_i: Option<&mut Self>, sum_j: Option<&mut Self>, pair: &SupportPair<T, D>) {
        let request = match (&sum_i, &sum_j) {
            (Some(s), _) | (None, Some(s)) => s.request,
            (None, None) => return,
        };
        let SupportPair {
            w,
            grad,
            x_ij,
            vol,
            wall,
            pressure,
            rho_ji,
            vel_ji,
        } = *pair;
        let moment = (request.moment || request.fluid_gradients()).then(|| grad * x_ij.transpose());
        let grad_vel = request.velocity_gradient.then(|| grad * vel_ji.transpose());
        let sides = [
            (sum_i, vol[1], wall[1], T::one()),
            (sum_j, vol[0], wall[0], -T::one()),
        ];
        for (s, vol_other, wall_other, sign) in sides {
            let Some(s) = s else { continue };
            if request.mean_pressure {
                s.pressure_sum += if sign > T::zero() {
                    pressure[1]
                } else {
                    pressure[0]
                };
                s.count += T::one();
            }
            if request.shepard {
                s.grad_c += grad * (sign * vol_other);
                s.shepard += vol_other * w;
            }
            if let (true, Some(m)) = (request.moment, &moment) {
                s.moment -= m * vol_other;
            }
            if request.background_pressure {
                s.grad_w += grad * sign;
                s.grad_vol2 += grad * (sign * vol_other * vol_other);
            }
            if request.fluid_gradients() && !wall_other {
                if let Some(m) = &moment {
                    s.fluid_moment -= m * vol_other;
                }
                if let Some(g) = &grad_vel {
                    s.grad_vel += g * vol_other;
                }
                if request.density_gradient {
                    s.grad_rho += grad * (rho_ji * vol_other);
                }
            }
        }
    }

    /// The kernel correction of Shepard: I / γ_i.
    #[inline(always)]
    pub fn shepard_correction(&self) -> Matrix<T, D> {
        Matrix::identity() * (T::one() / self.shepard)
    }

    /// The MLS kernel correction L_i = M_i⁻¹, the identity where M_i is ill-conditioned
    /// ([`Renormalization::matrix_of`]).
    #[inline(always)]
    pub fn mls_correction(&self, cfg: &RenormalizationConfig<T>) -> Matrix<T, D> {
        Renormalization::matrix_of(&self.moment, cfg)
    }

    /// The renormalised gradients (⟨∇ρ⟩^L_i, ⟨∇v⟩^L_i) = (L^f_i Σ(ρ_j − ρ_i)∇W V_j,
    /// (L^f_i Σ ∇W (v_j − v_i)ᵀ V_j)ᵀ) with L^f_i = (M^f_i)⁻¹ or the identity; (∇v)_ab = ∂v_a/∂x_b.
    #[inline(always)]
    pub fn renormalized_gradients(
        &self,
        cfg: &RenormalizationConfig<T>,
    ) -> (Vector<T, D>, Matrix<T, D>) {
        let l = Renormalization::matrix_of(&self.fluid_moment, cfg);
        (l * self.grad_rho, (l * self.grad_vel).transpose())
    }

    /// Whether the support is truncated (γ_i below [`TRUNCATED_SUPPORT`]).
    #[inline(always)]
    pub fn truncated(&self) -> bool {
        !(self.shepard >= T::lit(TRUNCATED_SUPPORT))
    }

    /// The Fickian shifting displacement −`scale` ∇C_i (Skillen et al. 2013; Sun et al. 2017),
    /// or `None` for a truncated support.
    #[inline(always)]
    pub fn fickian_shift(&self, scale: T) -> Option<Vector<T, D>> {
        self.fickian_shift_at(
            scale,
            SurfaceShifting::None,
            &RenormalizationConfig::default(),
        )
    }

    /// [`fickian_shift`](Self::fickian_shift) where the support is full; where it is truncated,
    /// what `surface` says ([`SurfaceShifting`]): nothing, or −`scale` (I − n⊗n) ∇C_i along
    /// the surface (`None` where L_i∇C_i vanishes: no normal), L_i = M_i⁻¹ under `cfg`.
    /// `Tangential` needs the moment matrix M_i in the request.
    #[inline(always)]
    pub fn fickian_shift_at(
        &self,
        scale: T,
        surface: SurfaceShifting,
        cfg: &RenormalizationConfig<T>,
    ) -> Option<Vector<T, D>> {
        if !self.truncated() {
            return Some(self.grad_c * (-scale));
        }
        match surface {
            SurfaceShifting::None => None,
            SurfaceShifting::Tangential => {
                let nu = Renormalization::matrix_of(&self.moment, cfg) * self.grad_c;
                let len = nu.norm();
                if !(len > T::zero()) {
                    return None;
                }
                let n = nu / len;
                let g = self.grad_c - n * n.dot(&self.grad_c);
                Some(g * (-scale))
            }
        }
    }

    /// The background-pressure acceleration of the transport-velocity formulation (Adami, Hu &
    /// Adams 2013, eq. 13; PySPH's `auhat`):
    ///
    /// ã_i = −(p_b/m_i) Σ_j (V_i² + V_j²) ∇_iW_ij = −(p_b/m_i) (V_i² Σ_j ∇_iW_ij + Σ_j V_j² ∇_iW_ij),
    ///
    /// with particle mass `mass_i` = m_i and volume `vol_i` = V_i (Adami take V = 1/Σ_j W_ij;
    /// with summation density m_i/ρ_i is that up to the lattice calibration κ, a constant).
    /// A constant background pressure exerts no net force on a regular lattice (Σ_j ∇W_ij = 0
    /// by symmetry) and pushes particles from where they are crowded to where they are sparse:
    /// it is the restoring force that keeps the distribution uniform. `None` for a truncated
    /// support (free surface, splash), where it would tear the surface open (needs the Shepard
    /// sum).
    #[inline(always)]
    pub fn background_pressure_acceleration(
        &self,
        p_b: T,
        mass_i: T,
        vol_i: T,
    ) -> Option<Vector<T, D>> {
        (!self.truncated())
            .then(|| (self.grad_w * (vol_i * vol_i) + self.grad_vol2) * (-p_b / mass_i))
    }

    /// The acceleration that subtracts the local mean pressure p̄_i from every pressure that
    /// particle i's pressure gradient sees (Basa, Quinlan & Lastiwka 2009, Int. J. Numer.
    /// Meth. Fluids 60:1127, eq. 22; PySPH's EDAC momentum equation for internal flows):
    ///
    /// −(1/m_i) Σ_j (V_i² + V_j²) (p̃_ij − p̄_i) ∇_iW_ij = a_i^p + (p̄_i/m_i) Σ_j (V_i² + V_j²) ∇_iW_ij,
    ///
    /// so the correction is the [`background_pressure_acceleration`](Self::background_pressure_acceleration)
    /// of p_b = −p̄_i. A constant pressure then exerts no force on a disordered particle
    /// distribution (the pressure gradient becomes zeroth-order consistent), which a symmetric
    /// SPH gradient does not give: Σ_j (V_i² + V_j²) ∇W_ij ≠ 0 off the lattice. The pair term
    /// stays symmetric and the correction is per particle, so momentum is conserved only to the
    /// size of Σ_i p̄_i Σ_j (V_i² + V_j²) ∇W_ij (zero on a lattice). `None` for a truncated
    /// support, where the pressure's mean is not that of a full neighbourhood.
    #[inline(always)]
    pub fn pressure_offset_acceleration(&self, mass_i: T, vol_i: T) -> Option<Vector<T, D>> {
        self.background_pressure_acceleration(-self.mean_pressure(), mass_i, vol_i)
    }

    /// The Fickian shift δx = −`scale` ∇C_i ([`fickian_shift`](Self::fickian_shift)) with the
    /// first-order Taylor correction of the fields to the new position, φ(x + δx) ≈ φ + δx·∇φ
    /// with the [`renormalized_gradients`](Self::renormalized_gradients) (Xu et al. 2009; Lind
    /// et al. 2012): δv = ⟨∇v⟩^L δx, δρ = ⟨∇ρ⟩^L·δx. Needs the Shepard and both gradient sums
    /// (and M_i for [`SurfaceShifting::Tangential`]); at a truncated support what `surface`
    /// says ([`fickian_shift_at`](Self::fickian_shift_at)).
    #[inline(always)]
    pub fn fickian_shift_corrected(
        &self,
        scale: T,
        surface: SurfaceShifting,
        cfg: &RenormalizationConfig<T>,
    ) -> Option<Shift<T, D>> {
        let dx = self.fickian_shift_at(scale, surface, cfg)?;
        let (grad_rho, grad_vel) = self.renormalized_gradients(cfg);
        Some(Shift {
            dx,
            dv: grad_vel * dx,
            drho: grad_rho.dot(&dx),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_kernels::{ScaledKernel, WendlandC2};

    type V2 = Vector<f64, 2>;

    /// Every sum.
    const ALL: SupportRequest = SupportRequest {
        shepard: true,
        moment: true,
        density_gradient: true,
        velocity_gradient: true,
        background_pressure: true,
        mean_pressure: true,
    };

    /// Every sum of one pair's [`SupportSums::add_pair`] against [`SupportSums::add`] from
    /// each side: i with neighbour j, and j with neighbour i (x_ji = −x_ij, ∇_jW_ji = −∇_iW_ij,
    /// the differences of the fields negated). The two forms take the same products in a
    /// different order, so they agree to a few ulps of terms below 10 in size (bound 1e-12,
    /// where a wrong sign or volume is of order 1); a wall j drops out of i's fluid gradients
    /// only, and a side given as `None` is left as it was.
    #[test]
    fn a_pair_adds_to_both_sides_what_each_side_adds_alone() {
        let request = ALL;
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3);
        let (xi, xj) = (V2::new(0.2, -0.1), V2::new(-0.7, 0.9));
        let x_ij = xi - xj;
        let r = x_ij.norm();
        let (w, grad) = (k.w(r), x_ij * (-k.f(r)));
        let (vol_i, vol_j, rho_i, rho_j) = (0.9, 1.3, 1000.0, 1003.5);
        let (vel_i, vel_j, p_i, p_j) = (V2::new(0.3, -1.2), V2::new(-0.5, 0.4), 7.0, -2.5);
        let close = |a: &SupportSums<f64, 2>, b: &SupportSums<f64, 2>| {
            let parts = [
                (a.shepard - b.shepard).abs(),
                (a.grad_c - b.grad_c).norm(),
                (a.moment - b.moment).norm(),
                (a.fluid_moment - b.fluid_moment).norm(),
                (a.grad_rho - b.grad_rho).norm(),
                (a.grad_vel - b.grad_vel).norm(),
                (a.grad_w - b.grad_w).norm(),
                (a.grad_vol2 - b.grad_vol2).norm(),
                (a.pressure_sum - b.pressure_sum).abs(),
                (a.count - b.count).abs(),
            ];
            parts.iter().all(|&d| d <= 1e-12)
        };
        for wall_j in [false, true] {
            let mut i_alone = SupportSums::new(request, 0.1);
            i_alone.add_pressure(p_j);
            i_alone.add(
                vol_j,
                w,
                &grad,
                &x_ij,
                wall_j,
                rho_j - rho_i,
                &(vel_j - vel_i),
            );
            let mut j_alone = SupportSums::new(request, 0.2);
            j_alone.add_pressure(p_i);
            j_alone.add(
                vol_i,
                w,
                &-grad,
                &-x_ij,
                false,
                rho_i - rho_j,
                &(vel_i - vel_j),
            );
            let pair = SupportPair {
                w,
                grad,
                x_ij,
                vol: [vol_i, vol_j],
                wall: [false, wall_j],
                pressure: [p_i, p_j],
                rho_ji: rho_j - rho_i,
                vel_ji: vel_j - vel_i,
            };
            let (mut si, mut sj) = (
                SupportSums::new(request, 0.1),
                SupportSums::new(request, 0.2),
            );
            SupportSums::add_pair(Some(&mut si), Some(&mut sj), &pair);
            assert!(
                close(&si, &i_alone),
                "i, wall j {wall_j}: {si:?} vs {i_alone:?}"
            );
            assert!(
                close(&sj, &j_alone),
                "j, wall j {wall_j}: {sj:?} vs {j_alone:?}"
            );
            assert_ne!(si.grad_rho == V2::zeros(), !wall_j, "a wall j drops out");
            let mut untouched = SupportSums::new(request, 0.2);
            SupportSums::add_pair(Some(&mut si), None, &pair);
            SupportSums::add_pair(None, Some(&mut untouched), &pair);
            assert!(close(&untouched, &j_alone));
        }
    }

    /// Sums at the origin of a full lattice (dp = 1, h = 1.3) with field values f(x).
    fn lattice_sums(
        request: SupportRequest,
        rho: impl Fn(&V2) -> f64,
        vel: impl Fn(&V2) -> V2,
    ) -> SupportSums<f64, 2> {
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3);
        let xi = V2::zeros();
        let mut s = SupportSums::new(request, k.w(0.0));
        for a in -3..=3 {
            for b in -3..=3 {
                let xj = V2::new(a as f64, b as f64);
                let x_ij = xi - xj;
                let r = x_ij.norm();
                if r == 0.0 || r > k.radius() {
                    continue;
                }
                let grad = x_ij * (-k.f(r));
                s.add(
                    1.0,
                    k.w(r),
                    &grad,
                    &x_ij,
                    false,
                    rho(&xj) - rho(&xi),
                    &(vel(&xj) - vel(&xi)),
                );
            }
        }
        s
    }

    #[test]
    fn renormalised_gradients_are_exact_for_linear_fields() {
        let all = ALL;
        let s = lattice_sums(
            all,
            |x| 1000.0 + 3.0 * x.x - 2.0 * x.y,
            |x| V2::new(0.5 * x.y, -x.x + 0.25 * x.y),
        );
        let (g, gv) = s.renormalized_gradients(&RenormalizationConfig::default());
        // first-order consistency by construction: exact to round-off
        assert!((g - V2::new(3.0, -2.0)).norm() < 1e-12, "{g}");
        let want = Matrix::<f64, 2>::new(0.0, 0.5, -1.0, 0.25);
        assert!((gv - want).norm() < 1e-12, "{gv}");
        // a full symmetric support: ∇C = 0 and γ is the lattice sum of W (≈ 1 within the
        // quadrature error of Wendland C2 at h/dp = 1.3, a few per cent)
        assert!(s.grad_c.norm() < 1e-14);
        assert!((s.shepard - 1.0).abs() < 0.05, "{}", s.shepard);
        assert!(s.fickian_shift(1.0).unwrap().norm() < 1e-14);
        assert!(
            (s.mls_correction(&RenormalizationConfig::default()) * s.moment - Matrix::identity())
                .norm()
                < 1e-12
        );
    }

    /// The lattice points (a, b), a in −3..=3 and b in `rows`, with (1, 0) moved to (x1, 0).
    fn displaced_lattice(
        rows: std::ops::RangeInclusive<i32>,
        x1: f64,
    ) -> impl Iterator<Item = V2> + Clone {
        (-3..=3).flat_map(move |a| {
            rows.clone().map(move |b| {
                if (a, b) == (1, 0) {
                    V2::new(x1, 0.0)
                } else {
                    V2::new(a as f64, b as f64)
                }
            })
        })
    }

    /// Sums (γ, ∇C, M) at the origin of a free-surface row: the lattice of `lattice_sums` below
    /// y = 0 and the row y = 0 itself, with the row's neighbour at x = 1 moved to `x1`.
    fn surface_row_sums(x1: f64) -> SupportSums<f64, 2> {
        let request = SupportRequest {
            shepard: true,
            moment: true,
            ..Default::default()
        };
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3);
        let mut s = SupportSums::new(request, k.w(0.0));
        for xj in displaced_lattice(-3..=0, x1) {
            let x_ij = -xj;
            let r = x_ij.norm();
            if r == 0.0 || r > k.radius() {
                continue;
            }
            s.add(
                1.0,
                k.w(r),
                &(x_ij * (-k.f(r))),
                &x_ij,
                false,
                0.0,
                &V2::zeros(),
            );
        }
        s
    }

    /// δ⁺-SPH's shifting at the free surface ([`SurfaceShifting::Tangential`]). On a flat
    /// surface row ∇C points into the fluid (−y), so the plain shift −∇C would push the particle
    /// out of it, and the tangential one is zero (to round-off: the sums are symmetric in x).
    /// With the row's right neighbour crowded in (x = 0.7) the particle moves away from it (−x),
    /// and never along the renormalised normal n (n·δx = 0 to round-off; n within 10° of +y).
    /// With [`SurfaceShifting::None`] a truncated support is not shifted.
    #[test]
    fn surface_shifting_moves_along_the_free_surface_only() {
        let cfg = RenormalizationConfig::default();
        let flat = surface_row_sums(1.0);
        assert!(
            flat.truncated() && flat.grad_c.y < -0.1,
            "{} {}",
            flat.shepard,
            flat.grad_c
        );
        assert_eq!(
            flat.fickian_shift_at(1.0, SurfaceShifting::None, &cfg),
            None
        );
        let dx = flat
            .fickian_shift_at(1.0, SurfaceShifting::Tangential, &cfg)
            .unwrap();
        assert!(dx.norm() < 1e-14 * flat.grad_c.norm(), "{dx}");

        let crowded = surface_row_sums(0.7);
        assert_eq!(
            crowded.fickian_shift_at(1.0, SurfaceShifting::None, &cfg),
            None
        );
        let dx = crowded
            .fickian_shift_at(1.0, SurfaceShifting::Tangential, &cfg)
            .unwrap();
        let l = Renormalization::matrix_of(&crowded.moment, &cfg);
        let n = -(l * crowded.grad_c).normalize();
        assert!(n.y > 10f64.to_radians().cos(), "normal {n}");
        assert!(n.dot(&dx).abs() < 1e-14 * dx.norm(), "{dx} along {n}");
        assert!(
            dx.x < 0.0 && dx.norm() > 0.01 * crowded.grad_c.norm(),
            "{dx}"
        );
    }

    /// The background pressure of the transport-velocity formulation: no net push on a full
    /// lattice (exactly zero by symmetry, to round-off), and a neighbour moved closer (x = 0.6
    /// instead of 1) pushes particle i away from it (−x). The sum is checked against the
    /// formula −(p_b/m_i) Σ_j (V_i² + V_j²) ∇_iW_ij evaluated term by term (same terms
    /// regrouped: round-off, 1e-12 relative).
    #[test]
    fn background_pressure_vanishes_on_a_lattice_and_pushes_crowded_particles_apart() {
        let request = SupportRequest {
            shepard: true,
            background_pressure: true,
            ..Default::default()
        };
        let (p_b, m_i, v_i) = (100.0, 2.0, 1.1);
        let lattice = lattice_sums(request, |_| 1.0, |_| V2::zeros());
        let a = lattice
            .background_pressure_acceleration(p_b, m_i, v_i)
            .unwrap();
        assert!(a.norm() < 1e-12, "{a}");
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3);
        let mut s = SupportSums::new(request, k.w(0.0));
        let mut want = V2::zeros();
        for xj in displaced_lattice(-3..=3, 0.6) {
            let x_ij = -xj;
            let r = x_ij.norm();
            if r == 0.0 || r > k.radius() {
                continue;
            }
            let grad = x_ij * (-k.f(r));
            let vol = 0.9 + 0.01 * xj.x.round(); // symmetric in y
            s.add(vol, k.w(r), &grad, &x_ij, false, 0.0, &V2::zeros());
            want -= grad * (p_b / m_i * (v_i * v_i + vol * vol));
        }
        let a = s.background_pressure_acceleration(p_b, m_i, v_i).unwrap();
        assert!((a - want).norm() <= 1e-12 * want.norm(), "{a} vs {want}");
        assert!(a.x < 0.0 && a.x.abs() > 10.0 * a.y.abs(), "{a}");
    }

    /// The pressure offset (Basa, Quinlan & Lastiwka 2009) on a disordered support: Adami's
    /// pressure gradient −(1/m_i) Σ_j (V_i² + V_j²) p̃_ij ∇_iW_ij, written out term by term,
    /// plus [`SupportSums::pressure_offset_acceleration`] does not change when every pressure
    /// rises by the same constant C (p̃_ij and p̄_i both rise by C, and the two C terms cancel:
    /// round-off of terms of size C, 1e-9 relative to the C term), where the plain gradient moves
    /// by C Σ_j (V_i² + V_j²) ∇W_ij / m_i, which off the lattice is not zero (at least 1 % of
    /// that scale here). p̄_i is the unweighted mean over the support, self included.
    #[test]
    fn pressure_offset_makes_the_gradient_blind_to_a_constant_pressure() {
        let request = SupportRequest {
            shepard: true,
            background_pressure: true,
            mean_pressure: true,
            ..Default::default()
        };
        let k = ScaledKernel::<WendlandC2, f64, 2>::new(1.3);
        let (m, rho_i) = (1.0, 1.01);
        let pressure = |x: &V2, c: f64| c + 3.0 * x.x - 2.0 * x.y;
        // a lattice with each neighbour moved by up to 0.1 dp (a fixed pseudo-random pattern)
        let jitter = |a: i32, b: i32| {
            let h = |s: i32| (s * 7919 + 104_729).rem_euclid(1000) as f64 / 1000.0 - 0.5;
            V2::new(0.2 * h(a * 31 + b), 0.2 * h(a * 17 - b * 13))
        };
        let accel = |c: f64| {
            let mut s = SupportSums::new(request, m / rho_i * k.w(0.0));
            let p_i = pressure(&V2::zeros(), c);
            s.add_pressure(p_i);
            let (mut plain, mut ref_sum, mut count) = (V2::zeros(), p_i, 1.0);
            for a in -3..=3 {
                for b in -3..=3 {
                    if (a, b) == (0, 0) {
                        continue;
                    }
                    let xj = V2::new(a as f64, b as f64) + jitter(a, b);
                    let x_ij = -xj;
                    let r = x_ij.norm();
                    if r > k.radius() {
                        continue;
                    }
                    let rho_j = 1.0 + 0.02 * ((a + 2 * b) as f64).sin();
                    let (v_i, v_j) = (m / rho_i, m / rho_j);
                    let grad = x_ij * (-k.f(r));
                    let p_j = pressure(&xj, c);
                    s.add(v_j, k.w(r), &grad, &x_ij, false, 0.0, &V2::zeros());
                    s.add_pressure(p_j);
                    ref_sum += p_j;
                    count += 1.0;
                    let p_ij = (rho_j * p_i + rho_i * p_j) / (rho_i + rho_j);
                    plain -= grad * ((v_i * v_i + v_j * v_j) / m * p_ij);
                }
            }
            assert!((s.mean_pressure() - ref_sum / count).abs() <= 1e-12 * (1.0 + c.abs()));
            assert!(!s.truncated(), "γ = {}", s.shepard);
            let offset = s.pressure_offset_acceleration(m, m / rho_i).unwrap();
            (plain, plain + offset, s)
        };
        let c = 1.0e4;
        let (plain0, corrected0, s) = accel(0.0);
        let (plain_c, corrected_c, _) = accel(c);
        let scale = c / m * (s.grad_w * (m / rho_i).powi(2) + s.grad_vol2).norm();
        assert!(
            (plain_c - plain0).norm() > 0.99 * scale && scale > 0.01 * c * s.grad_c.norm().max(1.0),
            "the plain gradient sees the constant: {plain0} vs {plain_c}, scale {scale}"
        );
        assert!(
            (corrected_c - corrected0).norm() <= 1e-9 * scale,
            "with the offset: {corrected0} vs {corrected_c}"
        );
    }

    #[test]
    fn unrequested_sums_stay_zero_and_walls_stay_out_of_the_gradients() {
        let s = lattice_sums(SupportRequest::default(), |x| x.x, |_| V2::zeros());
        assert_eq!(s.moment, Matrix::<f64, 2>::zeros());
        assert_eq!(s.grad_c, V2::zeros());
        let mut w = SupportSums::<f64, 2>::new(
            SupportRequest {
                density_gradient: true,
                ..Default::default()
            },
            0.0,
        );
        w.add(
            1.0,
            0.5,
            &V2::new(1.0, 0.0),
            &V2::new(-1.0, 0.0),
            true,
            1.0,
            &V2::zeros(),
        );
        assert_eq!(w.grad_rho, V2::zeros());
        assert_eq!(w.fluid_moment, Matrix::<f64, 2>::zeros());
        assert!(w.truncated(), "an empty support is truncated");
        assert_eq!(w.fickian_shift(1.0), None);
    }
}
