//! Periodic directions and the neighbour predicate shared by every method.

use sph_core::{Real, SphError, SphResult, Vector};

/// Which axes are periodic, and the periodic box [lo, hi) along them.
///
/// Along a periodic axis of length L = hi − lo the displacement is the minimum image
/// d − L·round(d/L), so |d| ≤ L/2; a search radius must then be below L/2 for the image to be
/// unique ([`Periodicity::check_radius`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Periodicity<T: Real, const D: usize> {
    /// Per axis: whether it is periodic.
    pub periodic: [bool; D],
    /// Lower bound of the periodic box (used along periodic axes only).
    pub lo: Vector<T, D>,
    /// Upper bound of the periodic box (used along periodic axes only).
    pub hi: Vector<T, D>,
}

impl<T: Real, const D: usize> Periodicity<T, D> {
    /// No periodic axis.
    pub fn none() -> Self {
        Self {
            periodic: [false; D],
            lo: Vector::zeros(),
            hi: Vector::zeros(),
        }
    }

    /// Periodic along the axes flagged in `periodic`, over the box [lo, hi).
    pub fn new(periodic: [bool; D], lo: Vector<T, D>, hi: Vector<T, D>) -> SphResult<Self> {
        for k in 0..D {
            if periodic[k] && !(hi[k] > lo[k]) {
                return Err(SphError::invalid(
                    "periodic",
                    format!(
                        "axis {k}: periodic box needs hi > lo, got [{}, {})",
                        lo[k], hi[k]
                    ),
                ));
            }
        }
        Ok(Self { periodic, lo, hi })
    }

    /// Whether any axis is periodic.
    pub fn any(&self) -> bool {
        self.periodic.iter().any(|p| *p)
    }

    /// Period L along axis `k`.
    #[inline(always)]
    pub fn length(&self, k: usize) -> T {
        self.hi[k] - self.lo[k]
    }

    /// Reject radii for which the minimum image is not unique (R ≥ L/2).
    pub fn check_radius(&self, radius: T) -> SphResult<()> {
        for k in 0..D {
            if self.periodic[k] && radius * T::lit(2.0) >= self.length(k) {
                return Err(SphError::invalid(
                    "radius",
                    format!(
                        "search radius {radius} must be below half the period {} along axis {k}",
                        self.length(k)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Displacement d_ij = x_i − x_j, minimum image along periodic axes.
    #[inline(always)]
    pub fn displacement(&self, xi: &Vector<T, D>, xj: &Vector<T, D>) -> Vector<T, D> {
        let mut d = xi - xj;
        for k in 0..D {
            if self.periodic[k] {
                let l = self.length(k);
                let dk = d[k];
                // most pairs are nearer than half a period: skip `round`, a libm call (no
                // single instruction rounds half away from zero), which took 15 % of a
                // periodic Taylor–Green run
                if !(dk.abs() < l * T::lit(0.5)) {
                    // within a period and a quarter (positions wrapped into the box differ by
                    // less than one) round(dk/l) is ±1, and dk ∓ l is the same subtraction
                    d[k] = if dk.abs() < l * T::lit(1.25) {
                        if dk > T::zero() {
                            dk - l
                        } else {
                            dk + l
                        }
                    } else {
                        dk - l * (dk / l).round()
                    };
                }
            }
        }
        d
    }

    /// Map a position into the periodic box along periodic axes (other axes unchanged).
    #[inline]
    pub fn wrap(&self, x: &Vector<T, D>) -> Vector<T, D> {
        let mut y = *x;
        for k in 0..D {
            if self.periodic[k] {
                let l = self.length(k);
                let mut t = y[k] - self.lo[k];
                t -= l * (t / l).floor();
                if t >= l {
                    t -= l;
                }
                y[k] = self.lo[k] + t;
            }
        }
        y
    }

    /// The neighbour predicate: displacement and squared distance if |d|² ≤ R² (inclusive).
    #[inline(always)]
    pub fn within(
        &self,
        xi: &Vector<T, D>,
        xj: &Vector<T, D>,
        radius2: T,
    ) -> Option<(Vector<T, D>, T)> {
        let d = self.displacement(xi, xj);
        let r2 = d.norm_squared();
        (r2 <= radius2).then_some((d, r2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type V1 = Vector<f64, 1>;
    type V2 = Vector<f64, 2>;

    #[test]
    fn minimum_image_and_wrap() {
        let p = Periodicity::<f64, 2>::new([true, false], V2::new(0.0, 0.0), V2::new(1.0, 1.0))
            .unwrap();
        let d = p.displacement(&V2::new(0.95, 0.5), &V2::new(0.05, 0.5));
        assert!((d.x + 0.1).abs() < 1e-12 && d.y == 0.0);
        let d = p.displacement(&V2::new(0.5, 0.95), &V2::new(0.5, 0.05));
        assert!((d.y - 0.9).abs() < 1e-12, "y is not periodic");
        assert!((p.wrap(&V2::new(-0.25, 3.0)).x - 0.75).abs() < 1e-12);
        assert!(p.check_radius(0.5).is_err());
        assert!(p.check_radius(0.49).is_ok());
        assert!(Periodicity::<f64, 1>::new([true], V1::new(1.0), V1::new(1.0)).is_err());
    }

    /// The minimum image without `round` is the one with it, bit for bit: dk − L round(dk/L)
    /// over separations from −3L to 3L (the wrapped ones, within a period, and beyond), for a
    /// period that is not a power of two.
    #[test]
    fn minimum_image_is_the_rounded_one_bit_for_bit() {
        let l = 0.7;
        let p = Periodicity::<f64, 1>::new([true], V1::new(0.1), V1::new(0.1 + l)).unwrap();
        let l = p.length(0);
        for k in -30_000..=30_000 {
            let dk = k as f64 * 1e-4 * l + 1e-13 * k as f64;
            let d = p.displacement(&V1::new(dk), &V1::new(0.0));
            let want = if dk.abs() < l * 0.5 {
                dk
            } else {
                dk - l * (dk / l).round()
            };
            assert_eq!(d.x.to_bits(), want.to_bits(), "dk = {dk}");
        }
    }
}
