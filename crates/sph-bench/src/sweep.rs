//! The grid of runs, one run in this process ([`run_one`]) and one run in a child process
//! ([`run_child`]), which is how the sweep measures each run's peak memory on its own.

use crate::cases::{measure, scheme_label, Case, RunSpec, Setup, BOUNDARIES, SCHEMES};
use crate::memory::peak_rss_bytes;
use serde::{Deserialize, Serialize};
use sph_io::RunStatus;
use sph_solver::{run_scene, RunOptions};
use sph_solver::{BoundaryName, DiffusionName, KernelName, SchemeName};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How a run of the sweep ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Ran to the end and was compared with the reference.
    Completed,
    /// Started but diverged (or its output could not be compared, or the child crashed).
    Failed,
    /// Stopped by the sweep's time limit.
    Timeout,
    /// Rejected before it started: a model this build does not have (e.g. a scheme still being
    /// added) or an invalid combination.
    Skipped,
}

impl Status {
    /// The word written to the CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Failed => "failed",
            Status::Timeout => "timeout",
            Status::Skipped => "skipped",
        }
    }
}

/// The result of one run: one row of `accuracy.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// What was run.
    pub spec: RunSpec,
    /// How it ended.
    pub status: Status,
    /// The case's error ([`Case::error_name`]); NaN unless completed.
    #[serde(with = "sph_io::nullable_f64")]
    pub error: f64,
    /// The case's second measure ([`Case::secondary_name`]); NaN unless completed.
    #[serde(with = "sph_io::nullable_f64")]
    pub secondary: f64,
    /// Wall time of the time loop (s, from summary.json), NaN if it never started.
    #[serde(with = "sph_io::nullable_f64")]
    pub wall_seconds: f64,
    /// Wall time of the whole child process (s): set-up, run and comparison.
    #[serde(with = "sph_io::nullable_f64")]
    pub process_seconds: f64,
    /// Fluid + wall particles.
    pub particles: usize,
    /// Time steps taken.
    pub steps: u64,
    /// Particle-steps per second of wall time (summary.json).
    #[serde(with = "sph_io::nullable_f64")]
    pub particle_steps_per_second: f64,
    /// Peak resident memory of the run's process (MiB), NaN where unknown.
    #[serde(with = "sph_io::nullable_f64")]
    pub peak_rss_mib: f64,
    /// Why it failed or was skipped (empty otherwise).
    pub message: String,
}

impl Record {
    /// A record without measurements.
    pub fn empty(spec: RunSpec, status: Status, message: impl Into<String>) -> Self {
        Self {
            spec,
            status,
            error: f64::NAN,
            secondary: f64::NAN,
            wall_seconds: f64::NAN,
            process_seconds: f64::NAN,
            particles: 0,
            steps: 0,
            particle_steps_per_second: f64::NAN,
            peak_rss_mib: f64::NAN,
            message: message.into(),
        }
    }
}

/// Run `spec` in this process with output into `dir`, compare with the reference and record
/// the peak memory of this process. Never panics on a bad spec: a rejected scene is `skipped`,
/// a diverged run `failed`.
pub fn run_one(spec: &RunSpec, dir: &Path) -> Record {
    let start = Instant::now();
    let mut rec = match spec.scene() {
        Err(e) => Record::empty(spec.clone(), Status::Skipped, e),
        Ok(scene) => {
            let mut opts = RunOptions::new(dir);
            opts.write_frames = false;
            match run_scene(&scene, opts) {
                Err(e) => Record::empty(spec.clone(), Status::Failed, e.to_string()),
                Ok(summary) => {
                    let mut r = Record::empty(spec.clone(), Status::Failed, "");
                    r.wall_seconds = summary.wall_seconds;
                    r.particles = summary.fluid_particles + summary.boundary_particles;
                    r.steps = summary.steps;
                    r.particle_steps_per_second = summary.particle_steps_per_second;
                    if summary.status == RunStatus::Completed {
                        match measure(spec.case, &scene, dir, &summary) {
                            Ok((e, s)) => {
                                r.status = Status::Completed;
                                r.error = e;
                                r.secondary = s;
                            }
                            Err(e) => r.message = format!("comparison: {e}"),
                        }
                    } else if summary.status == RunStatus::Interrupted {
                        r.message = "interrupted".into();
                    } else {
                        r.message = summary.error.clone().unwrap_or_default();
                    }
                    r
                }
            }
        }
    };
    rec.process_seconds = start.elapsed().as_secs_f64();
    rec.peak_rss_mib = peak_rss_bytes().map_or(f64::NAN, |b| b as f64 / (1024.0 * 1024.0));
    rec
}

/// The file a child writes its [`Record`] into.
pub const RESULT_NAME: &str = "result.json";

/// Run `spec` in a child process (`exe run-one --spec JSON --out DIR`, `exe` normally this
/// executable), killed after `timeout`. The child measures its own peak memory; a child that
/// crashes or writes no result gives a `failed` record with the end of its stderr.
pub fn run_child(exe: &Path, spec: &RunSpec, dir: &Path, timeout: Duration) -> Record {
    let _ = std::fs::remove_dir_all(dir);
    let json = match serde_json::to_string(spec) {
        Ok(j) => j,
        Err(e) => return Record::empty(spec.clone(), Status::Failed, e.to_string()),
    };
    if let Err(e) = std::fs::create_dir_all(dir) {
        return Record::empty(
            spec.clone(),
            Status::Failed,
            format!("{}: {e}", dir.display()),
        );
    }
    let stderr_path = dir.join("stderr.txt");
    let stderr = match std::fs::File::create(&stderr_path) {
        Ok(f) => f,
        Err(e) => return Record::empty(spec.clone(), Status::Failed, e.to_string()),
    };
    let start = Instant::now();
    let child = Command::new(exe)
        .arg("run-one")
        .arg("--spec")
        .arg(&json)
        .arg("--out")
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => {
            return Record::empty(
                spec.clone(),
                Status::Failed,
                format!("cannot start {}: {e}", exe.display()),
            )
        }
    };
    let exit = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Ok(status),
            Ok(None) if start.elapsed() > timeout => {
                let _ = child.kill();
                let _ = child.wait();
                break Err(());
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => {
                return Record::empty(spec.clone(), Status::Failed, format!("wait: {e}"));
            }
        }
    };
    let elapsed = start.elapsed().as_secs_f64();
    if exit.is_err() {
        let mut r = Record::empty(
            spec.clone(),
            Status::Timeout,
            format!("killed after {:.0} s", timeout.as_secs_f64()),
        );
        r.process_seconds = elapsed;
        return r;
    }
    let result = std::fs::read_to_string(dir.join(RESULT_NAME))
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str::<Record>(&t).map_err(|e| e.to_string()));
    match result {
        Ok(mut r) => {
            r.process_seconds = elapsed;
            r
        }
        Err(e) => {
            let tail: String = std::fs::read_to_string(&stderr_path)
                .unwrap_or_default()
                .lines()
                .rev()
                .take(3)
                .collect::<Vec<_>>()
                .join(" | ");
            let mut r = Record::empty(
                spec.clone(),
                Status::Failed,
                format!("child wrote no result ({e}; exit {:?}): {tail}", exit.ok()),
            );
            r.process_seconds = elapsed;
            r
        }
    }
}

/// The axes of a sweep; [`Grid::specs`] is their Cartesian product (per case, with the case's
/// resolutions).
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Cases.
    pub cases: Vec<Case>,
    /// (scheme, diffusion) pairs.
    pub schemes: Vec<(SchemeName, DiffusionName)>,
    /// Kernels.
    pub kernels: Vec<KernelName>,
    /// h/dx values; empty means each case's scene value.
    pub h_over_dp: Vec<f64>,
    /// Boundary models.
    pub boundaries: Vec<BoundaryName>,
    /// Resolutions per case (dp in m).
    pub dp: Vec<(Case, Vec<f64>)>,
    /// End time per case, where not the scene's.
    pub t_end: Vec<(Case, f64)>,
    /// Model sets: the documented sweep's models over the axes above, and the shipped scenes
    /// at the grid's resolutions ([`Setup`]).
    pub setups: Vec<Setup>,
    /// Model options, each a list of scene settings ([`RunSpec::options`]): every run of the
    /// grid runs once as it is and once with each of them, so an option's gain and cost show
    /// beside the run without it in the tables and on the Pareto plots. Empty: no variants.
    pub options: Vec<Vec<String>>,
}

/// The scene's h/dx of a case.
fn scene_h_over_dp(case: Case) -> f64 {
    sph_solver::Scene::load(case.scene(), &case.base_overrides())
        .map_or(1.3, |s| s.physics.h_over_dp)
}

impl Grid {
    /// A few runs (each well under 10 s on 2 cores), for CI: the scene models at coarse
    /// resolutions, WCSPH and δ-SPH, plus `rale-sph` to exercise the skipped path, and three
    /// Taylor–Green resolutions for a convergence fit.
    pub fn quick() -> Self {
        Self {
            cases: Case::ALL.to_vec(),
            schemes: vec![
                (SchemeName::Wcsph, DiffusionName::None),
                (SchemeName::DeltaSph, DiffusionName::Fourtakas),
                (SchemeName::RaleSph, DiffusionName::None),
            ],
            kernels: vec![KernelName::WendlandC2],
            h_over_dp: vec![],
            boundaries: vec![BoundaryName::Dbc],
            dp: vec![
                (Case::TaylorGreen, vec![0.1, 0.0625, 0.05]),
                (Case::DamBreak, vec![0.1]),
                (Case::Poiseuille, vec![1e-4]),
                (Case::Hydrostatic, vec![0.1]),
                (Case::Cavity, vec![0.05]),
            ],
            t_end: vec![
                (Case::TaylorGreen, 0.2),
                (Case::Hydrostatic, 2.5),
                (Case::Cavity, 3.0),
            ],
            setups: vec![Setup::Documented],
            options: Vec::new(),
        }
    }

    /// The documented sweep of docs/accuracy.md (about 15 minutes on 2 cores, and about as long
    /// again for the lid-driven cavity, whose runs reach a steady state at t = 5): every scheme and
    /// diffusion at three resolutions with the scene's kernel and h/dx, plus every kernel at
    /// two h/dx with the scene's scheme (see [`Grid::standard_specs`]), plus each shipped scene
    /// at the same resolutions; Taylor–Green to t = 1.
    pub fn standard() -> Self {
        Self {
            cases: Case::ALL.to_vec(),
            schemes: SCHEMES.to_vec(),
            kernels: KernelName::ALL.to_vec(),
            h_over_dp: vec![1.3, 2.0],
            boundaries: BOUNDARIES.to_vec(),
            dp: vec![
                (Case::TaylorGreen, vec![0.04, 1.0 / 35.0, 0.02]),
                (Case::DamBreak, vec![0.1, 1.0 / 15.0, 0.05]),
                (Case::Poiseuille, vec![1e-4, 1e-3 / 15.0, 5e-5]),
                (Case::Hydrostatic, vec![0.1, 0.05, 0.025]),
                (Case::Cavity, vec![0.04, 1.0 / 30.0, 0.025]),
            ],
            // the vortex to t = 1, where issue 16 and PySPH's example measure it
            t_end: vec![(Case::TaylorGreen, 1.0)],
            setups: vec![Setup::Documented, Setup::Shipped],
            options: Vec::new(),
        }
    }

    /// The full grid: every scheme × kernel × h/dx ∈ {1.0, 1.3, 1.6, 2.0, 2.5} × four
    /// resolutions per case × boundary model. Hours on 2 cores.
    pub fn full() -> Self {
        Self {
            h_over_dp: vec![1.0, 1.3, 1.6, 2.0, 2.5],
            dp: vec![
                (Case::TaylorGreen, vec![0.04, 0.02, 0.01, 0.005]),
                (Case::DamBreak, vec![0.1, 0.05, 0.025, 0.0125]),
                (Case::Poiseuille, vec![1e-4, 5e-5, 2.5e-5, 1.25e-5]),
                (Case::Hydrostatic, vec![0.1, 0.05, 0.025, 0.0125]),
                (Case::Cavity, vec![0.04, 1.0 / 35.0, 0.02, 1.0 / 70.0]),
            ],
            t_end: vec![],
            ..Self::standard()
        }
    }

    fn dps(&self, case: Case) -> Vec<f64> {
        self.dp
            .iter()
            .find(|(c, _)| *c == case)
            .map(|(_, v)| v.clone())
            .unwrap_or_default()
    }

    fn t_end_of(&self, case: Case) -> Option<f64> {
        self.t_end.iter().find(|(c, _)| *c == case).map(|(_, t)| *t)
    }

    fn spec(
        &self,
        case: Case,
        s: &(SchemeName, DiffusionName),
        k: &KernelName,
        h: f64,
        dp: f64,
        b: &BoundaryName,
    ) -> RunSpec {
        RunSpec {
            case,
            scheme: s.0,
            diffusion: s.1,
            kernel: *k,
            h_over_dp: h,
            dp,
            boundary: *b,
            t_end: self.t_end_of(case),
            setup: Setup::Documented,
            options: Vec::new(),
        }
    }

    /// An error for the first model option that no run of `runs` accepts (an unknown key, a bad
    /// value, or a model no run's scheme takes), naming the option and what the scene says:
    /// before anything runs, instead of a table of skipped runs.
    pub fn check_options(&self, runs: &[RunSpec]) -> Result<(), String> {
        for option in &self.options {
            let mut first = None;
            for r in runs.iter().filter(|r| &r.options == option) {
                match r.scene() {
                    Ok(_) => {
                        first = None;
                        break;
                    }
                    Err(e) => {
                        first.get_or_insert(e);
                    }
                }
            }
            if let Some(e) = first {
                return Err(format!(
                    "--option \"{}\": no run of the grid accepts it: {e}",
                    option.join(" ")
                ));
            }
        }
        Ok(())
    }

    /// Each run as it is, then once with each of the grid's model options.
    fn with_options(&self, runs: Vec<RunSpec>) -> Vec<RunSpec> {
        let mut out = runs.clone();
        for option in &self.options {
            out.extend(runs.iter().map(|r| RunSpec {
                options: option.clone(),
                ..r.clone()
            }));
        }
        out
    }

    /// [`Setup::Shipped`]: each case's shipped scene at the grid's resolutions.
    fn add_shipped(&self, out: &mut Vec<RunSpec>) {
        if !self.setups.contains(&Setup::Shipped) {
            return;
        }
        for &case in &self.cases {
            for dp in self.dps(case) {
                out.extend(RunSpec::shipped(case, dp, self.t_end_of(case)));
            }
        }
    }

    /// The Cartesian product of every axis (for the documented models), and the shipped scenes.
    pub fn specs(&self) -> Vec<RunSpec> {
        let mut out = Vec::new();
        let documented = self.setups.contains(&Setup::Documented);
        for &case in self.cases.iter().filter(|_| documented) {
            let hs = if self.h_over_dp.is_empty() {
                vec![scene_h_over_dp(case)]
            } else {
                self.h_over_dp.clone()
            };
            for b in &self.boundaries {
                for s in &self.schemes {
                    for k in &self.kernels {
                        for &h in &hs {
                            for dp in self.dps(case) {
                                out.push(self.spec(case, s, k, h, dp, b));
                            }
                        }
                    }
                }
            }
        }
        self.add_shipped(&mut out);
        self.with_options(out)
    }

    /// The documented sweep, cheaper than the product: (a) every scheme × resolution with the
    /// scene's kernel and h/dx, and (b) every kernel × h/dx × resolution with the case's scene
    /// scheme, both on the first boundary model (DBC); (c) every further boundary model (mDBC)
    /// × resolution with the scene's scheme, kernel and h/dx, on the cases with walls. Convergence orders come from the groups of (a) and (b) with three resolutions.
    pub fn standard_specs(&self) -> Vec<RunSpec> {
        let mut out: Vec<RunSpec> = Vec::new();
        let documented = self.setups.contains(&Setup::Documented);
        for &case in self.cases.iter().filter(|_| documented) {
            let scene = sph_solver::Scene::load(case.scene(), &case.base_overrides()).ok();
            let (k0, h0) = scene.as_ref().map_or((KernelName::WendlandC2, 1.3), |s| {
                (s.kernel, s.physics.h_over_dp)
            });
            let s0 = scene
                .as_ref()
                .map_or((SchemeName::Wcsph, DiffusionName::None), |s| {
                    (s.scheme, s.physics.diffusion)
                });
            for (nb, b) in self.boundaries.iter().enumerate() {
                if nb > 0 {
                    // (c) the other boundary models with the scene's scheme, kernel and h/dx,
                    // on the cases that have walls
                    if case != Case::TaylorGreen {
                        for dp in self.dps(case) {
                            out.push(self.spec(case, &s0, &k0, h0, dp, b));
                        }
                    }
                    continue;
                }
                for s in &self.schemes {
                    for dp in self.dps(case) {
                        out.push(self.spec(case, s, &k0, h0, dp, b));
                    }
                }
                for k in &self.kernels {
                    for &h in &self.h_over_dp {
                        for dp in self.dps(case) {
                            let spec = self.spec(case, &s0, k, h, dp, b);
                            if !out.contains(&spec) {
                                out.push(spec);
                            }
                        }
                    }
                }
            }
        }
        self.add_shipped(&mut out);
        self.with_options(out)
    }
}

/// Run every spec in a child process, one after the other (each run uses every core), with
/// output under `out/runs/<id>`; `progress` is called after each run.
pub fn run_all(
    exe: &Path,
    specs: &[RunSpec],
    out: &Path,
    timeout: Duration,
    mut progress: impl FnMut(usize, &Record),
) -> Vec<Record> {
    let mut records = Vec::with_capacity(specs.len());
    for (k, spec) in specs.iter().enumerate() {
        let dir: PathBuf = out.join("runs").join(spec.id());
        let r = run_child(exe, spec, &dir, timeout);
        progress(k, &r);
        records.push(r);
    }
    records
}

/// `wcsph`, `delta-sph/fourtakas`, … of a record.
pub fn record_scheme(r: &Record) -> String {
    scheme_label(r.spec.scheme, r.spec.diffusion)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_without_measurements_round_trips_through_json() {
        let spec = RunSpec {
            case: Case::Hydrostatic,
            scheme: SchemeName::RaleSph,
            diffusion: DiffusionName::None,
            kernel: KernelName::WendlandC2,
            h_over_dp: 1.3,
            dp: 0.1,
            boundary: BoundaryName::Dbc,
            t_end: None,
            setup: Setup::Documented,
            options: Vec::new(),
        };
        let r = Record::empty(spec.clone(), Status::Skipped, "not available");
        let back: Record = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back.spec, spec);
        assert_eq!(back.status, Status::Skipped);
        assert!(back.error.is_nan() && back.wall_seconds.is_nan());
        // a record written before the setup existed reads as the documented models
        let mut old = serde_json::to_value(&r).unwrap();
        old["spec"].as_object_mut().unwrap().remove("setup");
        let back: Record = serde_json::from_value(old).unwrap();
        assert_eq!(back.spec.setup, Setup::Documented);
    }

    /// `--option`: every run once as it is and once per option, the option's settings applied
    /// last (over the documented pins and the run's axes, and over a shipped scene's models),
    /// with its own label and identifier; a record with options round-trips through JSON.
    #[test]
    fn each_model_option_runs_beside_every_run_without_it() {
        let mut grid = Grid::quick();
        let plain = grid.specs();
        let offset = vec!["physics.pressure_offset=local-mean".to_string()];
        let shift = vec!["physics.shifting=1.5".into(), "physics.alpha=0.05".into()];
        grid.options = vec![offset.clone(), shift.clone()];
        grid.setups = vec![Setup::Documented, Setup::Shipped];
        let runs = grid.specs();
        let without: Vec<&RunSpec> = runs.iter().filter(|r| r.options.is_empty()).collect();
        assert!(without.len() > plain.len(), "the shipped runs join");
        assert_eq!(runs.len(), 3 * without.len());
        for option in [&offset, &shift] {
            let with: Vec<&RunSpec> = runs.iter().filter(|r| &r.options == option).collect();
            assert_eq!(with.len(), without.len());
            for (a, b) in without.iter().zip(&with) {
                assert_eq!(
                    RunSpec {
                        options: Vec::new(),
                        ..(*b).clone()
                    },
                    **a
                );
                assert_ne!(a.id(), b.id());
                assert!(b.id().len() < a.id().len() + 80, "{}", b.id());
                assert_ne!(a.model_label(), b.model_label());
                assert!(b.model_label().ends_with(&option.join(" ")));
            }
        }
        // the settings come last: the shifting of the Taylor–Green run is the option's
        let tg = runs
            .iter()
            .find(|r| r.case == Case::TaylorGreen && r.options == shift)
            .unwrap();
        let base = sph_solver::Scene::load(tg.case.scene(), &tg.case.base_overrides()).unwrap();
        assert!(tg.overrides(&base).ends_with(&shift));
        let scene = tg.scene().unwrap();
        assert_eq!(scene.physics.shifting, 1.5);
        let r = Record::empty(tg.clone(), Status::Skipped, "not run");
        let back: Record = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back.spec, *tg);
        // and in accuracy.csv, its own column
        let csv = crate::report::to_csv(&[r]);
        assert!(
            csv.contains("\"physics.shifting=1.5 physics.alpha=0.05\""),
            "{csv}"
        );
        // a long option keeps a short identifier, distinct from another with the same start
        let long = |last: &str| RunSpec {
            options: vec![
                "physics.transport_velocity=adami".into(),
                "physics.pressure_offset=local-mean".into(),
                format!("physics.shifting={last}"),
            ],
            ..tg.clone()
        };
        let (a, b) = (long("0").id(), long("0.5").id());
        assert!(a.len() < tg.id().len() + 80 && a != b, "{a} {b}");
        // an option some runs take passes the check; one that no run takes is an error
        assert_eq!(grid.check_options(&runs), Ok(()));
        grid.options.push(vec!["physics.shiftng=2".into()]);
        let e = grid.check_options(&grid.specs()).unwrap_err();
        assert!(
            e.contains("--option \"physics.shiftng=2\"") && e.contains("shiftng"),
            "{e}"
        );
    }

    /// The standard grid measures each shipped scene at the case's resolutions with the
    /// scene's own models (none of the documented sweep's pins), for the scene's scheme and
    /// for each scheme it has `[per_scheme]` settings for (as `--set scheme=X` runs it); the
    /// quick grid (CI) does not.
    #[test]
    fn the_standard_grid_runs_each_shipped_scene_at_its_resolutions() {
        let grid = Grid::standard();
        let specs = grid.standard_specs();
        let mut with_tables = 0;
        for case in Case::ALL {
            let shipped: Vec<&RunSpec> = specs
                .iter()
                .filter(|s| s.case == case && s.setup == Setup::Shipped)
                .collect();
            let own = sph_solver::Scene::load(case.scene(), &[]).unwrap();
            with_tables += own.per_scheme.len();
            assert_eq!(
                shipped.len(),
                grid.dps(case).len() * (1 + own.per_scheme.len()),
                "{case:?}"
            );
            for s in shipped {
                let sets = if s.scheme == own.scheme {
                    vec![]
                } else {
                    vec![format!("scheme={}", s.scheme)]
                };
                let scene = sph_solver::Scene::load(case.scene(), &sets).unwrap();
                assert_eq!(
                    (s.scheme, s.kernel),
                    (scene.scheme, scene.kernel),
                    "{case:?}"
                );
                assert!(s.model_label().starts_with("shipped: "));
                assert!(s.id().ends_with("_shipped"));
                let run = s.scene().unwrap();
                assert_eq!(run.dp, s.dp);
                assert_eq!(
                    run.physics,
                    {
                        let mut p = scene.physics.clone();
                        // the scene's own models; only the resolution-dependent keys may differ
                        p.c0 = run.physics.c0;
                        p
                    },
                    "{case:?}: the shipped run changed a model"
                );
            }
        }
        // the Lagrangian schemes of the Taylor–Green and cavity scenes, three each, and plain
        // WCSPH on the δ-SPH dam break and tank
        assert_eq!(with_tables, 8);
        let quick = Grid::quick().standard_specs();
        assert!(quick.iter().all(|s| s.setup == Setup::Documented));
    }
}
