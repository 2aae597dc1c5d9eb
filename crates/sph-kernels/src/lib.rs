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
/// W(r, h) = α_d h^{−d} f(r/h), with f(q) = 0 for q > κ ([`Kernel::support`]).
/// Implementors supply the shape, its derivative and the normalisation; the provided methods
/// give W, dW/dr, ∇W and F in any dimension and float type.
///
/// The five kernels are zero-sized types, so a pair loop generic over one of them compiles to
/// the shape alone. [`KernelName`] is a kernel too, chosen at run time: each evaluation matches
/// on the name (one predictable branch per call) and then runs the same shape code, so its
/// values are bit-identical to the static type's. The solver uses it for the kernels other than
/// the default, which keeps the build from compiling every solver once per kernel.
pub trait Kernel: Copy + Clone + std::fmt::Debug + Send + Sync + 'static {
    /// The name used in scene files (`kernel = "wendland-c2"`).
    fn name(&self) -> &'static str;
    /// Support factor κ: W = 0 for r > κh.
    fn support(&self) -> f64;
    /// Points q where the shape changes its piecewise formula (not counting q = κ).
    fn joins(&self) -> &'static [f64] {
        &[]
    }
    /// Whether the shape reaches zero continuously, with zero slope, at q = κ (false for the
    /// truncated Gaussian, which jumps by e^{−9} there).
    fn smooth_at_support(&self) -> bool {
        true
    }

    /// Normalisation α_d for dimension `dim` ∈ {1, 2, 3}.
    fn norm(&self, dim: usize) -> f64;
    /// Shape f(q), zero for q > κ.
    fn shape<T: Real>(&self, q: T) -> T;
    /// Derivative df/dq.
    fn shape_dq<T: Real>(&self, q: T) -> T;
    /// (df/dq) / q, evaluated without dividing by q near q = 0 (finite limit there).
    fn shape_dq_over_q<T: Real>(&self, q: T) -> T;

    /// Support radius κh.
    #[inline(always)]
    fn support_radius<T: Real>(&self, h: T) -> T {
        T::lit(self.support()) * h
    }

    /// W(r, h) in `D` dimensions.
    #[inline]
    fn w<T: Real, const D: usize>(&self, r: T, h: T) -> T {
        T::lit(self.norm(D)) / h.powi(D as i32) * self.shape(r / h)
    }

    /// dW/dr in `D` dimensions (≤ 0).
    #[inline]
    fn dw_dr<T: Real, const D: usize>(&self, r: T, h: T) -> T {
        T::lit(self.norm(D)) / h.powi(D as i32 + 1) * self.shape_dq(r / h)
    }

    /// F(r) = −(dW/dr)/r ≥ 0, so that ∇_i W(x_ij) = −x_ij F(|x_ij|); finite at r = 0.
    #[inline]
    fn f<T: Real, const D: usize>(&self, r: T, h: T) -> T {
        -T::lit(self.norm(D)) / h.powi(D as i32 + 2) * self.shape_dq_over_q(r / h)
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

/// `$e` with `$k` bound to the kernel that the name stands for: the one match on the name,
/// shared by the scene word, [`KernelName::visit`] and the run-time kernel.
macro_rules! by_name {
    ($name:expr, $k:ident => $e:expr) => {
        match $name {
            KernelName::WendlandC2 => {
                let $k = WendlandC2;
                $e
            }
            KernelName::WendlandC4 => {
                let $k = WendlandC4;
                $e
            }
            KernelName::Gaussian => {
                let $k = Gaussian;
                $e
            }
            KernelName::QuinticSpline => {
                let $k = QuinticSpline;
                $e
            }
            KernelName::CubicSpline => {
                let $k = CubicSpline;
                $e
            }
        }
    };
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
        by_name!(self, k => k.name())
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

    /// Run `v` with the concrete kernel type.
    pub fn visit<V: KernelVisitor>(self, v: V) -> V::Output {
        by_name!(self, k => v.visit(k))
    }
}

/// The named kernel, chosen at run time (see [`Kernel`]): every call matches on the name.
impl Kernel for KernelName {
    fn name(&self) -> &'static str {
        self.as_str()
    }
    fn support(&self) -> f64 {
        by_name!(self, k => k.support())
    }
    fn joins(&self) -> &'static [f64] {
        by_name!(self, k => k.joins())
    }
    fn smooth_at_support(&self) -> bool {
        by_name!(self, k => k.smooth_at_support())
    }
    fn norm(&self, dim: usize) -> f64 {
        by_name!(self, k => k.norm(dim))
    }
    #[inline(always)]
    fn shape<T: Real>(&self, q: T) -> T {
        by_name!(self, k => k.shape(q))
    }
    #[inline(always)]
    fn shape_dq<T: Real>(&self, q: T) -> T {
        by_name!(self, k => k.shape_dq(q))
    }
    #[inline(always)]
    fn shape_dq_over_q<T: Real>(&self, q: T) -> T {
        by_name!(self, k => k.shape_dq_over_q(q))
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

    /// The run-time kernel evaluates each named kernel's own code: the values are equal bit
    /// for bit, in both float types, across the support and its joins.
    #[test]
    fn the_named_kernel_evaluates_the_static_one_exactly() {
        struct Same(KernelName);
        impl KernelVisitor for Same {
            type Output = ();
            fn visit<K: Kernel>(self, k: K) {
                let n = self.0;
                assert_eq!(n.name(), k.name());
                assert_eq!(n.support(), k.support());
                assert_eq!(n.joins(), k.joins());
                assert_eq!(n.smooth_at_support(), k.smooth_at_support());
                for d in 1..=3 {
                    assert_eq!(n.norm(d), k.norm(d));
                }
                for i in 0..=400 {
                    let q = k.support() * 1.01 * i as f64 / 400.0;
                    assert_eq!(n.shape(q).to_bits(), k.shape(q).to_bits(), "{n} f({q})");
                    assert_eq!(
                        n.shape_dq(q).to_bits(),
                        k.shape_dq(q).to_bits(),
                        "{n} f'({q})"
                    );
                    assert_eq!(
                        n.shape_dq_over_q(q).to_bits(),
                        k.shape_dq_over_q(q).to_bits(),
                        "{n} f'/q({q})"
                    );
                    let q32 = q as f32;
                    assert_eq!(n.shape(q32).to_bits(), k.shape(q32).to_bits(), "{n} f32");
                }
            }
        }
        for n in KernelName::ALL {
            n.visit(Same(n));
        }
    }
}
