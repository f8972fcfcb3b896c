//! The part of an object the fingers close on, robust to a depth camera's errors: the
//! object's top found from smoothed depths, the points within the closing depth of it
//! kept, and the sparse points around their outline (strays and flying pixels) dropped;
//! then the edges the fingers meet ([`edge`]).
//!
//! Why these steps: parallel fingers meet the widest part of the object they pass, so
//! the width is that of the points within their reach, not of the whole footprint; and
//! the density that tells a stray is judged across the approach, where a camera samples
//! every surface about evenly, not in 3-D, where a surface seen edge-on is sparse (the
//! limb of a ball).

use std::borrow::Cow;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::Vector3;

mod edge;
mod grid;

pub(crate) use edge::edges;

use grid::Grid;

/// Fewest points the density filter judges; below this every point is kept.
const MIN_FILTERED: usize = 50;
/// Points sampled for the spacing, the top and the quantiles.
const SAMPLE: usize = 8192;
/// Radius across the approach within which a point's neighbours are counted, in point
/// spacings (about a dozen neighbours inside a face, half that along an edge).
const NEIGHBOUR_SPACINGS: f64 = 2.0;
/// How far along the approach a neighbour may be, metres (a camera's depth noise is
/// 0.5-2 mm at grasping range).
const NEIGHBOUR_DEPTH_M: f64 = 0.003;
/// Fewest other points within that neighbourhood for a point to be kept.
const MIN_NEIGHBOURS: u32 = 2;
/// Most of the points the stray filter may drop; past it, every point is kept.
const MAX_DROPPED_SHARE: f64 = 0.25;
/// Fewest points in a group of touching cells for the group to be kept...
const MIN_COMPONENT: f64 = 20.0;
/// ... or this share of the points, if more.
const MIN_COMPONENT_SHARE: f64 = 0.005;
/// Side of the cells whose mean depth finds the top, in point spacings.
const TOP_CELL_SPACINGS: f64 = 6.0;
/// Points further than this from their cell's mean depth are left out of it, metres (a
/// stray in front of the top; the far side of a step).
const TOP_TRIM_M: f64 = 0.005;

/// The points the fingers close on, and how finely the object was sampled.
pub(crate) struct Reach<'a> {
    /// The object's points within the closing depth of the top, without the sparse
    /// ones, flat (the caller's slice when nothing was left out).
    pub within: Cow<'a, [f64]>,
    /// Typical distance between neighbouring points across the approach, metres.
    pub spacing_m: f64,
    /// The deepest a kept point may be along the approach, metres (infinite: no limit).
    pub bottom_m: f64,
}

/// The points of `xyz` (flat) the fingers reach along the unit approach `a`: within
/// `closing_depth_m` of the top (all of them when `None`), without the sparse ones
/// (when `remove_strays`).
pub(crate) fn reach(
    xyz: &[f64],
    a: Vector3<f64>,
    closing_depth_m: Option<f64>,
    remove_strays: bool,
) -> Reach<'_> {
    let (b1, b2) = plane_basis(a);
    // The spacing and the top come from a sample: a strided one keeps a camera's
    // grid regular, its spacing scaled back by the square root of the share taken.
    let n = xyz.len() / 3;
    let sampled = sample_of(xyz);
    let sample_spacing_m = spacing(&sampled, b1, b2);
    let spacing_m = sample_spacing_m * ((sampled.len() / 3) as f64 / n as f64).sqrt();
    if closing_depth_m.is_none() && !remove_strays {
        return Reach {
            within: Cow::Borrowed(xyz),
            spacing_m,
            bottom_m: f64::INFINITY,
        };
    }
    let limit = match closing_depth_m {
        Some(d) => top(&sampled, a, b1, b2, sample_spacing_m * TOP_CELL_SPACINGS) + d,
        None => f64::INFINITY,
    };
    // The points within reach, as indices and in the frame (across, across, along).
    let (mut index, mut uvw) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for (i, p) in xyz.chunks_exact(3).enumerate() {
        let w = a.x * p[0] + a.y * p[1] + a.z * p[2];
        if w <= limit {
            index.push(i as u32);
            uvw.push([
                b1.x * p[0] + b1.y * p[1] + b1.z * p[2],
                b2.x * p[0] + b2.y * p[1] + b2.z * p[2],
                w,
            ]);
        }
    }
    if index.len() < crate::grasp::MIN_POINTS {
        return Reach {
            within: Cow::Borrowed(xyz),
            spacing_m,
            bottom_m: f64::INFINITY,
        };
    }
    let keep = if remove_strays && index.len() >= MIN_FILTERED {
        keep_dense(&uvw, spacing_m)
    } else {
        None
    };
    let mut within = Vec::with_capacity(3 * index.len());
    for (k, &i) in index.iter().enumerate() {
        if keep.as_ref().is_none_or(|keep| keep[k]) {
            within.extend_from_slice(&xyz[3 * i as usize..3 * i as usize + 3]);
        }
    }
    Reach {
        within: Cow::Owned(within),
        spacing_m,
        bottom_m: limit,
    }
}

/// Which points [`drop_sparse`] keeps, at the points' spacing or, where that would drop
/// more than [`MAX_DROPPED_SHARE`] of them, at twice or four times it: the filter is for
/// a few percent of strays among a camera's evenly spaced points, and a cloud whose
/// faces are sampled unevenly (a mesh's, some denser than others) needs a wider reach.
/// `None`: even the widest drops too many, and every point is kept.
fn keep_dense(uvw: &[[f64; 3]], spacing_m: f64) -> Option<Vec<bool>> {
    [1.0, 2.0, 4.0].into_iter().find_map(|scale| {
        let keep = drop_sparse(uvw, spacing_m * scale);
        let kept = keep.iter().filter(|k| **k).count();
        (kept as f64 >= (1.0 - MAX_DROPPED_SHARE) * uvw.len() as f64).then_some(keep)
    })
}

/// An orthonormal basis of the plane across the unit vector `a`.
pub(crate) fn plane_basis(a: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let b1 = (helper - a * a.dot(&helper)).normalize();
    (b1, a.cross(&b1))
}

/// Every `step`-th point of `xyz` (flat), at most about [`SAMPLE`] of them, flat.
fn sample_of(xyz: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(3 * SAMPLE + 3);
    for p in sample(xyz) {
        out.extend_from_slice(p);
    }
    out
}

/// Every `step`-th point, for quantiles: at most about [`SAMPLE`] of them.
fn sample(xyz: &[f64]) -> impl Iterator<Item = &[f64]> {
    let n = xyz.len() / 3;
    xyz.chunks_exact(3).step_by(n.div_ceil(SAMPLE).max(1))
}

/// The `q` quantile (0..1) of `v`, reordering it.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// The typical spacing of the points across the approach, from the median point's
/// count in cells sized from a first guess (the square root of the area of the 2-98 %
/// box of their projections per point), so that strays spread around the object, which
/// stretch the box, do not stretch the spacing.
fn spacing(xyz: &[f64], b1: Vector3<f64>, b2: Vector3<f64>) -> f64 {
    let n = xyz.len() / 3;
    let (mut u, mut v): (Vec<f64>, Vec<f64>) = sample(xyz)
        .map(|p| {
            let p = Vector3::new(p[0], p[1], p[2]);
            (b1.dot(&p), b2.dot(&p))
        })
        .unzip();
    let span = |w: &mut [f64]| (quantile(w, 0.98) - quantile(w, 0.02)) / 0.96;
    let guess = (span(&mut u) * span(&mut v) / n as f64).sqrt().max(1e-6);
    let cell_m = 2.0 * guess;
    let mut counts: CellMap<u32> = CellMap::default();
    for p in xyz.chunks_exact(3) {
        *counts.entry(cell_key(p, b1, b2, cell_m)).or_insert(0) += 1;
    }
    let typical = median_cell_count(xyz, &counts, |p| cell_key(p, b1, b2, cell_m));
    cell_m / typical.max(1.0).sqrt()
}

/// The median, over (a sample of) the points, of the count of the cell each is in.
fn median_cell_count<V: CellCount>(
    xyz: &[f64],
    cells: &CellMap<V>,
    key: impl Fn(&[f64]) -> u64,
) -> f64 {
    let mut c: Vec<f64> = sample(xyz)
        .map(|p| cells.get(&key(p)).map_or(0.0, |v| f64::from(v.count())))
        .collect();
    quantile(&mut c, 0.5)
}

/// A cell's entry that knows how many points it holds.
trait CellCount {
    fn count(&self) -> u32;
}

impl CellCount for u32 {
    fn count(&self) -> u32 {
        *self
    }
}

impl CellCount for (f64, u32) {
    fn count(&self) -> u32 {
        self.1
    }
}

/// A cheap hash for packed cell indices (a multiply folded on itself): the default
/// SipHash costs more than the rest of the filter.
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(self.0 ^ u64::from(*b));
        }
    }
    fn write_u64(&mut self, k: u64) {
        let m = u128::from(k) * 0x9E37_79B9_7F4A_7C15;
        self.0 = (m as u64) ^ ((m >> 64) as u64);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

type CellMap<V> = HashMap<u64, V, BuildHasherDefault<CellHasher>>;

/// The cell (side `cell_m`) across the approach that `p` falls in, packed.
fn cell_key(p: &[f64], b1: Vector3<f64>, b2: Vector3<f64>, cell_m: f64) -> u64 {
    let p = Vector3::new(p[0], p[1], p[2]);
    let (u, v) = ((b1.dot(&p) / cell_m).floor(), (b2.dot(&p) / cell_m).floor());
    pack(u as i64, v as i64)
}

/// Two cell indices in one key (each kept to its low 32 bits, two's complement, so
/// negative ones stay distinct; saturated casts of far strays share the edge cells).
fn pack(u: i64, v: i64) -> u64 {
    ((u as u64) << 32) | (v as u64 & 0xFFFF_FFFF)
}

/// Which of the points (in the frame across, across and along the approach) to keep:
/// those with at least [`MIN_NEIGHBOURS`] others in their cell ([`NEIGHBOUR_SPACINGS`]
/// point spacings across, [`NEIGHBOUR_DEPTH_M`] or twice the other side along) or,
/// short of that, within that reach, and in a group of touching cells of at least
/// [`MIN_COMPONENT`] points or [`MIN_COMPONENT_SHARE`] of them. A surface has
/// neighbours at its own depth, even one seen edge-on (along the outline); a stray or
/// a flying pixel, off the surface in depth, has none, and a few strays that happen to
/// be each other's neighbours make a small group of their own.
fn drop_sparse(uvw: &[[f64; 3]], spacing_m: f64) -> Vec<bool> {
    let r = spacing_m * NEIGHBOUR_SPACINGS;
    let h = NEIGHBOUR_DEPTH_M.max(2.0 * r);
    let (lo, hi) = bulk_bounds(uvw, [r, r, h]);
    let grid = Grid::new(uvw, [r, r, h], lo, hi);
    let dense: Vec<bool> = (0..uvw.len())
        .map(|i| grid.has_neighbours(uvw, i, r, h, MIN_NEIGHBOURS))
        .collect();
    grid.in_big_groups(&dense, MIN_COMPONENT, MIN_COMPONENT_SHARE)
}

/// A box around the bulk of the points: their 1-99 % range grown by a tenth on each side
/// and by two cells (points beyond it are strays far from the object).
fn bulk_bounds(uvw: &[[f64; 3]], cell: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let step = uvw.len().div_ceil(SAMPLE).max(1);
    let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
    for k in 0..3 {
        let mut c: Vec<f64> = uvw.iter().step_by(step).map(|q| q[k]).collect();
        let (q0, q1) = (quantile(&mut c, 0.01), quantile(&mut c, 0.99));
        let grow = (q1 - q0) / 10.0 + 2.0 * cell[k];
        (lo[k], hi[k]) = (q0 - grow, q1 + grow);
    }
    (lo, hi)
}

/// The object's top along `a`: the least mean depth over cells (side `cell_m`, across
/// the approach) holding at least half as many points as the median point's, each mean
/// taken again without the points more than [`TOP_TRIM_M`] from it; so neither one
/// stray in front of the object nor a cell at its edge, seen in part, moves it.
fn top(xyz: &[f64], a: Vector3<f64>, b1: Vector3<f64>, b2: Vector3<f64>, cell_m: f64) -> f64 {
    let depth = |p: &[f64]| a.dot(&Vector3::new(p[0], p[1], p[2]));
    let mut cells: CellMap<(f64, u32)> = CellMap::default();
    for p in xyz.chunks_exact(3) {
        let e = cells.entry(cell_key(p, b1, b2, cell_m)).or_insert((0.0, 0));
        e.0 += depth(p);
        e.1 += 1;
    }
    let mut trimmed: CellMap<(f64, u32)> = CellMap::default();
    for p in xyz.chunks_exact(3) {
        let key = cell_key(p, b1, b2, cell_m);
        let (sum, n) = cells.get(&key).copied().unwrap_or((0.0, 1));
        let d = depth(p);
        if (d - sum / f64::from(n)).abs() <= TOP_TRIM_M {
            let e = trimmed.entry(key).or_insert((0.0, 0));
            e.0 += d;
            e.1 += 1;
        }
    }
    let full = median_cell_count(xyz, &cells, |p| cell_key(p, b1, b2, cell_m)) / 2.0;
    trimmed
        .values()
        .filter(|c| f64::from(c.1) >= full)
        .map(|c| c.0 / f64::from(c.1))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A 40 x 60 mm face on a 0.4 mm grid at depth 0.3 m, with `strays` random points.
    fn face(strays: usize) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut xyz = Vec::new();
        for i in 0..=100 {
            for j in 0..=150 {
                xyz.extend([i as f64 * 0.0004 - 0.02, j as f64 * 0.0004 - 0.03, 0.3]);
            }
        }
        for _ in 0..strays {
            xyz.extend([
                rng.gen_range(-0.05..0.05),
                rng.gen_range(-0.06..0.06),
                rng.gen_range(0.25..0.35),
            ]);
        }
        xyz
    }

    #[test]
    fn strays_go_and_the_face_stays() {
        let clean = face(0);
        let noisy = face(760); // 5 %
        let r = reach(&noisy, Vector3::z(), None, true);
        // The strays spread the 2-98 % box a little beyond the face.
        assert!((r.spacing_m - 0.0004).abs() < 0.0001, "{}", r.spacing_m);
        // Strays over the face hide among its points; none beside it is left.
        let n = clean.len() / 3;
        let kept = r.within.len() / 3;
        assert!(
            kept >= n && kept <= n + 150,
            "{kept} of {n} + 760 strays kept"
        );
        for k in [0, 1] {
            let c: Vec<f64> = r.within.chunks_exact(3).map(|p| p[k]).collect();
            let (lo, hi) = c
                .iter()
                .fold((1.0f64, -1.0f64), |(l, h), x| (l.min(*x), h.max(*x)));
            let size = [0.04, 0.06][k];
            assert!((hi - lo - size).abs() < 0.0002, "{}", hi - lo);
        }
    }

    #[test]
    fn the_top_is_not_fooled_by_a_point_above_it() {
        let mut xyz = face(0);
        xyz.extend([0.0, 0.0, 0.2, 0.001, 0.0, 0.29]);
        let (b1, b2) = plane_basis(Vector3::z());
        let t = top(&xyz, Vector3::z(), b1, b2, 0.0024);
        assert!((t - 0.3).abs() < 1e-12, "{t}");
    }

    #[test]
    fn only_points_within_the_closing_depth_are_reached() {
        // A 20 mm wide face on top of a 60 mm wide one 40 mm lower (a step).
        let mut xyz = face(0);
        for p in xyz.chunks_exact_mut(3) {
            if p[0].abs() > 0.01 {
                p[2] = 0.34;
            }
        }
        let r = reach(&xyz, Vector3::z(), Some(0.03), true);
        let wide = r
            .within
            .chunks_exact(3)
            .filter(|p| p[0].abs() > 0.0101)
            .count();
        assert_eq!(wide, 0);
        assert_eq!(
            reach(&xyz, Vector3::z(), None, true).within.len(),
            xyz.len()
        );
    }

    #[test]
    fn far_strays_do_not_overflow_the_grid() {
        let mut xyz = face(0);
        xyz.extend([1e9, -1e9, 0.3, -1e12, 0.0, 0.3]);
        let r = reach(&xyz, Vector3::z(), Some(0.03), true);
        assert_eq!(r.within.len(), face(0).len());
    }
}
