//! Device set-up: adapter choice (honouring `WGPU_BACKEND`), feature and limit checks.

use crate::constants::WORKGROUP_SIZE;
use sph_core::{SphError, SphResult};
use std::sync::Arc;

/// Floating-point type of the device state: the scene's [`Precision`] (f32 on every adapter,
/// f64 only on adapters with `SHADER_F64`, never emulated, never silently downgraded).
pub use sph_solver::Precision;

/// An open device: adapter description, device and queue, and the precision it was opened for.
#[derive(Clone, Debug)]
pub struct GpuContext {
    /// The wgpu device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter (name, backend, driver).
    pub info: wgpu::AdapterInfo,
    /// The limits the device was opened with (the adapter's own).
    pub limits: wgpu::Limits,
    /// Float type of kernels built for this device.
    pub precision: Precision,
}

/// Kernels need this many storage buffers in one stage (the force kernel binds 15).
pub const NEEDED_STORAGE_BUFFERS: u32 = 16;

impl GpuContext {
    /// Open the first adapter of the backends in `WGPU_BACKEND` (all compiled backends —
    /// Vulkan, Metal, DX12 — when unset) that supports `precision`.
    ///
    /// Errors, never panics: no adapter, an adapter without `SHADER_F64` for
    /// [`Precision::F64`], or limits below what the kernels need (the message says which).
    pub fn new(precision: Precision) -> SphResult<Arc<Self>> {
        pollster::block_on(Self::open(precision))
    }

    async fn open(precision: Precision) -> SphResult<Arc<Self>> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        // Validation layers are for debugging wgpu itself; a missing layer must not change runs.
        desc.flags = wgpu::InstanceFlags::empty().with_env();
        let allowed = wgpu::Instance::enabled_backend_features();
        let backends = wgpu::Backends::from_env().unwrap_or(allowed);
        desc.backends = backends;
        let requested = std::env::var("WGPU_BACKEND").unwrap_or_else(|_| "any".into());
        if (backends & allowed).is_empty() {
            return Err(SphError::invalid(
                "WGPU_BACKEND",
                format!(
                    "`{requested}` names no backend of this build (it has {allowed:?}; the GL \
                     backend is left out on purpose: no f64, other limits)"
                ),
            ));
        }
        let instance = wgpu::Instance::new(desc);
        let adapters = instance.enumerate_adapters(backends).await;
        if adapters.is_empty() {
            return Err(SphError::Other(format!(
                "no GPU adapter found (WGPU_BACKEND={requested}); on Linux without a GPU install \
                 Mesa's software Vulkan driver (apt-get install mesa-vulkan-drivers libvulkan1) \
                 and set WGPU_BACKEND=vulkan"
            )));
        }
        let mut reasons = Vec::new();
        for adapter in adapters {
            let info = adapter.get_info();
            let limits = adapter.limits();
            let features = adapter.features();
            let name = format!("{} ({:?})", info.name, info.backend);
            if !backends.contains(info.backend.into()) {
                reasons.push(format!("{name}: backend not requested"));
                continue;
            }
            if precision == Precision::F64 && !features.contains(wgpu::Features::SHADER_F64) {
                reasons.push(format!("{name}: no SHADER_F64 for precision f64"));
                continue;
            }
            if limits.max_storage_buffers_per_shader_stage < NEEDED_STORAGE_BUFFERS
                || limits.max_compute_invocations_per_workgroup < WORKGROUP_SIZE
                || limits.max_compute_workgroup_size_x < WORKGROUP_SIZE
            {
                reasons.push(format!(
                    "{name}: limits too small (storage buffers per stage {} < {NEEDED_STORAGE_BUFFERS} or \
                     invocations per workgroup {} < {WORKGROUP_SIZE})",
                    limits.max_storage_buffers_per_shader_stage,
                    limits.max_compute_invocations_per_workgroup
                ));
                continue;
            }
            let required_features = if precision == Precision::F64 {
                wgpu::Features::SHADER_F64
            } else {
                wgpu::Features::empty()
            };
            let dd = wgpu::DeviceDescriptor {
                label: Some("sph-gpu"),
                required_features,
                required_limits: limits.clone(),
                ..Default::default()
            };
            match adapter.request_device(&dd).await {
                Ok((device, queue)) => {
                    return Ok(Arc::new(Self {
                        device,
                        queue,
                        info,
                        limits,
                        precision,
                    }))
                }
                Err(e) => reasons.push(format!("{name}: cannot open device: {e}")),
            }
        }
        Err(SphError::Other(format!(
            "no usable GPU adapter (WGPU_BACKEND={requested}): {}",
            reasons.join("; ")
        )))
    }

    /// One line naming the adapter, backend and precision.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?}, {})",
            self.info.name,
            self.info.backend,
            self.info.device_type,
            self.precision.as_str()
        )
    }

    /// Largest storage buffer binding, in bytes.
    pub fn max_binding(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }
}
