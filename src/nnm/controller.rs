//! One NNM controller (seed 002 §3.2, Figures 3–6): its sensor, interneuron, motor, controller
//! and angle-boundary networks, the prediction by longest match, and the reinforcement.
//!
//! A *state* is an interneuron associating three sensor neurons: a history of sensor events
//! (newest first, in the sensor network), the tilt direction and the target (each an elemental
//! of its own network): `((history, tilt), target)`. A *controller neuron* associates a state
//! with a motor neuron (an angle increment) and carries a weight, capped at ±[`WEIGHT_CAP`].

use super::network::{Id, Network, OVERSHOOT, UNDERSHOOT};
use serde::{Deserialize, Serialize};

/// Controller weights are capped at ±10 (seed §3.2).
pub const WEIGHT_CAP: i32 = 10;
/// Increments run from -99 to +99 units (seed §3.2).
pub const MAX_INCREMENT: i32 = 99;

/// What a feedback says (seed Table 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Feedback {
    /// The average CoP (or the extension) is on target.
    OnTarget,
    /// Within the tolerance around the target.
    WithinTolerance,
    /// The biped fell.
    Fall,
}

impl Feedback {
    /// The reward of seed Table 6: +3 on target, +1 within tolerance, -2 on a fall.
    pub fn reward(self) -> i32 {
        match self {
            Feedback::OnTarget => 3,
            Feedback::WithinTolerance => 1,
            Feedback::Fall => -2,
        }
    }
}

/// The sensor side of one moment: what a prediction is made from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Context {
    /// Sensor events, newest first.
    pub events: Vec<i64>,
    /// Tilt direction (-1, 0, +1; 0 for controllers without one).
    pub tilt: i64,
    /// Which target the controller is after.
    pub target: i64,
}

/// A prediction from the networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Prediction {
    /// The increment (units).
    pub increment: i32,
    /// The controller neuron it came from.
    pub controller: Id,
    /// Its weight.
    pub weight: i32,
    /// Length of the matched history.
    pub matched: usize,
}

/// The angle-boundary network of a motor group: the limits of the group angle (units), narrowed
/// only when the biped falls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Boundary {
    /// Lowest group angle allowed.
    pub lower: i32,
    /// Highest group angle allowed.
    pub upper: i32,
    /// The limits never come closer to 0 than this.
    pub min_reach: i32,
    /// How many falls narrowed them.
    pub updates: u32,
}

impl Boundary {
    /// Limits `lower..=upper`, never narrowed inside `±min_reach`.
    pub fn new(lower: i32, upper: i32, min_reach: i32) -> Self {
        Boundary { lower, upper, min_reach, updates: 0 }
    }

    /// `increment` from group angle `angle`, saturated so that the result stays within the limits.
    pub fn saturate(&self, angle: i32, increment: i32) -> i32 {
        (angle + increment).clamp(self.lower, self.upper.max(self.lower)) - angle
    }

    /// After a fall: the extreme angle of the history, `extreme`, is excluded (the limit on its
    /// side moves one unit inside it), but never inside `±min_reach`. Returns whether it changed.
    pub fn exclude(&mut self, extreme: i32) -> bool {
        let before = (self.lower, self.upper);
        if extreme > 0 {
            self.upper = self.upper.min(extreme - 1).max(self.min_reach);
        } else if extreme < 0 {
            self.lower = self.lower.max(extreme + 1).min(-self.min_reach);
        }
        let changed = before != (self.lower, self.upper);
        if changed {
            self.updates += 1;
        }
        changed
    }
}

/// Tags of the foreign neurons the interneuron and controller networks refer to.
const TAG_HISTORY: i64 = 1 << 40;
const TAG_TILT: i64 = 2 << 40;
const TAG_TARGET: i64 = 3 << 40;
const TAG_STATE: i64 = 1 << 40;
const TAG_MOTOR: i64 = 2 << 40;

/// One NNM controller's networks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    /// Name (e.g. `double_support`).
    pub name: String,
    /// Sensor events and their histories (CoP, or the observed joint angle).
    pub sensor: Network,
    /// Tilt direction events.
    pub tilt: Network,
    /// Target events.
    pub target: Network,
    /// Interneurons: the states.
    pub inter: Network,
    /// Motor neurons: one per angle increment used.
    pub motor: Network,
    /// Controller neurons: state -> motor links with their weights.
    pub control: Network,
    /// The angle boundary of the controlled motor group.
    pub boundary: Boundary,
}

impl Controller {
    /// A controller with empty networks and the given angle boundary.
    pub fn new(name: &str, boundary: Boundary) -> Self {
        Controller {
            name: name.to_string(),
            sensor: Network::new(),
            tilt: Network::new(),
            target: Network::new(),
            inter: Network::new(),
            motor: Network::new(),
            control: Network::new(),
            boundary,
        }
    }

    /// Neurons in all its networks (the angle boundary counts as its two limit neurons).
    pub fn neuron_count(&self) -> usize {
        [&self.sensor, &self.tilt, &self.target, &self.inter, &self.motor, &self.control]
            .iter()
            .map(|n| n.len())
            .sum::<usize>()
            + 2
    }

    /// The state neuron of each known history length (shortest first), for `ctx`, without making any.
    fn known_states(&self, ctx: &Context) -> Vec<Id> {
        let (Some(tilt), Some(target)) = (self.tilt.find_elemental(ctx.tilt), self.target.find_elemental(ctx.target))
        else {
            return Vec::new();
        };
        let (Some(rt), Some(rg)) =
            (self.inter.find_elemental(TAG_TILT | tilt as i64), self.inter.find_elemental(TAG_TARGET | target as i64))
        else {
            return Vec::new();
        };
        self.sensor
            .match_sequence(&ctx.events)
            .into_iter()
            .map_while(|h| {
                let rh = self.inter.find_elemental(TAG_HISTORY | h as i64)?;
                let ht = self.inter.find(rh, rt)?;
                self.inter.find(ht, rg)
            })
            .collect()
    }

    /// The controller neurons of a state: (controller neuron, increment, weight), newest first.
    fn links(&self, state: Id) -> Vec<(Id, i32, i32)> {
        let Some(rs) = self.control.find_elemental(TAG_STATE | state as i64) else { return Vec::new() };
        self.control
            .children(rs)
            .filter_map(|c| {
                let n = self.control.get(c);
                let motor = self.control.value_of(n.tail)? & !TAG_MOTOR;
                let inc = self.motor.value_of(motor as Id)?;
                Some((c, inc as i32, n.weight))
            })
            .collect()
    }

    /// Seed §3.2: the longest matching history (the longest one whose state has been learned),
    /// then that state's controller neuron of highest weight, if that weight is above
    /// `threshold`. With `backoff`, a state whose best weight is not above it passes the
    /// question to the next shorter matching history, so that the longest match *with a usable
    /// controller neuron* answers; without it, the longest match answers alone. `None` (the caller
    /// then issues a random increment) when no state answers. A link to the zero increment ("hold
    /// still") is not a move and is never predicted: a controller is asked only when off target.
    /// Ties go to the neuron without the overshoot flag, then to the smaller increment.
    pub fn predict(&self, ctx: &Context, threshold: i32, backoff: bool) -> Option<Prediction> {
        let states = self.known_states(ctx);
        for (k, &state) in states.iter().enumerate().rev() {
            let best = self.links(state).into_iter().filter(|l| l.1 != 0).max_by(|a, b| {
                let over = |c: Id| self.control.get(c).flags & OVERSHOOT != 0;
                a.2.cmp(&b.2).then(over(b.0).cmp(&over(a.0))).then(b.1.abs().cmp(&a.1.abs()))
            });
            if let Some(best) = best.filter(|b| b.2 > threshold) {
                return Some(Prediction { increment: best.1, controller: best.0, weight: best.2, matched: k + 1 });
            }
            if !backoff {
                return None;
            }
        }
        None
    }

    /// Feedback for one buffered moment: every history length of `ctx` (each a sensor neuron) is
    /// learned and linked to the motor neuron of `increment` (clamped to ±99), whose weight moves
    /// by the reward, capped at ±10. Returns the controller neurons touched, shortest history first.
    pub fn reinforce(&mut self, ctx: &Context, increment: i32, feedback: Feedback) -> Vec<Id> {
        let inc = increment.clamp(-MAX_INCREMENT, MAX_INCREMENT);
        let motor = self.motor.elemental(inc as i64);
        let tilt = self.tilt.elemental(ctx.tilt);
        let target = self.target.elemental(ctx.target);
        let rt = self.inter.elemental(TAG_TILT | tilt as i64);
        let rg = self.inter.elemental(TAG_TARGET | target as i64);
        let rm = self.control.elemental(TAG_MOTOR | motor as i64);
        let mut touched = Vec::new();
        for h in self.sensor.learn_sequence(&ctx.events) {
            let rh = self.inter.elemental(TAG_HISTORY | h as i64);
            let ht = self.inter.pair(rh, rt);
            let state = self.inter.pair(ht, rg);
            let rs = self.control.elemental(TAG_STATE | state as i64);
            let c = self.control.pair(rs, rm);
            if let Some(n) = self.control.get_mut(c) {
                n.weight = (n.weight + feedback.reward()).clamp(-WEIGHT_CAP, WEIGHT_CAP);
            }
            touched.push(c);
        }
        touched
    }

    /// Moves controller neuron `c`'s weight by `feedback`'s reward, capped at ±10.
    pub fn adjust(&mut self, c: Id, feedback: Feedback) {
        if let Some(n) = self.control.get_mut(c) {
            n.weight = (n.weight + feedback.reward()).clamp(-WEIGHT_CAP, WEIGHT_CAP);
        }
    }

    /// Marks controller neuron `c` as having overshot (or undershot) its target on its last use.
    pub fn flag(&mut self, c: Id, overshoot: bool) {
        if let Some(n) = self.control.get_mut(c) {
            n.flags = (n.flags & !(OVERSHOOT | UNDERSHOOT)) | if overshoot { OVERSHOOT } else { UNDERSHOOT };
        }
    }

    /// The weight of the link from `ctx`'s full history to `increment`, if it exists (for tests and reports).
    pub fn weight(&self, ctx: &Context, increment: i32) -> Option<i32> {
        let states = self.known_states(ctx);
        if states.len() != ctx.events.len() {
            return None;
        }
        let &state = states.last()?;
        self.links(state).into_iter().find(|l| l.1 == increment).map(|l| l.2)
    }

    /// Checks every network's links (after loading a file).
    pub fn validate(&self) -> Result<(), String> {
        for (what, n) in [
            ("sensor", &self.sensor),
            ("tilt", &self.tilt),
            ("target", &self.target),
            ("interneuron", &self.inter),
            ("motor", &self.motor),
            ("controller", &self.control),
        ] {
            n.validate().map_err(|e| format!("{} network of `{}`: {e}", what, self.name))?;
        }
        let b = &self.boundary;
        if b.lower > b.upper || b.min_reach < 0 {
            return Err(format!("angle boundary of `{}`: lower {} above upper {}", self.name, b.lower, b.upper));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx(events: &[i64]) -> Context {
        Context { events: events.to_vec(), tilt: 1, target: 0 }
    }

    #[test]
    fn the_rewards_are_the_seeds_table_6() {
        assert_eq!(Feedback::OnTarget.reward(), 3);
        assert_eq!(Feedback::WithinTolerance.reward(), 1);
        assert_eq!(Feedback::Fall.reward(), -2);
    }

    #[test]
    fn reinforcement_adds_the_reward_and_caps_the_weight_at_ten() {
        let mut c = Controller::new("t", Boundary::new(-99, 99, 10));
        let x = ctx(&[2, 1, 0]);
        let mut seen = Vec::new();
        for _ in 0..5 {
            c.reinforce(&x, 20, Feedback::OnTarget);
            seen.push(c.weight(&x, 20).unwrap());
        }
        assert_eq!(seen, vec![3, 6, 9, 10, 10]);
        c.reinforce(&x, 20, Feedback::WithinTolerance);
        assert_eq!(c.weight(&x, 20), Some(10));
        c.reinforce(&x, 20, Feedback::Fall);
        assert_eq!(c.weight(&x, 20), Some(8));
        for _ in 0..10 {
            c.reinforce(&x, 20, Feedback::Fall);
        }
        assert_eq!(c.weight(&x, 20), Some(-10));
        c.reinforce(&x, 5, Feedback::WithinTolerance);
        assert_eq!(c.weight(&x, 5), Some(1));
    }

    #[test]
    fn increments_are_clamped_to_99_units() {
        let mut c = Controller::new("t", Boundary::new(-200, 200, 10));
        let x = ctx(&[0]);
        c.reinforce(&x, 250, Feedback::OnTarget);
        assert_eq!(c.weight(&x, 99), Some(3));
        assert_eq!(c.predict(&x, 0, false).map(|p| p.increment), Some(99));
        c.reinforce(&x, -300, Feedback::OnTarget);
        c.reinforce(&x, -300, Feedback::OnTarget);
        assert_eq!(c.predict(&x, 0, false).map(|p| p.increment), Some(-99));
    }

    #[test]
    fn prediction_takes_the_highest_weight_of_the_longest_match() {
        for backoff in [false, true] {
            let mut c = Controller::new("t", Boundary::new(-99, 99, 10));
            // History [3, 2, 1] (newest first) rewarded for +10, and so every shorter history too.
            c.reinforce(&ctx(&[3, 2, 1]), 10, Feedback::OnTarget);
            // The one-event history [3] also learned +40, twice (weight 6).
            c.reinforce(&ctx(&[3]), 40, Feedback::OnTarget);
            c.reinforce(&ctx(&[3]), 40, Feedback::OnTarget);
            // The full history matches: its only controller is +10 (weight 3), although the
            // shorter history's best is +40 (weight 6).
            let p = c.predict(&ctx(&[3, 2, 1]), 0, backoff).unwrap();
            assert_eq!((p.increment, p.weight, p.matched), (10, 3, 3));
            // [3, 2, 5] matches two events: that state's best is +10 (3).
            let p = c.predict(&ctx(&[3, 2, 5]), 0, backoff).unwrap();
            assert_eq!((p.increment, p.matched), (10, 2));
            // [3, 9] matches one event only, where +40 (6) beats +10 (3).
            let p = c.predict(&ctx(&[3, 9]), 0, backoff).unwrap();
            assert_eq!((p.increment, p.weight, p.matched), (40, 6, 1));
            // An unknown newest event, another tilt or another target match nothing.
            assert!(c.predict(&ctx(&[4, 2, 1]), 0, backoff).is_none());
            assert!(c.predict(&Context { tilt: -1, ..ctx(&[3, 2, 1]) }, 0, backoff).is_none());
            assert!(c.predict(&Context { target: 1, ..ctx(&[3, 2, 1]) }, 0, backoff).is_none());
        }
    }

    #[test]
    fn below_the_threshold_the_longest_match_passes_to_a_shorter_one_only_with_backoff() {
        let mut c = Controller::new("t", Boundary::new(-99, 99, 10));
        c.reinforce(&ctx(&[3]), 40, Feedback::OnTarget);
        c.reinforce(&ctx(&[3, 2]), 10, Feedback::Fall);
        // The fall linked +10 (at -2) to both [3] and [3, 2]; [3]'s best is still +40 (3).
        assert_eq!(c.predict(&ctx(&[3]), 0, false).map(|p| p.increment), Some(40));
        // The longest match [3, 2] has only +10 at -2: alone, it gives no prediction, although
        // [3] knows +40; backing off, [3] answers.
        assert!(c.predict(&ctx(&[3, 2]), 0, false).is_none());
        let p = c.predict(&ctx(&[3, 2]), 0, true).unwrap();
        assert_eq!((p.increment, p.weight, p.matched), (40, 3, 1));
        // A threshold at the weight excludes it; one below admits it.
        assert!(c.predict(&ctx(&[3]), 3, true).is_none());
        assert!(c.predict(&ctx(&[3, 2]), 3, true).is_none());
        assert!(c.predict(&ctx(&[3]), 2, false).is_some());
    }

    #[test]
    fn hold_still_is_never_predicted() {
        let mut c = Controller::new("t", Boundary::new(-99, 99, 10));
        // [1]: "hold still" weighs 6, +7 only 3; the move is predicted.
        c.reinforce(&ctx(&[1]), 0, Feedback::OnTarget);
        c.reinforce(&ctx(&[1]), 0, Feedback::OnTarget);
        c.reinforce(&ctx(&[1]), 7, Feedback::OnTarget);
        assert_eq!(c.predict(&ctx(&[1]), 0, false).map(|p| p.increment), Some(7));
        // [2]: only "hold still": no prediction.
        c.reinforce(&ctx(&[2]), 0, Feedback::OnTarget);
        assert!(c.predict(&ctx(&[2]), 0, true).is_none());
    }

    #[test]
    fn ties_prefer_no_overshoot_then_the_smaller_increment() {
        let mut c = Controller::new("t", Boundary::new(-99, 99, 10));
        let x = ctx(&[1]);
        let big = c.reinforce(&x, 30, Feedback::OnTarget)[0];
        c.reinforce(&x, 12, Feedback::OnTarget);
        assert_eq!(c.predict(&x, 0, false).unwrap().increment, 12);
        let small = c.predict(&x, 0, false).unwrap().controller;
        c.flag(small, true);
        assert_eq!(c.predict(&x, 0, false).unwrap().increment, 30);
        c.flag(big, true);
        assert_eq!(c.predict(&x, 0, false).unwrap().increment, 12);
        c.flag(small, false);
        assert_eq!(c.control.get(small).flags, UNDERSHOOT);
    }

    #[test]
    fn the_boundary_saturates_and_narrows_only_past_its_minimum_reach() {
        let mut b = Boundary::new(-60, 60, 10);
        assert_eq!(b.saturate(50, 30), 10);
        assert_eq!(b.saturate(-50, -30), -10);
        assert_eq!(b.saturate(0, 30), 30);
        assert!(b.exclude(40));
        assert_eq!((b.lower, b.upper), (-60, 39));
        assert!(b.exclude(-25));
        assert_eq!((b.lower, b.upper), (-24, 39));
        assert!(b.exclude(5), "an extreme inside the minimum reach still pulls the limit in to it");
        assert_eq!(b.upper, 10);
        assert!(!b.exclude(3));
        assert!(!b.exclude(0));
        assert_eq!(b.updates, 3);
        assert_eq!(b.saturate(0, 30), 10);
    }

    #[test]
    fn neuron_counts_grow_only_with_new_events() {
        let mut c = Controller::new("t", Boundary::new(-99, 99, 10));
        let before = c.neuron_count();
        assert_eq!(before, 2);
        c.reinforce(&ctx(&[1, 2]), 5, Feedback::OnTarget);
        let after = c.neuron_count();
        // sensor: 2 elementals + 1 pair; tilt 1; target 1; motor 1; inter: 2 refs to histories,
        // tilt and target refs, 2 (history, tilt) and 2 states = 8; control: 2 state refs, 1 motor
        // ref, 2 links = 5.
        assert_eq!(after - before, 3 + 1 + 1 + 1 + 8 + 5);
        c.reinforce(&ctx(&[1, 2]), 5, Feedback::OnTarget);
        assert_eq!(c.neuron_count(), after);
        assert!(c.validate().is_ok());
    }
}
