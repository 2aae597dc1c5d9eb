//! Riemann solvers, MUSCL reconstruction, the R-ALE HLLC flux and the R-SPH pair physics.
//!
//! Tolerances are round-off bounds: a few hundred ulp (f64 ε ≈ 2.2e-16) of the largest term
//! that enters the compared quantity, since the compared expressions differ only in the order
//! of their floating-point operations.

use proptest::prelude::*;
use sph_core::{Matrix, Vector};
use sph_schemes::{
    euler_flux, hllc_ale_flux, interface_velocity, muscl_normal_velocity, muscl_scalar, pair_axis,
    reconstruct_pair, EulerState, EulerVector, FirstOrder, FluidScheme, Hllc, LaminarViscosity,
    LinearEos, LinearisedRiemann, LowDissipationRiemann, Minmod, NoDiffusion, NoViscosity,
    PairData, ParticleData, RiemannSolver, RiemannSph, RiemannState, SlopeLimiter, VanLeer,
    Viscosity, Wcsph, Q2,
};

type V2 = Vector<f64, 2>;
const EPS: f64 = f64::EPSILON;

fn v2() -> impl Strategy<Value = V2> {
    (-5.0..5.0f64, -5.0..5.0f64).prop_map(|(x, y)| V2::new(x, y))
}

fn particle() -> impl Strategy<Value = ParticleData<f64, 2>> {
    (
        v2(),
        950.0..1050.0f64,
        -1e4..1e5f64,
        0.05..0.5f64,
        10.0..50.0f64,
    )
        .prop_map(|(vel, rho, p, mass, c)| ParticleData::new(vel, rho, p, mass, c))
}

fn offset() -> impl Strategy<Value = V2> {
    (-0.02..0.02f64, -0.02..0.02f64)
        .prop_map(|(x, y)| V2::new(x, y))
        .prop_filter("distinct particles", |x| x.norm_squared() > 1e-8)
}

fn state() -> impl Strategy<Value = RiemannState<f64>> {
    (950.0..1050.0f64, -5.0..5.0f64, -1e4..1e5f64, 10.0..50.0f64)
        .prop_map(|(rho, u, p, c)| RiemannState { rho, u, p, c })
}

fn pairs(x: V2, f: f64) -> (PairData<f64, 2>, PairData<f64, 2>) {
    let pd = |x: V2| PairData::new(x, x.norm_squared(), f, x.y);
    (pd(x), pd(-x))
}

/// The scale of p* for round-off bounds: |p_i| + |p_j| + ρ̄ (c̄ + |v_i| + |v_j|)².
fn p_scale(a: &ParticleData<f64, 2>, b: &ParticleData<f64, 2>) -> f64 {
    let w = 0.5 * (a.c + b.c) + a.vel.norm() + b.vel.norm();
    a.p.abs() + b.p.abs() + 0.5 * (a.rho + b.rho) * w * w
}

/// m_i a_ij + m_j a_ji = 0 per pair (hence Σ m_i a_i = 0) for R-SPH with solver `R`.
fn check_momentum<R: RiemannSolver<f64>, V: Viscosity<f64, 2>>(
    riemann: R,
    visc: V,
    a: ParticleData<f64, 2>,
    b: ParticleData<f64, 2>,
    x: V2,
    f: f64,
) -> Result<(), TestCaseError> {
    let eos = LinearEos::new(1000.0, 30.0, 0.0);
    let s = RiemannSph::<f64, 2, _, _, _>::new(eos, riemann, visc, 0.02);
    let (pij, pji) = pairs(x, f);
    let rij = s.fluid_pair(&a, &b, &pij);
    let rji = s.fluid_pair(&b, &a, &pji);
    let net = rij.acc * a.mass + rji.acc * b.mass;
    // |m_i a_ij| ≲ 2 m_i m_j |∇W| P/(ρ_iρ_j) plus the viscous term of the same order
    let grad = pij.grad_w().norm();
    let scale = 2.0 * a.mass * b.mass * grad * p_scale(&a, &b) / (a.rho * b.rho)
        + (rij.acc * a.mass).norm();
    prop_assert!(
        net.norm() <= 256.0 * EPS * scale,
        "net {net:?} scale {scale}"
    );
    // Wall pair: the wall's state mirrors the fluid's, so for a fluid particle moving with the
    // wall there is no Riemann jump: p* = p_i exactly, and the continuity term vanishes.
    let wall = ParticleData { vel: a.vel, ..b };
    let w = s.wall_pair(&a, &wall, &pij);
    let expect = pij.grad_w() * (-2.0 * a.p * wall.mass / (a.rho * a.rho));
    prop_assert!((w.acc - expect).norm() <= 64.0 * EPS * (expect.norm() + scale));
    prop_assert!(
        w.drho.abs() <= 64.0 * EPS * a.rho * grad * a.vel.norm() * wall.mass / a.rho + 1e-300
    );
    Ok(())
}

proptest! {
    #[test]
    fn rsph_pair_forces_are_antisymmetric(
        a in particle(), b in particle(), x in offset(), f in 1e3..1e6f64,
    ) {
        check_momentum(LinearisedRiemann, NoViscosity, a, b, x, f)?;
        check_momentum(LowDissipationRiemann::default(), NoViscosity, a, b, x, f)?;
        check_momentum(Hllc, NoViscosity, a, b, x, f)?;
        check_momentum(LinearisedRiemann, LaminarViscosity::new(1e-3, 0.01), a, b, x, f)?;
        check_momentum(LowDissipationRiemann::default(), LaminarViscosity::new(1e-3, 0.01), a, b, x, f)?;
    }

    /// p* is symmetric and u* antisymmetric under the mirror exchange (L, R) → (−R, −L).
    #[test]
    fn solvers_are_mirror_symmetric(l in state(), r in state()) {
        let mirror = |s: &RiemannState<f64>| RiemannState { u: -s.u, ..*s };
        for (solver, a, b) in [
            ("linearised", LinearisedRiemann.solve(&l, &r), LinearisedRiemann.solve(&mirror(&r), &mirror(&l))),
            ("low-dissipation", LowDissipationRiemann::default().solve(&l, &r),
                LowDissipationRiemann::default().solve(&mirror(&r), &mirror(&l))),
            ("hllc", Hllc.solve(&l, &r), Hllc.solve(&mirror(&r), &mirror(&l))),
        ] {
            let scale = l.p.abs() + r.p.abs() + 1050.0 * 60.0 * 60.0;
            prop_assert!((a.p - b.p).abs() <= 64.0 * EPS * scale, "{solver}: {a:?} {b:?}");
            prop_assert!((a.u + b.u).abs() <= 64.0 * EPS * 60.0, "{solver}: {a:?} {b:?}");
        }
    }

    /// Equal states: p* = p, u* = u (exactly for the acoustic solvers, to round-off for HLLC).
    #[test]
    fn equal_states_give_the_state(s in state()) {
        for st in [LinearisedRiemann.solve(&s, &s), LowDissipationRiemann::default().solve(&s, &s)] {
            prop_assert_eq!(st.p, s.p);
            prop_assert_eq!(st.u, s.u);
        }
        let st = Hllc.solve(&s, &s);
        let scale = s.p.abs() + s.rho * (s.c + s.u.abs()).powi(2);
        prop_assert!((st.p - s.p).abs() <= 64.0 * EPS * scale, "{st:?}");
        prop_assert!((st.u - s.u).abs() <= 64.0 * EPS * (s.c + s.u.abs()), "{st:?}");
    }

    /// Linearised solver: approaching (u_L > u_R) ⇒ p* > p̄, separating ⇒ p* < p̄; the
    /// higher-pressure side pushes the interface away from itself: p_L > p_R ⇒ u* > ū.
    #[test]
    fn linearised_responds_with_the_right_sign(l in state(), r in state()) {
        let st = LinearisedRiemann.solve(&l, &r);
        let p_mean = 0.5 * (l.p + r.p);
        let u_mean = 0.5 * (l.u + r.u);
        // the dissipative parts are ≥ 1e-3 relative away from round-off unless the jump is tiny
        let du = l.u - r.u;
        let dp = l.p - r.p;
        if du > 1e-9 { prop_assert!(st.p > p_mean); }
        if du < -1e-9 { prop_assert!(st.p < p_mean); }
        if dp > 1e-6 { prop_assert!(st.u > u_mean); }
        if dp < -1e-6 { prop_assert!(st.u < u_mean); }
        // the same holds for HLLC
        let h = Hllc.solve(&l, &r);
        let same_p = RiemannState { p: l.p, ..r };
        let hp = Hllc.solve(&l, &same_p);
        if du > 1e-9 { prop_assert!(hp.p > l.p, "{hp:?}"); }
        if du < -1e-9 { prop_assert!(hp.p < l.p, "{hp:?}"); }
        prop_assert!(h.p.is_finite() && h.u.is_finite());
    }

    /// Low-dissipation limiter: separating particles get exactly p* = p̄; approaching ones lie
    /// between p̄ and the linearised p*, which they reach for u_L − u_R ≥ c̄/η; u* is the
    /// linearised one.
    #[test]
    fn low_dissipation_limiter(l in state(), r in state()) {
        let ld = LowDissipationRiemann::default().solve(&l, &r);
        let lin = LinearisedRiemann.solve(&l, &r);
        let p_mean = 0.5 * (l.p + r.p);
        let du = l.u - r.u;
        let c_bar = 0.5 * (l.c + r.c);
        let tol = 16.0 * EPS * (l.p.abs() + r.p.abs() + 1050.0 * 50.0 * 10.0);
        prop_assert!((ld.u - lin.u).abs() <= 16.0 * EPS * 10.0);
        if du <= 0.0 {
            prop_assert_eq!(ld.p, p_mean);
        } else {
            prop_assert!(ld.p >= p_mean && ld.p <= lin.p + tol, "{ld:?} {lin:?}");
            if 3.0 * du >= c_bar {
                prop_assert!((ld.p - lin.p).abs() <= tol);
            }
        }
    }

    /// For equal pressures and densities the R-SPH continuity term equals the WCSPH one
    /// (v* = v̄ ⇒ 2ρ_i (v_i − v̄)·∇W m_j/ρ_j = ρ_i v_ij·∇W m_j/ρ_j = m_j v_ij·∇W), for all three
    /// solvers; for equal pressures but unequal densities the acoustic solvers give
    /// (ρ_i/ρ_j) m_j v_ij·∇W.
    #[test]
    fn rsph_continuity_reduces_to_wcsph(
        a in particle(), b in particle(), x in offset(), f in 1e3..1e6f64,
    ) {
        let eos = LinearEos::new(1000.0, 30.0, 0.0);
        let wcsph = Wcsph::<f64, 2, _, Q2, _, _>::new(eos, NoViscosity, NoDiffusion, 0.02);
        let b_eq = ParticleData { rho: a.rho, p: a.p, c: a.c, ..b };
        let b_p = ParticleData { p: a.p, c: a.c, ..b };
        let (pij, _) = pairs(x, f);
        let reference = wcsph.fluid_pair(&a, &b_eq, &pij).drho;
        let general = a.rho / b.rho * wcsph.fluid_pair(&a, &b_p, &pij).drho;
        let scale = |bb: &ParticleData<f64, 2>| {
            a.rho / bb.rho * bb.mass * f * x.norm() * (a.vel.norm() + bb.vel.norm())
        };
        let n = pair_axis(&pij);
        let st = LinearisedRiemann.solve(
            &RiemannState { rho: a.rho, u: a.vel.dot(&n), p: a.p, c: a.c },
            &RiemannState { rho: a.rho, u: b.vel.dot(&n), p: a.p, c: a.c },
        );
        let v_star = interface_velocity(&a.vel, &b.vel, &n, st.u);
        prop_assert!((v_star - (a.vel + b.vel) * 0.5).norm() <= 16.0 * EPS * 10.0);
        macro_rules! check {
            ($r:expr, $general:expr) => {
                let s = RiemannSph::<f64, 2, _, _, _>::new(eos, $r, NoViscosity, 0.02);
                let d = s.fluid_pair(&a, &b_eq, &pij).drho;
                prop_assert!((d - reference).abs() <= 64.0 * EPS * scale(&b_eq), "{d} {reference}");
                if $general {
                    let d = s.fluid_pair(&a, &b_p, &pij).drho;
                    prop_assert!((d - general).abs() <= 64.0 * EPS * scale(&b_p), "{d} {general}");
                }
            };
        }
        check!(LinearisedRiemann, true);
        check!(LowDissipationRiemann::default(), true);
        // HLLC's contact speed is density-weighted: u* = ū only for equal densities
        check!(Hllc, false);
    }

    /// R-ALE consistency: G_E(Φ, Φ)·n = F_E(Φ)·n − (v0·n) Φ with F_E = (ρv, ρv⊗v + pI).
    #[test]
    fn hllc_ale_flux_is_consistent(
        vel in v2(), rho in 950.0..1050.0f64, p in -1e4..1e5f64, c in 10.0..50.0f64,
        v0 in (-80.0..80.0f64, -80.0..80.0f64), angle in 0.0..6.3f64,
    ) {
        let s = EulerState { rho, vel, p, c };
        let n = V2::new(angle.cos(), angle.sin());
        let v0 = V2::new(v0.0, v0.1);
        let lambda0 = v0.dot(&n);
        let g = hllc_ale_flux(&s, &s, &n, lambda0);
        let tensor: Matrix<f64, 2> = vel * vel.transpose() * rho + Matrix::<f64, 2>::identity() * p;
        let mass = (vel * rho).dot(&n) - lambda0 * rho;
        let momentum = tensor * n - vel * (rho * lambda0);
        let scale = p.abs() + rho * (vel.norm() + c + v0.norm()).powi(2);
        prop_assert!((g.mass - mass).abs() <= 256.0 * EPS * rho * (vel.norm() + c + v0.norm()));
        prop_assert!((g.momentum - momentum).norm() <= 256.0 * EPS * scale, "{g:?} {momentum:?}");
        // and the static flux is the Euler flux
        let f = euler_flux(&s, &n);
        prop_assert!((f.momentum - tensor * n).norm() <= 16.0 * EPS * scale);
    }

    /// R-ALE conservation: G(j, i; −n, −λ0) = −G(i, j; n, λ0), hence
    /// Σ_i Σ_j ω_i ω_j G_ij·∇_iW_ij = 0 over a cloud of particles with a linear v0 field.
    #[test]
    fn hllc_ale_flux_is_conservative(
        cloud in prop::collection::vec(
            (offset(), v2(), 950.0..1050.0f64, -1e4..1e5f64, 10.0..50.0f64, 1e-5..4e-4f64),
            2..7,
        ),
        a in (-200.0..200.0f64, -200.0..200.0f64, -200.0..200.0f64, -200.0..200.0f64),
        b in v2(),
    ) {
        let grad_v0 = Matrix::<f64, 2>::new(a.0, a.1, a.2, a.3);
        let v0 = |x: &V2| grad_v0 * x + b * 10.0;
        let mut sum = EulerVector { mass: 0.0, momentum: V2::zeros() };
        let mut abs = 0.0;
        for (i, (xi, vi, ri, pi, ci, wi)) in cloud.iter().enumerate() {
            for (j, (xj, vj, rj, pj, cj, wj)) in cloud.iter().enumerate() {
                let x_ij = xi - xj;
                if i == j || x_ij.norm_squared() < 1e-12 {
                    continue;
                }
                let pd = PairData::new(x_ij, x_ij.norm_squared(), 1e5, 0.0);
                let n = pair_axis(&pd);
                let lambda0 = v0(&((xi + xj) * 0.5)).dot(&n);
                let si = EulerState { rho: *ri, vel: *vi, p: *pi, c: *ci };
                let sj = EulerState { rho: *rj, vel: *vj, p: *pj, c: *cj };
                let g = hllc_ale_flux(&si, &sj, &n, lambda0);
                // G_ij·∇_iW_ij ω_i ω_j with ∇_iW ∥ n: |∇W| = F r
                let w = wi * wj * pd.f * pd.r2.sqrt();
                sum = sum.combine(1.0, &g, w);
                abs += w * (g.mass.abs() + g.momentum.norm());
                let g_ji = hllc_ale_flux(&sj, &si, &(-n), -lambda0);
                let scale = 1050.0 * (60.0f64 + 300.0).powi(2) + pi.abs() + pj.abs();
                prop_assert!((g_ji.mass + g.mass).abs() <= 1e-12 * scale, "{g:?} {g_ji:?}");
                prop_assert!((g_ji.momentum + g.momentum).norm() <= 1e-12 * scale, "{g:?} {g_ji:?}");
            }
        }
        prop_assert!(sum.mass.abs() <= 1e-12 * abs.max(1e-300), "{sum:?} {abs}");
        prop_assert!(sum.momentum.norm() <= 1e-12 * abs.max(1e-300), "{sum:?} {abs}");
    }

    /// MUSCL: exchanging i and j exchanges q_L and q_R; the states lie between q_i and q_j;
    /// first order returns the particle values.
    #[test]
    fn muscl_is_symmetric_and_bounded(
        qi in -10.0..10.0f64, qj in -10.0..10.0f64, gi in v2(), gj in v2(), x in offset(),
    ) {
        fn check<L: SlopeLimiter>(qi: f64, qj: f64, gi: &V2, gj: &V2, x: &V2) -> Result<(), TestCaseError> {
            let (l, r) = muscl_scalar::<f64, 2, L>(qi, qj, gi, gj, x);
            let (l2, r2) = muscl_scalar::<f64, 2, L>(qj, qi, gj, gi, &(-x));
            prop_assert!((l - r2).abs() <= 8.0 * EPS * 20.0 && (r - l2).abs() <= 8.0 * EPS * 20.0,
                "{}: {l} {r} / {l2} {r2}", L::NAME);
            let (lo, hi) = (qi.min(qj) - 8.0 * EPS * 20.0, qi.max(qj) + 8.0 * EPS * 20.0);
            prop_assert!(l >= lo && l <= hi && r >= lo && r <= hi, "{}: {l} {r}", L::NAME);
            Ok(())
        }
        check::<Minmod>(qi, qj, &gi, &gj, &x)?;
        check::<VanLeer>(qi, qj, &gi, &gj, &x)?;
        check::<FirstOrder>(qi, qj, &gi, &gj, &x)?;
        prop_assert_eq!(muscl_scalar::<f64, 2, FirstOrder>(qi, qj, &gi, &gj, &x), (qi, qj));
    }

    /// MUSCL is exact for linear fields: both states are the midpoint value (scalar and normal
    /// velocity).
    #[test]
    fn muscl_is_exact_for_linear_fields(
        q0 in -10.0..10.0f64, g in v2(), xi in offset(), xj in offset(),
        a in (-50.0..50.0f64, -50.0..50.0f64, -50.0..50.0f64, -50.0..50.0f64), v0 in v2(),
    ) {
        let q = |x: &V2| q0 + g.dot(x);
        let x_ij = xi - xj;
        prop_assume!(x_ij.norm_squared() > 1e-8);
        let mid = q(&((xi + xj) * 0.5));
        let grad_v = Matrix::<f64, 2>::new(a.0, a.1, a.2, a.3);
        let v = |x: &V2| grad_v * x + v0;
        let pd = PairData::new(x_ij, x_ij.norm_squared(), 1.0, 0.0);
        let n = pair_axis(&pd);
        let u_mid = v(&((xi + xj) * 0.5)).dot(&n);
        macro_rules! check {
            ($l:ty) => {
                let (l, r) = muscl_scalar::<f64, 2, $l>(q(&xi), q(&xj), &g, &g, &x_ij);
                prop_assert!((l - mid).abs() <= 64.0 * EPS * 20.0 && (r - mid).abs() <= 64.0 * EPS * 20.0);
                let (l, r) = muscl_normal_velocity::<f64, 2, $l>(&v(&xi), &v(&xj), &grad_v, &grad_v, &x_ij, &n);
                prop_assert!((l - u_mid).abs() <= 64.0 * EPS * 20.0 && (r - u_mid).abs() <= 64.0 * EPS * 20.0,
                    "{l} {r} {u_mid}");
            };
        }
        check!(Minmod);
        check!(VanLeer);
    }
}

#[test]
fn limiters_and_reconstruction_values() {
    assert_eq!(Minmod::limit(1.0, 3.0), 1.0);
    assert_eq!(Minmod::limit(-2.0, -0.5), -0.5);
    assert_eq!(Minmod::limit(1.0, -3.0), 0.0);
    assert_eq!(VanLeer::limit(1.0, 3.0), 1.5);
    assert_eq!(VanLeer::limit(-1.0, 3.0), 0.0);
    // q_i = 0, q_j = 2, gradient slope 4 along the pair: minmod takes 2 ⇒ q_L = 1
    assert_eq!(
        reconstruct_pair::<f64, Minmod>(0.0, 2.0, 4.0, 0.0),
        (1.0, 2.0)
    );
}

/// Physical sanity of R-SPH: a compressed particle is pushed away from its neighbour, and
/// approaching particles gain density.
#[test]
fn rsph_signs() {
    let eos = LinearEos::new(1000.0, 20.0, 0.0);
    let s = RiemannSph::<f64, 2, _, _, _>::new(eos, LinearisedRiemann, NoViscosity, 0.01);
    assert_eq!(s.name(), "rsph");
    let a = ParticleData::new(V2::new(-1.0, 0.0), 1001.0, 400.0, 0.1, 20.0);
    let b = ParticleData {
        vel: V2::zeros(),
        rho: 1000.0,
        p: 0.0,
        ..a
    };
    // i is at +x of j and moves towards it
    let pair = PairData::new(V2::new(0.01, 0.0), 1e-4, 1.0e5, 0.0);
    let r = s.fluid_pair(&a, &b, &pair);
    assert!(r.acc.x > 0.0, "{r:?}");
    assert!(r.drho > 0.0, "{r:?}");
    let st = s.interface(&a, &b, &pair);
    // u_L = v_i·n = +1 (n = −x̂), u_R = 0: p* = 200 + ½ ρ̄ c̄ > 200
    assert!(st.p > 200.0 + 0.5 * 1000.0 * 20.0 * 0.99);
    // wall i = b at rest, fluid j = a: −m_j F v_ij·x_ij = −0.1 · 1e5 · (1 · 0.01) = −100
    assert!((s.wall_density_rate(&b, &a, &pair) + 100.0).abs() < 1e-9);
}

proptest! {
    /// A wall with a geometric normal n_w: fluid sliding along it (v_i ⊥ n_w, wall at rest)
    /// sees the mirrored state of its own velocity on every pair axis, so p* = p_i exactly,
    /// whatever the pair's obliqueness: no acoustic drag. Moving into the wall raises p* above
    /// p_i (the linearised jump ρc(u_L − u_R)/2 > 0), moving away lowers it.
    #[test]
    fn geometric_wall_mirror_exerts_no_drag_on_sliding_fluid(
        a in particle(), x in offset(), f in 1e3..1e6f64, angle in 0.0..std::f64::consts::TAU,
        speed in 0.1..5.0f64, depth in 0.001..0.05f64,
    ) {
        let eos = LinearEos::new(1000.0, 30.0, 0.0);
        let s = RiemannSph::<f64, 2, _, _, _>::new(eos, LinearisedRiemann, NoViscosity, 0.02);
        let n_w = V2::new(angle.cos(), angle.sin());
        let tangent = V2::new(-n_w.y, n_w.x);
        let mut wall = ParticleData::new(V2::zeros(), 1000.0, 0.0, a.mass, 30.0);
        wall.normal = n_w * depth;
        let (pij, _) = pairs(x, f);
        let sliding = ParticleData { vel: tangent * speed, v0: tangent * speed, ..a };
        let w = s.wall_pair(&sliding, &wall, &pij);
        let expect = pij.grad_w() * (-2.0 * a.p * wall.mass / (a.rho * a.rho));
        let scale = expect.norm() + 2.0 * a.rho * 30.0 * speed * pij.grad_w().norm() * wall.mass / (a.rho * a.rho);
        prop_assert!((w.acc - expect).norm() <= 64.0 * EPS * scale, "{:?} vs {expect:?}", w.acc);
        // approaching along −n_w, for a pair that points into the wall (n·n_w < 0): the
        // pressure term −2 p* V_j ∇W/ρ_i measures p*, which must grow with the approach
        let n = pair_axis(&pij);
        prop_assume!(n.dot(&n_w) < -0.1);
        let into = ParticleData { vel: n_w * (-speed), v0: n_w * (-speed), ..a };
        let away = ParticleData { vel: n_w * speed, v0: n_w * speed, ..a };
        let p_star = |q: &ParticleData<f64, 2>| -s.wall_pair(q, &wall, &pij).acc.dot(&pij.grad_w());
        prop_assert!(p_star(&into) > p_star(&sliding) && p_star(&sliding) > p_star(&away));
    }
}
