//! What the flags mean together: the link a source's flags describe, the writes `send` makes
//! in the order they were given.

use clap::ArgMatches;
use model::Effect;
use protocol::legacy::Layout;
use station::link::{Command, LinkConfig};
use station::recorded::DriveMode;
use station::settings::{SettingsError, SourceKind, SourceSettings};

use super::args::{GuiArgs, SendArgs, SourceArgs};

impl SourceArgs {
    /// The flags given, over the settings' own defaults (the window's form starts from the
    /// same ones).
    pub fn settings(&self, legacy: Option<&Layout>) -> SourceSettings {
        let mut s = SourceSettings::default();
        if let Some(path) = &self.port {
            s.kind = SourceKind::Serial;
            s.port.clone_from(path);
        } else if let (Some(listen), Some(robot)) = (self.udp, self.robot) {
            s.kind = SourceKind::Udp;
            s.udp_listen = listen.to_string();
            s.udp_robot = robot.to_string();
        }
        s.baud = self.baud.unwrap_or(s.baud);
        if let Some(e) = self.effects {
            s.effects = e.to_string();
        }
        // The built-in robot's driver is in the mode the run is labelled with.
        if let (Some(mode), Ok(mut e)) = (self.drive_mode, s.effects.parse::<model::EffectsSpec>()) {
            match mode {
                DriveMode::Coast if !e.is_on(Effect::Coast) => e.set(Effect::Coast, None),
                DriveMode::Coast => {}
                DriveMode::Brake => e.unset(Effect::Coast),
            }
            s.effects = e.to_string();
        }
        s.seed = self.seed.unwrap_or(s.seed);
        s.demo = !self.no_demo;
        if let Some(t) = &self.track {
            s.track.clone_from(t);
        }
        s.legacy = legacy.is_some();
        if let Some(l) = legacy {
            s.layout = l.to_string();
        }
        s
    }

    /// The link these flags describe. Clap has already checked each value, so the settings
    /// are valid; an error here would name the flag's value.
    pub fn config(&self, legacy: Option<&Layout>) -> Result<LinkConfig, SettingsError> {
        self.settings(legacy).config()
    }
}

impl GuiArgs {
    pub fn config(&self) -> Result<LinkConfig, SettingsError> {
        self.source.config(self.legacy.as_ref())
    }
}

impl SendArgs {
    /// The writes in the order they were given on the command line.
    pub fn commands(&self, matches: &ArgMatches) -> Vec<Command> {
        let mut ordered: Vec<(usize, Command)> = Vec::new();
        let idx = |id: &str| matches.indices_of(id).map(Iterator::collect::<Vec<_>>).unwrap_or_default();
        ordered.extend(idx("keys").into_iter().zip(&self.keys).map(|(i, &k)| (i, Command::Key(k))));
        ordered.extend(
            idx("references")
                .into_iter()
                .zip(&self.references)
                .map(|(i, &(motor, rad_s))| (i, Command::SetReference { motor, rad_s })),
        );
        ordered.extend(
            idx("gains")
                .into_iter()
                .zip(&self.gains)
                .map(|(i, &(motor, kp, ki))| (i, Command::SetGains { motor, kp, ki })),
        );
        if let Some(on) = self.anti_windup {
            ordered.push((idx("anti_windup").first().copied().unwrap_or(usize::MAX), Command::SetAntiWindup(on)));
        }
        if let Some(following) = self.line_follow {
            let cmd = Command::SetLineFollow {
                following,
                base_speed_rad_s: self.base_speed.unwrap_or(station::line::LAB_BASE_SPEED_RAD_S),
                k: self.line_k.unwrap_or(station::line::LAB_K),
            };
            ordered.push((idx("line_follow").first().copied().unwrap_or(usize::MAX), cmd));
        }
        ordered.sort_by_key(|(i, _)| *i);
        ordered.into_iter().map(|(_, c)| c).collect()
    }
}
