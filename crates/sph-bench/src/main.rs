//! `sph-bench`: the accuracy-against-cost sweep (`sph-bench accuracy`) and the speed comparison
//! with DualSPHysics (`sph-bench perf`).

use clap::{Args, Parser, Subcommand};
use sph_bench::cases::{scheme_label, Case, RunSpec};
use sph_bench::report::{markdown, orders, plot_case, to_csv};
use sph_bench::sweep::{run_all, run_one, Grid, Record, Status, RESULT_NAME};
use sph_solver::{from_word, DiffusionName, SchemeName};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(name = "sph-bench", about = "Accuracy against cost of the SPH solver")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the validation scenes over a grid of models and resolutions; write accuracy.csv,
    /// accuracy.md and plots into --out.
    Accuracy(AccuracyArgs),
    /// Rewrite accuracy.csv, accuracy.md and the plots from the runs/*/result.json of a sweep.
    Report {
        /// The sweep's output directory.
        #[arg(long, default_value = "out/accuracy")]
        out: PathBuf,
    },
    /// The solver's speed on DualSPHysics' 2D and 3D dam breaks: particle-steps/s, force
    /// evaluations/s, peak memory per particle and the ratio to DualSPHysics' figures (medians
    /// of --repeats interleaved runs, each in its own process); writes perf.md and perf.json.
    Perf(PerfArgs),
    /// Run one perf case in this process and print its PerfRun as JSON (used by `perf`).
    #[command(hide = true)]
    PerfOne {
        /// Case name.
        #[arg(long)]
        case: String,
        /// Rayon threads.
        #[arg(long)]
        threads: usize,
        /// Output directory of the run.
        #[arg(long)]
        out: PathBuf,
        /// Scene overrides after the case's own.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Run one spec (JSON) and write result.json into --out (used by `accuracy`).
    #[command(hide = true)]
    RunOne {
        /// The run, as JSON (sph_bench::cases::RunSpec).
        #[arg(long)]
        spec: String,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Args)]
struct AccuracyArgs {
    /// A few runs of a few seconds each (what CI runs).
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The full Cartesian grid (hours on 2 cores).
    #[arg(long)]
    full: bool,
    /// Output directory.
    #[arg(long, default_value = "out/accuracy")]
    out: PathBuf,
    /// Cases, comma-separated: taylor_green, dam_break, poiseuille, hydrostatic, cavity.
    #[arg(long, value_delimiter = ',')]
    cases: Option<Vec<String>>,
    /// Schemes as scheme or scheme/diffusion, comma-separated (e.g. wcsph,delta-sph/antuono).
    #[arg(long, value_delimiter = ',')]
    schemes: Option<Vec<String>>,
    /// Kernels, comma-separated.
    #[arg(long, value_delimiter = ',')]
    kernels: Option<Vec<String>>,
    /// h/dx values, comma-separated.
    #[arg(long, value_delimiter = ',')]
    h_over_dp: Option<Vec<f64>>,
    /// Boundary models, comma-separated (dbc, mdbc).
    #[arg(long, value_delimiter = ',')]
    boundaries: Option<Vec<String>>,
    /// Model sets, comma-separated: `documented` (the documented sweep's models over the grid's
    /// axes) and `shipped` (each built-in scene as it ships, at the grid's resolutions).
    #[arg(long, value_delimiter = ',')]
    setups: Option<Vec<String>>,
    /// A model option to measure beside every run: scene settings as `--set` takes them,
    /// separated by spaces (`--option "physics.pressure_offset=local-mean"`); repeat the flag
    /// for more. Each run of the grid runs once as it is and once with each option.
    #[arg(long = "option", value_name = "SETTINGS")]
    options: Vec<String>,
    /// Time limit of one run (s); a run past it is recorded as `timeout`.
    #[arg(long, default_value_t = 600)]
    timeout: u64,
}

#[derive(Args)]
struct PerfArgs {
    /// Cases, comma-separated: 2d (README.md's DualSPHysics 2D dam break, 21,002 particles),
    /// 3d (dam_break_building_3d to t = 0.03 s, about 171,000 particles).
    #[arg(long, value_delimiter = ',', default_value = "2d,3d")]
    cases: Vec<String>,
    /// Thread counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "2")]
    threads: Vec<usize>,
    /// Runs of each case and thread count (interleaved); the report gives their median.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Scene overrides after each case's own, repeatable (`--set dp=0.002 --set t_end=0.01`:
    /// the case at another size, for memory and scaling); the report then gives no ratio to
    /// DualSPHysics, whose figures are for the case as it is.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// A model option to time beside every run: scene settings separated by spaces, as the
    /// accuracy sweep's `--option` takes them (`--option "precision=f32"`); repeatable. Each
    /// case runs as it is and once with each option, interleaved within every repeat, so the
    /// medians compare runs of the same sitting; the option's rows get no ratio.
    #[arg(long = "option", value_name = "SETTINGS")]
    options: Vec<String>,
    /// Output directory.
    #[arg(long, default_value = "out/perf")]
    out: PathBuf,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Cmd::RunOne { spec, out } => run_one_cmd(&spec, out),
        Cmd::Report { out } => match report_cmd(&out) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Cmd::Perf(a) => match perf(a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Cmd::PerfOne {
            case,
            threads,
            out,
            sets,
        } => {
            match sph_bench::perf::case(&case)
                .and_then(|c| sph_bench::perf::run_case(c, threads, &out, &sets))
            {
                Ok(r) => match serde_json::to_string(&r) {
                    Ok(t) => {
                        println!("{t}");
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        ExitCode::FAILURE
                    }
                },
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Cmd::Accuracy(a) => match accuracy(a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

fn run_one_cmd(spec: &str, out: PathBuf) -> ExitCode {
    let spec: RunSpec = match serde_json::from_str(spec) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: --spec: {e}");
            return ExitCode::FAILURE;
        }
    };
    let r = run_one(&spec, &out);
    let text = match serde_json::to_string_pretty(&r) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    match sph_io::write_atomic(out.join(RESULT_NAME), text.as_bytes()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn accuracy(a: AccuracyArgs) -> Result<(), String> {
    let mut grid = if a.quick {
        Grid::quick()
    } else if a.full {
        Grid::full()
    } else {
        Grid::standard()
    };
    if let Some(c) = &a.cases {
        grid.cases = c.iter().map(|s| Case::parse(s)).collect::<Result<_, _>>()?;
    }
    let custom_schemes = a.schemes.is_some();
    if let Some(s) = &a.schemes {
        fn word<T: serde::de::DeserializeOwned>(key: &str, w: &str) -> Result<T, String> {
            from_word(key, w.trim()).map_err(|e| e.to_string())
        }
        grid.schemes = s
            .iter()
            .map(|s| {
                let (scheme, diffusion) = match s.split_once('/') {
                    Some((a, b)) => (word("--schemes", a)?, Some(word("--schemes", b)?)),
                    None => (word("--schemes", s)?, None),
                };
                // δ-SPH's default diffusion is Fourtakas; the other schemes have none
                let diffusion = diffusion.unwrap_or(match scheme {
                    SchemeName::DeltaSph => DiffusionName::Fourtakas,
                    SchemeName::Wcsph | SchemeName::Rsph | SchemeName::RaleSph => {
                        DiffusionName::None
                    }
                });
                Ok::<_, String>((scheme, diffusion))
            })
            .collect::<Result<_, _>>()?;
    }
    if let Some(k) = &a.kernels {
        grid.kernels = k
            .iter()
            .map(|k| from_word("--kernels", k.trim()).map_err(|e| e.to_string()))
            .collect::<Result<_, _>>()?;
    }
    if let Some(b) = &a.boundaries {
        grid.boundaries = b
            .iter()
            .map(|b| from_word("--boundaries", b.trim()).map_err(|e| e.to_string()))
            .collect::<Result<_, _>>()?;
    }
    if let Some(h) = &a.h_over_dp {
        grid.h_over_dp = h.clone();
    }
    if let Some(s) = &a.setups {
        grid.setups = s
            .iter()
            .map(|s| from_word("--setups", s.trim()).map_err(|e| e.to_string()))
            .collect::<Result<_, _>>()?;
    }
    grid.options = a
        .options
        .iter()
        .map(|o| option_settings(o))
        .collect::<Result<_, _>>()?;
    let specs = if a.quick || a.full || custom_schemes || a.kernels.is_some() {
        grid.specs()
    } else {
        grid.standard_specs()
    };
    grid.check_options(&specs)?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    eprintln!("{} runs into {}", specs.len(), a.out.display());
    let start = Instant::now();
    let n = specs.len();
    let records = run_all(
        &exe,
        &specs,
        &a.out,
        Duration::from_secs(a.timeout),
        |k, r: &Record| {
            eprintln!(
                "[{:>4}/{n}] {:>6.1} s  {:<12} {:<20} {:<15} h/dx={:<4} dp={:<9.3e} {:<9} error={:.4}  wall={:.2} s {}",
                k + 1,
                start.elapsed().as_secs_f64(),
                r.spec.case.name(),
                scheme_label(r.spec.scheme, r.spec.diffusion),
                r.spec.kernel,
                r.spec.h_over_dp,
                r.spec.dp,
                r.status.as_str(),
                r.error,
                r.wall_seconds,
                if r.status == Status::Completed { String::new() } else { r.message.chars().take(80).collect() },
            );
        },
    );
    let total = start.elapsed().as_secs_f64();
    write_reports(&records, &grid.cases, &a.out, total)?;
    eprintln!(
        "wrote {}/accuracy.csv, accuracy.md and plots in {total:.0} s",
        a.out.display()
    );
    Ok(())
}

fn report_cmd(out: &std::path::Path) -> Result<(), String> {
    let runs = out.join("runs");
    let mut records: Vec<Record> = Vec::new();
    let entries = std::fs::read_dir(&runs).map_err(|e| format!("{}: {e}", runs.display()))?;
    for e in entries.flatten() {
        let path = e.path().join(RESULT_NAME);
        if let Ok(text) = std::fs::read_to_string(&path) {
            let r: Record =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            records.push(r);
        }
    }
    records.sort_by(|a, b| {
        let key = |r: &Record| {
            (
                r.spec.case,
                scheme_label(r.spec.scheme, r.spec.diffusion),
                r.spec.kernel,
            )
        };
        key(a)
            .cmp(&key(b))
            .then(a.spec.h_over_dp.total_cmp(&b.spec.h_over_dp))
            .then(b.spec.dp.total_cmp(&a.spec.dp))
    });
    let mut cases: Vec<Case> = records.iter().map(|r| r.spec.case).collect();
    cases.sort();
    cases.dedup();
    let total: f64 = records
        .iter()
        .map(|r| r.process_seconds)
        .filter(|x| x.is_finite())
        .sum();
    write_reports(&records, &cases, out, total)?;
    eprintln!(
        "wrote {}/accuracy.csv, accuracy.md and plots from {} runs",
        out.display(),
        records.len()
    );
    Ok(())
}

/// accuracy.csv, accuracy.md and one plot per case into `out`.
fn write_reports(
    records: &[Record],
    cases: &[Case],
    out: &std::path::Path,
    total: f64,
) -> Result<(), String> {
    let write = |name: &str, text: &str| {
        std::fs::write(out.join(name), text).map_err(|e| format!("{name}: {e}"))
    };
    write("accuracy.csv", &to_csv(records))?;
    let mut md =
        format!(
        "# Accuracy sweep\n\n{} runs ({} completed, {} failed, {} timed out, {} skipped), {:.0} s \
         of wall time.\n\n",
        records.len(),
        records.iter().filter(|r| r.status == Status::Completed).count(),
        records.iter().filter(|r| r.status == Status::Failed).count(),
        records.iter().filter(|r| r.status == Status::Timeout).count(),
        records.iter().filter(|r| r.status == Status::Skipped).count(),
        total
    );
    for &case in cases {
        md.push_str(&markdown(records, case));
        md.push('\n');
        let png = out.join(format!("accuracy_{}.png", case.name()));
        if records
            .iter()
            .any(|r| r.spec.case == case && r.status == Status::Completed)
        {
            plot_case(records, case, &png).map_err(|e| e.to_string())?;
            md.push_str(&format!(
                "![{}]({})\n\n",
                case.name(),
                png.file_name()
                    .map_or(String::new(), |f| f.to_string_lossy().into_owned())
            ));
        }
        for o in orders(records, case) {
            eprintln!("order {}: {} → {:.2}", case.name(), o.model, o.order);
        }
    }
    write("accuracy.md", &md)?;
    Ok(())
}

fn perf(a: PerfArgs) -> Result<(), String> {
    use sph_bench::perf::{case, report, PerfRun};
    let cases = a
        .cases
        .iter()
        .map(|c| case(c.trim()))
        .collect::<Result<Vec<_>, _>>()?;
    if a.repeats == 0 || a.threads.contains(&0) {
        return Err("--repeats and --threads must be at least 1".into());
    }
    // the case as it is (with --set), then with each --option's settings on top
    let mut variants: Vec<Vec<String>> = vec![a.sets.clone()];
    for o in &a.options {
        let mut v = a.sets.clone();
        v.extend(option_settings(o)?);
        variants.push(v);
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let mut runs: Vec<PerfRun> = Vec::new();
    for k in 0..a.repeats {
        for c in &cases {
            for &threads in &a.threads {
                for (vi, sets) in variants.iter().enumerate() {
                    let dir = a.out.join(format!("{}_{threads}t_v{vi}_{k}", c.name));
                    let out = std::process::Command::new(&exe)
                        .args(["perf-one", "--case", c.name, "--threads"])
                        .arg(threads.to_string())
                        .arg("--out")
                        .arg(&dir)
                        .args(sets.iter().flat_map(|s| ["--set", s.as_str()]))
                        .output()
                        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
                    if !out.status.success() {
                        return Err(format!(
                            "case {} with {threads} threads {sets:?}: {}",
                            c.name,
                            String::from_utf8_lossy(&out.stderr).trim()
                        ));
                    }
                    let r: PerfRun = serde_json::from_slice(&out.stdout)
                        .map_err(|e| format!("case {}: bad perf-one output: {e}", c.name))?;
                    eprintln!(
                        "[{}/{}] {} {threads} threads {sets:?}: {} particles, {} steps, {:.1} s, {:.3e} particle-steps/s",
                        k + 1,
                        a.repeats,
                        c.name,
                        r.particles,
                        r.steps,
                        r.wall_seconds,
                        r.particle_steps_per_second
                    );
                    runs.push(r);
                }
            }
        }
    }
    let md = format!(
        "# Speed against DualSPHysics\n\n{} repeats, interleaved; DualSPHysics 5.4 CPU figures \
         measured on the same kind of 2-core machine (issue 19).\n\n{}",
        a.repeats,
        report(&runs)
    );
    let json = serde_json::to_string_pretty(&runs).map_err(|e| e.to_string())?;
    sph_io::write_atomic(a.out.join("perf.json"), json.as_bytes()).map_err(|e| e.to_string())?;
    sph_io::write_atomic(a.out.join("perf.md"), md.as_bytes()).map_err(|e| e.to_string())?;
    println!("{md}");
    Ok(())
}

/// The settings of one `--option`: `key=value` words separated by spaces.
fn option_settings(option: &str) -> Result<Vec<String>, String> {
    let settings: Vec<String> = option.split_whitespace().map(String::from).collect();
    if settings.is_empty() {
        return Err("--option: give scene settings, e.g. --option \"physics.shifting=2\"".into());
    }
    match settings.iter().find(|s| !s.contains('=')) {
        Some(bad) => Err(format!(
            "--option \"{option}\": `{bad}` is not a key=value setting"
        )),
        None => Ok(settings),
    }
}

#[cfg(test)]
mod tests {
    use super::option_settings;

    #[test]
    fn an_option_is_key_value_settings() {
        assert_eq!(
            option_settings(" physics.shifting=2  physics.alpha=0.05 ").unwrap(),
            ["physics.shifting=2", "physics.alpha=0.05"]
        );
        assert!(option_settings("  ").unwrap_err().contains("--option"));
        let e = option_settings("physics.shifting=2 mls").unwrap_err();
        assert!(e.contains("`mls`"), "{e}");
    }
}
