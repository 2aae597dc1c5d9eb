//! Time-step reduction and the Verlet and kick–drift–kick integrators (as `sph_solver`'s).

use super::Kernel;
use crate::constants::{prelude, vector_access, wgsl_real};
use crate::{GpuContext, Precision};
use sph_core::SphResult;
use std::fmt::Write;

const SOURCE: &str = include_str!("integrate.wgsl");

/// Constants of the integrator kernels.
#[derive(Clone, Debug, PartialEq)]
pub struct IntegrateConfig {
    /// Float type.
    pub precision: Precision,
    /// Dimension.
    pub dim: usize,
    /// h.
    pub h: f64,
    /// ρ0 (DBC clamp and the state check).
    pub rho0: f64,
    /// CFL number.
    pub cfl: f64,
    /// Viscous bound of the scheme (laminar: 0.125 h²/ν), if any.
    pub dt_limit: Option<f64>,
    /// Fixed Δt, if any.
    pub dt_fixed: Option<f64>,
}

impl IntegrateConfig {
    /// A configuration for the shader validation tests.
    pub fn test_config(precision: Precision, dim: usize) -> Self {
        Self {
            precision,
            dim,
            h: 0.02,
            rho0: 1000.0,
            cfl: 0.2,
            dt_limit: Some(1.0),
            dt_fixed: None,
        }
    }

    fn source(&self) -> String {
        let mut s = prelude(self.precision, self.dim);
        s += &vector_access(self.dim, &["pos", "vel", "vel_prev"], true);
        s += &vector_access(self.dim, &["acc"], false);
        let r = |x: f64| format!("real({})", wgsl_real(x));
        let _ = writeln!(s, "const H: real = {};", r(self.h));
        let _ = writeln!(s, "const RHO0: real = {};", r(self.rho0));
        let _ = writeln!(s, "const CFL: real = {};", r(self.cfl));
        let _ = writeln!(s, "const HAS_DT_LIMIT: bool = {};", self.dt_limit.is_some());
        let _ = writeln!(
            s,
            "const DT_LIMIT: real = {};",
            r(self.dt_limit.unwrap_or(0.0))
        );
        let _ = writeln!(
            s,
            "const DT_FIXED: real = {};",
            r(self.dt_fixed.unwrap_or(0.0))
        );
        s + SOURCE
    }
}

/// Named WGSL sources of this kernel.
pub fn sources(cfg: &IntegrateConfig) -> Vec<(String, String)> {
    vec![("integrate".into(), cfg.source())]
}

/// The integrator pipelines.
#[derive(Debug)]
pub struct IntegrateKernels {
    /// Δt from the force pass's maxima.
    pub reduce: Kernel,
    /// Verlet step.
    pub verlet: Kernel,
    /// Half kick and drift.
    pub kick_drift: Kernel,
    /// ρ += Δt Dρ/Dt (walls clamped).
    pub rho_update: Kernel,
    /// Half kick and the state check.
    pub kick: Kernel,
}

impl IntegrateKernels {
    /// Build the pipelines.
    pub fn new(ctx: &GpuContext, cfg: &IntegrateConfig) -> SphResult<Self> {
        let src = cfg.source();
        let k = |e: &str| Kernel::new(ctx, e, &src, e);
        Ok(Self {
            reduce: k("reduce")?,
            verlet: k("verlet")?,
            kick_drift: k("kick_drift")?,
            rho_update: k("rho_update")?,
            kick: k("kick")?,
        })
    }
}
