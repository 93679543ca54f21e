//! The ground in the physics world, wherever the robot walks.
//!
//! Flat ground is a half-space (z <= 0): it has no edge. Any other terrain is square
//! heightfield tiles of [`TILE_CELLS`] cells, made from the terrain function around the
//! robot as it walks: the tiles within [`NEAR`] of the body are in the world, those within
//! [`AHEAD`] are sampled beforehand, a few columns per control period, and those beyond
//! [`AHEAD`] plus half a tile are dropped. Tiles lie on one lattice of points
//! `terrain::PHYSICS_CELL` apart from the origin, so neighbours have exactly the same heights
//! on their shared border: a foot on a seam stands on the same surface as anywhere else
//! (rapier sees two contacts there, whose impulses add up to the one it would have).
//!
//! Everything here follows from the body's position at the start of a control period, never
//! from the wall clock: a tile enters the world at the same tick in every run and mode. When
//! a tile is needed before its sampling is done (the robot outran it), the rest is sampled at
//! once; at the fastest accepted walk it has a tile and a half of walking (7 s) to finish.

use std::collections::BTreeMap;

use rapier3d::prelude::*;

use crate::terrain::{Grid, PHYSICS_CELL, Terrain};

/// A tile's side in lattice cells (2 m at 2 cm).
pub const TILE_CELLS: i64 = 100;
/// Tiles within this distance (m, along x or y) of the body are in the world: more than the
/// legs reach (0.45 m) and a control period's walk, whatever the heading.
pub const NEAR: f64 = 1.5;
/// Tiles within this distance (m) of the body are sampled ahead of need.
pub const AHEAD: f64 = 3.0;
/// Lattice columns sampled per control period: a tile's 101 in 13 periods, about 0.1 ms of
/// a period (`hexapod bench realtime` checks that it makes no tick late).
const COLUMNS_PER_PERIOD: usize = 8;

/// A tile's index: it covers lattice points `index * TILE_CELLS ..= (index + 1) * TILE_CELLS`
/// along x and y.
pub type TileIndex = [i64; 2];

/// The tiles whose square overlaps the square of half side `reach` around `(x, y)`, in a
/// fixed order.
fn tiles_within(x: f64, y: f64, reach: f64) -> Vec<TileIndex> {
    let size = TILE_CELLS as f64 * PHYSICS_CELL;
    let range = |centre: f64| ((centre - reach) / size).floor() as i64..=((centre + reach) / size).floor() as i64;
    range(x).flat_map(|i| range(y).map(move |j| [i, j])).collect()
}

fn unsampled_tile(index: TileIndex) -> Grid {
    Grid::unsampled([index[0] * TILE_CELLS, index[1] * TILE_CELLS], TILE_CELLS as usize + 1, PHYSICS_CELL)
}

/// A sampled tile as a fixed heightfield collider at its place. parry's heightfields are
/// y-up, with rows along z and columns along x, centred on their origin: turned +90 deg about
/// x, their y is our z and their z is our -y, which is how [`Grid`] orders its rows.
fn tile_collider(grid: &Grid) -> ColliderBuilder {
    let heights = Array2::new(grid.points, grid.points, grid.heights.clone());
    let size = grid.size();
    let [x, y] = grid.centre();
    let y_up_to_z_up = Rotation::from_axis_angle(Vector::X, std::f64::consts::FRAC_PI_2);
    ColliderBuilder::heightfield_with_flags(heights, Vector::new(size, 1.0, size), HeightFieldFlags::FIX_INTERNAL_EDGES)
        .position(Pose::from_parts(Vector::new(x, y, 0.0), y_up_to_z_up))
}

/// What every ground collider is made of.
#[derive(Debug, Clone, Copy)]
pub struct Material {
    pub friction: f64,
    pub groups: InteractionGroups,
}

impl Material {
    fn make(self, collider: ColliderBuilder) -> ColliderBuilder {
        collider.friction(self.friction).collision_groups(self.groups)
    }
}

/// The ground's colliders and the tiles on their way.
#[derive(Debug)]
pub struct Ground {
    terrain: Terrain,
    material: Material,
    half_space: Option<ColliderHandle>,
    in_world: BTreeMap<TileIndex, ColliderHandle>,
    /// Tiles sampled or being sampled, not yet in the world; sampled in index order.
    ahead: BTreeMap<TileIndex, Grid>,
}

impl Ground {
    /// The ground around the start, in `world`.
    pub fn new(terrain: &Terrain, world: &mut PhysicsWorld, material: Material) -> Ground {
        let mut ground = Ground { terrain: terrain.clone(), material, half_space: None, in_world: BTreeMap::new(), ahead: BTreeMap::new() };
        if terrain.is_flat() {
            let half_space = material.make(ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::Z)));
            ground.half_space = Some(world.insert_collider(half_space, None));
        } else {
            ground.follow(world, [0.0, 0.0]);
        }
        ground
    }

    /// Bring the ground up to date for a body at `(x, y)`: put the tiles it needs into the
    /// world, sample some of those it will need, drop those it left behind. Call once per
    /// control period.
    pub fn follow(&mut self, world: &mut PhysicsWorld, [x, y]: [f64; 2]) {
        if self.half_space.is_some() {
            return;
        }
        for index in tiles_within(x, y, NEAR) {
            if self.in_world.contains_key(&index) {
                continue;
            }
            let mut grid = self.ahead.remove(&index).unwrap_or_else(|| unsampled_tile(index));
            grid.sample_columns(&self.terrain, grid.points);
            let handle = world.insert_collider(self.material.make(tile_collider(&grid)), None);
            self.in_world.insert(index, handle);
        }
        for index in tiles_within(x, y, AHEAD) {
            if !self.in_world.contains_key(&index) {
                self.ahead.entry(index).or_insert_with(|| unsampled_tile(index));
            }
        }
        let mut budget = COLUMNS_PER_PERIOD;
        for grid in self.ahead.values_mut().filter(|grid| !grid.is_sampled()) {
            let before = grid.heights.len();
            grid.sample_columns(&self.terrain, budget);
            budget -= (grid.heights.len() - before) / grid.points;
            if budget == 0 {
                break;
            }
        }
        let keep = tiles_within(x, y, AHEAD + TILE_CELLS as f64 * PHYSICS_CELL / 2.0);
        self.ahead.retain(|index, _| keep.contains(index));
        let dropped: Vec<TileIndex> = self.in_world.keys().filter(|index| !keep.contains(index)).copied().collect();
        for index in dropped {
            let handle = self.in_world.remove(&index).expect("listed above");
            world.remove_collider(handle);
        }
    }

    /// The tiles in the world, in index order (none for flat ground).
    pub fn tiles(&self) -> impl Iterator<Item = TileIndex> + '_ {
        self.in_world.keys().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLAIN: Material = Material { friction: 1.0, groups: InteractionGroups::all() };

    #[test]
    fn the_tiles_near_the_body_are_in_the_world_and_those_left_behind_are_dropped() {
        let terrain: Terrain = "rough:0.02,0.3,4".parse().unwrap();
        let mut world = PhysicsWorld::new();
        let mut ground = Ground::new(&terrain, &mut world, PLAIN);
        assert_eq!(ground.tiles().collect::<Vec<_>>(), vec![[-1, -1], [-1, 0], [0, -1], [0, 0]]);
        for step in 0..=2000 {
            ground.follow(&mut world, [step as f64 * 0.01, 0.0]);
        }
        assert_eq!(ground.tiles().collect::<Vec<_>>(), vec![[8, -1], [8, 0], [9, -1], [9, 0], [10, -1], [10, 0]]);
        assert_eq!(world.colliders.len(), 6, "no tile stays behind");
    }

    /// A foot (a 15 mm ball) dropped onto the ground as far from the start as a step may
    /// stand comes to rest on it, on flat ground and on rough ground on a tile seam.
    #[test]
    fn the_ground_holds_a_foot_beyond_the_farthest_point_a_run_can_reach() {
        let far = crate::terrain::FARTHEST_STEP;
        for (text, at) in [("flat", [far, -far]), ("rough:0.02,0.3,9", [far, 0.3])] {
            let terrain: Terrain = text.parse().unwrap();
            let mut world = PhysicsWorld::new();
            world.gravity = Vector::new(0.0, 0.0, -9.81);
            world.integration_parameters.dt = 0.0025;
            let mut ground = Ground::new(&terrain, &mut world, PLAIN);
            ground.follow(&mut world, at);
            let surface = terrain.height_at(at[0], at[1]);
            let (foot, _) = world.insert(
                // A foot does not roll: it is held by its leg.
                RigidBodyBuilder::dynamic().translation(Vector::new(at[0], at[1], surface + 0.05)).lock_rotations(),
                ColliderBuilder::ball(0.015).density(1000.0),
            );
            for _ in 0..400 {
                world.step();
            }
            let rest = world.bodies[foot].translation();
            let surface = terrain.height_at(rest.x, rest.y);
            assert!((rest.z - 0.015 - surface).abs() < 2e-3, "{text}: the foot at {rest:?} over ground at {surface}");
            assert!(world.bodies[foot].linvel().length() < 1e-3, "{text}: still moving");
        }
    }

    #[test]
    fn tiles_are_sampled_ahead_a_few_columns_per_period() {
        let terrain: Terrain = "slope:5".parse().unwrap();
        let mut world = PhysicsWorld::new();
        let mut ground = Ground::new(&terrain, &mut world, PLAIN);
        let sampled = |ground: &Ground| ground.ahead.values().map(|grid| grid.heights.len() / grid.points).sum::<usize>();
        assert_eq!(sampled(&ground), COLUMNS_PER_PERIOD, "the first period's");
        ground.follow(&mut world, [0.0, 0.0]);
        assert_eq!(sampled(&ground), 2 * COLUMNS_PER_PERIOD);
        for _ in 0..1000 {
            ground.follow(&mut world, [0.0, 0.0]);
        }
        assert!(ground.ahead.values().all(Grid::is_sampled));
        assert_eq!(ground.ahead.len(), 16 - 4, "the tiles within 3 m, less the four in the world");
    }
}
