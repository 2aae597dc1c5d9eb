//! Line and marker plots of (x, y) series with a legend.

use crate::colormap::palette;
use crate::render::{finite_range, pad_range, render_png, text, DrawResult};
use crate::PlotError;
use plotters::prelude::*;
use std::path::Path;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A polyline through the points (broken where a value is not finite): simulation output.
    #[default]
    Line,
    /// One marker per point: experimental or reference data.
    Markers,
}

/// A named sequence of (x, y) points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// How to draw them.
    pub style: SeriesStyle,
}

impl Series {
    /// A series drawn as a line.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            style: SeriesStyle::Line,
        }
    }

    /// A series drawn as markers.
    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            style: SeriesStyle::Markers,
        }
    }
}

/// Image size of [`plot_series`] (pixels).
pub const SERIES_SIZE: (u32, u32) = (1000, 650);

/// Plot `series` against common axes into the PNG `out` ([`SERIES_SIZE`]), with a title, axis
/// labels and a legend: in a corner without points if there is one, else in a column right of
/// the chart, so that it never hides a point. Non-finite points are skipped.
pub fn plot_series(
    out: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    plot_series_sized(out, SERIES_SIZE, title, x_label, y_label, series)
}

/// [`plot_series`] with an explicit image size (width, height) in pixels.
pub fn plot_series_sized(
    out: &Path,
    size: (u32, u32),
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    let all = || series.iter().flat_map(|s| s.points.iter().copied());
    let finite = || all().filter(|p| p.0.is_finite() && p.1.is_finite());
    let xr = pad_range(
        finite_range(finite().map(|p| p.0)).unwrap_or((0.0, 1.0)),
        0.03,
    );
    let yr = pad_range(
        finite_range(finite().map(|p| p.1)).unwrap_or((0.0, 1.0)),
        0.05,
    );
    // The legend's box as a fraction of the plotting area (about 9 pixels a character and 20
    // a row at its font size, the area the image less the axis labels and the caption).
    let longest = series
        .iter()
        .map(|s| s.name.chars().count())
        .max()
        .unwrap_or(0) as f64;
    let box_w = (longest * 9.0 + 50.0) / (f64::from(size.0) - 130.0).max(1.0);
    let box_h = (series.len() as f64 * 20.0 + 16.0) / (f64::from(size.1) - 120.0).max(1.0);
    // What the legend could hide: the markers, and each line sampled ten times a segment.
    let mut drawn: Vec<(f64, f64)> = Vec::new();
    for s in series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        drawn.extend(&pts);
        if s.style == SeriesStyle::Line {
            for w in pts.windows(2) {
                drawn.extend((1..10).map(|k| {
                    let a = f64::from(k) / 10.0;
                    (
                        w[0].0 + a * (w[1].0 - w[0].0),
                        w[0].1 + a * (w[1].1 - w[0].1),
                    )
                }));
            }
        }
    }
    // Legend in the corner (of the four) where its box would cover the fewest of them.
    let corner_count = |right: bool, top: bool| {
        drawn
            .iter()
            .filter(|p| {
                let fx = (p.0 - xr.0) / (xr.1 - xr.0);
                let fy = (p.1 - yr.0) / (yr.1 - yr.0);
                (if right { fx > 1.0 - box_w } else { fx < box_w })
                    && (if top { fy > 1.0 - box_h } else { fy < box_h })
            })
            .count()
    };
    let corners = [
        (SeriesLabelPosition::UpperRight, corner_count(true, true)),
        (SeriesLabelPosition::UpperLeft, corner_count(false, true)),
        (SeriesLabelPosition::LowerRight, corner_count(true, false)),
        (SeriesLabelPosition::LowerLeft, corner_count(false, false)),
    ];
    let (legend_pos, emptiest) = corners
        .into_iter()
        .min_by_key(|c| c.1)
        .unwrap_or((SeriesLabelPosition::UpperRight, 0));
    // the box would cover something in every corner: the legend goes beside the chart, as
    // wide as its longest entry, at most half the image
    let beside = !series.is_empty() && emptiest > 0;
    let legend_width = if beside {
        ((longest * 9.0 + 60.0) as u32).min(size.0 / 2)
    } else {
        0
    };

    render_png(out, size, |root| -> DrawResult {
        let (chart_area, legend_area) = root.split_horizontally(size.0 - legend_width);
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(title, text(24))
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(90)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(text(15))
            .axis_desc_style(text(18))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (k, s) in series.iter().enumerate() {
            let colour = palette(k);
            match s.style {
                SeriesStyle::Line => {
                    // One path per run of finite points.
                    let mut segments: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                    for p in &s.points {
                        if p.0.is_finite() && p.1.is_finite() {
                            if let Some(seg) = segments.last_mut() {
                                seg.push(*p);
                            }
                        } else if segments.last().is_some_and(|seg| !seg.is_empty()) {
                            segments.push(Vec::new());
                        }
                    }
                    let mut first = true;
                    for seg in segments.into_iter().filter(|s| !s.is_empty()) {
                        let a = chart.draw_series(LineSeries::new(seg, colour.stroke_width(2)))?;
                        if std::mem::take(&mut first) {
                            a.label(s.name.as_str()).legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2))
                            });
                        }
                    }
                }
                SeriesStyle::Markers => {
                    chart
                        .draw_series(
                            s.points
                                .iter()
                                .filter(|p| p.0.is_finite() && p.1.is_finite())
                                .map(|p| Circle::new(*p, 4, colour.filled())),
                        )?
                        .label(s.name.as_str())
                        .legend(move |(x, y)| Circle::new((x + 12, y), 4, colour.filled()));
                }
            }
        }
        if beside {
            draw_legend_column(&legend_area, series)?;
        } else if !series.is_empty() {
            chart
                .configure_series_labels()
                .position(legend_pos)
                .label_font(text(16))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.5))
                .draw()?;
        }
        Ok(())
    })
}

/// The legend as a column of entries (glyph and name, in series order) from the top of `area`.
fn draw_legend_column(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    series: &[Series],
) -> DrawResult {
    // from the chart's top, below the caption
    let (x0, mut y) = (8, 60);
    for (k, s) in series.iter().enumerate() {
        let colour = palette(k);
        match s.style {
            SeriesStyle::Line => area.draw(&PathElement::new(
                vec![(x0, y), (x0 + 24, y)],
                colour.stroke_width(2),
            ))?,
            SeriesStyle::Markers => area.draw(&Circle::new((x0 + 12, y), 4, colour.filled()))?,
        }
        area.draw(&Text::new(s.name.as_str(), (x0 + 34, y - 9), text(16)))?;
        y += 24;
    }
    Ok(())
}
