//! Convex hull and minimum-area enclosing rectangle of 2D points (the grid's placement on the
//! first frame).

/// An oriented rectangle in the plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rectangle {
    /// Centre.
    pub center: [f64; 2],
    /// Unit direction of the long side.
    pub long_axis: [f64; 2],
    /// Length of the long side.
    pub long: f64,
    /// Length of the short side (along the long axis rotated by +90 degrees).
    pub short: f64,
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, without collinear points.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|q| q[0].is_finite() && q[1].is_finite())
        .collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// The minimum-area rectangle enclosing `points` (one side is collinear with a hull edge).
/// `None` when the points span no area.
pub fn min_area_rectangle(points: &[[f64; 2]]) -> Option<Rectangle> {
    let hull = convex_hull(points);
    if hull.len() < 3 {
        return None;
    }
    let mut best: Option<(f64, Rectangle)> = None;
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        if len == 0.0 {
            continue;
        }
        let e = [dx / len, dy / len];
        let f = [-e[1], e[0]];
        let (mut lo_e, mut hi_e, mut lo_f, mut hi_f) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for q in &hull {
            let (pe, pf) = (q[0] * e[0] + q[1] * e[1], q[0] * f[0] + q[1] * f[1]);
            lo_e = lo_e.min(pe);
            hi_e = hi_e.max(pe);
            lo_f = lo_f.min(pf);
            hi_f = hi_f.max(pf);
        }
        let area = (hi_e - lo_e) * (hi_f - lo_f);
        if best.as_ref().is_some_and(|(a, _)| area >= *a) {
            continue;
        }
        let (me, mf) = (0.5 * (lo_e + hi_e), 0.5 * (lo_f + hi_f));
        let center = [me * e[0] + mf * f[0], me * e[1] + mf * f[1]];
        let (se, sf) = (hi_e - lo_e, hi_f - lo_f);
        let rect = if se >= sf {
            Rectangle {
                center,
                long_axis: e,
                long: se,
                short: sf,
            }
        } else {
            Rectangle {
                center,
                long_axis: f,
                long: sf,
                short: se,
            }
        };
        best = Some((area, rect));
    }
    best.map(|(_, r)| r).filter(|r| r.short > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_rotated_rectangle() {
        let (c, s) = (0.4f64.cos(), 0.4f64.sin());
        let mut pts = Vec::new();
        for i in 0..=30 {
            for j in 0..=20 {
                let (x, y) = (i as f64 * 0.01 - 0.15, j as f64 * 0.01 - 0.1);
                pts.push([c * x - s * y + 1.0, s * x + c * y - 2.0]);
            }
        }
        let r = min_area_rectangle(&pts).unwrap();
        assert!(
            (r.long - 0.30).abs() < 1e-9 && (r.short - 0.20).abs() < 1e-9,
            "{r:?}"
        );
        assert!((r.center[0] - 1.0).abs() < 1e-9 && (r.center[1] + 2.0).abs() < 1e-9);
        assert!((r.long_axis[0] * c + r.long_axis[1] * s).abs() > 1.0 - 1e-9);
        assert!(min_area_rectangle(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_none());
    }
}
