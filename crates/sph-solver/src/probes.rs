//! Measurements at fixed places: pressure probes (`[[probe]]` → `probes.csv`), free-surface
//! gauges (`[[gauge]]` → `gauges.csv`) and the pressure force and moment on a wall body
//! (`[[force]]` → `forces.csv`), sampled every `output.probe_interval` from the fluid particles
//! through a cell list of the fluid (point queries, [`NeighborVisitor::for_each_near_point`]).
//!
//! **Interpolation.** Probe values and the surface pressure of the forces are the first-order
//! moving-least-squares fit of [`MlsMoments`] (Liu & Liu 2006; the fit of mDBC's ghost nodes,
//! English et al. 2021, eq. 12), which is exact for linear fields also where the support is cut
//! by a wall or the free surface; where the moment system is ill-conditioned (|det| below
//! [`MLS_THRESHOLD`], the threshold of mDBC) it falls back to the Shepard value
//! Σ_j V_j f_j W_j / Σ_j V_j W_j. Only fluid particles take part (wall particles carry the
//! boundary model's states, not the fluid's). The kernel is Wendland C2 at the scene's h,
//! whatever kernel the run uses, as for the other observables.
//!
//! **No fluid in the support.** A probe with no fluid particle within the kernel radius writes
//! p = 0 (the gauge pressure of the empty air), u = v (= w) = 0 and ρ = 0: a density of 0 is
//! never a fluid value, so a reader tells "no fluid" by `<name>_rho == 0`.

use crate::checkpoint::io_err;
use crate::scene::{Scene, ShapeKeys, ShapeName};
use serde::{Deserialize, Serialize};
use sph_core::{ParticleKind, Particles, SphError, SphResult, Vector};
use sph_geometry::{Lattice, Shape};
use sph_io::CsvWriter;
use sph_kernels::{ScaledKernel, WendlandC2};
use sph_neighbors::{CellLinkedList, NeighborVisitor, Periodicity};
use sph_operators::{MlsMoments, MlsStatus};
use std::path::{Path, PathBuf};

/// Determinant threshold of the first-order fit (as mDBC's `Mdbc::threshold`, English et al.
/// 2021 use 10⁻³): below it the fit is the Shepard value.
pub const MLS_THRESHOLD: f64 = 1e-3;

/// The fluid fraction that marks the free surface of a gauge: C(x) = Σ_j V_j W(x − x_j) is 1
/// in the bulk of a uniformly filled support and ½ on the plane surface of a half-space (the
/// kernel is even, so exactly half its integral lies on the fluid side); DualSPHysics' water
/// level gauges (`GaugeSwl`, its MeasureTool) locate the surface the same way, by a limit on
/// the kernel-interpolated mass.
pub const SURFACE_FRACTION: f64 = 0.5;

/// A `[[probe]]` entry: a named point (`point`) or a line of `count` points from `from` to
/// `to` (both ends included), where pressure, velocity and density are sampled.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    /// Column prefix: letters, digits and `_`, unique among probes, gauges and forces.
    pub name: String,
    /// A point probe's position.
    pub point: Option<Vec<f64>>,
    /// A line probe's first point.
    pub from: Option<Vec<f64>>,
    /// A line probe's last point.
    pub to: Option<Vec<f64>>,
    /// A line probe's number of points (≥ 2).
    pub count: Option<usize>,
    /// A reference file for the probe's pressure (CSV, `#` comment lines, a header row). A
    /// relative path is resolved against the scene file's directory, or against the working
    /// directory for a built-in scene (whose files name `data/reference/…`).
    pub reference: Option<String>,
    /// The reference file's value column (pressure).
    pub reference_column: Option<String>,
    /// The reference file's time column (default `t`).
    pub reference_time: Option<String>,
    /// Only the rows whose `sensor` column is this (files holding several sensors).
    pub reference_sensor: Option<String>,
    /// Seconds per unit of the reference time column (t = t_file · scale; default 1).
    pub reference_time_scale: Option<f64>,
    /// Pascals per unit of the reference value column (p = p_file · scale; default 1).
    pub reference_value_scale: Option<f64>,
}

/// A `[[gauge]]` entry: the vertical line at `x` (2D: one coordinate; 3D: `[x, y]`) from
/// `bottom` to `top` along the last axis, whose free-surface elevation is written.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GaugeSpec {
    /// Column name.
    pub name: String,
    /// Horizontal position: `[x]` in 2D, `[x, y]` in 3D.
    pub x: Vec<f64>,
    /// Lower end of the line (default: the tank floor or the domain's lower bound).
    pub bottom: Option<f64>,
    /// Upper end of the line (default: the tank's or domain's upper bound).
    pub top: Option<f64>,
}

/// A `[[force]]` entry: a wall body named by `obstacle = N` (the N-th `[[obstacle]]`) or by
/// shape keys (those of `[[obstacle]]`: a box by `min`/`max`, `shape = "circle"`, …).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    /// Column prefix.
    pub name: String,
    /// The index of an `[[obstacle]]` entry.
    pub obstacle: Option<usize>,
    /// The point moments are taken about (default: the body's centroid).
    pub reference: Option<Vec<f64>>,
    /// Shape (default `box`).
    #[serde(default)]
    pub shape: ShapeName,
    /// Box: lower corner.
    pub min: Option<Vec<f64>>,
    /// Box: upper corner.
    pub max: Option<Vec<f64>>,
    /// Circle, sphere: centre.
    pub center: Option<Vec<f64>>,
    /// Circle, sphere, cylinder: radius.
    pub radius: Option<f64>,
    /// Cylinder: centre of one end.
    pub base: Option<Vec<f64>>,
    /// Cylinder: axis direction.
    pub axis: Option<Vec<f64>>,
    /// Cylinder: length.
    pub length: Option<f64>,
    /// Polygon: vertices.
    pub vertices: Option<Vec<[f64; 2]>>,
    /// Mesh: STL file.
    pub file: Option<String>,
    /// Mesh: scale factor.
    pub scale: Option<f64>,
    /// Mesh: translation.
    pub translate: Option<Vec<f64>>,
}

impl ForceSpec {
    fn keys(&self) -> ShapeKeys {
        ShapeKeys {
            shape: self.shape,
            min: self.min.clone(),
            max: self.max.clone(),
            center: self.center.clone(),
            radius: self.radius,
            base: self.base.clone(),
            axis: self.axis.clone(),
            length: self.length,
            vertices: self.vertices.clone(),
            file: self.file.clone(),
            scale: self.scale,
            translate: self.translate.clone(),
        }
    }

    fn has_shape_keys(&self) -> bool {
        self.shape != ShapeName::Box
            || self.min.is_some()
            || self.max.is_some()
            || self.center.is_some()
            || self.radius.is_some()
            || self.base.is_some()
            || self.axis.is_some()
            || self.length.is_some()
            || self.vertices.is_some()
            || self.file.is_some()
            || self.scale.is_some()
            || self.translate.is_some()
    }
}

fn bad(key: String, reason: impl Into<String>) -> SphError {
    SphError::invalid(key, reason)
}

fn check_point(key: String, v: &[f64], d: usize) -> SphResult<()> {
    if v.len() != d {
        return Err(bad(key, format!("needs {d} coordinates, got {}", v.len())));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(bad(key, format!("must be finite, got {v:?}")));
    }
    Ok(())
}

fn check_name(key: String, name: &str, seen: &mut Vec<String>) -> SphResult<()> {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(bad(
            key,
            format!("`{name}`: a name is letters, digits and `_` (a CSV column prefix)"),
        ));
    }
    if seen.iter().any(|s| s == name) {
        return Err(bad(
            key,
            format!("`{name}` is taken: probe, gauge and force names are unique"),
        ));
    }
    seen.push(name.to_string());
    Ok(())
}

/// Check the `[[probe]]`, `[[gauge]]` and `[[force]]` entries and `output.probe_interval`
/// (called by [`Scene::validate`]); errors name the key (`probe[2].point`).
pub(crate) fn validate(scene: &Scene) -> SphResult<()> {
    let d = scene.dimension;
    if let Some(dt) = scene.output.probe_interval {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(bad(
                "output.probe_interval".into(),
                format!("must be positive, got {dt}"),
            ));
        }
    }
    let mut seen = Vec::new();
    for (n, p) in scene.probe.iter().enumerate() {
        let key = |k: &str| format!("probe[{n}].{k}");
        check_name(key("name"), &p.name, &mut seen)?;
        match (&p.point, &p.from, &p.to, p.count) {
            (Some(x), None, None, None) => check_point(key("point"), x, d)?,
            (None, Some(a), Some(b), Some(c)) => {
                check_point(key("from"), a, d)?;
                check_point(key("to"), b, d)?;
                if c < 2 {
                    return Err(bad(
                        key("count"),
                        format!("a line needs ≥ 2 points, got {c}"),
                    ));
                }
            }
            _ => {
                return Err(bad(
                    format!("probe[{n}]"),
                    "give `point`, or `from`, `to` and `count` (a line), not both",
                ))
            }
        }
        let refs = [
            p.reference_column.is_some(),
            p.reference_time.is_some(),
            p.reference_sensor.is_some(),
            p.reference_time_scale.is_some(),
            p.reference_value_scale.is_some(),
        ];
        if p.reference.is_none() && refs.iter().any(|&r| r) {
            return Err(bad(
                key("reference"),
                "the reference_* keys need a reference file",
            ));
        }
        if p.reference.is_some() {
            if p.point.is_none() {
                return Err(bad(key("reference"), "only a point probe has a reference"));
            }
            if p.reference_column.is_none() {
                return Err(bad(
                    key("reference_column"),
                    "missing: the reference file's value column",
                ));
            }
            for (k, s) in [
                ("reference_time_scale", p.reference_time_scale),
                ("reference_value_scale", p.reference_value_scale),
            ] {
                if let Some(s) = s.filter(|s| !(s.is_finite() && *s != 0.0)) {
                    return Err(bad(key(k), format!("must be finite and non-zero, got {s}")));
                }
            }
        }
    }
    for (n, g) in scene.gauge.iter().enumerate() {
        let key = |k: &str| format!("gauge[{n}].{k}");
        check_name(key("name"), &g.name, &mut seen)?;
        check_point(key("x"), &g.x, d - 1)?;
        let (lo, hi) = gauge_ends(scene, g);
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(bad(
                key("top"),
                format!("the line needs finite ends with top > bottom, got {lo} … {hi}"),
            ));
        }
    }
    for (n, f) in scene.force.iter().enumerate() {
        let key = |k: &str| format!("force[{n}].{k}");
        check_name(key("name"), &f.name, &mut seen)?;
        match (f.obstacle, f.has_shape_keys()) {
            (Some(i), false) if i < scene.obstacle.len() => {}
            (Some(i), false) => {
                return Err(bad(
                    key("obstacle"),
                    format!(
                        "is {i}, the scene has {} [[obstacle]] entries (indices from 0)",
                        scene.obstacle.len()
                    ),
                ))
            }
            (Some(_), true) => {
                return Err(bad(
                    key("obstacle"),
                    "name the body by `obstacle` or by shape keys, not both",
                ))
            }
            (None, true) => {}
            (None, false) => {
                return Err(bad(
                    format!("force[{n}]"),
                    "name a body: `obstacle = N` or shape keys (`min`/`max` for a box, …)",
                ))
            }
        }
        if let Some(r) = &f.reference {
            check_point(key("reference"), r, d)?;
        }
    }
    Ok(())
}

fn gauge_ends(scene: &Scene, g: &GaugeSpec) -> (f64, f64) {
    let d = scene.dimension;
    let (lo, hi) = scene
        .bounds()
        .map_or((f64::NAN, f64::NAN), |(lo, hi)| (lo[d - 1], hi[d - 1]));
    (g.bottom.unwrap_or(lo), g.top.unwrap_or(hi))
}

/// A reference series read from a file: rows of (t, value) in SI units.
pub fn read_reference(
    path: &Path,
    time: &str,
    column: &str,
    sensor: Option<&str>,
    time_scale: f64,
    value_scale: f64,
) -> SphResult<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| SphError::Other(format!("cannot read reference {}: {e}", path.display())))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err(SphError::Other(format!(
            "{}: no header row",
            path.display()
        )));
    };
    let header: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            SphError::Other(format!(
                "{}: no column `{name}` (columns: {})",
                path.display(),
                header.join(", ")
            ))
        })
    };
    let (kt, kv) = (col(time)?, col(column)?);
    let ks = sensor.map(|_| col("sensor")).transpose()?;
    let mut out = Vec::new();
    for (l, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if let (Some(k), Some(s)) = (ks, sensor) {
            if cells.get(k) != Some(&s) {
                continue;
            }
        }
        let num = |k: usize| {
            cells
                .get(k)
                .and_then(|c| c.parse::<f64>().ok())
                .ok_or_else(|| {
                    SphError::Other(format!(
                        "{}:{}: column {} is not a number",
                        path.display(),
                        l + 1,
                        k + 1
                    ))
                })
        };
        out.push((num(kt)? * time_scale, num(kv)? * value_scale));
    }
    if out.is_empty() {
        return Err(SphError::Other(format!(
            "{}: no rows{}",
            path.display(),
            sensor.map_or(String::new(), |s| format!(" of sensor `{s}`"))
        )));
    }
    Ok(out)
}

/// One surface element of a force body: a point of the surface, its outward normal and its
/// area (length in 2D).
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint<const D: usize> {
    /// A point of the surface.
    pub x: Vector<f64, D>,
    /// The outward unit normal there.
    pub normal: Vector<f64, D>,
    /// The area it stands for.
    pub area: f64,
}

/// Surface quadrature of a shape at spacing ≈ `dp`. A box: the midpoint rule on each face,
/// ⌈L/dp⌉ cells per edge. Any other shape: a smoothed band rule, the lattice points x of
/// spacing dp with |φ(x)| < dp (φ the signed distance), each projected onto the surface and
/// standing for the area dp^{D−1} (1 − |φ|/dp). The hat weight sums to one over the lattice
/// points on any line across a lattice plane, whatever the plane's offset (a partition of
/// unity), so a flat face is integrated exactly and a curved one without the O(1) scatter of a
/// sharp band (whose count jumps as whole rows of points enter or leave it); this is the
/// discrete delta function of the immersed-boundary method (Peskin 2002, §6) in the normal
/// direction.
pub fn surface_points<const D: usize>(shape: &Shape<D>, dp: f64) -> Vec<SurfacePoint<D>> {
    let mut out = Vec::new();
    if let Shape::Cuboid { min, max } = shape {
        for axis in 0..D {
            for (side, sign) in [(min[axis], -1.0), (max[axis], 1.0)] {
                let others: Vec<usize> = (0..D).filter(|&k| k != axis).collect();
                let n: Vec<usize> = others
                    .iter()
                    .map(|&k| ((max[k] - min[k]) / dp).ceil().max(1.0) as usize)
                    .collect();
                let total: usize = n.iter().product();
                let area: f64 = others
                    .iter()
                    .zip(&n)
                    .map(|(&k, &nk)| (max[k] - min[k]) / nk as f64)
                    .product();
                for mut c in 0..total {
                    let mut x = Vector::<f64, D>::zeros();
                    x[axis] = side;
                    for (&k, &nk) in others.iter().zip(&n) {
                        let i = c % nk;
                        c /= nk;
                        x[k] = min[k] + (i as f64 + 0.5) * (max[k] - min[k]) / nk as f64;
                    }
                    let mut normal = Vector::<f64, D>::zeros();
                    normal[axis] = sign;
                    out.push(SurfacePoint { x, normal, area });
                }
            }
        }
        return out;
    }
    let (mut lo, mut hi) = shape.bounds();
    lo.add_scalar_mut(-dp);
    hi.add_scalar_mut(dp);
    let area = dp.powi(D as i32 - 1);
    Lattice::new(lo, dp).for_each_in_box(&lo, &hi, |x| {
        let c = shape.closest(&x);
        let w = 1.0 - c.distance.abs() / dp;
        if w > 0.0 {
            out.push(SurfacePoint {
                x: c.point,
                normal: c.normal,
                area: area * w,
            });
        }
    });
    out
}

/// The centroid of a shape: exact for boxes and balls, else the mean of its lattice points at
/// spacing dp/4.
fn centroid<const D: usize>(shape: &Shape<D>, dp: f64) -> Vector<f64, D> {
    match shape {
        Shape::Cuboid { min, max } => (min + max) * 0.5,
        Shape::Ball { center, .. } => *center,
        _ => {
            let (lo, _) = shape.bounds();
            let pts = Lattice::new(lo, 0.25 * dp).inside(shape);
            let n = pts.len().max(1) as f64;
            pts.iter().fold(Vector::zeros(), |a, x| a + x) / n
        }
    }
}

/// The fluid particles of one sample, compacted, with the cell list over them.
struct FluidCopy<const D: usize> {
    pos: Vec<Vector<f64, D>>,
    vel: Vec<Vector<f64, D>>,
    vol: Vec<f64>,
    rho: Vec<f64>,
    p: Vec<f64>,
    cells: CellLinkedList<f64, D>,
}

/// The MLS-corrected value of pressure, velocity and density at a point, or `None` with no
/// fluid in the support; and the Shepard sum Σ V_j W_j.
#[derive(Clone, Copy, Debug)]
pub struct Sample<const D: usize> {
    /// Pressure (Pa, the equation of state's, without background pressure).
    pub p: f64,
    /// Velocity.
    pub vel: Vector<f64, D>,
    /// Density.
    pub rho: f64,
    /// The Shepard sum (fluid fraction) C = Σ_j V_j W(x − x_j).
    pub support: f64,
    /// Which fit gave the values.
    pub status: MlsStatus,
}

impl<const D: usize> FluidCopy<D> {
    /// The fluid among the first `owned` particles of `p` (a split run's own, without its
    /// halo: each particle counts on one rank only).
    fn fill(&mut self, p: &Particles<f64, D>, owned: usize) -> SphResult<()> {
        self.pos.clear();
        self.vel.clear();
        self.vol.clear();
        self.rho.clear();
        self.p.clear();
        for i in 0..owned {
            if p.kind[i] == ParticleKind::Fluid {
                self.pos.push(p.pos[i]);
                self.vel.push(p.vel[i]);
                self.vol.push(p.mass[i] / p.rho[i]);
                self.rho.push(p.rho[i]);
                self.p.push(p.pressure[i]);
            }
        }
        self.cells.rebuild(&self.pos)
    }

    /// The Shepard sum alone (gauges).
    fn fraction(&self, k: &ScaledKernel<WendlandC2, f64, D>, x: &Vector<f64, D>) -> f64 {
        let mut c = 0.0;
        self.cells
            .for_each_near_point(x, |j, _, r2| c += self.vol[j] * k.w(r2.sqrt()));
        c
    }

    /// The moments of the first-order fit at `x` (two [`MlsMoments`], pressure and density,
    /// sharing the velocity), appended as values ([`MlsMoments::push_values`]); with
    /// `density`, the density's moments and the Shepard sum Σ_j V_j W_j after them.
    fn push_moments(
        &self,
        k: &ScaledKernel<WendlandC2, f64, D>,
        x: &Vector<f64, D>,
        density: bool,
        out: &mut Vec<f64>,
    ) {
        let (mut mp, mut mr) = (
            MlsMoments::<f64, D>::default(),
            MlsMoments::<f64, D>::default(),
        );
        let mut support = 0.0;
        self.cells.for_each_near_point(x, |j, d, r2| {
            // d = x − x_j: ∇_xW = −d F(r), and the moments want x_j − x = −d
            let r = r2.sqrt();
            let (w, v) = (k.w(r), self.vol[j]);
            let gw = d * (-k.f(r));
            mp.add(v, v * self.p[j], &self.vel[j], w, &gw, &(-d));
            if density {
                mr.add(v, v * self.rho[j], &self.vel[j], w, &gw, &(-d));
                support += v * w;
            }
        });
        mp.push_values(out);
        if density {
            mr.push_values(out);
            out.push(support);
        }
    }
}

/// The sample of [`FluidCopy::push_moments`]'s values (summed over the ranks of a split run):
/// the fit of pressure, velocity and density, or `None` with no fluid in the support.
fn sample_of<const D: usize>(v: &[f64]) -> Option<Sample<D>> {
    let n = MlsMoments::<f64, D>::VALUES;
    let fp = MlsMoments::<f64, D>::from_values(&v[..n]).fit(MLS_THRESHOLD)?;
    let fr = MlsMoments::<f64, D>::from_values(&v[n..2 * n]).fit(MLS_THRESHOLD)?;
    Some(Sample {
        p: fp.rho,
        vel: fp.vel,
        rho: fr.rho,
        support: v[2 * n],
        status: fp.status,
    })
}

/// The pressure of [`FluidCopy::push_moments`]'s values without density (the forces' surface
/// points): `None` with no fluid in the support.
fn pressure_of<const D: usize>(v: &[f64]) -> Option<f64> {
    MlsMoments::<f64, D>::from_values(&v[..MlsMoments::<f64, D>::VALUES])
        .fit(MLS_THRESHOLD)
        .map(|f| f.rho)
}

struct Body<const D: usize> {
    surface: Vec<SurfacePoint<D>>,
    reference: Vector<f64, D>,
}

/// Where a scene measures (its probe points, the sample points of its gauge lines and the
/// surface points of its force bodies) and the fluid copy the samples are taken from: what
/// every rank of a split run holds to compute its share of a sample ([`partials`](Self::partials)).
pub(crate) struct ProbePoints<const D: usize> {
    kernel: ScaledKernel<WendlandC2, f64, D>,
    fluid: FluidCopy<D>,
    /// Every probe point, in column order.
    points: Vec<Vector<f64, D>>,
    /// Gauges: the sample points of each line, bottom to top.
    gauges: Vec<(Vec<Vector<f64, D>>, f64)>,
    bodies: Vec<Body<D>>,
}

/// The probe points of `scene` with their column prefixes: a point probe's name, or
/// `<name>_<k>` for point k of a line probe.
fn probe_points<const D: usize>(scene: &Scene) -> Vec<(String, Vector<f64, D>)> {
    let mut out = Vec::new();
    for p in &scene.probe {
        match (&p.point, &p.from, &p.to, p.count) {
            (Some(x), ..) => out.push((p.name.clone(), vec_of::<D>(x))),
            (None, Some(a), Some(b), Some(n)) => {
                let (a, b) = (vec_of::<D>(a), vec_of::<D>(b));
                for k in 0..n {
                    let s = k as f64 / (n - 1) as f64;
                    out.push((format!("{}_{k}", p.name), a + (b - a) * s));
                }
            }
            _ => unreachable!("validated by Scene::validate"),
        }
    }
    out
}

impl<const D: usize> ProbePoints<D> {
    /// The measuring places of `scene` (none when it has no probe, gauge or force).
    pub(crate) fn new(scene: &Scene, periodicity: Periodicity<f64, D>) -> SphResult<Self> {
        let kernel = ScaledKernel::<WendlandC2, f64, D>::new(scene.h());
        let radius = kernel.radius();
        let points = probe_points::<D>(scene)
            .into_iter()
            .map(|(_, x)| x)
            .collect();
        // gauges: points dp/4 apart (or closer) from bottom to top
        let gauges = scene
            .gauge
            .iter()
            .map(|g| {
                let (lo, hi) = gauge_ends(scene, g);
                let n = ((hi - lo) / (0.25 * scene.dp)).ceil().max(1.0) as usize;
                let line = (0..=n)
                    .map(|k| {
                        let mut x = Vector::<f64, D>::zeros();
                        for (a, v) in g.x.iter().enumerate() {
                            x[a] = *v;
                        }
                        x[D - 1] = lo + (hi - lo) * k as f64 / n as f64;
                        x
                    })
                    .collect();
                (line, lo)
            })
            .collect();
        let mut bodies = Vec::new();
        let dir = scene.base_dir.as_deref();
        for (n, f) in scene.force.iter().enumerate() {
            let shape = match f.obstacle {
                Some(i) => scene.obstacle[i]
                    .keys()
                    .shape::<D>(&format!("obstacle[{i}]"), dir)?,
                None => f.keys().shape::<D>(&format!("force[{n}]"), dir)?,
            };
            let reference = f
                .reference
                .as_ref()
                .map_or_else(|| centroid(&shape, scene.dp), |r| vec_of::<D>(r));
            bodies.push(Body {
                surface: surface_points(&shape, scene.dp),
                reference,
            });
        }
        Ok(Self {
            kernel,
            fluid: FluidCopy {
                pos: Vec::new(),
                vel: Vec::new(),
                vol: Vec::new(),
                rho: Vec::new(),
                p: Vec::new(),
                cells: CellLinkedList::new(radius, periodicity),
            },
            points,
            gauges,
            bodies,
        })
    }

    /// This rank's share of a sample, appended to `sums`: the values to add over the ranks
    /// (every sum of a fit is a sum over particles, so the ranks' shares add to the sums of
    /// the whole fluid), from the fluid among the first `owned` particles of `p`. Per probe
    /// point the pressure and density moments and the Shepard sum; per gauge point the fluid
    /// fraction; per surface point of a force body the pressure moments.
    pub(crate) fn partials(
        &mut self,
        p: &Particles<f64, D>,
        owned: usize,
        sums: &mut Vec<f64>,
    ) -> SphResult<()> {
        if self.points.is_empty() && self.gauges.is_empty() && self.bodies.is_empty() {
            return Ok(());
        }
        self.fluid.fill(p, owned)?;
        let k = self.kernel;
        for x in &self.points {
            self.fluid.push_moments(&k, x, true, sums);
        }
        for (line, _) in &self.gauges {
            sums.extend(line.iter().map(|x| self.fluid.fraction(&k, x)));
        }
        for b in &self.bodies {
            for s in &b.surface {
                self.fluid.push_moments(&k, &s.x, false, sums);
            }
        }
        Ok(())
    }
}

/// The probes, gauges and forces of a run: their CSV files and when they are sampled.
pub(crate) struct Probes<const D: usize> {
    probe_csv: Option<CsvWriter>,
    gauge_csv: Option<CsvWriter>,
    force_csv: Option<CsvWriter>,
    interval: f64,
    next: f64,
    row: Vec<f64>,
}

fn vec_of<const D: usize>(v: &[f64]) -> Vector<f64, D> {
    Vector::<f64, D>::from_fn(|k, _| v[k])
}

/// A relative reference path: against the scene file's directory; for a scene without a file
/// (a built-in), against the working directory, then against the `scenes/` directory of the
/// source tree the program was built from (where the built-in scene files live).
fn resolve(scene: &Scene, file: &str) -> PathBuf {
    let p = Path::new(file);
    match &scene.base_dir {
        _ if p.is_absolute() => p.to_path_buf(),
        Some(d) => d.join(p),
        None if p.exists() => p.to_path_buf(),
        None => Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenes")
            .join(p),
    }
}

impl<const D: usize> Probes<D> {
    /// Set up the scene's measurements (nothing when it has none): create the CSV files in
    /// `out`, and write each probe's reference series, in SI units, as
    /// `reference_<name>_p.csv` (`t,<name>_p`), which `sph plot` draws over `probes.csv`.
    ///
    /// `csv(name, header)` opens each file (created, or on a restart reopened with the rows
    /// after the checkpoint dropped) and `next` is the time of the first sample (0, or on a
    /// restart the checkpoint's [`Probes::next_sample`]).
    pub(crate) fn new(
        scene: &Scene,
        out: &Path,
        csv: &dyn Fn(&str, &[&str]) -> SphResult<CsvWriter>,
        next: f64,
    ) -> SphResult<Self> {
        let comps = ["u", "v", "w"];
        let mut header: Vec<String> = vec!["t".into()];
        for (prefix, _) in probe_points::<D>(scene) {
            header.push(format!("{prefix}_p"));
            for c in &comps[..D] {
                header.push(format!("{prefix}_{c}"));
            }
            header.push(format!("{prefix}_rho"));
        }
        for p in &scene.probe {
            if let (Some(file), Some(col)) = (&p.reference, &p.reference_column) {
                let rows = read_reference(
                    &resolve(scene, file),
                    p.reference_time.as_deref().unwrap_or("t"),
                    col,
                    p.reference_sensor.as_deref(),
                    p.reference_time_scale.unwrap_or(1.0),
                    p.reference_value_scale.unwrap_or(1.0),
                )
                .map_err(|e| bad(format!("probe `{}`.reference", p.name), e.to_string()))?;
                let column = format!("{}_p", p.name);
                let mut w =
                    CsvWriter::create(out.join(format!("reference_{column}.csv")), &["t", &column])
                        .map_err(io_err)?;
                for (t, v) in rows {
                    w.write_row(&[t, v]).map_err(io_err)?;
                }
            }
        }
        let open = |name: &str, header: &[String]| -> SphResult<Option<CsvWriter>> {
            if header.len() < 2 {
                return Ok(None);
            }
            let h: Vec<&str> = header.iter().map(String::as_str).collect();
            csv(name, &h).map(Some)
        };
        let mut gauge_header = vec!["t".to_string()];
        gauge_header.extend(scene.gauge.iter().map(|g| g.name.clone()));
        let mut force_header = vec!["t".to_string()];
        for f in &scene.force {
            for c in ["fx", "fy", "fz"].iter().take(D) {
                force_header.push(format!("{}_{c}", f.name));
            }
            let moments: &[&str] = if D == 2 { &["mz"] } else { &["mx", "my", "mz"] };
            for c in moments {
                force_header.push(format!("{}_{c}", f.name));
            }
        }
        Ok(Self {
            probe_csv: open("probes.csv", &header)?,
            gauge_csv: open("gauges.csv", &gauge_header)?,
            force_csv: open("forces.csv", &force_header)?,
            interval: scene
                .output
                .probe_interval
                .unwrap_or(scene.output.observe_interval),
            next,
            row: Vec::new(),
        })
    }

    /// The time of the next sample (what a checkpoint keeps).
    pub(crate) fn next_sample(&self) -> f64 {
        self.next
    }

    /// Whether a sample is due at `t` (so that devices copy the particles back only then).
    pub(crate) fn due(&self, t: f64) -> bool {
        (self.probe_csv.is_some() || self.gauge_csv.is_some() || self.force_csv.is_some())
            && t >= self.next - 1e-12
    }

    /// Write the sample of time `t` of every probe, gauge and force, from the sums of
    /// [`ProbePoints::partials`] over every rank, a row to each file.
    pub(crate) fn write(&mut self, places: &ProbePoints<D>, sums: &[f64], t: f64) -> SphResult<()> {
        self.next += self.interval;
        let n = MlsMoments::<f64, D>::VALUES;
        let mut rest = sums;
        let mut take = |len: usize| {
            let (head, tail) = rest.split_at(len);
            rest = tail;
            head
        };
        self.row.clear();
        self.row.push(t);
        for _ in &places.points {
            match sample_of::<D>(take(2 * n + 1)) {
                Some(s) => {
                    self.row.push(s.p);
                    self.row.extend(s.vel.iter());
                    self.row.push(s.rho);
                }
                // no fluid: p = 0, v = 0, ρ = 0 (see the module documentation)
                None => self.row.extend(std::iter::repeat_n(0.0, D + 2)),
            }
        }
        if let Some(w) = &mut self.probe_csv {
            w.write_row(&self.row).map_err(io_err)?;
        }
        self.row.clear();
        self.row.push(t);
        for (line, bottom) in &places.gauges {
            let fractions = take(line.len());
            self.row.push(elevation(line, *bottom, |k| fractions[k]));
        }
        if let Some(w) = &mut self.gauge_csv {
            w.write_row(&self.row).map_err(io_err)?;
        }
        self.row.clear();
        self.row.push(t);
        for b in &places.bodies {
            let values = take(b.surface.len() * n);
            let (f, m) = pressure_force(&b.surface, &b.reference, |k| {
                pressure_of::<D>(&values[k * n..(k + 1) * n])
            });
            self.row.extend(f.iter());
            self.row.extend(m);
        }
        if let Some(w) = &mut self.force_csv {
            w.write_row(&self.row).map_err(io_err)?;
        }
        Ok(())
    }
}

/// The free-surface elevation on a gauge line (points bottom to top): the highest point where
/// the fluid fraction C crosses [`SURFACE_FRACTION`] from below, located by linear
/// interpolation between the two samples around the crossing; the top if C ≥ ½ there; the
/// bottom (no water) where C stays below ½ all along. `fraction(k)` is C at `line[k]`.
pub fn elevation<const D: usize>(
    line: &[Vector<f64, D>],
    bottom: f64,
    mut fraction: impl FnMut(usize) -> f64,
) -> f64 {
    let mut above: Option<(f64, f64)> = None;
    for (k, x) in line.iter().enumerate().rev() {
        let (z, c) = (x[D - 1], fraction(k));
        if c >= SURFACE_FRACTION {
            return match above {
                Some((za, ca)) => z + (za - z) * (c - SURFACE_FRACTION) / (c - ca),
                None => z,
            };
        }
        above = Some((z, c));
    }
    bottom
}

/// The pressure force F = −∮ p n dA and its moment M = ∮ (x − x_ref) × (−p n) dA about `x_ref`
/// by the quadrature of `surface`, `pressure(k)` the pressure at `surface[k]` (a point
/// without fluid in support, `None`, contributes 0). The moment has one component (z) in 2D,
/// three in 3D.
pub fn pressure_force<const D: usize>(
    surface: &[SurfacePoint<D>],
    x_ref: &Vector<f64, D>,
    mut pressure: impl FnMut(usize) -> Option<f64>,
) -> (Vector<f64, D>, Vec<f64>) {
    let mut f = Vector::<f64, D>::zeros();
    let mut m = [0.0; 3];
    for (k, s) in surface.iter().enumerate() {
        let Some(p) = pressure(k) else { continue };
        let df = s.normal * (-p * s.area);
        f += df;
        let r = s.x - x_ref;
        let (r3, f3) = (
            [r[0], r[1], if D > 2 { r[2] } else { 0.0 }],
            [df[0], df[1], if D > 2 { df[2] } else { 0.0 }],
        );
        m[0] += r3[1] * f3[2] - r3[2] * f3[1];
        m[1] += r3[2] * f3[0] - r3[0] * f3[2];
        m[2] += r3[0] * f3[1] - r3[1] * f3[0];
    }
    let m = if D == 2 { vec![m[2]] } else { m.to_vec() };
    (f, m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_surface_quadrature_is_exact() {
        let s = Shape::<2>::cuboid(
            Vector::<f64, 2>::new(0.1, 0.2),
            Vector::<f64, 2>::new(0.4, 0.35),
        )
        .unwrap();
        let pts = surface_points(&s, 0.02);
        let perim: f64 = pts.iter().map(|p| p.area).sum();
        assert!((perim - 2.0 * (0.3 + 0.15)).abs() < 1e-12);
        // ∮ n dA = 0 and, for p = ρ g (H − y), F_y = ρ g A (Archimedes) exactly for a linear
        // field and the midpoint rule
        let (f, m) = pressure_force(&pts, &Vector::<f64, 2>::new(0.25, 0.275), |k| {
            Some(1000.0 * 9.81 * (1.0 - pts[k].x[1]))
        });
        let buoy = 1000.0 * 9.81 * 0.3 * 0.15;
        assert!(
            f[0].abs() < 1e-9 && (f[1] - buoy).abs() < 1e-9 * buoy,
            "{f:?}"
        );
        assert!(m[0].abs() < 1e-9, "{m:?}");
    }

    #[test]
    fn band_quadrature_of_a_sphere() {
        let s = Shape::<3>::ball(Vector::<f64, 3>::new(0.5, 0.5, 0.5), 0.2).unwrap();
        let pts = surface_points(&s, 0.01);
        let area: f64 = pts.iter().map(|p| p.area).sum();
        let exact = 4.0 * std::f64::consts::PI * 0.04;
        // the hat-weighted band around a sphere sums on average to
        // ∫ 4π(R + d)² (1 − |d|/dp) dd / dp = 4πR² (1 + dp²/(6R²)), a bias of 0.04 % here; the
        // lattice adds a scatter of order (dp/R)² = 0.25 % (measured +0.37 %), so 1 % (the
        // sharp band of thickness dp was off by −2.4 %)
        assert!((area - exact).abs() < 0.01 * exact, "{area} vs {exact}");
        let (f, _) = pressure_force(&pts, &Vector::<f64, 3>::new(0.5, 0.5, 0.5), |k| {
            Some(1000.0 * 9.81 * (1.0 - pts[k].x[2]))
        });
        let buoy = 1000.0 * 9.81 * 4.0 / 3.0 * std::f64::consts::PI * 0.008;
        // the same quadrature error as the area's
        assert!((f[2] - buoy).abs() < 0.01 * buoy, "{f:?} vs {buoy}");
    }

    #[test]
    fn elevation_interpolates_the_half_crossing() {
        let line: Vec<Vector<f64, 2>> = (0..=10)
            .map(|k| Vector::<f64, 2>::new(0.0, 0.1 * k as f64))
            .collect();
        // C = 1 below 0.4, falling linearly to 0 at 0.6: the ½ level at 0.5
        let z = elevation(&line, 0.0, |k| ((0.6 - line[k][1]) / 0.2).clamp(0.0, 1.0));
        assert!((z - 0.5).abs() < 1e-12, "{z}");
        assert_eq!(elevation(&line, -1.0, |_| 0.0), -1.0);
        assert_eq!(elevation(&line, 0.0, |_| 1.0), 1.0);
    }
}
