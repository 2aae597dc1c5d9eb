//! Structure-of-arrays particle storage with borrowed views.
//!
//! The owner/view triple follows faer's `Mat` / `MatRef` / `MatMut`: [`Particles`] owns one
//! `Vec` per field; [`ParticlesRef`] and [`ParticlesMut`] borrow the same fields as slices, so a
//! pair loop reads each field as a contiguous array and rayon can split them by particle.

use crate::{first_non_finite, Real, SphError, SphResult, Vector};

/// The role of a particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum ParticleKind {
    /// A fluid particle: moved by the scheme.
    #[default]
    Fluid = 0,
    /// A wall particle (DBC / mDBC): fixed or moved by prescribed motion, density evolved.
    Boundary = 1,
    /// An open-boundary buffer particle (inlet / outlet): values prescribed or extrapolated.
    Buffer = 2,
}

/// Owned particle storage, one array per field.
///
/// Invariant: every array has [`len`](Particles::len) entries (checked by
/// [`validate`](Particles::validate)).
#[derive(Clone, Debug, Default)]
pub struct Particles<T: Real, const D: usize> {
    /// Positions x_i (m).
    pub pos: Vec<Vector<T, D>>,
    /// Velocities v_i (m/s).
    pub vel: Vec<Vector<T, D>>,
    /// Densities ρ_i (kg/m^D).
    pub rho: Vec<T>,
    /// Masses m_i (kg).
    pub mass: Vec<T>,
    /// Pressures p_i (Pa), kept in step with ρ by the equation of state.
    pub pressure: Vec<T>,
    /// Roles.
    pub kind: Vec<ParticleKind>,
    /// Wall geometry of boundary particles: the vector from the particle to the nearest point
    /// of the wall surface (the fluid-side interface), so its direction is the wall normal
    /// pointing into the fluid and its length the distance to the surface; the mirror point
    /// (mDBC ghost node, English et al. 2021) is x_i + 2 n_i. Zero for fluid particles and for
    /// walls whose geometry is unknown.
    pub normal: Vec<Vector<T, D>>,
}

/// Read-only view of particle fields.
#[derive(Clone, Copy, Debug)]
pub struct ParticlesRef<'a, T: Real, const D: usize> {
    /// Positions.
    pub pos: &'a [Vector<T, D>],
    /// Velocities.
    pub vel: &'a [Vector<T, D>],
    /// Densities.
    pub rho: &'a [T],
    /// Masses.
    pub mass: &'a [T],
    /// Pressures.
    pub pressure: &'a [T],
    /// Roles.
    pub kind: &'a [ParticleKind],
    /// Wall normals (see [`Particles::normal`]).
    pub normal: &'a [Vector<T, D>],
}

/// Mutable view of particle fields.
#[derive(Debug)]
pub struct ParticlesMut<'a, T: Real, const D: usize> {
    /// Positions.
    pub pos: &'a mut [Vector<T, D>],
    /// Velocities.
    pub vel: &'a mut [Vector<T, D>],
    /// Densities.
    pub rho: &'a mut [T],
    /// Masses.
    pub mass: &'a mut [T],
    /// Pressures.
    pub pressure: &'a mut [T],
    /// Roles.
    pub kind: &'a mut [ParticleKind],
    /// Wall normals (see [`Particles::normal`]).
    pub normal: &'a mut [Vector<T, D>],
}

impl<T: Real, const D: usize> Particles<T, D> {
    /// Empty storage.
    pub fn new() -> Self {
        Self {
            pos: Vec::new(),
            vel: Vec::new(),
            rho: Vec::new(),
            mass: Vec::new(),
            pressure: Vec::new(),
            kind: Vec::new(),
            normal: Vec::new(),
        }
    }

    /// Empty storage with room for `n` particles in every field.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            pos: Vec::with_capacity(n),
            vel: Vec::with_capacity(n),
            rho: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            pressure: Vec::with_capacity(n),
            kind: Vec::with_capacity(n),
            normal: Vec::with_capacity(n),
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Number of particles of one kind.
    pub fn count(&self, kind: ParticleKind) -> usize {
        self.kind.iter().filter(|k| **k == kind).count()
    }

    /// Append one particle (pressure starts at zero, no wall normal).
    pub fn push(&mut self, x: Vector<T, D>, v: Vector<T, D>, rho: T, mass: T, kind: ParticleKind) {
        self.pos.push(x);
        self.vel.push(v);
        self.rho.push(rho);
        self.mass.push(mass);
        self.pressure.push(T::zero());
        self.kind.push(kind);
        self.normal.push(Vector::zeros());
    }

    /// Append one wall particle ([`ParticleKind::Boundary`]) with its geometric wall normal
    /// `normal` (see [`Particles::normal`]).
    pub fn push_wall(
        &mut self,
        x: Vector<T, D>,
        v: Vector<T, D>,
        rho: T,
        mass: T,
        normal: Vector<T, D>,
    ) {
        self.push(x, v, rho, mass, ParticleKind::Boundary);
        *self.normal.last_mut().expect("just pushed") = normal;
    }

    /// The same particles in float type `U` (rounded to nearest when `U` is narrower,
    /// exact when it is wider).
    pub fn cast<U: Real>(&self) -> Particles<U, D> {
        let mut out = Particles::<U, D>::new();
        self.cast_into(&mut out);
        out
    }

    /// [`cast`](Self::cast) into `out`, reusing its allocations.
    pub fn cast_into<U: Real>(&self, out: &mut Particles<U, D>) {
        let s = |x: &[T], y: &mut Vec<U>| {
            y.clear();
            y.extend(x.iter().map(|v| U::lit(v.to_f64())));
        };
        let v = |x: &[Vector<T, D>], y: &mut Vec<Vector<U, D>>| {
            y.clear();
            y.extend(x.iter().map(|v| v.map(|c| U::lit(c.to_f64()))));
        };
        // no `..`: a field added and not cast does not compile
        let Particles {
            pos,
            vel,
            rho,
            mass,
            pressure,
            kind,
            normal,
        } = self;
        v(pos, &mut out.pos);
        v(vel, &mut out.vel);
        s(rho, &mut out.rho);
        s(mass, &mut out.mass);
        s(pressure, &mut out.pressure);
        out.kind.clone_from(kind);
        v(normal, &mut out.normal);
    }

    /// Remove particle `i` by moving the last particle into its slot (O(1); order changes).
    pub fn swap_remove(&mut self, i: usize) {
        self.pos.swap_remove(i);
        self.vel.swap_remove(i);
        self.rho.swap_remove(i);
        self.mass.swap_remove(i);
        self.pressure.swap_remove(i);
        self.kind.swap_remove(i);
        self.normal.swap_remove(i);
    }

    /// Keep only the particles for which `keep(i)` is true, preserving order
    /// ([`retain_mask`](Self::retain_mask) with the mask of `keep`).
    pub fn retain_by_index(&mut self, keep: impl FnMut(usize) -> bool) {
        let flags: Vec<bool> = (0..self.len()).map(keep).collect();
        self.retain_mask(&flags);
    }

    /// Keep the particles whose `keep` entry is true, preserving order, without allocating
    /// (`keep` has one entry per particle).
    pub fn retain_mask(&mut self, keep: &[bool]) {
        assert_eq!(keep.len(), self.len(), "one keep flag per particle");
        retain_by_mask(&mut self.pos, keep);
        retain_by_mask(&mut self.vel, keep);
        retain_by_mask(&mut self.rho, keep);
        retain_by_mask(&mut self.mass, keep);
        retain_by_mask(&mut self.pressure, keep);
        retain_by_mask(&mut self.kind, keep);
        retain_by_mask(&mut self.normal, keep);
    }

    /// Keep the first `n` particles (all of them if there are fewer).
    pub fn truncate(&mut self, n: usize) {
        self.pos.truncate(n);
        self.vel.truncate(n);
        self.rho.truncate(n);
        self.mass.truncate(n);
        self.pressure.truncate(n);
        self.kind.truncate(n);
        self.normal.truncate(n);
    }

    /// Reorder every field so that new particle `k` is old particle `order[k]`.
    ///
    /// `scratch` is reused between calls so that a solver that sorts by cell every step does not
    /// allocate. Errors if `order` is not a permutation of `0..len`.
    pub fn permute(&mut self, order: &[u32], scratch: &mut PermuteScratch<T, D>) -> SphResult<()> {
        let n = self.len();
        if order.len() != n {
            return Err(SphError::LengthMismatch {
                field: "order",
                found: order.len(),
                expected: n,
            });
        }
        fn gather<X: Copy>(v: &mut Vec<X>, order: &[u32], tmp: &mut Vec<X>) {
            tmp.clear();
            tmp.extend(order.iter().map(|&o| v[o as usize]));
            std::mem::swap(v, tmp);
        }
        gather(&mut self.pos, order, &mut scratch.vec);
        gather(&mut self.vel, order, &mut scratch.vec);
        gather(&mut self.rho, order, &mut scratch.scalar);
        gather(&mut self.mass, order, &mut scratch.scalar);
        gather(&mut self.pressure, order, &mut scratch.scalar);
        gather(&mut self.kind, order, &mut scratch.kind);
        gather(&mut self.normal, order, &mut scratch.vec);
        Ok(())
    }

    /// Check that every field has one entry per particle.
    pub fn validate(&self) -> SphResult<()> {
        let n = self.len();
        let check = |field: &'static str, found: usize| {
            if found == n {
                Ok(())
            } else {
                Err(SphError::LengthMismatch {
                    field,
                    found,
                    expected: n,
                })
            }
        };
        check("vel", self.vel.len())?;
        check("rho", self.rho.len())?;
        check("mass", self.mass.len())?;
        check("pressure", self.pressure.len())?;
        check("kind", self.kind.len())?;
        check("normal", self.normal.len())
    }

    /// Check that positions, velocities and densities are finite; the error names the particle.
    pub fn check_finite(&self) -> SphResult<()> {
        if let Some(i) = first_non_finite(&self.pos) {
            return Err(SphError::NonFinite {
                index: i,
                field: "position",
                value: format!("{:?}", self.pos[i].as_slice()),
            });
        }
        if let Some(i) = first_non_finite(&self.vel) {
            return Err(SphError::NonFinite {
                index: i,
                field: "velocity",
                value: format!("{:?}", self.vel[i].as_slice()),
            });
        }
        if let Some(i) = self.rho.iter().position(|r| !r.is_finite()) {
            return Err(SphError::NonFinite {
                index: i,
                field: "density",
                value: format!("{}", self.rho[i]),
            });
        }
        Ok(())
    }

    /// Borrow every field read-only.
    pub fn as_ref(&self) -> ParticlesRef<'_, T, D> {
        ParticlesRef {
            pos: &self.pos,
            vel: &self.vel,
            rho: &self.rho,
            mass: &self.mass,
            pressure: &self.pressure,
            kind: &self.kind,
            normal: &self.normal,
        }
    }

    /// Borrow every field mutably.
    pub fn as_mut(&mut self) -> ParticlesMut<'_, T, D> {
        ParticlesMut {
            pos: &mut self.pos,
            vel: &mut self.vel,
            rho: &mut self.rho,
            mass: &mut self.mass,
            pressure: &mut self.pressure,
            kind: &mut self.kind,
            normal: &mut self.normal,
        }
    }

    /// Total mass Σ m_i of the particles of one kind.
    pub fn total_mass(&self, kind: ParticleKind) -> T {
        self.mass
            .iter()
            .zip(&self.kind)
            .filter(|(_, k)| **k == kind)
            .fold(T::zero(), |a, (m, _)| a + *m)
    }
}

impl<'a, T: Real, const D: usize> ParticlesRef<'a, T, D> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether the view is empty.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Volume V_i = m_i / ρ_i of particle `i`.
    #[inline(always)]
    pub fn volume(&self, i: usize) -> T {
        self.mass[i] / self.rho[i]
    }
}

/// Reusable buffers for [`Particles::permute`].
#[derive(Clone, Debug, Default)]
pub struct PermuteScratch<T: Real, const D: usize> {
    vec: Vec<Vector<T, D>>,
    scalar: Vec<T>,
    kind: Vec<ParticleKind>,
}

/// Keep the entries of a per-particle array whose `keep` flag is true, preserving order and
/// capacity (the compaction of [`Particles::retain_mask`], for arrays a solver keeps beside the
/// particles). `keep` has one flag per entry.
pub fn retain_by_mask<X>(v: &mut Vec<X>, keep: &[bool]) {
    let mut k = 0;
    v.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Particles<f64, 2> {
        let mut p = Particles::new();
        for i in 0..5 {
            let x = i as f64;
            p.push(
                Vector::<f64, 2>::new(x, -x),
                Vector::zeros(),
                1000.0 + x,
                1.0,
                if i % 2 == 0 {
                    ParticleKind::Fluid
                } else {
                    ParticleKind::Boundary
                },
            );
        }
        p
    }

    #[test]
    fn permute_moves_every_field_together() {
        let mut p = sample();
        let mut s = PermuteScratch::default();
        p.normal[4] = Vector::<f64, 2>::new(0.0, 0.5);
        p.permute(&[4, 3, 2, 1, 0], &mut s).unwrap();
        assert_eq!(p.pos[0], Vector::<f64, 2>::new(4.0, -4.0));
        assert_eq!(p.normal[0], Vector::<f64, 2>::new(0.0, 0.5));
        assert_eq!(p.normal[4], Vector::<f64, 2>::zeros());
        assert_eq!(p.rho[0], 1004.0);
        assert_eq!(p.kind[1], ParticleKind::Boundary);
        assert!(p.permute(&[0, 1], &mut s).is_err());
    }

    #[test]
    fn retain_and_counts() {
        let mut p = sample();
        assert_eq!(p.count(ParticleKind::Fluid), 3);
        p.retain_by_index(|i| i != 0);
        assert_eq!(p.len(), 4);
        assert_eq!(p.rho[0], 1001.0);
        p.validate().unwrap();
        assert_eq!(p.total_mass(ParticleKind::Boundary), 2.0);
    }

    #[test]
    fn non_finite_is_named() {
        let mut p = sample();
        p.rho[3] = f64::NAN;
        match p.check_finite() {
            Err(SphError::NonFinite { index, field, .. }) => {
                assert_eq!(index, 3);
                assert_eq!(field, "density");
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
        p.rho[3] = 1.0;
        p.pos[2].x = f64::INFINITY;
        assert!(matches!(
            p.check_finite(),
            Err(SphError::NonFinite {
                index: 2,
                field: "position",
                ..
            })
        ));
    }
}
