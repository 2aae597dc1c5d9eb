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

/// Errors of a simulated profile against reference points, relative to a velocity scale.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileError {
    /// Largest |u_sim(x_r) − u_r| / scale.
    pub max: f64,
    /// Root mean square of |u_sim(x_r) − u_r| / scale over the points compared.
    pub rms: f64,
    /// Number of reference points compared.
    pub points: usize,
}

/// A profile `(x, u)` (x ascending) against reference points `(xr, ur)`: the profile is
/// interpolated linearly at every reference point inside its range and compared there, relative
/// to `scale`; reference points outside the profile's range are not compared (see
/// [`ProfileError::points`]). An error when no point is compared, the lengths differ or `scale`
/// is not positive.
pub fn profile_error(
    x: &[f64],
    u: &[f64],
    xr: &[f64],
    ur: &[f64],
    scale: f64,
) -> IoResult<ProfileError> {
    let what = Path::new("profile");
    if x.len() != u.len() || xr.len() != ur.len() {
        return Err(IoError::format(what, "columns of different lengths"));
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(IoError::format(
            what,
            format!("velocity scale must be positive, got {scale}"),
        ));
    }
    if x.windows(2).any(|w| !(w[0] <= w[1])) {
        return Err(IoError::format(what, "coordinates not ascending"));
    }
    let errs: Vec<f64> = xr
        .iter()
        .zip(ur)
        .filter_map(|(&x0, &u0)| interpolate(x, u, x0).map(|us| (us - u0).abs() / scale))
        .collect();
    if errs.is_empty() {
        return Err(IoError::format(
            what,
            "the profile covers no reference point",
        ));
    }
    if let Some(e) = errs.iter().find(|e| !e.is_finite()) {
        return Err(IoError::format(what, format!("non-finite error {e}")));
    }
    Ok(ProfileError {
        max: errs.iter().cloned().fold(0.0, f64::max),
        rms: (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt(),
        points: errs.len(),
    })
}

/// Errors of a lid-driven cavity run against Ghia, Ghia & Shin (1982), in units of the lid
/// speed.
#[derive(Clone, Debug, PartialEq)]
pub struct CavityError {
    /// u on the vertical centre line x = 0.5 against Table I.
    pub u: ProfileError,
    /// v on the horizontal centre line y = 0.5 against Table II.
    pub v: ProfileError,
}

impl CavityError {
    /// The larger of the two RMS errors (the accuracy benchmark's error of the case).
    pub fn rms(&self) -> f64 {
        self.u.rms.max(self.v.rms)
    }

    /// The larger of the two largest errors.
    pub fn max(&self) -> f64 {
        self.u.max.max(self.v.max)
    }
}

/// The unit cavity's centre-line profiles against Ghia et al. (1982): `centerline_u` is a run's
/// `centerline_u.csv` (`y,u`), `centerline_v` its `centerline_v.csv` (`x,v`), `ref_u` and
/// `ref_v` the tables `data/reference/ghia_1982_re100_{u,v}.csv` (columns `y,u` and `x,v`),
/// `lid` the lid speed U. The cavity is [0, 1]² with the lid at y = 1 (Ghia's convention).
///
/// The walls' no-slip values close each simulated profile (u = 0 at y = 0 and u = U at y = 1;
/// v = 0 at x = 0 and x = 1), so that the reference points between the last sample and a wall
/// are compared with the linear interpolation to the wall value. Reference points on the walls
/// themselves are not compared: the boundary condition imposes those values, the run does not
/// compute them.
pub fn ghia_error(
    centerline_u: &Table,
    centerline_v: &Table,
    ref_u: &Table,
    ref_v: &Table,
    lid: f64,
) -> IoResult<CavityError> {
    let one = |sim: &Table, name: &str, xc: &str, uc: &str, reference: &Table, top: f64| {
        let mut x = column(sim, xc, name)?;
        let mut u = column(sim, uc, name)?;
        let xr = column(reference, xc, "reference")?;
        let ur = column(reference, uc, "reference")?;
        // close the profile with the wall values, inside the unit interval only
        let keep: Vec<usize> = (0..x.len()).filter(|&k| x[k] > 0.0 && x[k] < 1.0).collect();
        x = std::iter::once(0.0)
            .chain(keep.iter().map(|&k| x[k]))
            .chain([1.0])
            .collect();
        u = std::iter::once(0.0)
            .chain(keep.iter().map(|&k| u[k]))
            .chain([top])
            .collect();
        let (xi, ui): (Vec<f64>, Vec<f64>) = xr
            .iter()
            .zip(&ur)
            .filter(|(x, _)| **x > 1e-9 && **x < 1.0 - 1e-9)
            .map(|(x, u)| (*x, *u * lid))
            .unzip();
        if keep.is_empty() {
            return Err(IoError::format(
                Path::new(name),
                "no sample inside the cavity",
            ));
        }
        profile_error(&x, &u, &xi, &ui, lid)
    };
    Ok(CavityError {
        u: one(centerline_u, "centerline_u.csv", "y", "u", ref_u, lid)?,
        v: one(centerline_v, "centerline_v.csv", "x", "v", ref_v, 0.0)?,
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

    #[test]
    fn profile_error_interpolates_and_skips_points_outside() {
        let x = [0.0, 0.5, 1.0];
        let u = [0.0, 1.0, 0.0];
        // at 0.25 the interpolant is 0.5: error 0.1 / 2; 2.0 lies outside and is skipped
        let e = profile_error(&x, &u, &[0.25, 0.5, 2.0], &[0.6, 1.0, 5.0], 2.0).unwrap();
        assert_eq!(e.points, 2);
        assert!((e.max - 0.05).abs() < 1e-12, "{e:?}");
        assert!((e.rms - 0.05 / 2f64.sqrt()).abs() < 1e-12, "{e:?}");
        assert!(profile_error(&x, &u, &[3.0], &[0.0], 1.0).is_err());
        assert!(profile_error(&x, &u, &[0.5], &[0.0], 0.0).is_err());
        assert!(profile_error(&[1.0, 0.0], &[0.0, 0.0], &[0.5], &[0.0], 1.0).is_err());
        assert!(profile_error(&x, &u[..2], &[0.5], &[0.0], 1.0).is_err());
    }

    #[test]
    fn the_reference_itself_has_zero_ghia_error_and_rest_does_not() {
        let ru = read_csv_str(include_str!(
            "../../../data/reference/ghia_1982_re100_u.csv"
        ))
        .unwrap();
        let rv = read_csv_str(include_str!(
            "../../../data/reference/ghia_1982_re100_v.csv"
        ))
        .unwrap();
        let as_profile = |t: &Table, x: &str, u: &str, scale: f64| {
            let mut rows: Vec<(f64, f64)> = t
                .column(x)
                .unwrap()
                .into_iter()
                .zip(t.column(u).unwrap())
                .map(|(x, u)| (x, u * scale))
                .collect();
            rows.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut text = format!("{x},{u}\n");
            for (x, u) in rows {
                text.push_str(&format!("{x},{u}\n"));
            }
            read_csv_str(&text).unwrap()
        };
        // a run that reproduced Ghia at a lid speed of 2 has zero error in units of the lid
        let e = ghia_error(
            &as_profile(&ru, "y", "u", 2.0),
            &as_profile(&rv, "x", "v", 2.0),
            &ru,
            &rv,
            2.0,
        )
        .unwrap();
        assert!(e.max() < 1e-12, "{e:?}");
        // 17 rows each, the two wall points are not compared
        assert_eq!((e.u.points, e.v.points), (15, 15));
        // fluid at rest: the error is the largest reference speed on each line away from the
        // lid (near the lid the closing wall value u = 1 is interpolated)
        let rest_u = read_csv_str("y,u\n0.1,0\n0.9,0\n").unwrap();
        let rest_v = read_csv_str("x,v\n0.1,0\n0.9,0\n").unwrap();
        let e = ghia_error(&rest_u, &rest_v, &ru, &rv, 1.0).unwrap();
        assert!((e.u.max - 0.23151).abs() < 1e-12, "{e:?}");
        assert!((e.v.max - 0.24533).abs() < 1e-12, "{e:?}");
        assert!(ghia_error(&rest_v, &rest_v, &ru, &rv, 1.0).is_err());
    }
}
