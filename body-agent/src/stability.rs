//! Static stability margin: the signed distance from the centre of mass's ground projection
//! to the edge of the support polygon (the convex hull of the feet in contact).
//! Positive inside, negative outside; with fewer than three feet the polygon has no inside,
//! so the margin is minus the distance to the segment or point (at best zero).
//!
//! For a run's figures a polygon without an inside is not a distance at all: it is counted
//! ([`StabilityRecord`]), so no figure is ever infinite.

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

/// The margin of `com` in the support polygon of `feet`; `None` when the feet span no area
/// (fewer than three, or all on one line).
pub fn polygon_margin(com: Point, feet: &[Point]) -> Option<f64> {
    (convex_hull(feet).len() >= 3).then(|| stability_margin(com, feet))
}

/// The centre of pressure of loaded feet: their positions weighted by the vertical force
/// each carries (N); `None` when they carry nothing.
pub fn centre_of_pressure(loaded: &[(Point, f64)]) -> Option<Point> {
    let total: f64 = loaded.iter().map(|(_, f)| f.max(0.0)).sum();
    (total > 0.0).then(|| {
        let weighted = |i: usize| loaded.iter().map(|(p, f)| p[i] * f.max(0.0)).sum::<f64>() / total;
        [weighted(0), weighted(1)]
    })
}

/// A run's stability figure: the least margin over the ticks whose polygon has an inside,
/// how many ticks were below zero, and how many had fewer than three feet (or all on a line).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StabilityRecord {
    pub ticks: u64,
    pub below_zero: u64,
    pub fewer_than_three_feet: u64,
    pub min_margin: Option<f64>,
}

impl StabilityRecord {
    /// One tick's margin (`None`: no polygon; counted as below zero too).
    pub fn record(&mut self, margin: Option<f64>) {
        self.ticks += 1;
        match margin {
            Some(m) => {
                self.min_margin = Some(self.min_margin.map_or(m, |least| least.min(m)));
                self.below_zero += u64::from(m < 0.0);
            }
            None => {
                self.fewer_than_three_feet += 1;
                self.below_zero += 1;
            }
        }
    }

    /// Fraction of ticks below zero (a tick without a polygon counts).
    pub fn below_zero_fraction(&self) -> f64 {
        if self.ticks == 0 { 0.0 } else { self.below_zero as f64 / self.ticks as f64 }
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
        let iter: Box<dyn Iterator<Item = &Point>> = if pass == 0 { Box::new(sorted.iter()) } else { Box::new(sorted.iter().rev()) };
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
    fn a_degenerate_polygon_is_counted_not_measured() {
        let mut record = StabilityRecord::default();
        record.record(polygon_margin([0.0, 0.0], &[[0.24, 0.32], [0.0, -0.32], [-0.24, 0.32]]));
        record.record(polygon_margin([0.0, 0.0], &[[0.24, 0.32], [0.0, -0.32]]));
        record.record(polygon_margin([0.0, 0.0], &[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]));
        assert_eq!((record.ticks, record.fewer_than_three_feet, record.below_zero), (3, 2, 2));
        assert!(record.min_margin.is_some_and(|m| m > 0.0 && m.is_finite()));
        assert!((record.below_zero_fraction() - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn the_centre_of_pressure_leans_to_the_foot_that_carries_more() {
        let cop = centre_of_pressure(&[([0.0, 0.0], 10.0), ([1.0, 0.0], 30.0)]).unwrap();
        assert!((cop[0] - 0.75).abs() < 1e-12 && cop[1] == 0.0);
        assert_eq!(centre_of_pressure(&[([0.0, 0.0], 0.0)]), None);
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
