//! The device backend a scene selects with `device = "gpu"`, and the CPU fallback.

use crate::sim::{check_scene, GpuWcsph};
use crate::{GpuContext, Precision};
use sph_core::{SphError, SphResult};
use sph_io::Summary;
use sph_solver::{
    build_particles, run_scene_on, run_simulation, Device, DeviceBackend, RunOptions, Scene,
};
use std::sync::{Arc, Mutex};

/// Runs scenes with `device = "gpu"` on a wgpu adapter ([`GpuWcsph`]).
///
/// The precision is f32 unless asked otherwise ([`GpuBackend::new`], or `SPH_GPU_PRECISION=f64`
/// through [`GpuBackend::from_env`]); f64 needs an adapter with `SHADER_F64` and is never
/// downgraded.
#[derive(Debug)]
pub struct GpuBackend {
    precision: Precision,
    ctx: Mutex<Option<Arc<GpuContext>>>,
}

impl Default for GpuBackend {
    /// f32, the GPU path's default.
    fn default() -> Self {
        Self::new(Precision::F32)
    }
}

impl GpuBackend {
    /// A backend for `precision`; the device is opened on the first run.
    pub fn new(precision: Precision) -> Self {
        Self {
            precision,
            ctx: Mutex::new(None),
        }
    }

    /// A backend with the precision of `SPH_GPU_PRECISION` (`f32`, the default, or `f64`).
    pub fn from_env() -> SphResult<Self> {
        let p = match std::env::var("SPH_GPU_PRECISION") {
            Ok(s) => Precision::parse(&s, "SPH_GPU_PRECISION")?,
            Err(_) => Precision::F32,
        };
        Ok(Self::new(p))
    }

    /// The precision runs use.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Open (once) and return the device, for the backend's precision.
    pub fn context(&self) -> SphResult<Arc<GpuContext>> {
        self.context_for(self.precision)
    }

    /// The precision a scene runs in: its `precision` key where it has one, else the
    /// backend's.
    pub fn precision_of(&self, scene: &Scene) -> Precision {
        scene.precision.unwrap_or(self.precision)
    }

    /// Open (once per precision) and return the device for `precision`.
    pub fn context_for(&self, precision: Precision) -> SphResult<Arc<GpuContext>> {
        let mut guard = self
            .ctx
            .lock()
            .map_err(|_| SphError::Other("GPU context lock poisoned".into()))?;
        if let Some(c) = guard.as_ref().filter(|c| c.precision == precision) {
            return Ok(c.clone());
        }
        let c = GpuContext::new(precision)?;
        *guard = Some(c.clone());
        Ok(c)
    }
}

fn run_dim<const D: usize>(
    ctx: Arc<GpuContext>,
    scene: &Scene,
    opts: RunOptions<'_>,
) -> SphResult<Summary> {
    let out = opts.out_dir.clone();
    let particles = build_particles::<D>(scene)?;
    let mut sim = GpuWcsph::<D>::new(ctx.clone(), scene, particles)?;
    let mut summary = run_simulation(scene, opts, &mut sim)?;
    summary.set_extra("adapter", ctx.describe());
    summary
        .write(&out)
        .map_err(|e| SphError::Other(e.to_string()))?;
    Ok(summary)
}

impl DeviceBackend for GpuBackend {
    fn device(&self) -> Device {
        Device::Gpu
    }

    fn run(&self, scene: &Scene, opts: RunOptions<'_>) -> SphResult<Summary> {
        check_scene(scene)?;
        let ctx = self.context_for(self.precision_of(scene))?;
        match scene.dimension {
            2 => run_dim::<2>(ctx, scene, opts),
            3 => run_dim::<3>(ctx, scene, opts),
            d => Err(SphError::invalid(
                "dimension",
                format!("must be 2 or 3, got {d}"),
            )),
        }
    }
}

/// What [`run_scene`] did about the device.
#[derive(Clone, Debug, PartialEq)]
pub enum DeviceUsed {
    /// The scene asked for the CPU.
    Cpu,
    /// It ran on this adapter.
    Gpu(String),
    /// It asked for the GPU, none was usable: it ran on the CPU, for this reason.
    CpuFallback(String),
}

/// Run a scene on the device it names. `device = "gpu"` without a usable adapter (none, or none
/// with the features the precision needs) runs on the CPU solver instead, after `notice` gets
/// the reason; `summary.json` then records `device: "cpu"`, `device_requested: "gpu"` and
/// `device_fallback` (the reason). Unsupported scene options for the GPU are errors before the
/// run, as on the CPU.
pub fn run_scene(
    scene: &Scene,
    opts: RunOptions<'_>,
    backend: &GpuBackend,
    notice: &mut dyn FnMut(&str),
) -> SphResult<(Summary, DeviceUsed)> {
    match scene.device {
        Device::Cpu => return Ok((run_scene_on(scene, opts, Some(backend))?, DeviceUsed::Cpu)),
        Device::Gpu => {}
    }
    scene.validate()?;
    check_scene(scene)?;
    match backend.context_for(backend.precision_of(scene)) {
        Ok(ctx) => {
            let s = run_scene_on(scene, opts, Some(backend))?;
            Ok((s, DeviceUsed::Gpu(ctx.describe())))
        }
        Err(e) => {
            let reason = e.to_string();
            notice(&format!(
                "device = \"gpu\" requested but no usable GPU: {reason}; running on the CPU"
            ));
            let out = opts.out_dir.clone();
            let mut cpu = scene.clone();
            cpu.device = Device::Cpu;
            let mut s = run_scene_on(&cpu, opts, None)?;
            s.set_extra("device_requested", "gpu");
            s.set_extra("device_fallback", reason.clone());
            s.write(&out).map_err(|e| SphError::Other(e.to_string()))?;
            Ok((s, DeviceUsed::CpuFallback(reason)))
        }
    }
}
