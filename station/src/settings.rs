//! Where the robot is, as the user states it: parsed once, into one type, with one set of
//! defaults, for the command line (`--port`, `--udp`, `--sim`, …) and the window's connect form
//! alike. Remembered between sessions by the window.

use serde::{Deserialize, Serialize};

use crate::link::{Clock, LinkConfig, Source};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SourceKind {
    Sim,
    Serial,
    Udp,
}

/// The source settings, as typed (text where the user types text).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SourceSettings {
    pub kind: SourceKind,
    pub port: String,
    pub baud: u32,
    pub udp_listen: String,
    pub udp_robot: String,
    /// The course firmware's stream of bare floats instead of protocol v1.
    pub legacy: bool,
    /// Which float is which in the course stream (`w1,w2,u1,u2`…).
    pub layout: String,
    /// The simulated robot's effects: `lab`, `none` or a list.
    pub effects: String,
    pub seed: u64,
    /// The simulated robot presses its keypad on a script until the first command.
    pub demo: bool,
    /// The simulated robot's line-following track: a built-in name or a track file; empty for
    /// none.
    pub track: String,
}

/// The course stream's layout when none is named.
pub const DEFAULT_LAYOUT: &str = "w1,w2,u1,u2";

impl Default for SourceSettings {
    fn default() -> Self {
        SourceSettings {
            kind: SourceKind::Sim,
            port: String::new(),
            baud: protocol::BAUD_RATE,
            udp_listen: String::new(),
            udp_robot: String::new(),
            legacy: false,
            layout: DEFAULT_LAYOUT.into(),
            effects: "lab".into(),
            seed: 1,
            demo: true,
            track: String::new(),
        }
    }
}

/// What is wrong with the settings, in words for the form and the terminal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    #[error("effects: {0}")]
    Effects(String),
    #[error("choose a serial port")]
    NoPort,
    #[error("{which} address “{text}” is not IP:PORT")]
    Address { which: &'static str, text: String },
    #[error("layout: {0}")]
    Layout(String),
    #[error("{0}")]
    Track(String),
}

impl SourceSettings {
    /// The settings as the config a connection needs.
    pub fn config(&self) -> Result<LinkConfig, SettingsError> {
        let address = |which, text: &str| {
            text.trim().parse().map_err(|_| SettingsError::Address { which, text: text.to_owned() })
        };
        let source = match self.kind {
            SourceKind::Sim => Source::Sim {
                effects: self.effects.parse().map_err(|e| SettingsError::Effects(format!("{e}")))?,
                seed: self.seed,
                clock: Clock::RealTime,
                demo: self.demo,
                track: match self.track.trim() {
                    "" => None,
                    t => Some(Box::new(
                        firmware_shim::sim::track_from_arg(t).map_err(|e| SettingsError::Track(e.to_string()))?,
                    )),
                },
            },
            SourceKind::Serial => {
                if self.port.trim().is_empty() {
                    return Err(SettingsError::NoPort);
                }
                Source::Serial { path: self.port.trim().to_owned(), baud: self.baud }
            }
            SourceKind::Udp => {
                Source::Udp { listen: address("listen", &self.udp_listen)?, robot: address("robot", &self.udp_robot)? }
            }
        };
        let legacy = if self.legacy {
            Some(self.layout.parse().map_err(|e| SettingsError::Layout(format!("{e}")))?)
        } else {
            None
        };
        Ok(LinkConfig { source, legacy })
    }

    /// The settings that give `config` (the other fields keep their defaults).
    pub fn from_config(config: &LinkConfig) -> Self {
        let mut s = SourceSettings::default();
        s.set_from(config);
        s
    }

    /// Takes over what `config` says, keeping the rest (the last port, the last layout…).
    pub fn set_from(&mut self, config: &LinkConfig) {
        match &config.source {
            Source::Sim { effects, seed, demo, track, .. } => {
                self.kind = SourceKind::Sim;
                self.effects = effects.to_string();
                self.seed = *seed;
                self.demo = *demo;
                // A built-in track is remembered by name; a file's keeps the path as typed.
                match track {
                    None => self.track.clear(),
                    Some(t) if model::track::BUILT_IN.contains(&t.name.as_str()) => self.track.clone_from(&t.name),
                    Some(_) => {}
                }
            }
            Source::Serial { path, baud } => {
                self.kind = SourceKind::Serial;
                self.port.clone_from(path);
                self.baud = *baud;
            }
            Source::Udp { listen, robot } => {
                self.kind = SourceKind::Udp;
                self.udp_listen = listen.to_string();
                self.udp_robot = robot.to_string();
            }
        }
        self.legacy = config.legacy.is_some();
        if let Some(l) = &config.legacy {
            self.layout = l.to_string();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_round_trips_through_a_config() {
        let sim = SourceSettings::default();
        let serial = SourceSettings { kind: SourceKind::Serial, port: "/dev/ttyACM0".into(), ..sim.clone() };
        let udp = SourceSettings {
            kind: SourceKind::Udp,
            udp_listen: "0.0.0.0:9090".into(),
            udp_robot: "192.168.4.1:9090".into(),
            legacy: true,
            layout: "w1,w2,r1,r2".into(),
            ..sim.clone()
        };
        for s in [sim, serial, udp] {
            let config = s.config().expect("valid settings");
            assert_eq!(SourceSettings::from_config(&config).config(), Ok(config));
        }
    }

    #[test]
    fn mistakes_are_named() {
        let serial = SourceSettings { kind: SourceKind::Serial, ..SourceSettings::default() };
        assert_eq!(serial.config(), Err(SettingsError::NoPort));
        let udp = SourceSettings { kind: SourceKind::Udp, udp_listen: "nine".into(), ..SourceSettings::default() };
        assert_eq!(udp.config().unwrap_err().to_string(), "listen address “nine” is not IP:PORT");
        let sim = SourceSettings { effects: "gremlins".into(), ..SourceSettings::default() };
        assert!(matches!(sim.config(), Err(SettingsError::Effects(_))));
    }
}
