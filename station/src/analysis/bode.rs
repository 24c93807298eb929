//! The measured frequency response of each motor as a student reads it: the H1 estimate of
//! [`super::frf`] with the fitted models beside it, the bandwidth and delay read off it, and a
//! sentence where the runs were closed loop. One assembly for `frf`'s text and JSON, its CSV
//! and the Bode plots of the HTML reports (`frf --report` and `analyze --report`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use protocol::Wheel;
use serde::Serialize;

use super::figure::{BASELINE, EXTENDED, Figure, MEASURED, escape, swatch};
use super::frf::{self, COHERENCE_LIMIT, FrfPoint, ModelPoint};
use super::plot::{Axes, Trace};
use super::{AnalysisError, Report, RunData};

/// Up to the Nyquist limit's fifth: the 10 ms tick resolves no more.
pub const MAX_HZ: f64 = 10.0;

pub use crate::recorded::{FrfModels as Models, MotorFrf};

/// A value read off a response with its interval, `v` scaled: `0.57 Hz (0.49–0.74)`; `None`
/// where it was not read off. The CLI, the report and the window say it alike.
pub fn reading(v: Option<f64>, interval: Option<[f64; 2]>, unit: &str, scale: f64) -> Option<String> {
    match (v, interval) {
        (Some(v), Some([lo, hi])) => Some(format!("{:.2} {unit} ({:.2}–{:.2})", v * scale, lo * scale, hi * scale)),
        (Some(v), None) => Some(format!("{:.2} {unit}", v * scale)),
        _ => None,
    }
}

/// Why a response is not a result, and what would give one: the CLI, the report and the
/// window say it alike.
pub fn too_short_sentence(t: &crate::recorded::TooShort) -> String {
    let segments = if t.averages == 1 { "1 segment".to_owned() } else { format!("{} segments", t.averages) };
    if t.averages < t.min_averages {
        let why = if t.averages <= 1 {
            "one segment's coherence is 1 at every frequency, whatever the noise"
        } else {
            "with fewer, the coherence and the band say little about the noise"
        };
        format!(
            "not a result: {segments} of {:.1} s averaged where it takes {} ({why}); a run of at least {:.0} s of \
             excitation (a chirp or a PRBS) gives one",
            t.segment_s, t.min_averages, t.needed_s
        )
    } else {
        format!(
            "not a result: only {} of the frequencies are coherent (at least {} are needed to read a bandwidth or a \
             delay); a stronger or broader excitation (a chirp or a PRBS) gives one",
            t.coherent, t.min_coherent
        )
    }
}

/// A model's point at `hz`, if the model has one there (the simulated extended model skips a
/// frequency where its spectrum is empty, so the lists are matched by frequency).
pub fn model_at(list: Option<&Vec<ModelPoint>>, hz: f64) -> Option<&ModelPoint> {
    list.and_then(|l| l.iter().find(|q| (q.hz - hz).abs() < 1e-9))
}

/// `foptd + dead_zone + …` for `f`'s extended model, or the baseline itself where nothing
/// was added; `None` without models.
pub fn extended_name(f: &MotorFrf) -> Option<String> {
    f.models.as_ref().map(|m| {
        if m.terms.is_empty() { "the baseline itself".to_owned() } else { format!("foptd + {}", m.terms.join(" + ")) }
    })
}

const CLOSED_LOOP: &str = "closed loop (references recorded, or a voltage that moves on most samples as a \
     controller's does): the PI's voltage also answers the speed's own noise and ripple, so the estimate leans \
     away from the motor's response where those, not the references, drive the loop (low coherence); open-loop \
     chirp or PRBS runs measure the motor alone";

/// The response of every motor `wanted` whose recorded voltage varies in `report`'s runs,
/// over Welch segments of `segment` samples; the models are `report`'s fits.
pub fn measure(report: &Report, wanted: impl Fn(usize) -> bool, segment: usize) -> Vec<MotorFrf> {
    measure_runs(&report.runs, Some(report), wanted, segment)
}

/// As [`measure`] on `runs`, with the models of `fitted` where given (none: the estimate
/// alone, a few milliseconds, as an experiment records it when it ends).
pub fn measure_runs(
    runs: &[RunData],
    fitted: Option<&Report>,
    wanted: impl Fn(usize) -> bool,
    segment: usize,
) -> Vec<MotorFrf> {
    let Some(dt_s) = runs.iter().find_map(RunData::dt_s) else { return Vec::new() };
    Wheel::ALL.into_iter().filter(|w| wanted(w.index())).filter_map(|w| motor(runs, fitted, w, dt_s, segment)).collect()
}

fn motor(runs: &[RunData], fitted: Option<&Report>, wheel: Wheel, dt_s: f64, segment: usize) -> Option<MotorFrf> {
    let m = wheel.index();
    // Only the stretches where both are known: a missing voltage is no zero volts.
    let pairs: Vec<(Vec<f64>, Vec<f64>)> = runs
        .iter()
        .map(|r| {
            r.voltage_v[m]
                .iter()
                .zip(&r.speed_rad_s[m])
                .filter(|(u, w)| u.is_finite() && w.is_finite())
                .map(|(u, w)| (*u, *w))
                .unzip()
        })
        .filter(|(u, _): &(Vec<f64>, Vec<f64>)| u.iter().any(|v| (v - u[0]).abs() > 1e-9))
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let refs: Vec<(&[f64], &[f64])> = pairs.iter().map(|(u, w)| (u.as_slice(), w.as_slice())).collect();
    let f = frf::h1_runs(&refs, dt_s, segment, MAX_HZ);
    let hz: Vec<f64> = f.points.iter().map(|p| p.hz).collect();
    let models = fitted.and_then(|r| r.motors.iter().find(|a| a.motor == m).map(|a| (r, a))).map(|(r, a)| Models {
        baseline: frf::foptd_response(&a.baseline, &hz),
        extended: frf::simulated_response(&a.extended, &r.runs, super::tune::wheel_of(m), segment, MAX_HZ),
        terms: a.term_labels(),
    });
    // References recorded, or a voltage that moves on most samples as a controller's does
    // (and not because the robot's own generator made it so).
    let moves_each_tick = |r: &RunData| {
        if r.robot_excited[m] {
            return false;
        }
        let v = &r.voltage_v[m];
        let changes = v.windows(2).filter(|w| (w[1] - w[0]).abs() > 1e-9).count();
        2 * changes > v.len()
    };
    let closed = runs.iter().any(|r| r.closed_loop() || moves_each_tick(r));
    Some(MotorFrf {
        motor: wheel,
        points: f.points,
        averages: f.averages,
        coherence_limit: COHERENCE_LIMIT,
        bandwidth_hz: f.bandwidth_hz,
        bandwidth_interval_hz: f.bandwidth_interval_hz,
        delay_s: f.delay_s,
        delay_interval_s: f.delay_interval_s,
        models,
        warning: closed.then(|| CLOSED_LOOP.to_owned()),
        excitation: None,
        too_short: f.too_short,
    })
}

/// Below this the gain shift between two amplitudes is read: the band a PRBS of 0.2 s bits
/// excites best, where the low-frequency gain (the static curve's slope over the swing) rules.
pub const SHIFT_BELOW_HZ: f64 = 1.0;

/// How the gain measured at `large` differs from that at `small` (dB): the median over the
/// frequencies up to [`SHIFT_BELOW_HZ`] where both are coherent, with how many there were.
/// `None` where fewer than three are.
pub fn gain_shift_db(small: &MotorFrf, large: &MotorFrf) -> Option<(f64, usize)> {
    let mut d: Vec<f64> = small
        .points
        .iter()
        .filter(|p| p.hz <= SHIFT_BELOW_HZ && !p.flagged)
        .filter_map(|p| {
            large
                .points
                .iter()
                .find(|q| (q.hz - p.hz).abs() < 1e-9 && !q.flagged)
                .map(|q| q.magnitude_db - p.magnitude_db)
        })
        .collect();
    if d.len() < 3 {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some((d[d.len() / 2], d.len()))
}

/// The swing a response was measured at, `±2.70 V about 3.00 V`; `None` for a response that
/// was not one of a pair. The sentence, the report and the window say it alike.
pub fn swing(f: &MotorFrf) -> Option<String> {
    f.excitation.as_ref().map(|e| format!("±{:.2} V about {:.2} V", e.amplitude_v, e.offset_v))
}

/// The gain plot of motor `motor` (1 or 2) in a report: the Bode magnitude and the pair's.
fn gain_figure(dir: &Path, motor: u8) -> Figure<'_> {
    Figure {
        dir,
        motor: if motor == 2 { protocol::Wheel::Right } else { protocol::Wheel::Left },
        size: (900, 300),
        units: ("log10 Hz", "dB"),
        axes: Axes { x: "log10 frequency [Hz]", y: "gain [dB re 1 rad/s/V]" },
    }
}

/// The sentence for a pair of responses of one motor measured at two amplitudes, naming what
/// the analysis found that the large swing reaches and the small one does not (`a` is the
/// motor's analysis of the same run, if any).
pub fn pair_sentence(small: &MotorFrf, large: &MotorFrf, a: Option<&ident::MotorAnalysis>) -> String {
    let swing = |f: &MotorFrf| swing(f).unwrap_or_default();
    let Some((shift, n)) = gain_shift_db(small, large) else {
        return format!(
            "{}: too few coherent frequencies below {SHIFT_BELOW_HZ} Hz at both amplitudes to compare them",
            small.motor.label()
        );
    };
    let mut why = Vec::new();
    if let (Some(a), Some(e), Some(se)) = (a, &large.excitation, &small.excitation) {
        let m = &a.extended;
        let named = |effect: &str| a.findings.iter().any(|f| f.effect == effect);
        let (low, small_low) = (e.offset_v - e.amplitude_v, se.offset_v - se.amplitude_v);
        if named("dead_zone") && low < m.breakaway_v && small_low >= m.breakaway_v {
            why.push(format!(
                "the large swing dips to {low:.2} V, below the dead zone's {:.2} V, where the wheel stops",
                m.breakaway_v
            ));
        }
        // How far the ceiling bends the speed at a swing's top below the straight line.
        let bend = |v: f64| {
            let line = m.gain_rad_s_per_v * (v - m.breakaway_v);
            if line > 0.0 { 1.0 - m.target(v, 0.0) / line } else { 0.0 }
        };
        let (top, small_top) = (e.offset_v + e.amplitude_v, se.offset_v + se.amplitude_v);
        if named("saturation") && bend(top) >= 0.1 && bend(top) > bend(small_top) + 0.05 {
            why.push(format!(
                "at its top ({top:.2} V) the ceiling takes {:.0} % off the speed ({:.0} % at the small swing's \
                 {small_top:.2} V)",
                100.0 * bend(top),
                100.0 * bend(small_top)
            ));
        }
    }
    let verdict = if shift.abs() < 1.0 {
        "the same gain within 1 dB: linear over these swings".to_owned()
    } else if why.is_empty() {
        format!("{shift:+.1} dB, which no effect the analysis named accounts for")
    } else {
        format!("{shift:+.1} dB: {}", why.join(", and "))
    };
    format!(
        "{}: the gain at {} against {}, over {n} coherent frequencies up to {SHIFT_BELOW_HZ} Hz: {verdict}",
        small.motor.label(),
        swing(large),
        swing(small)
    )
}

/// One motor's responses at `frf-pair`'s two amplitudes, what they differ by and why: what
/// the window draws and the command line prints.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair {
    pub small: MotorFrf,
    pub large: MotorFrf,
    /// [`gain_shift_db`]'s median shift, where enough frequencies are coherent at both.
    pub shift_db: Option<f64>,
    pub sentence: String,
}

/// Per motor, the latest responses recorded at `frf-pair`'s small and large amplitude, where
/// both are there.
pub fn pairs_of(responses: &[MotorFrf]) -> Vec<(MotorFrf, MotorFrf)> {
    let phase = |f: &&MotorFrf, name: &str| f.excitation.as_ref().is_some_and(|e| e.phase == name);
    Wheel::ALL
        .into_iter()
        .filter_map(|w| {
            let of = |name: &str| responses.iter().filter(|f| f.motor == w).rfind(|f| phase(f, name)).cloned();
            Some((of("frf-pair small")?, of("frf-pair large")?))
        })
        .collect()
}

/// The [`Pair`]s of `pairs` (from [`pairs_of`]), their causes from `report`, an analysis of
/// the same session.
pub fn pairs(pairs: Vec<(MotorFrf, MotorFrf)>, report: &super::Report) -> Vec<Pair> {
    pairs
        .into_iter()
        .map(|(small, large)| {
            let a = report.motors.iter().find(|a| a.motor == small.motor.index());
            let sentence = pair_sentence(&small, &large, a);
            Pair { shift_db: gain_shift_db(&small, &large).map(|(d, _)| d), sentence, small, large }
        })
        .collect()
}

/// For a session that ran `frf-pair`: per motor, the sentence of [`pair_sentence`] on the two
/// responses the experiment recorded, the causes from an analysis of the session (a second or
/// two). Empty where the store holds no such pair.
pub fn pair_summary(store: &crate::store::Store) -> Vec<String> {
    let run = RunData::from_store(store, "frf-pair".to_owned(), 0, None);
    let found = pairs_of(&run.frequency_responses);
    if found.is_empty() {
        return Vec::new();
    }
    let report = super::analyse(vec![run]);
    pairs(found, &report).into_iter().map(|p| p.sentence).collect()
}

/// One CSV row: a frequency of one motor, the measurement and the models there (empty where
/// the analysis fitted no model).
#[derive(Debug, Serialize)]
struct Row {
    motor: u8,
    hz: f64,
    magnitude_db: f64,
    magnitude_low_db: f64,
    magnitude_high_db: f64,
    phase_deg: f64,
    coherence: f64,
    flagged: bool,
    baseline_magnitude_db: Option<f64>,
    baseline_phase_deg: Option<f64>,
    extended_magnitude_db: Option<f64>,
    extended_phase_deg: Option<f64>,
}

/// Writes `frfs` to `path` as CSV, one row per motor and frequency, for a spreadsheet or
/// MATLAB's `readtable`.
pub fn write_csv(frfs: &[MotorFrf], path: &Path) -> Result<(), AnalysisError> {
    let io = |source: std::io::Error| AnalysisError::Write { path: path.to_owned(), source };
    let mut w = csv::Writer::from_path(path).map_err(|e| io(e.into()))?;
    for m in frfs {
        let at = |list, hz| model_at(list, hz).map(|q| (q.magnitude_db, q.phase_deg));
        for p in &m.points {
            let base = at(m.models.as_ref().map(|x| &x.baseline), p.hz);
            let ext = at(m.models.as_ref().map(|x| &x.extended), p.hz);
            w.serialize(Row {
                motor: m.motor.number(),
                hz: p.hz,
                magnitude_db: p.magnitude_db,
                magnitude_low_db: p.magnitude_band_db[0],
                magnitude_high_db: p.magnitude_band_db[1],
                phase_deg: p.phase_deg,
                coherence: p.coherence,
                flagged: p.flagged,
                baseline_magnitude_db: base.map(|b| b.0),
                baseline_phase_deg: base.map(|b| b.1),
                extended_magnitude_db: ext.map(|e| e.0),
                extended_phase_deg: ext.map(|e| e.1),
            })
            .map_err(|e| io(e.into()))?;
        }
    }
    w.flush().map_err(io)
}

/// Writes `dir/index.html` with the Bode plots of `frfs` and their PNGs; returns the page.
pub fn write_html(frfs: &[MotorFrf], pairs: &[Pair], runs: &[RunData], dir: &Path) -> Result<PathBuf, AnalysisError> {
    std::fs::create_dir_all(dir).map_err(|source| AnalysisError::Write { path: dir.to_owned(), source })?;
    let mut out = String::from(
        "<!doctype html><html><head><meta charset=utf-8><title>TurtleBot frequency response</title><style>\
         body{font-family:sans-serif;max-width:960px;margin:2em auto;color:#222}\
         .sw{display:inline-block;width:12px;height:12px;margin:0 4px 0 10px}figure{margin:1em 0}\
         </style></head><body><h1>Frequency response: voltage to wheel speed</h1>\n<ul>",
    );
    for r in runs {
        let _ = writeln!(out, "<li>{}: {} samples, {:.1} s</li>", escape(&r.name), r.t_s.len(), r.duration_s());
    }
    out.push_str("</ul>\n");
    section(&mut out, dir, frfs)?;
    pair_section(&mut out, dir, pairs)?;
    out.push_str("</body></html>\n");
    let page = dir.join("index.html");
    std::fs::write(&page, out).map_err(|source| AnalysisError::Write { path: page.clone(), source })?;
    Ok(page)
}

/// Amplitude dependence: per motor, `frf-pair`'s two gains on one plot and the sentence.
fn pair_section(out: &mut String, dir: &Path, pairs: &[Pair]) -> Result<(), AnalysisError> {
    if pairs.is_empty() {
        return Ok(());
    }
    let _ = writeln!(
        out,
        "<h2>Amplitude dependence</h2><p>The same PRBS at a small and a large swing about one working point \
         (<code>experiment --plan frf-pair</code>): a linear motor has one gain at both; a dead zone or a ceiling \
         lowers the large swing's.</p>"
    );
    const SMALL: [u8; 3] = [0x30, 0x80, 0xd0];
    const LARGE: [u8; 3] = [0xe0, 0x80, 0x20];
    for p in pairs {
        let _ = writeln!(out, "<p>{}</p>", escape(&p.sentence));
        let xy =
            |f: &MotorFrf| -> (Vec<f64>, Vec<f64>) { f.points.iter().map(|q| (q.hz.log10(), q.magnitude_db)).unzip() };
        let ((xs, ys), (xl, yl)) = (xy(&p.small), xy(&p.large));
        let swing = |f: &MotorFrf, name: &str| swing(f).unwrap_or_else(|| name.to_owned());
        gain_figure(dir, p.small.motor.number()).write(
            out,
            "frf_pair",
            "gain at two amplitudes",
            &[
                Trace { x: &xs, y: &ys, rgb: SMALL, width: 2.0, label: "small swing" },
                Trace { x: &xl, y: &yl, rgb: LARGE, width: 2.0, label: "large swing" },
            ],
            &format!(
                "Gain at two amplitudes: {} {}",
                swatch(SMALL, &swing(&p.small, "small swing")),
                swatch(LARGE, &swing(&p.large, "large swing"))
            ),
        )?;
    }
    Ok(())
}

/// The Bode section: per motor the magnitude with its 95 % band, the phase and the
/// coherence, against frequency on a log axis, the models beside the measurement.
pub(crate) fn section(out: &mut String, dir: &Path, frfs: &[MotorFrf]) -> Result<(), AnalysisError> {
    let _ = writeln!(
        out,
        "<h2>Frequency response</h2><p>H1 estimate (Welch, Hann window, half overlap) from the voltage the \
         motor got to its speed. Points whose coherence is below {COHERENCE_LIMIT} are the output's noise more \
         than the input's doing: they are drawn, and marked in the coherence plot. The frequency axis is \
         log<sub>10</sub> of hertz: −1 is 0.1 Hz, 0 is 1 Hz, 1 is 10 Hz.</p>"
    );
    for m in frfs {
        motor_section(out, dir, m)?;
    }
    Ok(())
}

fn motor_section(out: &mut String, dir: &Path, m: &MotorFrf) -> Result<(), AnalysisError> {
    let n = m.motor.number();
    let read = |v, i, unit, scale| reading(v, i, unit, scale).unwrap_or_else(|| "not read off these runs".to_owned());
    let _ = writeln!(
        out,
        "<h3>{}</h3><p>Segments averaged: {}. −3 dB bandwidth {}; delay from the phase slope {}.</p>",
        escape(&m.motor.label().replacen('m', "M", 1)),
        m.averages,
        read(m.bandwidth_hz, m.bandwidth_interval_hz, "Hz", 1.0),
        read(m.delay_s, m.delay_interval_s, "ms", 1000.0)
    );
    if let Some(w) = &m.warning {
        let _ = writeln!(out, "<p><b>Note:</b> {}</p>", escape(w));
    }
    if let Some(t) = &m.too_short {
        let _ = writeln!(out, "<p><b>{}</b></p>", escape(&too_short_sentence(t)));
        return Ok(());
    }
    let x: Vec<f64> = m.points.iter().map(|p| p.hz.log10()).collect();
    let pick = |f: fn(&FrfPoint) -> f64| m.points.iter().map(f).collect::<Vec<f64>>();
    let (mag, low, high, phase, coherence) = (
        pick(|p| p.magnitude_db),
        pick(|p| p.magnitude_band_db[0]),
        pick(|p| p.magnitude_band_db[1]),
        pick(|p| p.phase_deg),
        pick(|p| p.coherence),
    );
    let model = |list: Option<&Vec<ModelPoint>>, f: fn(&ModelPoint) -> f64| -> Vec<f64> {
        m.points.iter().map(|p| model_at(list, p.hz).map_or(f64::NAN, f)).collect()
    };
    let base = m.models.as_ref().map(|x| &x.baseline);
    let ext = m.models.as_ref().map(|x| &x.extended);
    let (base_db, ext_db) = (model(base, |q| q.magnitude_db), model(ext, |q| q.magnitude_db));
    let (base_deg, ext_deg) = (model(base, |q| q.phase_deg), model(ext, |q| q.phase_deg));
    const BAND: [u8; 3] = [190, 190, 190];
    let legend = match extended_name(m) {
        Some(e) => format!(
            "{} {} {} {}",
            swatch(MEASURED, "measured"),
            swatch(BAND, "95 % band"),
            swatch(BASELINE, "baseline (first order plus delay)"),
            swatch(EXTENDED, &format!("extended ({e}) at these runs' amplitude"))
        ),
        None => format!("{} {}", swatch(MEASURED, "measured"), swatch(BAND, "95 % band")),
    };
    let f_axis = "log10 frequency [Hz]";
    let figure = gain_figure(dir, n);
    figure.write(
        out,
        "bode_magnitude",
        "Bode magnitude",
        &[
            Trace { x: &x, y: &low, rgb: BAND, width: 1.0, label: "95 % band" },
            Trace { x: &x, y: &high, rgb: BAND, width: 1.0, label: "" },
            Trace { x: &x, y: &base_db, rgb: BASELINE, width: 1.5, label: "baseline" },
            Trace { x: &x, y: &ext_db, rgb: EXTENDED, width: 1.5, label: "extended" },
            Trace { x: &x, y: &mag, rgb: MEASURED, width: 2.0, label: "measured" },
        ],
        &format!("Magnitude: {legend}"),
    )?;
    let figure = Figure { units: ("log10 Hz", "°"), axes: Axes { x: f_axis, y: "phase [°]" }, ..figure };
    figure.write(
        out,
        "bode_phase",
        "Bode phase",
        &[
            Trace { x: &x, y: &base_deg, rgb: BASELINE, width: 1.5, label: "baseline" },
            Trace { x: &x, y: &ext_deg, rgb: EXTENDED, width: 1.5, label: "extended" },
            Trace { x: &x, y: &phase, rgb: MEASURED, width: 2.0, label: "measured" },
        ],
        "Phase, unwrapped from the lowest frequency up",
    )?;
    coherence_figure(out, &figure, &x, &coherence)?;
    Ok(())
}

/// The coherence against its limit, under the Bode plots.
fn coherence_figure(out: &mut String, figure: &Figure<'_>, x: &[f64], coherence: &[f64]) -> Result<(), AnalysisError> {
    let f_axis = "log10 frequency [Hz]";
    let limit = vec![COHERENCE_LIMIT; x.len()];
    let figure =
        Figure { size: (900, 200), units: ("log10 Hz", ""), axes: Axes { x: f_axis, y: "coherence" }, ..*figure };
    figure.write(
        out,
        "coherence",
        "coherence",
        &[
            Trace { x, y: &limit, rgb: BASELINE, width: 1.0, label: "limit" },
            Trace { x, y: coherence, rgb: MEASURED, width: 2.0, label: "coherence" },
        ],
        &format!("Coherence: below the limit of {COHERENCE_LIMIT} a point is flagged"),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorded::Excitation;

    fn response(db: f64, amplitude_v: f64) -> MotorFrf {
        let points = (1..=20)
            .map(|k| FrfPoint {
                hz: f64::from(k) * 0.1,
                // Above 1 Hz the two differ otherwise: only the band below counts.
                magnitude_db: if k <= 10 { db } else { 3.0 * db },
                phase_deg: 0.0,
                coherence: 0.95,
                magnitude_band_db: [db - 0.5, db + 0.5],
                flagged: k == 3,
            })
            .collect();
        MotorFrf {
            motor: Wheel::Left,
            points,
            averages: 4,
            coherence_limit: COHERENCE_LIMIT,
            bandwidth_hz: None,
            bandwidth_interval_hz: None,
            delay_s: None,
            delay_interval_s: None,
            models: None,
            warning: None,
            excitation: Some(Excitation { phase: "p".into(), offset_v: 3.0, amplitude_v }),
            too_short: None,
        }
    }

    #[test]
    fn the_shift_is_the_median_below_1_hz_over_frequencies_coherent_at_both() {
        let (small, large) = (response(0.0, 0.9), response(-6.0, 2.7));
        assert_eq!(gain_shift_db(&small, &large), Some((-6.0, 9)), "0.1-1.0 Hz but the flagged 0.3 Hz");
        let text = pair_sentence(&small, &large, None);
        assert!(text.contains("±2.70 V about 3.00 V against ±0.90 V about 3.00 V, over 9"), "{text}");
        assert!(text.contains("-6.0 dB, which no effect the analysis named accounts for"), "{text}");
        let same = pair_sentence(&small, &response(-0.4, 2.7), None);
        assert!(same.contains("the same gain within 1 dB: linear over these swings"), "{same}");
        let mut few = response(0.0, 0.9);
        few.points.iter_mut().for_each(|p| p.flagged = p.hz > 0.25);
        assert_eq!(gain_shift_db(&few, &large), None);
    }
}
