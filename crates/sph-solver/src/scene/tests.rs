use super::parse::line_column;
use super::*;

fn err(text: &str, sets: &[&str]) -> String {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::parse(text, &sets).unwrap_err().to_string()
}

const DAM: &str = include_str!("../../../../scenes/dam_break_2d.toml");

/// The dam break as plain WCSPH on one layer of DBC: the validation rules below are written
/// against those models, whatever the scene's shipped defaults.
const WCSPH_DBC: [&str; 4] = [
    "scheme=wcsph",
    "physics.diffusion=none",
    "boundary=dbc",
    "tank.layers=1",
];

/// [`err`] on the dam break as [`WCSPH_DBC`], then `sets`.
fn dam_err(sets: &[&str]) -> String {
    let all: Vec<&str> = WCSPH_DBC.iter().chain(sets).copied().collect();
    err(DAM, &all)
}

/// The dam break as [`WCSPH_DBC`], then `sets`, parsed.
fn dam(sets: &[&str]) -> Result<Scene, SphError> {
    let all: Vec<String> = WCSPH_DBC
        .iter()
        .chain(sets)
        .map(|s| s.to_string())
        .collect();
    Scene::parse(DAM, &all)
}

const TGV: &str = include_str!("../../../../scenes/taylor_green_2d.toml");

/// The Taylor–Green scene with `sets`, parsed.
fn tgv(sets: &[&str]) -> Result<Scene, SphError> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::parse(TGV, &sets)
}

/// `physics.transport_velocity` is a typed word (an unknown one is an error naming the key
/// and listing the valid words), off by default; its background pressure defaults to
/// ρ0 c0² and the combinations without a meaning are errors naming the key.
#[test]
fn transport_velocity_is_a_word_and_its_conflicts_name_the_key() {
    let off = tgv(&[]).unwrap();
    assert_eq!(off.physics.transport_velocity, TransportVelocity::None);
    assert_eq!(off.background_pressure(), None);
    let unknown = err(TGV, &["physics.transport_velocity=tvf"]);
    assert!(
        unknown.contains("physics.transport_velocity")
            && unknown.contains("`none`")
            && unknown.contains("`adami`"),
        "{unknown}"
    );
    let (on, no_shift) = ("physics.transport_velocity=adami", "physics.shifting=0");
    // the scene's rale-sph is Eulerian: the transport velocity shifts it
    let shifted = "physics.transport=shifted";
    // ρ0 = 1, c0 = 20 in the scene: p_b = ρ0 c0² = 400 exactly
    assert_eq!(
        tgv(&[on, no_shift, shifted]).unwrap().background_pressure(),
        Some(400.0)
    );
    let set = tgv(&[on, no_shift, shifted, "physics.background_pressure=25"]).unwrap();
    assert_eq!(set.background_pressure(), Some(25.0));
    // the scene shifts (A = 10): the transport velocity replaces shifting
    assert!(err(TGV, &[on, shifted]).contains("physics.shifting"));
    for bad in [
        "physics.background_pressure=-1",
        "physics.background_pressure=0",
    ] {
        assert!(err(TGV, &[on, no_shift, shifted, bad]).contains("physics.background_pressure"));
    }
    assert!(err(TGV, &["physics.background_pressure=25"]).contains("physics.background_pressure"));
    let eulerian = err(
        TGV,
        &[
            on,
            no_shift,
            "scheme=rale-sph",
            "physics.transport=eulerian",
        ],
    );
    assert!(eulerian.contains("physics.transport"), "{eulerian}");
    // rale-sph's shifted transport takes its δv from the background pressure
    assert!(tgv(&[on, no_shift, "scheme=rale-sph", "physics.transport=shifted"]).is_ok());
    assert!(tgv(&[on, no_shift, "scheme=rsph", "physics.transport=lagrangian"]).is_ok());
}

/// The vortex ships Eulerian R-ALE-SPH, and `--set scheme=X` alone runs each Lagrangian scheme
/// with the scene's `[per_scheme.X]` set-up. Without those tables another scheme on it is
/// refused with the key to set and its value, and runs with that key set; the normalisation
/// is a word.
#[test]
fn another_scheme_on_the_eulerian_vortex_names_the_transport_to_set() {
    let shipped = tgv(&[]).unwrap();
    assert_eq!(shipped.physics.transport, Some(Transport::Eulerian));
    assert_eq!(
        shipped.physics.morris_normalisation,
        MorrisNormalisation::Lattice
    );
    for scheme in ["wcsph", "delta-sph", "rsph"] {
        let own = tgv(&[&format!("scheme={scheme}")]).unwrap();
        assert_eq!(own.physics.transport, Some(Transport::Lagrangian));
        assert_eq!(own.physics.pressure_offset, PressureOffset::LocalMean);
        let e = tgv(&[&format!("scheme={scheme}"), "per_scheme={}"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("physics.transport") && e.contains("\"lagrangian\""),
            "{e}"
        );
        let diffusion = match scheme {
            "delta-sph" => "physics.diffusion=molteni",
            _ => "physics.diffusion=none",
        };
        let sets = [
            &format!("scheme={scheme}"),
            "per_scheme={}",
            "physics.transport=lagrangian",
            diffusion,
        ];
        assert!(tgv(&sets).is_ok(), "{scheme}");
    }
    let e = tgv(&["physics.morris_normalisation=moment"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("physics.morris_normalisation") && e.contains("lattice"),
        "{e}"
    );
    // ν itself is the physical one; the Morris term applies ν/m, m = 0.963 (Wendland C2,
    // h = 1.3 dp, ε = 0.01: crates/sph-solver/tests/channels.rs's lattice sum)
    assert_eq!(shipped.physics.nu, 0.01);
    assert!(
        (shipped.morris_nu() - 0.01 / 0.9627).abs() < 1e-6,
        "{}",
        shipped.morris_nu()
    );
    let plain = tgv(&["physics.morris_normalisation=none"]).unwrap();
    assert_eq!(plain.morris_nu(), 0.01);
}

#[test]
fn builtins_parse() {
    for (name, text) in BUILTIN_SCENES {
        let s = Scene::parse(text, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&s.name, name);
    }
}

/// A `--set dp` that leaves a channel's plates a fractional number of layers is refused
/// with the box, the axis and the count (it used to run with the plates' face rows 1.5 dp
/// from the fluid: a 13 % profile error); a divisor of the plates' thickness runs, and so
/// does every built-in scene.
#[test]
fn wall_boxes_hold_whole_layers() {
    let channel = include_str!("../../../../scenes/poiseuille_2d.toml");
    let at = |dp: &str| Scene::parse(channel, &[format!("dp={dp}")]).unwrap();
    let e = at("4e-5").check_wall_layers().unwrap_err().to_string();
    assert!(
        e.contains("wall[0]") && e.contains("axis 1") && e.contains("2.500 spacings"),
        "{e}"
    );
    assert!(at("2.5e-5").check_wall_layers().is_ok());
    for (name, text) in BUILTIN_SCENES {
        let s = Scene::parse(text, &[]).unwrap();
        s.check_wall_layers()
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn bad_input_names_the_key() {
    assert!(dam_err(&["dp=0"]).contains("dp"));
    assert!(dam_err(&["dp=-0.1"]).contains("dp"));
    assert!(dam_err(&["kernel=wendland"]).contains("kernel"));
    assert!(dam_err(&["scheme=sph"]).contains("scheme"));
    assert!(dam_err(&["physics.alpah=0.1"]).contains("alpah"));
    assert!(dam_err(&["nonsense=1"]).contains("nonsense"));
    assert!(dam_err(&["observables.centreline=true"]).contains("centreline"));
    let d3 = include_str!("../../../../scenes/dam_break_3d.toml");
    assert!(err(d3, &["observables.centerline=true"]).contains("observables.centerline"));
    assert!(dam_err(&["=1"]).contains("--set"));
    assert!(dam_err(&["physics.viscosity=magic"]).contains("physics.viscosity"));
    let laminar = |eps: &str| {
        dam_err(&[
            "physics.viscosity=laminar",
            &format!("physics.morris_epsilon={eps}"),
        ])
    };
    assert!(laminar("-0.01").contains("physics.morris_epsilon"));
    assert!(laminar("nan").contains("physics.morris_epsilon"));
    assert!(dam_err(&["physics.riemann_eta=0"]).contains("physics.riemann_eta"));
    assert!(dam_err(&["physics.riemann_eta=nan"]).contains("physics.riemann_eta"));
    assert!(dam_err(&["physics.shifting_surface=tangential"]).contains("physics.shifting > 0"));
    // the shipped dam break is δ-SPH: plain WCSPH is one key away, and the error says which
    let e = err(DAM, &["per_scheme={}", "scheme=wcsph"]);
    assert!(e.contains("--set physics.diffusion=none"), "{e}");
    let sets = ["scheme=wcsph".to_string(), "physics.diffusion=none".into()];
    assert!(Scene::parse(DAM, &sets).is_ok());
    // and the other way round: δ-SPH on a WCSPH scene needs a diffusion, and the error names one
    assert!(dam_err(&["scheme=delta-sph"]).contains("--set physics.diffusion=fourtakas"));
    assert!(dam(&["scheme=delta-sph", "physics.diffusion=fourtakas"]).is_ok());
    let e = dam_err(&["physics.shifting_surface=normal"]);
    assert!(
        e.contains("physics.shifting_surface") && e.contains("tangential"),
        "{e}"
    );
    assert!(dam_err(&["physics.diffusion=molteni"]).contains("delta-sph"));
    assert!(dam_err(&["time.integrator=euler"]).contains("time.integrator"));
    assert!(dam_err(&["physics.gravity=[0.0, 0.0]"]).contains("physics.c0"));
    let rsph = ["scheme=rsph", "physics.viscosity=none"];
    assert!(dam_err(&rsph).contains("time.integrator"));
    assert!(dam_err(&["scheme=rsph", "time.integrator=symplectic"]).contains("physics.viscosity"));
    let ok = [rsph[0], rsph[1], "time.integrator=symplectic"];
    // the one-layer DBC floor cannot hold the Riemann schemes' mirrored wall states
    let thin = dam_err(&ok);
    assert!(
        thin.contains("tank.layers") && thin.contains("at least 3"),
        "{thin}"
    );
    let three = [ok[0], ok[1], ok[2], "tank.layers=3"];
    assert!(dam(&three).is_ok());
    // a wider support needs more: Wendland at h = 2 dp reaches 4 dp
    let wide = [
        ok[0],
        ok[1],
        ok[2],
        "tank.layers=3",
        "physics.h_over_dp=2.0",
    ];
    assert!(dam_err(&wide).contains("at least 4"));
    // mDBC's walls carry the fluid's state too
    let mdbc = dam_err(&["boundary=mdbc"]);
    assert!(
        mdbc.contains("tank.layers") && mdbc.contains("mdbc"),
        "{mdbc}"
    );
    assert!(dam(&["boundary=mdbc", "tank.layers=3"]).is_ok());
    assert!(dam_err(&["boundary=ghost"]).contains("boundary"));
    assert!(dam_err(&["physics.wall_velocity=slip"]).contains("physics.wall_velocity"));
    assert!(
        dam_err(&["physics.kernel_correction=renormalise"]).contains("physics.kernel_correction")
    );
    let missing = DAM.replace("t_end", "# t_end");
    assert!(
        err(&missing, &[]).contains("t_end"),
        "{}",
        err(&missing, &[])
    );
    // a fluid block outside the tank
    let outside = DAM.replace(
        "min = [0.0, 0.0]\nmax = [1.0, 2.0]",
        "min = [-1.0, 0.0]\nmax = [1.0, 2.0]",
    );
    assert_ne!(outside, DAM, "test edit must apply");
    assert!(err(&outside, &[]).contains("fluid[0]"));
}

/// Every model name is a typed key: an unknown word names the key and lists the valid
/// words (serde's message, with the key path from serde_path_to_error).
#[test]
fn unknown_model_names_name_the_key_and_list_the_words() {
    let tg = include_str!("../../../../scenes/taylor_green_2d.toml");
    let ch = include_str!("../../../../scenes/channel_inlet_outlet_2d.toml");
    for (text, set, key, words) in [
        (
            DAM,
            "scheme=sph",
            "scheme",
            &["wcsph", "delta-sph", "rsph", "rale-sph"][..],
        ),
        (
            DAM,
            "kernel=wendland",
            "kernel",
            &["wendland-c2", "cubic-spline"],
        ),
        (DAM, "boundary=ghost", "boundary", &["dbc", "mdbc"]),
        (DAM, "device=tpu", "device", &["cpu", "gpu"]),
        (DAM, "precision=f16", "precision", &["f32", "f64"]),
        (DAM, "physics.eos=cole", "physics.eos", &["tait", "linear"]),
        (
            DAM,
            "physics.viscosity=magic",
            "physics.viscosity",
            &["artificial", "laminar", "none"],
        ),
        (
            DAM,
            "physics.riemann=roe",
            "physics.riemann",
            &["low-dissipation", "linearised", "hllc", "centred"],
        ),
        (
            DAM,
            "physics.reconstruction=weno",
            "physics.reconstruction",
            &["first-order", "minmod", "van-leer"],
        ),
        (
            DAM,
            "physics.transport=ale",
            "physics.transport",
            &["lagrangian", "eulerian", "shifted"],
        ),
        (
            DAM,
            "physics.diffusion=ferrari",
            "physics.diffusion",
            &["none", "molteni", "fourtakas", "antuono"],
        ),
        (
            DAM,
            "physics.density=sum",
            "physics.density",
            &["continuity", "summation"],
        ),
        (
            DAM,
            "physics.wall_velocity=slip",
            "physics.wall_velocity",
            &["wall", "no-slip", "free-slip"],
        ),
        (
            DAM,
            "physics.kernel_correction=renormalise",
            "physics.kernel_correction",
            &["none", "shepard", "mls"],
        ),
        (
            DAM,
            "time.integrator=euler",
            "time.integrator",
            &["verlet", "symplectic", "predictor-corrector"],
        ),
        (
            tg,
            "initial.field=vortex",
            "initial.field",
            &["taylor-green"],
        ),
    ] {
        let e = err(text, &[set]);
        assert!(e.contains(&format!("`{key}`")), "{set}: {e}");
        for w in words {
            assert!(
                e.contains(&format!("`{w}`")),
                "{set}: `{w}` not listed in {e}"
            );
        }
    }
    // open-boundary rules: the key path reaches into the array
    let (head, inlet) = ch.split_once("[[inlet]]").unwrap();
    let bad_rule = format!(
        "{head}[[inlet]]{}",
        inlet.replacen("velocity = [", "velocity = \"upwind\" # [", 1)
    );
    assert_ne!(bad_rule, ch, "test edit must apply");
    let e = err(&bad_rule, &[]);
    assert!(
        e.contains("inlet[0].velocity")
            && e.contains("`zero-gradient`")
            && e.contains("`extrapolated`"),
        "{e}"
    );
    let bad_rule = ch.replacen("pressure = 0.0", "pressure = \"atmospheric\"", 1);
    assert_ne!(bad_rule, ch, "test edit must apply");
    let e = err(&bad_rule, &[]);
    assert!(
        e.contains("outlet[0].pressure") && e.contains("`hydrostatic`"),
        "{e}"
    );
}

/// The words written to summary.json are the scene words (the enums' serde names).
#[test]
fn words_are_the_scene_words() {
    use crate::models::word;
    assert_eq!(word(&WallVelocity::Prescribed), "wall");
    assert_eq!(word(&SchemeName::DeltaSph), "delta-sph");
    assert_eq!(word(&Integrator::PredictorCorrector), "predictor-corrector");
    assert_eq!(SchemeName::RaleSph.to_string(), "rale-sph");
    for k in KernelName::ALL {
        assert_eq!(word(&k), k.as_str());
    }
    for r in Reconstruction::ALL {
        assert_eq!(word(&r), r.name());
    }
    for t in Transport::ALL {
        let back: Transport = crate::models::from_word("physics.transport", &word(&t)).unwrap();
        assert_eq!(back, t);
    }
    let e = crate::models::from_word::<SchemeName>("--schemes", "isph")
        .unwrap_err()
        .to_string();
    assert!(e.contains("--schemes") && e.contains("`rale-sph`"), "{e}");
}

/// `--set scheme=rsph` on the dam break: one error that lists every key to change.
#[test]
fn riemann_scheme_error_lists_every_key_to_change() {
    let e = dam_err(&["scheme=rsph"]);
    for fix in [
        "time.integrator=symplectic",
        "physics.viscosity=none",
        "tank.layers=3",
    ] {
        assert!(e.contains(&format!("--set {fix}")), "{fix} missing: {e}");
    }
    let h = include_str!("../../../../scenes/hydrostatic_2d.toml");
    let e = err(h, &["scheme=rale-sph"]);
    assert!(e.contains("--set physics.diffusion=none"), "{e}");
    // following the advice gives a valid scene
    let sets = [
        "scheme=rsph",
        "time.integrator=symplectic",
        "physics.viscosity=none",
        "tank.layers=3",
    ];
    assert!(dam(&sets).is_ok());
}

/// A rank's share of a scene ([`crate::build_particle_share`]) is every `ranks`-th particle of
/// the whole scene, each with its place in the whole scene as its id and with every value the
/// whole scene gives it; the shares of all ranks together are the whole scene, once. Every
/// built-in scene (3D ones at twice their spacing), on 3 ranks.
#[test]
fn the_ranks_shares_are_the_whole_scene_once() {
    fn check<const D: usize>(name: &str, s: &Scene) {
        let whole = crate::setup::build_particles::<D>(s).unwrap();
        let first_fluid = (0..whole.len())
            .find(|&i| whole.kind[i] == sph_core::ParticleKind::Fluid)
            .unwrap();
        let ranks = 3;
        let mut seen = vec![false; whole.len()];
        for rank in 0..ranks {
            let share = crate::setup::build_particle_share::<D>(s, rank, ranks).unwrap();
            let p = &share.particles;
            assert_eq!(share.total, whole.len(), "{name}");
            assert_eq!(share.first_fluid_mass, whole.mass[first_fluid], "{name}");
            assert_eq!(p.len(), share.ids.len(), "{name}");
            assert_eq!(
                p.len(),
                (whole.len() + ranks - 1 - rank) / ranks,
                "{name}: rank {rank} holds its share"
            );
            for (k, &id) in share.ids.iter().enumerate() {
                let i = id as usize;
                assert_eq!(i % ranks, rank, "{name}: particle {i} on rank {rank}");
                assert!(!seen[i], "{name}: particle {i} twice");
                seen[i] = true;
                assert!(
                    p.pos[k] == whole.pos[i]
                        && p.vel[k] == whole.vel[i]
                        && p.rho[k] == whole.rho[i]
                        && p.mass[k] == whole.mass[i]
                        && p.kind[k] == whole.kind[i]
                        && p.normal[k] == whole.normal[i],
                    "{name}: particle {i} differs from the whole scene's"
                );
            }
        }
        assert!(seen.iter().all(|&s| s), "{name}: a particle on no rank");
    }
    for (name, text) in BUILTIN_SCENES {
        let s = Scene::parse(text, &[]).unwrap();
        if s.dimension == 2 {
            check::<2>(name, &s);
        } else {
            let coarse = Scene::parse(text, &[format!("dp={}", 2.0 * s.dp)]).unwrap();
            check::<3>(name, &coarse);
        }
    }
    let s = Scene::parse(BUILTIN_SCENES[0].1, &[]).unwrap();
    assert!(
        crate::setup::build_particle_share::<2>(&s, 3, 3).is_err(),
        "rank 3 of 3"
    );
}

/// The estimate counts exactly the particles `build_particles` makes (buffers before the
/// water level: at least as many).
#[test]
fn particle_estimate_matches_the_particles_built() {
    use sph_core::ParticleKind;
    for (name, text) in BUILTIN_SCENES {
        let s = Scene::parse(text, &[]).unwrap();
        let e = s.particle_estimate();
        let (f, w, b) = match s.dimension {
            2 => {
                let p = crate::setup::build_particles::<2>(&s).unwrap();
                (
                    p.count(ParticleKind::Fluid),
                    p.count(ParticleKind::Boundary),
                    p.count(ParticleKind::Buffer),
                )
            }
            _ => {
                let p = crate::setup::build_particles::<3>(&s).unwrap();
                (
                    p.count(ParticleKind::Fluid),
                    p.count(ParticleKind::Boundary),
                    p.count(ParticleKind::Buffer),
                )
            }
        };
        assert_eq!(e.fluid, f as f64, "{name}: fluid");
        assert_eq!(e.wall, w as f64, "{name}: wall");
        assert!(
            e.buffer >= b as f64 && e.buffer <= 2.0 * b as f64 + 1.0,
            "{name}: buffer {} vs {b}",
            e.buffer
        );
    }
}

/// A runaway dp is refused before anything is allocated, naming dp, the count, the memory
/// and the override.
#[test]
fn too_many_particles_are_refused_before_allocating() {
    let e = dam_err(&["dp=1e-7"]);
    assert!(e.contains("`dp`") && e.contains("dp = 0.0000001"), "{e}");
    assert!(
        e.contains("2.00e14 fluid + 1.10e8 wall)") && e.contains("PiB"),
        "{e}"
    );
    assert!(
        e.contains("--max-particles") && e.contains("max_particles"),
        "{e}"
    );
    // the limit is a scene key
    let e = dam_err(&["max_particles=1000"]);
    assert!(e.contains("limit is 1000"), "{e}");
    assert!(dam(&["max_particles=6000"]).is_ok());
}

/// A TOML syntax error names the source, line and column.
#[test]
fn toml_syntax_errors_name_file_line_and_column() {
    let text = "name = \"x\"\ndp = 0.1\nt_end = = 1.0\n";
    let e = Scene::parse_from(text, "scenes/x.toml", &[])
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("scenes/x.toml:3:9: TOML syntax error"), "{e}");
    assert_eq!(line_column("ab\ncdé\nf", 7), (2, 4));
    assert_eq!(line_column("ab\ncdé\nf", 8), (3, 1));
    let dir = std::env::temp_dir().join(format!("sph_scene_toml_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.toml");
    std::fs::write(&path, DAM.replacen("[physics]", "[physics", 1)).unwrap();
    let p = path.to_str().unwrap();
    let e = Scene::load(p, &[]).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{p}:")), "{e}");
    let line = DAM.lines().position(|l| l.starts_with("[physics")).unwrap() + 1;
    assert!(e.contains(&format!(":{line}:")), "line {line}: {e}");
}

#[test]
fn overrides_apply() {
    let s = Scene::parse(
        DAM,
        &[
            "dp=0.05".into(),
            "physics.alpha=0.1".into(),
            "scheme=delta-sph".into(),
            "physics.diffusion=fourtakas".into(),
        ],
    )
    .unwrap();
    assert_eq!(s.dp, 0.05);
    assert_eq!(s.physics.alpha, 0.1);
    assert_eq!(s.scheme, SchemeName::DeltaSph);
}

/// `--set name[i].key=value` reaches entry i of an array of tables (`[[fluid]]`,
/// `[[obstacle]]`, `[[probe]]`); an entry the scene does not have, or an index that is not a
/// number, is an error naming the key.
#[test]
fn overrides_reach_entries_of_arrays_of_tables() {
    let set = |v: &[&str]| -> Vec<String> { v.iter().map(|s| s.to_string()).collect() };
    let s = Scene::parse(DAM, &set(&["fluid[0].max=[0.5, 1.0]"])).unwrap();
    assert_eq!(s.fluid[0].max, Some(vec![0.5, 1.0]));
    let e = Scene::parse(DAM, &set(&["fluid[1].max=[0.5, 1.0]"]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("fluid[1].max") && e.contains("1 `fluid` entries"),
        "{e}"
    );
    let e = Scene::parse(DAM, &set(&["obstacle[0].layers=3"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("0 `obstacle` entries"), "{e}");
    let e = Scene::parse(DAM, &set(&["fluid[x].max=1"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("fluid[x]") && e.contains("not an index"), "{e}");
}

/// `--set scheme=X` on every built-in scene, for every scheme: the scene runs it, or the
/// error says `Run with --set K=V ...`, and running with exactly those settings passes (every
/// key that needs changing is named at once, obstacles' layers and the walls of open
/// boundaries included).
#[test]
fn every_refusal_of_a_scheme_names_settings_that_suffice() {
    for (name, _) in BUILTIN_SCENES {
        for scheme in ["wcsph", "delta-sph", "rsph", "rale-sph"] {
            let mut sets = vec![format!("scheme={scheme}")];
            let Err(e) = Scene::load(name, &sets) else {
                continue;
            };
            let e = e.to_string();
            let fix = e
                .split("Run with ")
                .nth(1)
                .and_then(|f| f.split(" (or set").next())
                .unwrap_or_else(|| panic!("{name}, {scheme}: no settings in `{e}`"));
            sets.extend(
                fix.split("--set")
                    .map(str::trim)
                    .filter(|s| !s.is_empty())
                    .map(String::from),
            );
            Scene::load(name, &sets).unwrap_or_else(|e| panic!("{name}, {sets:?}: {e}"));
        }
    }
    // the building's Riemann tables: 4 layers on the tank and on the building, summed
    // densities for R-SPH (its continuity density diverged there: docs/stability.md)
    let rsph = Scene::load("dam_break_building_3d", &["scheme=rsph".into()]).unwrap();
    assert_eq!(rsph.physics.density, DensityMode::Summation);
    assert_eq!((rsph.tank.unwrap().layers, rsph.obstacle[0].layers), (4, 4));
    // the Riemann schemes on DBC walls beside open boundaries diverge (docs/stability.md)
    let e = Scene::load("channel_inlet_outlet_2d", &["scheme=rsph".into()]).unwrap_err();
    assert!(e.to_string().contains("--set boundary=mdbc"), "{e}");
}

/// `[per_scheme.<scheme>]` settings apply when the scene runs that scheme (and only then), over
/// the scene's own values; a `--set` of the same key wins; a table that names no scheme, or
/// whose keys do not read, is an error naming it even when the run uses another scheme; a bad
/// value of the scene's own keys names that key alone.
#[test]
fn per_scheme_settings_apply_to_their_scheme_and_yield_to_set() {
    let text = r#"
name = "t"
dimension = 2
dp = 0.1
t_end = 0.1
scheme = "delta-sph"
kernel = "wendland-c2"
boundary = "dbc"
[physics]
gravity = [0.0, 0.0]
h_over_dp = 1.3
c0 = 10.0
diffusion = "molteni"
[domain]
min = [0.0, 0.0]
max = [1.0, 1.0]
periodic = [true, true]
[[fluid]]
min = [0.0, 0.0]
max = [1.0, 1.0]
[per_scheme.wcsph.physics]
h_over_dp = 2.0
pressure_offset = "local-mean"
diffusion = "none"
"#;
    let parse = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scene::parse(text, &sets)
    };
    let own = parse(&[]).unwrap();
    assert_eq!(own.physics.h_over_dp, 1.3);
    assert_eq!(own.physics.pressure_offset, PressureOffset::None);
    let wcsph = parse(&["scheme=wcsph"]).unwrap();
    assert_eq!(wcsph.physics.h_over_dp, 2.0);
    assert_eq!(wcsph.physics.pressure_offset, PressureOffset::LocalMean);
    let set = parse(&["scheme=wcsph", "physics.h_over_dp=1.5"]).unwrap();
    assert_eq!(set.physics.h_over_dp, 1.5);
    assert_eq!(set.physics.pressure_offset, PressureOffset::LocalMean);
    let bad_scheme = text.replace("[per_scheme.wcsph.physics]", "[per_scheme.wcsp.physics]");
    let e = Scene::parse(&bad_scheme, &[]).unwrap_err().to_string();
    assert!(e.contains("per_scheme.wcsp"), "{e}");
    let bad_key = text.replace("h_over_dp = 2.0", "h_over_dq = 2.0");
    let e = Scene::parse(&bad_key, &[]).unwrap_err().to_string();
    assert!(
        e.contains("per_scheme.wcsph") && e.contains("h_over_dq"),
        "{e}"
    );
    let e = Scene::parse(&bad_key, &["scheme=wcsph".to_string()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("h_over_dq"), "{e}");
    // a bad value of the scene's own keys is the key's error, not a table's
    let e = parse(&["physics.pressure_offset=mean"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("physics.pressure_offset") && !e.contains("per_scheme"),
        "{e}"
    );
}

/// `SolverParams::default()` is what a scene without `[time]` and `[physics]` keys runs with
/// (gravity and the sound speed aside, which a scene must give): one definition of the
/// defaults, the scene module's.
#[test]
fn solver_params_default_is_the_scene_default() {
    let text = r#"
name = "defaults"
scheme = "wcsph"
kernel = "wendland-c2"
boundary = "dbc"
dimension = 2
dp = 0.1
t_end = 0.1

[physics]
gravity = [0.0, 0.0]
c0 = 10.0

[[fluid]]
min = [0.0, 0.0]
max = [0.5, 0.5]

[tank]
min = [0.0, 0.0]
max = [1.0, 1.0]
"#;
    let scene = Scene::parse(text, &[]).unwrap();
    let particles = crate::setup::build_particles::<2>(&scene).unwrap();
    let from_scene = crate::setup::solver_inputs(&scene, particles)
        .unwrap()
        .params;
    let default = crate::SolverParams::<f64, 2>::default();
    assert_eq!(format!("{from_scene:?}"), format!("{default:?}"));
}
