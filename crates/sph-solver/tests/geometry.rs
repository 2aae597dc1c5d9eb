//! Scene geometry beyond boxes: a box given as a shape, fluid shapes, obstacles with their wall
//! normals, formulas for the initial fields and their errors, meshes from STL files, and a 2D
//! dam break against a circular cylinder with mDBC walls.

use sph_core::{ParticleKind, Vector};
use sph_io::RunStatus;
use sph_solver::{build_particles, run_scene_inspect, Inspector, RunOptions, Scene};

const TANK: &str = r#"
name = "t"
dimension = 2
dp = 0.02
t_end = 0.1
scheme = "delta-sph"
kernel = "wendland-c2"
boundary = "mdbc"
[physics]
diffusion = "fourtakas"
[tank]
min = [0.0, 0.0]
max = [1.0, 0.6]
layers = 3
"#;

fn scene(extra: &str) -> Result<Scene, String> {
    Scene::parse(&format!("{TANK}{extra}"), &[]).map_err(|e| e.to_string())
}

#[test]
fn a_box_as_a_shape_gives_the_old_box() {
    let old =
        scene("[[fluid]]\nmin = [0.1, 0.0]\nmax = [0.5, 0.37]\nvelocity = [0.5, 0]\n").unwrap();
    let new = scene(
        "[[fluid]]\nshape = \"box\"\nmin = [0.1, 0.0]\nmax = [0.5, 0.37]\nvelocity = [\"0.5\", \"0\"]\n",
    )
    .unwrap();
    let (a, b) = (
        build_particles::<2>(&old).unwrap(),
        build_particles::<2>(&new).unwrap(),
    );
    assert_eq!(a.pos, b.pos);
    assert_eq!(a.vel, b.vel);
    assert_eq!(a.rho, b.rho);
    assert_eq!(a.normal, b.normal);
    assert_eq!(a.count(ParticleKind::Fluid), 20 * 18);
}

#[test]
fn circle_fluid_with_formulas_and_hydrostatic_top() {
    let s = scene(
        r#"
[constants]
U = 0.5
[[fluid]]
shape = "circle"
center = [0.5, 0.3]
radius = 0.2
velocity = ["U * (y - 0.3)", "-U * (x - 0.5)"]
[[fluid]]
shape = "polygon"
vertices = [[0.0, 0.0], [0.2, 0.0], [0.0, 0.2]]
density = "1000 + x"
"#,
    )
    .unwrap();
    let p = build_particles::<2>(&s).unwrap();
    let n = p.count(ParticleKind::Fluid);
    let circle: Vec<usize> = (0..n)
        .filter(|&i| (p.pos[i] - Vector::<f64, 2>::new(0.5, 0.3)).norm() < 0.2)
        .collect();
    // the lattice fill against π r² within the bound of sph-geometry's tests: S √2 dp
    let area = circle.len() as f64 * 0.02f64.powi(2);
    let pi_r2 = std::f64::consts::PI * 0.04;
    assert!((area - pi_r2).abs() <= 2.0 * std::f64::consts::PI * 0.2 * 2f64.sqrt() * 0.02);
    // hydrostatic density from the top of the built fluid: the highest particle + dp/2
    let top = circle.iter().map(|&i| p.pos[i].y).fold(f64::MIN, f64::max) + 0.01;
    let high = circle
        .iter()
        .copied()
        .max_by(|&a, &b| p.pos[a].y.total_cmp(&p.pos[b].y))
        .unwrap();
    let low = circle
        .iter()
        .copied()
        .min_by(|&a, &b| p.pos[a].y.total_cmp(&p.pos[b].y))
        .unwrap();
    assert!(
        p.rho[low] > p.rho[high] && p.rho[high] > 1000.0,
        "{} {}",
        p.rho[low],
        p.rho[high]
    );
    assert!((top - 0.5).abs() < 0.02, "{top}");
    for &i in &circle {
        let x = p.pos[i];
        assert!((p.vel[i].x - 0.5 * (x.y - 0.3)).abs() < 1e-12);
        assert!((p.vel[i].y + 0.5 * (x.x - 0.5)).abs() < 1e-12);
    }
    // the triangle's density formula
    for i in (0..n).filter(|&i| p.pos[i].x + p.pos[i].y < 0.2) {
        assert!((p.rho[i] - (1000.0 + p.pos[i].x)).abs() < 1e-9);
    }
}

#[test]
fn formula_errors_name_the_key_and_the_position() {
    let f = |v: &str| {
        scene(&format!("[constants]\nU = 1.0\n[[fluid]]\nmin = [0.0, 0.0]\nmax = [0.4, 0.4]\nvelocity = [{v}]\n")).unwrap_err()
    };
    let e = f(r#""U * sin(", 0"#);
    assert!(
        e.contains("fluid[0].velocity[0]") && e.contains("position 9"),
        "{e}"
    );
    let e = f(r#"0, "U * * 2""#);
    assert!(
        e.contains("fluid[0].velocity[1]") && e.contains("position 5"),
        "{e}"
    );
    let e = f(r#"0, "2 * V + y""#);
    assert!(
        e.contains("fluid[0].velocity[1]") && e.contains("unknown name `V` at position 5"),
        "{e}"
    );
    let e = f(r#"0, "foo(x)""#);
    assert!(e.contains("function `foo` at position 1"), "{e}");
    let e =
        scene("[[fluid]]\nmin = [0.0, 0.0]\nmax = [0.4, 0.4]\npressure = \"1 +\"\n").unwrap_err();
    assert!(
        e.contains("fluid[0].pressure") && e.contains("position 4"),
        "{e}"
    );
    let e =
        scene("[constants]\nx = 1.0\n[[fluid]]\nmin = [0.0, 0.0]\nmax = [0.4, 0.4]\n").unwrap_err();
    assert!(e.contains("constants.x"), "{e}");
}

#[test]
fn shape_key_errors_name_the_key() {
    let e = scene("[[fluid]]\nshape = \"circle\"\ncenter = [0.5, 0.3]\n").unwrap_err();
    assert!(
        e.contains("fluid[0].radius") && e.contains("needs `radius`"),
        "{e}"
    );
    let e = scene(
        "[[fluid]]\nshape = \"circle\"\ncenter = [0.5, 0.3]\nradius = 0.1\nmin = [0.0, 0.0]\n",
    )
    .unwrap_err();
    assert!(
        e.contains("fluid[0].min") && e.contains("not a key of shape = \"circle\""),
        "{e}"
    );
    let e =
        scene("[[fluid]]\nshape = \"sphere\"\ncenter = [0.5, 0.3]\nradius = 0.1\n").unwrap_err();
    assert!(
        e.contains("fluid[0].shape") && e.contains("3D shape"),
        "{e}"
    );
    let e =
        scene("[[fluid]]\nshape = \"circle\"\ncenter = [0.5, 0.3]\nradius = 0.5\n").unwrap_err();
    assert!(
        e.contains("fluid[0]") && e.contains("outside the tank"),
        "{e}"
    );
    let e = scene("[[fluid]]\nmin = [0.0, 0.0]\nmax = [0.4, 0.4]\n[[obstacle]]\nshape = \"circle\"\ncenter = [0.6, 0.1]\nradius = 0.05\nlayers = 1\n").unwrap_err();
    assert!(
        e.contains("obstacle[0].layers") && e.contains("mdbc"),
        "{e}"
    );
    let e = scene("[[fluid]]\nmin = [0.0, 0.0]\nmax = [0.4, 0.4]\n[[obstacle]]\nshape = \"circle\"\ncenter = [0.6, 0.1]\nradius = 0.05\nlayers = 3\nsides = \"inside\"\n").unwrap_err();
    assert!(e.contains("obstacle[0]") && e.contains("sides"), "{e}");
}

/// The built-in dam break against a cylinder: the obstacle's wall particles lie inside the
/// circle within 3 dp, their normals point out of it with the length of the distance to the
/// surface, no fluid particle lies inside the circle or within dp/2 of a wall particle; and
/// the estimate counts exactly the particles built.
#[test]
fn obstacle_walls_and_their_normals() {
    let s = Scene::load("dam_break_cylinder_2d", &["dp=0.02".into()]).unwrap();
    let p = build_particles::<2>(&s).unwrap();
    let c = Vector::<f64, 2>::new(0.7, 0.1);
    let r = 0.06;
    let n = p.len();
    let mut on_obstacle = 0;
    for i in 0..n {
        let d = (p.pos[i] - c).norm();
        match p.kind[i] {
            ParticleKind::Boundary if d <= r => {
                on_obstacle += 1;
                let nv = p.normal[i];
                assert!(
                    (nv.norm() - (r - d)).abs() < 1e-12,
                    "{i}: |n| {} vs {}",
                    nv.norm(),
                    r - d
                );
                assert!(nv.dot(&(p.pos[i] - c)) >= 0.0, "{i}: normal points inward");
                assert!(r - d <= 3.0 * s.dp);
            }
            ParticleKind::Fluid => assert!(d > r, "fluid particle {i} inside the cylinder"),
            _ => {}
        }
    }
    // the shell: the lattice points of the annulus r − 3dp ≤ |x − c| ≤ r, about its area / dp²
    let annulus = std::f64::consts::PI * (r * r - (r - 3.0 * s.dp).powi(2)) / s.dp.powi(2);
    assert!(
        (on_obstacle as f64 - annulus).abs() < 0.5 * annulus,
        "{on_obstacle} vs {annulus}"
    );
    let e = s.particle_estimate();
    assert_eq!(e.fluid, p.count(ParticleKind::Fluid) as f64);
    assert_eq!(e.wall, p.count(ParticleKind::Boundary) as f64);
    // fluid around the obstacle: none inside it, none closer than dp to a wall particle
    let s = scene(
        "[[fluid]]\nmin = [0.0, 0.0]\nmax = [1.0, 0.4]\n[[obstacle]]\nshape = \"circle\"\n\
         center = [0.5, 0.2]\nradius = 0.1\nlayers = 3\n",
    )
    .unwrap();
    let p = build_particles::<2>(&s).unwrap();
    let c = Vector::<f64, 2>::new(0.5, 0.2);
    let fluid: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid)
        .collect();
    assert!(fluid.iter().all(|&i| (p.pos[i] - c).norm() > 0.1));
    let walls: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Boundary && (p.pos[i] - c).norm() <= 0.1)
        .collect();
    for &i in &fluid {
        for &j in &walls {
            assert!(
                (p.pos[i] - p.pos[j]).norm() > 0.02 * (1.0 - 1e-9),
                "{i} {j}"
            );
        }
    }
    // the fluid lost the lattice points of the disc, about π r² / dp²
    let lost = 50.0 * 20.0 - fluid.len() as f64;
    let disc = std::f64::consts::PI * 0.01 / 0.02f64.powi(2);
    assert!((lost - disc).abs() <= 2.0 * std::f64::consts::PI * 0.1 * 2f64.sqrt() / 0.02);
    assert_eq!(s.particle_estimate().fluid, fluid.len() as f64);
    // an absurd dp is refused before anything is built, naming dp
    let e = Scene::load("dam_break_cylinder_2d", &["dp=1e-6".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`dp`"), "{e}");
}

#[test]
fn stl_meshes_from_scene_files() {
    let dir = crate::fresh_dir("geom_stl");
    std::fs::create_dir_all(&dir).unwrap();
    // the unit cube, outward, scaled to 0.2 m and placed at (0.3, 0.3, 0); and without its
    // last face
    write_unit_cube(&dir.join("cube.stl"), 12);
    write_unit_cube(&dir.join("open.stl"), 11);
    let text = |file: &str, shift: &str| {
        format!(
            r#"
name = "m"
dimension = 3
dp = 0.05
t_end = 0.1
scheme = "wcsph"
kernel = "wendland-c2"
boundary = "dbc"
[tank]
min = [0.0, 0.0, 0.0]
max = [0.8, 0.8, 0.6]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.8, 0.8, 0.3]
[[obstacle]]
shape = "mesh"
file = "{file}"
scale = 0.2
translate = {shift}
"#
        )
    };
    let path = dir.join("s.toml");
    std::fs::write(&path, text("cube.stl", "[0.3, 0.3, 0.0]")).unwrap();
    let s = Scene::load(path.to_str().unwrap(), &[]).unwrap();
    let p = build_particles::<3>(&s).unwrap();
    // the cube [0.3, 0.5]² × [0, 0.2] holds 4 × 4 × 4 lattice points: the fluid loses all of
    // them, and the one-layer shell (0.05 deep) takes all but the 8 central ones, 0.075 deep
    assert_eq!(p.count(ParticleKind::Fluid), 16 * 16 * 6 - 64);
    let obst = (0..p.len())
        .filter(|&i| {
            p.kind[i] == ParticleKind::Boundary
                && p.pos[i]
                    .iter()
                    .zip([0.3, 0.3, 0.0])
                    .all(|(x, lo)| *x > lo && *x < lo + 0.2)
        })
        .count();
    assert_eq!(obst, 64 - 8, "the 8 points 0.075 deep lie beyond one layer");
    // errors name the key, the file and the face
    std::fs::write(&path, text("open.stl", "[0.3, 0.3, 0.0]")).unwrap();
    let e = Scene::load(path.to_str().unwrap(), &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("obstacle[0].file")
            && e.contains("open.stl")
            && e.contains("not closed")
            && e.contains("face "),
        "{e}"
    );
    std::fs::write(&path, text("cube.stl", "[0.7, 0.3, 0.0]")).unwrap();
    let e = Scene::load(path.to_str().unwrap(), &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cube.stl") && e.contains("face ") && e.contains("outside the tank"),
        "{e}"
    );
    std::fs::write(&path, text("missing.stl", "[0.3, 0.3, 0.0]")).unwrap();
    let e = Scene::load(path.to_str().unwrap(), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.stl"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A short dam break hits the cylinder (mDBC walls, δ-SPH): a few hundred steps without
/// diverging, and the fluid stays out of the obstacle.
#[test]
fn dam_break_hits_the_cylinder() {
    let dir = crate::fresh_dir("geom_cyl");
    let s = Scene::load(
        "dam_break_cylinder_2d",
        &[
            "dp=0.02".into(),
            "t_end=0.25".into(),
            "output.frame_interval=0".into(),
        ],
    )
    .unwrap();
    let c = Vector::<f64, 2>::new(0.7, 0.1);
    let mut inside = usize::MAX;
    let mut front = 0.0;
    let mut check = |p: &sph_core::Particles<f64, 2>| {
        let fluid = (0..p.len()).filter(|&i| p.kind[i] == ParticleKind::Fluid);
        inside = fluid
            .clone()
            .filter(|&i| (p.pos[i] - c).norm() < 0.06 - 0.5 * 0.02)
            .count();
        front = fluid.map(|i| p.pos[i].x).fold(0.0, f64::max);
    };
    let sum = run_scene_inspect(&s, RunOptions::new(&dir), Inspector::Two(&mut check)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(sum.status, RunStatus::Completed, "{:?}", sum.error);
    assert!(sum.steps >= 300, "{} steps", sum.steps);
    println!("{} steps, front at {front}", sum.steps);
    assert!(front > 0.66, "the front reached the cylinder: {front}");
    assert_eq!(inside, 0, "fluid particles inside the cylinder");
}

/// The first `faces` of the 12 outward triangles of the unit cube, as a binary STL file.
fn write_unit_cube(path: &std::path::Path, faces: usize) {
    let v = |i: usize| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32];
    let all = [
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let tris: Vec<_> = all[..faces]
        .iter()
        .map(|f| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0; 3]),
            vertices: f.map(|i| stl_io::Vertex::new(v(i))),
        })
        .collect();
    let mut f = std::fs::File::create(path).unwrap();
    stl_io::write_stl(&mut f, tris.iter()).unwrap();
}

/// Issue 17, end to end: a 3D dam break onto a cube obstacle (mDBC, δ-SPH), once with the
/// obstacle as a box shape and once as a cube mesh read from an STL file made here. The two
/// samplings are the same lattice points with the same wall normals, the cube's edges and
/// corners included (the tie rule: a point as far from several faces takes their bisector), so
/// the two runs are the same flow: the probe on the cube's face reads the same series. The
/// force on the cube comes from two quadratures (the box's midpoint rule, the mesh's band
/// rule), so it is compared by its impact sample only; its peaks (50.8 N, 52.2 N measured)
/// are printed, not asserted, as no theory bounds their difference.
#[test]
fn an_stl_obstacle_gives_the_signals_of_the_same_box() {
    let dir = crate::fresh_dir("geom_stl_run");
    std::fs::create_dir_all(&dir).unwrap();
    write_unit_cube(&dir.join("cube.stl"), 12);
    let scene_text = |obstacle: &str| {
        format!(
            r#"
name = "stl_run"
dimension = 3
dp = 0.03125
t_end = 0.2
scheme = "delta-sph"
kernel = "wendland-c2"
boundary = "mdbc"
[physics]
gravity = [0.0, 0.0, -9.81]
diffusion = "fourtakas"
[output]
frame_interval = 0
probe_interval = 0.005
[tank]
min = [0.0, 0.0, 0.0]
max = [0.5, 0.25, 0.3125]
layers = 3
[[fluid]]
min = [0.3125, 0.0, 0.0]
max = [0.5, 0.25, 0.1875]
[[obstacle]]
layers = 3
{obstacle}
[[force]]
name = "cube"
obstacle = 0
[[probe]]
name = "face"
point = [0.255, 0.125, 0.03]
"#
        )
    };
    let run = |name: &str, obstacle: &str| {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, scene_text(obstacle)).unwrap();
        let scene = Scene::load(path.to_str().unwrap(), &[]).unwrap();
        let p = build_particles::<3>(&scene).unwrap();
        let out = dir.join(name);
        let s = sph_solver::run_scene(&scene, RunOptions::new(&out)).unwrap();
        assert_eq!(s.status, RunStatus::Completed, "{name}: {:?}", s.error);
        let forces = sph_io::read_csv(out.join("forces.csv")).unwrap();
        let probes = sph_io::read_csv(out.join("probes.csv")).unwrap();
        (p, forces, probes)
    };
    let (p_box, f_box, pr_box) = run(
        "box",
        "min = [0.125, 0.0625, 0.0]\nmax = [0.25, 0.1875, 0.125]",
    );
    let (p_mesh, f_mesh, pr_mesh) = run(
        "mesh",
        "shape = \"mesh\"\nfile = \"cube.stl\"\nscale = 0.125\ntranslate = [0.125, 0.0625, 0.0]",
    );
    // the samplings: the same particles and positions, exactly (dp = 1/32 and every face lies
    // on a multiple of dp, between lattice points, so no point is on a surface; the cube's
    // corners, 0 and 1 in f32 scaled by 1/8 and shifted, are exact binary numbers), and the
    // same wall normals (the vector to the nearest surface point), to round-off, also where
    // that point is not unique: a shell particle as far from two or three faces takes their
    // bisector in both (the tie rule of sph-geometry; before it the box took the first axis's
    // face and the mesh the face its tree met first, and 20 normals differed)
    assert_eq!(p_box.len(), p_mesh.len());
    let mut bisectors = 0;
    for i in 0..p_box.len() {
        assert_eq!(p_box.kind[i], p_mesh.kind[i], "particle {i}");
        assert_eq!(p_box.pos[i], p_mesh.pos[i], "particle {i}");
        let (nb, nm) = (p_box.normal[i], p_mesh.normal[i]);
        assert!(
            (nb - nm).norm() <= 1e-12,
            "particle {i}: normal {nb:?} (box) against {nm:?} (mesh)"
        );
        if nb.iter().filter(|c| c.abs() > 1e-12).count() > 1 {
            bisectors += 1;
        }
    }
    assert!(bisectors > 0, "no shell particle took a bisector");
    // the signals: the water reaches the cube (x = 0.25) after about 0.1 s, so the force must
    // have risen from zero; until it touches the cube the two runs are the same flow, so the
    // impact (the first sample at half the peak) comes at the same sample in both, for the
    // force on the cube and for the probe on its face
    let t = f_box.column("t").unwrap();
    let signal = |name: &str, a: &[f64], b: &[f64]| {
        assert_eq!(a.len(), b.len(), "{name}");
        let peak = |s: &[f64]| s.iter().fold(0.0f64, |m, f| m.max(f.abs()));
        let impact = |s: &[f64]| s.iter().position(|f| f.abs() >= 0.5 * peak(s)).unwrap();
        let (ka, kb) = (impact(a), impact(b));
        let diff = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{name}: impact t = {} s (box) and {} s (mesh), peaks {:.4e} and {:.4e}, largest difference {diff:.3e}",
            t[ka],
            t[kb],
            peak(a),
            peak(b)
        );
        assert!(t[ka] > 0.05, "{name}: impact at t = {} s", t[ka]);
        assert!(
            ka.abs_diff(kb) <= 1,
            "{name}: impact at t = {} s against {} s",
            t[ka],
            t[kb]
        );
        peak(a)
    };
    let fx = signal(
        "force Fx",
        &f_box.column("cube_fx").unwrap(),
        &f_mesh.column("cube_fx").unwrap(),
    );
    assert!(fx > 1.0, "the surge never reached the cube: |Fx| ≤ {fx} N");
    signal(
        "face p",
        &pr_box.column("face_p").unwrap(),
        &pr_mesh.column("face_p").unwrap(),
    );
    // the same particles, normals and pair sums: the face probe's series agree to round-off
    // (measured: bit for bit)
    let (pb, pm) = (
        pr_box.column("face_p").unwrap(),
        pr_mesh.column("face_p").unwrap(),
    );
    let scale = pb.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    for (k, (a, b)) in pb.iter().zip(&pm).enumerate() {
        assert!(
            (a - b).abs() <= 1e-9 * scale,
            "face p at t = {}: {a} (box) against {b} (mesh)",
            t[k]
        );
    }
    eprintln!(
        "stl obstacle: {} particles, {bisectors} bisector normals",
        p_box.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
