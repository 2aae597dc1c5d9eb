//! Reports of a sweep: `accuracy.csv`, the Pareto front of error against wall time, measured
//! convergence orders, markdown tables and PNG plots.

use crate::cases::{Case, Setup};
use crate::sweep::{record_scheme, Record, Status};
use sph_plot::{plot_series_sized, PlotError, Series, SeriesStyle};
use std::fmt::Write as _;
use std::path::Path;

/// Column names of `accuracy.csv`, in order.
pub const CSV_HEADER: &[&str] = &[
    "case",
    "scheme",
    "diffusion",
    "kernel",
    "h_over_dp",
    "dp",
    "boundary",
    "setup",
    "options",
    "status",
    "error",
    "secondary",
    "wall_s",
    "process_s",
    "particles",
    "steps",
    "particle_steps_per_s",
    "peak_rss_mib",
    "message",
];

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6e}")
    } else {
        String::new()
    }
}

/// `accuracy.csv` text: one row per run; empty cells for values a run does not have, the
/// model options and the message quoted (commas and quotes inside them are replaced).
pub fn to_csv(records: &[Record]) -> String {
    let mut s = CSV_HEADER.join(",");
    s.push('\n');
    for r in records {
        let msg = r.message.replace(['"', '\n', '\r'], " ").replace(',', ";");
        let cells = [
            r.spec.case.name().to_string(),
            r.spec.scheme.to_string(),
            r.spec.diffusion.to_string(),
            r.spec.kernel.to_string(),
            r.spec.h_over_dp.to_string(),
            format!("{:e}", r.spec.dp),
            r.spec.boundary.to_string(),
            sph_solver::word(&r.spec.setup),
            // the settings separated by spaces, quoted and without commas, like the message
            format!("\"{}\"", r.spec.options.join(" ").replace(['"', ','], ";")),
            r.status.as_str().to_string(),
            num(r.error),
            num(r.secondary),
            num(r.wall_seconds),
            num(r.process_seconds),
            r.particles.to_string(),
            r.steps.to_string(),
            num(r.particle_steps_per_second),
            num(r.peak_rss_mib),
            format!("\"{msg}\""),
        ];
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// Indices of the Pareto-optimal records among `records` (completed, finite error and wall
/// time): no other run is both at most as slow and at most as wrong, and strictly better in
/// one. Sorted by wall time.
pub fn pareto_front(records: &[Record]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..records.len())
        .filter(|&k| {
            let r = &records[k];
            r.status == Status::Completed && r.error.is_finite() && r.wall_seconds.is_finite()
        })
        .collect();
    idx.sort_by(|&a, &b| {
        let (ra, rb) = (&records[a], &records[b]);
        ra.wall_seconds
            .total_cmp(&rb.wall_seconds)
            .then(ra.error.total_cmp(&rb.error))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for k in idx {
        if records[k].error < best {
            best = records[k].error;
            front.push(k);
        }
    }
    front
}

/// The cheapest completed run (least wall time) whose error is at most `target`.
pub fn cheapest_for(records: &[Record], target: f64) -> Option<&Record> {
    records
        .iter()
        .filter(|r| {
            r.status == Status::Completed && r.error <= target && r.wall_seconds.is_finite()
        })
        .min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds))
}

/// Least-squares slope p of log(error) = p log(dp) + c over points (dp, error) with positive
/// finite values; `None` for fewer than three distinct dp.
pub fn fit_order(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(d, e)| *d > 0.0 && *e > 0.0 && d.is_finite() && e.is_finite())
        .map(|(d, e)| (d.ln(), e.ln()))
        .collect();
    let mut xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    if xs.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// One measured convergence order.
#[derive(Clone, Debug, PartialEq)]
pub struct Order {
    /// The case.
    pub case: Case,
    /// The model choice (everything but dp).
    pub model: String,
    /// The resolutions fitted.
    pub dp: Vec<f64>,
    /// The errors at those resolutions.
    pub errors: Vec<f64>,
    /// The fitted order.
    pub order: f64,
}

/// The measured order of every model choice of `case` with completed runs at ≥ 3 resolutions.
pub fn orders(records: &[Record], case: Case) -> Vec<Order> {
    let mut models: Vec<String> = Vec::new();
    for r in records.iter().filter(|r| r.spec.case == case) {
        let m = r.spec.model_label();
        if !models.contains(&m) {
            models.push(m);
        }
    }
    let mut out = Vec::new();
    for m in models {
        let mut pts: Vec<(f64, f64)> = records
            .iter()
            .filter(|r| {
                r.spec.case == case && r.status == Status::Completed && r.spec.model_label() == m
            })
            .map(|r| (r.spec.dp, r.error))
            .collect();
        pts.sort_by(|a, b| b.0.total_cmp(&a.0));
        if let Some(order) = fit_order(&pts) {
            out.push(Order {
                case,
                model: m,
                dp: pts.iter().map(|p| p.0).collect(),
                errors: pts.iter().map(|p| p.1).collect(),
                order,
            });
        }
    }
    out
}

fn cell(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "–".into()
    }
}

/// An error for the tables: three decimals, or three significant digits below 0.1 (the shipped
/// Taylor–Green errors are 1e-3: "0.001" would hide which run is better).
fn sig(x: f64) -> String {
    if !x.is_finite() {
        return "–".into();
    }
    let decimals = if x == 0.0 {
        3
    } else {
        (2 - x.abs().log10().floor() as i32).clamp(3, 12) as usize
    };
    format!("{x:.decimals$}")
}

/// Error targets of the "cheapest set-up" table, relative to the best error reached.
const TARGET_FACTORS: [f64; 4] = [1.0, 1.5, 2.0, 4.0];

/// Markdown for one case: every run sorted by error (Pareto-optimal runs marked ★), the
/// cheapest set-up for a few target errors and the measured convergence orders.
pub fn markdown(records: &[Record], case: Case) -> String {
    let rs: Vec<Record> = records
        .iter()
        .filter(|r| r.spec.case == case)
        .cloned()
        .collect();
    let front = pareto_front(&rs);
    let mut s = String::new();
    let _ = writeln!(s, "### {} (`{}`)\n", case.name(), case.scene());
    let _ = writeln!(
        s,
        "error: {}; secondary: {}. ★ = on the Pareto front of error against wall time.\n",
        case.error_name(),
        case.secondary_name()
    );
    s.push_str(
        "| | scheme | kernel | h/dx | dp | boundary | status | error | secondary | wall (s) | particles | steps | Mpart·steps/s | peak RSS (MiB) |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut order: Vec<usize> = (0..rs.len()).collect();
    order.sort_by(|&a, &b| {
        let (ea, eb) = (rs[a].error, rs[b].error);
        match (ea.is_finite(), eb.is_finite()) {
            (true, true) => ea.total_cmp(&eb),
            (true, false) => std::cmp::Ordering::Less,
            (false, true) => std::cmp::Ordering::Greater,
            _ => record_scheme(&rs[a]).cmp(&record_scheme(&rs[b])),
        }
    });
    let mut skipped: Vec<(String, String, usize)> = Vec::new();
    for k in order {
        let r = &rs[k];
        if r.status == Status::Skipped {
            let key = (record_scheme(r), r.message.clone());
            match skipped
                .iter_mut()
                .find(|(a, b, _)| *a == key.0 && *b == key.1)
            {
                Some(e) => e.2 += 1,
                None => skipped.push((key.0, key.1, 1)),
            }
            continue;
        }
        let status = match r.status {
            Status::Completed => "ok".to_string(),
            st => {
                let m: String = r.message.chars().take(60).collect();
                format!("{} ({})", st.as_str(), m.replace('|', "/"))
            }
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3e} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            if front.contains(&k) { "★" } else { "" },
            record_scheme(r),
            r.spec.kernel,
            r.spec.h_over_dp,
            r.spec.dp,
            r.spec.boundary,
            status,
            sig(r.error),
            sig(r.secondary),
            cell(r.wall_seconds, 2),
            r.particles,
            r.steps,
            cell(r.particle_steps_per_second / 1e6, 2),
            cell(r.peak_rss_mib, 0),
        );
    }
    for (scheme, msg, n) in &skipped {
        let _ = writeln!(s, "\nSkipped: {scheme} ({n} runs): {msg}");
    }
    let best = rs
        .iter()
        .filter(|r| r.status == Status::Completed)
        .map(|r| r.error)
        .fold(f64::INFINITY, f64::min);
    if best.is_finite() {
        s.push_str("\nCheapest set-up for a target error:\n\n");
        s.push_str("| target error ≤ | cheapest run | its error | wall (s) |\n|---|---|---|---|\n");
        let mut targets: Vec<f64> = TARGET_FACTORS.iter().map(|f| f * best).collect();
        targets.reverse();
        let mut last = String::new();
        for t in targets {
            // a target that prints as the one before is that row again
            if sig(t) == last {
                continue;
            }
            last = sig(t);
            if let Some(r) = cheapest_for(&rs, t) {
                let _ = writeln!(
                    s,
                    "| {} | {} dp={:.3e} | {} | {} |",
                    sig(t),
                    r.spec.model_label(),
                    r.spec.dp,
                    sig(r.error),
                    cell(r.wall_seconds, 2)
                );
            }
        }
    }
    let ord = orders(&rs, case);
    if !ord.is_empty() {
        let (expected, why) = case.expected_order();
        let _ = writeln!(
            s,
            "\nMeasured order in dp (least-squares slope of log error against log dp), expected \
             {expected}: {why}.\n"
        );
        s.push_str("| model | dp | error | measured order |\n|---|---|---|---|\n");
        for o in ord {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.2} |",
                o.model,
                o.dp.iter()
                    .map(|d| format!("{d:.3e}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                o.errors
                    .iter()
                    .map(|e| sig(*e))
                    .collect::<Vec<_>>()
                    .join(", "),
                o.order
            );
        }
    }
    s
}

/// The legend entry of a run on the plots: its scheme for the documented sweep's runs, the
/// whole model ([`RunSpec::model_label`](crate::cases::RunSpec::model_label), `shipped: …`)
/// for a shipped scene's, so that the shipped set-ups are series of their own; and the model
/// options if it has any (cut at [`LEGEND_CHARS`]; the tables give them whole).
fn plot_group(r: &Record) -> String {
    let full = match r.spec.setup {
        Setup::Shipped => r.spec.model_label(),
        Setup::Documented if r.spec.options.is_empty() => return record_scheme(r),
        Setup::Documented => format!("{} + {}", record_scheme(r), r.spec.options.join(" ")),
    };
    if full.chars().count() <= LEGEND_CHARS {
        full
    } else {
        full.chars().take(LEGEND_CHARS - 1).chain(['…']).collect()
    }
}

/// The longest legend entry of the plots, in characters (what fits beside the plot's width).
const LEGEND_CHARS: usize = 72;

/// The Pareto plots' size (pixels): a sweep has a dozen series and more, so the legend goes
/// beside the chart ([`plot_series_sized`]), which keeps about 1,000 pixels of width.
const PARETO_PLOT_SIZE: (u32, u32) = (1500, 700);

/// PNG of log10 error against log10 wall time for one case: one marker series per scheme (and
/// per scheme with each model option) and the Pareto front as a line.
pub fn plot_case(records: &[Record], case: Case, out: &Path) -> Result<(), PlotError> {
    let rs: Vec<Record> = records
        .iter()
        .filter(|r| r.spec.case == case && r.status == Status::Completed)
        .filter(|r| r.error > 0.0 && r.wall_seconds > 0.0)
        .cloned()
        .collect();
    let mut names: Vec<String> = rs.iter().map(plot_group).collect();
    names.sort();
    names.dedup();
    let pt = |r: &Record| (r.wall_seconds.log10(), r.error.log10());
    let mut series: Vec<Series> = names
        .iter()
        .map(|n| {
            Series::markers(
                n.clone(),
                rs.iter().filter(|r| &plot_group(r) == n).map(pt).collect(),
            )
        })
        .collect();
    let front: Vec<(f64, f64)> = pareto_front(&rs).into_iter().map(|k| pt(&rs[k])).collect();
    series.push(Series {
        name: "Pareto front".into(),
        points: front,
        style: SeriesStyle::Line,
    });
    plot_series_sized(
        out,
        PARETO_PLOT_SIZE,
        &format!("{}: error against wall time", case.name()),
        "log10 wall time (s)",
        "log10 error",
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::RunSpec;

    fn rec(dp: f64, wall: f64, err: f64) -> Record {
        let spec = RunSpec {
            case: Case::TaylorGreen,
            scheme: sph_solver::SchemeName::Wcsph,
            diffusion: sph_solver::DiffusionName::None,
            kernel: sph_solver::KernelName::WendlandC2,
            h_over_dp: 1.3,
            dp,
            boundary: sph_solver::BoundaryName::Dbc,
            t_end: None,
            setup: Setup::Documented,
            options: Vec::new(),
        };
        let mut r = Record::empty(spec, Status::Completed, "");
        r.wall_seconds = wall;
        r.error = err;
        r
    }

    /// A shipped scene's runs are a series of their own on the plots, named by their whole
    /// model; the documented sweep's runs are grouped by scheme.
    /// Three decimals from 0.1 up, three significant digits below.
    #[test]
    fn errors_keep_three_significant_digits_below_a_tenth() {
        for (x, want) in [
            (0.3614, "0.361"),
            (1.5, "1.500"),
            (0.0347, "0.0347"),
            (0.000823, "0.000823"),
            (0.0, "0.000"),
            (f64::NAN, "–"),
        ] {
            assert_eq!(sig(x), want, "{x}");
        }
    }

    #[test]
    fn shipped_runs_are_series_of_their_own() {
        let documented = rec(0.1, 1.0, 0.5);
        let mut shipped = documented.clone();
        shipped.spec.setup = Setup::Shipped;
        assert_eq!(plot_group(&documented), "wcsph");
        assert_eq!(
            plot_group(&shipped),
            "shipped: wcsph wendland-c2 h/dx=1.3 dbc"
        );
    }

    #[test]
    fn pareto_front_keeps_only_undominated_runs() {
        let rs = vec![
            rec(0.1, 1.0, 0.5),
            rec(0.05, 2.0, 0.6), // slower and worse than the first: dominated
            rec(0.02, 4.0, 0.1),
            rec(0.01, 8.0, 0.1), // as good as the third but slower: dominated
        ];
        assert_eq!(pareto_front(&rs), vec![0, 2]);
        assert_eq!(cheapest_for(&rs, 0.2).unwrap().spec.dp, 0.02);
        assert!(cheapest_for(&rs, 0.01).is_none());
    }

    #[test]
    fn fitted_order_recovers_a_power_law() {
        let pts: Vec<(f64, f64)> = [0.1, 0.05, 0.025]
            .iter()
            .map(|d| (*d, 3.0 * d * d))
            .collect();
        assert!((fit_order(&pts).unwrap() - 2.0).abs() < 1e-12);
        assert!(fit_order(&pts[..2]).is_none());
        let rs: Vec<Record> = pts.iter().map(|(d, e)| rec(*d, 1.0, *e)).collect();
        let o = orders(&rs, Case::TaylorGreen);
        assert_eq!(o.len(), 1);
        assert!((o[0].order - 2.0).abs() < 1e-12);
        let md = markdown(&rs, Case::TaylorGreen);
        assert!(md.contains("| 2.00 |"), "{md}");
        let csv = to_csv(&rs);
        assert_eq!(csv.lines().count(), 4);
        assert!(
            sph_io::read_csv_str(&csv).is_err(),
            "the message column is text"
        );
    }
}
