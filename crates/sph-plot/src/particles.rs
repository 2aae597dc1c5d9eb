//! Particle snapshots: positions coloured by a scalar field, with a colour bar.

use crate::colormap::{viridis, BOUNDARY_COLOUR};
use crate::render::{finite_range, format_time, pad_range, render_png, text, DrawResult};
use crate::PlotError;
use plotters::prelude::*;
use sph_io::Frame;
use std::path::Path;

/// Which coordinates a snapshot shows (horizontal, vertical).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum View {
    /// x–y for 2D frames, x–z (a side view, z up) for 3D frames. For 1D frames the vertical
    /// axis shows the field value against x instead.
    #[default]
    Auto,
    /// x horizontal, y vertical.
    XY,
    /// x horizontal, z vertical (side view of a 3D run with gravity along −z).
    XZ,
    /// y horizontal, z vertical.
    YZ,
}

/// Options of [`plot_particles`].
#[derive(Clone, Debug, PartialEq)]
pub struct ParticlePlotOptions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Colour range; `None` uses the minimum and maximum of the non-boundary particles.
    pub range: Option<(f64, f64)>,
    /// Which coordinates to show.
    pub view: View,
    /// Text put before the field name in the title (e.g. the scene name).
    pub title: Option<String>,
    /// Marker radius in pixels; `None` derives it from the particle spacing so that markers
    /// of neighbouring particles about touch.
    pub point_radius: Option<u32>,
}

impl Default for ParticlePlotOptions {
    fn default() -> Self {
        Self {
            width: 1200,
            height: 750,
            range: None,
            view: View::Auto,
            title: None,
            point_radius: None,
        }
    }
}

/// Median nearest-neighbour distance over a sample of up to 256 points (brute force against
/// all points, so O(256 n)); `None` for fewer than two distinct points.
fn typical_spacing(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 2 {
        return None;
    }
    let stride = pts.len().div_ceil(256);
    let mut d: Vec<f64> = pts
        .iter()
        .step_by(stride)
        .filter_map(|a| {
            pts.iter()
                .map(|b| (a.0 - b.0).hypot(a.1 - b.1))
                .filter(|r| *r > 0.0)
                .min_by(f64::total_cmp)
        })
        .collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// Draw a snapshot of `frame`: particle positions, coloured by the scalar field `field` (or
/// by the magnitude of a vector field of that name), to the PNG file `out`.
///
/// Boundary particles (`kind` = 1) are drawn grey underneath the others and do not enter the
/// automatic colour range; non-finite values are drawn magenta; particles whose position is
/// not finite are left out. Both axes have the same scale (equal aspect ratio), the range is
/// extended in one direction to fill the image. A colour bar on the right shows the value
/// range, and the title gives the field and the frame's time. See [`View`] for which
/// coordinates are shown.
///
/// Errors if the field does not exist (listing those that do), the size is outside
/// 200..=16384 pixels, `out` does not end in `.png`, or the file cannot be written.
pub fn plot_particles(
    frame: &Frame,
    field: &str,
    out: &Path,
    opts: &ParticlePlotOptions,
) -> Result<(), PlotError> {
    frame.validate()?;
    let values: Vec<f64> = match (frame.scalar(field), frame.vector(field)) {
        (Some(v), _) => v.to_vec(),
        (None, Some(v)) => v
            .iter()
            .map(|a| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())
            .collect(),
        (None, None) => {
            let mut available: Vec<String> = frame.scalars.keys().cloned().collect();
            available.extend(frame.vectors.keys().cloned());
            return Err(PlotError::UnknownField {
                field: field.to_string(),
                available,
            });
        }
    };
    let boundary: Vec<bool> = match frame.scalar(sph_io::fields::KIND) {
        Some(k) => k.iter().map(|k| *k == 1.0).collect(),
        None => vec![false; frame.len()],
    };
    let one_d = frame.dimension == 1 && opts.view == View::Auto;
    let (ax, ay, xl, yl) = match (opts.view, frame.dimension) {
        (View::XY, _) | (View::Auto, 1 | 2) => (0, 1, "x (m)", "y (m)"),
        (View::XZ, _) | (View::Auto, _) => (0, 2, "x (m)", "z (m)"),
        (View::YZ, _) => (1, 2, "y (m)", "z (m)"),
    };
    // (x, y, value, boundary) of every particle with a finite position.
    let pts: Vec<(f64, f64, f64, bool)> = frame
        .points
        .iter()
        .zip(&values)
        .zip(&boundary)
        .map(|((p, v), b)| (p[ax], if one_d { *v } else { p[ay] }, *v, *b))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let colour_range = opts
        .range
        .or_else(|| finite_range(pts.iter().filter(|p| !p.3).map(|p| p.2)))
        .or_else(|| finite_range(pts.iter().map(|p| p.2)))
        .unwrap_or((0.0, 1.0));
    let (vmin, vmax) = if colour_range.1 > colour_range.0 {
        colour_range
    } else {
        pad_range(colour_range, 0.0)
    };
    let bx = pad_range(
        finite_range(pts.iter().map(|p| p.0)).unwrap_or((0.0, 1.0)),
        0.03,
    );
    let by = pad_range(
        finite_range(pts.iter().map(|p| p.1)).unwrap_or((0.0, 1.0)),
        0.03,
    );
    let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
    let spacing = if one_d { None } else { typical_spacing(&xy) };
    let bar_label = match field {
        "pressure" => "pressure (Pa)".to_string(),
        "speed" | "velocity" => format!("{field} (m/s)"),
        "density" => match frame.dimension {
            1 => "density (kg/m)",
            2 => "density (kg/m²)",
            _ => "density (kg/m³)",
        }
        .to_string(),
        "mass" => "mass (kg)".to_string(),
        _ => field.to_string(),
    };
    let title = format!(
        "{}{field} at t = {} s",
        opts.title
            .as_ref()
            .map(|t| format!("{t}: "))
            .unwrap_or_default(),
        format_time(frame.time)
    );

    render_png(out, (opts.width, opts.height), |root| -> DrawResult {
        let area = root.titled(&title, text(26))?;
        let bar_width = 140.min(opts.width / 4);
        let (plot_area, bar_area) = area.split_horizontally(opts.width - bar_width);
        let (margin, x_lab, y_lab) = (15, 50, 80);
        let build = |xr: (f64, f64), yr: (f64, f64)| {
            ChartBuilder::on(&plot_area)
                .margin(margin)
                .x_label_area_size(x_lab)
                .y_label_area_size(y_lab)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        };
        // Equal aspect: one scale (pixels per metre) on both axes, the range widened along the
        // axis that has room to spare.
        let (pw, ph) = build(bx, by)?.plotting_area().dim_in_pixel();
        let (xr, yr) = if one_d {
            (bx, by)
        } else {
            let scale = (pw as f64 / (bx.1 - bx.0)).min(ph as f64 / (by.1 - by.0));
            let (cx, cy) = (0.5 * (bx.0 + bx.1), 0.5 * (by.0 + by.1));
            let (hx, hy) = (0.5 * pw as f64 / scale, 0.5 * ph as f64 / scale);
            ((cx - hx, cx + hx), (cy - hy, cy + hy))
        };
        let mut chart = build(xr, yr)?;
        chart
            .configure_mesh()
            .x_desc(xl)
            .y_desc(if one_d { field } else { yl })
            .label_style(text(15))
            .axis_desc_style(text(18))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let scale = pw.max(1) as f64 / (xr.1 - xr.0);
        let radius = opts.point_radius.unwrap_or_else(|| {
            spacing.map_or(3, |d| (0.5 * d * scale).round().clamp(1.0, 12.0) as u32)
        });
        let t = |v: f64| (v - vmin) / (vmax - vmin);
        chart.draw_series(
            pts.iter()
                .filter(|p| p.3)
                .map(|p| Circle::new((p.0, p.1), radius, BOUNDARY_COLOUR.filled())),
        )?;
        chart.draw_series(
            pts.iter()
                .filter(|p| !p.3)
                .map(|p| Circle::new((p.0, p.1), radius, viridis(t(p.2)).filled())),
        )?;

        // Colour bar, aligned with the plotting area vertically.
        let mut bar = ChartBuilder::on(&bar_area)
            .margin_top(margin)
            .margin_bottom(margin + x_lab)
            .margin_left(10)
            .margin_right(5)
            .set_label_area_size(LabelAreaPosition::Right, bar_width.saturating_sub(45))
            .build_cartesian_2d(0.0..1.0, vmin..vmax)?;
        bar.configure_mesh()
            .disable_x_mesh()
            .disable_y_mesh()
            .disable_x_axis()
            .y_desc(bar_label.as_str())
            .label_style(text(14))
            .axis_desc_style(text(17))
            .draw()?;
        let n = 128;
        bar.draw_series((0..n).map(|k| {
            let a = vmin + (vmax - vmin) * k as f64 / n as f64;
            let b = vmin + (vmax - vmin) * (k + 1) as f64 / n as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                viridis((k as f64 + 0.5) / n as f64).filled(),
            )
        }))?;
        Ok(())
    })
}
