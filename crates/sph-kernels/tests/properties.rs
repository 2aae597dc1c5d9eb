//! Property tests of every kernel in every dimension (issue 2, "sph-kernels").
//!
//! Reference values here never come from the code under test: normalisation and second moments
//! are checked against quadrature and against exact integrals of the published piecewise
//! polynomials, written out again below in a different algebraic form.

use proptest::prelude::*;
use sph_core::{Real, Vector};
use sph_kernels::{
    CubicSpline, Gaussian, Kernel, QuinticSpline, ScaledKernel, WendlandC2, WendlandC4,
};
use std::f64::consts::PI;

/// Surface of the unit sphere in d dimensions (the radial measure of ∫ dV).
fn sphere(d: usize) -> f64 {
    match d {
        1 => 2.0,
        2 => 2.0 * PI,
        _ => 4.0 * PI,
    }
}

/// 8-point Gauss–Legendre nodes and weights on [−1, 1].
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// ∫_a^b g by composite 8-point Gauss–Legendre on `panels` panels. Exact (to round-off) for
/// polynomials up to degree 15 on each panel; for e^{−q²} on panels of width ≤ 0.05 the error
/// bound (b−a) w^16 max|g^(16)| / (16! · 2^16-ish) is below 1e−20.
fn gauss_legendre(g: impl Fn(f64) -> f64, a: f64, b: f64, panels: usize) -> f64 {
    let w = (b - a) / panels as f64;
    (0..panels)
        .map(|p| {
            let lo = a + p as f64 * w;
            GL8.iter()
                .map(|(x, wt)| wt * g(lo + 0.5 * w * (x + 1.0)))
                .sum::<f64>()
                * 0.5
                * w
        })
        .sum()
}

/// ∫ over the kernel support of g(r) dV in d dimensions, split at the kernel's joins so each
/// panel sees one smooth piece.
fn radial_integral<K: Kernel + Default>(d: usize, h: f64, g: impl Fn(f64) -> f64) -> f64 {
    let mut breaks = vec![0.0];
    breaks.extend(K::default().joins().iter().copied());
    breaks.push(K::default().support());
    breaks
        .windows(2)
        .map(|ab| {
            gauss_legendre(
                |r| sphere(d) * r.powi(d as i32 - 1) * g(r),
                ab[0] * h,
                ab[1] * h,
                60,
            )
        })
        .sum()
}

/// ∫_lo^hi q^m (a − q)^n dq, exactly: with u = a − q it is ∫_{a−hi}^{a−lo} (a − u)^m u^n du,
/// and (a − u)^m is expanded binomially (m ≤ 4 here, so few terms and little cancellation).
fn int_mono_pow(m: i32, a: f64, n: i32, lo: f64, hi: f64) -> f64 {
    let (ulo, uhi) = (a - hi, a - lo);
    let mut s = 0.0;
    let mut binom = 1.0;
    for k in 0..=m {
        // term C(m,k) a^(m−k) (−u)^k u^n
        let p = n + k + 1;
        s += binom * a.powi(m - k) * (-1f64).powi(k) * (uhi.powi(p) - ulo.powi(p)) / p as f64;
        binom = binom * (m - k) as f64 / (k + 1) as f64;
    }
    s
}

/// erf by its Taylor series (independent of the constant used in the crate).
fn erf_series(x: f64) -> f64 {
    let mut term = x;
    let mut s = x;
    for n in 1..200 {
        term *= -x * x / n as f64;
        s += term / (2 * n + 1) as f64;
    }
    2.0 / PI.sqrt() * s
}

/// Exact ∫_0^κ q^m f(q) dq for each kernel's published shape, written as Σ c (a − q)^n.
fn exact_shape_moment(name: &str, m: i32) -> f64 {
    match name {
        // (1 − q/2)^4 (2q + 1) = [5 (2 − q)^4 − 2 (2 − q)^5] / 16
        "wendland-c2" => {
            (5.0 * int_mono_pow(m, 2.0, 4, 0.0, 2.0) - 2.0 * int_mono_pow(m, 2.0, 5, 0.0, 2.0))
                / 16.0
        }
        // (1 − q/2)^6 (35q²/12 + 3q + 1) = u^6/64 (56/3 − 44u/3 + 35u²/12), u = 2 − q
        "wendland-c4" => {
            (56.0 / 3.0 * int_mono_pow(m, 2.0, 6, 0.0, 2.0)
                - 44.0 / 3.0 * int_mono_pow(m, 2.0, 7, 0.0, 2.0)
                + 35.0 / 12.0 * int_mono_pow(m, 2.0, 8, 0.0, 2.0))
                / 64.0
        }
        // (2 − q)^3/4 − (1 − q)^3 on [0,1], (2 − q)^3/4 on [1,2]
        "cubic-spline" => {
            0.25 * int_mono_pow(m, 2.0, 3, 0.0, 2.0) - int_mono_pow(m, 1.0, 3, 0.0, 1.0)
        }
        "quintic-spline" => {
            int_mono_pow(m, 3.0, 5, 0.0, 3.0) - 6.0 * int_mono_pow(m, 2.0, 5, 0.0, 2.0)
                + 15.0 * int_mono_pow(m, 1.0, 5, 0.0, 1.0)
        }
        // ∫_0^3 q^m e^{−q²} dq, closed forms (integration by parts)
        "gaussian" => {
            let e = (-9.0f64).exp();
            let erf3 = erf_series(3.0);
            match m {
                0 => PI.sqrt() / 2.0 * erf3,
                1 => 0.5 * (1.0 - e),
                2 => PI.sqrt() / 4.0 * erf3 - 1.5 * e,
                3 => 0.5 * (1.0 - 10.0 * e),
                4 => 3.0 * PI.sqrt() / 8.0 * erf3 - e * (13.5 + 2.25),
                _ => unreachable!("moment order"),
            }
        }
        _ => unreachable!("kernel name"),
    }
}

/// Largest |f'''(q)| of any shape here, bounded by hand from the piecewise formulas
/// (quintic spline: |f'''| ≤ 720; the others are far smaller).
const SHAPE_D3_BOUND: f64 = 1.0e3;

fn check_kernel<K: Kernel + Default, const D: usize>() {
    let k = K::default();
    let h = 0.37;
    // Normalisation ∫ W dV = 1. Quadrature is exact to round-off for the polynomial kernels
    // and below 1e−20 for the Gaussian (see gauss_legendre), so 1e−12 is the round-off level
    // of ~500 weighted terms.
    let integral = radial_integral::<K>(D, h, |r| k.w::<f64, D>(r, h));
    assert!(
        (integral - 1.0).abs() < 1e-12,
        "{} {}D: ∫W dV = {integral}",
        K::default().name(),
        D
    );

    // The published shape integrates to 1/(α_d S_d) exactly: checks α_d against algebra, not
    // against quadrature of the code.
    let exact =
        K::default().norm(D) * sphere(D) * exact_shape_moment(K::default().name(), D as i32 - 1);
    assert!(
        (exact - 1.0).abs() < 1e-12,
        "{} {}D: α_d S_d ∫ q^(d−1) f = {exact}",
        K::default().name(),
        D
    );

    // Second moment ∫ r² W dV = h² α_d S_d ∫ q^(d+1) f(q) dq.
    let m2 = radial_integral::<K>(D, h, |r| r * r * k.w::<f64, D>(r, h));
    let m2_exact = h
        * h
        * K::default().norm(D)
        * sphere(D)
        * exact_shape_moment(K::default().name(), D as i32 + 1);
    assert!(
        ((m2 - m2_exact) / m2_exact).abs() < 1e-11,
        "{} {}D: second moment {m2} vs exact {m2_exact}",
        K::default().name(),
        D
    );

    // C¹ continuity at the piecewise joins: value and slope agree on both sides within
    // |f''| · 2η, with η = 1e−9 and |f''| ≤ 400 for these shapes → 1e−6.
    let mut joins: Vec<f64> = K::default().joins().to_vec();
    if K::default().smooth_at_support() {
        joins.push(K::default().support());
    }
    for q in joins {
        let (l, r) = (q * (1.0 - 1e-9), q * (1.0 + 1e-9));
        assert!(
            (K::default().shape(l) - K::default().shape(r)).abs() < 1e-6,
            "{} f jumps at q = {q}",
            K::default().name()
        );
        assert!(
            (K::default().shape_dq(l) - K::default().shape_dq(r)).abs() < 1e-6,
            "{} f' jumps at q = {q}",
            K::default().name()
        );
    }

    // F(0) is finite and positive: coincident particles give a zero gradient, never a NaN.
    let f0 = k.f::<f64, D>(0.0, h);
    assert!(f0.is_finite() && f0 > 0.0);
    assert_eq!(
        k.grad_w::<f64, D>(&Vector::<f64, D>::zeros(), h),
        Vector::<f64, D>::zeros()
    );
}

macro_rules! kernel_suite {
    ($modname:ident, $K:ty) => {
        mod $modname {
            use super::*;

            #[test]
            fn integrals_moments_continuity() {
                check_kernel::<$K, 1>();
                check_kernel::<$K, 2>();
                check_kernel::<$K, 3>();
            }

            proptest! {
                #![proptest_config(ProptestConfig::with_cases(256))]

                #[test]
                fn support_sign_monotone(q1 in 0.0f64..4.0, q2 in 0.0f64..4.0, h in 1e-3f64..1e2) {
                    let k = <$K>::default();
                    let (lo, hi) = if q1 < q2 { (q1, q2) } else { (q2, q1) };
                    for d in 1..=3usize {
                        let (wl, wh, dw) = match d {
                            1 => (k.w::<f64, 1>(lo * h, h), k.w::<f64, 1>(hi * h, h), k.dw_dr::<f64, 1>(hi * h, h)),
                            2 => (k.w::<f64, 2>(lo * h, h), k.w::<f64, 2>(hi * h, h), k.dw_dr::<f64, 2>(hi * h, h)),
                            _ => (k.w::<f64, 3>(lo * h, h), k.w::<f64, 3>(hi * h, h), k.dw_dr::<f64, 3>(hi * h, h)),
                        };
                        prop_assert!(wl >= 0.0 && wh >= 0.0, "negative W");
                        prop_assert!(wl >= wh, "not monotone: W({lo}) = {wl} < W({hi}) = {wh}");
                        prop_assert!(dw <= 0.0, "dW/dr > 0 at q = {hi}");
                        if hi > <$K>::default().support() {
                            prop_assert_eq!(wh, 0.0);
                            prop_assert_eq!(dw, 0.0);
                        }
                    }
                }

                #[test]
                fn derivative_matches_finite_difference(q in 0.01f64..3.2, h in 1e-2f64..1e1) {
                    let k = <$K>::default();
                    let kappa = <$K>::default().support();
                    // Central differences are not valid across the truncation jump.
                    prop_assume!(<$K>::default().smooth_at_support() || (q - kappa).abs() > 1e-3);
                    let delta = 1e-5;
                    let r = q * h;
                    let fd = (k.w::<f64, 2>(r + delta * h, h) - k.w::<f64, 2>(r - delta * h, h)) / (2.0 * delta * h);
                    let exact = k.dw_dr::<f64, 2>(r, h);
                    // |error| ≤ scale · (δ² max|f'''| / 6 + 2 ε f(0) / δ), scale = α_2 / h³.
                    let scale = <$K>::default().norm(2) / h.powi(3);
                    let tol = scale * (delta * delta * SHAPE_D3_BOUND / 6.0
                        + 4.0 * f64::EPSILON * <$K>::default().shape(0.0f64) / delta);
                    prop_assert!((fd - exact).abs() <= tol, "q = {q}: fd {fd} vs dW/dr {exact} (tol {tol})");
                }

                #[test]
                fn gradient_antisymmetric_and_radial(x in -3.0f64..3.0, y in -3.0f64..3.0, z in -3.0f64..3.0, h in 0.1f64..2.0) {
                    let k = <$K>::default();
                    let xij = Vector::<f64, 3>::new(x, y, z) * h;
                    let gi = k.grad_w::<f64, 3>(&xij, h);
                    let gj = k.grad_w::<f64, 3>(&(-xij), h);
                    // ∇_i W_ij = −∇_j W_ij: exact, the formula is odd in x_ij.
                    prop_assert_eq!(gi, -gj);
                    // Radial: ∇W = (dW/dr) x̂, so |∇W| = |dW/dr| and ∇W ∥ x_ij.
                    let r = xij.norm();
                    let dw = k.dw_dr::<f64, 3>(r, h);
                    let scale = <$K>::default().norm(3) / h.powi(4) * 100.0;
                    prop_assert!((gi.norm() - dw.abs()).abs() <= 1e-13 * scale);
                    prop_assert!(gi.cross(&xij).norm() <= 1e-13 * scale * r);
                    // A rotation of x_ij rotates the gradient with it (axis permutation here).
                    let rot = Vector::<f64, 3>::new(z, x, y) * h;
                    let grot = k.grad_w::<f64, 3>(&rot, h);
                    prop_assert!((grot - Vector::<f64, 3>::new(gi.z, gi.x, gi.y)).norm() <= 1e-13 * scale);
                    // The cached ScaledKernel gives the same gradient.
                    let sk = ScaledKernel::<$K, f64, 3>::new(h);
                    prop_assert!((sk.grad(&xij, r) - gi).norm() <= 1e-13 * scale);
                }

                #[test]
                fn f32_agrees_with_f64(q in 0.0f64..3.5, h in 1e-2f64..1e1) {
                    let k = <$K>::default();
                    let r = q * h;
                    let w64 = k.w::<f64, 3>(r, h);
                    let w32 = k.w::<f32, 3>(r as f32, h as f32) as f64;
                    let g64 = k.dw_dr::<f64, 3>(r, h);
                    let g32 = k.dw_dr::<f32, 3>(r as f32, h as f32) as f64;
                    // Rounding bound: q carries ≤ 2 ε32 from rounding r and h, moving W by
                    // ≤ 2 ε32 q |W'| ≤ 2 ε32 κ max|f'| scale; the ≤ 20 float operations of a shape
                    // with terms up to 7 f(0) in size (quintic) add ≤ 140 ε32 f(0) scale. 256 ε32
                    // times the kernel's maximum covers both.
                    let eps = f32::EPSILON as f64;
                    let near_jump = !<$K>::default().smooth_at_support() && (q - 3.0).abs() < 1e-5;
                    if !near_jump {
                        let wmax = k.w::<f64, 3>(0.0, h);
                        prop_assert!((w64 - w32).abs() <= 256.0 * eps * wmax, "W: {w64} vs {w32}");
                        let gmax = <$K>::default().norm(3) / h.powi(4) * 150.0;
                        prop_assert!((g64 - g32).abs() <= 256.0 * eps * gmax, "dW/dr: {g64} vs {g32}");
                    }
                }

                #[test]
                fn normalisation_holds_for_any_h(h in 1e-3f64..1e3) {
                    let k = <$K>::default();
                    let i1 = radial_integral::<$K>(1, h, |r| k.w::<f64, 1>(r, h));
                    let i2 = radial_integral::<$K>(2, h, |r| k.w::<f64, 2>(r, h));
                    let i3 = radial_integral::<$K>(3, h, |r| k.w::<f64, 3>(r, h));
                    for i in [i1, i2, i3] {
                        prop_assert!((i - 1.0).abs() < 1e-12, "∫W dV = {i} at h = {h}");
                    }
                }
            }
        }
    };
}

kernel_suite!(wendland_c2, WendlandC2);
kernel_suite!(wendland_c4, WendlandC4);
kernel_suite!(gaussian, Gaussian);
kernel_suite!(quintic_spline, QuinticSpline);
kernel_suite!(cubic_spline, CubicSpline);

/// The same shape must not depend on the float type's conversion of literals: f32 W(0) for the
/// Wendland C2 kernel in 2D is 7/(4π h²) to f32 precision.
#[test]
fn wendland_peak_value_f32() {
    let h = 0.5f32;
    let w0 = WendlandC2.w::<f32, 2>(0.0, h);
    let exact = 7.0 / (4.0 * PI * 0.25);
    assert!(((w0 as f64 - exact) / exact).abs() < 4.0 * f32::EPSILON as f64);
    let _ = <f32 as Real>::EPSILON;
}
