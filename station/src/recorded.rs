//! The plain data the station records, stores and sends beside the robot's own messages:
//! a step's metrics, a model's prediction of one (`/station/prediction`), a lap mark
//! (`/station/mark`) and a measured frequency response (`/station/frf`). At the bottom of
//! the crate, so link, store and record use them without reaching up into the analysis that
//! computes them.

use protocol::SPEED_STEP_RAD_S;
use serde::{Deserialize, Serialize};

/// What one reference step did (`groundstation steps --json` prints these).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StepMetrics {
    /// Recorded as its number, 1 or 2.
    pub motor: protocol::Wheel,
    pub t_s: f64,
    pub from_rad_s: f64,
    pub to_rad_s: f64,
    /// 10 % to 90 % of the step.
    pub rise_s: Option<f64>,
    pub overshoot_percent: Option<f64>,
    /// From the step to the last sample outside the band, if it then stayed inside.
    pub settling_s: Option<f64>,
    pub settled: bool,
    /// Reference minus speed over the last second, mean and sd (steps held 2 s or more).
    pub steady_error_rad_s: Option<f64>,
    pub steady_sd_rad_s: Option<f64>,
    /// The applied voltage of largest magnitude, with its sign.
    pub peak_voltage_v: Option<f64>,
    /// Time spent on the ±6 V clamp.
    pub clamped_s: Option<f64>,
    /// The PI command of largest magnitude (before the clamp: shows windup).
    pub peak_command_v: Option<f64>,
    /// ∫|reference − speed| dt over the step.
    pub iae: f64,
}

/// What the prediction spans over the wheel's unknown starting place (the places it was
/// predicted from): `[lowest, highest]` of each metric. `None` where some phase has no such number (a
/// step that never settles in one of them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Spread {
    pub phases: usize,
    pub rise_s: Option<[f64; 2]>,
    pub overshoot_percent: Option<[f64; 2]>,
    pub settling_s: Option<[f64; 2]>,
    /// Over the places from which the step settles, where it does not from all of them
    /// (`settling_s` is then `None`): a measured step that settles may still be one of those.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settling_where_settled_s: Option<[f64; 2]>,
    pub iae: [f64; 2],
}

impl Spread {
    /// Whether `m` lies within this spread, widened by `slack_pct` points of overshoot and
    /// `rel` (a fraction) of the IAE and settling time: what a measurement must do to
    /// confirm the prediction, whatever the phase was. The overshoot's slack is never less
    /// than one encoder count (2.04 points on an 8 rad/s step): the measurement cannot tell
    /// finer, and the places swept can miss the one where the peak gains a count.
    pub fn holds(&self, m: &StepMetrics, slack_pct: f64, rel: f64) -> bool {
        let delta = (m.to_rad_s - m.from_rad_s).abs().max(f64::EPSILON);
        let one_count_pct = 100.0 * f64::from(SPEED_STEP_RAD_S) / delta * (1.0 + 1e-6);
        let slack_pct = slack_pct.max(one_count_pct);
        let overshoot = match (m.overshoot_percent, self.overshoot_percent) {
            (Some(v), Some([a, b])) => v >= a - slack_pct && v <= b + slack_pct,
            (None, None) => true,
            _ => false,
        };
        let within = |v: f64, [a, b]: [f64; 2]| v >= a * (1.0 - rel) && v <= b * (1.0 + rel);
        let settling = match (m.settling_s.filter(|_| m.settled), self.settling_s) {
            (Some(v), Some(span)) => within(v, span),
            (None, None) => true,
            // From some places the step never settles; from the others it does, like this one.
            (Some(v), None) => self.settling_where_settled_s.is_some_and(|span| within(v, span)),
            (None, Some(_)) => false,
        };
        let [ia, ib] = self.iae;
        overshoot && settling && m.iae >= ia * (1.0 - rel) && m.iae <= ib * (1.0 + rel)
    }

    /// Whether a measured step confirms this prediction, with the tolerances `--verify` and
    /// the Tune panel both judge by: 2 points of overshoot (never less than one count), and
    /// 20 % of IAE and settling time.
    pub fn confirms(&self, m: &StepMetrics) -> bool {
        self.holds(m, 2.0, 0.2)
    }

    /// As ranges: `overshoot 2.1–6.3 %, IAE 2.80–2.95, settling 0.61–0.80 s`.
    pub fn describe(&self) -> String {
        let r = |[a, b]: [f64; 2], d: usize| format!("{a:.d$}–{b:.d$}");
        format!(
            "overshoot {} %, IAE {}, settling {}",
            self.overshoot_percent.map_or_else(|| "—".to_owned(), |x| r(x, 1)),
            r(self.iae, 2),
            self.settling_s.map_or_else(|| "never (from some place)".to_owned(), |x| format!("{} s", r(x, 2)))
        )
    }
}

/// What the model predicted for a step the robot then made, recorded on
/// `/station/prediction` so a replay can draw the measured step over it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Prediction {
    /// Recorded as its number, 1 or 2.
    pub motor: protocol::Wheel,
    /// Session time of the step.
    pub t_s: f64,
    pub from_rad_s: f64,
    pub to_rad_s: f64,
    pub kp: f64,
    pub ki: f64,
    /// The model's terms beyond first order plus delay.
    pub terms: Vec<String>,
    pub predicted: Option<StepMetrics>,
    /// What the prediction spans over where the wheel stands at the step (recordings made
    /// before it was predicted over phases have none).
    #[serde(default)]
    pub spread: Option<Spread>,
    /// The predicted speed, from 0.5 s before the step, every 10 ms.
    pub trace_t_s: Vec<f64>,
    pub trace_speed_rad_s: Vec<f64>,
}

/// What the station itself adds to a session, beside what the link carries: it reaches the
/// store, the recording and Foxglove by its own way ([`crate::session::Session`]), never as a
/// link event. Read back from a recording it comes through the replay's door as
/// [`crate::link::Inbound::Recorded`].
#[derive(Debug, Clone, PartialEq)]
pub enum StationRecord {
    /// What the station's model predicted for a step (`/station/prediction`).
    Prediction(Box<Prediction>),
    /// A named metadata record for the recording (an experiment's plan, an import's source).
    Metadata { name: String, entries: std::collections::BTreeMap<String, String> },
    /// A mark the student made at this moment (`/station/mark`).
    Mark(Mark),
    /// One motor's frequency response, measured on an excitation experiment when it ended
    /// (`/station/frf`).
    Frf(Box<MotorFrf>),
    /// Gains the gate judged, and what became of them (`/station/gate`).
    Gate(Box<GateRecord>),
}

/// A mark the student made: where a lap starts (the `L` key or the Lap button), timed by the
/// session's clock at the moment it was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Mark {
    pub kind: MarkKind,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum MarkKind {
    /// A lap starts (and the last one ends) here.
    Lap,
}

/// One frequency of a measured response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FrfPoint {
    pub hz: f64,
    pub magnitude_db: f64,
    /// Unwrapped from the lowest frequency up.
    pub phase_deg: f64,
    pub coherence: f64,
    /// 95 % band of the magnitude from the coherence and the number of averages.
    pub magnitude_band_db: [f64; 2],
    /// Coherence below the limit: shown, not to be trusted.
    pub flagged: bool,
}

/// A model's response at one frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ModelPoint {
    pub hz: f64,
    pub magnitude_db: f64,
    pub phase_deg: f64,
}

/// One motor's measured frequency response, from the voltage it got to its speed (what
/// `groundstation frf --json` prints per motor, and `/station/frf` records).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MotorFrf {
    /// Recorded as its number, 1 or 2.
    pub motor: protocol::Wheel,
    pub points: Vec<FrfPoint>,
    /// Welch segments averaged.
    pub averages: usize,
    /// Below this coherence a point is flagged.
    pub coherence_limit: f64,
    pub bandwidth_hz: Option<f64>,
    pub bandwidth_interval_hz: Option<[f64; 2]>,
    pub delay_s: Option<f64>,
    pub delay_interval_s: Option<[f64; 2]>,
    /// The fitted models' responses at the same frequencies, where an analysis fitted the
    /// motor (none in a recording made as an experiment ends: `frf` fits them on the file).
    pub models: Option<FrfModels>,
    /// Some runs were closed loop: said, with what it means.
    pub warning: Option<String>,
    /// The excitation it was measured under, where an experiment recorded it (`frf-pair`
    /// measures the same PRBS at two amplitudes).
    #[serde(default)]
    pub excitation: Option<Excitation>,
    /// Too few segments averaged or coherent frequencies for a result: then nothing is read
    /// off it (no bandwidth, no delay), and this says how long a run would give one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub too_short: Option<TooShort>,
}

/// Why a measured response is not a result: with one segment the coherence is 1 at every
/// frequency whatever the noise, and a band from it is no band; with few coherent
/// frequencies there is no curve to read a bandwidth or a delay off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TooShort {
    /// Welch segments averaged, and the fewest that give a result.
    pub averages: usize,
    pub min_averages: usize,
    /// Frequencies whose coherence is above the limit, and the fewest that give a result.
    pub coherent: usize,
    pub min_coherent: usize,
    /// One segment's length, and the run length (one stretch of it) that gives
    /// `min_averages` segments at that length.
    pub segment_s: f64,
    pub needed_s: f64,
}

/// A PRBS phase's working point and swing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Excitation {
    /// The plan's phase, e.g. `frf-pair small`.
    pub phase: String,
    pub offset_v: f64,
    pub amplitude_v: f64,
}

/// The baseline's response (analytic) and the extended model's at the runs' own amplitude
/// (simulated on their voltages, through the same estimate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FrfModels {
    pub baseline: Vec<ModelPoint>,
    pub extended: Vec<ModelPoint>,
    /// The extended model's terms.
    pub terms: Vec<String>,
}

/// The stability margins of a speed loop, as the analysis computes them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Margins {
    /// Where the loop's gain crosses 1 (0 dB); `None` when it never does.
    pub crossover_hz: Option<f64>,
    /// 180° plus the phase there: negative means the closed loop is unstable.
    pub phase_margin_deg: Option<f64>,
    /// How much more delay the loop takes before it goes unstable, s (negative: unstable).
    pub delay_margin_s: Option<f64>,
    /// Where the phase crosses −180°.
    pub phase_crossover_hz: Option<f64>,
    /// How far the gain there is below 0 dB (negative: unstable).
    pub gain_margin_db: Option<f64>,
}

/// Which model judged the gains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum GateModel {
    /// The extended model the session's analysis fitted to this robot.
    Fitted,
    /// No fit of this robot yet: the built-in model of the lab's robot.
    BuiltIn,
}

/// One limit the gains break.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", tag = "limit")]
pub enum Breach {
    PhaseMargin {
        phase_margin_deg: f64,
        limit_deg: f64,
    },
    GainMargin {
        gain_margin_db: f64,
        limit_db: f64,
    },
    /// The loop's gain does not fall to 1 below the sampling's Nyquist frequency: no margin at
    /// all.
    NoCrossover,
    /// The predicted speed keeps oscillating after the step.
    Oscillates {
        sd_rad_s: f64,
        limit_rad_s: f64,
    },
    /// The predicted voltage keeps swinging after the step: the loop buzzes, held by the clamp.
    Buzzes {
        sd_v: f64,
        limit_v: f64,
    },
    /// The predicted step holds the voltage on the clamp too long.
    Clamped {
        clamped_s: f64,
        limit_s: f64,
    },
    /// The prediction has no step to measure: the speed never leaves where it started.
    NoStep,
}

/// The gate's judgement of one motor's gains, before they go to the robot
/// (the analysis' gate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct GateCheck {
    pub motor: protocol::Wheel,
    pub kp: f64,
    pub ki: f64,
    pub model: GateModel,
    /// The linearised plant the margins are of: gain (rad/s per V), time constant, delay (s).
    pub plant: (f64, f64, f64),
    /// The step the prediction took, rad/s.
    pub step_rad_s: (f64, f64),
    pub margins: Margins,
    /// The worst over the wheel's starting places.
    pub oscillation_rad_s: Option<f64>,
    /// The applied voltage's standard deviation over the step's last second, the worst place.
    pub voltage_swing_v: Option<f64>,
    pub clamped_s: Option<f64>,
    /// Empty: the gains pass.
    pub breaches: Vec<Breach>,
}

impl GateCheck {
    pub fn passed(&self) -> bool {
        self.breaches.is_empty()
    }
}

/// What became of gains the gate judged (`/station/gate`): sent, refused, or sent past a
/// refusal because the student insisted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum GateDecision {
    Sent,
    Refused,
    Forced,
}

/// One gate judgement as recorded: the check and what was done with it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct GateRecord {
    pub decision: GateDecision,
    #[serde(flatten)]
    pub check: GateCheck,
}

/// The motor driver's mode, as the lab labels its runs (`…FC…`, `…FB…`): Forward&Coast leaves
/// the winding open where it would brake, Forward&Brake shorts it. A recording's session
/// metadata carries it (`drive_mode`), as the student set it or as the file's name says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DriveMode {
    Coast,
    Brake,
}

impl DriveMode {
    pub const ALL: [DriveMode; 2] = [DriveMode::Coast, DriveMode::Brake];
    /// The session metadata's key.
    pub const METADATA_KEY: &'static str = "drive_mode";

    /// As typed and recorded: `coast`, `brake`.
    pub fn name(self) -> &'static str {
        match self {
            DriveMode::Coast => "coast",
            DriveMode::Brake => "brake",
        }
    }

    /// As the lab writes it.
    pub fn label(self) -> &'static str {
        match self {
            DriveMode::Coast => "Forward&Coast",
            DriveMode::Brake => "Forward&Brake",
        }
    }
}

impl std::fmt::Display for DriveMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A word that is not a drive mode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("“{0}” is not a drive mode: use coast (Forward&Coast, FC) or brake (Forward&Brake, FB)")]
pub struct UnknownDriveMode(pub String);

impl std::str::FromStr for DriveMode {
    type Err = UnknownDriveMode;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "coast" | "fc" | "forward&coast" => Ok(DriveMode::Coast),
            "brake" | "fb" | "forward&brake" => Ok(DriveMode::Brake),
            other => Err(UnknownDriveMode(other.to_owned())),
        }
    }
}

/// The drive mode the lab's naming gives a run: `FB`/`FC` as a token of its own (after a digit
/// or `_`, before `_`, `.` or the end: `dataM1_10M2_10FB_WINDUP`), or the words `brake`/`coast`.
pub fn drive_mode_of_name(file: &str) -> Option<DriveMode> {
    let stem = file.rsplit_once('.').map_or(file, |(s, _)| s);
    let lower = stem.to_ascii_lowercase();
    let token = |code: &str| {
        stem.match_indices(code).any(|(i, _)| {
            let before = stem[..i].chars().next_back();
            let after = stem[i + code.len()..].chars().next();
            before.is_none_or(|c| !c.is_ascii_alphabetic()) && after.is_none_or(|c| !c.is_ascii_alphanumeric())
        })
    };
    match (token("FB") || lower.contains("brake"), token("FC") || lower.contains("coast")) {
        (true, false) => Some(DriveMode::Brake),
        (false, true) => Some(DriveMode::Coast),
        _ => None,
    }
}
