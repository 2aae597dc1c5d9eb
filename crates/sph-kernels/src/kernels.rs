//! The kernel shapes. Each doc comment gives f(q), its support and α_d with the source.

use crate::Kernel;
use sph_core::Real;
use std::f64::consts::PI;

/// erf(3), for the normalisation of the truncated Gaussian.
const ERF_3: f64 = 0.999_977_909_503_001_4;
/// e^{−9} = exp(−κ²) for κ = 3.
const EXP_M9: f64 = 1.234_098_040_866_795_5e-4;

#[inline(always)]
fn c<T: Real>(x: f64) -> T {
    T::lit(x)
}

/// Wendland C2 kernel (Wendland 1995; the lecture's "polynomial type"):
/// f(q) = (1 − q/2)⁴ (2q + 1) for 0 ≤ q ≤ 2.
///
/// α_1 = 3/4, α_2 = 7/(4π), α_3 = 21/(16π). The 1D constant normalises the same shape on the
/// line (it is positive definite only in 2D and 3D, but remains a valid C² smoothing function).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WendlandC2;

impl Kernel for WendlandC2 {
    fn name(&self) -> &'static str {
        "wendland-c2"
    }
    fn support(&self) -> f64 {
        2.0
    }

    fn norm(&self, dim: usize) -> f64 {
        match dim {
            1 => 3.0 / 4.0,
            2 => 7.0 / (4.0 * PI),
            _ => 21.0 / (16.0 * PI),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(&self, q: T) -> T {
        if q >= c(2.0) {
            return T::zero();
        }
        let a = T::one() - q * c(0.5);
        let a2 = a * a;
        a2 * a2 * (q * c(2.0) + T::one())
    }
    #[inline(always)]
    fn shape_dq<T: Real>(&self, q: T) -> T {
        q * self.shape_dq_over_q(q)
    }
    /// f'(q)/q = −5 (1 − q/2)³.
    #[inline(always)]
    fn shape_dq_over_q<T: Real>(&self, q: T) -> T {
        if q >= c(2.0) {
            return T::zero();
        }
        let a = T::one() - q * c(0.5);
        -(a * a * a) * c(5.0)
    }
}

/// Wendland C4 kernel (Wendland 1995; Dehnen & Aly 2012):
/// f(q) = (1 − q/2)⁶ (35q²/12 + 3q + 1) for 0 ≤ q ≤ 2.
///
/// α_1 = 27/32, α_2 = 9/(4π), α_3 = 495/(256π).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WendlandC4;

impl Kernel for WendlandC4 {
    fn name(&self) -> &'static str {
        "wendland-c4"
    }
    fn support(&self) -> f64 {
        2.0
    }

    fn norm(&self, dim: usize) -> f64 {
        match dim {
            1 => 27.0 / 32.0,
            2 => 9.0 / (4.0 * PI),
            _ => 495.0 / (256.0 * PI),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(&self, q: T) -> T {
        if q >= c(2.0) {
            return T::zero();
        }
        let a = T::one() - q * c(0.5);
        let a3 = a * a * a;
        a3 * a3 * (q * q * c(35.0 / 12.0) + q * c(3.0) + T::one())
    }
    #[inline(always)]
    fn shape_dq<T: Real>(&self, q: T) -> T {
        q * self.shape_dq_over_q(q)
    }
    /// f'(q)/q = −(14/3)(1 − q/2)⁵ (1 + 5q/2).
    #[inline(always)]
    fn shape_dq_over_q<T: Real>(&self, q: T) -> T {
        if q >= c(2.0) {
            return T::zero();
        }
        let a = T::one() - q * c(0.5);
        let a2 = a * a;
        -(a2 * a2 * a) * (T::one() + q * c(2.5)) * c(14.0 / 3.0)
    }
}

/// Gaussian kernel f(q) = e^{−q²}, truncated at q = 3 and renormalised over the truncated
/// support (the lecture's "Gaussian type", cut-off radius 3h).
///
/// α_1 = 1/(√π erf 3), α_2 = 1/(π (1 − e^{−9})), α_3 = 1/(π^{3/2} erf 3 − 6π e^{−9}).
/// The truncation leaves a jump of e^{−9} ≈ 1.2·10⁻⁴ (relative to f(0)) at q = 3.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Gaussian;

impl Kernel for Gaussian {
    fn name(&self) -> &'static str {
        "gaussian"
    }
    fn support(&self) -> f64 {
        3.0
    }
    fn smooth_at_support(&self) -> bool {
        false
    }

    fn norm(&self, dim: usize) -> f64 {
        match dim {
            1 => 1.0 / (PI.sqrt() * ERF_3),
            2 => 1.0 / (PI * (1.0 - EXP_M9)),
            _ => 1.0 / (PI.powf(1.5) * ERF_3 - 6.0 * PI * EXP_M9),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(&self, q: T) -> T {
        if q > c(3.0) {
            return T::zero();
        }
        (-(q * q)).exp()
    }
    #[inline(always)]
    fn shape_dq<T: Real>(&self, q: T) -> T {
        q * self.shape_dq_over_q(q)
    }
    /// f'(q)/q = −2 e^{−q²}.
    #[inline(always)]
    fn shape_dq_over_q<T: Real>(&self, q: T) -> T {
        if q > c(3.0) {
            return T::zero();
        }
        -(-(q * q)).exp() * c(2.0)
    }
}

/// Quintic spline (Morris, Fox & Zhu 1997; the lecture's "spline kernels"), support 3h:
/// f(q) = (3−q)⁵ − 6(2−q)⁵ + 15(1−q)⁵ on \[0,1\], (3−q)⁵ − 6(2−q)⁵ on \[1,2\], (3−q)⁵ on \[2,3\].
///
/// α_1 = 1/120, α_2 = 7/(478π), α_3 = 1/(120π).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QuinticSpline;

impl Kernel for QuinticSpline {
    fn name(&self) -> &'static str {
        "quintic-spline"
    }
    fn support(&self) -> f64 {
        3.0
    }
    fn joins(&self) -> &'static [f64] {
        &[1.0, 2.0]
    }

    fn norm(&self, dim: usize) -> f64 {
        match dim {
            1 => 1.0 / 120.0,
            2 => 7.0 / (478.0 * PI),
            _ => 1.0 / (120.0 * PI),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(&self, q: T) -> T {
        let p5 = |x: T| {
            let x2 = x * x;
            x2 * x2 * x
        };
        if q >= c(3.0) {
            T::zero()
        } else if q >= c(2.0) {
            p5(c::<T>(3.0) - q)
        } else if q >= T::one() {
            p5(c::<T>(3.0) - q) - p5(c::<T>(2.0) - q) * c(6.0)
        } else {
            p5(c::<T>(3.0) - q) - p5(c::<T>(2.0) - q) * c(6.0) + p5(T::one() - q) * c(15.0)
        }
    }
    #[inline(always)]
    fn shape_dq<T: Real>(&self, q: T) -> T {
        let p4 = |x: T| {
            let x2 = x * x;
            x2 * x2
        };
        if q >= c(3.0) {
            T::zero()
        } else if q >= c(2.0) {
            -p4(c::<T>(3.0) - q) * c(5.0)
        } else if q >= T::one() {
            -p4(c::<T>(3.0) - q) * c(5.0) + p4(c::<T>(2.0) - q) * c(30.0)
        } else {
            q * self.shape_dq_over_q(q)
        }
    }
    /// On [0, 1], f'(q)/q = −120 + 120q² − 50q³ (expanded, so no division near q = 0).
    #[inline(always)]
    fn shape_dq_over_q<T: Real>(&self, q: T) -> T {
        if q >= T::one() {
            self.shape_dq(q) / q
        } else {
            let q2 = q * q;
            c::<T>(-120.0) + q2 * c(120.0) - q2 * q * c(50.0)
        }
    }
}

/// Cubic B-spline (Monaghan & Lattanzio 1985), support 2h:
/// f(q) = 1 − 3q²/2 + 3q³/4 on \[0,1\], (2−q)³/4 on \[1,2\].
///
/// α_1 = 2/3, α_2 = 10/(7π), α_3 = 1/π.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CubicSpline;

impl Kernel for CubicSpline {
    fn name(&self) -> &'static str {
        "cubic-spline"
    }
    fn support(&self) -> f64 {
        2.0
    }
    fn joins(&self) -> &'static [f64] {
        &[1.0]
    }

    fn norm(&self, dim: usize) -> f64 {
        match dim {
            1 => 2.0 / 3.0,
            2 => 10.0 / (7.0 * PI),
            _ => 1.0 / PI,
        }
    }
    #[inline(always)]
    fn shape<T: Real>(&self, q: T) -> T {
        if q >= c(2.0) {
            T::zero()
        } else if q >= T::one() {
            let a = c::<T>(2.0) - q;
            a * a * a * c(0.25)
        } else {
            T::one() - q * q * c(1.5) + q * q * q * c(0.75)
        }
    }
    #[inline(always)]
    fn shape_dq<T: Real>(&self, q: T) -> T {
        if q >= c(2.0) {
            T::zero()
        } else if q >= T::one() {
            let a = c::<T>(2.0) - q;
            -a * a * c(0.75)
        } else {
            q * self.shape_dq_over_q(q)
        }
    }
    /// On [0, 1], f'(q)/q = −3 + 9q/4.
    #[inline(always)]
    fn shape_dq_over_q<T: Real>(&self, q: T) -> T {
        if q >= T::one() {
            self.shape_dq(q) / q
        } else {
            c::<T>(-3.0) + q * c(2.25)
        }
    }
}
