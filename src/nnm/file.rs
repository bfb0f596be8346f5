//! The learned networks as a file (`<out>.networks.json`): JSON, reloadable to run the trained
//! controllers again, with or without learning. docs/nnm.md §5 documents the format.

use super::controller::{Boundary, Controller};
use super::walk::{BETWEEN_UNIT, CONTROLLERS, COUNT, FOOT_UNIT, Settings};
use crate::diag::Diag;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field every networks file carries.
pub const FORMAT: &str = "rnnc-nnm-networks";
/// The version of the format written.
pub const VERSION: u32 = 1;

/// What the numbers in the networks mean: a file is only usable with the same units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Units {
    /// One increment unit (rad): an AX-12 count.
    pub increment_rad: f64,
    /// One CoP unit between the feet (m).
    pub between_m: f64,
    /// One CoP unit on a foot (m).
    pub foot_m: f64,
    /// CoP per sensor event (CoP units).
    pub cop_step: f64,
    /// Flexion per sensor event (increment units).
    pub flexion_step: f64,
    /// Events per history.
    pub history: usize,
}

impl Units {
    /// The units of these settings.
    pub fn of(s: &Settings) -> Units {
        Units {
            increment_rad: COUNT,
            between_m: BETWEEN_UNIT,
            foot_m: FOOT_UNIT,
            cop_step: s.cop_step,
            flexion_step: s.flexion_step,
            history: s.history,
        }
    }
}

/// The whole file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Networks {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// The units.
    pub units: Units,
    /// Trials the networks have learned from.
    pub trials: u64,
    /// The five controllers, in [`CONTROLLERS`] order.
    pub controllers: Vec<Controller>,
}

impl Networks {
    /// Fresh networks: the support controllers' boundaries at ±`shift_limit` (never inside
    /// ±`min_reach`), the extension controllers' from 0 to the preset's full lift.
    pub fn fresh(settings: &Settings, shift_limit: i32, min_reach: i32) -> Networks {
        let lift = (settings.lift / COUNT).round() as i32;
        let controllers = CONTROLLERS
            .iter()
            .map(|name| {
                let b = if name.starts_with("extension") {
                    Boundary::new(0, lift.max(0), 0)
                } else {
                    Boundary::new(-shift_limit, shift_limit, min_reach)
                };
                Controller::new(name, b)
            })
            .collect();
        Networks { format: FORMAT.into(), version: VERSION, units: Units::of(settings), trials: 0, controllers }
    }

    /// Neurons per controller.
    pub fn counts(&self) -> Vec<(String, usize)> {
        self.controllers.iter().map(|c| (c.name.clone(), c.neuron_count())).collect()
    }

    /// The file's text.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Reads a networks file and checks it against `settings`; the error says what to do.
    pub fn load(path: &Path, settings: &Settings) -> Result<Networks, Diag> {
        let name = path.display();
        let text = std::fs::read_to_string(path).map_err(|e| {
            Diag::error("rnnc::nnm_networks", format!("cannot read `{name}`: {e}"))
                .help("give the networks file that `rnnc nnm` wrote (<out>.networks.json)")
        })?;
        let bad = |msg: String| {
            Diag::error("rnnc::nnm_networks", format!("`{name}` is not a usable networks file: {msg}"))
                .help("use a networks file written by `rnnc nnm` with the same [walk] units (docs/nnm.md §5)")
        };
        let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
        if value.get("format").and_then(|f| f.as_str()) != Some(FORMAT) {
            return Err(bad(format!("its `format` is not \"{FORMAT}\"")));
        }
        if value.get("version").and_then(|v| v.as_u64()) != Some(VERSION as u64) {
            return Err(bad(format!("its `version` is not {VERSION}")));
        }
        let n: Networks = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        let want = Units::of(settings);
        if n.units != want {
            return Err(bad(format!("it was learned with units {:?}, this spec uses {:?}", n.units, want)));
        }
        let names: Vec<&str> = n.controllers.iter().map(|c| c.name.as_str()).collect();
        if names != CONTROLLERS {
            return Err(bad(format!("its controllers are {names:?}, not {CONTROLLERS:?}")));
        }
        for c in &n.controllers {
            c.validate().map_err(bad)?;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nnm::controller::{Context, Feedback};
    use crate::nnm::spec::default_settings;

    fn settings() -> Settings {
        Settings { lift: 0.3, crouch: 0.25, ..default_settings() }
    }

    #[test]
    fn networks_reload_as_they_were_saved() {
        let s = settings();
        let mut n = Networks::fresh(&s, 90, 30);
        let ctx = Context { events: vec![2, 1, 1], tilt: 1, target: 0 };
        n.controllers[0].reinforce(&ctx, 21, Feedback::OnTarget);
        n.controllers[1].boundary.exclude(70);
        n.trials = 7;
        let dir = std::env::temp_dir().join(format!("rnnc-nnm-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("w.networks.json");
        std::fs::write(&path, n.to_json()).unwrap();
        let back = Networks::load(&path, &s).unwrap();
        assert_eq!(back, n);
        assert_eq!(back.controllers[0].predict(&ctx, 0, true).map(|p| p.increment), Some(21));
        assert_eq!(back.controllers[1].boundary.upper, 69);
        // The extension boundaries run from 0 to the lift (0.3 rad = 59 counts).
        assert_eq!((back.controllers[3].boundary.lower, back.controllers[3].boundary.upper), (0, 59));

        let other = Settings { history: 4, ..s.clone() };
        let e = Networks::load(&path, &other).unwrap_err();
        assert!(e.message.contains("units"), "{}", e.message);
        std::fs::write(&path, n.to_json().replace(FORMAT, "something")).unwrap();
        assert!(Networks::load(&path, &s).unwrap_err().message.contains("format"));
        std::fs::write(&path, "{").unwrap();
        assert!(Networks::load(&path, &s).is_err());
        assert!(Networks::load(&dir.join("missing.json"), &s).unwrap_err().message.contains("cannot read"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
