//! SPH smoothing kernels W(r, h) in 1D, 2D and 3D.
//!
//! A kernel is a zero-sized type implementing [`Kernel`]: a dimensionless shape f(q), q = r/h,
//! with compact support q ≤ κ, and a normalisation α_d per dimension so that
//! W(r, h) = α_d / h^d · f(r/h) integrates to one (lecture, "Weight function W": compactly
//! supported, normalised, radial, decreasing, at least C¹).
//!
//! From the shape follow dW/dr, the gradient ∇_i W_ij = (dW/dr) x_ij / r and the lecture's
//! F(r) with ∇_i W(x_ij) = −x_ij F(|x_ij|) (section "2nd order derivatives"), which stays finite
//! at r = 0 so that coincident particles never produce a NaN.
//!
//! ```
//! use sph_kernels::{Kernel, WendlandC2, ScaledKernel};
//! use sph_core::Vector;
//!
//! let h = 0.02_f64;
//! // W(0, h) in 2D is α_2 / h² = 7 / (4π h²)
//! let w0 = WendlandC2.w::<f64, 2>(0.0, h);
//! assert!((w0 - 7.0 / (4.0 * std::f64::consts::PI * h * h)).abs() < 1e-9 * w0);
//! // zero outside the support radius κh = 2h
//! assert_eq!(WendlandC2.w::<f64, 2>(2.0 * h + 1e-12, h), 0.0);
//! // pair loops use the cached form: same values, no powi per pair
//! let k = ScaledKernel::<WendlandC2, f64, 2>::new(h);
//! let x_ij = Vector::<f64, 2>::new(0.01, 0.005);
//! let g = k.grad(&x_ij, x_ij.norm());
//! assert!((g - WendlandC2.grad_w::<f64, 2>(&x_ij, h)).norm() < 1e-9 * g.norm());
//! ```

mod kernels;
mod scaled;

pub use kernels::{CubicSpline, Gaussian, QuinticSpline, WendlandC2, WendlandC4};
pub use scaled::ScaledKernel;

use sph_core::{Real, SphError, Vector};

/// A radial smoothing kernel, given by its dimensionless shape f(q), q = r/h.
///
/// W(r, h) = α_d h^{−d} f(r/h), with f(q) = 0 for q > κ ([`Kernel::SUPPORT`]).
/// Implementors supply the shape, its derivative and the normalisation; the provided methods
/// give W, dW/dr, ∇W and F in any dimension and float type.
pub trait Kernel: Copy + Clone + Default + std::fmt::Debug + Send + Sync + 'static {
    /// The name used in scene files (`kernel = "wendland-c2"`).
    const NAME: &'static str;
    /// Support factor κ: W = 0 for r > κh.
    const SUPPORT: f64;
    /// Points q where the shape changes its piecewise formula (not counting q = κ).
    const JOINS: &'static [f64];
    /// Whether the shape reaches zero continuously, with zero slope, at q = κ (false for the
    /// truncated Gaussian, which jumps by e^{−9} there).
    const SMOOTH_AT_SUPPORT: bool = true;

    /// Normalisation α_d for dimension `dim` ∈ {1, 2, 3}.
    fn norm(dim: usize) -> f64;
    /// Shape f(q), zero for q > κ.
    fn shape<T: Real>(q: T) -> T;
    /// Derivative df/dq.
    fn shape_dq<T: Real>(q: T) -> T;
    /// (df/dq) / q, evaluated without dividing by q near q = 0 (finite limit there).
    fn shape_dq_over_q<T: Real>(q: T) -> T;

    /// Support radius κh.
    #[inline(always)]
    fn support_radius<T: Real>(&self, h: T) -> T {
        T::lit(Self::SUPPORT) * h
    }

    /// W(r, h) in `D` dimensions.
    #[inline]
    fn w<T: Real, const D: usize>(&self, r: T, h: T) -> T {
        T::lit(Self::norm(D)) / h.powi(D as i32) * Self::shape(r / h)
    }

    /// dW/dr in `D` dimensions (≤ 0).
    #[inline]
    fn dw_dr<T: Real, const D: usize>(&self, r: T, h: T) -> T {
        T::lit(Self::norm(D)) / h.powi(D as i32 + 1) * Self::shape_dq(r / h)
    }

    /// F(r) = −(dW/dr)/r ≥ 0, so that ∇_i W(x_ij) = −x_ij F(|x_ij|); finite at r = 0.
    #[inline]
    fn f<T: Real, const D: usize>(&self, r: T, h: T) -> T {
        -T::lit(Self::norm(D)) / h.powi(D as i32 + 2) * Self::shape_dq_over_q(r / h)
    }

    /// ∇_i W_ij for x_ij = x_i − x_j: (dW/dr) x_ij / r = −x_ij F(r). Zero at x_ij = 0.
    #[inline]
    fn grad_w<T: Real, const D: usize>(&self, x_ij: &Vector<T, D>, h: T) -> Vector<T, D> {
        x_ij * (-self.f::<T, D>(x_ij.norm(), h))
    }
}

/// The kernels a scene can name, for run-time selection followed by static dispatch. With the
/// `serde` feature it (de)serialises as the scene word, [`KernelName::as_str`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum KernelName {
    /// [`WendlandC2`], `wendland-c2`.
    WendlandC2,
    /// [`WendlandC4`], `wendland-c4`.
    WendlandC4,
    /// [`Gaussian`], `gaussian`.
    Gaussian,
    /// [`QuinticSpline`], `quintic-spline`.
    QuinticSpline,
    /// [`CubicSpline`], `cubic-spline`.
    CubicSpline,
}

/// A computation generic over the kernel type, run by [`KernelName::visit`].
///
/// This turns a kernel chosen by name at run time into a monomorphised call, so the pair loop
/// inside `visit` has no trait-object call per pair.
pub trait KernelVisitor {
    /// What the computation returns.
    type Output;
    /// Run with the concrete kernel `K`.
    fn visit<K: Kernel>(self, kernel: K) -> Self::Output;
}

impl KernelName {
    /// Every kernel, in a fixed order.
    pub const ALL: [KernelName; 5] = [
        KernelName::WendlandC2,
        KernelName::WendlandC4,
        KernelName::Gaussian,
        KernelName::QuinticSpline,
        KernelName::CubicSpline,
    ];

    /// The scene-file name.
    pub fn as_str(self) -> &'static str {
        match self {
            KernelName::WendlandC2 => WendlandC2::NAME,
            KernelName::WendlandC4 => WendlandC4::NAME,
            KernelName::Gaussian => Gaussian::NAME,
            KernelName::QuinticSpline => QuinticSpline::NAME,
            KernelName::CubicSpline => CubicSpline::NAME,
        }
    }

    /// Parse a scene-file name; the error lists the valid names.
    pub fn parse(name: &str) -> Result<Self, SphError> {
        Self::ALL
            .into_iter()
            .find(|k| k.as_str() == name)
            .ok_or_else(|| {
                SphError::invalid(
                    "kernel",
                    format!(
                        "unknown kernel `{name}`; expected one of {}",
                        Self::ALL.map(|k| k.as_str()).join(", ")
                    ),
                )
            })
    }

    /// Support factor κ of the named kernel.
    pub fn support(self) -> f64 {
        struct S;
        impl KernelVisitor for S {
            type Output = f64;
            fn visit<K: Kernel>(self, _: K) -> f64 {
                K::SUPPORT
            }
        }
        self.visit(S)
    }

    /// Run `v` with the concrete kernel type.
    pub fn visit<V: KernelVisitor>(self, v: V) -> V::Output {
        match self {
            KernelName::WendlandC2 => v.visit(WendlandC2),
            KernelName::WendlandC4 => v.visit(WendlandC4),
            KernelName::Gaussian => v.visit(Gaussian),
            KernelName::QuinticSpline => v.visit(QuinticSpline),
            KernelName::CubicSpline => v.visit(CubicSpline),
        }
    }
}

impl std::fmt::Display for KernelName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for KernelName {
    type Err = SphError;
    fn from_str(s: &str) -> Result<Self, SphError> {
        Self::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_is_rejected() {
        for k in KernelName::ALL {
            assert_eq!(KernelName::parse(k.as_str()).unwrap(), k);
        }
        let e = KernelName::parse("wendland").unwrap_err().to_string();
        assert!(e.contains("kernel") && e.contains("wendland-c2"), "{e}");
        assert_eq!(KernelName::QuinticSpline.support(), 3.0);
    }
}
