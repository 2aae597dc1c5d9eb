//! A kernel bound to one smoothing length, for pair loops.

use crate::Kernel;
use sph_core::{Real, Vector};

/// A kernel `K` at a fixed smoothing length h in `D` dimensions, with α_d h^{−d},
/// α_d h^{−(d+2)}, 1/h and (κh)² cached, so that the per-pair cost is the shape evaluation alone.
#[derive(Clone, Copy, Debug)]
pub struct ScaledKernel<K: Kernel, T: Real, const D: usize> {
    h: T,
    inv_h: T,
    w_factor: T,
    f_factor: T,
    radius: T,
    radius2: T,
    kernel: K,
}

impl<K: Kernel + Default, T: Real, const D: usize> ScaledKernel<K, T, D> {
    /// Bind the kernel type `K` to smoothing length `h` (> 0).
    pub fn new(h: T) -> Self {
        Self::with_kernel(K::default(), h)
    }
}

impl<K: Kernel, T: Real, const D: usize> ScaledKernel<K, T, D> {
    /// Bind `kernel` (a kernel type's value, or a [`KernelName`](crate::KernelName) chosen at
    /// run time) to smoothing length `h` (> 0).
    pub fn with_kernel(kernel: K, h: T) -> Self {
        let alpha = T::lit(kernel.norm(D));
        let support = kernel.support();
        let hd = h.powi(D as i32);
        Self {
            h,
            inv_h: T::one() / h,
            w_factor: alpha / hd,
            f_factor: alpha / (hd * h * h),
            radius: T::lit(support) * h,
            radius2: T::lit(support * support) * h * h,
            kernel,
        }
    }

    /// The kernel.
    #[inline(always)]
    pub fn kernel(&self) -> K {
        self.kernel
    }

    /// The smoothing length h.
    #[inline(always)]
    pub fn h(&self) -> T {
        self.h
    }

    /// Support radius κh.
    #[inline(always)]
    pub fn radius(&self) -> T {
        self.radius
    }

    /// (κh)².
    #[inline(always)]
    pub fn radius2(&self) -> T {
        self.radius2
    }

    /// W(r).
    #[inline(always)]
    pub fn w(&self, r: T) -> T {
        self.w_factor * self.kernel.shape(r * self.inv_h)
    }

    /// F(r) = −(dW/dr)/r ≥ 0 (finite at r = 0).
    #[inline(always)]
    pub fn f(&self, r: T) -> T {
        -self.f_factor * self.kernel.shape_dq_over_q(r * self.inv_h)
    }

    /// dW/dr.
    #[inline(always)]
    pub fn dw_dr(&self, r: T) -> T {
        -self.f(r) * r
    }

    /// ∇_i W_ij = −x_ij F(r) for x_ij = x_i − x_j with r = |x_ij| supplied by the caller (who
    /// usually has it from the neighbour test).
    #[inline(always)]
    pub fn grad(&self, x_ij: &Vector<T, D>, r: T) -> Vector<T, D> {
        x_ij * (-self.f(r))
    }
}
