//! The walk generator's parameters: seed 001's Table I, with the names and units of the
//! generator it was made with (Einsbon's `setWalkParameter`; docs/walk.md §2).
//!
//! Lengths are millimetres, as in the seed's table; `time_step` is seconds per gait sample (not
//! the physics step). The seed's three parameter sets, Walk1–3, are [`WALKS`].

/// One set of walk parameters (seed 001, Table I; the generator's names in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Samples of double support per step [bodyMovePoint].
    pub body_move_point: usize,
    /// Samples of single support (one foot swinging) per step [legMovePoint].
    pub leg_move_point: usize,
    /// Swing-foot lift (mm) [height].
    pub height: f64,
    /// Step length (mm) [stride].
    pub stride: f64,
    /// How far the hips are lowered from straight legs (mm): the knee bend [sit].
    pub sit: f64,
    /// Sideways sway of the body over the stance foot (mm) [swayBody].
    pub sway_body: f64,
    /// Extra outward swing of the lifted foot (mm) [swayFoot].
    pub sway_foot: f64,
    /// The body ahead of the feet (mm) [bodyPositionForwardPlus; the seed's bodyPositionForward].
    pub body_position_forward: f64,
    /// Samples by which the body sway leads the step [swayShift]; at most `body_move_point`.
    pub sway_shift: usize,
    /// Early in the swing, the foot pushed back (fraction of the half stance length) [liftPush].
    pub lift_push: f64,
    /// Late in the swing, the foot reaching forward and pulled back on landing [landPull].
    pub land_pull: f64,
    /// Seconds per gait sample [timeStep].
    pub time_step: f64,
    /// Softening of touch-down and lift-off (fraction of half the lift) [damping].
    pub damping: f64,
    /// Tangent of the ground's slope: the feet rise by `incline × x` [incline].
    pub incline: f64,
}

impl Params {
    /// Walk1 with its first values (stride 80, sit 40, liftPush 0.3, landPull 0.5).
    pub const WALK1_FIRST: Params = Params {
        body_move_point: 8,
        leg_move_point: 8,
        height: 50.0,
        stride: 80.0,
        sit: 40.0,
        sway_body: 30.0,
        sway_foot: 0.0,
        body_position_forward: 5.0,
        sway_shift: 3,
        lift_push: 0.3,
        land_pull: 0.5,
        time_step: 0.06,
        damping: 0.0,
        incline: 0.0,
    };

    /// What `rnnc walk --robot` walks with unless `--set` says otherwise: Table I values (Walk1's
    /// stride 90, sit 45, liftPush 0.5, landPull 0.7), chosen on biped12 (docs/walk.md §6).
    pub const ROBOT: Params = Params { stride: 90.0, sit: 45.0, lift_push: 0.5, land_pull: 0.7, ..Params::WALK1_FIRST };

    /// Samples per step (one foot's lift and the double support before it).
    pub fn step_points(&self) -> usize {
        self.body_move_point + self.leg_move_point
    }

    /// Samples per gait cycle (a right step and a left step).
    pub fn cycle_points(&self) -> usize {
        2 * self.step_points()
    }

    /// The value of the parameter called `name` (a [`NAMES`] entry).
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "body_move_point" => self.body_move_point as f64,
            "leg_move_point" => self.leg_move_point as f64,
            "height" => self.height,
            "stride" => self.stride,
            "sit" => self.sit,
            "sway_body" => self.sway_body,
            "sway_foot" => self.sway_foot,
            "body_position_forward" => self.body_position_forward,
            "sway_shift" => self.sway_shift as f64,
            "lift_push" => self.lift_push,
            "land_pull" => self.land_pull,
            "time_step" => self.time_step,
            "damping" => self.damping,
            "incline" => self.incline,
            _ => return None,
        })
    }

    /// Sets the parameter called `name`; an unknown name, or a count that is not a whole number
    /// from 0 to 1000, is an error (the message says which).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), String> {
        let count = |v: f64| {
            if v.is_finite() && v.fract() == 0.0 && (0.0..=1000.0).contains(&v) {
                Ok(v as usize)
            } else {
                Err(format!("`{name}` counts samples: a whole number from 0 to 1000, not {v}"))
            }
        };
        match name {
            "body_move_point" => self.body_move_point = count(value)?,
            "leg_move_point" => self.leg_move_point = count(value)?,
            "sway_shift" => self.sway_shift = count(value)?,
            "height" => self.height = value,
            "stride" => self.stride = value,
            "sit" => self.sit = value,
            "sway_body" => self.sway_body = value,
            "sway_foot" => self.sway_foot = value,
            "body_position_forward" => self.body_position_forward = value,
            "lift_push" => self.lift_push = value,
            "land_pull" => self.land_pull = value,
            "time_step" => self.time_step = value,
            "damping" => self.damping = value,
            "incline" => self.incline = value,
            _ => return Err(format!("there is no walk parameter `{name}`")),
        }
        Ok(())
    }

    /// What is wrong with these values, one sentence each (empty: they can be generated; a foot
    /// point out of the legs' reach is found by the inverse kinematics instead).
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.body_move_point == 0 {
            out.push("body_move_point must be at least 1".to_string());
        }
        if self.leg_move_point == 0 {
            out.push("leg_move_point must be at least 1".to_string());
        }
        if self.sway_shift > self.body_move_point {
            out.push(format!(
                "sway_shift ({}) must not exceed body_move_point ({}): the sway leads the step by part of its double support",
                self.sway_shift, self.body_move_point
            ));
        }
        for name in NAMES {
            let v = self.get(name).unwrap_or(f64::NAN);
            if !v.is_finite() {
                out.push(format!("{name} must be a finite number, not {v}"));
            }
        }
        if self.time_step.is_nan() || self.time_step <= 0.0 {
            out.push(format!("time_step must be above 0 s, not {}", self.time_step));
        }
        out
    }

    /// The parameters as `name=value` pairs in [`NAMES`] order.
    pub fn pairs(&self) -> Vec<(&'static str, f64)> {
        NAMES.iter().map(|&n| (n, self.get(n).unwrap_or(f64::NAN))).collect()
    }
}

/// The parameter a name means: snake_case as in [`NAMES`], or the seed's and the generator's
/// camelCase (`liftPush`, `bodyPositionForwardPlus`).
pub fn canonical(name: &str) -> String {
    let mut out = String::new();
    for c in name.trim().chars() {
        if c.is_ascii_uppercase() {
            if !out.is_empty() && !out.ends_with('_') {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    match out.as_str() {
        "body_position_forward_plus" => "body_position_forward".to_string(),
        _ => out,
    }
}

/// What to say about a `--set` of `name` that [`Params::set`] refused: the closest name, or
/// that counts are whole numbers.
pub fn help_for(name: &str) -> String {
    if Params::WALK1_FIRST.get(name).is_some() {
        return "counts of samples (body_move_point, leg_move_point, sway_shift) are whole numbers".to_string();
    }
    match crate::suggest::suggest(name, NAMES) {
        Some(s) => format!("did you mean `{s}`? the parameters are {}", NAMES.join(", ")),
        None => format!("the parameters are {}", NAMES.join(", ")),
    }
}

/// Every parameter name, in Table I's order.
pub const NAMES: [&str; 14] = [
    "body_move_point",
    "leg_move_point",
    "height",
    "stride",
    "sit",
    "sway_body",
    "sway_foot",
    "body_position_forward",
    "sway_shift",
    "lift_push",
    "land_pull",
    "time_step",
    "damping",
    "incline",
];

/// One column of Table I: every parameter either fixed or a list of values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkSet {
    /// `walk1`, `walk2` or `walk3`.
    pub name: &'static str,
    /// The fixed values (the lists' entries replace the fields they name).
    pub base: Params,
    /// Stride values (mm).
    pub stride: &'static [f64],
    /// Sit values (mm), in the table's order.
    pub sit: &'static [f64],
    /// Foot sway values (mm).
    pub sway_foot: &'static [f64],
    /// liftPush values.
    pub lift_push: &'static [f64],
    /// landPull values.
    pub land_pull: &'static [f64],
    /// Damping values.
    pub damping: &'static [f64],
}

impl WalkSet {
    /// The grid of this column, in a fixed order: stride slowest, then sit, sway_foot,
    /// lift_push, land_pull, damping fastest.
    pub fn grid(&self) -> Vec<Params> {
        let mut out = Vec::new();
        for &stride in self.stride {
            for &sit in self.sit {
                for &sway_foot in self.sway_foot {
                    for &lift_push in self.lift_push {
                        for &land_pull in self.land_pull {
                            for &damping in self.damping {
                                out.push(Params { stride, sit, sway_foot, lift_push, land_pull, damping, ..self.base });
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

/// Seed 001's Table I: Walk1 (108 sets), Walk2 (108) and Walk3 (648), 864 in all. Every column
/// shares bodyMovePoint 8, legMovePoint 8, height 50, swayBody 30, bodyPositionForward 5,
/// swayShift 3, timeStep 0.06 and incline 0 (the table's "inline"). Walk1's sit list is printed
/// `[40, 45, 43]`, the others' `[40, 43, 45]`; the order is kept.
pub const WALKS: [WalkSet; 3] = [
    WalkSet {
        name: "walk1",
        base: Params::WALK1_FIRST,
        stride: &[80.0, 85.0, 90.0, 95.0],
        sit: &[40.0, 45.0, 43.0],
        sway_foot: &[0.0],
        lift_push: &[0.3, 0.4, 0.5],
        land_pull: &[0.5, 0.6, 0.7],
        damping: &[0.0],
    },
    WalkSet {
        name: "walk2",
        base: Params::WALK1_FIRST,
        stride: &[70.0, 75.0, 100.0, 105.0],
        sit: &[40.0, 43.0, 45.0],
        sway_foot: &[0.0],
        lift_push: &[0.3, 0.4, 0.5],
        land_pull: &[0.5, 0.6, 0.7],
        damping: &[0.0],
    },
    WalkSet {
        name: "walk3",
        base: Params::WALK1_FIRST,
        stride: &[70.0, 75.0, 100.0, 105.0],
        sit: &[40.0, 43.0, 45.0],
        sway_foot: &[0.0, 1.0],
        lift_push: &[0.3, 0.4, 0.5],
        land_pull: &[0.5, 0.6, 0.7],
        damping: &[0.0, 0.1, 0.2],
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_one_makes_864_sets() {
        let sizes: Vec<usize> = WALKS.iter().map(|w| w.grid().len()).collect();
        assert_eq!(sizes, [108, 108, 648]);
        for w in WALKS {
            for p in w.grid() {
                assert!(p.problems().is_empty(), "{p:?}");
                assert_eq!((p.body_move_point, p.leg_move_point, p.sway_shift), (8, 8, 3));
                assert_eq!((p.height, p.sway_body, p.body_position_forward, p.time_step), (50.0, 30.0, 5.0, 0.06));
            }
        }
    }

    #[test]
    fn set_and_get_agree_and_bad_values_are_named() {
        let mut p = Params::WALK1_FIRST;
        for (k, name) in NAMES.iter().enumerate() {
            p.set(name, k as f64).unwrap();
            assert_eq!(p.get(name), Some(k as f64));
        }
        assert_eq!(canonical("bodyPositionForwardPlus"), "body_position_forward");
        assert_eq!(canonical("liftPush"), "lift_push");
        assert_eq!(canonical("sit"), "sit");
        assert!(p.set("stried", 1.0).unwrap_err().contains("no walk parameter"));
        assert!(p.set("sway_shift", 2.5).unwrap_err().contains("whole number"));
        let mut q = Params::WALK1_FIRST;
        q.sway_shift = 9;
        q.time_step = 0.0;
        q.stride = f64::NAN;
        assert_eq!(q.problems().len(), 3, "{:?}", q.problems());
    }
}
