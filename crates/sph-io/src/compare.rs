//! Comparisons of recorded series with reference data, shared by the validation tests and the
//! accuracy benchmark (`sph-bench`), so that both measure the same error.

use crate::csv::Table;
use crate::error::{IoError, IoResult};
use std::path::Path;

/// The time shift applied to the dam-break front before comparing with Martin & Moyce (1952):
/// the simulated front is compared at T − 0.175 because the experiment lags simulations while
/// the gate lifts (shared refdata README); several codes use the same shift.
pub const MARTIN_MOYCE_SHIFT: f64 = 0.175;

/// Errors of a dam-break front against the experiment, in units of the column width a.
#[derive(Clone, Debug, PartialEq)]
pub struct FrontError {
    /// Mean of |Z_sim(T − shift) − Z_exp(T)| over the experimental points compared.
    pub mean: f64,
    /// Largest of those differences.
    pub max: f64,
    /// Number of experimental points compared (those after T = 0 that the run covers).
    pub points: usize,
}

/// Linear interpolation of (x, y) samples (x ascending) at `x0`, `None` outside the samples.
pub fn interpolate(x: &[f64], y: &[f64], x0: f64) -> Option<f64> {
    let k = x.windows(2).position(|w| w[0] <= x0 && x0 <= w[1])?;
    let dx = x[k + 1] - x[k];
    let s = if dx > 0.0 { (x0 - x[k]) / dx } else { 0.0 };
    Some(y[k] + s * (y[k + 1] - y[k]))
}

fn column(t: &Table, name: &str, what: &str) -> IoResult<Vec<f64>> {
    t.column(name)
        .ok_or_else(|| IoError::format(Path::new(what), format!("no column `{name}`")))
}

/// Dam-break front against Martin & Moyce (1952): `front` is a run's `front.csv` (`t,front`,
/// front in m from the wall), `reference` the table with columns `T` and `Z`
/// (`data/reference/martin_moyce_1952_n2_2_front.csv`), `a` the column width (m) and `g` the
/// gravity (m/s²). The simulated time is scaled to T = t·sqrt(2g/a) and the front compared at
/// T − `shift`, i.e. |Z_sim(T − shift) − Z_exp(T)| for every experimental point after T = 0.
/// Points beyond the simulated time are not compared (see [`FrontError::points`]).
pub fn front_error(
    front: &Table,
    reference: &Table,
    a: f64,
    g: f64,
    shift: f64,
) -> IoResult<FrontError> {
    let t = column(front, "t", "front.csv")?;
    let x = column(front, "front", "front.csv")?;
    let ts: Vec<f64> = t.iter().map(|t| t * (2.0 * g / a).sqrt()).collect();
    let tr = column(reference, "T", "reference")?;
    let zr = column(reference, "Z", "reference")?;
    let errs: Vec<f64> = tr
        .iter()
        .zip(&zr)
        .skip(1)
        .filter_map(|(&t_exp, &z_exp)| {
            interpolate(&ts, &x, t_exp - shift).map(|xs| (xs / a - z_exp).abs())
        })
        .collect();
    if errs.is_empty() {
        return Err(IoError::format(
            Path::new("front.csv"),
            "the run covers no experimental point",
        ));
    }
    Ok(FrontError {
        mean: errs.iter().sum::<f64>() / errs.len() as f64,
        max: errs.iter().cloned().fold(0.0, f64::max),
        points: errs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::csv::read_csv_str;

    #[test]
    fn a_front_equal_to_the_shifted_experiment_has_zero_error() {
        let reference = read_csv_str("T,Z\n0,1\n1,2\n2,3\n3,4\n").unwrap();
        // Z_sim(T) = Z_exp(T + shift): with a = 1, g = 0.5, T = t.
        let shift = 0.5;
        let mut text = String::from("t,front\n");
        for k in 0..=30 {
            let t = k as f64 * 0.1;
            text.push_str(&format!("{t},{}\n", 1.0 + (t + shift)));
        }
        let front = read_csv_str(&text).unwrap();
        let e = front_error(&front, &reference, 1.0, 0.5, shift).unwrap();
        assert!(e.mean < 1e-12 && e.max < 1e-12, "{e:?}");
        assert_eq!(e.points, 3);
        // without the shift every point is off by the front speed times the shift
        let e = front_error(&front, &reference, 1.0, 0.5, 0.0).unwrap();
        assert!((e.mean - 0.5).abs() < 1e-12, "{e:?}");
        assert!(front_error(&front, &reference, 1.0, 0.5, 10.0).is_err());
    }
}
