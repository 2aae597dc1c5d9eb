//! Equation of state and the pair-physics pass (density rate, pressure, viscosity, δ-SPH
//! diffusion, gravity), reproducing `sph_schemes::Wcsph` with `sph_boundary::Dbc` walls.

use super::grid::GridConfig;
use super::Kernel;
use crate::constants::{vector_access, wgsl_real};
use crate::GpuContext;
use sph_core::{SphError, SphResult};
use sph_kernels::{Kernel as _, WendlandC2, WendlandC4};
use sph_solver::KernelName;
use std::fmt::Write;

const SOURCE: &str = include_str!("forces.wgsl");

/// The smoothing kernels the device path implements (F(r) with ∇_iW = −x_ij F).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpuKernel {
    /// Wendland C2: f'(q)/q = −5 (1 − q/2)³, q < 2.
    WendlandC2,
    /// Wendland C4: f'(q)/q = −(14/3)(1 − q/2)⁵ (1 + 5q/2), q < 2.
    WendlandC4,
}

impl GpuKernel {
    /// From a scene's kernel; other kernels are an error naming `kernel`.
    pub fn of(kernel: KernelName) -> SphResult<Self> {
        match kernel {
            KernelName::WendlandC2 => Ok(Self::WendlandC2),
            KernelName::WendlandC4 => Ok(Self::WendlandC4),
            x @ (KernelName::Gaussian | KernelName::QuinticSpline | KernelName::CubicSpline) => {
                Err(SphError::invalid(
                    "kernel",
                    format!(
                        "`{x}` is not available on device = \"gpu\" (wendland-c2, wendland-c4 \
                         are)"
                    ),
                ))
            }
        }
    }

    /// Normalisation α_d: [`sph_kernels::Kernel::norm`] of the same kernel.
    pub fn norm(self, dim: usize) -> f64 {
        match self {
            Self::WendlandC2 => WendlandC2.norm(dim),
            Self::WendlandC4 => WendlandC4.norm(dim),
        }
    }

    /// Support radius over h, κ: [`sph_kernels::Kernel::support`] of the same kernel.
    pub fn support(self) -> f64 {
        match self {
            Self::WendlandC2 => WendlandC2.support(),
            Self::WendlandC4 => WendlandC4.support(),
        }
    }

    fn shape_dq_over_q(self) -> String {
        match self {
            Self::WendlandC2 => {
                "let a = real(1.0) - q * real(0.5); return -(a * a * a) * real(5.0);".into()
            }
            Self::WendlandC4 => format!(
                "let a = real(1.0) - q * real(0.5); let a2 = a * a; \
                 return -(a2 * a2 * a) * (real(1.0) + q * real(2.5)) * real({});",
                wgsl_real(14.0 / 3.0)
            ),
        }
    }
}

/// Viscosity model codes of the kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpuViscosity {
    /// None.
    None = 0,
    /// Monaghan's artificial viscosity (α, β).
    Artificial = 1,
    /// Morris laminar viscosity (ν).
    Laminar = 2,
}

/// Everything the force kernels bake in as constants (values in SI units, as the scene's).
#[derive(Clone, Debug, PartialEq)]
pub struct ForceConfig {
    /// Grid helpers.
    pub grid: GridConfig,
    /// Smoothing kernel.
    pub kernel: GpuKernel,
    /// Smoothing length h.
    pub h: f64,
    /// ρ0.
    pub rho0: f64,
    /// c0.
    pub c0: f64,
    /// Tait exponent γ (1: linear law).
    pub gamma: i32,
    /// Background pressure p0.
    pub p0: f64,
    /// Viscosity model.
    pub viscosity: GpuViscosity,
    /// α, β (artificial) and ν (laminar).
    pub alpha: f64,
    /// β.
    pub beta: f64,
    /// ν.
    pub nu: f64,
    /// ε of μ_ij and of the laminar term (0.01 as the CPU schemes).
    pub epsilon: f64,
    /// δ-SPH: 0 none, 1 Molteni, 2 Fourtakas.
    pub diffusion: u32,
    /// δ.
    pub delta: f64,
    /// |g| (Fourtakas' hydrostatic part ρ0 g z / c0²).
    pub gravity_norm: f64,
    /// Unit vector opposite to gravity (zero without gravity).
    pub up: [f64; 3],
    /// q-form of the pressure term (1 or 2).
    pub pressure_q: u32,
}

impl ForceConfig {
    /// A δ-SPH configuration with artificial viscosity, for the shader validation tests.
    pub fn test_config(grid: &GridConfig) -> Self {
        Self {
            grid: grid.clone(),
            kernel: GpuKernel::WendlandC4,
            h: 0.02,
            rho0: 1000.0,
            c0: 30.0,
            gamma: 7,
            p0: 0.0,
            viscosity: GpuViscosity::Artificial,
            alpha: 0.02,
            beta: 0.0,
            nu: 1e-6,
            epsilon: 0.01,
            diffusion: 2,
            delta: 0.1,
            gravity_norm: 9.81,
            up: [0.0, 1.0, 0.0],
            pressure_q: 2,
        }
    }

    /// The constants block (R², kernel factor, EOS, models) and `kernel_f`. The kernel's
    /// constants (κ as `KAPPA`, and α_d inside `F_FACTOR`, R² and the radius) are formatted from
    /// `sph_kernels`' [`Kernel`](sph_kernels::Kernel) constants here, never typed into WGSL.
    pub fn constants(&self, density_only: bool) -> String {
        let d = self.grid.dim;
        let r = |x: f64| format!("real({})", wgsl_real(x));
        let mut s = String::new();
        let radius = self.kernel.support() * self.h;
        // as ScaledKernel: radius² = (κ²) h², F factor α_d / (h^d h²)
        let r2 = self.kernel.support() * self.kernel.support() * self.h * self.h;
        let f_factor = self.kernel.norm(d) / (self.h.powi(d as i32) * self.h * self.h);
        let b = self.c0 * self.c0 * self.rho0 / f64::from(self.gamma);
        let g = self.gravity_norm;
        let consts = [
            ("KAPPA", self.kernel.support()),
            ("R2", r2),
            ("RADIUS", radius),
            ("H", self.h),
            ("INV_H", 1.0 / self.h),
            ("F_FACTOR", f_factor),
            ("EPS_H2", self.epsilon * self.h * self.h),
            ("INV_RHO0", 1.0 / self.rho0),
            ("EOS_B", b),
            ("P0", self.p0),
            ("C0", self.c0),
            ("ALPHA", self.alpha),
            ("BETA", self.beta),
            ("NU", self.nu),
            ("DIFF_COEF", 2.0 * self.delta * self.h * self.c0),
            (
                "DIFF_K",
                if self.diffusion == 2 {
                    self.rho0 * g / (self.c0 * self.c0)
                } else {
                    0.0
                },
            ),
        ];
        for (name, v) in consts {
            let _ = writeln!(s, "const {name}: real = {};", r(v));
        }
        let _ = writeln!(s, "const GAMMA: i32 = {};", self.gamma);
        let _ = writeln!(s, "const VISC: u32 = {}u;", self.viscosity as u32);
        let _ = writeln!(s, "const DIFFUSION: u32 = {}u;", self.diffusion);
        let _ = writeln!(s, "const PRESSURE_Q: u32 = {}u;", self.pressure_q);
        let _ = writeln!(s, "const DENSITY_ONLY: bool = {density_only};");
        let up: Vec<String> = self.up[..d].iter().map(|&x| r(x)).collect();
        let _ = writeln!(s, "const UP: vecd = vecd({});", up.join(", "));
        let _ = writeln!(
            s,
            "fn shape_dq_over_q(q: real) -> real {{ if (q >= KAPPA) {{ return real(0.0); }} {} }}",
            self.kernel.shape_dq_over_q()
        );
        let _ = writeln!(
            s,
            "fn kernel_f(r: real) -> real {{ return -F_FACTOR * shape_dq_over_q(r * INV_H); }}"
        );
        s
    }

    fn source(&self, density_only: bool) -> String {
        format!(
            "{}{}{}{SOURCE}",
            self.grid.head(),
            vector_access(self.grid.dim, &["vel"], false)
                + &vector_access(self.grid.dim, &["acc"], true),
            self.constants(density_only)
        )
    }
}

/// Named WGSL sources of this kernel.
pub fn sources(cfg: &ForceConfig) -> Vec<(String, String)> {
    vec![
        ("forces".into(), cfg.source(false)),
        ("forces density-only".into(), cfg.source(true)),
    ]
}

/// The EOS, force and density-rate pipelines.
#[derive(Debug)]
pub struct ForceKernels {
    /// p and c from ρ.
    pub eos: Kernel,
    /// Accelerations, density rates and the per-workgroup maxima.
    pub forces: Kernel,
    /// Density rates only (kick–drift–kick).
    pub density: Kernel,
}

impl ForceKernels {
    /// Build the pipelines.
    pub fn new(ctx: &GpuContext, cfg: &ForceConfig) -> SphResult<Self> {
        let full = cfg.source(false);
        Ok(Self {
            eos: Kernel::new(ctx, "eos", &full, "eos")?,
            forces: Kernel::new(ctx, "forces", &full, "forces")?,
            density: Kernel::new(ctx, "density_rate", &cfg.source(true), "forces")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Precision;

    /// The generated WGSL carries sph_kernels' κ and α_d: R² = (κh)², F_FACTOR = α_d/(h^d h²),
    /// for both kernels in 2D and 3D.
    #[test]
    fn kernel_constants_come_from_sph_kernels() {
        for (kernel, support, norm2, norm3) in [
            (
                GpuKernel::WendlandC2,
                WendlandC2.support(),
                WendlandC2.norm(2),
                WendlandC2.norm(3),
            ),
            (
                GpuKernel::WendlandC4,
                WendlandC4.support(),
                WendlandC4.norm(2),
                WendlandC4.norm(3),
            ),
        ] {
            for (dim, norm) in [(2, norm2), (3, norm3)] {
                let grid = GridConfig::test_config(Precision::F32, dim);
                let cfg = ForceConfig {
                    kernel,
                    ..ForceConfig::test_config(&grid)
                };
                let h = cfg.h;
                let src = cfg.constants(false);
                let line =
                    |name: &str, v: f64| format!("const {name}: real = real({});", wgsl_real(v));
                for (name, v) in [
                    ("KAPPA", support),
                    ("R2", support * support * h * h),
                    ("F_FACTOR", norm / (h.powi(dim as i32) * h * h)),
                ] {
                    assert!(
                        src.contains(&line(name, v)),
                        "{kernel:?} {dim}D: no `{}` in\n{src}",
                        line(name, v)
                    );
                }
                assert!(src.contains("if (q >= KAPPA)"), "{src}");
            }
        }
    }
}
