//! Where the fingers meet each side of the object, from the outline of its points and
//! the profile of its edge rather than from its single outermost point.
//!
//! Why: the outermost of many noisy points along a straight edge stands out of it by
//! about three times the noise across the approach, while on a curved outline (a ball's)
//! only a few pixel rows come near the widest point and the outermost falls short of it
//! by up to a pixel. A curve fitted to the outermost point of each slice along the
//! object, lifted by a high quantile of the slices' offsets from it, is right on both.
//! And a camera above a ball or a lying can sees its outline a few millimetres above the
//! widest line (the rays there graze the surface): the profile of the edge, fitted with
//! a circle, is followed down to where the surface turns vertical or the fingers stop.

use nalgebra::{Matrix3, Vector3};

/// Slices whose outermost point is within this of the outline's top are fitted, metres.
const BAND_M: f64 = 0.001;
/// Quantile of the slices' outermost points that sets the outline's top, before the fit.
const TOP_QUANTILE: f64 = 0.9;
/// Quantile of the fitted slices' offsets from the curve that sets the edge: high, since
/// a sample can fall inside the outline but not out of it, and short of 1, since a
/// flying pixel or a noisy point can.
const EDGE_QUANTILE: f64 = 0.97;
/// Fewest slices (and profile points) a fit is made from.
const MIN_FIT: usize = 5;
/// Points within this of the edge across the approach make its profile, metres.
const PROFILE_BAND_M: f64 = 0.012;
/// Depth bins of the profile, metres.
const PROFILE_BIN_M: f64 = 0.0005;
/// Fewest depth bins a profile must span to be fitted (a flat face spans one).
const MIN_PROFILE_BINS: f64 = 6.0;
/// Most RMS distance of the profile from its circle, in point spacings, for the circle
/// to be followed (a depth camera's noise makes a profile too rough to extrapolate).
const PROFILE_FIT_SPACINGS: f64 = 0.4;
/// Most the profile's circle may put the edge beyond the outline's, metres.
const MAX_LIMB_GAIN_M: f64 = 0.0015;
/// How much longer than the other an in-plane axis may be and still be modelled: the
/// model moves an edge out by at most [`MAX_LIMB_GAIN_M`] and a little more, so a longer
/// axis cannot become the closing one.
const BOTH_WITHIN_M: f64 = 0.004;

/// The least and greatest offset from `c` along each of the two in-plane `axes` (the
/// third is the approach) at which the fingers would touch the points (flat), given the
/// points' extents along the three (`lo..hi`, the outermost points), their spacing and
/// the deepest the fingers reach along the approach (metres): `(least, greatest)` for the
/// two. An axis whose extent is more than [`BOTH_WITHIN_M`] longer than the other's
/// cannot become the closing axis and keeps its outermost points.
pub(crate) fn edges(
    xyz: &[f64],
    c: Vector3<f64>,
    axes: &[Vector3<f64>; 3],
    (lo, hi): ([f64; 3], [f64; 3]),
    spacing_m: f64,
    bottom_m: f64,
) -> ([f64; 2], [f64; 2]) {
    let extent = [hi[0] - lo[0], hi[1] - lo[1]];
    let modelled = extent.map(|e| e <= extent[0].min(extent[1]) + BOTH_WITHIN_M);
    // Across the closing axis k, the slices run along the other axis.
    let outlines = [0, 1].map(|k| {
        if !modelled[k] {
            return [None, None];
        }
        let (across, along) = (axes[k], axes[1 - k]);
        let slices = Slices::of(xyz, c, (across, along), (lo[1 - k], hi[1 - k]), spacing_m);
        [0, 1].map(|side| Outline::fit(&slices.tops(side)))
    });
    let profiles = [0, 1].map(|k| profiles(xyz, c, (axes, k), &outlines[k], (lo[2], hi[2])));
    let bottom_m = bottom_m - axes[2].dot(&c);
    let edge = |k: usize, side: usize| {
        let Some(outline) = &outlines[k][side] else {
            // Not modelled, or too few slices to fit: the outermost point.
            return if side == 0 { -lo[k] } else { hi[k] };
        };
        let limb = || limb_extent(&profiles[k][side].points()?, bottom_m, spacing_m);
        match limb() {
            Some(t) if t > outline.edge && t < outline.edge + MAX_LIMB_GAIN_M => t,
            _ => outline.edge,
        }
    };
    ([-edge(0, 0), -edge(1, 0)], [edge(0, 1), edge(1, 1)])
}

/// The profiles of both sides of the closing axis `axes[k]` at their outlines (see
/// [`Outline::profile_point`]), over depths from `c` along `axes[2]` in `w_lo..w_hi`.
fn profiles(
    xyz: &[f64],
    c: Vector3<f64>,
    (axes, k): (&[Vector3<f64>; 3], usize),
    outlines: &[Option<Outline>; 2],
    (w_lo, w_hi): (f64, f64),
) -> [Envelope; 2] {
    let mut out = [Envelope::new(w_lo, w_hi), Envelope::new(w_lo, w_hi)];
    let reach = outlines
        .iter()
        .flatten()
        .map(Outline::reach)
        .fold(f64::INFINITY, f64::min);
    if reach.is_infinite() {
        return out;
    }
    for p in xyz.chunks_exact(3) {
        let d = Vector3::new(p[0] - c.x, p[1] - c.y, p[2] - c.z);
        let t = axes[k].dot(&d);
        // Most points are far inside both edges: one offset tells.
        if t.abs() < reach {
            continue;
        }
        let (s, w) = (axes[1 - k].dot(&d), axes[2].dot(&d));
        for (side, t) in [(0, -t), (1, t)] {
            let point = outlines[side]
                .as_ref()
                .and_then(|o| o.profile_point(t, s, w));
            if let Some(q) = point {
                out[side].add(q);
            }
        }
    }
    out
}

/// The outermost offsets on both sides of a closing axis in slices one spacing long
/// along the object. Side 0 looks towards lesser offsets, negated, so that both sides
/// look outwards.
struct Slices {
    s_lo: f64,
    per_m: f64,
    top: Vec<[f64; 2]>,
}

impl Slices {
    /// The slices of the points `xyz` (flat) over `s_lo..s_hi` along the unit `along`
    /// (at most 65,536 of them), with their offsets from `c` along the unit `across`.
    fn of(
        xyz: &[f64],
        c: Vector3<f64>,
        (across, along): (Vector3<f64>, Vector3<f64>),
        (s_lo, s_hi): (f64, f64),
        spacing_m: f64,
    ) -> Slices {
        let n = (((s_hi - s_lo) / spacing_m.max(1e-6)) as usize + 1).min(1 << 16);
        let per_m = (n as f64 - 1e-9) / (s_hi - s_lo).max(1e-12);
        let mut top = vec![[f64::NEG_INFINITY; 2]; n];
        for p in xyz.chunks_exact(3) {
            let d = Vector3::new(p[0] - c.x, p[1] - c.y, p[2] - c.z);
            let (t, s) = (across.dot(&d), along.dot(&d));
            // A negative or NaN position casts to slice 0.
            let k = (((s - s_lo) * per_m) as usize).min(n - 1);
            // Written as selects, so they compile to max instructions, not branches.
            let top = &mut top[k];
            top[0] = if -t > top[0] { -t } else { top[0] };
            top[1] = if t > top[1] { t } else { top[1] };
        }
        Slices { s_lo, per_m, top }
    }

    /// `(slice centre, outermost offset)` on `side` for the slices that hold points.
    fn tops(&self, side: usize) -> Vec<[f64; 2]> {
        self.top
            .iter()
            .enumerate()
            .filter(|(_, t)| t[side].is_finite())
            .map(|(k, t)| [self.s_lo + (k as f64 + 0.5) / self.per_m, t[side]])
            .collect()
    }
}

/// The outline of one side near its widest part.
struct Outline {
    /// The quadratic through the slices' outermost points (offset against position).
    curve: Quadratic,
    /// The curve's greatest value over the slices fitted.
    peak: f64,
    /// The edge: the peak lifted by the [`EDGE_QUANTILE`] of the slices' offsets from the
    /// curve.
    edge: f64,
    /// The first and last slice fitted, along the object.
    span: [f64; 2],
    /// Whether the outline bends away from its peak (then its slices are aligned on it).
    curved: bool,
    /// How far below the peak the curve falls at the ends of the span, metres.
    drop: f64,
}

impl Outline {
    /// The outline through the slices (`(position, outermost)`) within [`BAND_M`] of
    /// their [`TOP_QUANTILE`], fitted again without those far off the fit, twice.
    fn fit(tops: &[[f64; 2]]) -> Option<Outline> {
        let mut t: Vec<f64> = tops.iter().map(|p| p[1]).collect();
        let top = super::quantile(&mut t, TOP_QUANTILE);
        let band: Vec<[f64; 2]> = tops
            .iter()
            .copied()
            .filter(|p| p[1] >= top - BAND_M)
            .collect();
        let mut fitted = band.clone();
        let mut curve = Quadratic::fit(&fitted)?;
        for _ in 0..2 {
            let mut off: Vec<f64> = fitted
                .iter()
                .map(|p| (p[1] - curve.at(p[0])).abs())
                .collect();
            // Three robust standard deviations (1.4826 MAD).
            let cut = (3.0 * 1.4826 * super::quantile(&mut off, 0.5)).max(1e-5);
            let kept: Vec<[f64; 2]> = fitted
                .iter()
                .copied()
                .filter(|p| (p[1] - curve.at(p[0])).abs() <= cut)
                .collect();
            if kept.len() == fitted.len() || kept.len() < MIN_FIT {
                break;
            }
            fitted = kept;
            curve = Quadratic::fit(&fitted)?;
        }
        let span = band
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], p| {
                [a.min(p[0]), b.max(p[0])]
            });
        let peak = curve.greatest(span);
        let mut off: Vec<f64> = band.iter().map(|p| p[1] - curve.at(p[0])).collect();
        let edge = peak + super::quantile(&mut off, EDGE_QUANTILE);
        // Whether the outline bends away from its peak (a ball's) rather than running
        // straight (a can's side): the fitted slices' ends fall half the band below it.
        let drop = (peak - curve.at(span[0]).min(curve.at(span[1]))).max(0.0);
        Some(Outline {
            curve,
            peak,
            edge,
            span,
            curved: drop > BAND_M / 2.0,
            drop,
        })
    }

    /// The least offset a point of the profile can have (before it is moved out).
    fn reach(&self) -> f64 {
        self.edge - PROFILE_BAND_M - self.drop
    }

    /// A point at offset `t` (outwards), position `s` along the object and depth `w` as
    /// a point of the profile at the peak, `(offset, depth)`, if it is in a fitted slice
    /// and within [`PROFILE_BAND_M`] of the edge: on a curved outline moved out by how far
    /// its slice's outline lies inside the peak, so that together the slices draw the
    /// profile there.
    fn profile_point(&self, t: f64, s: f64, w: f64) -> Option<[f64; 2]> {
        if t < self.reach() || s < self.span[0] || s > self.span[1] {
            return None;
        }
        let lift = if self.curved {
            self.peak - self.curve.at(s)
        } else {
            0.0
        };
        (t + lift >= self.edge - PROFILE_BAND_M).then_some([t + lift, w])
    }
}

/// How far out the surface at the edge reaches within the fingers' depth when it is a
/// curved surface seen edge-on, from the envelope of its profile `(offset, depth)`, by
/// depth: the envelope's outer hull fitted with a circle, whose widest point (or its
/// point at `bottom_m`, if that is higher) lies below the deepest point seen. `None`
/// where the profile is flat (one face), too rough to fit, or seen past its widest point.
fn limb_extent(envelope: &[[f64; 2]], bottom_m: f64, spacing_m: f64) -> Option<f64> {
    let hull = outer_hull(envelope);
    let (circle, rms) = Circle::fit(&hull)?;
    let deepest = hull.last()?[1];
    let outermost = hull.iter().map(|q| q[0]).fold(f64::NEG_INFINITY, f64::max);
    let fits = rms <= PROFILE_FIT_SPACINGS * spacing_m;
    if !fits || circle.w <= deepest || circle.t >= outermost {
        return None;
    }
    let w = circle.w.min(bottom_m);
    Some(
        circle.t
            + (circle.r * circle.r - (w - circle.w).powi(2))
                .max(0.0)
                .sqrt(),
    )
}

/// The outermost point in each depth bin ([`PROFILE_BIN_M`]) of a profile
/// `(offset, depth)`, built point by point over a known range of depths.
struct Envelope {
    w_lo: f64,
    bins: Vec<[f64; 2]>,
}

impl Envelope {
    /// Bins over the depths `w_lo..w_hi` (at most 4096 of them).
    fn new(w_lo: f64, w_hi: f64) -> Envelope {
        let n = (((w_hi - w_lo) / PROFILE_BIN_M) as usize + 1).min(1 << 12);
        Envelope {
            w_lo,
            bins: vec![[f64::NEG_INFINITY, 0.0]; n],
        }
    }

    fn add(&mut self, q: [f64; 2]) {
        const PER_M: f64 = 1.0 / PROFILE_BIN_M;
        let k = (((q[1] - self.w_lo) * PER_M) as usize).min(self.bins.len() - 1);
        if q[0] > self.bins[k][0] {
            self.bins[k] = q;
        }
    }

    /// The bins' outermost points by depth; `None` when they span fewer than
    /// [`MIN_PROFILE_BINS`] (a flat face).
    fn points(&self) -> Option<Vec<[f64; 2]>> {
        let points: Vec<[f64; 2]> = self
            .bins
            .iter()
            .copied()
            .filter(|q| q[0].is_finite())
            .collect();
        let span = points.last()?[1] - points.first()?[1];
        (span >= MIN_PROFILE_BINS * PROFILE_BIN_M).then_some(points)
    }
}

/// The points of a profile `(offset, depth)`, sorted by depth, on the chain that bounds
/// it from outside: a convex object's profile bulges outwards, and a sample of it can
/// fall inside (a ray grazing the limb hits it higher up and further in), never out.
fn outer_hull(env: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(env.len());
    for &p in env {
        while let [.., a, b] = hull[..] {
            // b stays only if it lies outside the chord from a to p.
            let cross = (b[1] - a[1]) * (p[0] - a[0]) - (b[0] - a[0]) * (p[1] - a[1]);
            if cross < 0.0 {
                break;
            }
            hull.pop();
        }
        hull.push(p);
    }
    hull
}

/// A circle in the plane of a profile: centre `(t, w)` and radius, metres.
#[derive(Debug)]
struct Circle {
    t: f64,
    w: f64,
    r: f64,
}

impl Circle {
    /// The circle nearest `pts` (least squares of the distances, from the algebraic
    /// fit), with the RMS of the distances; `None` for fewer than [`MIN_FIT`] points or
    /// points on a line.
    fn fit(pts: &[[f64; 2]]) -> Option<(Circle, f64)> {
        if pts.len() < MIN_FIT {
            return None;
        }
        let n = pts.len() as f64;
        let (mt, mw) = pts
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p[0] / n, b + p[1] / n));
        // t^2 + w^2 = 2 a t + 2 b w + c about the mean, linear in (a, b, c).
        let sol = least_squares(pts.iter().map(|p| {
            let (t, w) = (p[0] - mt, p[1] - mw);
            (Vector3::new(2.0 * t, 2.0 * w, 1.0), t * t + w * w)
        }))?;
        // A NaN or non-positive square radius: no circle.
        let r2 = sol[2] + sol[0] * sol[0] + sol[1] * sol[1];
        let r = r2.sqrt();
        if r.is_nan() || r == 0.0 {
            return None;
        }
        let mut c = Circle {
            t: sol[0] + mt,
            w: sol[1] + mw,
            r,
        };
        // Gauss-Newton steps on the distances: the algebraic fit favours small circles
        // on a short arc.
        for _ in 0..10 {
            let step = least_squares(pts.iter().map(|p| {
                let (dt, dw) = (p[0] - c.t, p[1] - c.w);
                let d = (dt * dt + dw * dw).sqrt().max(1e-12);
                (Vector3::new(dt / d, dw / d, 1.0), d - c.r)
            }))?;
            (c.t, c.w, c.r) = (c.t + step[0], c.w + step[1], c.r + step[2]);
            if step.norm() < 1e-9 {
                break;
            }
        }
        let ss: f64 = pts
            .iter()
            .map(|p| ((p[0] - c.t).hypot(p[1] - c.w) - c.r).powi(2))
            .sum();
        c.r.is_finite().then(|| (c, (ss / n).sqrt()))
    }
}

/// `a + b s + c s^2`.
struct Quadratic {
    a: f64,
    b: f64,
    c: f64,
}

impl Quadratic {
    /// The least-squares quadratic through `(s, value)` points; `None` for fewer than
    /// [`MIN_FIT`] or a degenerate set.
    fn fit(pts: &[[f64; 2]]) -> Option<Quadratic> {
        if pts.len() < MIN_FIT {
            return None;
        }
        // About the mean position, for a well-conditioned system; then back to s.
        let m = pts.iter().map(|p| p[0]).sum::<f64>() / pts.len() as f64;
        let sol = least_squares(pts.iter().map(|p| {
            let s = p[0] - m;
            (Vector3::new(1.0, s, s * s), p[1])
        }))?;
        Some(Quadratic {
            a: sol[0] - sol[1] * m + sol[2] * m * m,
            b: sol[1] - 2.0 * sol[2] * m,
            c: sol[2],
        })
    }

    fn at(&self, s: f64) -> f64 {
        self.a + self.b * s + self.c * s * s
    }

    /// The greatest value over `span`.
    fn greatest(&self, [lo, hi]: [f64; 2]) -> f64 {
        let ends = self.at(lo).max(self.at(hi));
        let vertex = -self.b / (2.0 * self.c);
        if self.c < 0.0 && vertex > lo && vertex < hi {
            ends.max(self.at(vertex))
        } else {
            ends
        }
    }
}

/// The least-squares solution `x` of the rows `j . x = y`; `None` if they do not fix it.
fn least_squares(rows: impl Iterator<Item = (Vector3<f64>, f64)>) -> Option<Vector3<f64>> {
    let (mut jtj, mut jty) = (Matrix3::zeros(), Vector3::zeros());
    for (j, y) in rows {
        jtj += j * j.transpose();
        jty += j * y;
    }
    jtj.lu().solve(&jty)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn a_straight_edge_sampled_by_pixels_is_found_despite_the_gaps() {
        // Each slice's outermost point falls up to a pixel (0.4 mm) inside the edge at 20 mm.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let tops: Vec<[f64; 2]> = (0..150)
            .map(|k| [k as f64 * 0.0004, 0.02 - rng.gen_range(0.0..0.0004)])
            .collect();
        let o = Outline::fit(&tops).unwrap();
        assert!(!o.curved);
        assert!((o.edge - 0.02).abs() < 0.00003, "{}", o.edge);
        // The mean would be 0.2 mm short.
        assert!(o.peak < 0.01985, "{}", o.peak);
    }

    #[test]
    fn a_round_outline_peaks_at_its_widest_slice() {
        // A 25 mm circle seen from above, sliced every 0.4 mm.
        let tops: Vec<[f64; 2]> = (-60..=60)
            .map(|k| {
                let s = k as f64 * 0.0004;
                [s, (0.025f64.powi(2) - s * s).sqrt()]
            })
            .collect();
        let o = Outline::fit(&tops).unwrap();
        assert!(o.curved);
        assert!((o.edge - 0.025).abs() < 0.00002, "{}", o.edge);
    }

    /// The limb's extent from a profile's points, through their envelope, at a 0.4 mm
    /// spacing.
    fn limb(profile: &[[f64; 2]], bottom_m: f64) -> Option<f64> {
        let (lo, hi) = profile
            .iter()
            .fold((1.0f64, -1.0f64), |(a, b), q| (a.min(q[1]), b.max(q[1])));
        let mut e = Envelope::new(lo, hi);
        profile.iter().for_each(|q| e.add(*q));
        limb_extent(&e.points()?, bottom_m, 0.0004)
    }

    /// The profile of a 25 mm circle centred at depth 0.2 m, from its top down to
    /// `deepest_m`, one point per 0.1 mm of depth.
    fn arc(deepest_m: f64) -> Vec<[f64; 2]> {
        (0..)
            .map(|k| 0.175 + k as f64 * 0.0001)
            .take_while(|w| *w <= deepest_m)
            .map(|w| [(0.025f64.powi(2) - (w - 0.2f64).powi(2)).max(0.0).sqrt(), w])
            .collect()
    }

    #[test]
    fn a_limb_seen_above_its_widest_line_is_followed_down() {
        // Seen down to 3 mm above the equator (24.82 mm): the circle gives 25.
        let profile: Vec<[f64; 2]> = arc(0.197).into_iter().filter(|q| q[0] > 0.013).collect();
        let t = limb(&profile, 1.0).unwrap();
        assert!((t - 0.025).abs() < 0.00005, "{t}");
        // The fingers stop 1 mm above the equator: the circle's width there.
        let t = limb(&profile, 0.199).unwrap();
        assert!(
            (t - (0.025f64.powi(2) - 0.001f64.powi(2)).sqrt()).abs() < 0.00005,
            "{t}"
        );
    }

    #[test]
    fn no_limb_where_the_widest_line_is_seen_or_the_profile_is_flat() {
        let past: Vec<[f64; 2]> = arc(0.21).into_iter().filter(|q| q[0] > 0.013).collect();
        assert!(limb(&past, 1.0).is_none());
        // A box's top face: every point at one depth.
        let flat: Vec<[f64; 2]> = (0..100).map(|k| [k as f64 * 0.0002, 0.2]).collect();
        assert!(limb(&flat, 1.0).is_none());
        // A vertical wall: the same offset at every depth (points on a line).
        let wall: Vec<[f64; 2]> = (0..100).map(|k| [0.02, 0.2 + k as f64 * 0.0002]).collect();
        assert!(limb(&wall, 1.0).is_none());
    }

    #[test]
    fn degenerate_clouds_keep_their_outermost_points() {
        let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
        let c = Vector3::zeros();
        // One point repeated, and points on a line along the long axis: nothing to fit,
        // so every edge is the outermost point, and nothing is NaN.
        let same: Vec<f64> = [0.01, 0.02, 0.3].repeat(100);
        let line: Vec<f64> = (0..200)
            .flat_map(|k| [0.0, k as f64 * 0.0004 - 0.04, 0.3])
            .collect();
        for xyz in [same, line] {
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for p in xyz.chunks_exact(3) {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let (l, h) = edges(&xyz, c, &axes, (lo, hi), 0.0004, f64::INFINITY);
            for k in 0..2 {
                assert!(l[k].is_finite() && h[k].is_finite(), "{l:?} {h:?}");
                assert!(
                    l[k] >= lo[k] - 1e-12 && h[k] <= hi[k] + MAX_LIMB_GAIN_M,
                    "{l:?} {h:?}"
                );
            }
        }
    }

    #[test]
    fn the_outer_hull_leaves_out_samples_inside_the_profile() {
        let env = [[1.0, 0.0], [1.5, 1.0], [1.2, 2.0], [1.8, 3.0], [1.9, 4.0]];
        let hull = outer_hull(&env);
        assert_eq!(hull, vec![[1.0, 0.0], [1.5, 1.0], [1.8, 3.0], [1.9, 4.0]]);
    }
}
