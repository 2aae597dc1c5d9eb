//! Constants shared by the Rust host code and every WGSL kernel, defined once here.
//!
//! [`prelude`] turns them into WGSL `const` declarations that are prepended to each kernel, so a
//! value (the workgroup size, the particle kind codes, the neighbour flag bit, the float type) is
//! never written twice. Per-run values (h, c0, the kernel factors, the periodic box) are formatted
//! from the same Rust `f64`s the CPU solver uses by [`wgsl_real`], with Rust's shortest
//! round-trip formatting, so the WGSL literal converts to the same f32/f64 as `as f32` does.

use crate::Precision;
use std::fmt::Write;

/// Invocations per workgroup of every kernel (lavapipe allows 1024, WebGPU guarantees 256).
pub const WORKGROUP_SIZE: u32 = 256;
/// Kind code of a fluid particle in the device `kind` array.
pub const KIND_FLUID: u32 = 0;
/// Kind code of a wall (boundary) particle in the device `kind` array.
pub const KIND_BOUNDARY: u32 = 1;
/// Set on a neighbour index written by the GPU search when |d|² lies within the rounding margin
/// of R², so that the host decides it with the exact CPU predicate.
pub const BORDER_BIT: u32 = 0x8000_0000;
/// "No particle" for the atomic-min divergence flag.
pub const NO_PARTICLE: u32 = u32::MAX;
/// Largest number of grid cells (the scan handles up to `WORKGROUP_SIZE³` entries, and one
/// dispatch dimension at most 65 535 workgroups).
pub const MAX_CELLS: u32 = 65_535 * WORKGROUP_SIZE;

/// A Rust float as a WGSL literal of the abstract float type (exact round trip of the `f64`).
pub fn wgsl_real(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

/// The WGSL prelude for float type `precision` and dimension `dim`: the shared constants, the
/// `real` and `vecd` aliases, and the helpers every kernel uses (`norm2` sums the squares in the
/// order nalgebra's `norm_squared` does: ((x² + y²) + z²)).
pub fn prelude(precision: Precision, dim: usize) -> String {
    let real = match precision {
        Precision::F32 => "f32",
        Precision::F64 => "f64",
    };
    let max = match precision {
        Precision::F32 => f32::MAX as f64,
        Precision::F64 => f64::MAX,
    };
    let mut s = String::new();
    let _ = writeln!(s, "alias real = {real};");
    let _ = writeln!(s, "alias vecd = vec{dim}<{real}>;");
    let _ = writeln!(s, "const WG: u32 = {WORKGROUP_SIZE}u;");
    let _ = writeln!(s, "const DIM: u32 = {dim}u;");
    let _ = writeln!(s, "const NCOMB: u32 = {}u;", 3u32.pow(dim as u32));
    let _ = writeln!(s, "const KIND_FLUID: u32 = {KIND_FLUID}u;");
    let _ = writeln!(s, "const KIND_BOUNDARY: u32 = {KIND_BOUNDARY}u;");
    let _ = writeln!(s, "const BORDER_BIT: u32 = {BORDER_BIT}u;");
    let _ = writeln!(s, "const NO_PARTICLE: u32 = {NO_PARTICLE}u;");
    let _ = writeln!(s, "const REAL_MAX: real = {};", wgsl_real(max));
    let sq = if dim == 2 {
        "d.x * d.x + d.y * d.y"
    } else {
        "(d.x * d.x + d.y * d.y) + d.z * d.z"
    };
    let _ = writeln!(s, "fn norm2(d: vecd) -> real {{ return {sq}; }}");
    let dt = if dim == 2 {
        "a.x * b.x + a.y * b.y"
    } else {
        "(a.x * b.x + a.y * b.y) + a.z * b.z"
    };
    let _ = writeln!(s, "fn dotd(a: vecd, b: vecd) -> real {{ return {dt}; }}");
    let _ = writeln!(
        s,
        "fn finite(x: real) -> bool {{ return abs(x) <= REAL_MAX; }}"
    );
    s
}

/// WGSL load/store helpers for flat arrays of `dim` reals per particle: `ld_NAME(i) -> vecd`
/// and `st_NAME(i, v)`, for each buffer name given (the kernel declares the buffer itself).
pub fn vector_access(dim: usize, names: &[&str], store: bool) -> String {
    let mut s = String::new();
    for n in names {
        let comps: Vec<String> = (0..dim)
            .map(|k| format!("{n}[i * {dim}u + {k}u]"))
            .collect();
        let _ = writeln!(
            s,
            "fn ld_{n}(i: u32) -> vecd {{ return vecd({}); }}",
            comps.join(", ")
        );
        if store {
            let xyz = ["x", "y", "z"];
            let body: Vec<String> = (0..dim)
                .map(|k| format!("{n}[i * {dim}u + {k}u] = v.{};", xyz[k]))
                .collect();
            let _ = writeln!(s, "fn st_{n}(i: u32, v: vecd) {{ {} }}", body.join(" "));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_round_trip() {
        for x in [0.1, 1.0, 1e-7, 88.58893836, f32::MAX as f64, 3.0e300] {
            let s = wgsl_real(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
            assert!(
                s.contains('.') || s.contains('e'),
                "{s} would be an integer literal"
            );
        }
    }
}
