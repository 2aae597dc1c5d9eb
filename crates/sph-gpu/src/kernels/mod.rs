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

/// One compute pipeline. Its bind group 0 has one storage buffer per `@binding(k)` declared in
/// the source, read-only or read-write as declared, so that every entry point of a `.wgsl` file
/// shares the same layout whichever bindings it uses.
#[derive(Debug)]
pub struct Kernel {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    label: String,
}

impl Kernel {
    /// Compile `source` and build the pipeline of entry point `entry`. Shader or pipeline errors
    /// are returned (naming the kernel), never raised as a device panic.
    pub fn new(ctx: &GpuContext, label: &str, source: &str, entry: &str) -> SphResult<Self> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = ctx
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let entries: Vec<wgpu::BindGroupLayoutEntry> = source
            .lines()
            .filter(|l| l.contains("@binding("))
            .enumerate()
            .map(|(k, l)| wgpu::BindGroupLayoutEntry {
                binding: k as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage {
                        read_only: !l.contains("read_write"),
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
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
            return Err(SphError::Other(format!("GPU kernel `{label}`: {e}")));
        }
        Ok(Self {
            pipeline,
            layout,
            label: label.to_string(),
        })
    }

    /// A bind group with `buffers` at bindings 0, 1, … (the kernel's declaration order).
    pub fn bind(&self, ctx: &GpuContext, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
            .iter()
            .enumerate()
            .map(|(k, b)| wgpu::BindGroupEntry {
                binding: k as u32,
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
