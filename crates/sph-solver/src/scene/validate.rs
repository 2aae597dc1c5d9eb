//! Scene validation: every key checked once, errors naming the key (`Scene::validate`, run
//! by every parse), the wall-layer and scheme requirements, the open boundaries, and the
//! wall-box check made when the particles are built (`Scene::check_wall_layers`).

use super::*;

impl Scene {
    /// Every `[[wall]]` box holds whole layers of particles across its thickness (its
    /// smallest extent, the axis along which a plate's layers are counted). A wall box is
    /// filled from `min`, so a fractional count leaves its face row (frac + ½) dp from the box
    /// face instead of dp/2, a gap the fluid sees as a displaced wall (a channel's plates of
    /// 4.5 layers gave a profile error of 13 % instead of 0.2 %). Checked when the particles
    /// are built, so that code which loads a scene at another dp and rebuilds its walls
    /// (sph-bench, the cavity test) can do so.
    pub fn check_wall_layers(&self) -> Result<(), SphError> {
        for (n, b) in self.wall.iter().enumerate() {
            let extent = |k: usize| b.max[k] - b.min[k];
            let Some(k) =
                (0..b.min.len().min(b.max.len())).min_by(|&i, &j| extent(i).total_cmp(&extent(j)))
            else {
                continue;
            };
            let layers = extent(k) / self.dp;
            if (layers - layers.round()).abs() > 1e-6 * layers.max(1.0) {
                return Err(bad(
                    &format!("wall[{n}]"),
                    format!(
                        "its thickness along axis {k}, {} m, is {layers:.3} spacings of dp = {} \
                         m: a wall box holds whole layers of particles (make the thickness a \
                         multiple of dp, or dp a divisor of it)",
                        extent(k),
                        self.dp
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Check every field; errors name the key.
    pub fn validate(&self) -> Result<(), SphError> {
        let d = self.dimension;
        if d != 2 && d != 3 {
            return Err(bad("dimension", format!("must be 2 or 3, got {d}")));
        }
        if !(self.dp > 0.0 && self.dp.is_finite()) {
            return Err(bad(
                "dp",
                format!("must be a positive length, got {}", self.dp),
            ));
        }
        if !(self.t_end > 0.0 && self.t_end.is_finite()) {
            return Err(bad(
                "t_end",
                format!("must be positive, got {}", self.t_end),
            ));
        }
        // `lagrangian` is what the other schemes do, so a scene written for rale-sph runs with
        // `--set scheme=wcsph --set physics.transport=lagrangian`
        if let (Some(t @ (Transport::Eulerian | Transport::Shifted)), false) =
            (self.physics.transport, self.scheme == SchemeName::RaleSph)
        {
            return Err(bad(
                "physics.transport",
                format!(
                    "only rale-sph has a transport velocity of its own (`{}` here); {} particles \
                     move with the fluid: set physics.transport = \"lagrangian\" (or leave the \
                     key out; physics.shifting shifts them)",
                    crate::models::word(&t),
                    self.scheme
                ),
            ));
        }
        self.validate_transport_velocity()?;
        crate::probes::validate(self)?;
        if self.physics.transport == Some(Transport::Shifted)
            && !(self.physics.shifting > 0.0)
            && self.physics.transport_velocity == TransportVelocity::None
        {
            return Err(bad(
                "physics.transport",
                "`shifted` needs physics.shifting > 0 (the shifting coefficient A) or \
                 physics.transport_velocity = \"adami\"",
            ));
        }
        // the shapes first: the speed of sound needs the fluid's height
        match d {
            2 => self.validate_shapes::<2>()?,
            _ => self.validate_shapes::<3>()?,
        }
        let p = &self.physics;
        let positive = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(bad(name, format!("must be positive, got {v}")))
            }
        };
        positive("physics.rho0", p.rho0)?;
        positive("physics.h_over_dp", p.h_over_dp)?;
        positive("physics.riemann_eta", p.riemann_eta)?;
        if let Some(c0) = p.c0 {
            positive("physics.c0", c0)?;
        } else {
            positive("physics.c0_coefficient", p.c0_coefficient)?;
        }
        let c0 = self.c0();
        if !(c0 > 0.0 && c0.is_finite()) {
            return Err(bad(
                "physics.c0",
                format!("speed of sound must be positive, got {c0} (c0_coefficient · sqrt(g H) with zero gravity? set physics.c0)"),
            ));
        }
        if self.gravity().len() != d {
            return Err(bad("physics.gravity", format!("needs {d} components")));
        }
        if let Some(t) = p.gravity_ramp {
            positive("physics.gravity_ramp", t)?;
        }
        match p.eos {
            EosName::Tait => {
                if !(1..=15).contains(&p.gamma) {
                    return Err(bad(
                        "physics.gamma",
                        format!("must be 1..=15, got {}", p.gamma),
                    ));
                }
            }
            EosName::Linear => {}
        }
        match p.viscosity {
            ViscosityName::Artificial => {
                if p.alpha < 0.0 || p.beta < 0.0 {
                    return Err(bad("physics.alpha", "α and β must be ≥ 0"));
                }
            }
            ViscosityName::Laminar => {
                positive("physics.nu", p.nu)?;
                if !(p.morris_epsilon >= 0.0 && p.morris_epsilon <= 1.0) {
                    return Err(bad(
                        "physics.morris_epsilon",
                        format!(
                            "must be in 0..=1 (usually 0.01 or 0), got {}",
                            p.morris_epsilon
                        ),
                    ));
                }
            }
            ViscosityName::None => {}
        }
        match (self.scheme, p.diffusion) {
            (SchemeName::Wcsph, DiffusionName::None) => {}
            (SchemeName::Wcsph, x) => {
                return Err(bad(
                    "physics.diffusion",
                    format!(
                        "`{x}` needs scheme = \"delta-sph\" (wcsph has no density diffusion). \
                         Run with --set physics.diffusion=none (or set it in the scene file)"
                    ),
                ))
            }
            (
                SchemeName::DeltaSph,
                DiffusionName::Molteni | DiffusionName::Fourtakas | DiffusionName::Antuono,
            ) => positive("physics.delta", p.delta)?,
            (SchemeName::DeltaSph, DiffusionName::None) => {
                return Err(bad(
                    "physics.diffusion",
                    "delta-sph needs molteni, fourtakas or antuono, got `none` (for no \
                     diffusion use scheme = \"wcsph\"; fourtakas has no hydrostatic drift). \
                     Run with --set physics.diffusion=fourtakas (or set it in the scene file)",
                ))
            }
            // the Riemann schemes' choices are checked together, below
            (SchemeName::Rsph | SchemeName::RaleSph, _) => {}
        }
        if p.pressure_q != 1 && p.pressure_q != 2 {
            return Err(bad(
                "physics.pressure_q",
                format!("must be 1 or 2, got {}", p.pressure_q),
            ));
        }
        if !(p.shifting >= 0.0 && p.shifting.is_finite()) {
            return Err(bad(
                "physics.shifting",
                format!("must be ≥ 0, got {}", p.shifting),
            ));
        }
        if p.shifting_surface == SurfaceShifting::Tangential && p.shifting == 0.0 {
            return Err(bad(
                "physics.shifting_surface",
                "`tangential` says how particle shifting treats the free surface, but shifting \
                 is off: set physics.shifting > 0 (2 is usual)",
            ));
        }
        let t = &self.time;
        if !(t.cfl > 0.0 && t.cfl <= 2.0) {
            return Err(bad("time.cfl", format!("must be in (0, 2], got {}", t.cfl)));
        }
        if let Some(dt) = t.dt_fixed {
            positive("time.dt_fixed", dt)?;
        }
        if t.verlet_interval == 0 || t.resort_interval == 0 {
            return Err(bad("time.verlet_interval", "intervals must be ≥ 1"));
        }
        if self.output.frame_interval < 0.0 || !(self.output.observe_interval > 0.0) {
            return Err(bad(
                "output.observe_interval",
                "frame_interval must be ≥ 0 and observe_interval > 0",
            ));
        }
        let ck = self.output.checkpoint_interval;
        if !(ck >= 0.0 && ck.is_finite()) {
            return Err(bad(
                "output.checkpoint_interval",
                format!("must be ≥ 0 (0: no checkpoints), got {ck}"),
            ));
        }
        if ck > 0.0 && self.device != Device::Cpu {
            return Err(bad(
                "output.checkpoint_interval",
                format!(
                    "checkpoints are written by the CPU solver only, not on device `{}`",
                    self.device
                ),
            ));
        }
        if self.fluid.is_empty() {
            return Err(bad("fluid", "the scene needs at least one [[fluid]] block"));
        }
        let (lo, hi) = self.bounds().ok_or_else(|| {
            bad(
                "tank",
                "the scene needs a [tank] (min, max) or a [domain] (min, max, periodic)",
            )
        })?;
        if self.precision == Some(Precision::F32)
            && self.device == Device::Cpu
            && !matches!(self.scheme, SchemeName::Wcsph | SchemeName::DeltaSph)
        {
            return Err(bad(
                "precision",
                format!(
                    "the CPU solver runs `{}` in f64 only (f32: wcsph and delta-sph): use \
                     --set precision=f64",
                    self.scheme
                ),
            ));
        }
        if self.precision == Some(Precision::F32) && self.device == Device::Cpu {
            // positions are f32 too: each update of a coordinate x rounds by up to ε|x|/2, which
            // must stay far below a step's displacement (≈ 0.03 dp at CFL 0.2 and |v| = 0.1 c0)
            // and, as a random walk over 1e4 steps (√N ε|x|/2), below 1 % of dp: ε |x| ≤ 1e-4 dp
            // (docs/stability.md, "Precision far from the origin")
            let far = lo.iter().chain(&hi).fold(0.0f64, |m, x| m.max(x.abs()));
            let rounding = Precision::F32.epsilon() * far;
            if rounding > 1e-4 * self.dp {
                return Err(bad(
                    "precision",
                    format!(
                        "f32 positions up to {far} m from the origin round by {rounding:.2e} m, \
                         {:.1e} dp (more than 1e-4 dp): move the scene nearer the origin or use \
                         precision = \"f64\"",
                        rounding / self.dp
                    ),
                ));
            }
        }
        if let Some(tank) = &self.tank {
            if tank.min.len() != d || tank.max.len() != d {
                return Err(bad("tank", format!("min and max need {d} components")));
            }
            if (0..d).any(|k| tank.max[k] <= tank.min[k]) {
                return Err(bad("tank", "max must exceed min on every axis"));
            }
            if tank.layers == 0 {
                return Err(bad("tank.layers", "at least one wall layer"));
            }
        }
        self.check_scheme_requirements()?;
        if let Some(dom) = &self.domain {
            if dom.min.len() != d || dom.max.len() != d {
                return Err(bad("domain", format!("min and max need {d} components")));
            }
            if (0..d).any(|k| dom.max[k] <= dom.min[k]) {
                return Err(bad("domain", "max must exceed min on every axis"));
            }
            if !dom.periodic.is_empty() && dom.periodic.len() != d {
                return Err(bad(
                    "domain.periodic",
                    format!("needs {d} booleans, got {}", dom.periodic.len()),
                ));
            }
            for (k, &per) in dom.periodic.iter().enumerate() {
                let n = (dom.max[k] - dom.min[k]) / self.dp;
                if per && (n - n.round()).abs() > 1e-6 {
                    return Err(bad(
                        "domain.periodic",
                        format!(
                            "the period along axis {k} ({}) must be a whole number of dp, or \
                             the lattice has a seam there",
                            dom.max[k] - dom.min[k]
                        ),
                    ));
                }
                if per && 2.0 * 2.0 * self.h() >= dom.max[k] - dom.min[k] {
                    return Err(bad(
                        "domain.periodic",
                        format!("the period along axis {k} must exceed two kernel supports"),
                    ));
                }
            }
        }
        for (n, b) in self.wall.iter().enumerate() {
            let key = format!("wall[{n}]");
            if b.min.len() != d || b.max.len() != d {
                return Err(bad(&key, format!("min and max need {d} components")));
            }
            if (0..d).any(|k| b.max[k] - b.min[k] < self.dp) {
                return Err(bad(&key, "box thinner than dp on some axis"));
            }
            if b.velocity.as_ref().is_some_and(|v| v.len() != d) {
                return Err(bad(
                    &format!("{key}.velocity"),
                    format!("needs {d} components"),
                ));
            }
        }
        if let Some(init) = &self.initial {
            match init.field {
                InitialField::TaylorGreen if d == 2 => {}
                InitialField::TaylorGreen => {
                    return Err(bad("initial.field", "taylor-green is a 2D field"));
                }
            }
            if !init.u0.is_finite() {
                return Err(bad("initial.u0", "must be finite"));
            }
        }
        self.validate_open()?;
        let o = &self.observables;
        if o.flux && self.inlet.is_empty() && self.outlet.is_empty() {
            return Err(bad(
                "observables.flux",
                "fluxes are measured at open boundaries: the scene has no [[inlet]] or [[outlet]]",
            ));
        }
        if let Some(w) = &o.profile_window {
            if w.len() != 2 || !(w[1] > w[0]) {
                return Err(bad(
                    "observables.profile_window",
                    "needs [x_min, x_max] with x_max > x_min",
                ));
            }
        }
        if (o.front || o.hydrostatic) && self.tank.is_none() {
            return Err(bad(
                "observables",
                "front and hydrostatic observe a tank: the scene has no [tank]",
            ));
        }
        if o.centerline && d != 2 {
            return Err(bad(
                "observables.centerline",
                "centre-line profiles are 2D (u on x = mid, v on y = mid)",
            ));
        }
        if let Some(t) = o.profile_times.iter().find(|t| !(**t >= 0.0)) {
            return Err(bad(
                "observables.profile_times",
                format!("times must be ≥ 0, got {t}"),
            ));
        }
        for (n, f) in self.fluid.iter().enumerate() {
            let key = format!("fluid[{n}]");
            let Some((min, max)) = f.box_corners() else {
                if f.shape == ShapeName::Box {
                    return Err(bad(&key, "shape = \"box\" needs `min` and `max`"));
                }
                continue;
            };
            let b = BoxSpec {
                min: min.to_vec(),
                max: max.to_vec(),
                velocity: None,
            };
            if b.min.len() != d || b.max.len() != d {
                return Err(bad(&key, format!("min and max need {d} components")));
            }
            if (0..d).any(|k| b.max[k] - b.min[k] < self.dp) {
                return Err(bad(
                    &key,
                    "block thinner than dp on some axis (no particle fits)",
                ));
            }
            let eps = 1e-9 * self.dp;
            let open_top = self.domain.is_none();
            if (0..d).any(|k| {
                b.min[k] < lo[k] - eps || (b.max[k] > hi[k] + eps && (k + 1 < d || !open_top))
            }) {
                return Err(bad(
                    &key,
                    format!(
                        "block {:?}–{:?} lies outside the {} {:?}–{:?}",
                        b.min,
                        b.max,
                        if open_top { "tank" } else { "domain" },
                        lo,
                        hi
                    ),
                ));
            }
        }
        // last: the count needs every box checked
        self.check_particle_count()
    }
}

impl Scene {
    /// The wall layers the scheme and boundary model need, and who needs them: ⌈κ h/dp⌉ for
    /// `rsph`, `rale-sph` and `mdbc`, whose wall particles carry the fluid's state across the
    /// kernel support; one for DBC with `wcsph` / `delta-sph`.
    ///
    /// The Riemann schemes' walls are mirrored ghost states carried by the wall particles
    /// (Zhang, Hu & Adams 2017): with fewer layers than the kernel support the truncated wall
    /// sum cannot balance the fluid's pressure force and fluid leaks through (measured: a third
    /// of the 2D dam break below a one-layer floor by t = 0.8 s with rale-sph). DBC walls repel
    /// by their own density and work with one. mDBC likewise needs the support: its wall
    /// particles carry the fluid's extrapolated state, and with one layer the dam-break front
    /// error doubles (max |ΔZ| 0.23 against 0.11 with three).
    pub fn required_wall_layers(&self) -> (usize, Option<String>) {
        let who = match (self.scheme.is_riemann(), self.boundary) {
            (_, BoundaryName::Mdbc) => Some("mdbc".to_string()),
            (true, BoundaryName::Dbc) => Some(self.scheme.to_string()),
            (false, BoundaryName::Dbc) => None,
        };
        let need = (self.kernel.support() * self.physics.h_over_dp - 1e-9)
            .ceil()
            .max(1.0) as usize;
        match who {
            Some(w) => (need, Some(w)),
            None => (1, None),
        }
    }

    /// What the Riemann schemes and mDBC need of the rest of the scene, checked together so that
    /// the error lists every key to change and its value, not only the first: a two-stage
    /// integrator, no artificial viscosity, no density diffusion and, with open boundaries,
    /// mDBC walls for `rsph` / `rale-sph`, and tank and obstacle walls across the kernel support
    /// ([`required_wall_layers`](Self::required_wall_layers)).
    fn check_scheme_requirements(&self) -> Result<(), SphError> {
        let s = self.scheme;
        let mut fixes: Vec<(String, String, String)> = Vec::new();
        if s.is_riemann() {
            match self.time.integrator {
                Integrator::Verlet => fixes.push((
                    "time.integrator".into(),
                    "symplectic".into(),
                    format!(
                        "{s} needs `symplectic` or `predictor-corrector`: the leapfrog of \
                         `verlet` is unstable with the Riemann solver's dissipation"
                    ),
                )),
                Integrator::Symplectic | Integrator::PredictorCorrector => {}
            }
            match self.physics.viscosity {
                ViscosityName::Artificial => fixes.push((
                    "physics.viscosity".into(),
                    "none".into(),
                    format!(
                        "{s} takes its dissipation from the Riemann solver: use `none` or \
                         `laminar`, not `artificial`"
                    ),
                )),
                ViscosityName::Laminar | ViscosityName::None => {}
            }
            if self.boundary == BoundaryName::Dbc
                && !(self.inlet.is_empty() && self.outlet.is_empty())
            {
                fixes.push((
                    "boundary".into(),
                    "mdbc".into(),
                    format!(
                        "{s} with open boundaries needs mDBC walls: a DBC wall beside a buffer \
                         zone has no fluid on that side, and its density grows to 2 ρ0 \
                         (channel_inlet_outlet_2d: at t = 1.2–1.5 s)"
                    ),
                ));
            }
            match self.physics.diffusion {
                DiffusionName::None => {}
                x
                @ (DiffusionName::Molteni | DiffusionName::Fourtakas | DiffusionName::Antuono) => {
                    fixes.push((
                        "physics.diffusion".into(),
                        "none".into(),
                        format!("{s} has no density diffusion (`{x}` is δ-SPH's)"),
                    ))
                }
            }
        }
        if let (Some(tank), (need, Some(who))) = (&self.tank, self.required_wall_layers()) {
            if tank.layers < need {
                fixes.push((
                    "tank.layers".into(),
                    need.to_string(),
                    format!(
                        "{who} needs wall layers across the whole kernel support ({} h = {:.2} \
                         dp): at least {need}, got {}",
                        self.kernel.support(),
                        self.kernel.support() * self.physics.h_over_dp,
                        tank.layers
                    ),
                ));
            }
        }
        if let (need, Some(who)) = self.required_wall_layers() {
            for (n, o) in self.obstacle.iter().enumerate() {
                if o.layers < need {
                    fixes.push((
                        format!("obstacle[{n}].layers"),
                        need.to_string(),
                        format!(
                            "{who} needs wall layers across the whole kernel support: at least \
                             {need}, got {}",
                            o.layers
                        ),
                    ));
                }
            }
        }
        if fixes.is_empty() {
            return Ok(());
        }
        let keys = fixes
            .iter()
            .map(|f| f.0.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        let sets = fixes
            .iter()
            .map(|(k, v, _)| format!("--set {k}={v}"))
            .collect::<Vec<_>>()
            .join(" ");
        let why = fixes
            .iter()
            .map(|(k, _, w)| format!("{k}: {w}"))
            .collect::<Vec<_>>()
            .join("; ");
        Err(bad(
            &keys,
            format!(
                "{s} with {} walls cannot run as set: {why}. Run with {sets} (or set these keys \
                 in the scene file)",
                self.boundary
            ),
        ))
    }

    /// Check the `[[inlet]]` and `[[outlet]]` zones.
    /// `physics.transport_velocity` and `physics.background_pressure`.
    fn validate_transport_velocity(&self) -> Result<(), SphError> {
        let p = &self.physics;
        match p.transport_velocity {
            TransportVelocity::None => {
                if let Some(pb) = p.background_pressure {
                    return Err(bad(
                        "physics.background_pressure",
                        format!(
                            "{pb} is set, but only physics.transport_velocity = \"adami\" has \
                             a background pressure"
                        ),
                    ));
                }
            }
            TransportVelocity::Adami => {
                if let Some(pb) = p.background_pressure {
                    if !(pb > 0.0 && pb.is_finite()) {
                        return Err(bad(
                            "physics.background_pressure",
                            format!("must be positive, got {pb}"),
                        ));
                    }
                }
                if p.shifting != 0.0 {
                    return Err(bad(
                        "physics.shifting",
                        format!(
                            "{} with physics.transport_velocity = \"adami\": the transport \
                             velocity replaces particle shifting, set physics.shifting = 0",
                            p.shifting
                        ),
                    ));
                }
                if let (
                    SchemeName::RaleSph,
                    Some(t @ (Transport::Lagrangian | Transport::Eulerian)),
                ) = (self.scheme, p.transport)
                {
                    return Err(bad(
                        "physics.transport",
                        format!(
                            "`{}` with physics.transport_velocity = \"adami\", which is a \
                             shifted transport (set physics.transport = \"shifted\" or leave \
                             it out)",
                            crate::models::word(&t)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_open(&self) -> Result<(), SphError> {
        let d = self.dimension;
        let support = self.kernel.support() * self.h();
        for (name, zones) in [("inlet", &self.inlet), ("outlet", &self.outlet)] {
            for (n, z) in zones.iter().enumerate() {
                let key = format!("{name}[{n}]");
                if z.min.len() != d || z.max.len() != d || z.normal.len() != d {
                    return Err(bad(
                        &key,
                        format!("min, max and normal need {d} components"),
                    ));
                }
                let axis = (0..d).filter(|&k| z.normal[k] != 0.0).collect::<Vec<_>>();
                if axis.len() != 1 || z.normal[axis[0]].abs() != 1.0 {
                    return Err(bad(
                        &format!("{key}.normal"),
                        "must be a coordinate axis, ±e_k, pointing into the fluid",
                    ));
                }
                if (0..d).any(|k| !(z.max[k] > z.min[k])) {
                    return Err(bad(&key, "max must exceed min on every axis"));
                }
                let width = z.max[axis[0]] - z.min[axis[0]];
                if width < support - 1e-9 * self.dp {
                    return Err(bad(
                        &format!("{key}.min"),
                        format!(
                            "the buffer is {width} thick along its normal, less than the kernel                              support κh = {support}: fluid at the interface would miss neighbours"
                        ),
                    ));
                }
                match &z.velocity {
                    None if name == "inlet" => return Err(bad(
                        &format!("{key}.velocity"),
                        "an inlet needs a velocity: a vector, `zero-gradient` or `extrapolated`",
                    )),
                    None | Some(OpenVelocitySpec::Rule(_)) => {}
                    Some(OpenVelocitySpec::Fixed(v))
                        if v.len() == d && v.iter().all(|x| x.is_finite()) => {}
                    Some(OpenVelocitySpec::Fixed(v)) => {
                        return Err(bad(
                            &format!("{key}.velocity"),
                            format!("expected a vector of {d} finite components, got {v:?}"),
                        ))
                    }
                }
                match &z.pressure {
                    Some(OpenPressureSpec::Fixed(p)) if !p.is_finite() => {
                        return Err(bad(&format!("{key}.pressure"), "must be finite"));
                    }
                    Some(OpenPressureSpec::Rule(OpenPressureRule::Hydrostatic))
                        if z.water_level.is_none() =>
                    {
                        return Err(bad(
                            &format!("{key}.pressure"),
                            "`hydrostatic` needs a water_level",
                        ));
                    }
                    None | Some(OpenPressureSpec::Fixed(_) | OpenPressureSpec::Rule(_)) => {}
                }
                if z.water_level.is_some_and(|l| !l.is_finite()) {
                    return Err(bad(&format!("{key}.water_level"), "must be finite"));
                }
            }
        }
        if (!self.inlet.is_empty() || !self.outlet.is_empty())
            && self.physics.transport == Some(Transport::Eulerian)
        {
            return Err(bad(
                "physics.transport",
                "open boundaries need moving particles: lagrangian or shifted",
            ));
        }
        Ok(())
    }
}
