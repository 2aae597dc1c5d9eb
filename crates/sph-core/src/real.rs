//! The float abstraction.

use nalgebra::RealField;

/// The floating-point type of a simulation: `f32` or `f64`.
///
/// Built on nalgebra's [`RealField`] (which supplies `sqrt`, `exp`, `powi`, `abs`, …) so that the
/// vector algebra works unchanged; only the conversions an SPH code needs all the time are added.
/// `num_traits::Float` is deliberately *not* a supertrait: both traits define `sqrt`, `abs`, …, and
/// the duplicate methods would make every call on a generic `T` ambiguous.
pub trait Real: RealField + Copy + Default + Send + Sync + std::fmt::Display + 'static {
    /// Machine epsilon of the type (distance from 1 to the next representable number).
    const EPSILON: Self;
    /// Number of bits in the mantissa, including the implicit one (24 for `f32`, 53 for `f64`).
    const MANTISSA_DIGITS: u32;
    /// Convert an `f64` literal or parameter (rounding to nearest for `f32`).
    fn lit(x: f64) -> Self;
    /// Convert to `f64` (exact for both implementations).
    fn to_f64(self) -> f64;
    /// Whether the value is neither infinite nor NaN.
    fn is_finite(self) -> bool;
}

impl Real for f32 {
    const EPSILON: Self = f32::EPSILON;
    const MANTISSA_DIGITS: u32 = f32::MANTISSA_DIGITS;
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

impl Real for f64 {
    const EPSILON: Self = f64::EPSILON;
    const MANTISSA_DIGITS: u32 = f64::MANTISSA_DIGITS;
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip<T: Real>(x: f64) -> f64 {
        T::lit(x).to_f64()
    }

    #[test]
    fn conversions_round_to_nearest() {
        assert_eq!(roundtrip::<f64>(0.1), 0.1);
        assert_eq!(roundtrip::<f32>(0.1), 0.1_f32 as f64);
        assert!(!<f32 as Real>::is_finite(f32::NAN));
        assert!(<f64 as Real>::is_finite(1e300));
        assert_eq!(<f32 as Real>::MANTISSA_DIGITS, 24);
    }
}
