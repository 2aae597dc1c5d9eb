//! Scene geometry beyond boxes: fluid regions and obstacles given as shapes (`sph_geometry`),
//! and initial fields given as formulas (`meval`).
//!
//! ```toml
//! [constants]               # names usable in every formula (besides x, y, z, t, pi, e)
//! U = 0.5
//!
//! [[fluid]]                 # shape = "box" (the default) keeps min/max, as before
//! shape = "circle"
//! center = [0.5, 0.5]
//! radius = 0.2
//! velocity = ["U * sin(pi * y)", 0.0]   # numbers or formulas in x, y, z, t (= 0)
//! pressure = "1000 * 9.81 * (0.7 - y)"  # or density = "…"; overrides hydrostatic_init
//!
//! [[obstacle]]              # removed from the fluid; a wall shell of `layers` layers
//! shape = "circle"
//! center = [1.2, 0.15]
//! radius = 0.1
//! layers = 3
//! side = "inside"           # inside the surface (a solid body; default) or "outside" (a container)
//! ```

use super::Scene;
use crate::models::word;
use serde::{Deserialize, Serialize};
use sph_core::{SphError, SphResult, Vector};
use sph_geometry::{Lattice, Shape, Side, TriMesh, WallPoint};
use std::collections::{BTreeMap, HashMap, HashSet};

/// The shape of a `[[fluid]]` or `[[obstacle]]` entry (scene key `shape`), with the keys each
/// takes.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeName {
    /// The axis-aligned box `min`, `max` (the default; on the lattice anchored at `min`).
    #[default]
    Box,
    /// 2D: `center`, `radius`.
    Circle,
    /// 3D: `center`, `radius`.
    Sphere,
    /// 3D: `base` (centre of one end), `axis` (any non-zero vector), `radius`, `length`.
    Cylinder,
    /// 2D: `vertices` (a simple polygon, either orientation).
    Polygon,
    /// 3D: `file` (an STL file, binary or ASCII; relative to the scene file), optional `scale`
    /// (about the origin, default 1) and `translate` (after scaling, default 0).
    Mesh,
}

/// The side of an obstacle's surface its wall shell lies on (scene key `side`).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum SideName {
    /// Inside the closed surface: a solid body in the fluid (the default).
    #[default]
    Inside,
    /// Outside the closed surface: a container holding the fluid (a cylindrical tank).
    Outside,
}

/// A value that is a number or a formula in x, y, z, t and the scene's `[constants]`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Formula {
    /// A number.
    Number(f64),
    /// A formula (`meval` syntax: + − * / ^ %, sin, cos, tan, exp, ln, sqrt, abs, min, max,
    /// floor, ceil, …, and pi, e).
    Text(String),
}

/// The geometric keys of a shape entry (every shape's keys; those of other shapes must be
/// absent, which [`ShapeKeys::shape`] checks, naming the key).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ShapeKeys {
    /// Which shape (default `box`).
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
    /// Cylinder: axis direction (any length).
    pub axis: Option<Vec<f64>>,
    /// Cylinder: length along the axis.
    pub length: Option<f64>,
    /// Polygon: vertices `[[x, y], …]`.
    pub vertices: Option<Vec<[f64; 2]>>,
    /// Mesh: STL file.
    pub file: Option<String>,
    /// Mesh: scale factor.
    pub scale: Option<f64>,
    /// Mesh: translation.
    pub translate: Option<Vec<f64>>,
}

/// A `[[fluid]]` entry: a shape filled on the lattice of spacing dp, with its initial fields.
/// The old form `min`, `max`, `velocity` is `shape = "box"`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    /// Which shape (default `box`).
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
    /// Initial velocity: one number or formula per component (default zero).
    pub velocity: Option<Vec<Formula>>,
    /// Initial pressure (Pa, gauge; turned into density by the equation of state): a number or
    /// a formula. Replaces the hydrostatic initialisation for this entry.
    pub pressure: Option<Formula>,
    /// Initial density (kg/m³), a number or a formula; exclusive with `pressure`.
    pub density: Option<Formula>,
}

/// An `[[obstacle]]` entry: a closed shape whose wall shell of `layers` layers on `side` of its
/// surface is sampled on the lattice, with the geometric wall normal (the vector to the nearest
/// surface point) of every wall particle; fluid on that side of the surface, or within dp/2 of
/// a wall particle, is removed.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Which shape (default `box`).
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
    /// Wall layers (default 1; mDBC and the Riemann schemes need the kernel support, as for
    /// `tank.layers`).
    #[serde(default = "super::one")]
    pub layers: usize,
    /// `inside` (default: a solid body) or `outside` (a container).
    #[serde(default)]
    pub side: SideName,
}

macro_rules! shape_keys {
    ($s:expr) => {
        ShapeKeys {
            shape: $s.shape,
            min: $s.min.clone(),
            max: $s.max.clone(),
            center: $s.center.clone(),
            radius: $s.radius,
            base: $s.base.clone(),
            axis: $s.axis.clone(),
            length: $s.length,
            vertices: $s.vertices.clone(),
            file: $s.file.clone(),
            scale: $s.scale,
            translate: $s.translate.clone(),
        }
    };
}

impl FluidSpec {
    /// The shape keys.
    pub fn keys(&self) -> ShapeKeys {
        shape_keys!(self)
    }
    /// A box entry (the old form).
    pub fn boxed(min: Vec<f64>, max: Vec<f64>) -> Self {
        Self {
            min: Some(min),
            max: Some(max),
            ..Self::default()
        }
    }
    /// `min`, `max` of a box entry.
    pub fn box_corners(&self) -> Option<(&[f64], &[f64])> {
        match (self.shape, &self.min, &self.max) {
            (ShapeName::Box, Some(a), Some(b)) => Some((a, b)),
            _ => None,
        }
    }
}

impl ObstacleSpec {
    /// The shape keys.
    pub fn keys(&self) -> ShapeKeys {
        shape_keys!(self)
    }
    /// The side of the surface the wall lies on.
    pub fn side(&self) -> Side {
        match self.side {
            SideName::Inside => Side::Inside,
            SideName::Outside => Side::Outside,
        }
    }
}

fn bad(key: &str, reason: impl Into<String>) -> SphError {
    SphError::invalid(key, reason)
}

fn vec_n<const D: usize>(key: &str, v: &[f64]) -> SphResult<Vector<f64, D>> {
    if v.len() != D {
        return Err(bad(key, format!("needs {D} components, got {}", v.len())));
    }
    Ok(Vector::<f64, D>::from_fn(|k, _| v[k]))
}

fn arr3(key: &str, v: &[f64]) -> SphResult<[f64; 3]> {
    if v.len() != 3 {
        return Err(bad(key, format!("needs 3 components, got {}", v.len())));
    }
    Ok([v[0], v[1], v[2]])
}

impl ShapeKeys {
    /// The keys present, by name.
    fn present(&self) -> Vec<&'static str> {
        let mut k = Vec::new();
        let mut add = |b: bool, n| {
            if b {
                k.push(n)
            }
        };
        add(self.min.is_some(), "min");
        add(self.max.is_some(), "max");
        add(self.center.is_some(), "center");
        add(self.radius.is_some(), "radius");
        add(self.base.is_some(), "base");
        add(self.axis.is_some(), "axis");
        add(self.length.is_some(), "length");
        add(self.vertices.is_some(), "vertices");
        add(self.file.is_some(), "file");
        add(self.scale.is_some(), "scale");
        add(self.translate.is_some(), "translate");
        k
    }

    /// The shape these keys describe, in D dimensions; `key` (`fluid[2]`) prefixes every error,
    /// `base_dir` resolves a relative mesh file. A key of another shape, a missing key or a bad
    /// value is an error naming the key.
    pub fn shape<const D: usize>(
        &self,
        key: &str,
        base_dir: Option<&std::path::Path>,
    ) -> SphResult<Shape<D>> {
        let (own, dims): (&[&str], &[usize]) = match self.shape {
            ShapeName::Box => (&["min", "max"], &[2, 3]),
            ShapeName::Circle => (&["center", "radius"], &[2]),
            ShapeName::Sphere => (&["center", "radius"], &[3]),
            ShapeName::Cylinder => (&["base", "axis", "radius", "length"], &[3]),
            ShapeName::Polygon => (&["vertices"], &[2]),
            ShapeName::Mesh => (&["file", "scale", "translate"], &[3]),
        };
        let name = word(&self.shape);
        if !dims.contains(&D) {
            return Err(bad(
                &format!("{key}.shape"),
                format!("`{name}` is a {}D shape, the scene is {D}D", dims[0]),
            ));
        }
        if let Some(k) = self.present().into_iter().find(|k| !own.contains(k)) {
            return Err(bad(
                &format!("{key}.{k}"),
                format!(
                    "is not a key of shape = \"{name}\" (its keys: {})",
                    own.join(", ")
                ),
            ));
        }
        let need = |k: &str, v: bool| {
            if v {
                Ok(())
            } else {
                Err(bad(
                    &format!("{key}.{k}"),
                    format!("shape = \"{name}\" needs `{k}`"),
                ))
            }
        };
        // the geometry crate names its argument; prefix the entry
        let wrap = |e: SphError| match e {
            SphError::InvalidParameter { name, reason } => bad(&format!("{key}.{name}"), reason),
            SphError::Other(m) => bad(key, m),
            e => e,
        };
        match self.shape {
            ShapeName::Box => {
                need("min", self.min.is_some())?;
                need("max", self.max.is_some())?;
                let lo = vec_n::<D>(&format!("{key}.min"), self.min.as_deref().unwrap_or(&[]))?;
                let hi = vec_n::<D>(&format!("{key}.max"), self.max.as_deref().unwrap_or(&[]))?;
                Shape::cuboid(lo, hi).map_err(wrap)
            }
            ShapeName::Circle | ShapeName::Sphere => {
                need("center", self.center.is_some())?;
                need("radius", self.radius.is_some())?;
                let c = vec_n::<D>(
                    &format!("{key}.center"),
                    self.center.as_deref().unwrap_or(&[]),
                )?;
                Shape::ball(c, self.radius.unwrap_or(0.0)).map_err(wrap)
            }
            ShapeName::Cylinder => {
                for k in own {
                    need(
                        k,
                        match *k {
                            "base" => self.base.is_some(),
                            "axis" => self.axis.is_some(),
                            "radius" => self.radius.is_some(),
                            _ => self.length.is_some(),
                        },
                    )?;
                }
                let b = arr3(&format!("{key}.base"), self.base.as_deref().unwrap_or(&[]))?;
                let a = arr3(&format!("{key}.axis"), self.axis.as_deref().unwrap_or(&[]))?;
                Shape::cylinder(b, a, self.radius.unwrap_or(0.0), self.length.unwrap_or(0.0))
                    .map_err(wrap)
            }
            ShapeName::Polygon => {
                need("vertices", self.vertices.is_some())?;
                Shape::polygon(self.vertices.as_deref().unwrap_or(&[])).map_err(wrap)
            }
            ShapeName::Mesh => {
                need("file", self.file.is_some())?;
                let file = self.file.as_deref().unwrap_or("");
                let path = match base_dir {
                    Some(d) if std::path::Path::new(file).is_relative() => d.join(file),
                    _ => std::path::PathBuf::from(file),
                };
                let t = match &self.translate {
                    Some(t) => arr3(&format!("{key}.translate"), t)?,
                    None => [0.0; 3],
                };
                let m = TriMesh::from_stl_file(&path, self.scale.unwrap_or(1.0), t)
                    .map_err(|e| bad(&format!("{key}.file"), e.to_string()))?;
                Shape::mesh(m).map_err(wrap)
            }
        }
    }
}

/// The names a formula may use besides the scene constants.
const COORDS: [&str; 4] = ["x", "y", "z", "t"];

/// A formula compiled against the scene constants: evaluate at a point (t = 0).
pub struct Compiled {
    f: Box<dyn Fn(f64, f64, f64) -> f64>,
}

impl Compiled {
    /// The value at x (coordinates beyond the scene's dimension are 0), t = 0.
    pub fn at(&self, x: &[f64]) -> f64 {
        let c = |k: usize| x.get(k).copied().unwrap_or(0.0);
        (self.f)(c(0), c(1), c(2))
    }
}

/// Character position (from 1) of byte offset `at` in `s`.
fn char_pos(s: &str, at: usize) -> usize {
    s.char_indices().take_while(|(i, _)| *i < at).count() + 1
}

/// Where the identifier `name` first stands alone in `s` (character position from 1).
fn ident_pos(s: &str, name: &str) -> usize {
    let is_id = |c: char| c.is_alphanumeric() || c == '_';
    let mut from = 0;
    while let Some(i) = s[from..].find(name) {
        let at = from + i;
        let before = s[..at].chars().next_back().is_none_or(|c| !is_id(c));
        let after = s[at + name.len()..]
            .chars()
            .next()
            .is_none_or(|c| !is_id(c));
        if before && after {
            return char_pos(s, at);
        }
        from = at + name.len();
    }
    1
}

/// Compile `f` (scene key `key`) against `constants`: a parse error or an unknown name is an
/// error naming the key and the character position in the formula.
pub fn compile(key: &str, f: &Formula, constants: &BTreeMap<String, f64>) -> SphResult<Compiled> {
    let mut ctx = meval::Context::new();
    for (k, v) in constants {
        ctx.var(k.clone(), *v);
    }
    let text = match f {
        Formula::Number(v) => {
            let v = *v;
            return Ok(Compiled {
                f: Box::new(move |_, _, _| v),
            });
        }
        Formula::Text(t) => t,
    };
    let expr: meval::Expr = text.parse().map_err(|e: meval::Error| {
        let (pos, what) = match &e {
            meval::Error::ParseError(meval::ParseError::UnexpectedToken(i)) => {
                (char_pos(text, *i), "unexpected character".to_string())
            }
            meval::Error::ParseError(meval::ParseError::MissingRParen(n)) => (
                text.chars().count() + 1,
                format!("missing {n} closing parenthesis(es)"),
            ),
            meval::Error::ParseError(meval::ParseError::MissingArgument) => (
                text.chars().count() + 1,
                "missing an operand at the end".to_string(),
            ),
            other => (1, other.to_string()),
        };
        bad(
            key,
            format!("cannot parse the formula `{text}` at position {pos}: {what}"),
        )
    })?;
    let mut probe = ctx.clone();
    for n in COORDS {
        probe.var(n, 0.0);
    }
    match expr.eval_with_context(probe) {
        Ok(_) => {}
        Err(meval::Error::UnknownVariable(n)) => {
            return Err(bad(
                key,
                format!(
                    "unknown name `{n}` at position {} in the formula `{text}` (names: x, y, z, \
                     t, pi, e and the keys of [constants])",
                    ident_pos(text, &n)
                ),
            ))
        }
        Err(meval::Error::Function(n, e)) => {
            return Err(bad(
                key,
                format!(
                    "function `{n}` at position {} in the formula `{text}`: {e}",
                    ident_pos(text, &n)
                ),
            ))
        }
        Err(e) => return Err(bad(key, format!("formula `{text}`: {e}"))),
    }
    ctx.var("t", 0.0);
    let f = expr
        .bind3_with_context(ctx, "x", "y", "z")
        .map_err(|e| bad(key, format!("formula `{text}`: {e}")))?;
    Ok(Compiled { f: Box::new(f) })
}

/// The particles of the scene's shapes, on one lattice.
pub struct SceneGeometry<const D: usize> {
    /// Fluid points and the `[[fluid]]` entry each came from (a share of them:
    /// [`Scene::geometry_share`], the k-th of which is fluid point `rank + k · ranks`).
    pub fluid: Vec<(usize, Vector<f64, D>)>,
    /// The fluid points of the whole scene.
    pub fluid_total: usize,
    /// The first fluid point of the whole scene and its entry.
    pub first_fluid: Option<(usize, Vector<f64, D>)>,
    /// The highest fluid point of the shapes other than boxes (−∞ without any).
    pub shape_top: f64,
    /// Wall particles of the obstacles (normal: the vector to the nearest surface point).
    pub walls: Vec<WallPoint<D>>,
}

impl Scene {
    /// The lattice of the shapes: spacing dp, cell faces through the lower corner of the
    /// domain (or of the tank's inner faces), the lattice of the tank walls.
    pub fn lattice<const D: usize>(&self) -> Lattice<D> {
        let origin = self
            .bounds()
            .map(|(lo, _)| Vector::<f64, D>::from_fn(|k, _| lo.get(k).copied().unwrap_or(0.0)))
            .unwrap_or_else(Vector::zeros);
        Lattice::new(origin, self.dp)
    }

    /// The shapes of the `[[fluid]]` entries (boxes included).
    pub fn fluid_shapes<const D: usize>(&self) -> SphResult<Vec<Shape<D>>> {
        let dir = self.base_dir.as_deref();
        self.fluid
            .iter()
            .enumerate()
            .map(|(n, f)| f.keys().shape::<D>(&format!("fluid[{n}]"), dir))
            .collect()
    }

    /// The shapes of the `[[obstacle]]` entries.
    pub fn obstacle_shapes<const D: usize>(&self) -> SphResult<Vec<Shape<D>>> {
        let dir = self.base_dir.as_deref();
        self.obstacle
            .iter()
            .enumerate()
            .map(|(n, o)| o.keys().shape::<D>(&format!("obstacle[{n}]"), dir))
            .collect()
    }

    /// Fluid and obstacle-wall points of the scene (tank walls, `[[wall]]` boxes and open
    /// boundaries aside): box fluids as `sph_boundary::lattice_box` places them (anchored at
    /// their `min`), other fluid shapes and the obstacle shells on [`Scene::lattice`]. Obstacle
    /// wall points outside the tank's inner faces (in its walls) or outside the domain are
    /// dropped, and so is a point an earlier obstacle took; fluid points on the wall side of an
    /// obstacle's surface or closer than dp/2 to one of its wall particles are removed.
    pub fn geometry<const D: usize>(&self) -> SphResult<SceneGeometry<D>> {
        self.geometry_share(0, 1)
    }

    /// [`geometry`](Self::geometry) with only every `ranks`-th fluid point, from the
    /// `rank`-th (a rank's share of a split run: `crate::build_particle_share`); the
    /// obstacles' walls whole. The fluid points are visited one by one and the others are not
    /// kept (`ranks = usize::MAX` counts them and keeps the first alone).
    pub fn geometry_share<const D: usize>(
        &self,
        rank: usize,
        ranks: usize,
    ) -> SphResult<SceneGeometry<D>> {
        let dp = self.dp;
        let lattice = self.lattice::<D>();
        let fluid_shapes = self.fluid_shapes::<D>()?;
        let obstacles = self.obstacle_shapes::<D>()?;
        let cell = |x: &Vector<f64, D>| -> [i64; D] {
            std::array::from_fn(|k| ((x[k] - lattice.origin[k]) / dp).floor() as i64)
        };
        let inner = |x: &Vector<f64, D>| -> bool {
            let eps = 1e-9 * dp;
            if let Some(t) = &self.tank {
                return (0..D)
                    .all(|k| x[k] > t.min[k] - eps && (k + 1 == D || x[k] < t.max[k] + eps));
            }
            match &self.domain {
                Some(d) => (0..D).all(|k| x[k] > d.min[k] - eps && x[k] < d.max[k] + eps),
                None => true,
            }
        };
        let mut walls: Vec<WallPoint<D>> = Vec::new();
        let mut taken: HashSet<[i64; D]> = HashSet::new();
        for (o, shape) in self.obstacle.iter().zip(&obstacles) {
            for w in lattice.shell(shape, o.layers, o.side()) {
                if inner(&w.x) && taken.insert(cell(&w.x)) {
                    walls.push(w);
                }
            }
        }
        let mut grid: HashMap<[i64; D], Vec<Vector<f64, D>>> = HashMap::new();
        for w in &walls {
            grid.entry(cell(&w.x)).or_default().push(w.x);
        }
        let near_wall = |x: &Vector<f64, D>| -> bool {
            let c = cell(x);
            let n = 3usize.pow(D as u32);
            (0..n).any(|mut i| {
                let nb: [i64; D] = std::array::from_fn(|k| {
                    let o = (i % 3) as i64 - 1;
                    i /= 3;
                    c[k] + o
                });
                grid.get(&nb)
                    .is_some_and(|v| v.iter().any(|w| (w - x).norm() < 0.5 * dp))
            })
        };
        let mut g = SceneGeometry {
            fluid: Vec::new(),
            walls: Vec::new(),
            fluid_total: 0,
            first_fluid: None,
            shape_top: f64::NEG_INFINITY,
        };
        for (n, (spec, shape)) in self.fluid.iter().zip(&fluid_shapes).enumerate() {
            let mut visit = |x: Vector<f64, D>| {
                let blocked = self.obstacle.iter().zip(&obstacles).any(|(o, s)| {
                    let phi = s.signed_distance(&x);
                    match o.side() {
                        Side::Inside => phi <= 0.0,
                        Side::Outside => phi >= 0.0,
                    }
                });
                if blocked || (!walls.is_empty() && near_wall(&x)) {
                    return;
                }
                if g.fluid_total == 0 {
                    g.first_fluid = Some((n, x));
                }
                if spec.box_corners().is_none() {
                    g.shape_top = g.shape_top.max(x[D - 1]);
                }
                if g.fluid_total % ranks == rank {
                    g.fluid.push((n, x));
                }
                g.fluid_total += 1;
            };
            match spec.box_corners() {
                Some((lo, hi)) => sph_boundary::for_each_lattice_box(
                    Vector::<f64, D>::from_fn(|k, _| lo[k]),
                    Vector::<f64, D>::from_fn(|k, _| hi[k]),
                    dp,
                    &mut visit,
                ),
                None => lattice.for_each_inside(shape, &mut visit),
            }
        }
        g.walls = walls;
        Ok(g)
    }

    /// Check the shape entries: keys, values, formulas, meshes (closed, oriented, not
    /// degenerate) and that each shape lies in the tank (open at the top) or the domain,
    /// naming the key (and for a mesh the file and a face outside).
    pub(super) fn validate_shapes<const D: usize>(&self) -> SphResult<()> {
        for k in self.constants.keys() {
            if COORDS.contains(&k.as_str()) || k == "pi" || k == "e" {
                return Err(bad(
                    &format!("constants.{k}"),
                    "is a built-in name (x, y, z, t, pi, e) and cannot be a constant",
                ));
            }
        }
        let (lo, hi) = self.bounds().unwrap_or_default();
        let open_top = self.domain.is_none();
        // boxes are checked by `validate` as before; the other shapes here
        let dir = self.base_dir.as_deref();
        let mut fluid = Vec::new();
        for (n, f) in self.fluid.iter().enumerate() {
            if f.box_corners().is_none() {
                fluid.push((n, f.keys().shape::<D>(&format!("fluid[{n}]"), dir)?));
            }
        }
        let obstacles = self.obstacle_shapes::<D>()?;
        let named = fluid.iter().map(|(n, s)| (format!("fluid[{n}]"), s)).chain(
            obstacles
                .iter()
                .enumerate()
                .map(|(n, s)| (format!("obstacle[{n}]"), s)),
        );
        let eps = 1e-9 * self.dp;
        let outside = |x: &Vector<f64, D>| {
            (0..D).any(|k| x[k] < lo[k] - eps || (x[k] > hi[k] + eps && (k + 1 < D || !open_top)))
        };
        let what = if open_top { "tank" } else { "domain" };
        for (key, s) in named {
            if lo.len() != D || hi.len() != D {
                break;
            }
            if let Shape::Mesh(m) = s {
                for (f, face) in m.faces().iter().enumerate() {
                    if let Some(&v) = face
                        .iter()
                        .find(|&&v| outside(&Vector::<f64, D>::from_fn(|k, _| m.vertices()[v][k])))
                    {
                        return Err(bad(
                            &format!("{key}.file"),
                            format!(
                                "{}: face {f} (vertex {v} at {:?}) lies outside the {what} \
                                 {lo:?}–{hi:?}",
                                m.source(),
                                m.vertices()[v].as_slice()
                            ),
                        ));
                    }
                }
            }
            let (a, b) = s.bounds();
            if outside(&a) || outside(&b) {
                return Err(bad(
                    &key,
                    format!(
                        "the shape's extent {:?}–{:?} lies outside the {what} {lo:?}–{hi:?}",
                        a.as_slice(),
                        b.as_slice()
                    ),
                ));
            }
        }
        for (n, o) in self.obstacle.iter().enumerate() {
            if o.layers == 0 {
                return Err(bad(
                    &format!("obstacle[{n}].layers"),
                    "at least one wall layer",
                ));
            }
        }
        for (n, f) in self.fluid.iter().enumerate() {
            let key = format!("fluid[{n}]");
            if let Some(v) = &f.velocity {
                if v.len() != D {
                    return Err(bad(
                        &format!("{key}.velocity"),
                        format!("needs {D} components"),
                    ));
                }
                for (k, c) in v.iter().enumerate() {
                    compile(&format!("{key}.velocity[{k}]"), c, &self.constants)?;
                }
            }
            if f.pressure.is_some() && f.density.is_some() {
                return Err(bad(
                    &format!("{key}.density"),
                    "give either pressure or density, not both",
                ));
            }
            if let Some(p) = &f.pressure {
                compile(&format!("{key}.pressure"), p, &self.constants)?;
            }
            if let Some(p) = &f.density {
                compile(&format!("{key}.density"), p, &self.constants)?;
            }
        }
        Ok(())
    }

    /// The extent (min, max) of each fluid entry along every axis; a shape that does not build
    /// is skipped (validation reports it).
    pub fn fluid_extents(&self) -> Vec<(Vec<f64>, Vec<f64>)> {
        fn ext<const D: usize>(s: &Scene) -> Vec<(Vec<f64>, Vec<f64>)> {
            let dir = s.base_dir.as_deref();
            s.fluid
                .iter()
                .enumerate()
                .filter_map(|(n, f)| {
                    if let Some((a, b)) = f.box_corners() {
                        return Some((a.to_vec(), b.to_vec()));
                    }
                    let sh = f.keys().shape::<D>(&format!("fluid[{n}]"), dir).ok()?;
                    let (a, b) = sh.bounds();
                    Some((a.as_slice().to_vec(), b.as_slice().to_vec()))
                })
                .collect()
        }
        match self.dimension {
            3 => ext::<3>(self),
            _ => ext::<2>(self),
        }
    }
}
