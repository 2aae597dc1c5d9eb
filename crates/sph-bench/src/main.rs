//! `sph-bench`: the accuracy-against-cost sweep (`sph-bench accuracy`).

use clap::{Args, Parser, Subcommand};
use sph_bench::cases::{scheme_label, Case, RunSpec};
use sph_bench::report::{markdown, orders, plot_case, to_csv};
use sph_bench::sweep::{run_all, run_one, Grid, Record, Status, RESULT_NAME};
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
    /// Cases, comma-separated: taylor_green, dam_break, poiseuille, hydrostatic.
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
    /// Time limit of one run (s); a run past it is recorded as `timeout`.
    #[arg(long, default_value_t = 600)]
    timeout: u64,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Cmd::RunOne { spec, out } => run_one_cmd(&spec, out),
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
        grid.schemes = s
            .iter()
            .map(|s| match s.split_once('/') {
                Some((a, b)) => (a.to_string(), b.to_string()),
                None if s == "delta-sph" => (s.clone(), "fourtakas".into()),
                None => (s.clone(), "none".into()),
            })
            .collect();
    }
    if let Some(k) = &a.kernels {
        grid.kernels = k.clone();
    }
    if let Some(h) = &a.h_over_dp {
        grid.h_over_dp = h.clone();
    }
    let specs = if a.quick || a.full || custom_schemes || a.kernels.is_some() {
        grid.specs()
    } else {
        grid.standard_specs()
    };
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
                scheme_label(&r.spec.scheme, &r.spec.diffusion),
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
    let write = |name: &str, text: &str| {
        std::fs::write(a.out.join(name), text).map_err(|e| format!("{name}: {e}"))
    };
    write("accuracy.csv", &to_csv(&records))?;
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
    for &case in &grid.cases {
        md.push_str(&markdown(&records, case));
        md.push('\n');
        let png = a.out.join(format!("accuracy_{}.png", case.name()));
        if records
            .iter()
            .any(|r| r.spec.case == case && r.status == Status::Completed)
        {
            plot_case(&records, case, &png).map_err(|e| e.to_string())?;
            md.push_str(&format!(
                "![{}]({})\n\n",
                case.name(),
                png.file_name()
                    .map_or(String::new(), |f| f.to_string_lossy().into_owned())
            ));
        }
        for o in orders(&records, case) {
            eprintln!("order {}: {} → {:.2}", case.name(), o.model, o.order);
        }
    }
    write("accuracy.md", &md)?;
    eprintln!(
        "wrote {}/accuracy.csv, accuracy.md and plots in {total:.0} s",
        a.out.display()
    );
    Ok(())
}
