//! PNG plots of SPH results: particle snapshots coloured by a field ([`plot_particles`]),
//! (x, y) series against references ([`plot_series`]) and every standard plot of a run
//! directory ([`plot_run_dir`], what `sph plot DIR` does).
//!
//! ```
//! use sph_io::Frame;
//! use sph_plot::{plot_particles, plot_series, ParticlePlotOptions, Series};
//!
//! let dir = std::env::temp_dir().join(format!("sph-plot-doc-{}", std::process::id()));
//!
//! // A 10 x 10 block of particles whose pressure grows with depth.
//! let dp = 0.01;
//! let points: Vec<[f64; 3]> = (0..100)
//!     .map(|k| [(k % 10) as f64 * dp, (k / 10) as f64 * dp, 0.0])
//!     .collect();
//! let pressure = points.iter().map(|p| 1000.0 * 9.81 * (0.1 - p[1])).collect();
//! let mut frame = Frame::new(0.25, 2, points);
//! frame.add_scalar("pressure", pressure)?;
//! plot_particles(&frame, "pressure", &dir.join("p.png"), &ParticlePlotOptions::default())?;
//!
//! let decay: Vec<(f64, f64)> = (0..50).map(|k| (k as f64 * 0.1, (-0.5 * k as f64 * 0.1).exp())).collect();
//! plot_series(&dir.join("decay.png"), "Decay", "t (s)", "E / E0", &[Series::line("exp(-t/2)", decay)])?;
//! assert!(dir.join("p.png").exists() && dir.join("decay.png").exists());
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), sph_plot::PlotError>(())
//! ```
//!
//! Text is rasterised by plotters' `ab_glyph` backend with DejaVu Sans compiled into the
//! binary, so no system font or library (fontconfig, freetype) is needed.

mod colormap;
mod particles;
mod render;
mod run_dir;
mod series;

pub use colormap::viridis;
pub use particles::{plot_particles, ParticlePlotOptions, View};
pub use run_dir::{martin_moyce_front, pick_frames, plot_run_dir, MARTIN_MOYCE_FRONT_CSV};
pub use series::{plot_series, plot_series_sized, Series, SeriesStyle, SERIES_SIZE};

use std::path::PathBuf;
use thiserror::Error;

/// What went wrong while plotting; variants name the file or field concerned.
#[derive(Debug, Error)]
pub enum PlotError {
    /// Reading an input (summary, frame, CSV) or writing the image failed.
    #[error(transparent)]
    Io(#[from] sph_io::IoError),
    /// The requested field is not in the frame.
    #[error("frame has no field `{field}` (available: {})", available.join(", "))]
    UnknownField {
        /// The requested name.
        field: String,
        /// The fields the frame has.
        available: Vec<String>,
    },
    /// An input or argument is unusable (bad image size, missing column, invalid summary value).
    #[error("{}: {message}", path.display())]
    Input {
        /// The file concerned (an input, or the image that would have been written).
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The drawing backend failed.
    #[error("{}: drawing failed: {message}", path.display())]
    Draw {
        /// The image being drawn.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}
