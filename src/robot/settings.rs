//! The closed loop's rates and steps, checked in one place for every front door (`rnnc run
//! --robot`, `rnnc np`, the NNM trials): the CLI turns a [`SettingsError`] into a usage error,
//! a search spec into a diagnostic on its TOML.

use super::run::LoopOptions;
use crate::solve::Method;

/// More physics steps than this in one run is surely a typo in the duration or the rate.
pub const MAX_PHYSICS_STEPS: f64 = 1e9;

/// What the user chose for a closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopSettings {
    /// Simulated time (s).
    pub duration: f64,
    /// Sensors are read and goals set this often (Hz).
    pub control_rate: f64,
    /// Physics steps per second (Hz): a whole multiple of the control rate.
    pub physics_rate: f64,
    /// The circuit's step (s), at most a control tick; `None`: 1 ms, or the tick if shorter.
    pub circuit_dt: Option<f64>,
    /// The circuit's integration method.
    pub method: Method,
    /// Sensor noise scale.
    pub noise: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Move the goals linearly between ticks rather than hold them ([`LoopOptions`]).
    pub interpolate_goals: bool,
}

impl Default for LoopSettings {
    fn default() -> Self {
        LoopSettings {
            duration: 10.0,
            control_rate: 200.0,
            physics_rate: 1000.0,
            circuit_dt: None,
            method: Method::Rk4,
            noise: 0.0,
            seed: 0,
            interpolate_goals: false,
        }
    }
}

/// Which setting is wrong, with the numbers; the front door names its own flag or key.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// A rate or the duration is not a positive finite number (the duration may be 0).
    #[error("the {what} must be a positive number, not {value}")]
    NotPositive {
        /// `control rate`, `physics rate`, `duration`, `circuit step` or `noise`.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// The physics rate is not a whole multiple of the control rate.
    #[error("the physics rate {physics_rate} Hz is not a whole multiple of the control rate {control_rate} Hz")]
    NotAMultiple {
        /// Physics rate (Hz).
        physics_rate: f64,
        /// Control rate (Hz).
        control_rate: f64,
    },
    /// The circuit's step is longer than a control tick.
    #[error("the circuit step {dt} s is longer than a control tick ({control_dt} s)")]
    StepLongerThanTick {
        /// The step asked for.
        dt: f64,
        /// The control tick.
        control_dt: f64,
    },
    /// Too many physics steps.
    #[error("the run asks for {steps:.1e} physics steps, more than {MAX_PHYSICS_STEPS:.0e}")]
    TooLong {
        /// Physics steps asked for.
        steps: f64,
    },
}

impl LoopSettings {
    /// Checks the settings; on success the loop's options (recording every tick, running to the
    /// end) and the physics step (s).
    pub fn check(&self) -> Result<(LoopOptions, f64), SettingsError> {
        let positive = |what, value: f64, zero_ok: bool| {
            if value.is_finite() && (value > 0.0 || (zero_ok && value == 0.0)) {
                Ok(())
            } else {
                Err(SettingsError::NotPositive { what, value })
            }
        };
        positive("duration", self.duration, true)?;
        positive("control rate", self.control_rate, false)?;
        positive("physics rate", self.physics_rate, false)?;
        positive("noise", self.noise, true)?;
        let per_tick = self.physics_rate / self.control_rate;
        if (per_tick - per_tick.round()).abs() > 1e-9 * per_tick.max(1.0) || per_tick.round() < 1.0 {
            return Err(SettingsError::NotAMultiple {
                physics_rate: self.physics_rate,
                control_rate: self.control_rate,
            });
        }
        let steps = self.duration * self.physics_rate;
        if steps > MAX_PHYSICS_STEPS {
            return Err(SettingsError::TooLong { steps });
        }
        let control_dt = 1.0 / self.control_rate;
        let circuit_dt = match self.circuit_dt {
            Some(dt) => {
                positive("circuit step", dt, false)?;
                if dt > control_dt * (1.0 + 1e-9) {
                    return Err(SettingsError::StepLongerThanTick { dt, control_dt });
                }
                dt
            }
            None => control_dt.min(1e-3),
        };
        let opts = LoopOptions {
            duration: self.duration,
            control_dt,
            circuit_dt,
            method: self.method,
            noise: self.noise,
            seed: self.seed,
            stop_after_fall: None,
            record: true,
            interpolate_goals: self.interpolate_goals,
        };
        Ok((opts, 1.0 / self.physics_rate))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_settings_give_the_loop_options() {
        let (o, physics_dt) = LoopSettings::default().check().unwrap();
        assert_eq!(o.control_dt, 0.005);
        assert_eq!(o.circuit_dt, 1e-3);
        assert_eq!(physics_dt, 1e-3);
        let s = LoopSettings { control_rate: 2000.0, physics_rate: 4000.0, ..LoopSettings::default() };
        assert_eq!(s.check().unwrap().0.circuit_dt, 5e-4);
    }

    #[test]
    fn each_bad_setting_is_named() {
        let bad = |s: LoopSettings| s.check().unwrap_err();
        let d = LoopSettings::default();
        assert!(matches!(bad(LoopSettings { control_rate: 300.0, ..d }), SettingsError::NotAMultiple { .. }));
        assert!(matches!(bad(LoopSettings { control_rate: 0.0, ..d }), SettingsError::NotPositive { .. }));
        assert!(matches!(bad(LoopSettings { physics_rate: f64::NAN, ..d }), SettingsError::NotPositive { .. }));
        assert!(matches!(bad(LoopSettings { circuit_dt: Some(0.01), ..d }), SettingsError::StepLongerThanTick { .. }));
        assert!(matches!(bad(LoopSettings { duration: 1e7, ..d }), SettingsError::TooLong { .. }));
        assert!(matches!(bad(LoopSettings { duration: -1.0, ..d }), SettingsError::NotPositive { .. }));
    }
}
