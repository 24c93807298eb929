//! A figure per open-loop run and motor (the lab's step plots): the measured speed, the
//! first-order baseline and the extended model the analysis chose, each simulated on the
//! run's own voltages. The data are plain; [`draw`] makes the PNG.

use crate::analysis::figure::{BASELINE, EXTENDED, MEASURED};
use crate::analysis::plot::{Axes, Trace, lines};
use crate::analysis::simulate::predicted;
use crate::analysis::{self, Report, RunData};

/// One run's figure for one motor.
#[derive(Debug, Clone)]
pub struct RunFigure {
    pub file: String,
    pub motor: u8,
    /// The PNG's file name in the report's folder.
    pub png: String,
    pub t_s: Vec<f64>,
    pub measured_rad_s: Vec<f64>,
    pub baseline_rad_s: Vec<f64>,
    pub extended_rad_s: Vec<f64>,
    /// The models' fit on this run, %: in-sample, since the run was among those fitted.
    pub baseline_fit_percent: f64,
    pub extended_fit_percent: f64,
    /// The extended model's terms, for the caption ("dead zone, ceiling").
    pub terms: String,
}

/// A file name's stem made safe for a PNG's name: letters, digits, `-` and `_`.
fn safe_stem(file: &str) -> String {
    let stem = file.rsplit_once('.').map_or(file, |s| s.0);
    stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

/// The analysis that holds run `i` (an index into the report's runs): the main session's, or
/// the session's own when it was analysed apart.
fn analysis_of(report: &Report, i: usize, motor: usize) -> Option<&ident::MotorAnalysis> {
    let motors = if report.sessions.is_empty() || report.analysed.contains(&i) {
        &report.motors
    } else {
        &report.sessions.iter().find(|s| s.runs.contains(&i))?.motors
    };
    motors.iter().find(|a| a.motor == motor)
}

/// Each run's figure for each motor it drove, the runs as `report` analysed them (in the
/// order given) and named by `files`.
pub(super) fn run_figures(report: &Report, files: &[String]) -> Vec<RunFigure> {
    let mut out = Vec::new();
    for (i, (run, file)) in report.runs.iter().zip(files).enumerate() {
        for m in 0..2 {
            if let Some(f) = figure(report, i, run, file, m) {
                out.push(f);
            }
        }
    }
    out
}

fn figure(report: &Report, i: usize, run: &RunData, file: &str, m: usize) -> Option<RunFigure> {
    if !run.voltage_v[m].iter().any(|u| u.abs() > crate::compare::align::REST_V) {
        return None;
    }
    let a = analysis_of(report, i, m)?;
    let s = analysis::series(run, m)?;
    let baseline = predicted(&a.baseline, &s);
    let extended = predicted(&a.extended, &s);
    let fit = |p: &[f64]| {
        let e: Vec<f64> = s.speed_rad_s.iter().zip(p).map(|(y, yh)| y - yh).collect();
        ident::fit_percent(&s.speed_rad_s, &e)
    };
    let t0 = run.t_s.first().copied().unwrap_or(0.0);
    let terms = a.term_labels();
    Some(RunFigure {
        file: file.to_owned(),
        motor: m as u8 + 1,
        png: format!("run_{}_motor{}.png", safe_stem(file), m + 1),
        t_s: (0..s.len()).map(|k| run.t_s.get(k).map_or(k as f64 * s.dt_s, |t| t - t0)).collect(),
        baseline_fit_percent: fit(&baseline),
        extended_fit_percent: fit(&extended),
        measured_rad_s: s.speed_rad_s.clone(),
        baseline_rad_s: baseline,
        extended_rad_s: extended,
        terms: if terms.is_empty() { "no term beyond the baseline".into() } else { terms.join(", ") },
    })
}

/// The figure as a PNG.
pub fn draw(f: &RunFigure) -> Option<Vec<u8>> {
    let traces = [
        Trace { x: &f.t_s, y: &f.measured_rad_s, rgb: MEASURED, width: 1.0, label: "measured" },
        Trace { x: &f.t_s, y: &f.baseline_rad_s, rgb: BASELINE, width: 1.5, label: "baseline" },
        Trace { x: &f.t_s, y: &f.extended_rad_s, rgb: EXTENDED, width: 1.5, label: "extended" },
    ];
    lines(&traces, 900, 320, Axes { x: "t [s]", y: "speed [rad/s]" }).map(|(png, _)| png)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_png_name_keeps_only_safe_characters() {
        assert_eq!(super::safe_stem("dataM1_35 M2_0(2).mat"), "dataM1_35_M2_0_2_");
        assert_eq!(super::safe_stem("../x.csv"), "___x");
    }
}
