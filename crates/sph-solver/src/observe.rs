//! The observables of a run (`front.csv`, `hydrostatic.csv`, `decay.csv`, `profile.csv`, the
//! cavity's centre lines) and the exact Taylor–Green vortex that is both an initial field and
//! the reference of `decay.csv`'s `l1`.
//!
//! Every measurement is taken in two parts: [`Measures::partials`] sums (and takes maxima)
//! over a set of particles, and the [`Observer`] (or [`Probes`](crate::probes::Probes)) writes
//! the rows from the totals. A split run computes the first part on every rank, of its own
//! particles, and adds the parts over the ranks, so no rank gathers the particles to measure;
//! on one rank the sums are taken in the particles' order, as before the split.

use crate::checkpoint::io_err;
use crate::models::{InitialField, ViscosityName};
use crate::probes::ProbePoints;
use crate::scene::Scene;
use crate::setup::periodicity_of;
use sph_core::{ParticleKind, Particles, SphError, SphResult, Vector};
use sph_io::CsvWriter;
use sph_kernels::{ScaledKernel, WendlandC2};
use std::path::Path;

/// The 2D Taylor–Green vortex (Taylor & Green 1937), an exact solution of the incompressible
/// Navier–Stokes equations on the periodic box of side L (the domain length along x), k = 2π/L:
///
/// u = −U e^{bt} cos(kx) sin(ky),  v = U e^{bt} sin(kx) cos(ky),
/// p = −(ρ0 U²/4) e^{2bt} [cos(2kx) + cos(2ky)],  b = −2νk² (= −8π²/Re for L = 1).
///
/// The scene's initial field (`initial.field = "taylor-green"`) and the reference of the `l1`
/// column of `decay.csv`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TaylorGreen {
    lo: [f64; 2],
    k: f64,
    u0: f64,
    rho0: f64,
    /// Decay rate b = −2νk² (0 without laminar viscosity).
    b: f64,
}

impl TaylorGreen {
    /// The vortex of a scene with `initial.field = "taylor-green"` (validated: 2D, a domain).
    pub(crate) fn of(scene: &Scene) -> Option<Self> {
        let init = scene.initial.as_ref()?;
        match init.field {
            InitialField::TaylorGreen => {}
        }
        let (lo, hi) = scene.bounds()?;
        let k = 2.0 * std::f64::consts::PI / (hi[0] - lo[0]);
        let nu = match scene.physics.viscosity {
            ViscosityName::Laminar => scene.physics.nu,
            ViscosityName::Artificial | ViscosityName::None => 0.0,
        };
        Some(Self {
            lo: [lo[0], lo[1]],
            k,
            u0: init.u0,
            rho0: scene.physics.rho0,
            b: -2.0 * nu * k * k,
        })
    }

    /// Velocity (x and y components) and pressure at `x`, time `t`.
    pub(crate) fn at<const D: usize>(&self, x: &Vector<f64, D>, t: f64) -> ([f64; 2], f64) {
        let (kx, ky) = (self.k * (x[0] - self.lo[0]), self.k * (x[1] - self.lo[1]));
        let u = self.u0 * (self.b * t).exp();
        let v = [-u * kx.cos() * ky.sin(), u * kx.sin() * ky.cos()];
        let p = -0.25 * self.rho0 * u * u * ((2.0 * kx).cos() + (2.0 * ky).cos());
        (v, p)
    }

    /// The sums of the L1 error of the speed over the fluid among the first `owned`
    /// particles: (Σ_i ||v_i| − |v_e(x_i, t)||, Σ_i |v_e(x_i, t)|). Their ratio is the mean
    /// error of the speed over the mean exact speed, as PySPH's Taylor–Green example defines
    /// it (Ramachandran & Puri 2019), so the figures compare.
    fn l1_sums<const D: usize>(&self, p: &Particles<f64, D>, owned: usize, t: f64) -> [f64; 2] {
        let (mut err, mut norm) = (0.0, 0.0);
        for i in 0..owned {
            if p.kind[i] != ParticleKind::Fluid {
                continue;
            }
            let (ve, _) = self.at(&p.pos[i], t);
            let exact = (ve[0] * ve[0] + ve[1] * ve[1]).sqrt();
            err += (p.vel[i].norm() - exact).abs();
            norm += exact;
        }
        [err, norm]
    }
}

/// What the run loop measures of the particles, each in one pass over them (and, in a split
/// run, one reduction over the ranks).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Measurement {
    /// The particle counts and the fluid mass.
    Totals = 1,
    /// `front.csv`, `decay.csv`, `hydrostatic.csv`, and the counts of `flux.csv` and of the
    /// progress line.
    Observables = 2,
    /// `profile.csv`.
    Profile = 3,
    /// `probes.csv`, `gauges.csv`, `forces.csv`.
    Probes = 4,
    /// `centerline_u.csv`, `centerline_v.csv`.
    Centerlines = 5,
}

impl Measurement {
    /// The measurement whose `as u8` is `v`.
    pub(crate) fn from_u8(v: u8) -> Option<Self> {
        [
            Self::Totals,
            Self::Observables,
            Self::Profile,
            Self::Probes,
            Self::Centerlines,
        ]
        .into_iter()
        .find(|m| *m as u8 == v)
    }
}

/// A measurement over some particles (one rank's, in a split run): sums, which add over the
/// ranks, and maxima, the largest over the ranks. Every measurement is one of these, so a split
/// run measures by two reductions and no rank gathers particles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Partials {
    /// The sums, added over the ranks.
    pub sums: Vec<f64>,
    /// The maxima, the largest over the ranks.
    pub maxes: Vec<f64>,
}

/// The counts and the fluid mass of [`Measurement::Totals`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Totals {
    pub(crate) fluid: usize,
    pub(crate) buffers: usize,
    pub(crate) particles: usize,
    pub(crate) fluid_mass: f64,
}

/// Where and what a run measures, from its scene alone: what every rank of a split run needs
/// to compute its share of a measurement.
pub struct Measures<const D: usize> {
    front: bool,
    decay: bool,
    hydro: bool,
    profile: bool,
    /// The exact vortex of a Taylor–Green scene: `decay.csv` gains its `l1` column.
    pub(crate) taylor_green: Option<TaylorGreen>,
    /// Lower bound along the last axis of the profile layers.
    y_lo: f64,
    /// Layers of the profile, dp thick from `y_lo` to the top of the domain.
    profile_layers: usize,
    /// Range of the first axis the profile averages over.
    profile_window: (f64, f64),
    x_wall: f64,
    centre: f64,
    y_floor: f64,
    dp: f64,
    g: f64,
    rho0: f64,
    /// Probe kernel (Wendland C2 at the scene's h, whatever kernel the run uses, so that probes
    /// of different set-ups average over the same neighbourhood).
    probe: ScaledKernel<WendlandC2, f64, D>,
    /// Centre-line profiles at t_end (`observables.centerline`): the bounding box of the fluid
    /// blocks, whose middle lines are sampled.
    pub(crate) centerline: Option<(Vector<f64, D>, Vector<f64, D>)>,
    /// The probes, gauges and forces.
    pub(crate) places: ProbePoints<D>,
}

/// The sample points of the two centre lines: the vertical middle line (u) and the horizontal
/// one (v), dp/2 apart: (axis along the line, points).
fn centre_lines<const D: usize>(
    lo: &Vector<f64, D>,
    hi: &Vector<f64, D>,
    dp: f64,
) -> [(usize, Vec<Vector<f64, D>>); 2] {
    [1, 0].map(|along| {
        let across = 1 - along;
        let len = hi[along] - lo[along];
        let n = (2.0 * len / dp).ceil().max(1.0) as usize;
        let points = (0..n)
            .map(|k| {
                let mut probe = Vector::<f64, D>::zeros();
                probe[across] = 0.5 * (lo[across] + hi[across]);
                probe[along] = lo[along] + (k as f64 + 0.5) * len / n as f64;
                probe
            })
            .collect();
        (along, points)
    })
}

impl<const D: usize> Measures<D> {
    /// The measurements of `scene` (its domain or tank bounds must exist: validated).
    pub(crate) fn new(scene: &Scene) -> SphResult<Self> {
        let (lo, hi) = scene
            .bounds()
            .ok_or_else(|| SphError::invalid("tank", "missing"))?;
        let centerline = scene.observables.centerline.then(|| {
            let (mut blo, mut bhi) = (
                Vector::<f64, D>::repeat(f64::INFINITY),
                Vector::<f64, D>::repeat(f64::NEG_INFINITY),
            );
            for (lo, hi) in scene.fluid_extents() {
                blo = blo.inf(&Vector::<f64, D>::from_fn(|k, _| lo[k]));
                bhi = bhi.sup(&Vector::<f64, D>::from_fn(|k, _| hi[k]));
            }
            (blo, bhi)
        });
        let o = &scene.observables;
        Ok(Self {
            front: o.front,
            decay: o.decay,
            hydro: o.hydrostatic,
            profile: o.profile,
            taylor_green: TaylorGreen::of(scene),
            y_lo: lo[D - 1],
            profile_layers: ((hi[D - 1] - lo[D - 1]) / scene.dp).ceil().max(0.0) as usize + 1,
            profile_window: o
                .profile_window
                .as_ref()
                .map_or((f64::NEG_INFINITY, f64::INFINITY), |w| (w[0], w[1])),
            x_wall: lo[0],
            centre: 0.5 * (lo[0] + hi[0]),
            y_floor: lo[D - 1],
            dp: scene.dp,
            g: scene.gravity().iter().map(|x| x * x).sum::<f64>().sqrt(),
            rho0: scene.physics.rho0,
            probe: ScaledKernel::new(scene.h()),
            centerline,
            places: ProbePoints::new(scene, periodicity_of::<f64, D>(scene)?)?,
        })
    }

    /// The share of `what` of the first `owned` particles of `p` (one rank's own particles in
    /// a split run, all of them otherwise) at time `t`.
    pub(crate) fn partials(
        &mut self,
        what: Measurement,
        p: &Particles<f64, D>,
        owned: usize,
        t: f64,
    ) -> SphResult<Partials> {
        let mut r = Partials::default();
        let fluid = |i: &usize| p.kind[*i] == ParticleKind::Fluid;
        match what {
            Measurement::Totals => {
                let count = |k| (0..owned).filter(|&i| p.kind[i] == k).count() as f64;
                let mass = (0..owned).filter(fluid).map(|i| p.mass[i]).sum();
                r.sums = vec![
                    count(ParticleKind::Fluid),
                    count(ParticleKind::Buffer),
                    owned as f64,
                    mass,
                ];
            }
            Measurement::Observables => {
                let e_kin: f64 = (0..owned)
                    .filter(fluid)
                    .map(|i| 0.5 * p.mass[i] * p.vel[i].norm_squared())
                    .sum();
                let n_fluid = (0..owned).filter(fluid).count() as f64;
                let [l1_err, l1_norm] = match (&self.taylor_green, self.decay) {
                    (Some(tg), true) => tg.l1_sums(p, owned, t),
                    _ => [0.0; 2],
                };
                // the floor probe of hydrostatic.csv: Σ V W, Σ V W p, Σ V W y
                let (mut sw, mut sp, mut sy) = (0.0, 0.0, 0.0);
                let mut level = f64::NEG_INFINITY;
                if self.hydro {
                    let mut x = Vector::<f64, D>::zeros();
                    x[0] = self.centre;
                    x[D - 1] = self.y_floor;
                    let r2max = self.probe.radius() * self.probe.radius();
                    let h = self.probe.h();
                    for j in (0..owned).filter(fluid) {
                        let r2 = (p.pos[j] - x).norm_squared();
                        if r2 <= r2max {
                            let w = self.probe.w(r2.sqrt()) * p.mass[j] / p.rho[j];
                            sw += w;
                            sp += w * p.pressure[j];
                            sy += w * p.pos[j][D - 1];
                        }
                        if (p.pos[j][0] - self.centre).abs() < 2.0 * h {
                            level = level.max(p.pos[j][D - 1]);
                        }
                    }
                }
                let extreme = |f: &dyn Fn(usize) -> f64| {
                    (0..owned)
                        .filter(fluid)
                        .map(f)
                        .fold(f64::NEG_INFINITY, f64::max)
                };
                let front = if self.front {
                    extreme(&|i| p.pos[i][0])
                } else {
                    f64::NEG_INFINITY
                };
                let vmax = if self.decay {
                    extreme(&|i| p.vel[i].norm()).max(0.0)
                } else {
                    0.0
                };
                r.sums = vec![owned as f64, n_fluid, e_kin, l1_err, l1_norm, sw, sp, sy];
                r.maxes = vec![front, vmax, level];
            }
            Measurement::Profile => {
                // per layer k (dp thick from y_lo): Σ u of its fluid particles, their count
                let layers = if self.profile { self.profile_layers } else { 0 };
                r.sums = vec![0.0; 2 * layers];
                let (wx0, wx1) = self.profile_window;
                for i in (0..owned).filter(fluid) {
                    let x = p.pos[i][0];
                    if x < wx0 || x > wx1 {
                        continue;
                    }
                    let k = ((p.pos[i][D - 1] - self.y_lo) / self.dp).floor();
                    if k >= 0.0 && (k as usize) < layers {
                        r.sums[2 * k as usize] += p.vel[i][0];
                        r.sums[2 * k as usize + 1] += 1.0;
                    }
                }
            }
            Measurement::Probes => self.places.partials(p, owned, &mut r.sums)?,
            Measurement::Centerlines => {
                // per point: Σ V W, Σ V W x, Σ V W v over the fluid within the support
                if let Some((lo, hi)) = &self.centerline {
                    let r2max = self.probe.radius() * self.probe.radius();
                    for (_, points) in centre_lines(lo, hi, self.dp) {
                        for x in &points {
                            let (mut sw, mut sx, mut sv) =
                                (0.0, Vector::<f64, D>::zeros(), Vector::<f64, D>::zeros());
                            for j in (0..owned).filter(fluid) {
                                let r2 = (p.pos[j] - x).norm_squared();
                                if r2 <= r2max {
                                    let w = self.probe.w(r2.sqrt()) * p.mass[j] / p.rho[j];
                                    sw += w;
                                    sx += p.pos[j] * w;
                                    sv += p.vel[j] * w;
                                }
                            }
                            r.sums.push(sw);
                            r.sums.extend(sx.iter().chain(sv.iter()));
                        }
                    }
                }
            }
        }
        Ok(r)
    }
}

/// The CSV files of the observables and what the run loop keeps of them between rows.
pub(crate) struct Observer {
    pub(crate) front: Option<CsvWriter>,
    pub(crate) hydro: Option<CsvWriter>,
    pub(crate) decay: Option<CsvWriter>,
    pub(crate) profile: Option<CsvWriter>,
    /// Profile times still to write, ascending.
    pub(crate) profile_due: Vec<f64>,
    /// `flux.csv` and the (t, inflow, outflow) of its last row.
    pub(crate) flux: Option<CsvWriter>,
    pub(crate) flux_last: (f64, f64, f64),
}

/// What [`Observer::observe`] returns for the flux rows and the progress line: the particle
/// count and the fluid particle count.
pub(crate) struct Counts {
    pub(crate) particles: usize,
    pub(crate) fluid: usize,
}

impl Observer {
    /// Write `centerline_u.csv` (`y,u` on the vertical middle line of the fluid box) and
    /// `centerline_v.csv` (`x,v` on the horizontal one), probes dp/2 apart, from the sums of
    /// [`Measurement::Centerlines`]; each row gives the Shepard-weighted centroid coordinate
    /// of the particles averaged and their Shepard-normalised velocity
    /// Σ_j V_j W_j v_j / Σ_j V_j W_j, sorted; a point without fluid in its support is left out.
    pub(crate) fn write_centerlines<const D: usize>(
        &self,
        m: &Measures<D>,
        r: &Partials,
        out: &Path,
    ) -> SphResult<()> {
        let Some((lo, hi)) = &m.centerline else {
            return Ok(());
        };
        let mut values = r.sums.chunks_exact(1 + 2 * D);
        // line k: along axis `along`, through the middle of the other axis; velocity component
        // `along ^ 1` (u on the vertical line, v on the horizontal one)
        for ((along, points), (name, header)) in centre_lines(lo, hi, m.dp).into_iter().zip([
            ("centerline_u.csv", ["y", "u"]),
            ("centerline_v.csv", ["x", "v"]),
        ]) {
            let across = 1 - along;
            let mut rows: Vec<[f64; 2]> = points
                .iter()
                .filter_map(|_| {
                    let v = values.next()?;
                    (v[0] > 0.0).then(|| [v[1 + along] / v[0], v[1 + D + across] / v[0]])
                })
                .collect();
            rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
            let mut w = CsvWriter::create(out.join(name), &header).map_err(io_err)?;
            for r in rows {
                w.write_row(&r).map_err(io_err)?;
            }
        }
        Ok(())
    }

    /// Whether a profile is due at `t` (so that devices copy particles back only then).
    pub(crate) fn profile_wanted(&self, t: f64, last: bool) -> bool {
        self.profile.is_some()
            && (last || self.profile_due.first().is_some_and(|&tp| t >= tp - 1e-12))
    }

    /// Write the velocity profile of [`Measurement::Profile`]'s sums (the mean u of each
    /// layer with fluid) and drop the profile times reached.
    pub(crate) fn write_profile<const D: usize>(
        &mut self,
        m: &Measures<D>,
        r: &Partials,
        t: f64,
    ) -> SphResult<()> {
        let Some(w) = &mut self.profile else {
            return Ok(());
        };
        while self.profile_due.first().is_some_and(|&tp| t >= tp - 1e-12) {
            self.profile_due.remove(0);
        }
        for (k, layer) in r.sums.chunks_exact(2).enumerate() {
            if layer[1] > 0.0 {
                let y = m.y_lo + (k as f64 + 0.5) * m.dp;
                w.write_row(&[t, y, layer[0] / layer[1]]).map_err(io_err)?;
            }
        }
        Ok(())
    }

    /// Write a row of `front.csv`, `decay.csv` and `hydrostatic.csv` (each that is on) from
    /// [`Measurement::Observables`]'s sums and maxima; returns the counts.
    pub(crate) fn observe<const D: usize>(
        &mut self,
        m: &Measures<D>,
        r: &Partials,
        t: f64,
    ) -> SphResult<Counts> {
        let [n_all, n_fluid, e_kin, l1_err, l1_norm, sw, sp, sy] = r.sums[..] else {
            unreachable!("the sums of Measurement::Observables")
        };
        let [front, vmax, level] = r.maxes[..] else {
            unreachable!("the maxima of Measurement::Observables")
        };
        if let Some(w) = &mut self.front {
            // Leading edge: the farthest fluid particle plus half a spacing (its own extent), so
            // that the front is exactly the column width a at t = 0.
            w.write_row(&[t, front + 0.5 * m.dp - m.x_wall])
                .map_err(io_err)?;
        }
        if let Some(w) = &mut self.decay {
            match &m.taylor_green {
                Some(_) => w.write_row(&[t, e_kin, vmax, l1_err / l1_norm]),
                None => w.write_row(&[t, e_kin, vmax]),
            }
            .map_err(io_err)?;
        }
        if let Some(w) = &mut self.hydro {
            // Bottom pressure: Shepard average of p and of y over fluid particles around the
            // probe at the floor centre, extrapolated to the floor with the hydrostatic gradient
            // p(y_floor) ≈ p̄ + ρ0 g (ȳ − y_floor).
            let p_bottom = if sw > 0.0 {
                sp / sw + m.rho0 * m.g * (sy / sw - m.y_floor)
            } else {
                f64::NAN
            };
            let level = level + 0.5 * m.dp - m.y_floor;
            w.write_row(&[t, p_bottom, level, e_kin]).map_err(io_err)?;
        }
        Ok(Counts {
            particles: n_all as usize,
            fluid: n_fluid as usize,
        })
    }
}

impl Partials {
    /// The counts and fluid mass of [`Measurement::Totals`]'s sums.
    pub(crate) fn totals(&self) -> Totals {
        Totals {
            fluid: self.sums[0] as usize,
            buffers: self.sums[1] as usize,
            particles: self.sums[2] as usize,
            fluid_mass: self.sums[3],
        }
    }
}
