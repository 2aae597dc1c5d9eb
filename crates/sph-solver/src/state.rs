//! The particle state of a run: every per-particle array the solver keeps across passes, owned
//! in one place.
//!
//! Particles are reordered by cell (for the memory locality of the pair loop), compacted when
//! open boundaries remove some, and extended when inlets create them. Each of those operations
//! is written once here and acts on every array: the list of arrays is the struct's field list,
//! destructured without `..` in its private column list and in [`ParticleState::push`], so a
//! field added to the struct and not to those lists does not compile. An array whose length is
//! neither zero (the model that fills it is off) nor the particle count is an error that names
//! it, never a silent skip.
//!
//! Buffers a pass fills and reads within one step (summation-density output, the shifting
//! displacements, the pair loop's spill chunks) are not state and live in the solver's
//! scratch: nothing permutes them, and no pass reads them after a re-sort.

use sph_core::{
    retain_by_mask, Matrix, ParticleKind, Particles, PermuteScratch, Real, SphError, SphResult,
    Vector,
};

/// Zone index of particles that are in no open-boundary buffer.
pub const NO_ZONE: u8 = u8::MAX;

/// Every per-particle array of a run.
///
/// The arrays after `particles` and `ids` are the solver's: required ones have one entry per
/// particle; optional ones (marked so) are empty while no model uses them and one entry per
/// particle once a pass fills them.
#[derive(Clone, Debug)]
pub struct ParticleState<T: Real, const D: usize> {
    /// The physical fields: position, velocity, density, mass, pressure, kind, wall normal.
    pub particles: Particles<T, D>,
    /// Original (scene) index of each particle; particles an inlet creates get new ones.
    pub ids: Vec<u32>,
    /// Speed of sound c_i from the equation of state, kept with the pressure.
    pub sound: Vec<T>,
    /// Acceleration Dv/Dt of the last force evaluation (gravity included).
    pub acc: Vec<Vector<T, D>>,
    /// Density rate Dρ/Dt of the last force or density evaluation.
    pub drho: Vec<T>,
    /// Mass rate dm/dt (zero unless the scheme evolves masses).
    pub dmass: Vec<T>,
    /// Verlet leapfrog: velocity one step back.
    pub vel_prev: Vec<Vector<T, D>>,
    /// Verlet leapfrog: density one step back.
    pub rho_prev: Vec<T>,
    /// Verlet leapfrog: mass one step back (optional: schemes that evolve masses).
    pub mass_prev: Vec<T>,
    /// Open-boundary zone of each buffer particle, [`NO_ZONE`] for the others (optional: runs
    /// with open boundaries).
    pub zone: Vec<u8>,
    /// Velocity a wall particle carries in the pair terms (optional: no-slip or free-slip
    /// walls, [`WallVelocity`](crate::WallVelocity)); fluid entries are unused.
    pub wall_vel: Vec<Vector<T, D>>,
    /// Renormalised (⟨∇ρ⟩^L, ⟨∇v⟩^L) of fluid particles (optional: schemes whose
    /// `gradients()` ask for them).
    pub grads: Vec<(Vector<T, D>, Matrix<T, D>)>,
    /// Shifting velocity δv of the shifted transport (optional: R-ALE-SPH, `Transport::Shifted`).
    pub shift_dv: Vec<Vector<T, D>>,
    /// Kernel correction L_i, the identity for non-fluid particles (optional:
    /// [`KernelCorrection`](crate::KernelCorrection) other than none).
    pub corr: Vec<Matrix<T, D>>,
}

/// What [`ParticleState::retain`], [`ParticleState::reserve`] and
/// [`ParticleState::validate`] do to one array.
trait Column: Send {
    fn len(&self) -> usize;
    fn retain(&mut self, keep: &[bool]);
    fn reserve_total(&mut self, n: usize);
    fn truncate(&mut self, n: usize);
}

impl<X: Send> Column for Vec<X> {
    fn len(&self) -> usize {
        Vec::len(self)
    }

    fn retain(&mut self, keep: &[bool]) {
        retain_by_mask(self, keep);
    }

    fn reserve_total(&mut self, n: usize) {
        self.reserve(n.saturating_sub(Vec::len(self)));
    }

    fn truncate(&mut self, n: usize) {
        Vec::truncate(self, n);
    }
}

/// New entry k of `v` is old entry `order[k]` (an empty array, a model that is off, stays
/// empty); gathered through `tmp`, whose storage is kept for the next call.
fn gather<X: Copy>(v: &mut Vec<X>, order: &[u32], tmp: &mut Vec<X>) {
    if v.is_empty() {
        return;
    }
    tmp.clear();
    tmp.extend(order.iter().map(|&o| v[o as usize]));
    std::mem::swap(v, tmp);
}

/// Reusable buffers of [`ParticleState::permute`], one per element type, so that re-sorting
/// every step allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct StateScratch<T: Real, const D: usize> {
    particles: PermuteScratch<T, D>,
    ids: Vec<u32>,
    zone: Vec<u8>,
    scalar: Vec<T>,
    vector: Vec<Vector<T, D>>,
    matrix: Vec<Matrix<T, D>>,
    grads: Vec<(Vector<T, D>, Matrix<T, D>)>,
}

/// The values a new particle starts with.
#[derive(Clone, Copy, Debug)]
pub struct NewParticle<T: Real, const D: usize> {
    /// Position.
    pub pos: Vector<T, D>,
    /// Velocity.
    pub vel: Vector<T, D>,
    /// Density.
    pub rho: T,
    /// Mass.
    pub mass: T,
    /// Kind.
    pub kind: ParticleKind,
    /// Id.
    pub id: u32,
    /// Speed of sound at its density.
    pub sound: T,
    /// Open-boundary zone ([`NO_ZONE`] for none).
    pub zone: u8,
}

impl<T: Real, const D: usize> ParticleState<T, D> {
    /// The state of `particles`, with ids 0..n, required arrays zeroed (the leapfrog history is
    /// the current state) and optional arrays off.
    pub fn new(particles: Particles<T, D>) -> Self {
        let n = particles.len();
        Self {
            ids: (0..n as u32).collect(),
            sound: vec![T::zero(); n],
            acc: vec![Vector::zeros(); n],
            drho: vec![T::zero(); n],
            dmass: vec![T::zero(); n],
            vel_prev: particles.vel.clone(),
            rho_prev: particles.rho.clone(),
            mass_prev: Vec::new(),
            zone: Vec::new(),
            wall_vel: Vec::new(),
            grads: Vec::new(),
            shift_dv: Vec::new(),
            corr: Vec::new(),
            particles,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Every array after `particles`, by name, and whether it is optional.
    fn columns(&mut self) -> [(&'static str, bool, &mut dyn Column); 13] {
        // No `..`: a new field must be listed here (and in `push`) to compile.
        let Self {
            particles: _,
            ids,
            sound,
            acc,
            drho,
            dmass,
            vel_prev,
            rho_prev,
            mass_prev,
            zone,
            wall_vel,
            grads,
            shift_dv,
            corr,
        } = self;
        [
            ("ids", false, ids),
            ("sound", false, sound),
            ("acc", false, acc),
            ("drho", false, drho),
            ("dmass", false, dmass),
            ("vel_prev", false, vel_prev),
            ("rho_prev", false, rho_prev),
            ("mass_prev", true, mass_prev),
            ("zone", true, zone),
            ("wall_vel", true, wall_vel),
            ("grads", true, grads),
            ("shift_dv", true, shift_dv),
            ("corr", true, corr),
        ]
    }

    /// Check that every required array has one entry per particle and every optional one
    /// none or one per particle; the error names the array.
    pub fn validate(&mut self) -> SphResult<()> {
        self.particles.validate()?;
        let n = self.len();
        for (field, optional, c) in self.columns() {
            let len = c.len();
            if len != n && !(optional && len == 0) {
                return Err(SphError::LengthMismatch {
                    field,
                    found: len,
                    expected: n,
                });
            }
        }
        Ok(())
    }

    /// Reorder every array so that new particle k is old particle `order[k]`.
    pub fn permute(&mut self, order: &[u32], scratch: &mut StateScratch<T, D>) -> SphResult<()> {
        self.validate()?;
        // No `..`: a new field must be listed here too.
        let Self {
            particles,
            ids,
            sound,
            acc,
            drho,
            dmass,
            vel_prev,
            rho_prev,
            mass_prev,
            zone,
            wall_vel,
            grads,
            shift_dv,
            corr,
        } = self;
        particles.permute(order, &mut scratch.particles)?;
        gather(ids, order, &mut scratch.ids);
        gather(zone, order, &mut scratch.zone);
        for v in [sound, drho, dmass, rho_prev, mass_prev] {
            gather(v, order, &mut scratch.scalar);
        }
        for v in [acc, vel_prev, wall_vel, shift_dv] {
            gather(v, order, &mut scratch.vector);
        }
        gather(corr, order, &mut scratch.matrix);
        gather(grads, order, &mut scratch.grads);
        Ok(())
    }

    /// Keep the particles whose `keep` flag is true, in order, in every array.
    pub fn retain(&mut self, keep: &[bool]) -> SphResult<()> {
        self.validate()?;
        if keep.len() != self.len() {
            return Err(SphError::LengthMismatch {
                field: "keep",
                found: keep.len(),
                expected: self.len(),
            });
        }
        self.particles.retain_mask(keep);
        for (_, _, c) in self.columns() {
            if c.len() > 0 {
                c.retain(keep);
            }
        }
        Ok(())
    }

    /// Set aside storage for `extra` more particles in every array in use.
    pub fn reserve(&mut self, extra: usize) {
        let n = self.len() + extra;
        let p = &mut self.particles;
        for v in [&mut p.rho, &mut p.mass, &mut p.pressure] {
            v.reserve(n.saturating_sub(v.len()));
        }
        for v in [&mut p.pos, &mut p.vel, &mut p.normal] {
            v.reserve(n.saturating_sub(v.len()));
        }
        p.kind.reserve(n.saturating_sub(p.kind.len()));
        for (_, optional, c) in self.columns() {
            if !optional || c.len() > 0 {
                c.reserve_total(n);
            }
        }
    }

    /// Append a particle to every array: its leapfrog history is its own state, its rates
    /// zero, and the fields of the pre-passes neutral until the next pass fills them.
    pub fn push(&mut self, q: NewParticle<T, D>) {
        let Self {
            particles,
            ids,
            sound,
            acc,
            drho,
            dmass,
            vel_prev,
            rho_prev,
            mass_prev,
            zone,
            wall_vel,
            grads,
            shift_dv,
            corr,
        } = self;
        let on = |len: usize| len > 0;
        if on(mass_prev.len()) {
            mass_prev.push(q.mass);
        }
        if on(zone.len()) {
            zone.push(q.zone);
        }
        if on(wall_vel.len()) {
            wall_vel.push(q.vel);
        }
        if on(grads.len()) {
            grads.push((Vector::zeros(), Matrix::zeros()));
        }
        if on(shift_dv.len()) {
            shift_dv.push(Vector::zeros());
        }
        if on(corr.len()) {
            corr.push(Matrix::identity());
        }
        particles.push(q.pos, q.vel, q.rho, q.mass, q.kind);
        ids.push(q.id);
        sound.push(q.sound);
        acc.push(Vector::zeros());
        drho.push(T::zero());
        dmass.push(T::zero());
        vel_prev.push(q.vel);
        rho_prev.push(q.rho);
    }
}

/// The entries of `v` at `idx`, in that order (an array that is off stays off).
fn pick<X: Copy>(v: &[X], idx: &[u32]) -> Vec<X> {
    if v.is_empty() {
        return Vec::new();
    }
    idx.iter().map(|&i| v[i as usize]).collect()
}

/// `a` (of `na` particles) followed by `b` (of `nb`): an array in use on one side only is an
/// error, unless the other side has no particles.
fn concat<X>(
    field: &'static str,
    a: &mut Vec<X>,
    na: usize,
    b: Vec<X>,
    nb: usize,
) -> SphResult<()> {
    match (a.len(), b.len()) {
        (x, y) if x == na && y == nb => a.extend(b),
        (_, 0) if nb == 0 => {}
        (0, y) if na == 0 && y == nb => *a = b,
        (0, 0) => {}
        (found, _) => {
            return Err(SphError::LengthMismatch {
                field,
                found,
                expected: na,
            })
        }
    }
    Ok(())
}

impl<T: Real, const D: usize> ParticleState<T, D> {
    /// The particles at `idx`, in that order, with every array in use (a domain-decomposed
    /// run sends them to another rank: halos and migration).
    pub fn select(&self, idx: &[u32]) -> Self {
        // No `..`: a new field must be listed here too.
        let Self {
            particles,
            ids,
            sound,
            acc,
            drho,
            dmass,
            vel_prev,
            rho_prev,
            mass_prev,
            zone,
            wall_vel,
            grads,
            shift_dv,
            corr,
        } = self;
        let Particles {
            pos,
            vel,
            rho,
            mass,
            pressure,
            kind,
            normal,
        } = particles;
        Self {
            particles: Particles {
                pos: pick(pos, idx),
                vel: pick(vel, idx),
                rho: pick(rho, idx),
                mass: pick(mass, idx),
                pressure: pick(pressure, idx),
                kind: pick(kind, idx),
                normal: pick(normal, idx),
            },
            ids: pick(ids, idx),
            sound: pick(sound, idx),
            acc: pick(acc, idx),
            drho: pick(drho, idx),
            dmass: pick(dmass, idx),
            vel_prev: pick(vel_prev, idx),
            rho_prev: pick(rho_prev, idx),
            mass_prev: pick(mass_prev, idx),
            zone: pick(zone, idx),
            wall_vel: pick(wall_vel, idx),
            grads: pick(grads, idx),
            shift_dv: pick(shift_dv, idx),
            corr: pick(corr, idx),
        }
    }

    /// Keep the first `n` particles in every array in use.
    pub fn truncate(&mut self, n: usize) {
        self.particles.truncate(n);
        for (_, _, c) in self.columns() {
            c.truncate(n);
        }
    }

    /// Append `other`'s particles after this state's, in every array. An array in use on one
    /// side and off on the other is an error naming it (unless one side has no particles).
    pub fn append(&mut self, other: Self) -> SphResult<()> {
        let (na, nb) = (self.len(), other.len());
        // No `..`: a new field must be listed here too.
        let Self {
            particles,
            ids,
            sound,
            acc,
            drho,
            dmass,
            vel_prev,
            rho_prev,
            mass_prev,
            zone,
            wall_vel,
            grads,
            shift_dv,
            corr,
        } = other;
        let Particles {
            pos,
            vel,
            rho,
            mass,
            pressure,
            kind,
            normal,
        } = particles;
        let p = &mut self.particles;
        concat("pos", &mut p.pos, na, pos, nb)?;
        concat("vel", &mut p.vel, na, vel, nb)?;
        concat("rho", &mut p.rho, na, rho, nb)?;
        concat("mass", &mut p.mass, na, mass, nb)?;
        concat("pressure", &mut p.pressure, na, pressure, nb)?;
        concat("kind", &mut p.kind, na, kind, nb)?;
        concat("normal", &mut p.normal, na, normal, nb)?;
        concat("ids", &mut self.ids, na, ids, nb)?;
        concat("sound", &mut self.sound, na, sound, nb)?;
        concat("acc", &mut self.acc, na, acc, nb)?;
        concat("drho", &mut self.drho, na, drho, nb)?;
        concat("dmass", &mut self.dmass, na, dmass, nb)?;
        concat("vel_prev", &mut self.vel_prev, na, vel_prev, nb)?;
        concat("rho_prev", &mut self.rho_prev, na, rho_prev, nb)?;
        concat("mass_prev", &mut self.mass_prev, na, mass_prev, nb)?;
        concat("zone", &mut self.zone, na, zone, nb)?;
        concat("wall_vel", &mut self.wall_vel, na, wall_vel, nb)?;
        concat("grads", &mut self.grads, na, grads, nb)?;
        concat("shift_dv", &mut self.shift_dv, na, shift_dv, nb)?;
        concat("corr", &mut self.corr, na, corr, nb)?;
        Ok(())
    }
}

/// Which arrays [`ParticleState::pack`] and [`ParticleState::unpack`] move: the fields a pass
/// of the step writes and the next pass reads of a neighbour (a halo refresh sends only those).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StateFields {
    /// Position and velocity.
    pub motion: bool,
    /// Density and mass.
    pub density: bool,
    /// The wall velocities of no-slip and free-slip walls (when in use).
    pub wall_velocity: bool,
    /// The support sums the pair terms read: kernel corrections, renormalised gradients and
    /// the shifting velocity (each when in use).
    pub support: bool,
}

impl StateFields {
    /// Position, velocity, density and mass: what a neighbour search and the passes after it
    /// read of a particle that moved.
    pub const STATE: Self = Self {
        motion: true,
        density: true,
        wall_velocity: false,
        support: false,
    };
    /// Density and mass alone (after summation density or a density drift).
    pub const DENSITY: Self = Self {
        motion: false,
        density: true,
        wall_velocity: false,
        support: false,
    };
    /// The support pass and the DBC wall velocities.
    pub const SUPPORT: Self = Self {
        motion: false,
        density: false,
        wall_velocity: true,
        support: true,
    };
}

fn put_reals<T: Real>(out: &mut Vec<u8>, xs: impl Iterator<Item = T>) {
    for x in xs {
        out.extend_from_slice(&x.to_f64().to_le_bytes());
    }
}

/// Reads the f64 values [`put_reals`] wrote.
struct Reals<'a> {
    bytes: &'a [u8],
}

impl Reals<'_> {
    fn next<T: Real>(&mut self) -> SphResult<T> {
        let Some((head, rest)) = self.bytes.split_first_chunk::<8>() else {
            return Err(SphError::Other("particle message: truncated".into()));
        };
        self.bytes = rest;
        Ok(T::lit(f64::from_le_bytes(*head)))
    }
}

impl<T: Real, const D: usize> ParticleState<T, D> {
    /// Append the `fields` of the particles at `idx` to `out`, as little-endian f64 (an
    /// optional array that is off is skipped, on both sides).
    pub fn pack(&self, idx: &[u32], fields: StateFields, out: &mut Vec<u8>) {
        let p = &self.particles;
        let on = |v: usize| v == self.len() && v > 0;
        for &i in idx {
            let i = i as usize;
            if fields.motion {
                put_reals(out, p.pos[i].iter().copied());
                put_reals(out, p.vel[i].iter().copied());
            }
            if fields.density {
                put_reals(out, [p.rho[i], p.mass[i]].into_iter());
            }
            if fields.wall_velocity && on(self.wall_vel.len()) {
                put_reals(out, self.wall_vel[i].iter().copied());
            }
            if fields.support {
                if on(self.corr.len()) {
                    put_reals(out, self.corr[i].iter().copied());
                }
                if on(self.grads.len()) {
                    let (g, m) = &self.grads[i];
                    put_reals(out, g.iter().copied().chain(m.iter().copied()));
                }
                if on(self.shift_dv.len()) {
                    put_reals(out, self.shift_dv[i].iter().copied());
                }
            }
        }
    }

    /// Whether [`pack`](Self::pack) writes anything of `fields` (an optional array that is off
    /// is skipped): a halo refresh with nothing to send is skipped on every rank alike, as
    /// every rank runs the same models.
    pub fn packs_any(&self, fields: StateFields) -> bool {
        let on = |v: usize| v == self.len() && v > 0;
        fields.motion
            || fields.density
            || (fields.wall_velocity && on(self.wall_vel.len()))
            || (fields.support
                && (on(self.corr.len()) || on(self.grads.len()) || on(self.shift_dv.len())))
    }

    /// Overwrite the `fields` of particles `first..first + n` with what [`pack`](Self::pack)
    /// wrote of `n` particles of a state with the same arrays in use. Errors on a message of
    /// the wrong length.
    pub fn unpack(
        &mut self,
        first: usize,
        n: usize,
        fields: StateFields,
        bytes: &[u8],
    ) -> SphResult<()> {
        let len = self.len();
        if first + n > len {
            return Err(SphError::Other(format!(
                "particle message for particles {first}..{} of {len}",
                first + n
            )));
        }
        let on = |v: usize| v == len && v > 0;
        let (wv, corr, grads, dv) = (
            on(self.wall_vel.len()),
            on(self.corr.len()),
            on(self.grads.len()),
            on(self.shift_dv.len()),
        );
        let mut r = Reals { bytes };
        let vector = |r: &mut Reals<'_>| -> SphResult<Vector<T, D>> {
            let mut v = Vector::<T, D>::zeros();
            for c in v.iter_mut() {
                *c = r.next()?;
            }
            Ok(v)
        };
        let matrix = |r: &mut Reals<'_>| -> SphResult<Matrix<T, D>> {
            let mut m = Matrix::<T, D>::zeros();
            for c in m.iter_mut() {
                *c = r.next()?;
            }
            Ok(m)
        };
        for i in first..first + n {
            let p = &mut self.particles;
            if fields.motion {
                p.pos[i] = vector(&mut r)?;
                p.vel[i] = vector(&mut r)?;
            }
            if fields.density {
                p.rho[i] = r.next()?;
                p.mass[i] = r.next()?;
            }
            if fields.wall_velocity && wv {
                self.wall_vel[i] = vector(&mut r)?;
            }
            if fields.support {
                if corr {
                    self.corr[i] = matrix(&mut r)?;
                }
                if grads {
                    self.grads[i] = (vector(&mut r)?, matrix(&mut r)?);
                }
                if dv {
                    self.shift_dv[i] = vector(&mut r)?;
                }
            }
        }
        if !r.bytes.is_empty() {
            return Err(SphError::Other(format!(
                "particle message: {} bytes left over",
                r.bytes.len()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type V2 = Vector<f64, 2>;

    fn sample(n: usize) -> ParticleState<f64, 2> {
        let mut p = Particles::new();
        for i in 0..n {
            let x = i as f64;
            p.push(
                V2::new(x, 0.0),
                V2::new(0.0, x),
                1000.0 + x,
                1.0,
                ParticleKind::Fluid,
            );
        }
        let mut s = ParticleState::new(p);
        for i in 0..n {
            s.sound[i] = 10.0 + i as f64;
        }
        s
    }

    #[test]
    fn permute_moves_every_array_in_use() {
        let mut s = sample(5);
        s.wall_vel = (0..5).map(|i| V2::new(i as f64, 1.0)).collect();
        s.corr = (0..5).map(|i| Matrix::identity() * i as f64).collect();
        let order = [3u32, 0, 4, 1, 2];
        s.permute(&order, &mut StateScratch::default()).unwrap();
        for (k, &o) in order.iter().enumerate() {
            let o = o as usize;
            assert_eq!(s.ids[k], o as u32);
            assert_eq!(s.particles.pos[k].x, o as f64);
            assert_eq!(s.sound[k], 10.0 + o as f64);
            assert_eq!(s.vel_prev[k].y, o as f64);
            assert_eq!(s.wall_vel[k].x, o as f64);
            assert_eq!(s.corr[k][(0, 0)], o as f64);
        }
        assert!(s.grads.is_empty(), "arrays that are off stay off");
    }

    #[test]
    fn an_array_of_the_wrong_length_is_an_error_not_a_skip() {
        let mut s = sample(4);
        s.wall_vel = vec![V2::zeros(); 3];
        match s.permute(&[1, 0, 3, 2], &mut StateScratch::default()) {
            Err(SphError::LengthMismatch { field, .. }) => assert_eq!(field, "wall_vel"),
            other => panic!("expected a length mismatch, got {other:?}"),
        }
        let mut s = sample(4);
        assert!(s.permute(&[0, 1], &mut StateScratch::default()).is_err());
    }

    #[test]
    fn retain_and_push_keep_the_arrays_together() {
        let mut s = sample(4);
        s.zone = vec![NO_ZONE, 0, NO_ZONE, 1];
        s.retain(&[true, false, true, true]).unwrap();
        assert_eq!(s.ids, vec![0, 2, 3]);
        assert_eq!(s.zone, vec![NO_ZONE, NO_ZONE, 1]);
        s.push(NewParticle {
            pos: V2::new(9.0, 9.0),
            vel: V2::new(1.0, 0.0),
            rho: 1001.0,
            mass: 1.0,
            kind: ParticleKind::Buffer,
            id: 42,
            sound: 20.0,
            zone: 0,
        });
        s.validate().unwrap();
        assert_eq!(s.len(), 4);
        assert_eq!((s.ids[3], s.zone[3], s.rho_prev[3]), (42, 0, 1001.0));
        assert!(s.mass_prev.is_empty());
    }
}
