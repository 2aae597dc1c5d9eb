//! Shared plumbing: the embedded font, atomic PNG output, ranges and errors.

use crate::PlotError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Font family name every text style of this crate uses.
pub(crate) const FONT: &str = "sans-serif";

static FONT_INIT: Once = Once::new();

/// Register DejaVu Sans (compiled in) with plotters' `ab_glyph` text backend, once.
pub(crate) fn init_font() {
    FONT_INIT.call_once(|| {
        // The font is a fixed, valid TrueType file: registration cannot fail at run time
        // unless the `dejavu` crate is broken, which the tests would show.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Encode an 8-bit RGB image as PNG into `path` (plotters draws into the buffer; the `png`
/// crate encodes it, see Cargo.toml).
fn write_rgb_png(path: &Path, size: (u32, u32), rgb: &[u8]) -> DrawResult {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, size.0, size.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
}

/// Smallest and largest accepted image edge (pixels).
pub(crate) const MIN_SIZE: u32 = 200;
/// Largest accepted image edge (pixels).
pub(crate) const MAX_SIZE: u32 = 16_384;

/// Render a PNG of `size` pixels into `out` atomically: the drawing goes to a temporary file
/// beside `out`, which is renamed over `out` when complete. Parent directories are created.
pub(crate) fn render_png(
    out: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult,
) -> Result<(), PlotError> {
    init_font();
    let bad = |message: String| PlotError::Input {
        path: out.to_path_buf(),
        message,
    };
    if !(MIN_SIZE..=MAX_SIZE).contains(&size.0) || !(MIN_SIZE..=MAX_SIZE).contains(&size.1) {
        return Err(bad(format!(
            "image size {}x{} outside {MIN_SIZE}..={MAX_SIZE} pixels",
            size.0, size.1
        )));
    }
    let ext_ok = out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    let name = out
        .file_stem()
        .filter(|_| ext_ok)
        .ok_or_else(|| bad("output file name must end in .png".into()))?;
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| sph_io::IoError::io(parent, e))?;
    }
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(".tmp.png");
    let tmp = out.with_file_name(tmp_name);
    let result = (|| -> DrawResult {
        let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
            root.fill(&WHITE)?;
            draw(&root)?;
            root.present()?;
        }
        write_rgb_png(&tmp, size, &rgb)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(PlotError::Draw {
            path: out.to_path_buf(),
            message: e.to_string(),
        });
    }
    std::fs::rename(&tmp, out).map_err(|e| sph_io::IoError::io(out, e))?;
    Ok(())
}

/// The range of the finite values of `it`, or `None` if there are none.
pub(crate) fn finite_range(it: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    it.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Widen a range by `frac` of its span on each side; a degenerate range gets a span of its own.
pub(crate) fn pad_range((lo, hi): (f64, f64), frac: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 && span.is_finite() {
        (lo - frac * span, hi + frac * span)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    }
}

/// A time for a title: fixed decimals, or exponent notation for tiny values.
pub(crate) fn format_time(t: f64) -> String {
    if t != 0.0 && t.abs() < 1e-3 {
        format!("{t:.3e}")
    } else {
        format!("{t:.4}")
    }
}

/// Text style of the crate's font at `size` pixels.
pub(crate) fn text(size: u32) -> TextStyle<'static> {
    (FONT, size).into_font().into()
}
