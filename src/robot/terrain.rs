//! The ground the robot walks on: flat, a flight of stairs up and down, or a slope.

use super::record::TerrainBox;
use nalgebra::{Unit, UnitQuaternion, Vector3};

/// Where the stairs or the slope begin, ahead of the robot's start (m).
pub const START_X: f64 = 0.25;
/// Steps up (and as many down) in a flight of stairs.
pub const STAIR_STEPS: usize = 5;
/// The landing between the flights, in treads.
pub const LANDING_TREADS: usize = 3;

/// A terrain, as `--terrain` names it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Terrain {
    /// A level floor at z = 0.
    Flat,
    /// Flat to [`START_X`], then [`STAIR_STEPS`] steps up, a landing, and as many steps down.
    Stairs {
        /// Height of one step (m).
        rise: f64,
        /// Depth of one step (m).
        tread: f64,
    },
    /// Flat to [`START_X`], then a plane rising at this angle (degrees; negative goes down).
    Slope {
        /// Inclination (degrees).
        deg: f64,
    },
}

impl Terrain {
    /// Parses `flat`, `stairs:RISE:TREAD` (metres) or `slope:DEG`; the error says what is accepted.
    pub fn parse(text: &str) -> Result<Terrain, String> {
        let usage =
            "expected `flat`, `stairs:RISE:TREAD` (metres, e.g. stairs:0.02:0.12) or `slope:DEG` (e.g. slope:5)";
        let parts: Vec<&str> = text.trim().split(':').collect();
        let num = |s: &str, what: &str| -> Result<f64, String> {
            match s.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(format!("`{s}` is not a number for the {what}; {usage}")),
            }
        };
        match parts.as_slice() {
            ["flat"] => Ok(Terrain::Flat),
            ["stairs", rise, tread] => {
                let (rise, tread) = (num(rise, "rise")?, num(tread, "tread")?);
                if !(0.0..=0.5).contains(&rise) || !(0.01..=2.0).contains(&tread) {
                    return Err(format!(
                        "stairs need 0 <= RISE <= 0.5 m and 0.01 <= TREAD <= 2 m, not {rise} and {tread}"
                    ));
                }
                Ok(Terrain::Stairs { rise, tread })
            }
            ["slope", deg] => {
                let deg = num(deg, "angle")?;
                if deg.abs() > 45.0 {
                    return Err(format!("a slope of {deg}° is steeper than 45°, which no robot here can stand on"));
                }
                Ok(Terrain::Slope { deg })
            }
            _ => Err(format!("unknown terrain `{text}`; {usage}")),
        }
    }

    /// The static boxes that make up this terrain.
    pub fn boxes(&self) -> Vec<TerrainBox> {
        // A floor 40 m square and 0.1 m thick, its top at z = 0.
        let floor = TerrainBox {
            center: [0.0, 0.0, -0.05].into(),
            half: [20.0, 20.0, 0.05].into(),
            rotation: UnitQuaternion::identity(),
        };
        let mut boxes = vec![floor];
        match *self {
            Terrain::Flat => {}
            Terrain::Stairs { rise, tread } => {
                // Each step is a block from the floor up to its own height, 1 m wide.
                let mut x = START_X;
                let heights: Vec<f64> = (1..=STAIR_STEPS)
                    .map(|k| k as f64 * rise)
                    .chain(std::iter::repeat_n(STAIR_STEPS as f64 * rise, LANDING_TREADS))
                    .chain((1..STAIR_STEPS).rev().map(|k| k as f64 * rise))
                    .collect();
                for h in heights {
                    if h > 0.0 {
                        boxes.push(TerrainBox {
                            center: Vector3::new(x + tread / 2.0, 0.0, h / 2.0),
                            half: Vector3::new(tread / 2.0, 0.5, h / 2.0),
                            rotation: UnitQuaternion::identity(),
                        });
                    }
                    x += tread;
                }
            }
            Terrain::Slope { deg } => {
                // A 10 m plate hinged at (START_X, 0), its top face through that line. Rotating
                // about -y by θ lifts +x by θ.
                let th = deg.to_radians();
                let (half_len, half_thick) = (5.0, 0.05);
                let dir = Vector3::new(th.cos(), 0.0, th.sin());
                let up = Vector3::new(-th.sin(), 0.0, th.cos());
                let center = Vector3::new(START_X, 0.0, 0.0) + dir * half_len - up * half_thick;
                boxes.push(TerrainBox {
                    center,
                    half: Vector3::new(half_len, 1.0, half_thick),
                    rotation: UnitQuaternion::from_axis_angle(&Unit::new_unchecked(Vector3::new(0.0, -1.0, 0.0)), th),
                });
            }
        }
        boxes
    }

    /// Height of the walking surface at x (ahead of the start), for placing and judging the robot.
    pub fn height_at(&self, x: f64) -> f64 {
        match *self {
            Terrain::Flat => 0.0,
            Terrain::Stairs { rise, tread } => {
                if x < START_X {
                    return 0.0;
                }
                let k = ((x - START_X) / tread).floor() as usize;
                let up = STAIR_STEPS;
                let top = up + LANDING_TREADS;
                let steps = if k < up {
                    k + 1
                } else if k < top {
                    up
                } else if k < top + up - 1 {
                    up - 1 - (k - top)
                } else {
                    0
                };
                steps as f64 * rise
            }
            Terrain::Slope { deg } => {
                if x < START_X {
                    0.0
                } else {
                    (x - START_X) * deg.to_radians().tan()
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_form_and_explains_mistakes() {
        assert_eq!(Terrain::parse("flat"), Ok(Terrain::Flat));
        assert_eq!(Terrain::parse("stairs:0.02:0.12"), Ok(Terrain::Stairs { rise: 0.02, tread: 0.12 }));
        assert_eq!(Terrain::parse("slope:-5"), Ok(Terrain::Slope { deg: -5.0 }));
        for bad in ["", "hill", "stairs:0.02", "stairs:x:0.1", "stairs:1:0.1", "slope:80", "slope:nan", "flat:1"] {
            let e = Terrain::parse(bad).expect_err(bad);
            assert!(e.contains("expected") || e.contains("need") || e.contains("steeper"), "{bad}: {e}");
        }
    }

    #[test]
    fn stairs_rise_then_fall_and_boxes_match_heights() {
        let t = Terrain::Stairs { rise: 0.02, tread: 0.1 };
        assert_eq!(t.height_at(0.0), 0.0);
        assert!((t.height_at(START_X + 0.05) - 0.02).abs() < 1e-12);
        assert!((t.height_at(START_X + 0.45) - 0.10).abs() < 1e-12);
        assert!((t.height_at(START_X + 0.75) - 0.10).abs() < 1e-12);
        assert!((t.height_at(START_X + 0.85) - 0.08).abs() < 1e-12);
        assert_eq!(t.height_at(START_X + 5.0), 0.0);
        // Every block's top is the surface height over its middle.
        for b in &t.boxes()[1..] {
            let top = b.center[2] + b.half[2];
            assert!((top - t.height_at(b.center[0])).abs() < 1e-12);
        }
    }

    #[test]
    fn the_slope_surface_passes_through_its_hinge() {
        let t = Terrain::Slope { deg: 10.0 };
        let b = t.boxes()[1];
        // The top face's centre, in world: centre + R * (0, 0, half_thick).
        let up = b.rotation * Vector3::new(0.0, 0.0, b.half.z);
        let top = [b.center[0] + up[0], b.center[2] + up[2]];
        let expect = t.height_at(top[0]);
        assert!((top[1] - expect).abs() < 1e-9, "{top:?} {expect}");
    }
}
