//! The geometric path of TOTG (Kunz & Stilman 2012, §III "Path preprocessing"): the polyline
//! through the waypoints with every corner replaced by a circular arc that stays within
//! `max_deviation` of the corner, so that the path is differentiable (C¹) and its curvature is
//! piecewise constant in magnitude.
//!
//! Everything here is in joint space: configurations in radians, the path parameter `s` is the
//! Euclidean arc length in joint space (radians), so `|q'(s)| = 1`.

/// A joint configuration or a joint-space vector (radians, or radians per unit of `s`).
pub(crate) type Q = [f64; 6];

/// Two directions whose angle is below this (radians) are treated as collinear: the corner gets no
/// blend and no stop. The velocity direction then turns by at most this angle instantaneously,
/// an acceleration impulse of relative size `1e-6` — the same threshold as the paper's reference
/// implementation.
pub(crate) const COLLINEAR_ANGLE: f64 = 1e-6;

/// A blend whose radius is below this (radians) is not built; the corner becomes a stop (the
/// trajectory comes to rest there), which is what a blend this small would nearly do anyway.
pub(crate) const MIN_BLEND_RADIUS: f64 = 1e-9;

/// Segments shorter than this (radians) are dropped (the gap they leave is below it).
const MIN_SEGMENT_LENGTH: f64 = 1e-12;

pub(crate) fn sub(a: &Q, b: &Q) -> Q {
    std::array::from_fn(|j| a[j] - b[j])
}
pub(crate) fn axpy(a: f64, x: &Q, y: &Q) -> Q {
    std::array::from_fn(|j| a * x[j] + y[j])
}
pub(crate) fn dot(a: &Q, b: &Q) -> f64 {
    (0..6).map(|j| a[j] * b[j]).sum()
}
pub(crate) fn norm(a: &Q) -> f64 {
    dot(a, a).sqrt()
}
fn scale(a: f64, x: &Q) -> Q {
    std::array::from_fn(|j| a * x[j])
}
fn unit(a: &Q) -> Q {
    scale(1.0 / norm(a), a)
}

/// What happens at an interior waypoint.
#[derive(Clone, Debug)]
pub(crate) enum Corner {
    /// Collinear (angle < [`COLLINEAR_ANGLE`]): the path passes straight through.
    Straight,
    /// The path stops here (a reversal, `max_deviation == 0`, or a blend too small to build).
    Stop,
    /// A circular blend, §III.
    Blend(Blend),
}

/// A circular blend at waypoint `q_i` (§III): `ℓ` is the distance from `q_i` at which the arc leaves
/// each adjacent segment, the arc is `f(σ) = c + r (x̂ cos(σ/r) + ŷ sin(σ/r))`, `σ ∈ [0, α r]`.
#[derive(Clone, Debug)]
pub(crate) struct Blend {
    pub ell: f64,
    pub radius: f64,
    pub angle: f64,
    pub center: Q,
    pub x: Q,
    pub y: Q,
}

/// The corner at `q` between the segments `prev → q` and `q → next` (neither of zero length), for
/// a blend deviation `max_deviation` (radians, ≥ 0).
pub(crate) fn corner(prev: &Q, q: &Q, next: &Q, max_deviation: f64) -> Corner {
    let d_in = sub(q, prev);
    let d_out = sub(next, q);
    let (len_in, len_out) = (norm(&d_in), norm(&d_out));
    // ŷ_i and ŷ_{i+1}: unit directions of the two segments.
    let y_in = scale(1.0 / len_in, &d_in);
    let y_out = scale(1.0 / len_out, &d_out);
    let diff = sub(&y_out, &y_in);
    let sum = axpy(1.0, &y_out, &y_in);
    // α_i = arccos(ŷ_i · ŷ_{i+1}), computed as 2 atan2(|ŷ_{i+1} − ŷ_i|, |ŷ_{i+1} + ŷ_i|), which
    // keeps full precision at the nearly collinear corners of a dense trajectory.
    let angle = 2.0 * norm(&diff).atan2(norm(&sum));
    if angle < COLLINEAR_ANGLE {
        return Corner::Straight;
    }
    if max_deviation <= 0.0 {
        return Corner::Stop;
    }
    let half = 0.5 * angle;
    // ℓ_i = min(|q_i − q_{i−1}|/2, |q_{i+1} − q_i|/2, δ sin(α/2) / (1 − cos(α/2))): half the
    // adjacent segments at most (so neighbouring blends never overlap), and a deviation of the arc
    // from the corner of at most δ. 1 − cos(α/2) is written 2 sin²(α/4) for precision at small α.
    let dev_bound = max_deviation * half.sin() / (2.0 * (0.5 * half).sin().powi(2));
    let ell = (0.5 * len_in).min(0.5 * len_out).min(dev_bound);
    // r_i = ℓ_i / tan(α_i/2).
    let radius = ell / half.tan();
    if radius.is_nan() || radius < MIN_BLEND_RADIUS || !radius.is_finite() {
        return Corner::Stop;
    }
    // c_i = q_i + (ŷ_{i+1} − ŷ_i)/|ŷ_{i+1} − ŷ_i| · r_i / cos(α_i/2); r/cos(α/2) = ℓ/sin(α/2),
    // which stays finite at a near reversal.
    let center = axpy(ell / half.sin(), &unit(&diff), q);
    // x̂_i = (q_i − ℓ_i ŷ_i − c_i) / |…| (the arc starts where it leaves the incoming segment).
    let start = axpy(-ell, &y_in, q);
    let x = unit(&sub(&start, &center));
    Corner::Blend(Blend { ell, radius, angle, center, x, y: y_in })
}

/// The shape of one segment.
#[derive(Clone, Debug)]
pub(crate) enum Shape {
    /// `q(s) = start + (s − s0) dir`, `|dir| = 1`.
    Line { start: Q, dir: Q },
    /// A blend arc: `q(s) = c + r (x̂ cos(σ/r) + ŷ sin(σ/r))`, `σ = s − s0`.
    Arc { center: Q, x: Q, y: Q, radius: f64 },
}

/// One segment of the path, on `[s0, s0 + len]`.
#[derive(Clone, Debug)]
pub(crate) struct Segment {
    pub s0: f64,
    pub len: f64,
    pub shape: Shape,
}

impl Segment {
    /// Configuration at global `s` (clamped into the segment).
    pub fn config(&self, s: f64) -> Q {
        let sigma = self.sigma(s);
        match &self.shape {
            Shape::Line { start, dir } => axpy(sigma, dir, start),
            Shape::Arc { center, x, y, radius } => {
                let (sn, cs) = (sigma / radius).sin_cos();
                std::array::from_fn(|j| center[j] + radius * (x[j] * cs + y[j] * sn))
            }
        }
    }

    /// `(q'(s), q''(s))` at global `s` (clamped into the segment). On an arc,
    /// `f'(σ) = −x̂ sin(σ/r) + ŷ cos(σ/r)` and `f''(σ) = −(x̂ cos(σ/r) + ŷ sin(σ/r)) / r` (§III).
    pub fn derivs(&self, s: f64) -> (Q, Q) {
        match &self.shape {
            Shape::Line { dir, .. } => (*dir, [0.0; 6]),
            Shape::Arc { .. } => self.arc_derivs(self.arc_angle(s).sin_cos()),
        }
    }

    /// `σ = s − s0`, clamped into the segment.
    fn sigma(&self, s: f64) -> f64 {
        (s - self.s0).clamp(0.0, self.len)
    }

    /// `σ/r` at global `s` on an arc (clamped into the segment; 0 on a line): the angle whose
    /// `sin_cos` is most of an arc's [`Segment::derivs`].
    pub fn arc_angle(&self, s: f64) -> f64 {
        match &self.shape {
            Shape::Line { .. } => 0.0,
            Shape::Arc { radius, .. } => self.sigma(s) / radius,
        }
    }

    /// [`Segment::arc_angle`] at four points, the divisions two at a time (the same bits).
    pub fn arc_angles(&self, s: &[f64; 4]) -> [f64; 4] {
        match &self.shape {
            Shape::Line { .. } => [0.0; 4],
            Shape::Arc { radius, .. } => div_pairs(&s.map(|s| self.sigma(s)), &[*radius; 4]),
        }
    }

    /// [`Segment::derivs`] on an arc from `(sin, cos)` of its [`Segment::arc_angle`]. The six
    /// divisions of `f''` by the radius run two at a time ([`div_pairs`], the same quotients): the
    /// phase plane evaluates this at every step and the measurement at four points per piece.
    pub fn arc_derivs(&self, (sn, cs): (f64, f64)) -> (Q, Q) {
        match &self.shape {
            Shape::Line { dir, .. } => (*dir, [0.0; 6]),
            Shape::Arc { x, y, radius, .. } => (
                std::array::from_fn(|j| -x[j] * sn + y[j] * cs),
                div_pairs(&std::array::from_fn(|j| -(x[j] * cs + y[j] * sn)), &[*radius; 6]),
            ),
        }
    }

    pub fn end(&self) -> f64 {
        self.s0 + self.len
    }
}

/// `a[j] / b[j]` for even `N`, two to an SSE2 division on x86-64 (part of the architecture): the
/// quotients are IEEE divisions either way, so the same bits, but the divider takes a pair in the
/// time of one. The phase plane's bounds and limit curve divide six times per evaluation and the
/// measurement four times per piece; left scalar, the compiler sinks each division into the
/// branch that uses it, and they run one after another.
#[inline(always)]
pub(crate) fn div_pairs<const N: usize>(a: &[f64; N], b: &[f64; N]) -> [f64; N] {
    const { assert!(N.is_multiple_of(2)) };
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_div_pd, _mm_loadu_pd, _mm_storeu_pd};
        let mut q = [0.0; N];
        for i in (0..N).step_by(2) {
            // SAFETY: SSE2 is baseline on x86-64, and each load and store touches elements i and
            // i + 1 (< N, N even) of an N-element array.
            unsafe {
                let x = _mm_div_pd(_mm_loadu_pd(a.as_ptr().add(i)), _mm_loadu_pd(b.as_ptr().add(i)));
                _mm_storeu_pd(q.as_mut_ptr().add(i), x);
            }
        }
        q
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::array::from_fn(|j| a[j] / b[j])
    }
}

/// A path without stops: lines and blend arcs, tangent-continuous.
#[derive(Clone, Debug)]
pub(crate) struct Path {
    pub segments: Vec<Segment>,
    pub length: f64,
    /// `s` of each waypoint of this part: the corner's arc midpoint (the arc point nearest the
    /// corner) when it is blended.
    pub waypoint_s: Vec<f64>,
    /// Points inside arcs where some `f'_j(s) = 0`: the acceleration limit curve is not
    /// differentiable there (§VI, the singular switching point candidates).
    pub singular: Vec<f64>,
}

impl Path {
    /// The path through `points` (≥ 2, consecutive ones distinct) whose interior corners are
    /// `corners[i - 1]` for point `i` (none of them [`Corner::Stop`]).
    pub fn new(points: &[Q], corners: &[Corner]) -> Path {
        debug_assert_eq!(corners.len() + 2, points.len());
        let n = points.len();
        let ell = |i: usize| -> f64 {
            if i == 0 || i == n - 1 {
                return 0.0;
            }
            match &corners[i - 1] {
                Corner::Blend(b) => b.ell,
                _ => 0.0,
            }
        };
        let mut segments: Vec<Segment> = Vec::with_capacity(2 * n);
        let mut waypoint_s = Vec::with_capacity(n);
        let mut singular = Vec::new();
        let mut s = 0.0;
        waypoint_s.push(0.0);
        for i in 0..n - 1 {
            // The straight piece of segment i → i + 1, between the blends at both ends.
            let d = sub(&points[i + 1], &points[i]);
            let len_total = norm(&d);
            let dir = scale(1.0 / len_total, &d);
            let (e0, e1) = (ell(i), ell(i + 1));
            let len = len_total - e0 - e1;
            if len > MIN_SEGMENT_LENGTH {
                segments.push(Segment { s0: s, len, shape: Shape::Line { start: axpy(e0, &dir, &points[i]), dir } });
                s += len;
            }
            if i + 1 == n - 1 {
                waypoint_s.push(s);
                break;
            }
            match &corners[i] {
                Corner::Blend(b) => {
                    let len = b.angle * b.radius;
                    waypoint_s.push(s + 0.5 * len);
                    // Singular candidates: f'_j(σ) = 0 ⇔ tan(σ/r) = y_j / x_j.
                    for j in 0..6 {
                        if b.x[j] == 0.0 && b.y[j] == 0.0 {
                            continue;
                        }
                        let mut th = b.y[j].atan2(b.x[j]);
                        if th < 0.0 {
                            th += std::f64::consts::PI;
                        }
                        let sigma = th * b.radius;
                        if sigma > 0.0 && sigma < len {
                            singular.push(s + sigma);
                        }
                    }
                    segments.push(Segment {
                        s0: s,
                        len,
                        shape: Shape::Arc { center: b.center, x: b.x, y: b.y, radius: b.radius },
                    });
                    s += len;
                }
                _ => waypoint_s.push(s),
            }
        }
        singular.sort_by(f64::total_cmp);
        Path { segments, length: s, waypoint_s, singular }
    }

    /// Index of the segment containing `s`; at a boundary, the segment that starts there.
    pub fn seg_at(&self, s: f64) -> usize {
        let k = self.segments.partition_point(|g| g.s0 <= s);
        k.saturating_sub(1)
    }

    /// Index of the segment containing `s`; at a boundary, the segment that ends there.
    pub fn seg_before(&self, s: f64) -> usize {
        let k = self.segments.partition_point(|g| g.s0 < s);
        k.saturating_sub(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blend(prev: Q, q: Q, next: Q, dev: f64) -> Blend {
        match corner(&prev, &q, &next, dev) {
            Corner::Blend(b) => b,
            other => panic!("expected a blend, got {other:?}"),
        }
    }

    #[test]
    fn blend_is_tangent_and_within_the_deviation() {
        let (p, q, r) = ([0.0; 6], [1.0, 0.5, 0.0, 0.0, 0.2, 0.0], [1.2, 1.5, -0.3, 0.1, 0.2, 0.0]);
        for dev in [1e-4, 1e-2, 10.0] {
            let b = blend(p, q, r, dev);
            let path = Path::new(&[p, q, r], &[Corner::Blend(b.clone())]);
            assert_eq!(path.segments.len(), 3, "line, arc, line");
            let arc = &path.segments[1];
            // Position and tangent continuous at both ends of the arc (C¹).
            for (a, c) in [(&path.segments[0], arc), (arc, &path.segments[2])] {
                let s = c.s0;
                assert!(norm(&sub(&a.config(s), &c.config(s))) < 1e-12);
                assert!(norm(&sub(&a.derivs(s).0, &c.derivs(s).0)) < 1e-12);
            }
            // The arc's midpoint is the nearest to the corner, at distance min(δ, what ℓ allows).
            let mid = arc.config(path.waypoint_s[1]);
            let d = norm(&sub(&mid, &q));
            assert!(d <= dev + 1e-12, "{d} > {dev}");
            let half = 0.5 * b.angle;
            assert!((d - b.ell * (1.0 - half.cos()) / half.sin()).abs() < 1e-12);
            // ℓ is at most half of each adjacent segment.
            assert!(b.ell <= 0.5 * norm(&sub(&q, &p)) + 1e-15 && b.ell <= 0.5 * norm(&sub(&r, &q)) + 1e-15);
            // Unit speed and curvature 1/r on the arc.
            let (d1, d2) = arc.derivs(arc.s0 + 0.3 * arc.len);
            assert!((norm(&d1) - 1.0).abs() < 1e-12 && (norm(&d2) * b.radius - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn corners_that_are_not_blended() {
        let (p, q) = ([0.0; 6], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(matches!(corner(&p, &q, &[2.0, 0.0, 0.0, 0.0, 0.0, 0.0], 1e-3), Corner::Straight));
        assert!(matches!(corner(&p, &q, &[2.0, 1e-9, 0.0, 0.0, 0.0, 0.0], 1e-3), Corner::Straight));
        assert!(matches!(corner(&p, &q, &[0.5, 0.0, 0.0, 0.0, 0.0, 0.0], 1e-3), Corner::Stop), "reversal");
        assert!(matches!(corner(&p, &q, &[1.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.0), Corner::Stop), "δ = 0");
        assert!(matches!(corner(&p, &q, &[1.0, 1.0, 0.0, 0.0, 0.0, 0.0], 1e-3), Corner::Blend(_)));
    }
}
