//! The transport-velocity formulation (TVF) of Adami, Hu & Adams (2013), "A transport-velocity
//! formulation for smoothed particle hydrodynamics", J. Comput. Phys. 241:292–307: the extra
//! stress term of the momentum equation of particles that move with a transport velocity ṽ
//! instead of the fluid velocity v.
//!
//! Particles are advected with ṽ_i = v_i + ½Δt ã_i, ã_i = −(p_b/m_i) Σ_j (V_i² + V_j²) ∇_iW_ij
//! the acceleration of a constant background pressure p_b (Adami et al. eq. 13; the solver
//! computes it in its support pass, `sph_operators::SupportSums::background_pressure_acceleration`,
//! and hands ṽ to the pair terms as [`ParticleData::v0`]). The momentum equation along the
//! transport path, d̃v/dt = −∇p/ρ + ν∇²v + (1/ρ)∇·A, gains the divergence of
//! A = ρ v ⊗ (ṽ − v), discretised as (Adami et al. eq. 8)
//!
//! (1/m_i) Σ_j (V_i² + V_j²) ½(A_i + A_j)·∇_iW_ij,
//!
//! with (A·∇W)_a = Σ_b A_ab ∂_bW = ρ v_a (ṽ − v)·∇W: no tensor is formed. It is antisymmetric
//! in i ↔ j with weights m_i, m_j, so the pair loop conserves momentum. Volumes are V = m/ρ
//! (Adami et al. take V = 1/Σ_j W_ij, the same with summation density up to the lattice
//! calibration κ of the solver's summation). Wall particles do not move relative to the fluid
//! they represent: their A is zero, so a fluid–wall pair carries ½A_i only.
//!
//! What our schemes keep of their own and where they differ from Adami et al.'s eq. 8:
//!
//! - pressure: Adami et al. use (1/m_i) Σ_j (V_i² + V_j²) p̃_ij ∇W with the density-weighted
//!   inter-particle pressure p̃_ij = (ρ_j p_i + ρ_i p_j)/(ρ_i + ρ_j). With V = m/ρ and equal
//!   masses that is m (1/ρ_i² + 1/ρ_j²) p̃_ij, while WCSPH's q = 2 form is m (p_i/ρ_i² + p_j/ρ_j²)
//!   (and q = 1 is m (p_i + p_j)/(ρ_iρ_j)); the three agree for ρ_i = ρ_j and differ at
//!   O((ρ_i − ρ_j)²/ρ²) (weak compressibility, Ma² ≈ 1 %). R-SPH keeps its Riemann p*;
//! - viscosity: Adami et al.'s (1/m_i) Σ_j (V_i² + V_j²) η̃_ij v_ij F with the harmonic mean η̃
//!   is, for equal masses and densities, Morris' term (ours) exactly;
//! - density: Adami et al. sum densities (ρ_i = m_i Σ_j W_ij). Our schemes keep the choice of
//!   `physics.density`: with the continuity equation the density of a particle moving with ṽ
//!   misses the advection term (ṽ − v)·∇ρ, of the size of the shift (½Δt² ã per step); on the
//!   Taylor–Green vortex the continuity runs were the more accurate ones (docs/accuracy.md,
//!   "Transport-velocity formulation"). R-ALE-SPH needs no correction: its fluxes move with v0;
//! - the background pressure p_b is not in the momentum equation's pressure (it acts on the
//!   transport alone), so the equation of state may keep its p0 = 0.
//!
//! PySPH implements the same term (`MomentumEquationArtificialStress` in
//! pysph/sph/wc/transport_velocity.py, 2D only there); SPHinXsys corrects the transport with a
//! background-pressure term of the same kind (its "transport velocity correction").

use crate::wcsph::{PairData, ParticleData};
use sph_core::{Real, Vector};

/// ρ v (ṽ − v)·∇W for one particle: its A contracted with the pair gradient.
#[inline(always)]
fn stress_dot<T: Real, const D: usize>(
    p: &ParticleData<T, D>,
    grad: &Vector<T, D>,
) -> Vector<T, D> {
    p.vel * (p.rho * (p.v0 - p.vel).dot(grad))
}

/// G_ij of the TVF stress for a fluid–fluid pair: a_i = m_j G_ij, a_j = −m_i G_ij with
/// G_ij = (V_i² + V_j²)/(m_i m_j) · ½(A_i + A_j)·∇̃_iW_ij ([`PairData::grad`]).
#[inline(always)]
pub fn transport_stress<T: Real, const D: usize>(
    i: &ParticleData<T, D>,
    j: &ParticleData<T, D>,
    pair: &PairData<T, D>,
) -> Vector<T, D> {
    let (vi, vj) = (i.mass / i.rho, j.mass / j.rho);
    let w = (vi * vi + vj * vj) / (i.mass * j.mass) * T::lit(0.5);
    (stress_dot(i, &pair.grad) + stress_dot(j, &pair.grad)) * w
}

/// The acceleration of fluid particle i by the TVF stress across wall particle j (A_j = 0):
/// (V_i² + V_j²)/m_i · ½A_i·∇̃_iW_ij.
#[inline(always)]
pub fn transport_stress_wall<T: Real, const D: usize>(
    i: &ParticleData<T, D>,
    j: &ParticleData<T, D>,
    pair: &PairData<T, D>,
) -> Vector<T, D> {
    let (vi, vj) = (i.mass / i.rho, j.mass / j.rho);
    stress_dot(i, &pair.grad) * ((vi * vi + vj * vj) / i.mass * T::lit(0.5))
}

#[cfg(test)]
mod tests {
    use super::*;

    type V2 = Vector<f64, 2>;

    fn particle(v: [f64; 2], v0: [f64; 2], rho: f64, mass: f64) -> ParticleData<f64, 2> {
        ParticleData {
            v0: V2::new(v0[0], v0[1]),
            ..ParticleData::new(V2::new(v[0], v[1]), rho, 0.0, mass, 10.0)
        }
    }

    /// The stress is zero for particles moving with the fluid (ṽ = v), conserves momentum
    /// (m_i a_i + m_j a_j = 0 by construction), and equals the formula of Adami et al. eq. 8
    /// written out with the tensor A_ab = ρ v_a (ṽ_b − v_b) (same terms regrouped: round-off).
    #[test]
    fn stress_is_the_contracted_tensor_and_vanishes_without_transport_correction() {
        let i = particle([0.3, -0.2], [0.31, -0.17], 1.02, 0.4);
        let j = particle([-0.1, 0.5], [-0.12, 0.49], 0.97, 0.41);
        let pair = PairData::new(V2::new(0.011, -0.004), 1.37e-4, 2.0e4, 0.0);
        let g = transport_stress(&i, &j, &pair);
        let tensor = |p: &ParticleData<f64, 2>| {
            let dv = p.v0 - p.vel;
            [
                [p.rho * p.vel.x * dv.x, p.rho * p.vel.x * dv.y],
                [p.rho * p.vel.y * dv.x, p.rho * p.vel.y * dv.y],
            ]
        };
        let (ai, aj) = (tensor(&i), tensor(&j));
        let gw = pair.grad;
        let (vi, vj) = (i.mass / i.rho, j.mass / j.rho);
        let mut want = V2::zeros();
        for a in 0..2 {
            for b in 0..2 {
                want[a] += (vi * vi + vj * vj) / i.mass * 0.5 * (ai[a][b] + aj[a][b]) * gw[b];
            }
        }
        let acc_i = g * j.mass;
        assert!(
            (acc_i - want).norm() <= 1e-12 * want.norm(),
            "{acc_i} vs {want}"
        );
        let acc_j = transport_stress(&j, &i, &pair.reversed()) * i.mass;
        assert!((acc_i * i.mass + acc_j * j.mass).norm() <= 1e-14 * (acc_i * i.mass).norm());
        let plain = |p: &ParticleData<f64, 2>| ParticleData { v0: p.vel, ..*p };
        assert_eq!(transport_stress(&plain(&i), &plain(&j), &pair), V2::zeros());
        // across a wall only i's half: half the pair value of a twin j that carries the same A
        let w = transport_stress_wall(&i, &i, &pair);
        let twin = transport_stress(&i, &i, &pair) * i.mass;
        assert!((w * 2.0 - twin).norm() <= 1e-14 * w.norm());
    }
}
