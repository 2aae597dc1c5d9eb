//! `sph-bench perf`: the solver's speed on the cases DualSPHysics was timed on (issue 19), so
//! that anyone can repeat the comparison: particle-steps and force evaluations per second, the
//! peak memory per particle, and the ratio to DualSPHysics' figures measured side by side on a
//! 2-core machine.
//!
//! Each run is a child process (`sph-bench perf-one`), so its peak resident set size is its own
//! and runs do not warm each other's caches; the runs of all cases are interleaved (case A, case
//! B, case A, …) so that a change in the machine's load spreads over every case alike, and the
//! report gives medians over the repeats with their range, never one time.

use serde::{Deserialize, Serialize};
use sph_solver::scene::{BYTES_PER_PARTICLE_2D, BYTES_PER_PARTICLE_3D};
use sph_solver::{run_scene, RunOptions, Scene};
use std::path::Path;

/// DualSPHysics' speed on one case (particle-steps per second), measured on the same 2-core
/// machine (issue 19).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Reference {
    /// DualSPHysics 5.4 CPU with 2 OpenMP threads.
    pub two_threads: f64,
    /// With 1 thread, where it was measured.
    pub one_thread: Option<f64>,
}

/// One benchmark case: a built-in scene with the overrides that make it DualSPHysics' case.
#[derive(Clone, Debug)]
pub struct PerfCase {
    /// Name on the command line (`--cases`).
    pub name: &'static str,
    /// Built-in scene.
    pub scene: &'static str,
    /// `--set` overrides.
    pub sets: &'static [&'static str],
    /// DualSPHysics' figures for the same case.
    pub reference: Reference,
}

/// The 2D dam break of README.md's benchmark section (20,000 fluid + 1,002 wall particles,
/// dp 0.01, Wendland h = 1.414 dp, Verlet, Fourtakas δ = 0.1, CFL 0.2, t = 0 … 0.15 s;
/// DualSPHysics 54.5 s, 1.83e6 particle-steps/s) and DualSPHysics' own 3D dam break against a
/// building (`dam_break_building_3d` to t = 0.03 s; DualSPHysics 2.87e5 particle-steps/s with 2
/// threads and 1.42e5 with 1).
pub const CASES: &[PerfCase] = &[
    PerfCase {
        name: "2d",
        scene: "dam_break_2d",
        sets: &[
            "dp=0.01",
            "t_end=0.15",
            "tank.max=[4.0,3.0]",
            "scheme=delta-sph",
            "physics.diffusion=fourtakas",
            "output.frame_interval=0",
            "boundary=dbc",
            "tank.layers=1",
        ],
        reference: Reference {
            two_threads: 1.83e6,
            one_thread: None,
        },
    },
    PerfCase {
        name: "3d",
        scene: "dam_break_building_3d",
        sets: &["t_end=0.03", "output.frame_interval=0"],
        reference: Reference {
            two_threads: 2.87e5,
            one_thread: Some(1.42e5),
        },
    },
];

/// The case named `name`.
pub fn case(name: &str) -> Result<&'static PerfCase, String> {
    CASES.iter().find(|c| c.name == name).ok_or_else(|| {
        format!(
            "unknown case `{name}` (cases: {})",
            CASES.iter().map(|c| c.name).collect::<Vec<_>>().join(", ")
        )
    })
}

/// What one run measured.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PerfRun {
    /// Case name.
    pub case: String,
    /// Rayon threads.
    pub threads: usize,
    /// Particles (fluid + wall).
    pub particles: usize,
    /// Time steps.
    pub steps: u64,
    /// Wall time of the time loop (s; set-up and output of the summary excluded).
    pub wall_seconds: f64,
    /// particles × steps / wall time.
    pub particle_steps_per_second: f64,
    /// particles × force evaluations / wall time.
    pub force_evaluations_per_second: f64,
    /// Peak resident set size of the process (bytes), where the platform tells it.
    pub peak_rss_bytes: Option<u64>,
    /// The bytes of the per-particle arrays themselves (`BYTES_PER_PARTICLE_*` × particles).
    pub array_bytes: u64,
    /// `--set` overrides on top of the case's own (a run at another size, say): such a run is
    /// not DualSPHysics' case, so the report gives it no ratio.
    #[serde(default)]
    pub overrides: Vec<String>,
}

/// Run `case` in this process with `threads` rayon threads (the `perf-one` child), with the
/// scene overrides `extra` after the case's own; frames and CSV observables go to `out`.
pub fn run_case(
    case: &PerfCase,
    threads: usize,
    out: &Path,
    extra: &[String],
) -> Result<PerfRun, String> {
    let sets: Vec<String> = case
        .sets
        .iter()
        .map(|s| s.to_string())
        .chain(extra.iter().cloned())
        .collect();
    let scene = Scene::load(case.scene, &sets).map_err(|e| e.to_string())?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let summary = pool
        .install(|| run_scene(&scene, RunOptions::new(out)))
        .map_err(|e| e.to_string())?;
    if let Some(e) = &summary.error {
        return Err(format!("{}: {e}", case.name));
    }
    let particles = summary.fluid_particles + summary.boundary_particles;
    let per = if scene.dimension == 3 {
        BYTES_PER_PARTICLE_3D
    } else {
        BYTES_PER_PARTICLE_2D
    };
    Ok(PerfRun {
        case: case.name.to_string(),
        threads,
        particles,
        steps: summary.steps,
        wall_seconds: summary.wall_seconds,
        particle_steps_per_second: summary.particle_steps_per_second,
        force_evaluations_per_second: summary.force_evaluations_per_second,
        peak_rss_bytes: crate::memory::peak_rss_bytes(),
        array_bytes: per * particles as u64,
        overrides: extra.to_vec(),
    })
}

/// Median of `v` (the mean of the middle two for an even count); NaN for none.
pub fn median(v: &[f64]) -> f64 {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The report of the runs of each case: medians, ranges, ratios to DualSPHysics and memory,
/// as a markdown table.
pub fn report(runs: &[PerfRun]) -> String {
    let mut md = String::from(
        "| case | threads | particles | steps | particle-steps/s (median, min–max) | force evaluations/s | × DualSPHysics | peak RSS / particle | RSS / arrays |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let mut keys: Vec<(String, Vec<String>, usize)> = runs
        .iter()
        .map(|r| (r.case.clone(), r.overrides.clone(), r.threads))
        .collect();
    keys.sort();
    keys.dedup();
    for (name, overrides, threads) in keys {
        let rs: Vec<&PerfRun> = runs
            .iter()
            .filter(|r| r.case == name && r.overrides == overrides && r.threads == threads)
            .collect();
        let ps: Vec<f64> = rs.iter().map(|r| r.particle_steps_per_second).collect();
        let fe: Vec<f64> = rs.iter().map(|r| r.force_evaluations_per_second).collect();
        let (lo, hi) = ps
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let m = median(&ps);
        let reference =
            case(&name)
                .ok()
                .filter(|_| overrides.is_empty())
                .and_then(|c| match threads {
                    2 => Some(c.reference.two_threads),
                    1 => c.reference.one_thread,
                    _ => None,
                });
        let ratio = reference.map_or("—".to_string(), |r| format!("{:.2}", m / r));
        let rss: Vec<f64> = rs
            .iter()
            .filter_map(|r| r.peak_rss_bytes.map(|b| b as f64 / r.particles as f64))
            .collect();
        let over: Vec<f64> = rs
            .iter()
            .filter_map(|r| r.peak_rss_bytes.map(|b| b as f64 / r.array_bytes as f64))
            .collect();
        let label = if overrides.is_empty() {
            name.clone()
        } else {
            format!("{name} ({})", overrides.join(", "))
        };
        md.push_str(&format!(
            "| {label} | {threads} | {} | {} | {m:.3e} ({lo:.3e}–{hi:.3e}) | {:.3e} | {ratio} | {} | {} |\n",
            rs[0].particles,
            rs[0].steps,
            median(&fe),
            if rss.is_empty() { "—".into() } else { format!("{:.0} B", median(&rss)) },
            if over.is_empty() { "—".into() } else { format!("{:.2}", median(&over)) },
        ));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_and_the_report_ratio() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        let run = |p: f64| PerfRun {
            case: "2d".into(),
            threads: 2,
            particles: 100,
            steps: 10,
            wall_seconds: 1.0,
            particle_steps_per_second: p,
            force_evaluations_per_second: p,
            peak_rss_bytes: Some(100 * 600),
            array_bytes: 100 * 300,
            overrides: Vec::new(),
        };
        let md = report(&[run(1.83e6), run(3.66e6), run(5.49e6)]);
        // the median 3.66e6 over DualSPHysics' 1.83e6, and 600 B against 300 B of arrays
        assert!(md.contains("| 2.00 |"), "{md}");
        assert!(md.contains("| 600 B | 2.00 |"), "{md}");
        // a run at another dp is another row, its own median, and no ratio: it is not
        // DualSPHysics' case
        let resized = |p: f64| PerfRun {
            overrides: vec!["dp=0.005".into()],
            ..run(p)
        };
        let md = report(&[run(1.83e6), resized(7.32e6), run(1.83e6)]);
        assert!(
            md.contains("| 2d | 2 | 100 | 10 | 1.830e6 (1.830e6–1.830e6) | 1.830e6 | 1.00 |"),
            "{md}"
        );
        assert!(
            md.contains(
                "| 2d (dp=0.005) | 2 | 100 | 10 | 7.320e6 (7.320e6–7.320e6) | 7.320e6 | — |"
            ),
            "{md}"
        );
        assert!(case("4d").unwrap_err().contains("2d, 3d"));
    }

    #[test]
    fn the_cases_are_the_documented_scenes() {
        for c in CASES {
            let sets: Vec<String> = c.sets.iter().map(|s| s.to_string()).collect();
            let scene = Scene::load(c.scene, &sets).unwrap();
            let n = scene.particle_estimate();
            match c.name {
                // README.md's benchmark section: 20,000 fluid particles
                "2d" => assert_eq!(n.fluid, 20_000.0),
                // DualSPHysics' CaseDambreak: 128,310 fluid particles
                "3d" => assert_eq!(n.fluid, 128_310.0),
                _ => unreachable!(),
            }
        }
    }
}
