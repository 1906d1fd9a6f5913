//! Where the sheet has turned away from the sensor, and what the sensor's contour is worth there.
//!
//! A range image's contour points are the last pixels that see the sheet. Where the sheet faces
//! the sensor, one pixel is one pixel of sheet, and the contour is the sheet's edge to a pixel.
//! Where the sheet turns away, a pixel covers `1 / cos(theta)` pixels of sheet (`theta` between
//! the surface normal and the ray), the sensor drops what it sees at more than about 78 degrees,
//! and where a roll turns behind itself the contour is the roll's limb, not its edge at all: at
//! 75 degrees the contour says where the edge is along the surface only to about 4 pixels of
//! sheet, and at the limb not at all. drape's terms treat the parts turned *past
//! [`START_DEGREES`]* as grazing (issue 7, the roll past half a turn; README, "The choices the
//! paper leaves open"):
//! - the rigid pre-alignment weights a border match by [`edge_factor`]: 1 up to
//!   [`START_DEGREES`], falling linearly in `cos(theta)` to 0 at [`END_DEGREES`]
//!   ([`super::footprint::grazing_factors`], `fit::prealign`), so that a limb does not turn a
//!   roll about its axis (point-to-point ICP leaves a cylinder's rotation about its axis to the
//!   border's matches; frames with colour keep the plain pre-alignment);
//! - vertices past [`START_DEGREES`] without data (X84 outliers, or behind the sheet's own front)
//!   keep the visible curvature ([`super::bending`]);
//! - vertices past [`FREE_SPACE_DEGREES`] that project onto the background are pulled back
//!   behind the contour ([`super::free_space`]).
//!
//! Below [`START_DEGREES`] nothing changes: every term is the one it was before, to the bit.
//! These are range-image rules (the visibility and the image are needed); clouds keep the
//! paper's terms.

use crate::grid::vec3;

/// From this angle between the surface normal and the ray, degrees, a part of the sheet is
/// grazing.
pub const START_DEGREES: f64 = 70.0;

/// At this angle the contour says nothing along the surface: the boundary's weight across the
/// edge is 0.
pub const END_DEGREES: f64 = 80.0;

/// From this angle a vertex seen against the background is pulled back behind the contour
/// ([`super::free_space`]).
pub const FREE_SPACE_DEGREES: f64 = 75.0;

/// The factor on the boundary attraction across an edge whose outward direction along the
/// sheet is the unit vector `o` at `p` (camera at the origin): `|o_perp|`, the part of `o`
/// perpendicular to the ray, is `cos(theta)`; 1 up to [`START_DEGREES`], 0 from
/// [`END_DEGREES`], linear in `cos(theta)` between.
pub fn edge_factor(o: [f64; 3], p: [f64; 3]) -> f64 {
    let along = vec3::dot(o, vec3::normalize(p));
    let cos = (1.0 - along * along).max(0.0).sqrt();
    let (start, end) = (
        START_DEGREES.to_radians().cos(),
        END_DEGREES.to_radians().cos(),
    );
    ((cos - end) / (start - end)).clamp(0.0, 1.0)
}

/// Whether the normal `n` at `p` makes more than `degrees` with the ray through `p`, on either
/// side (false for a degenerate normal).
pub fn turned_beyond(n: [f64; 3], p: [f64; 3], degrees: f64) -> bool {
    let (ln, lp) = (vec3::norm(n), vec3::norm(p));
    ln > 0.0 && lp > 0.0 && (vec3::dot(n, p) / (ln * lp)).abs() < degrees.to_radians().cos()
}

/// Whether vertex `i` of the `rows x cols` grid at `x` has turned more than `degrees` from its
/// ray ([`turned_beyond`] of the grid's normal there, `cost::visibility::grid_normal`).
pub fn vertex_turned_beyond(
    x: &[[f64; 3]],
    rows: usize,
    cols: usize,
    i: usize,
    degrees: f64,
) -> bool {
    turned_beyond(
        super::visibility::grid_normal(x, rows, cols, i),
        x[i],
        degrees,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The outward direction along a sheet whose normal makes `theta` degrees with the ray
    /// (the optical axis), in the plane of the ray and the normal.
    fn outward(theta: f64) -> [f64; 3] {
        let t = theta.to_radians();
        [t.cos(), 0.0, t.sin()]
    }

    #[test]
    fn the_edge_factor_is_one_until_grazing_and_zero_past_it() {
        let p = [0.0, 0.0, 1.0];
        for theta in [0.0, 30.0, 55.0, 69.9] {
            assert_eq!(edge_factor(outward(theta), p), 1.0, "{theta}");
        }
        let half = edge_factor(outward(75.0), p);
        assert!(half > 0.3 && half < 0.7, "{half}");
        assert!(edge_factor(outward(72.0), p) > half);
        for theta in [80.1, 85.0, 90.0] {
            assert_eq!(edge_factor(outward(theta), p), 0.0, "{theta}");
        }
    }

    #[test]
    fn turned_is_measured_against_the_ray_on_either_side() {
        let p = [0.0, 0.0, 1.0];
        let normal = |theta: f64| {
            let t = theta.to_radians();
            [t.sin(), 0.0, -t.cos()]
        };
        assert!(!turned_beyond(normal(60.0), p, 70.0));
        assert!(turned_beyond(normal(71.0), p, 70.0));
        // The other side of the sheet (the normal pointing away) counts the same.
        assert!(turned_beyond(vec3::scale(normal(71.0), -1.0), p, 70.0));
        assert!(!turned_beyond([0.0; 3], p, 70.0));
    }
}
