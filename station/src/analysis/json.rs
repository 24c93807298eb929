//! The `analyze --json` object as types: each key is a field, so the shape is written down
//! once and serialised, not assembled by hand. Motors are [`Wheel`]s, printed as the number a
//! student names them by (motor 1 = left).

use protocol::Wheel;
use serde::Serialize;

use super::tune::wheel_of;

use super::{MotorAnalysis, Report};
use ident::{MotorModel, Residuals};

#[derive(Debug, Serialize)]
pub(super) struct ReportJson<'a> {
    runs: Vec<RunJson<'a>>,
    validation: &'static str,
    baseline: BaselineJson<'a>,
    findings: Vec<FindingJson<'a>>,
    undecided: Vec<UndecidedJson<'a>>,
    considered: Vec<ConsideredJson<'a>>,
    disagreements: Vec<DisagreementJson>,
    extended: ExtendedJson,
    comparison: Option<ComparisonJson>,
    closed_loop: Vec<ClosedLoopJson>,
    residuals: Vec<ResidualsJson<'a>>,
    /// Empty for runs of one session; else each session, the main one (the analysis above) first.
    sessions: Vec<SessionJson<'a>>,
}

#[derive(Debug, Serialize)]
struct SessionJson<'a> {
    /// 0 for the main session.
    session: usize,
    runs: Vec<&'a str>,
    reason: &'static str,
    differences: &'a [super::sessions::Difference],
    likely_cause: Option<&'a str>,
    /// Breakaways extrapolated from the main session's, where this session pins none itself.
    breakaways: &'a [super::sessions::Breakaway],
    /// This session's own findings (for the main one, the report's `findings`).
    findings: Vec<FindingJson<'a>>,
    undecided: Vec<UndecidedJson<'a>>,
}

#[derive(Debug, Serialize)]
struct RunJson<'a> {
    name: &'a str,
    samples: usize,
    duration_s: f64,
    #[serde(rename = "loop")]
    kind: &'static str,
    note: &'a Option<String>,
}

#[derive(Debug, Serialize)]
struct BaselineJson<'a> {
    model: &'static str,
    motors: Vec<BaselineMotorJson<'a>>,
}

/// A first-order-plus-delay model's three numbers.
#[derive(Debug, Serialize)]
pub(super) struct ModelJson {
    gain_rad_s_per_v: f64,
    time_constant_s: f64,
    delay_s: f64,
}

impl From<&MotorModel> for ModelJson {
    fn from(m: &MotorModel) -> Self {
        ModelJson { gain_rad_s_per_v: m.gain_rad_s_per_v, time_constant_s: m.time_constant_s, delay_s: m.delay_s }
    }
}

#[derive(Debug, Serialize)]
struct BaselineMotorJson<'a> {
    #[serde(flatten)]
    model: ModelJson,
    motor: Wheel,
    fit_percent: Option<f64>,
    fit_note: Option<&'a String>,
    in_sample_fit_percent: Option<f64>,
    resolution_floor_rad_s: f64,
    effective_samples: f64,
    samples: usize,
    tangent_method: Option<ModelJson>,
}

#[derive(Debug, Serialize)]
struct FindingJson<'a> {
    effect: &'static str,
    motor: Wheel,
    /// The session it belongs to (0, the main one, for runs of one session).
    session: usize,
    parameters: serde_json::Map<String, serde_json::Value>,
    intervals: serde_json::Map<String, serde_json::Value>,
    evidence: &'a str,
    fit_before_percent: Option<f64>,
    fit_after_percent: Option<f64>,
    statistic: Option<StatisticJson>,
}

#[derive(Debug, Serialize)]
struct StatisticJson {
    delta_bic: f64,
    effective_samples: f64,
    folds_improved: usize,
    folds: usize,
    t: f64,
    explained_rms_rad_s: f64,
    floor_rad_s: f64,
}

#[derive(Debug, Serialize)]
struct UndecidedJson<'a> {
    effect: &'static str,
    motor: Wheel,
    reason: &'a str,
    suggestion: &'a str,
}

#[derive(Debug, Serialize)]
struct ConsideredJson<'a> {
    effect: &'static str,
    motor: Wheel,
    verdict: &'static str,
    reason: &'a str,
    suggestion: &'a Option<String>,
    statistic: ConsideredStatisticJson,
}

impl<'a> From<&'a ident::Undecided> for UndecidedJson<'a> {
    fn from(u: &'a ident::Undecided) -> Self {
        UndecidedJson { effect: u.effect, motor: wheel_of(u.motor), reason: &u.reason, suggestion: &u.suggestion }
    }
}

impl<'a> From<&'a ident::Considered> for ConsideredJson<'a> {
    fn from(c: &'a ident::Considered) -> Self {
        ConsideredJson {
            effect: c.effect,
            motor: wheel_of(c.motor),
            verdict: c.verdict.name(),
            reason: &c.reason,
            suggestion: &c.suggestion,
            statistic: ConsideredStatisticJson {
                explained_rms_rad_s: c.explained_rms_rad_s,
                floor_rad_s: c.floor_rad_s,
            },
        }
    }
}

#[derive(Debug, Serialize)]
struct ConsideredStatisticJson {
    explained_rms_rad_s: Option<f64>,
    floor_rad_s: f64,
}

#[derive(Debug, Serialize)]
struct DisagreementJson {
    motor: Wheel,
    voltage_v: f64,
    speeds_rad_s: [f64; 2],
    sentence: String,
}

#[derive(Debug, Serialize)]
struct ExtendedJson {
    motors: Vec<ExtendedMotorJson>,
}

#[derive(Debug, Serialize)]
struct ExtendedMotorJson {
    motor: Wheel,
    terms: Vec<&'static str>,
    fit_percent: Option<f64>,
    in_sample_fit_percent: Option<f64>,
}

/// The two motors' baselines side by side (index 0 = motor 1).
#[derive(Debug, Serialize)]
pub(super) struct ComparisonJson {
    pub(super) gain_ratio_right_to_left: f64,
    pub(super) time_constant_s: [f64; 2],
    pub(super) delay_s: [f64; 2],
    pub(super) summary: String,
}

#[derive(Debug, Serialize)]
struct ClosedLoopJson {
    motor: Wheel,
    baseline_fit_percent: Option<f64>,
    extended_fit_percent: Option<f64>,
}

#[derive(Debug, Serialize)]
struct ResidualsJson<'a> {
    motor: Wheel,
    before: ResidualJson<'a>,
    after: ResidualJson<'a>,
}

#[derive(Debug, Serialize)]
struct ResidualJson<'a> {
    rms_rad_s: f64,
    autocorrelation_outside_99: f64,
    cross_correlation_outside_99: f64,
    ljung_box_q: f64,
    white: bool,
    angle_spectrum: &'a [(f64, f64)],
    time_spectrum: &'a [(f64, f64)],
}

impl<'a> From<&'a Residuals> for ResidualJson<'a> {
    fn from(x: &'a Residuals) -> Self {
        ResidualJson {
            rms_rad_s: x.rms_rad_s,
            autocorrelation_outside_99: x.autocorrelation_outside,
            cross_correlation_outside_99: x.cross_correlation_outside,
            ljung_box_q: x.ljung_box_q,
            white: !x.ljung_box_rejects_white,
            angle_spectrum: &x.angle_spectrum,
            time_spectrum: &x.time_spectrum,
        }
    }
}

/// Parameter names to values, in the finding's order.
fn named<T: Serialize>(pairs: &[(&'static str, T)]) -> serde_json::Map<String, serde_json::Value> {
    pairs.iter().map(|(k, v)| ((*k).to_owned(), serde_json::to_value(v).unwrap_or_default())).collect()
}

fn baseline(a: &MotorAnalysis) -> BaselineMotorJson<'_> {
    BaselineMotorJson {
        model: (&a.baseline).into(),
        motor: wheel_of(a.motor),
        fit_percent: a.baseline_fit_percent,
        fit_note: a.unscored.as_ref().or(a.fit_gap.as_ref()),
        in_sample_fit_percent: a.baseline_in_sample_percent,
        resolution_floor_rad_s: a.floor_rad_s,
        effective_samples: a.effective_samples,
        samples: a.samples,
        tangent_method: a.tangent.as_ref().map(ModelJson::from),
    }
}

fn findings(a: &MotorAnalysis, session: usize) -> impl Iterator<Item = FindingJson<'_>> {
    a.findings.iter().map(move |f| FindingJson {
        effect: f.effect,
        motor: wheel_of(a.motor),
        session,
        parameters: named(&f.parameters),
        intervals: named(&f.intervals),
        evidence: &f.evidence,
        fit_before_percent: f.fit_before_percent,
        fit_after_percent: f.fit_after_percent,
        statistic: f.statistic.map(|s| StatisticJson {
            delta_bic: s.delta_bic,
            effective_samples: s.effective_samples,
            folds_improved: s.folds_improved,
            folds: s.folds,
            t: s.t,
            explained_rms_rad_s: s.explained_rms_rad_s,
            floor_rad_s: s.floor_rad_s,
        }),
    })
}

impl Report {
    /// The typed `--json` object of this report.
    pub(super) fn json(&self) -> ReportJson<'_> {
        let motors = &self.motors;
        ReportJson {
            runs: self
                .runs
                .iter()
                .map(|r| RunJson {
                    name: &r.name,
                    samples: r.t_s.len(),
                    duration_s: r.duration_s(),
                    kind: if r.closed_loop() { "closed" } else { "open" },
                    note: &r.note,
                })
                .collect(),
            validation: self.validation(),
            baseline: BaselineJson { model: "foptd", motors: motors.iter().map(baseline).collect() },
            findings: motors.iter().flat_map(|a| findings(a, 0)).collect(),
            undecided: motors.iter().flat_map(|a| a.undecided.iter()).map(UndecidedJson::from).collect(),
            considered: motors.iter().flat_map(|a| a.considered.iter()).map(ConsideredJson::from).collect(),
            disagreements: motors
                .iter()
                .flat_map(|a| {
                    a.disagreements.iter().zip(self.disagreements(a)).map(move |(d, sentence)| DisagreementJson {
                        motor: wheel_of(a.motor),
                        voltage_v: d.voltage_v,
                        speeds_rad_s: d.speeds_rad_s,
                        sentence,
                    })
                })
                .collect(),
            extended: ExtendedJson {
                motors: motors
                    .iter()
                    .map(|a| ExtendedMotorJson {
                        motor: wheel_of(a.motor),
                        terms: a.terms.iter().map(|t| t.name()).collect(),
                        fit_percent: a.extended_fit_percent,
                        in_sample_fit_percent: a.extended_in_sample_percent,
                    })
                    .collect(),
            },
            comparison: super::comparison(motors).map(|c| c.0),
            closed_loop: self
                .closed_loop
                .iter()
                .map(|c| ClosedLoopJson {
                    motor: c.motor,
                    baseline_fit_percent: c.baseline_fit_percent,
                    extended_fit_percent: c.extended_fit_percent,
                })
                .collect(),
            residuals: motors
                .iter()
                .map(|a| ResidualsJson {
                    motor: wheel_of(a.motor),
                    before: (&a.residuals_before).into(),
                    after: (&a.residuals_after).into(),
                })
                .collect(),
            sessions: self.sessions_json(),
        }
    }
}

impl Report {
    fn sessions_json(&self) -> Vec<SessionJson<'_>> {
        self.sessions
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let motors = if i == 0 { &self.motors } else { &s.motors };
                SessionJson {
                    session: i,
                    runs: self.session_names(s),
                    reason: super::sessions::RULE,
                    differences: &s.differences,
                    likely_cause: s.cause.as_deref(),
                    breakaways: &s.breakaways,
                    findings: motors.iter().flat_map(|a| findings(a, i)).collect(),
                    undecided: motors.iter().flat_map(|a| a.undecided.iter()).map(UndecidedJson::from).collect(),
                }
            })
            .collect()
    }
}
