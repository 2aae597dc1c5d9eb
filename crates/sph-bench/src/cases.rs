//! The validation cases, one run of a case ([`RunSpec`]) and its error against the reference.

use serde::{Deserialize, Serialize};
use sph_io::compare::{front_error, ghia_error, MARTIN_MOYCE_SHIFT};
use sph_io::{read_csv, read_csv_str, Summary};
use sph_kernels::{Kernel as _, KernelName};
use sph_solver::{BoundaryName, DiffusionName, Integrator, Scene, SchemeName, ViscosityName};
use std::f64::consts::PI;
use std::path::Path;

/// Martin & Moyce (1952), n² = 2: `T,Z` (front over column width against scaled time).
pub const MARTIN_MOYCE: &str =
    include_str!("../../../data/reference/martin_moyce_1952_n2_2_front.csv");
/// Morris et al. (1997) start-up Poiseuille series, `y_m` and one `u_t<time>s` column per time.
pub const MORRIS_POISEUILLE: &str =
    include_str!("../../../data/reference/morris_1997_poiseuille_series.csv");
/// The analytic decay of the 2D Taylor–Green vortex (`t`, `umax_ratio_Re<Re>`, `ke_ratio_Re<Re>`
/// for Re = 100 … 1e6).
pub const TGV_DECAY: &str = include_str!("../../../data/reference/tgv_2d_analytic_decay.csv");
/// Ghia, Ghia & Shin (1982) Table I: `y,u` on the vertical centre line of the cavity, Re = 100.
pub const GHIA_U: &str = include_str!("../../../data/reference/ghia_1982_re100_u.csv");
/// Ghia, Ghia & Shin (1982) Table II: `x,v` on the horizontal centre line, Re = 100.
pub const GHIA_V: &str = include_str!("../../../data/reference/ghia_1982_re100_v.csv");

/// Every scheme the sweep tries, with its density diffusion. A run the build cannot do (the
/// scene is rejected before the run) is recorded as `skipped`.
pub const SCHEMES: &[(SchemeName, DiffusionName)] = &[
    (SchemeName::Wcsph, DiffusionName::None),
    (SchemeName::DeltaSph, DiffusionName::Molteni),
    (SchemeName::DeltaSph, DiffusionName::Fourtakas),
    (SchemeName::DeltaSph, DiffusionName::Antuono),
    (SchemeName::Rsph, DiffusionName::None),
    (SchemeName::RaleSph, DiffusionName::None),
];

/// Boundary models of the sweep.
pub const BOUNDARIES: &[BoundaryName] = &[BoundaryName::Dbc, BoundaryName::Mdbc];

/// A validation case: a built-in scene, how its error is measured and what theory predicts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Case {
    /// 2D Taylor–Green vortex (`taylor_green_2d`): decay of the largest speed.
    TaylorGreen,
    /// 2D dam break (`dam_break_2d`): surge front against Martin & Moyce (1952).
    DamBreak,
    /// Start-up Poiseuille flow (`poiseuille_2d`): profiles against Morris et al. (1997).
    Poiseuille,
    /// Hydrostatic tank (`hydrostatic_2d`): bottom pressure and level (Adami et al. 2012).
    Hydrostatic,
    /// Lid-driven cavity at Re = 100 (`lid_driven_cavity_2d`): centre-line profiles against
    /// Ghia, Ghia & Shin (1982).
    Cavity,
}

impl Case {
    /// Every case, in report order.
    pub const ALL: [Case; 5] = [
        Case::TaylorGreen,
        Case::DamBreak,
        Case::Poiseuille,
        Case::Hydrostatic,
        Case::Cavity,
    ];

    /// Short name (`taylor_green`, `dam_break`, `poiseuille`, `hydrostatic`, `cavity`).
    pub fn name(self) -> &'static str {
        match self {
            Case::TaylorGreen => "taylor_green",
            Case::DamBreak => "dam_break",
            Case::Poiseuille => "poiseuille",
            Case::Hydrostatic => "hydrostatic",
            Case::Cavity => "cavity",
        }
    }

    /// Parse a short name; the error lists the valid ones.
    pub fn parse(name: &str) -> Result<Case, String> {
        Case::ALL
            .into_iter()
            .find(|c| c.name() == name.trim())
            .ok_or_else(|| {
                format!(
                    "unknown case `{name}`; expected {}",
                    Case::ALL.map(Case::name).join(", ")
                )
            })
    }

    /// The built-in scene it runs.
    pub fn scene(self) -> &'static str {
        match self {
            Case::TaylorGreen => "taylor_green_2d",
            Case::DamBreak => "dam_break_2d",
            Case::Poiseuille => "poiseuille_2d",
            Case::Hydrostatic => "hydrostatic_2d",
            Case::Cavity => "lid_driven_cavity_2d",
        }
    }

    /// What the `error` column holds.
    pub fn error_name(self) -> &'static str {
        match self {
            Case::TaylorGreen => {
                "L1 of the speed at t_end, Σ||v_i| − |v_e(x_i)|| / Σ|v_e| (decay.csv `l1`)"
            }
            Case::DamBreak => "mean |ΔZ| of the front vs Martin & Moyce at T − 0.175",
            Case::Poiseuille => "max over the profile times of max |Δu| / u_max",
            Case::Hydrostatic => "max over t ≥ 2 s of |p_bottom − ρ0 g H| / (ρ0 g H)",
            Case::Cavity => "max of the u and v RMS errors / U vs Ghia et al. (1982) at t_end",
        }
    }

    /// What the `secondary` column holds.
    pub fn secondary_name(self) -> &'static str {
        match self {
            Case::TaylorGreen => {
                "decay-rate error |b_fit/b − 1|, b_fit the least-squares slope of ln u_max(t)"
            }
            Case::DamBreak => "max |ΔZ|",
            Case::Poiseuille => "max |Δu| / u_max at t_end (steady state)",
            Case::Hydrostatic => "max level drift |level − H| / dp for t ≥ 2 s",
            Case::Cavity => "max |Δu|, |Δv| / U over Ghia's points",
        }
    }

    /// The order in dp that theory predicts for the error, and why (see docs/accuracy.md).
    pub fn expected_order(self) -> (f64, &'static str) {
        match self {
            Case::TaylorGreen => (
                2.0,
                "kernel smoothing error O(h²) with h ∝ dp; the discretisation error at fixed h/dx \
                 (Quinlan et al. 2006) and the O(Ma²) compressibility error do not shrink with dp, \
                 so the measured order falls below 2 once they dominate",
            ),
            Case::DamBreak => (
                0.0,
                "limited by the experiment: the front is resolved to O(dp) (first order) only until \
                 |ΔZ| reaches the scatter of the data (0.065 in Z between digitisations) and the \
                 gate-lift shift; beyond that no order is expected",
            ),
            Case::Poiseuille => (
                1.0,
                "DBC with the no-slip extrapolation places the no-slip plane within dp/4 of the \
                 wall surface: an O(dp/L) error that dominates the O(h²) Morris Laplacian",
            ),
            Case::Hydrostatic => (
                1.0,
                "DBC places the effective wall within one smoothing length of the wall particles: \
                 the bottom pressure is off by O(ρ0 g h), relative O(h/H) = O(dp)",
            ),
            Case::Cavity => (
                1.0,
                "the lid is shortened by 2 × (wall thickness) = O(dp) and DBC puts the no-slip \
                 plane within dp/4 of the wall surface: O(dp/L); the DBC wall densities drift \
                 where the near-wall flow points into a wall, which does not shrink with dp and \
                 caps the measured order (docs/accuracy.md)",
            ),
        }
    }

    /// What every run of the case gets, shipped or documented: no VTK frames, the dam break to
    /// 0.8 s as in its validation test (which covers every experimental point), the
    /// hydrostatic tank to 3 s (the sweep's measure).
    pub fn run_overrides(self) -> Vec<String> {
        let mut v = vec!["output.frame_interval=0".to_string()];
        match self {
            Case::DamBreak => v.push("t_end=0.8".into()),
            Case::Hydrostatic => v.push("t_end=3".into()),
            Case::TaylorGreen | Case::Poiseuille | Case::Cavity => {}
        }
        v
    }

    /// Scene overrides every documented run of the case gets: [`run_overrides`](Self::run_overrides),
    /// then the model sets of the documented sweep. The Taylor–Green vortex runs with the
    /// shifted transport and the plain Morris term, the hydrostatic tank without kernel
    /// correction, Poiseuille with Wendland C2 at h = 1.5 dp and Morris' ε = 0.01, and the
    /// cavity as δ-SPH (Molteni, shifting A = 2, Wendland C2 at h = 1.3 dp; R-ALE-SPH with the
    /// shifted transport) to t = 5. The shipped scenes
    /// are the [`Setup::Shipped`] runs, and tests/taylor_green.rs, tests/hydrostatic.rs,
    /// tests/channels.rs and tests/cavity.rs in sph-solver check them.
    pub fn base_overrides(self) -> Vec<String> {
        let mut v = self.run_overrides();
        match self {
            Case::DamBreak => {}
            Case::TaylorGreen => v.extend(
                // the documented sweep's vortex: R-ALE-SPH with the shifted transport and the
                // plain Morris term, the other schemes with the scene's shifting and without
                // its per-scheme set-ups (the scene ships the Eulerian transport with the
                // Morris term normalised by its lattice moment, c0 = 20 U and [per_scheme]
                // tables; the documented runs have c0 = 10 U)
                [
                    "physics.c0=10",
                    "physics.transport=shifted",
                    "physics.morris_normalisation=none",
                    "per_scheme={}",
                ]
                .map(String::from),
            ),
            Case::Hydrostatic => v.push("physics.kernel_correction=none".into()),
            Case::Poiseuille => v.extend(
                // the documented sweep's channel (the scene ships the quintic spline at h = dp
                // with ε = 0)
                [
                    "physics.morris_epsilon=0.01",
                    "physics.h_over_dp=1.5",
                    "kernel=wendland-c2",
                ]
                .map(String::from),
            ),
            Case::Cavity => {
                // the δ-SPH cavity the sweep was documented with, the plain Morris term, to
                // t = 5; the transport per scheme, through per-scheme tables (a `--set` would
                // win over them): δ-SPH moves with the fluid (`scheme_overrides` then moves the
                // other Lagrangian schemes too), R-ALE-SPH takes the shifted transport (the
                // scene ships R-ALE-SPH on a fixed lattice with MUSCL states and the normalised
                // Morris term to t = 10, and [per_scheme] tables for the Lagrangian schemes)
                v.extend(
                    [
                        "t_end=5",
                        "per_scheme={}",
                        "per_scheme.delta-sph.physics.transport=lagrangian",
                        "per_scheme.rale-sph.physics.transport=shifted",
                        "physics.morris_normalisation=none",
                        "scheme=delta-sph",
                        "physics.diffusion=molteni",
                        "physics.density=continuity",
                        "physics.transport_velocity=none",
                        "physics.shifting=2",
                        "physics.h_over_dp=1.3",
                        "kernel=wendland-c2",
                    ]
                    .map(String::from),
                );
            }
        }
        v
    }
}

/// The model set of a run of the sweep (`sph-bench accuracy --setups`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Setup {
    /// The documented sweep's models ([`Case::base_overrides`]) with the run's scheme, kernel,
    /// h/dx and boundary model.
    #[default]
    Documented,
    /// The built-in scene as it ships, every model its own (its best validated set-up), at the
    /// run's dp and end time ([`Case::run_overrides`]): the shipped defaults as points on the
    /// Pareto plots. The run's scheme, kernel, h/dx and boundary are the scene's.
    Shipped,
}

/// One run: a case at one point of the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// The case.
    pub case: Case,
    /// Scheme (`wcsph`, `delta-sph`, `rsph`, `rale-sph`; serialised as the scene word).
    pub scheme: SchemeName,
    /// Density diffusion (`none` except for `delta-sph`).
    pub diffusion: DiffusionName,
    /// Kernel.
    pub kernel: KernelName,
    /// h / dp (`physics.h_over_dp`).
    pub h_over_dp: f64,
    /// Initial particle spacing (m).
    pub dp: f64,
    /// Boundary model.
    pub boundary: BoundaryName,
    /// End time, if not the case's default.
    pub t_end: Option<f64>,
    /// The model set (documented sweep or shipped scene).
    #[serde(default)]
    pub setup: Setup,
    /// Model options: scene settings (`key=value`, as `--set` takes them) applied last, on top
    /// of the set-up's models and the run's axes (`sph-bench accuracy --option`); empty for the
    /// set-up as it is.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub options: Vec<String>,
}

impl RunSpec {
    /// The `--set` overrides of this run on top of the case's scene (geometry that depends on
    /// the support radius is adjusted afterwards by [`scene`](Self::scene)).
    pub fn overrides(&self, base: &Scene) -> Vec<String> {
        let mut v = self.base_overrides();
        v.push(format!("dp={}", self.dp));
        if let Some(t) = self.t_end {
            v.push(format!("t_end={t}"));
        }
        if self.setup == Setup::Shipped {
            // the scene's own models, for its scheme or the one it has settings for
            if self.scheme != base.scheme {
                v.push(format!("scheme={}", self.scheme));
            }
            v.extend(self.options.iter().cloned());
            return v;
        }
        v.push(format!("kernel={}", self.kernel));
        v.push(format!("physics.h_over_dp={}", self.h_over_dp));
        v.push(format!("boundary={}", self.boundary));
        v.extend(scheme_overrides(self.scheme, self.diffusion, base));
        if let Some(t) = &base.tank {
            // walls across this run's kernel support, for every scheme alike
            let need = support_layers(self.kernel.support(), self.h_over_dp);
            v.push(format!("tank.layers={}", t.layers.max(need)));
        }
        v.extend(self.options.iter().cloned());
        v
    }

    /// The scene of this run: the case's scene with the overrides, wall layers covering the
    /// kernel support (⌈κ h/dp⌉ layers, at least the scene's), validated. An unknown or
    /// unavailable model (a scheme not in this build) is an error naming the key.
    pub fn scene(&self) -> Result<Scene, String> {
        let base =
            Scene::load(self.case.scene(), &self.base_overrides()).map_err(|e| e.to_string())?;
        let mut scene =
            Scene::load(self.case.scene(), &self.overrides(&base)).map_err(|e| e.to_string())?;
        let kappa = self.kernel.support();
        let layers = support_layers(kappa, self.h_over_dp);
        if self.case == Case::Poiseuille {
            // plates of `layers` rows below y = 0 and above y = L, and the box around them
            let (l, dp) = (1.0e-3, self.dp);
            let thick = layers.max(3) as f64 * dp;
            if scene.wall.len() == 2 {
                scene.wall[0].min[1] = -thick;
                scene.wall[1].max[1] = l + thick;
            }
            if let Some(d) = scene.domain.as_mut() {
                d.min[1] = -thick;
                d.max[1] = l + thick;
            }
        }
        if self.case == Case::Cavity {
            // walls of `layers` rows all round, the lid over the whole top on mDBC and a
            // support radius clear of the side walls on DBC (`cavity_walls`), and the box
            // around them
            scene.rebuild_cavity_walls(layers.max(3));
        }
        scene.validate().map_err(|e| e.to_string())?;
        Ok(scene)
    }

    /// The overrides of the case under this run's setup, before the run's own.
    fn base_overrides(&self) -> Vec<String> {
        match self.setup {
            Setup::Documented => self.case.base_overrides(),
            Setup::Shipped => self.case.run_overrides(),
        }
    }

    /// The shipped scene of `case` at `dp` ([`Setup::Shipped`]), with its own scheme, kernel,
    /// h/dx and boundary model, then the same scene with each scheme it has settings for
    /// (`[per_scheme.<scheme>]`, what `--set scheme=X` runs); empty if the scene does not load.
    pub fn shipped(case: Case, dp: f64, t_end: Option<f64>) -> Vec<Self> {
        let Ok(own) = Scene::load(case.scene(), &case.run_overrides()) else {
            return Vec::new();
        };
        let mut scenes = vec![own.clone()];
        for scheme in &own.per_scheme {
            let mut sets = case.run_overrides();
            sets.push(format!("scheme={scheme}"));
            scenes.extend(Scene::load(case.scene(), &sets).ok());
        }
        scenes
            .into_iter()
            .map(|s| Self {
                case,
                scheme: s.scheme,
                diffusion: s.physics.diffusion,
                kernel: s.kernel,
                h_over_dp: s.physics.h_over_dp,
                dp,
                boundary: s.boundary,
                t_end,
                setup: Setup::Shipped,
                options: Vec::new(),
            })
            .collect()
    }

    /// A short label of the model choice (everything but dp).
    pub fn model_label(&self) -> String {
        let label = format!(
            "{} {} h/dx={} {}",
            scheme_label(self.scheme, self.diffusion),
            self.kernel,
            self.h_over_dp,
            self.boundary
        );
        let label = match self.setup {
            Setup::Documented => label,
            Setup::Shipped => format!("shipped: {label}"),
        };
        if self.options.is_empty() {
            label
        } else {
            format!("{label} + {}", self.options.join(" "))
        }
    }

    /// A file-system-safe identifier of the run.
    pub fn id(&self) -> String {
        format!(
            "{}_{}_{}_{}_h{}_dp{:.3e}_{}",
            self.case.name(),
            self.scheme,
            self.diffusion,
            self.kernel,
            self.h_over_dp,
            self.dp,
            self.boundary
        )
        .replace(['.', '+'], "p")
            + match self.setup {
                Setup::Documented => "",
                Setup::Shipped => "_shipped",
            }
            + &options_id(&self.options)
    }
}

/// The part of a run's identifier that names its model options: empty without options, else
/// `_opt_` and the settings with every character but letters and digits as `_`; past
/// [`OPTIONS_ID_CHARS`] characters, their start and the FNV-1a hash of the whole, so that the
/// run's directory name stays short and distinct.
fn options_id(options: &[String]) -> String {
    if options.is_empty() {
        return String::new();
    }
    let joined = options.join(" ");
    let text: String = joined
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if text.len() <= OPTIONS_ID_CHARS {
        return format!("_opt_{text}");
    }
    let hash = joined.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("_opt_{}_{hash:016x}", &text[..OPTIONS_ID_CHARS - 17])
}

/// The longest options part of a run identifier ([`options_id`]), in characters.
const OPTIONS_ID_CHARS: usize = 64;

/// Wall layers of spacing dp that cover the kernel support κ h: ⌈κ h/dp⌉, at least one.
pub fn support_layers(kappa: f64, h_over_dp: f64) -> usize {
    (kappa * h_over_dp - 1e-9).ceil().max(1.0) as usize
}

/// `wcsph`, `delta-sph/molteni`, …: the scheme with its diffusion where it has one.
pub fn scheme_label(scheme: SchemeName, diffusion: DiffusionName) -> String {
    match diffusion {
        DiffusionName::None => scheme.to_string(),
        DiffusionName::Molteni | DiffusionName::Fourtakas | DiffusionName::Antuono => {
            format!("{scheme}/{diffusion}")
        }
    }
}

/// Overrides that make `scheme` valid on a scene written for another one: the schemes other
/// than R-ALE-SPH move with the fluid (`physics.transport = "lagrangian"` where `base` names a
/// transport), WCSPH has no diffusion, δ-SPH takes `diffusion`, and the Riemann schemes (R-SPH, R-ALE-SPH) take their
/// dissipation from the Riemann solver (artificial viscosity becomes none), need a
/// two-stage integrator (Verlet becomes symplectic) and tank walls across the kernel support of
/// `base`'s kernel and h/dp ([`support_layers`]). Their states are first-order in every case,
/// as in the documented sweep, whatever reconstruction a scene ships (the Taylor–Green scene's
/// van Leer states are measured in docs/accuracy.md, "Shipped defaults").
pub fn scheme_overrides(scheme: SchemeName, diffusion: DiffusionName, base: &Scene) -> Vec<String> {
    let mut v = vec![format!("scheme={scheme}")];
    if scheme != SchemeName::RaleSph && base.physics.transport.is_some() {
        // only rale-sph has a transport velocity of its own
        v.push("physics.transport=lagrangian".into());
    }
    match scheme {
        SchemeName::DeltaSph => v.push(format!("physics.diffusion={diffusion}")),
        SchemeName::Rsph | SchemeName::RaleSph => {
            v.push("physics.diffusion=none".into());
            v.push("physics.reconstruction=first-order".into());
            match base.physics.viscosity {
                ViscosityName::Artificial => v.push("physics.viscosity=none".into()),
                ViscosityName::Laminar | ViscosityName::None => {}
            }
            match base.time.integrator {
                Integrator::Verlet => v.push("time.integrator=symplectic".into()),
                Integrator::Symplectic | Integrator::PredictorCorrector => {}
            }
            if let Some(t) = &base.tank {
                let need = support_layers(base.kernel.support(), base.physics.h_over_dp);
                if t.layers < need {
                    v.push(format!("tank.layers={need}"));
                }
            }
        }
        SchemeName::Wcsph => v.push("physics.diffusion=none".into()),
    }
    v
}

/// The error of a completed run against its reference: `(error, secondary)` as described by
/// [`Case::error_name`] and [`Case::secondary_name`].
pub fn measure(
    case: Case,
    scene: &Scene,
    dir: &Path,
    summary: &Summary,
) -> Result<(f64, f64), String> {
    let e = |e: sph_io::IoError| e.to_string();
    let col = |t: &sph_io::Table, name: &str| {
        t.column(name)
            .ok_or_else(|| format!("output has no column `{name}`"))
    };
    match case {
        Case::TaylorGreen => {
            // issue 16's two measures, as PySPH's Taylor–Green example reports them: the
            // field error at t_end, and the decay rate of u_max over the run (the largest
            // relative u_max error, this column before 25 Dec 2026, follows the fastest
            // particle, which the Lagrangian schemes' start-up transient throws ahead of the
            // field: docs/accuracy.md)
            let t = read_csv(dir.join("decay.csv")).map_err(e)?;
            let (time, vmax) = (col(&t, "t")?, col(&t, "max_speed")?);
            let l1 = *col(&t, "l1")?.last().ok_or("empty decay.csv")?;
            let u0 = scene.initial.as_ref().map_or(1.0, |i| i.u0);
            let (lo, hi) = scene.bounds().ok_or("no domain")?;
            let l = hi[0] - lo[0];
            let re = u0 * l / scene.physics.nu;
            // ln u_max against τ = t U / L: exact slope ln(u_max(τ = 1)/U) = −8π²/Re
            let (tau, ln_u): (Vec<f64>, Vec<f64>) = time
                .iter()
                .zip(&vmax)
                .map(|(&t, &v)| (t * u0 / l, v.ln()))
                .unzip();
            let n = tau.len() as f64;
            let (mt, mu) = (tau.iter().sum::<f64>() / n, ln_u.iter().sum::<f64>() / n);
            let sxx: f64 = tau.iter().map(|t| (t - mt) * (t - mt)).sum();
            let sxy: f64 = tau
                .iter()
                .zip(&ln_u)
                .map(|(t, u)| (t - mt) * (u - mu))
                .sum();
            if !(sxx > 0.0) {
                return Err("decay.csv needs two times for the decay rate".into());
            }
            let rate_error = (sxy / sxx / tgv_umax_ratio(1.0, re).ln() - 1.0).abs();
            Ok((max_finite(&[l1])?, max_finite(&[rate_error])?))
        }
        Case::DamBreak => {
            let a = summary.extra_f64("column_width").ok_or("no column_width")?;
            let g = summary.extra_f64("gravity").ok_or("no gravity")?;
            let front = read_csv(dir.join("front.csv")).map_err(e)?;
            let reference = read_csv_str(MARTIN_MOYCE).map_err(e)?;
            let f = front_error(&front, &reference, a, g, MARTIN_MOYCE_SHIFT).map_err(e)?;
            Ok((f.mean, f.max))
        }
        Case::Poiseuille => {
            let prof = read_csv(dir.join("profile.csv")).map_err(e)?;
            let (t, y, u) = (col(&prof, "t")?, col(&prof, "y")?, col(&prof, "u")?);
            let u_max = POISEUILLE_F * POISEUILLE_L.powi(2) / (8.0 * POISEUILLE_NU);
            let mut per_time = Vec::new();
            for target in POISEUILLE_TIMES.iter().copied().chain([scene.t_end]) {
                let t0 = t
                    .iter()
                    .copied()
                    .find(|&x| x >= target - 1e-12)
                    .ok_or_else(|| format!("no profile at t = {target}"))?;
                let err = (0..t.len())
                    .filter(|&k| t[k] == t0)
                    .map(|k| (u[k] - poiseuille_series(y[k], t0)).abs() / u_max)
                    .fold(0.0, f64::max);
                per_time.push(err);
            }
            Ok((
                max_finite(&per_time)?,
                *per_time.last().ok_or("no profile")?,
            ))
        }
        Case::Hydrostatic => {
            let t = read_csv(dir.join("hydrostatic.csv")).map_err(e)?;
            let (time, p, level) = (col(&t, "t")?, col(&t, "p_bottom")?, col(&t, "level")?);
            let rho0 = summary.extra_f64("rho0").ok_or("no rho0")?;
            let g = summary.extra_f64("gravity").ok_or("no gravity")?;
            let depth = summary.extra_f64("water_depth").ok_or("no water_depth")?;
            let p_ref = rho0 * g * depth;
            // gravity ramps up over 1 s, then the column settles (as in tests/hydrostatic.rs)
            let settled = 2.0_f64.min(2.0 / 3.0 * scene.t_end);
            let keep: Vec<usize> = (0..time.len()).filter(|&k| time[k] >= settled).collect();
            if keep.is_empty() {
                return Err("no sample after settling".into());
            }
            let perr: Vec<f64> = keep.iter().map(|&k| (p[k] - p_ref).abs() / p_ref).collect();
            let drift: Vec<f64> = keep
                .iter()
                .map(|&k| (level[k] - depth).abs() / scene.dp)
                .collect();
            Ok((max_finite(&perr)?, max_finite(&drift)?))
        }
        Case::Cavity => {
            let lid = scene
                .wall
                .iter()
                .find_map(|w| w.velocity.as_ref().map(|v| v[0]))
                .ok_or("the cavity has no moving lid")?;
            let c = ghia_error(
                &read_csv(dir.join("centerline_u.csv")).map_err(e)?,
                &read_csv(dir.join("centerline_v.csv")).map_err(e)?,
                &read_csv_str(GHIA_U).map_err(e)?,
                &read_csv_str(GHIA_V).map_err(e)?,
                lid,
            )
            .map_err(e)?;
            Ok((c.rms(), c.max()))
        }
    }
}

fn max_finite(v: &[f64]) -> Result<f64, String> {
    if v.is_empty() {
        return Err("no samples".into());
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(format!("non-finite error sample {x}"));
    }
    Ok(v.iter().cloned().fold(0.0, f64::max))
}

/// u_max(t)/U of the 2D Taylor–Green vortex at Reynolds number `re`, time in units of L/U:
/// e^{bt}, b = −8π²/Re (Taylor & Green 1937; data/reference/tgv_2d_analytic_decay.csv).
pub fn tgv_umax_ratio(t: f64, re: f64) -> f64 {
    (-8.0 * PI * PI / re * t).exp()
}

/// Plate separation of the Poiseuille case (m).
pub const POISEUILLE_L: f64 = 1e-3;
/// Kinematic viscosity of the Poiseuille case (m²/s).
pub const POISEUILLE_NU: f64 = 1e-6;
/// Body force of the Poiseuille case (m/s²).
pub const POISEUILLE_F: f64 = 1e-4;
/// The profile times of the reference series (s).
pub const POISEUILLE_TIMES: [f64; 5] = [0.0225, 0.045, 0.1125, 0.225, 0.45];

/// u(y, t) of start-up Poiseuille flow (Morris et al. 1997, eq. 21, physical sign), 200 terms.
pub fn poiseuille_series(y: f64, t: f64) -> f64 {
    let (l, nu, f) = (POISEUILLE_L, POISEUILLE_NU, POISEUILLE_F);
    let mut u = f / (2.0 * nu) * y * (l - y);
    for n in 0..200 {
        let k = (2 * n + 1) as f64;
        u -= 4.0 * f * l * l / (nu * PI.powi(3) * k.powi(3))
            * (k * PI * y / l).sin()
            * (-k * k * PI * PI * nu * t / (l * l)).exp();
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_analytic_formulas_reproduce_the_reference_tables() {
        let r = read_csv_str(TGV_DECAY).unwrap();
        for re in [100.0, 1e3, 1e4, 1e5, 1e6] {
            let col = r.column(&format!("umax_ratio_Re{re}")).unwrap();
            for (t, ratio) in r.column("t").unwrap().iter().zip(col) {
                // the table is printed to 9 decimals
                assert!(
                    (tgv_umax_ratio(*t, re) - ratio).abs() < 1e-8,
                    "t = {t}, Re = {re}"
                );
            }
        }
        let r = read_csv_str(MORRIS_POISEUILLE).unwrap();
        let u_max = POISEUILLE_F * POISEUILLE_L.powi(2) / (8.0 * POISEUILLE_NU);
        let y = r.column("y_m").unwrap();
        for t in POISEUILLE_TIMES {
            let col = r.column(&format!("u_t{t}s")).unwrap();
            for (y, u) in y.iter().zip(&col) {
                assert!((poiseuille_series(*y, t) - u).abs() < 1e-4 * u_max);
            }
        }
    }

    #[test]
    fn cases_parse_and_unknown_models_are_errors_not_panics() {
        assert_eq!(Case::parse("dam_break"), Ok(Case::DamBreak));
        assert_eq!(Case::parse("cavity"), Ok(Case::Cavity));
        assert!(Case::parse("cavty").unwrap_err().contains("cavity"));
        // an unknown scheme word (`--schemes`) names the option and lists the schemes
        let e = sph_solver::from_word::<SchemeName>("--schemes", "no-such-scheme")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--schemes") && e.contains("rale-sph"), "{e}");
        let spec = RunSpec {
            case: Case::DamBreak,
            scheme: SchemeName::Rsph,
            diffusion: DiffusionName::None,
            kernel: KernelName::WendlandC2,
            h_over_dp: 1.3,
            dp: 0.05,
            boundary: BoundaryName::Dbc,
            t_end: None,
            setup: Setup::Documented,
            options: Vec::new(),
        };
        // R-SPH on the dam break: artificial viscosity and Verlet are replaced
        let s = spec.scene().unwrap();
        assert_eq!(s.physics.viscosity, ViscosityName::None);
        assert_eq!(s.time.integrator, Integrator::Symplectic);
        // wall layers cover the Wendland support 2h = 2.6 dp
        assert_eq!(s.tank.unwrap().layers, 3);
    }

    #[test]
    fn cavity_walls_follow_the_resolution_and_the_kernel_support() {
        let spec = RunSpec {
            case: Case::Cavity,
            scheme: SchemeName::Wcsph,
            diffusion: DiffusionName::None,
            kernel: KernelName::WendlandC2,
            h_over_dp: 2.0,
            dp: 0.05,
            boundary: BoundaryName::Dbc,
            t_end: None,
            setup: Setup::Documented,
            options: Vec::new(),
        };
        // support 2h = 4 dp: four layers; on DBC the lid a support radius clear of the side
        // walls, on mDBC over the whole top
        let s = spec.scene().unwrap();
        assert_eq!(s.wall.len(), 6);
        let lid = s.wall.iter().find(|w| w.velocity.is_some()).unwrap();
        assert!((lid.min[0] - 0.2).abs() < 1e-12 && (lid.max[0] - 0.8).abs() < 1e-12);
        let full_spec = RunSpec {
            boundary: BoundaryName::Mdbc,
            ..spec.clone()
        };
        let full = full_spec.scene().unwrap();
        assert_eq!(full.wall.len(), 4);
        // the documented sweep's cavity ends at t = 5, the shipped scene at its own t = 10
        assert_eq!(full.t_end, 5.0);
        // its R-ALE-SPH runs take the shifted transport, the other schemes move with the fluid
        assert_eq!(
            full.physics.transport,
            Some(sph_solver::Transport::Lagrangian)
        );
        let rale = RunSpec {
            scheme: SchemeName::RaleSph,
            ..full_spec.clone()
        }
        .scene()
        .unwrap();
        assert_eq!(rale.physics.transport, Some(sph_solver::Transport::Shifted));
        let shipped = RunSpec::shipped(Case::Cavity, 0.05, None);
        assert_eq!(shipped[0].scene().unwrap().t_end, 10.0);
        let lid = full.wall.iter().find(|w| w.velocity.is_some()).unwrap();
        assert!((lid.min[0] + 0.2).abs() < 1e-12 && (lid.max[0] - 1.2).abs() < 1e-12);
        assert!((s.domain.as_ref().unwrap().min[1] + 0.2).abs() < 1e-12);
        assert_eq!(s.physics.diffusion, DiffusionName::None);
        assert_eq!(
            scheme_overrides(SchemeName::Wcsph, DiffusionName::None, &s),
            [
                "scheme=wcsph",
                "physics.transport=lagrangian", // the documented base names a transport
                "physics.diffusion=none"
            ]
        );
    }
}
