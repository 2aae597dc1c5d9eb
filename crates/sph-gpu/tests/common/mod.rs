//! Shared by the GPU integration tests: one device per precision, or a printed skip.

use sph_gpu::{GpuContext, Precision};
use std::sync::{Arc, OnceLock};

static F32: OnceLock<Result<Arc<GpuContext>, String>> = OnceLock::new();
static F64: OnceLock<Result<Arc<GpuContext>, String>> = OnceLock::new();

/// The shared device of `precision`, or `None` after printing why the test is skipped. Where an
/// adapter must exist (CI sets `CI`, or `SPH_GPU_REQUIRED=1`), a missing one fails the test
/// instead, so GPU tests never pass silently there.
#[allow(dead_code)]
pub fn device(precision: Precision, test: &str) -> Option<Arc<GpuContext>> {
    let cell = match precision {
        Precision::F32 => &F32,
        Precision::F64 => &F64,
    };
    match cell.get_or_init(|| GpuContext::new(precision).map_err(|e| e.to_string())) {
        Ok(ctx) => Some(ctx.clone()),
        Err(e) => {
            let required = std::env::var_os("CI").is_some()
                || std::env::var("SPH_GPU_REQUIRED").is_ok_and(|v| v == "1");
            if required {
                panic!("{test}: a GPU adapter is required here (CI / SPH_GPU_REQUIRED) but: {e}");
            }
            eprintln!("SKIPPED {test} ({}): {e}", precision.as_str());
            None
        }
    }
}
