//! Equations of state for weakly compressible SPH.

use sph_core::Real;

/// p(ρ) and the speed of sound for weakly compressible flow.
pub trait EquationOfState<T: Real>: Copy + Send + Sync + std::fmt::Debug {
    /// Pressure p(ρ).
    fn pressure(&self, rho: T) -> T;
    /// Density ρ(p), the inverse of [`pressure`](Self::pressure).
    fn density(&self, p: T) -> T;
    /// Reference speed of sound c0.
    fn c0(&self) -> T;
    /// Reference density ρ0.
    fn rho0(&self) -> T;
    /// Exponent γ (1 for the linear law).
    fn gamma(&self) -> T;
    /// Local speed of sound c(ρ) = sqrt(dp/dρ).
    fn sound_speed(&self, rho: T) -> T;
}

/// x^n by repeated squaring, inline: the same products in the same order as the runtime
/// library's `powi` (compiler-rt's `__powidf2`, which `f64::powi` calls for an exponent not
/// known at compile time), so the result is bit for bit the same, without a call per particle
/// (the call was 2.8 % of a Taylor–Green run's time with the linear law, γ = 1).
#[inline(always)]
fn int_pow<T: Real>(x: T, n: i32) -> T {
    let (mut a, mut b, mut r) = (x, n, T::one());
    loop {
        if b & 1 != 0 {
            r *= a;
        }
        b /= 2;
        if b == 0 {
            break;
        }
        a *= a;
    }
    if n < 0 {
        T::one() / r
    } else {
        r
    }
}

/// Tait (Cole) equation p = b[(ρ/ρ0)^γ − 1] + p0 with b = c0² ρ0 / γ (lecture, "WCSPH";
/// Monaghan 1994). γ is an integer (7 for water) so the power is a few multiplications.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tait<T: Real> {
    rho0: T,
    inv_rho0: T,
    c0: T,
    b: T,
    gamma: i32,
    p0: T,
}

impl<T: Real> Tait<T> {
    /// Tait law with reference density `rho0`, reference sound speed `c0`, exponent `gamma`
    /// and background pressure `p0`.
    pub fn new(rho0: T, c0: T, gamma: i32, p0: T) -> Self {
        Self {
            rho0,
            inv_rho0: T::one() / rho0,
            c0,
            b: c0 * c0 * rho0 / T::lit(gamma as f64),
            gamma,
            p0,
        }
    }

    /// The stiffness b = c0² ρ0 / γ.
    pub fn b(&self) -> T {
        self.b
    }
}

impl<T: Real> EquationOfState<T> for Tait<T> {
    #[inline(always)]
    fn pressure(&self, rho: T) -> T {
        self.b * (int_pow(rho * self.inv_rho0, self.gamma) - T::one()) + self.p0
    }
    fn density(&self, p: T) -> T {
        self.rho0 * ((p - self.p0) / self.b + T::one()).powf(T::one() / T::lit(self.gamma as f64))
    }
    fn c0(&self) -> T {
        self.c0
    }
    fn rho0(&self) -> T {
        self.rho0
    }
    fn gamma(&self) -> T {
        T::lit(self.gamma as f64)
    }
    #[inline(always)]
    fn sound_speed(&self, rho: T) -> T {
        // c² = dp/dρ = c0² (ρ/ρ0)^(γ−1)
        self.c0 * int_pow(rho * self.inv_rho0, self.gamma - 1).sqrt()
    }
}

/// Linear equation of state p = c0² (ρ − ρ0) + p0 (the γ = 1 limit of Tait).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearEos<T: Real> {
    rho0: T,
    c0: T,
    p0: T,
}

impl<T: Real> LinearEos<T> {
    /// Linear law with reference density, sound speed and background pressure.
    pub fn new(rho0: T, c0: T, p0: T) -> Self {
        Self { rho0, c0, p0 }
    }
}

impl<T: Real> EquationOfState<T> for LinearEos<T> {
    #[inline(always)]
    fn pressure(&self, rho: T) -> T {
        self.c0 * self.c0 * (rho - self.rho0) + self.p0
    }
    fn density(&self, p: T) -> T {
        self.rho0 + (p - self.p0) / (self.c0 * self.c0)
    }
    fn c0(&self) -> T {
        self.c0
    }
    fn rho0(&self) -> T {
        self.rho0
    }
    fn gamma(&self) -> T {
        T::one()
    }
    #[inline(always)]
    fn sound_speed(&self, _rho: T) -> T {
        self.c0
    }
}

#[cfg(test)]
mod tests {
    /// [`int_pow`] is `powi` bit for bit, for the exponents an equation of state uses and
    /// negative ones, over densities around ρ0 and far from it.
    #[test]
    fn int_pow_is_powi_bit_for_bit() {
        for n in -8..=8 {
            for k in 0..2000 {
                let x = 0.3 + k as f64 * 1.7e-3 + 1e-9 * k as f64;
                assert_eq!(int_pow(x, n).to_bits(), x.powi(n).to_bits(), "{x}^{n}");
                let y = x as f32;
                assert_eq!(
                    int_pow(y, n).to_bits(),
                    y.powi(n).to_bits(),
                    "{y}^{n} (f32)"
                );
            }
        }
    }

    use super::*;

    #[test]
    fn tait_reference_state_and_inverse() {
        let eos = Tait::new(1000.0f64, 50.0, 7, 0.0);
        assert_eq!(eos.pressure(1000.0), 0.0);
        // dp/dρ at ρ0 is c0² (finite difference, step 1e-3: error O(1e-6) relative)
        let dpdrho = (eos.pressure(1000.001) - eos.pressure(999.999)) / 0.002;
        assert!((dpdrho / 2500.0 - 1.0).abs() < 1e-6);
        for p in [-1e4, 0.0, 3.3e5] {
            assert!((eos.pressure(eos.density(p)) - p).abs() < 1e-6 * (1.0 + p.abs()));
        }
        let lin = LinearEos::new(1.0f64, 10.0, 2.0);
        assert!((lin.pressure(1.01) - 3.0).abs() < 1e-12);
        assert!((lin.density(lin.pressure(0.97)) - 0.97).abs() < 1e-12);
    }
}
