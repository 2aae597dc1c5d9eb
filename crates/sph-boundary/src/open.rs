//! Open boundaries: inlet and outlet buffer zones (lecture, "open boundaries - inlet and outlet",
//! "principle of inlet condition", "water level adjustment"; Tafuni, Domínguez, Vacondio &
//! Crespo 2018, CMAME 342:604, the DualSPHysics implementation).
//!
//! A zone is a slab of [`ParticleKind::Buffer`](sph_core::ParticleKind) particles outside the
//! fluid domain, bounded by the *interface*, a plane with unit normal n_b pointing into the
//! fluid. A particle at x has the signed distance d = (x − x_b)·n_b from the interface; the
//! buffer is −L_b ≤ d < 0 (inside the zone's box across the normal), L_b its thickness. Buffer
//! particles act on fluid particles like fluid neighbours, but their own state is imposed:
//! each of velocity and pressure is fixed, or taken from the fluid at the ghost node
//! x_g = x − 2 d n_b (the particle's mirror image across the interface) with zero gradient
//! (the value at x_g) or extrapolated to first order (f_g + ∇f_g·(x − x_g)), by the same
//! kernel-corrected fit as mDBC ([`GhostMoments`](crate::GhostMoments)).
//!
//! At the end of every step ([`OpenBoundary::classify`]):
//! - an inlet buffer particle that has crossed the interface (d ≥ 0) becomes fluid, and a new
//!   buffer particle is created at x_nb = x_b + [(x_f − x_b)·n_b − L_b] n_b, with x_b the
//!   projection of the crossing particle x_f onto the interface: the new particle keeps the
//!   crossing particle's place across the normal and enters the back of the buffer, so the
//!   buffer stays full ([`OpenBoundary::spawn_position`]);
//! - a fluid particle that enters an outlet buffer becomes a buffer particle of it, and an outlet
//!   buffer particle that leaves the far side (d < −L_b) is removed;
//! - a fluid particle that flows back into an inlet buffer is removed (a negative inflow), and
//!   an outlet buffer particle that flows back across the interface becomes fluid again;
//! - with a water level (free-surface inflow), no buffer particle exists above it: new particles
//!   above the level are not created and buffer particles above it are removed, so lowering the
//!   level lowers the inflow; with [`OpenPressure::Hydrostatic`] the buffer pressure is
//!   ρ0 |g| (z_level − z).

use sph_core::{Real, SphError, SphResult, Vector};

/// Inlet (fluid enters through the zone) or outlet (fluid leaves through it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OpenKind {
    /// Buffer particles move into the domain and become fluid.
    Inlet,
    /// Fluid particles move into the buffer and are removed at its far side.
    Outlet,
}

/// How a buffer velocity is set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OpenVelocity<T: Real, const D: usize> {
    /// Prescribed velocity (a velocity inlet).
    Fixed(Vector<T, D>),
    /// The fluid velocity at the ghost node (∂v/∂n = 0 across the interface).
    ZeroGradient,
    /// First-order extrapolation from the ghost node, v_g + ∇v_g·(x − x_g).
    Extrapolated,
}

/// How a buffer pressure (hence density, through the equation of state) is set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OpenPressure<T: Real> {
    /// Prescribed gauge pressure (relative to the background pressure p0), e.g. 0 at an outlet.
    Fixed(T),
    /// Hydrostatic below the zone's water level: p = ρ0 |g| (z_level − z) (free-surface inflow).
    Hydrostatic,
    /// The fluid density at the ghost node.
    ZeroGradient,
    /// First-order extrapolation of the density from the ghost node.
    Extrapolated,
}

/// One inlet or outlet zone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpenBoundary<T: Real, const D: usize> {
    /// Inlet or outlet.
    pub kind: OpenKind,
    /// The buffer box (the scene fills it with buffer particles at the start).
    pub min: Vector<T, D>,
    /// Upper corner of the buffer box.
    pub max: Vector<T, D>,
    /// Unit normal of the interface, into the fluid (a coordinate axis, ±e_k).
    pub normal: Vector<T, D>,
    /// Velocity rule.
    pub velocity: OpenVelocity<T, D>,
    /// Pressure rule.
    pub pressure: OpenPressure<T>,
    /// Free-surface water level (height along the vertical axis `level_axis`): no buffer particle
    /// above it. `None`: the buffer is full across its box.
    pub water_level: Option<T>,
    /// Axis of the water level (the last axis, against gravity, by default).
    pub level_axis: usize,
    axis: usize,
    /// A point of the interface.
    origin: Vector<T, D>,
    width: T,
}

/// What happens to a particle at the end of a step ([`OpenBoundary::classify`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OpenEvent {
    /// Nothing changes.
    Stay,
    /// A buffer particle crosses the interface into the fluid (for an inlet a new buffer
    /// particle is due at [`OpenBoundary::spawn_position`]).
    EnterFluid,
    /// A fluid particle enters this zone's buffer and becomes a buffer particle.
    EnterBuffer,
    /// The particle leaves the simulation.
    Remove,
}

impl<T: Real, const D: usize> OpenBoundary<T, D> {
    /// A zone with buffer box [min, max] and interface normal `normal` into the fluid, which must
    /// be a coordinate axis (±e_k): the interface is the face of the box it points out of.
    pub fn new(
        kind: OpenKind,
        min: Vector<T, D>,
        max: Vector<T, D>,
        normal: Vector<T, D>,
        velocity: OpenVelocity<T, D>,
        pressure: OpenPressure<T>,
    ) -> SphResult<Self> {
        let axis = (0..D).find(|&k| normal[k] != T::zero());
        let axis = match axis {
            Some(k)
                if normal[k].abs() == T::one()
                    && (0..D).all(|c| c == k || normal[c] == T::zero()) =>
            {
                k
            }
            _ => {
                return Err(SphError::invalid(
                    "normal",
                    "an open boundary's normal must be a coordinate axis, ±e_k",
                ))
            }
        };
        if (0..D).any(|k| !(max[k] > min[k])) {
            return Err(SphError::invalid(
                "min/max",
                "an open boundary's buffer box must have max > min on every axis",
            ));
        }
        let mut origin = min;
        if normal[axis] > T::zero() {
            origin[axis] = max[axis];
        }
        Ok(Self {
            kind,
            min,
            max,
            normal,
            velocity,
            pressure,
            water_level: None,
            level_axis: D - 1,
            axis,
            origin,
            width: max[axis] - min[axis],
        })
    }

    /// With a free-surface water level along axis `axis`.
    pub fn with_water_level(mut self, level: T, axis: usize) -> Self {
        self.water_level = Some(level);
        self.level_axis = axis.min(D - 1);
        self
    }

    /// Buffer thickness L_b along the normal.
    pub fn width(&self) -> T {
        self.width
    }

    /// Signed distance d = (x − x_b)·n_b from the interface (positive in the fluid).
    #[inline]
    pub fn distance(&self, x: &Vector<T, D>) -> T {
        (x[self.axis] - self.origin[self.axis]) * self.normal[self.axis]
    }

    /// Whether x lies within the box across the normal (the zone's cross-section).
    #[inline]
    pub fn across(&self, x: &Vector<T, D>) -> bool {
        (0..D).all(|k| k == self.axis || (x[k] >= self.min[k] && x[k] <= self.max[k]))
    }

    /// Whether x lies in the buffer: −L_b ≤ d < 0 within the cross-section (and below the water
    /// level, if any).
    #[inline]
    pub fn contains(&self, x: &Vector<T, D>) -> bool {
        let d = self.distance(x);
        d < T::zero() && d >= -self.width && self.across(x) && self.below_level(x)
    }

    /// Whether x lies at or below the water level (always, without one).
    #[inline]
    pub fn below_level(&self, x: &Vector<T, D>) -> bool {
        self.water_level.is_none_or(|z| x[self.level_axis] <= z)
    }

    /// The ghost node of a buffer particle: its mirror image across the interface,
    /// x_g = x − 2 d n_b.
    #[inline]
    pub fn ghost(&self, x: &Vector<T, D>) -> Vector<T, D> {
        x - self.normal * (T::lit(2.0) * self.distance(x))
    }

    /// Where an inlet creates a new buffer particle when the buffer particle `x_f` crosses into
    /// the fluid: x_nb = x_b + [(x_f − x_b)·n_b − L_b] n_b with x_b the projection of x_f onto
    /// the interface (lecture, "principle of inlet condition"), i.e. x_f − L_b n_b.
    #[inline]
    pub fn spawn_position(&self, x_f: &Vector<T, D>) -> Vector<T, D> {
        let d = self.distance(x_f);
        let x_b = x_f - self.normal * d;
        x_b + self.normal * (d - self.width)
    }

    /// The end-of-step event of a particle at x: `buffer` says whether it is one of this zone's
    /// buffer particles (otherwise it is a fluid particle).
    pub fn classify(&self, x: &Vector<T, D>, buffer: bool) -> OpenEvent {
        let d = self.distance(x);
        if buffer {
            if !self.across(x) || !self.below_level(x) || d < -self.width {
                // out through the far side (outlet), sideways, or above the water level
                OpenEvent::Remove
            } else if d >= T::zero() {
                OpenEvent::EnterFluid
            } else {
                OpenEvent::Stay
            }
        } else if self.contains(x) {
            match self.kind {
                OpenKind::Outlet => OpenEvent::EnterBuffer,
                // back flow into an inlet: the fluid leaves through it
                OpenKind::Inlet => OpenEvent::Remove,
            }
        } else {
            OpenEvent::Stay
        }
    }

    /// The velocity a buffer particle at x takes, given the fit at its ghost node x_g
    /// (`None` when there is no fluid near the ghost: the particle keeps `current`).
    pub fn velocity_at(
        &self,
        x: &Vector<T, D>,
        fit: Option<&GhostFit<T, D>>,
        current: &Vector<T, D>,
    ) -> Vector<T, D> {
        match (self.velocity, fit) {
            (OpenVelocity::Fixed(v), _) => v,
            (OpenVelocity::ZeroGradient, Some(f)) => f.vel,
            (OpenVelocity::Extrapolated, Some(f)) => f.vel + f.grad_vel * (x - self.ghost(x)),
            (_, None) => *current,
        }
    }
}

/// The first-order fit of the fluid at a ghost node ([`GhostMoments::fit`](crate::GhostMoments::fit)):
/// density and velocity there and their gradients (zero for the Shepard fallback, marked by
/// its `status`). It is [`sph_operators::MlsFit`] under its mDBC name.
pub use sph_operators::MlsFit as GhostFit;

#[cfg(test)]
mod tests {
    use super::*;
    type V = Vector<f64, 2>;

    fn inlet() -> OpenBoundary<f64, 2> {
        OpenBoundary::new(
            OpenKind::Inlet,
            V::new(-0.4, 0.0),
            V::new(0.0, 1.0),
            V::new(1.0, 0.0),
            OpenVelocity::Fixed(V::new(1.0, 0.0)),
            OpenPressure::Extrapolated,
        )
        .unwrap()
    }

    fn outlet() -> OpenBoundary<f64, 2> {
        OpenBoundary::new(
            OpenKind::Outlet,
            V::new(3.0, 0.0),
            V::new(3.4, 1.0),
            V::new(-1.0, 0.0),
            OpenVelocity::Extrapolated,
            OpenPressure::Fixed(0.0),
        )
        .unwrap()
    }

    #[test]
    fn geometry_of_an_inlet() {
        let z = inlet();
        assert_eq!(z.width(), 0.4);
        assert_eq!(z.distance(&V::new(-0.15, 0.5)), -0.15);
        assert!(z.contains(&V::new(-0.15, 0.5)));
        assert!(!z.contains(&V::new(0.05, 0.5)));
        assert!(!z.contains(&V::new(-0.15, 1.2)));
        assert_eq!(z.ghost(&V::new(-0.15, 0.5)), V::new(0.15, 0.5));
        // the crossing particle is 0.01 past the interface: the new one is L_b behind it
        let s = z.spawn_position(&V::new(0.01, 0.35));
        assert!((s - V::new(-0.39, 0.35)).norm() < 1e-15);
        assert!(z.contains(&s));
    }

    #[test]
    fn events_of_inlet_and_outlet() {
        let z = inlet();
        assert_eq!(z.classify(&V::new(-0.1, 0.5), true), OpenEvent::Stay);
        assert_eq!(z.classify(&V::new(0.0, 0.5), true), OpenEvent::EnterFluid);
        assert_eq!(z.classify(&V::new(-0.1, 0.5), false), OpenEvent::Remove);
        assert_eq!(z.classify(&V::new(0.1, 0.5), false), OpenEvent::Stay);
        let o = outlet();
        assert!((o.distance(&V::new(2.9, 0.5)) - 0.1).abs() < 1e-14);
        assert_eq!(o.classify(&V::new(3.1, 0.5), false), OpenEvent::EnterBuffer);
        assert_eq!(o.classify(&V::new(2.9, 0.5), false), OpenEvent::Stay);
        assert_eq!(o.classify(&V::new(3.1, 0.5), true), OpenEvent::Stay);
        assert_eq!(o.classify(&V::new(3.45, 0.5), true), OpenEvent::Remove);
        assert_eq!(o.classify(&V::new(2.99, 0.5), true), OpenEvent::EnterFluid);
    }

    #[test]
    fn water_level_caps_the_buffer() {
        let z = inlet().with_water_level(0.6, 1);
        assert!(z.contains(&V::new(-0.1, 0.55)));
        assert!(!z.contains(&V::new(-0.1, 0.65)));
        assert_eq!(z.classify(&V::new(-0.1, 0.65), true), OpenEvent::Remove);
    }

    #[test]
    fn normals_must_be_axes() {
        let bad = OpenBoundary::new(
            OpenKind::Inlet,
            V::new(-0.4, 0.0),
            V::new(0.0, 1.0),
            V::new(0.6, 0.8),
            OpenVelocity::ZeroGradient,
            OpenPressure::ZeroGradient,
        );
        assert!(bad.is_err());
        let flat = OpenBoundary::new(
            OpenKind::Inlet,
            V::new(-0.4, 0.0),
            V::new(-0.4, 1.0),
            V::new(1.0, 0.0),
            OpenVelocity::ZeroGradient,
            OpenPressure::ZeroGradient,
        );
        assert!(flat.is_err());
    }

    #[test]
    fn extrapolated_velocity_is_linear() {
        let o = outlet();
        // u = 1 + 0.5 x at the ghost node x_g = 2.8 of the particle at 3.2
        let fit = GhostFit {
            rho: 1.0,
            grad_rho: V::zeros(),
            vel: V::new(1.0 + 0.5 * 2.8, 0.0),
            grad_vel: sph_core::Matrix::<f64, 2>::new(0.5, 0.0, 0.0, 0.0),
            status: sph_operators::MlsStatus::Linear,
        };
        let v = o.velocity_at(&V::new(3.2, 0.5), Some(&fit), &V::zeros());
        assert!((v[0] - (1.0 + 0.5 * 3.2)).abs() < 1e-14);
    }
}
