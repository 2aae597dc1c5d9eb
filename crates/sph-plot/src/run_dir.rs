//! `sph plot DIR`: every standard plot of a run directory.

use crate::particles::{plot_particles, ParticlePlotOptions};
use crate::series::{plot_series, Series};
use crate::PlotError;
use sph_io::{read_csv, read_csv_str, read_frame, read_pvd, PvdEntry, Summary, Table, PVD_NAME};
use std::path::{Path, PathBuf};

/// Martin & Moyce (1952), Table 2, n² = 2: surge front Z = x/a against T = t·sqrt(2g/a), with
/// the `#` lines giving source and cross-checks (copied from the project's reference data).
pub const MARTIN_MOYCE_FRONT_CSV: &str =
    include_str!("../../../data/reference/martin_moyce_1952_n2_2_front.csv");

/// The Martin & Moyce (1952) front data as a table with columns `T` and `Z`.
pub fn martin_moyce_front() -> Result<Table, PlotError> {
    Ok(read_csv_str(MARTIN_MOYCE_FRONT_CSV)?)
}

/// Indices of about `n` frames evenly spaced in time: the first, the last and those nearest
/// to equally spaced times between (duplicates removed).
pub fn pick_frames(times: &[f64], n: usize) -> Vec<usize> {
    if times.is_empty() || n == 0 {
        return Vec::new();
    }
    let (t0, t1) = (times[0], times[times.len() - 1]);
    let mut picked: Vec<usize> = (0..n)
        .map(|k| {
            if n == 1 {
                return times.len() - 1;
            }
            let target = t0 + (t1 - t0) * k as f64 / (n - 1) as f64;
            (0..times.len())
                .min_by(|&a, &b| {
                    (times[a] - target)
                        .abs()
                        .total_cmp(&(times[b] - target).abs())
                })
                .unwrap_or(0)
        })
        .collect();
    picked.dedup();
    picked.sort_unstable();
    picked.dedup();
    picked
}

/// A file-name-safe version of a column name.
fn slug(s: &str) -> String {
    let out: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() {
        "column".into()
    } else {
        out
    }
}

/// Velocity profiles (`t,y,u` rows, one profile per time): y against u / max|u|, one line per
/// time, into `plots/<stem>.png`. Scaling by the largest speed keeps the axis readable for the
/// micro-channel speeds (1e-5 m/s) of the Morris et al. cases.
fn plot_profiles(
    table: &Table,
    plots: &Path,
    scene: &str,
    stem: &str,
) -> Result<PathBuf, PlotError> {
    let (t, y, u) = (
        table.column_at(0).unwrap_or_default(),
        table.column_at(1).unwrap_or_default(),
        table.column_at(2).unwrap_or_default(),
    );
    let umax = u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = if umax > 0.0 { umax } else { 1.0 };
    let mut series: Vec<Series> = Vec::new();
    let mut k = 0;
    while k < t.len() {
        let t0 = t[k];
        let mut pts = Vec::new();
        while k < t.len() && t[k] == t0 {
            pts.push((u[k] / scale, y[k]));
            k += 1;
        }
        series.push(Series::line(format!("t = {t0:.4} s"), pts));
    }
    let out = plots.join(format!("{}.png", slug(stem)));
    plot_series(
        &out,
        &format!("{scene}: velocity profiles ({stem}.csv)"),
        &format!("u / {umax:.3e} m/s"),
        "y (m)",
        &series,
    )?;
    Ok(out)
}

/// Write the standard plots of run directory `dir` into `dir/plots/` and return their paths.
///
/// * Reads `dir/summary.json` (required; its scene names the plots).
/// * If `dir/frames.pvd` exists: snapshots of about four frames evenly spaced in time
///   (first, two between, last), coloured by pressure and by speed:
///   `plots/pressure_frame_NNNNN.png`, `plots/speed_frame_NNNNN.png`.
/// * For each `*.csv` in `dir`: each column against the first, `plots/<file>_<column>.png`;
///   velocity profiles (`t,y,u`) as one line per time instead, `plots/<file>.png`. This covers
///   the probes, gauges and forces (`probes.csv`, `gauges.csv`, `forces.csv`): every column
///   against t. A file `reference_<column>.csv` (`t,<column>`, which the run writes for a
///   `[[probe]]` with a `reference`) is drawn as markers over the plot of `<column>`, not on
///   its own.
/// * Dam break: if `front.csv` exists and the summary's extra values hold `column_width` (a, m)
///   and `gravity` (g, m/s², magnitude), also `plots/front_martin_moyce.png`: Z = front/a
///   against T = t·sqrt(2g/a) with the Martin & Moyce (1952) points (no time shift applied).
///   The front is the column `front` of `front.csv`, or its second column.
///
/// Errors name the file concerned: a missing or invalid summary, an unreadable collection,
/// frame or CSV file, invalid `column_width` / `gravity`, or a run directory with nothing to
/// plot.
pub fn plot_run_dir(dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let summary = Summary::read(dir)?;
    let plots = dir.join("plots");
    let mut written = Vec::new();
    let scene = if summary.scene.is_empty() {
        "run".to_string()
    } else {
        summary.scene.clone()
    };

    let pvd = dir.join(PVD_NAME);
    if pvd.exists() {
        let entries: Vec<PvdEntry> = read_pvd(&pvd)?;
        let times: Vec<f64> = entries.iter().map(|e| e.time).collect();
        for k in pick_frames(&times, 4) {
            let entry = &entries[k];
            let frame = read_frame(&entry.file)?;
            let stem = entry.file.file_stem().map_or_else(
                || format!("frame_{k:05}"),
                |s| s.to_string_lossy().into_owned(),
            );
            for field in ["pressure", "speed"] {
                if frame.scalar(field).is_none() && frame.vector(field).is_none() {
                    continue;
                }
                let out = plots.join(format!("{field}_{}.png", slug(&stem)));
                let opts = ParticlePlotOptions {
                    title: Some(scene.clone()),
                    ..Default::default()
                };
                plot_particles(&frame, field, &out, &opts)?;
                written.push(out);
            }
        }
    }

    let mut csvs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| sph_io::IoError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "csv"))
        .collect();
    csvs.sort();
    for csv in &csvs {
        let stem = csv
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        if stem.starts_with("reference_") {
            continue; // drawn over the column it names
        }
        let table = read_csv(csv)?;
        let Some(x_name) = table.header.first() else {
            continue;
        };
        if table.header == ["t", "y", "u"] {
            written.push(plot_profiles(&table, &plots, &scene, &stem)?);
            continue;
        }
        let x = table.column_at(0).unwrap_or_default();
        for (k, name) in table.header.iter().enumerate().skip(1) {
            let y = table.column_at(k).unwrap_or_default();
            let out = plots.join(format!("{}_{}.png", slug(&stem), slug(name)));
            let mut series = vec![Series::line(
                name.clone(),
                x.iter().copied().zip(y).collect(),
            )];
            let reference = dir.join(format!("reference_{name}.csv"));
            if reference.is_file() {
                let r = read_csv(&reference)?;
                let (rx, ry) = (
                    r.column_at(0).unwrap_or_default(),
                    r.column_at(1).unwrap_or_default(),
                );
                series.push(Series::markers(
                    format!("{name} (reference)"),
                    rx.into_iter().zip(ry).collect(),
                ));
            }
            plot_series(
                &out,
                &format!("{scene}: {name} ({stem}.csv)"),
                x_name,
                name,
                &series,
            )?;
            written.push(out);
        }
    }

    let front = dir.join("front.csv");
    if let (true, Some(a), Some(g)) = (
        front.exists(),
        summary.extra.get("column_width"),
        summary.extra.get("gravity"),
    ) {
        let bad = |what: &str, v: &serde_json::Value| PlotError::Input {
            path: Summary::path_in(dir),
            message: format!("`{what}` must be a positive number, found {v}"),
        };
        let a_val = a.as_f64().filter(|v| *v > 0.0 && v.is_finite());
        let g_val = g.as_f64().filter(|v| *v > 0.0 && v.is_finite());
        let a_val = a_val.ok_or_else(|| bad("column_width", a))?;
        let g_val = g_val.ok_or_else(|| bad("gravity", g))?;
        let table = read_csv(&front)?;
        let t = table.column_at(0).unwrap_or_default();
        let x = table
            .column("front")
            .or_else(|| table.column_at(1))
            .ok_or_else(|| PlotError::Input {
                path: front.clone(),
                message: "needs a column `front` or a second column".into(),
            })?;
        let tscale = (2.0 * g_val / a_val).sqrt();
        let sim: Vec<(f64, f64)> = t
            .iter()
            .zip(&x)
            .map(|(t, x)| (t * tscale, x / a_val))
            .collect();
        let mm = martin_moyce_front()?;
        let (mt, mz) = (
            mm.column("T").unwrap_or_default(),
            mm.column("Z").unwrap_or_default(),
        );
        let out = plots.join("front_martin_moyce.png");
        plot_series(
            &out,
            &format!("{scene}: surge front, a = {a_val} m"),
            "T = t·sqrt(2g/a)",
            "Z = x_front / a",
            &[
                Series::line(format!("SPH ({})", summary.scheme), sim),
                Series::markers(
                    "Martin & Moyce (1952), n² = 2",
                    mt.into_iter().zip(mz).collect(),
                ),
            ],
        )?;
        written.push(out);
    }

    if written.is_empty() {
        return Err(PlotError::Input {
            path: dir.to_path_buf(),
            message: format!("nothing to plot: no {PVD_NAME} and no CSV files"),
        });
    }
    Ok(written)
}
