//! The ground as Foxglove sees it (`/ground`, a `foxglove.SceneUpdate` in the `world`
//! frame): the terrain the physics walks on, from the same description, as one indexed
//! triangle mesh coloured by height.
//!
//! The view follows the robot: it shows the square of `VIEW_HALF_SIZE` around a centre that
//! moves in steps of `FOLLOW_STEP` (m) with the body, and is sent again (same entity id, so
//! it replaces the last) whenever that centre moves. Flat ground is one square (the layout's
//! grid shows it). Any other terrain is sampled every `VIEW_CELL`: coarser than the physics
//! tiles (2 cm), so that the message stays near a megabyte.

use foxglove::messages::{Color, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, TriangleListPrimitive, Vector3};
use physics_agent::terrain::{Grid, Terrain};

use runtime::wire;

const VIEW_CELL: f64 = 0.05;
const VIEW_HALF_SIZE: f64 = 4.0;
/// How far (m) the view's centre moves at a time.
const FOLLOW_STEP: f64 = 2.0;
const LOW: [f64; 3] = [0.35, 0.45, 0.30];
const HIGH: [f64; 3] = [0.80, 0.75, 0.55];

/// The ground around the robot, encoded once per place (a rough terrain's mesh is large).
#[derive(Debug, Clone)]
pub struct GroundView {
    terrain: Terrain,
    /// The view's centre, in steps of `FOLLOW_STEP` along x and y.
    centre: [i64; 2],
    encoded: Vec<u8>,
}

impl GroundView {
    /// The view around the start.
    pub fn new(terrain: &Terrain) -> GroundView {
        GroundView { terrain: terrain.clone(), centre: [0, 0], encoded: wire::encode(&ground_scene(terrain, [0, 0])) }
    }

    /// Follow a body at world `(x, y)`: true when the view moved (and should be sent again).
    pub fn follow(&mut self, [x, y]: [f64; 2]) -> bool {
        let centre = [(x / FOLLOW_STEP).round() as i64, (y / FOLLOW_STEP).round() as i64];
        if centre == self.centre {
            return false;
        }
        self.centre = centre;
        self.encoded = wire::encode(&ground_scene(&self.terrain, centre));
        true
    }

    /// The current view as a `foxglove.SceneUpdate`.
    pub fn encoded(&self) -> &[u8] {
        &self.encoded
    }
}

/// The terrain around `centre` (in steps of `FOLLOW_STEP`) as a scene.
pub fn ground_scene(terrain: &Terrain, centre: [i64; 2]) -> SceneUpdate {
    let (points, indices) = if terrain.is_flat() { flat_square(centre) } else { sampled_mesh(terrain, centre) };
    let (low, high) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.z), hi.max(p.z)));
    let colors = points.iter().map(|p| height_colour(p.z, low, high)).collect();
    let mesh = TriangleListPrimitive {
        pose: Some(Pose {
            position: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }),
            orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
        }),
        points,
        color: None,
        colors,
        indices,
    };
    let entity = SceneEntity { frame_id: "world".into(), id: "ground".into(), triangles: vec![mesh], ..SceneEntity::default() };
    SceneUpdate { deletions: Vec::new(), entities: vec![entity] }
}

/// Flat ground is twice as large a square: one quad costs nothing.
fn flat_square(centre: [i64; 2]) -> (Vec<Point3>, Vec<u32>) {
    let h = 2.0 * VIEW_HALF_SIZE;
    let [cx, cy] = centre.map(|c| c as f64 * FOLLOW_STEP);
    let points = [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(x, y)| Point3 { x: cx + x, y: cy + y, z: 0.0 }).to_vec();
    (points, vec![0, 1, 2, 0, 2, 3])
}

/// The terrain on a lattice like the physics tiles', coarser, as points in the grid's order
/// and two triangles per cell.
fn sampled_mesh(terrain: &Terrain, centre: [i64; 2]) -> (Vec<Point3>, Vec<u32>) {
    let cells_per_step = (FOLLOW_STEP / VIEW_CELL).round() as i64;
    let half_cells = (VIEW_HALF_SIZE / VIEW_CELL).round() as i64;
    let first = centre.map(|c| c * cells_per_step - half_cells);
    let mut grid = Grid::unsampled(first, 2 * half_cells as usize + 1, VIEW_CELL);
    grid.sample_columns(terrain, grid.points);
    let n = grid.points;
    let mut points = Vec::with_capacity(n * n);
    for column in 0..n {
        for row in 0..n {
            points.push(Point3 { x: grid.x(column), y: grid.y(row), z: grid.height(row, column) });
        }
    }
    let index = |row: usize, column: usize| (row + column * n) as u32;
    let mut indices = Vec::with_capacity((n - 1) * (n - 1) * 6);
    for row in 0..n - 1 {
        for column in 0..n - 1 {
            // Rows run towards -y: a corner, the one below it, below-right, right. Counter-
            // clockwise seen from above, so the faces point up.
            let (a, below, diagonal, right) =
                (index(row, column), index(row + 1, column), index(row + 1, column + 1), index(row, column + 1));
            indices.extend_from_slice(&[a, below, diagonal, a, diagonal, right]);
        }
    }
    (points, indices)
}

fn height_colour(z: f64, low: f64, high: f64) -> Color {
    let t = if high > low { (z - low) / (high - low) } else { 0.5 };
    let mix = |i: usize| LOW[i] + (HIGH[i] - LOW[i]) * t;
    Color { r: mix(0), g: mix(1), b: mix(2), a: 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_ground_is_one_square_and_rough_ground_a_mesh_at_its_heights() {
        let flat = ground_scene(&Terrain::flat(), [0, 0]);
        assert_eq!(flat.entities[0].triangles[0].indices.len(), 6);
        let terrain: Terrain = "rough:0.03,0.3,2".parse().unwrap();
        let scene = ground_scene(&terrain, [0, 0]);
        let mesh = &scene.entities[0].triangles[0];
        assert_eq!(mesh.points.len(), 161 * 161);
        assert_eq!(mesh.colors.len(), mesh.points.len());
        assert_eq!(mesh.indices.len(), 160 * 160 * 6);
        assert!(mesh.indices.iter().all(|&i| (i as usize) < mesh.points.len()));
        assert!(mesh.points.iter().all(|p| (p.z - terrain.height_at(p.x, p.y)).abs() < 1e-12));
        assert!(mesh.points.iter().any(|p| p.z > 0.01), "the bumps are there");
        assert_eq!(scene.entities[0].frame_id, "world");
        // Every face points up: counter-clockwise seen from above.
        for triangle in mesh.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|i| &mesh.points[triangle[i] as usize]);
            assert!((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x) > 0.0);
        }
    }

    #[test]
    fn the_view_follows_the_robot_in_steps_and_shows_the_ground_where_it_is() {
        let terrain: Terrain = "rough:0.03,0.3,2+slope:4".parse().unwrap();
        let mut view = GroundView::new(&terrain);
        assert!(!view.follow([0.9, -0.9]), "still around the start");
        assert!(view.follow([301.1, 0.0]));
        assert!(!view.follow([301.5, 0.2]));
        let scene = ground_scene(&terrain, view.centre);
        let mesh = &scene.entities[0].triangles[0];
        let (xs, ys): (Vec<f64>, Vec<f64>) = mesh.points.iter().map(|p| (p.x, p.y)).unzip();
        let range = |v: &[f64]| v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        assert_eq!(range(&xs), (298.0, 306.0));
        assert_eq!(range(&ys), (-4.0, 4.0));
        assert!(mesh.points.iter().all(|p| (p.z - terrain.height_at(p.x, p.y)).abs() < 1e-9));
    }
}
