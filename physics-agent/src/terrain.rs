//! The ground the robot walks on: a height function `z = h(x, y)` (world frame, m) built from
//! a short description, so that every process (physics, the recorder, the live view) makes
//! the same ground from the same text.
//!
//! `flat`, or features joined by `+`:
//!
//! - `rough:AMPLITUDE[,WAVELENGTH][,SEED]`: Perlin noise (the `noise` crate, seeded, so the
//!   same seed is the same ground), two octaves (WAVELENGTH and half of it, default 0.3 m),
//!   never more than AMPLITUDE above or below zero; without a SEED a run uses its own seed
//!   ([`Terrain::with_default_seed`]), so each start of a sweep meets other ground;
//! - `slope:DEGREES`: the ground rises (negative: falls) along +x at that angle;
//! - `step:HEIGHT@X`: the ground is HEIGHT higher (negative: lower) from x = X on.
//!
//! Every run starts on level ground: the robot's feet stand within 0.35 m of the origin, so
//! roughness fades in between `START_PAD` and `START_PAD + FADE` from it, a slope starts at
//! x = `START_PAD`, and a step may not be nearer than that.

use std::fmt;
use std::str::FromStr;

use noise::{NoiseFn, Perlin};

/// Radius (m) around the start that is level ground, whatever the terrain.
pub const START_PAD: f64 = 0.45;
/// Distance (m) over which roughness fades in beyond the start pad.
const FADE: f64 = 0.35;
const DEFAULT_WAVELENGTH: f64 = 0.3;
/// The physics heightfield's cell (m): fine against the 0.3 m bumps and the 15 mm foot, so a
/// step's riser is one cell (56 deg for 3 cm).
pub const PHYSICS_CELL: f64 = 0.02;
/// How far (m) a step may stand from the start: beyond the 720 m that the fastest accepted
/// walk of the longest accepted duration covers.
pub const FARTHEST_STEP: f64 = 1000.0;

/// The terrain sampled on a square patch of the lattice of points `cell` apart that starts at
/// the origin: column `c` at x = (first[0] + c) cell, row `r` at y = (first[1] + points - 1 - r)
/// cell (rows run towards -y, as a y-up heightfield turned z-up needs), `heights[r + c points]`,
/// column-major. Lattice points are computed from whole indices, so two patches that share a
/// border have exactly the same heights on it.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub points: usize,
    /// The lattice indices (x, y) of the patch's corner nearest -x, -y.
    pub first: [i64; 2],
    pub cell: f64,
    pub heights: Vec<f64>,
}

impl Grid {
    /// A patch of `points` x `points` lattice points from `first` on, not yet sampled.
    pub fn unsampled(first: [i64; 2], points: usize, cell: f64) -> Grid {
        Grid { points, first, cell, heights: Vec::with_capacity(points * points) }
    }

    pub fn x(&self, column: usize) -> f64 {
        (self.first[0] + column as i64) as f64 * self.cell
    }

    pub fn y(&self, row: usize) -> f64 {
        (self.first[1] + (self.points - 1 - row) as i64) as f64 * self.cell
    }

    /// The patch's centre (m).
    pub fn centre(&self) -> [f64; 2] {
        let half = (self.points - 1) as f64 * self.cell / 2.0;
        [self.first[0] as f64 * self.cell + half, self.first[1] as f64 * self.cell + half]
    }

    /// The side of the patch (m).
    pub fn size(&self) -> f64 {
        (self.points - 1) as f64 * self.cell
    }

    pub fn height(&self, row: usize, column: usize) -> f64 {
        self.heights[row + column * self.points]
    }

    pub fn is_sampled(&self) -> bool {
        self.heights.len() == self.points * self.points
    }

    /// Sample up to `columns` more columns of `terrain` (the physics spreads a tile's
    /// sampling over several control periods).
    pub fn sample_columns(&mut self, terrain: &Terrain, columns: usize) {
        let done = self.heights.len() / self.points;
        for column in done..(done + columns).min(self.points) {
            for row in 0..self.points {
                let height = terrain.height_at(self.x(column), self.y(row));
                self.heights.push(height);
            }
        }
    }
}

/// One feature of the ground; the terrain's height is their sum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Feature {
    /// `seed: None` until a run gives it one ([`Terrain::with_default_seed`]).
    Rough {
        amplitude: f64,
        wavelength: f64,
        seed: Option<u32>,
    },
    Slope {
        degrees: f64,
    },
    Step {
        height: f64,
        at_x: f64,
    },
}

/// The ground: flat (no features) or the sum of its features.
#[derive(Debug, Clone, Default)]
pub struct Terrain {
    features: Vec<Feature>,
    /// One noise generator per rough feature, in order.
    noise: Vec<Perlin>,
}

impl PartialEq for Terrain {
    fn eq(&self, other: &Self) -> bool {
        self.features == other.features
    }
}

impl Terrain {
    pub fn flat() -> Terrain {
        Terrain::default()
    }

    fn from_features(features: Vec<Feature>) -> Terrain {
        let noise = features
            .iter()
            .filter_map(|f| match f {
                Feature::Rough { seed, .. } => Some(Perlin::new(seed.unwrap_or(0))),
                _ => None,
            })
            .collect();
        Terrain { features, noise }
    }

    /// This terrain with `seed` for every rough feature that has none.
    pub fn with_default_seed(&self, seed: u64) -> Terrain {
        let features = self
            .features
            .iter()
            .map(|feature| match *feature {
                Feature::Rough { amplitude, wavelength, seed: None } => {
                    Feature::Rough { amplitude, wavelength, seed: Some((seed % (u64::from(u32::MAX) + 1)) as u32) }
                }
                other => other,
            })
            .collect();
        Terrain::from_features(features)
    }

    pub fn is_flat(&self) -> bool {
        self.features.is_empty()
    }

    pub fn features(&self) -> &[Feature] {
        &self.features
    }

    /// The terrain sampled every `cell` (m) within `half_size` (rounded to whole cells) of
    /// the start.
    pub fn grid(&self, half_size: f64, cell: f64) -> Grid {
        let half_cells = (half_size / cell).round().max(1.0) as i64;
        let mut grid = Grid::unsampled([-half_cells, -half_cells], 2 * half_cells as usize + 1, cell);
        grid.sample_columns(self, grid.points);
        grid
    }

    /// The ground's height (m) at world `(x, y)`.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let mut noise = self.noise.iter();
        self.features
            .iter()
            .map(|feature| match *feature {
                Feature::Rough { amplitude, wavelength, .. } => {
                    let perlin = noise.next().expect("one generator per rough feature");
                    amplitude * rough_unit(perlin, x / wavelength, y / wavelength) * fade_in(x.hypot(y))
                }
                Feature::Slope { degrees } => degrees.to_radians().tan() * (x - START_PAD).max(0.0),
                Feature::Step { height, at_x } => {
                    if x >= at_x {
                        height
                    } else {
                        0.0
                    }
                }
            })
            .sum()
    }
}

/// Two octaves of Perlin noise at unit wavelength, in [-1, 1].
fn rough_unit(perlin: &Perlin, u: f64, v: f64) -> f64 {
    let coarse = perlin.get([u, v]);
    let fine = perlin.get([2.0 * u + 17.3, 2.0 * v - 5.1]);
    ((coarse + 0.5 * fine) / 1.5).clamp(-1.0, 1.0)
}

/// 0 on the start pad, 1 beyond its fade, smooth in between.
fn fade_in(radius: f64) -> f64 {
    let s = ((radius - START_PAD) / FADE).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl fmt::Display for Terrain {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.features.is_empty() {
            return f.write_str("flat");
        }
        let parts: Vec<String> = self
            .features
            .iter()
            .map(|feature| match *feature {
                Feature::Rough { amplitude, wavelength, seed: Some(seed) } => format!("rough:{amplitude},{wavelength},{seed}"),
                Feature::Rough { amplitude, wavelength, seed: None } => format!("rough:{amplitude},{wavelength}"),
                Feature::Slope { degrees } => format!("slope:{degrees}"),
                Feature::Step { height, at_x } => format!("step:{height}@{at_x}"),
            })
            .collect();
        f.write_str(&parts.join("+"))
    }
}

/// A terrain description that does not parse, and why (bad input).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct TerrainParseError(String);

impl From<String> for TerrainParseError {
    fn from(why: String) -> TerrainParseError {
        TerrainParseError(why)
    }
}

const FORMS: &str = "flat, rough:AMPLITUDE[,WAVELENGTH][,SEED], slope:DEGREES, step:HEIGHT@X, or features joined by '+'";

fn number(field: &str, text: &str, allowed: std::ops::RangeInclusive<f64>, unit: &str) -> Result<f64, TerrainParseError> {
    let value: f64 = text.trim().parse().map_err(|_| TerrainParseError(format!("{field} {text:?} is not a number")))?;
    if !value.is_finite() || !allowed.contains(&value) {
        return Err(TerrainParseError::from(format!(
            "{field} {value} {unit} is outside the allowed {} to {} {unit}",
            allowed.start(),
            allowed.end()
        )));
    }
    Ok(value)
}

fn parse_feature(text: &str) -> Result<Feature, TerrainParseError> {
    let (kind, values) = text.split_once(':').ok_or_else(|| format!("{text:?} is not a terrain feature: allowed are {FORMS}"))?;
    match kind.trim() {
        "rough" => {
            let parts: Vec<&str> = values.split(',').collect();
            if parts.len() > 3 {
                return Err(format!("rough:{values}: at most AMPLITUDE,WAVELENGTH,SEED").into());
            }
            let amplitude = number("rough amplitude", parts[0], 0.0..=0.1, "m")?;
            let wavelength = parts.get(1).map_or(Ok(DEFAULT_WAVELENGTH), |w| number("rough wavelength", w, 0.05..=5.0, "m"))?;
            let seed = match parts.get(2) {
                Some(s) => {
                    Some(s.trim().parse::<u32>().map_err(|_| format!("rough seed {s:?} is not a whole number from 0 to {}", u32::MAX))?)
                }
                None => None,
            };
            Ok(Feature::Rough { amplitude, wavelength, seed })
        }
        "slope" => Ok(Feature::Slope { degrees: number("slope", values, -30.0..=30.0, "degrees")? }),
        "step" => {
            let (height, at) = values.split_once('@').ok_or_else(|| format!("step:{values}: the form is step:HEIGHT@X (m, m)"))?;
            let height = number("step height", height, -0.1..=0.1, "m")?;
            let at_x = number("step position", at, START_PAD..=FARTHEST_STEP, "m")
                .map_err(|e| format!("{e}: the robot starts on level ground within {START_PAD} m of the origin"))?;
            Ok(Feature::Step { height, at_x })
        }
        other => Err(format!("unknown terrain feature {other:?}: allowed are {FORMS}").into()),
    }
}

impl FromStr for Terrain {
    type Err = TerrainParseError;

    fn from_str(text: &str) -> Result<Terrain, TerrainParseError> {
        let text = text.trim();
        if text == "flat" {
            return Ok(Terrain::flat());
        }
        if text.is_empty() {
            return Err(format!("empty terrain: allowed are {FORMS}").into());
        }
        let features = text.split('+').map(parse_feature).collect::<Result<Vec<_>, _>>()?;
        if features.iter().filter(|f| matches!(f, Feature::Slope { .. })).count() > 1 {
            return Err(TerrainParseError("at most one slope per terrain".into()));
        }
        Ok(Terrain::from_features(features))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_description_round_trips_through_its_text() {
        for text in ["flat", "rough:0.02,0.3,7", "slope:10", "step:0.03@0.8", "slope:-5+rough:0.01,0.5,1"] {
            let terrain: Terrain = text.parse().unwrap();
            assert_eq!(terrain.to_string().parse::<Terrain>().unwrap(), terrain, "{text}");
        }
        let unseeded: Terrain = "rough:0.02".parse().unwrap();
        assert_eq!(unseeded.to_string(), "rough:0.02,0.3");
        assert_eq!(unseeded.with_default_seed(7).to_string(), "rough:0.02,0.3,7");
        assert_eq!("rough:0.02,0.3,1".parse::<Terrain>().unwrap().with_default_seed(7).to_string(), "rough:0.02,0.3,1");
    }

    #[test]
    fn bad_descriptions_name_the_value_and_what_is_allowed() {
        let error = |text: &str| text.parse::<Terrain>().unwrap_err().to_string();
        assert!(error("rough:0.5").contains("0.5 m is outside the allowed 0 to 0.1 m"), "{}", error("rough:0.5"));
        assert!(error("slope:45").contains("45 degrees"));
        assert!(error("step:0.03@0.1").contains("step position 0.1"));
        assert!(error("step:0.03").contains("step:HEIGHT@X"));
        assert!(error("hills:3").contains("allowed are flat"));
        assert!(error("rough:x").contains("\"x\" is not a number"));
        assert!(error("slope:5+slope:3").contains("one slope"));
    }

    #[test]
    fn every_terrain_is_level_on_the_start_pad() {
        let terrain: Terrain = "rough:0.04,0.3,3+slope:10+step:0.03@0.45".parse().unwrap();
        for (x, y) in [(0.0, 0.0), (0.3, 0.3), (-0.44, 0.0), (0.0, 0.449)] {
            assert_eq!(terrain.height_at(x, y), 0.0, "({x}, {y})");
        }
    }

    #[test]
    fn rough_ground_stays_within_its_amplitude_and_is_the_same_for_the_same_seed() {
        let a: Terrain = "rough:0.03,0.3,5".parse().unwrap();
        let b: Terrain = "rough:0.03,0.3,5".parse().unwrap();
        let c: Terrain = "rough:0.03,0.3,6".parse().unwrap();
        let points = (0..2000).map(|i| (1.0 + i as f64 * 0.013, (i as f64 * 0.37).sin() * 2.0));
        let heights: Vec<f64> = points.clone().map(|(x, y)| a.height_at(x, y)).collect();
        assert!(heights.iter().all(|h| h.abs() <= 0.03));
        assert!(heights.iter().any(|h| h.abs() > 0.015), "the ground is really rough");
        assert!(points.clone().all(|(x, y)| b.height_at(x, y) == a.height_at(x, y)));
        assert!(points.filter(|&(x, y)| c.height_at(x, y) != a.height_at(x, y)).count() > 1000);
    }

    #[test]
    fn a_slope_rises_at_its_angle_and_a_step_at_its_position() {
        let slope: Terrain = "slope:10".parse().unwrap();
        let rise = slope.height_at(START_PAD + 1.0, 0.0);
        assert!((rise - 10f64.to_radians().tan()).abs() < 1e-12);
        let step: Terrain = "step:-0.03@1".parse().unwrap();
        assert_eq!(step.height_at(0.99, 0.0), 0.0);
        assert_eq!(step.height_at(1.0, 5.0), -0.03);
    }
}
