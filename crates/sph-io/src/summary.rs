//! `summary.json`: what a run was and how it went, as pretty JSON.

use crate::fsutil::{read_text, write_atomic};
use crate::{IoError, IoResult};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// File name of the summary inside a run directory.
pub const SUMMARY_NAME: &str = "summary.json";

/// How a run ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// The run reached its end time.
    #[default]
    Completed,
    /// The run stopped with an error (see [`Summary::error`]).
    Failed,
    /// The run was stopped by a signal (Ctrl-C, SIGTERM) at the end of a step, after writing a
    /// checkpoint from which `sph run --restart DIR` continues it.
    Interrupted,
}

/// Serialize non-finite floats as `null` (JSON has no NaN) and read `null` back as NaN; for
/// `#[serde(with = "sph_io::nullable_f64")]` on any record with measurements that may be missing.
pub mod nullable_f64 {
    use serde::{Deserialize, Deserializer, Serializer};

    /// A finite value as a number, anything else as `null`.
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_none()
        }
    }

    /// A number, or NaN for `null`.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// The record of one run, written as `summary.json` in its output directory.
///
/// Floating-point fields that are not finite (e.g. a mass error after a failure) are written as
/// `null` and read back as NaN. Scene-specific values go into [`extra`](Summary::extra), which
/// is flattened into the top-level JSON object.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scene name (e.g. `dam_break`).
    pub scene: String,
    /// Scheme (e.g. `wcsph`, `dtsph`).
    pub scheme: String,
    /// Kernel (e.g. `wendland_c2`).
    pub kernel: String,
    /// Boundary treatment (e.g. `dbc`, `mdbc`).
    pub boundary: String,
    /// Where it ran (e.g. `cpu (2 threads)`, a GPU name).
    pub device: String,
    /// Spatial dimension (1, 2 or 3).
    pub dimension: usize,
    /// Initial particle spacing (m).
    #[serde(with = "nullable_f64")]
    pub dp: f64,
    /// Smoothing length (m).
    #[serde(with = "nullable_f64")]
    pub h: f64,
    /// Number of fluid particles at the start.
    pub fluid_particles: usize,
    /// Number of boundary particles.
    pub boundary_particles: usize,
    /// Time steps taken.
    pub steps: u64,
    /// Evaluations of the right-hand side (forces), ≥ steps for multi-stage integrators.
    pub force_evaluations: u64,
    /// Requested end time (s).
    #[serde(with = "nullable_f64")]
    pub t_end: f64,
    /// Simulated time reached (s); below `t_end` for a failed run.
    #[serde(with = "nullable_f64")]
    pub t_reached: f64,
    /// Wall-clock duration of the run (s).
    #[serde(with = "nullable_f64")]
    pub wall_seconds: f64,
    /// Particle count × steps / wall time.
    #[serde(with = "nullable_f64")]
    pub particle_steps_per_second: f64,
    /// Force evaluations / wall time.
    #[serde(with = "nullable_f64")]
    pub force_evaluations_per_second: f64,
    /// Relative change of the total fluid mass, (M_end − M_0) / M_0.
    #[serde(with = "nullable_f64")]
    pub mass_error: f64,
    /// How the run ended.
    pub status: RunStatus,
    /// The error message of a failed run (omitted from the JSON when `None`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Scene-specific values (e.g. `column_width`, `column_height`, `gravity`, `rho0`),
    /// flattened into the top-level object.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl Summary {
    /// Path of the summary in run directory `dir`.
    pub fn path_in(dir: impl AsRef<Path>) -> PathBuf {
        dir.as_ref().join(SUMMARY_NAME)
    }

    /// Write `dir/summary.json` atomically as pretty JSON; returns its path.
    pub fn write(&self, dir: impl AsRef<Path>) -> IoResult<PathBuf> {
        let path = Self::path_in(dir);
        let mut text = serde_json::to_string_pretty(self).map_err(|source| IoError::Json {
            path: path.clone(),
            source,
        })?;
        text.push('\n');
        write_atomic(&path, text.as_bytes())?;
        Ok(path)
    }

    /// Read `dir/summary.json`; errors name the file (and the line for bad JSON).
    pub fn read(dir: impl AsRef<Path>) -> IoResult<Self> {
        Self::read_file(Self::path_in(dir))
    }

    /// Read a summary from an explicit file path.
    pub fn read_file(path: impl AsRef<Path>) -> IoResult<Self> {
        let path = path.as_ref();
        let text = read_text(path)?;
        serde_json::from_str(&text).map_err(|source| IoError::Json {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Set a scene-specific value (see [`extra`](Summary::extra)).
    pub fn set_extra(&mut self, key: impl Into<String>, value: impl Into<Value>) {
        self.extra.insert(key.into(), value.into());
    }

    /// A scene-specific number, if present and numeric.
    pub fn extra_f64(&self, key: &str) -> Option<f64> {
        self.extra.get(key).and_then(Value::as_f64)
    }
}
