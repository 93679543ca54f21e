//! Static stability margin: the signed distance from the centre of mass's ground projection
//! to the edge of the support polygon (the convex hull of the feet in contact).
//! Positive inside, negative outside; with fewer than three feet the polygon has no inside,
//! so the margin is minus the distance to the segment or point (at best zero).

/// A point on the ground plane (m).
pub type Point = [f64; 2];

/// Signed distance (m) of `com` to the edge of the convex hull of `feet`.
/// `f64::NEG_INFINITY` when no foot is in contact.
pub fn stability_margin(com: Point, feet: &[Point]) -> f64 {
    let hull = convex_hull(feet);
    match hull.len() {
        0 => f64::NEG_INFINITY,
        1 => -distance(com, hull[0]),
        2 => -segment_distance(com, hull[0], hull[1]),
        n => {
            let edges = (0..n).map(|i| (hull[i], hull[(i + 1) % n]));
            let inside = edges.clone().all(|(a, b)| cross(a, b, com) >= 0.0);
            let nearest = edges.map(|(a, b)| segment_distance(com, a, b)).fold(f64::INFINITY, f64::min);
            if inside { nearest } else { -nearest }
        }
    }
}

/// Counter-clockwise convex hull (Andrew's monotone chain), collinear points dropped.
pub fn convex_hull(points: &[Point]) -> Vec<Point> {
    let mut sorted: Vec<Point> = points.to_vec();
    sorted.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    sorted.dedup();
    if sorted.len() < 3 {
        return sorted;
    }
    let mut hull: Vec<Point> = Vec::with_capacity(2 * sorted.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point>> =
            if pass == 0 { Box::new(sorted.iter()) } else { Box::new(sorted.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    if hull.len() < 3 {
        // All points collinear: keep the two extremes.
        return vec![sorted[0], sorted[sorted.len() - 1]];
    }
    hull
}

fn cross(o: Point, a: Point, b: Point) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn distance(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let length_squared = dx * dx + dy * dy;
    if length_squared == 0.0 {
        return distance(p, a);
    }
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length_squared).clamp(0.0, 1.0);
    distance(p, [a[0] + t * dx, a[1] + t * dy])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inside_a_square_is_the_distance_to_the_nearest_edge() {
        let square = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [0.0, 0.5]];
        assert!((stability_margin([0.0, 0.0], &square) - 1.0).abs() < 1e-12);
        assert!((stability_margin([0.5, 0.0], &square) - 0.5).abs() < 1e-12);
        assert!((stability_margin([3.0, 0.0], &square) + 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_tripod_of_a_walking_hexapod() {
        // L1, R2, L3 feet; the centre of mass at the origin.
        let feet = [[0.24, 0.32], [0.0, -0.32], [-0.24, 0.32]];
        let margin = stability_margin([0.0, 0.0], &feet);
        assert!(margin > 0.0 && margin < 0.32, "{margin}");
        // Shift the centre of mass forwards past the L1-R2 edge.
        assert!(stability_margin([0.3, 0.0], &feet) < 0.0);
    }

    #[test]
    fn fewer_than_three_feet_is_never_stable() {
        assert_eq!(stability_margin([0.0, 0.0], &[]), f64::NEG_INFINITY);
        assert!((stability_margin([0.0, 1.0], &[[0.0, 0.0]]) + 1.0).abs() < 1e-12);
        assert_eq!(stability_margin([0.5, 0.0], &[[0.0, 0.0], [1.0, 0.0]]), 0.0);
        let collinear = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert!((stability_margin([1.0, 0.5], &collinear) + 0.5).abs() < 1e-12);
    }
}
