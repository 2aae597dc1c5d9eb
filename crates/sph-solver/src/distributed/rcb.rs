//! Recursive coordinate bisection by particle count (Berger & Bokhari 1987): the subdomain of
//! each rank is a box, cut at the particle median along the longest side of its parent, the
//! median found from one histogram per box summed over the ranks (one reduction per level,
//! whatever the particle count).

use super::Reduce;
use sph_core::Vector;
use sph_neighbors::Periodicity;

/// Bins of the histogram a cut is read from: the cut is within 1/BINS of the box's side of
/// the count median, then interpolated inside its bin.
const BINS: usize = 1024;

/// The subdomains of the ranks: half-open boxes [lo, hi) that tile space (the outer faces are
/// infinite, or the periodic box's along periodic axes).
#[derive(Clone, Debug, PartialEq)]
pub struct Subdomains<const D: usize> {
    /// Box of each rank, by rank.
    pub boxes: Vec<(Vector<f64, D>, Vector<f64, D>)>,
    periodicity: Periodicity<f64, D>,
}

impl<const D: usize> Subdomains<D> {
    /// Cut space into `ranks` boxes holding equal shares of `points` (this rank's particles;
    /// `reduce` sums, or takes the min or max of, a slice over the ranks: the identity when
    /// `points` are every particle).
    pub fn bisect(
        points: &[Vector<f64, D>],
        ranks: usize,
        periodicity: Periodicity<f64, D>,
        reduce: &mut dyn FnMut(&mut [f64], Reduce),
    ) -> Self {
        let ranks = ranks.max(1);
        let mut root_lo = Vector::<f64, D>::repeat(f64::NEG_INFINITY);
        let mut root_hi = Vector::<f64, D>::repeat(f64::INFINITY);
        for a in 0..D {
            if periodicity.periodic[a] {
                root_lo[a] = periodicity.lo[a];
                root_hi[a] = periodicity.hi[a];
            }
        }
        // the particles' bounding box bounds the histograms
        let mut lo = vec![f64::INFINITY; D];
        let mut hi = vec![f64::NEG_INFINITY; D];
        for x in points {
            for a in 0..D {
                lo[a] = lo[a].min(x[a]);
                hi[a] = hi[a].max(x[a]);
            }
        }
        reduce(&mut lo, Reduce::Min);
        reduce(&mut hi, Reduce::Max);
        #[derive(Clone, Copy)]
        struct Node<const D: usize> {
            lo: Vector<f64, D>,
            hi: Vector<f64, D>,
            first: usize,
            count: usize,
        }
        let mut nodes = vec![Node {
            lo: root_lo,
            hi: root_hi,
            first: 0,
            count: ranks,
        }];
        // which node each point is in
        let mut node_of = vec![0usize; points.len()];
        while nodes.iter().any(|n| n.count > 1) {
            // each node to split: its axis and histogram range
            let split: Vec<(usize, usize, f64, f64)> = nodes
                .iter()
                .enumerate()
                .filter(|(_, n)| n.count > 1)
                .map(|(k, n)| {
                    let ext = |a: usize| {
                        let l = n.lo[a].max(lo[a]);
                        let h = n.hi[a].min(hi[a]);
                        (l, h)
                    };
                    let axis = (0..D)
                        .max_by(|&a, &b| {
                            let (la, ha) = ext(a);
                            let (lb, hb) = ext(b);
                            (ha - la).total_cmp(&(hb - lb))
                        })
                        .unwrap_or(0);
                    let (l, h) = ext(axis);
                    (k, axis, l, h)
                })
                .collect();
            let mut slot = vec![usize::MAX; nodes.len()];
            for (s, (k, ..)) in split.iter().enumerate() {
                slot[*k] = s;
            }
            let mut hist = vec![0.0; split.len() * BINS];
            for (x, &k) in points.iter().zip(&node_of) {
                let s = slot[k];
                if s == usize::MAX {
                    continue;
                }
                let (_, axis, l, h) = split[s];
                hist[s * BINS + bin(x[axis], l, h)] += 1.0;
            }
            reduce(&mut hist, Reduce::Sum);
            let mut children = Vec::with_capacity(nodes.len() + split.len());
            let mut child_of = vec![(0usize, 0usize, 0usize, 0.0f64); nodes.len()];
            for (k, n) in nodes.iter().enumerate() {
                let s = slot[k];
                if s == usize::MAX {
                    child_of[k] = (children.len(), children.len(), 0, 0.0);
                    children.push(*n);
                    continue;
                }
                let (_, axis, l, h) = split[s];
                let hs = &hist[s * BINS..(s + 1) * BINS];
                let left_ranks = n.count / 2;
                let total: f64 = hs.iter().sum();
                let target = total * left_ranks as f64 / n.count as f64;
                let cut = median_cut(hs, target, l, h);
                let (mut lhi, mut rlo) = (n.hi, n.lo);
                lhi[axis] = cut;
                rlo[axis] = cut;
                child_of[k] = (children.len(), children.len() + 1, axis, cut);
                children.push(Node {
                    lo: n.lo,
                    hi: lhi,
                    first: n.first,
                    count: left_ranks,
                });
                children.push(Node {
                    lo: rlo,
                    hi: n.hi,
                    first: n.first + left_ranks,
                    count: n.count - left_ranks,
                });
            }
            for (x, k) in points.iter().zip(node_of.iter_mut()) {
                let (left, right, axis, cut) = child_of[*k];
                *k = if left == right || x[axis] < cut {
                    left
                } else {
                    right
                };
            }
            nodes = children;
        }
        nodes.sort_by_key(|n| n.first);
        Self {
            boxes: nodes.into_iter().map(|n| (n.lo, n.hi)).collect(),
            periodicity,
        }
    }

    /// Subdomains from their boxes (as [`boxes`](Self::boxes) holds them, by rank).
    pub fn from_boxes(
        boxes: Vec<(Vector<f64, D>, Vector<f64, D>)>,
        periodicity: Periodicity<f64, D>,
    ) -> Self {
        Self { boxes, periodicity }
    }

    /// The rank whose box holds `x` (the nearest box for a point outside all of them, which
    /// only a periodic coordinate a rounding error outside its box can be).
    pub fn owner(&self, x: &Vector<f64, D>) -> usize {
        let inside = |(lo, hi): &(Vector<f64, D>, Vector<f64, D>)| {
            (0..D).all(|a| x[a] >= lo[a] && x[a] < hi[a])
        };
        self.boxes.iter().position(inside).unwrap_or_else(|| {
            (0..self.boxes.len())
                .min_by(|&a, &b| self.distance(x, a).total_cmp(&self.distance(x, b)))
                .unwrap_or(0)
        })
    }

    /// Distance between the boxes of ranks `a` and `b` (the nearest periodic images along
    /// periodic axes): no point of one lies nearer than this to the other.
    pub fn box_distance(&self, a: usize, b: usize) -> f64 {
        let ((lo_a, hi_a), (lo_b, hi_b)) = (&self.boxes[a], &self.boxes[b]);
        let mut d2 = 0.0;
        for k in 0..D {
            // the outer faces are ±∞, which the gaps take without a NaN (lo < ∞, hi > −∞)
            let gap = |shift: f64| {
                (lo_b[k] + shift - hi_a[k])
                    .max(lo_a[k] - hi_b[k] - shift)
                    .max(0.0)
            };
            let mut d = gap(0.0);
            if self.periodicity.periodic[k] {
                let l = self.periodicity.length(k);
                d = d.min(gap(l)).min(gap(-l));
            }
            d2 += d * d;
        }
        d2.sqrt()
    }

    /// The ranks whose boxes lie nearer than `width` to the box of `rank`, ascending: the
    /// only ranks a halo of that width exchanges particles with. Symmetric, as
    /// [`box_distance`](Self::box_distance) is.
    pub fn neighbors(&self, rank: usize, width: f64) -> Vec<usize> {
        (0..self.boxes.len())
            .filter(|&r| r != rank && self.box_distance(rank, r) < width)
            .collect()
    }

    /// Distance from `x` to the box of `rank` (the nearest periodic image along periodic axes).
    pub fn distance(&self, x: &Vector<f64, D>, rank: usize) -> f64 {
        let (lo, hi) = &self.boxes[rank];
        let mut d2 = 0.0;
        for a in 0..D {
            let gap = |c: f64| (lo[a] - c).max(c - hi[a]).max(0.0);
            let mut d = gap(x[a]);
            if self.periodicity.periodic[a] {
                let l = self.periodicity.length(a);
                d = d.min(gap(x[a] - l)).min(gap(x[a] + l));
            }
            d2 += d * d;
        }
        d2.sqrt()
    }
}

fn bin(c: f64, l: f64, h: f64) -> usize {
    if !(h > l) {
        return 0;
    }
    (((c - l) / (h - l) * BINS as f64) as usize).min(BINS - 1)
}

/// The coordinate below which `target` of the histogram's counts lie, interpolated inside
/// the bin that crosses it.
fn median_cut(hist: &[f64], target: f64, l: f64, h: f64) -> f64 {
    let width = (h - l) / BINS as f64;
    let mut below = 0.0;
    for (b, &c) in hist.iter().enumerate() {
        if below + c >= target && c > 0.0 {
            let f = ((target - below) / c).clamp(0.0, 1.0);
            return l + (b as f64 + f) * width;
        }
        below += c;
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    type V2 = Vector<f64, 2>;

    fn lattice(nx: usize, ny: usize) -> Vec<V2> {
        (0..nx * ny)
            .map(|k| V2::new((k % nx) as f64 + 0.5, (k / nx) as f64 + 0.5))
            .collect()
    }

    #[test]
    fn bisection_balances_counts_and_tiles_space() {
        let pts = lattice(120, 40);
        for ranks in [1, 2, 3, 4, 5, 8] {
            let s = Subdomains::bisect(&pts, ranks, Periodicity::none(), &mut |_, _| {});
            assert_eq!(s.boxes.len(), ranks);
            let mut count = vec![0usize; ranks];
            for x in &pts {
                count[s.owner(x)] += 1;
            }
            // one lattice column of 40 particles is the finest cut a lattice allows
            let ideal = pts.len() / ranks;
            for c in &count {
                assert!(
                    c.abs_diff(ideal) <= 40 * ranks.ilog2().max(1) as usize,
                    "{ranks} ranks: {count:?}"
                );
            }
            // every point in exactly one box
            for x in &pts {
                let n = s
                    .boxes
                    .iter()
                    .filter(|(lo, hi)| (0..2).all(|a| x[a] >= lo[a] && x[a] < hi[a]))
                    .count();
                assert_eq!(n, 1);
            }
        }
    }

    /// Four strips side by side: each strip's neighbours are the strips next to it (and,
    /// periodic, the strips across the periodic face), never one two strips away.
    #[test]
    fn neighbours_are_the_boxes_within_the_width() {
        let inf = f64::INFINITY;
        let strips: Vec<(V2, V2)> = (0..4)
            .map(|k| {
                let lo = if k == 0 { -inf } else { k as f64 };
                let hi = if k == 3 { inf } else { k as f64 + 1.0 };
                (V2::new(lo, -inf), V2::new(hi, inf))
            })
            .collect();
        let s = Subdomains::from_boxes(strips.clone(), Periodicity::none());
        assert_eq!(s.box_distance(0, 2), 1.0);
        assert_eq!(s.box_distance(2, 0), 1.0);
        assert_eq!(s.box_distance(1, 2), 0.0);
        assert_eq!(s.neighbors(0, 0.5), vec![1]);
        assert_eq!(s.neighbors(1, 0.5), vec![0, 2]);
        assert_eq!(s.neighbors(3, 0.5), vec![2]);
        assert_eq!(
            s.neighbors(0, 1.5),
            vec![1, 2],
            "a wide halo reaches two strips"
        );
        // periodic along x over [0, 4): strip 0 and strip 3 touch through the face
        let per = Periodicity::new([true, false], V2::new(0.0, 0.0), V2::new(4.0, 1.0)).unwrap();
        let mut boxes = strips;
        boxes[0].0.x = 0.0;
        boxes[3].1.x = 4.0;
        let s = Subdomains::from_boxes(boxes, per);
        assert_eq!(s.box_distance(0, 3), 0.0);
        assert_eq!(s.neighbors(0, 0.5), vec![1, 3]);
        assert_eq!(s.neighbors(3, 0.5), vec![0, 2]);
        assert_eq!(s.neighbors(1, 0.5), vec![0, 2]);
    }

    #[test]
    fn periodic_distance_takes_the_nearest_image() {
        let per = Periodicity::new([true, false], V2::new(0.0, 0.0), V2::new(10.0, 1.0)).unwrap();
        let pts = lattice(10, 1);
        let s = Subdomains::bisect(&pts, 2, per, &mut |_, _| {});
        // rank 0 holds [0, cut), the cut between the fifth and sixth of the points at
        // 0.5, 1.5, …: a point at x = 9.8 is 0.2 from it through the periodic face
        let cut = s.boxes[0].1.x;
        assert!(cut > 4.5 && cut <= 5.5, "cut {cut}");
        assert_eq!(
            s.boxes[0].0.x, 0.0,
            "the periodic box bounds the outer faces"
        );
        assert_eq!(s.boxes[1].1.x, 10.0);
        assert_eq!(s.owner(&V2::new(9.8, 0.5)), 1);
        assert!((s.distance(&V2::new(9.8, 0.5), 0) - 0.2).abs() < 1e-12);
        assert!((s.distance(&V2::new(4.0, 0.5), 1) - (cut - 4.0)).abs() < 1e-12);
    }
}
