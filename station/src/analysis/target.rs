//! What a gain design aims for: a target step and its limits, as `--target` and the Tune
//! panel give it.

use protocol::Limits;
use serde::Serialize;

/// What the design aims for: a step `from → to`, settle fastest with at most this overshoot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Target {
    pub from_rad_s: f64,
    pub to_rad_s: f64,
    pub overshoot_pct: f64,
    /// If given, any gains that settle within this are good enough; the least IAE wins.
    pub settle_s: Option<f64>,
}

impl Default for Target {
    fn default() -> Self {
        Target { from_rad_s: 0.0, to_rad_s: 8.0, overshoot_pct: 5.0, settle_s: None }
    }
}

/// Why a `--target` does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TargetError {
    #[error("“{part}”: expected KEY=VALUE")]
    NotKeyValue { part: String },
    #[error("“{text}” is not a number")]
    NotANumber { text: String },
    #[error("“{text}”: expected FROM:TO, e.g. 0:8")]
    NotAStep { text: String },
    #[error("“{key}” is not a target key: use settle_s, overshoot_pct or step")]
    UnknownKey { key: String },
    #[error("the target step must change, within the firmware's ±{max_rad_s} rad/s")]
    BadStep { max_rad_s: f32 },
}

/// `settle_s=0.8,overshoot_pct=2,step=0:8` (any subset), over the default.
pub fn parse_target(s: &str) -> Result<Target, TargetError> {
    let mut t = Target::default();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, v) = part.split_once('=').ok_or_else(|| TargetError::NotKeyValue { part: part.to_owned() })?;
        let num = |x: &str| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| TargetError::NotANumber { text: x.to_owned() })
        };
        match k.trim() {
            "settle_s" => t.settle_s = Some(num(v)?),
            "overshoot_pct" => t.overshoot_pct = num(v)?,
            "step" => {
                let (a, b) = v.split_once(':').ok_or_else(|| TargetError::NotAStep { text: v.to_owned() })?;
                t.from_rad_s = num(a)?;
                t.to_rad_s = num(b)?;
            }
            other => return Err(TargetError::UnknownKey { key: other.to_owned() }),
        }
    }
    let max_rad_s = Limits::FIRMWARE.max_reference_rad_s;
    let within = |x: f64| x.abs() <= f64::from(max_rad_s);
    if t.from_rad_s == t.to_rad_s || !within(t.from_rad_s) || !within(t.to_rad_s) {
        return Err(TargetError::BadStep { max_rad_s });
    }
    Ok(t)
}
