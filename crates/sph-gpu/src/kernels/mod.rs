//! Compute kernels: each a `.rs` (host side: pipeline, bindings, dispatch) and a `.wgsl` pair.
//!
//! Every kernel's WGSL is the [`prelude`](crate::constants::prelude) (shared constants), the
//! generated per-run constants and helpers, and the kernel file, concatenated; the naga tests at
//! the bottom validate every such source for f32 and f64 in 2D and 3D without any adapter.

pub mod forces;
pub mod gather;
pub mod grid;
pub mod integrate;
pub mod neighbors;
pub mod scan;

use crate::constants::WORKGROUP_SIZE;
use crate::{GpuContext, Precision};
use sph_core::{SphError, SphResult};
use wgpu::naga;

/// One compute pipeline. Its bind group 0 is derived from the parsed shader module: one entry
/// per buffer variable the module declares in group 0 (storage read-only or read-write as
/// declared, or uniform), so that every entry point of a `.wgsl` file shares the same layout
/// whichever bindings it uses.
#[derive(Debug)]
pub struct Kernel {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    bindings: Vec<u32>,
    label: String,
}

/// The bind group 0 layout entries of `module`: its global buffer variables by binding number.
/// Errors for resources the kernels do not bind (another group, textures, samplers).
pub fn bind_layout_entries(
    module: &naga::Module,
) -> Result<Vec<wgpu::BindGroupLayoutEntry>, String> {
    let mut entries = Vec::new();
    for (_, var) in module.global_variables.iter() {
        let Some(rb) = &var.binding else { continue };
        let name = var.name.as_deref().unwrap_or("?");
        if rb.group != 0 {
            return Err(format!(
                "`{name}` is in bind group {}; kernels bind group 0 only",
                rb.group
            ));
        }
        let ty = match var.space {
            naga::AddressSpace::Storage { access } => wgpu::BufferBindingType::Storage {
                read_only: !access.contains(naga::StorageAccess::STORE),
            },
            naga::AddressSpace::Uniform => wgpu::BufferBindingType::Uniform,
            other => return Err(format!("`{name}`: {other:?} bindings are not supported")),
        };
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: rb.binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        });
    }
    entries.sort_by_key(|e| e.binding);
    Ok(entries)
}

impl Kernel {
    /// Parse `source`, derive the bind group layout from the module and build the pipeline of
    /// entry point `entry`. Shader or pipeline errors are returned (naming the kernel), never
    /// raised as a device panic.
    pub fn new(ctx: &GpuContext, label: &str, source: &str, entry: &str) -> SphResult<Self> {
        let err = |m: String| SphError::Other(format!("GPU kernel `{label}`: {m}"));
        let module =
            naga::front::wgsl::parse_str(source).map_err(|e| err(e.emit_to_string(source)))?;
        let entries = bind_layout_entries(&module).map_err(err)?;
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = ctx
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Naga(std::borrow::Cow::Owned(module)),
            });
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &entries,
            });
        let pipeline_layout = ctx
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
        let pipeline = ctx
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(err(e.to_string()));
        }
        Ok(Self {
            pipeline,
            layout,
            bindings: entries.iter().map(|e| e.binding).collect(),
            label: label.to_string(),
        })
    }

    /// A bind group with `buffers` at the module's bindings in increasing order (0, 1, … for
    /// every kernel here); one buffer per binding.
    pub fn bind(&self, ctx: &GpuContext, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        assert_eq!(
            buffers.len(),
            self.bindings.len(),
            "GPU kernel `{}`: {} buffers for {} bindings",
            self.label,
            buffers.len(),
            self.bindings.len()
        );
        let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
            .iter()
            .zip(&self.bindings)
            .map(|(b, &binding)| wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            })
            .collect();
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&self.label),
            layout: &self.layout,
            entries: &entries,
        })
    }

    /// Record a dispatch of enough workgroups for `items` invocations.
    pub fn dispatch(&self, enc: &mut wgpu::CommandEncoder, bg: &wgpu::BindGroup, items: u32) {
        let groups = items.div_ceil(WORKGROUP_SIZE).max(1);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(&self.label),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bg, &[]);
        pass.dispatch_workgroups(groups, 1, 1);
    }
}

/// A storage buffer of `bytes` (at least 16), usable as copy source and destination.
pub fn storage(ctx: &GpuContext, label: &str, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(16).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Reals as device bytes in `precision`.
pub fn real_bytes(precision: Precision, xs: &[f64]) -> Vec<u8> {
    match precision {
        Precision::F32 => {
            let v: Vec<f32> = xs.iter().map(|&x| x as f32).collect();
            bytemuck::cast_slice(&v).to_vec()
        }
        Precision::F64 => bytemuck::cast_slice(xs).to_vec(),
    }
}

/// Device bytes in `precision` as f64s.
pub fn reals_from(precision: Precision, bytes: &[u8]) -> Vec<f64> {
    match precision {
        Precision::F32 => bytemuck::pod_collect_to_vec::<u8, f32>(bytes)
            .into_iter()
            .map(f64::from)
            .collect(),
        Precision::F64 => bytemuck::pod_collect_to_vec::<u8, f64>(bytes),
    }
}

/// Write `bytes` to the start of `buffer`, padded to the copy alignment.
pub fn upload(ctx: &GpuContext, buffer: &wgpu::Buffer, bytes: &[u8]) {
    if bytes.is_empty() {
        return;
    }
    let mut b = bytes.to_vec();
    b.resize(
        b.len()
            .next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT as usize),
        0,
    );
    ctx.queue.write_buffer(buffer, 0, &b);
}

/// Copy the first `bytes` of each buffer into host memory (one staging buffer, one wait).
pub fn read_back(
    ctx: &GpuContext,
    parts: &[(&wgpu::Buffer, u64)],
    mut enc: wgpu::CommandEncoder,
) -> SphResult<Vec<Vec<u8>>> {
    let align = wgpu::COPY_BUFFER_ALIGNMENT;
    let sizes: Vec<u64> = parts
        .iter()
        .map(|(_, n)| n.next_multiple_of(align))
        .collect();
    let total: u64 = sizes.iter().sum::<u64>().max(align);
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("staging"),
        size: total,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut off = 0;
    for ((b, _), &s) in parts.iter().zip(&sizes) {
        if s > 0 {
            enc.copy_buffer_to_buffer(b, 0, &staging, off, s);
        }
        off += s;
    }
    ctx.queue.submit(Some(enc.finish()));
    let slice = staging.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| SphError::Other(format!("GPU wait failed: {e}")))?;
    match rx.recv() {
        Ok(Ok(())) => {}
        _ => {
            return Err(SphError::Other(
                "GPU read-back failed (device lost?)".into(),
            ))
        }
    }
    let view = slice
        .get_mapped_range()
        .map_err(|e| SphError::Other(format!("GPU read-back: {e}")))?;
    let mut out = Vec::with_capacity(parts.len());
    let mut off = 0usize;
    for ((_, n), &s) in parts.iter().zip(&sizes) {
        out.push(view[off..off + *n as usize].to_vec());
        off += s as usize;
    }
    drop(view);
    staging.unmap();
    Ok(out)
}

/// A new command encoder.
pub fn encoder(ctx: &GpuContext) -> wgpu::CommandEncoder {
    ctx.device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None })
}

#[cfg(test)]
mod naga_tests {
    use super::*;
    use crate::kernels::grid::GridConfig;

    /// Every kernel source the crate can build, for both precisions and dimensions.
    fn all_sources() -> Vec<(String, String)> {
        let mut out = Vec::new();
        for precision in [Precision::F32, Precision::F64] {
            for dim in [2usize, 3] {
                let tag = format!("{}-{dim}d", precision.as_str());
                let grid = GridConfig::test_config(precision, dim);
                for (name, src) in grid::sources(&grid)
                    .into_iter()
                    .chain(scan::sources(precision, dim))
                    .chain(neighbors::sources(&grid))
                    .chain(gather::sources(precision, dim))
                    .chain(forces::sources(&forces::ForceConfig::test_config(&grid)))
                    .chain(integrate::sources(
                        &integrate::IntegrateConfig::test_config(precision, dim),
                    ))
                {
                    out.push((format!("{name} ({tag})"), src));
                }
            }
        }
        out
    }

    /// naga parses and validates every kernel (no adapter needed). f32 kernels must validate
    /// without the FLOAT64 capability, so an f32 run never needs SHADER_F64.
    #[test]
    fn every_kernel_validates() {
        let sources = all_sources();
        assert_eq!(sources.len(), 4 * 9, "every kernel for f32/f64 × 2D/3D");
        for (name, src) in sources {
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
            let caps = if name.contains("f64") {
                naga::valid::Capabilities::FLOAT64
            } else {
                naga::valid::Capabilities::empty()
            };
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
                .validate(&module)
                .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        }
    }

    /// The layouts derived from the modules: every kernel binds 0, 1, … without gaps (as
    /// `Kernel::bind` passes its buffers), and the force kernel's access modes are the declared
    /// ones (p, c, a, dρ/dt and the partial maxima written; the rest read-only).
    #[test]
    fn bind_layouts_come_from_the_module() {
        for (name, src) in all_sources() {
            let module = naga::front::wgsl::parse_str(&src).unwrap();
            let entries = bind_layout_entries(&module).unwrap();
            assert!(!entries.is_empty(), "{name}");
            for (k, e) in entries.iter().enumerate() {
                assert_eq!(e.binding, k as u32, "{name}: bindings have a gap");
            }
            if name.starts_with("forces (") {
                let written: Vec<u32> = entries
                    .iter()
                    .filter(|e| {
                        matches!(
                            e.ty,
                            wgpu::BindingType::Buffer {
                                ty: wgpu::BufferBindingType::Storage { read_only: false },
                                ..
                            }
                        )
                    })
                    .map(|e| e.binding)
                    .collect();
                assert_eq!(entries.len(), 14, "{name}");
                assert_eq!(written, [3, 4, 11, 12, 13], "{name}");
            }
        }
        // a texture is not a buffer binding: refused with the variable's name
        let tex = "@group(0) @binding(0) var t: texture_2d<f32>;\n\
                   @compute @workgroup_size(1) fn main() { _ = textureDimensions(t); }";
        let module = naga::front::wgsl::parse_str(tex).unwrap();
        assert!(bind_layout_entries(&module).unwrap_err().contains("`t`"));
    }

    /// The validator does reject a broken kernel (the test above can fail).
    #[test]
    fn validator_rejects_type_errors() {
        let src = format!(
            "{}\n@compute @workgroup_size(WG) fn main() {{ let x: real = 1u; }}",
            crate::constants::prelude(Precision::F32, 2)
        );
        assert!(naga::front::wgsl::parse_str(&src).is_err());
    }
}
