//! `analyze --report DIR`: an HTML page with PNG plots — measured vs baseline vs extended per
//! motor, residuals before and after, the residual spectrum against wheel angle — and the
//! findings table. Self-contained: open `DIR/index.html` in any browser.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ident::MotorAnalysis;

use super::figure::{BASELINE, EXTENDED, Figure, MEASURED, escape, swatch};
use super::plot::{Axes, Trace};
use super::simulate::predicted;
use super::{AnalysisError, Report, series};

/// Samples per Welch segment of the report's Bode plots: `frf`'s default.
const BODE_SEGMENT: usize = 512;

fn motor_section(out: &mut String, dir: &Path, report: &Report, a: &MotorAnalysis) -> Result<(), AnalysisError> {
    let wheel = super::tune::wheel_of(a.motor);
    let _ = writeln!(out, "<h2>{}</h2>", wheel.label().replacen('m', "M", 1));
    let Some((run, s)) = report.runs.iter().find_map(|r| series(r, a.motor).map(|s| (r, s))) else {
        return Ok(());
    };
    let t: Vec<f64> = (0..s.len()).map(|k| k as f64 * s.dt_s).collect();
    let base = predicted(&a.baseline, &s);
    let ext = predicted(&a.extended, &s);
    let fits = [
        Trace { x: &t, y: &s.speed_rad_s, rgb: MEASURED, width: 1.0, label: "measured" },
        Trace { x: &t, y: &base, rgb: BASELINE, width: 1.5, label: "baseline" },
        Trace { x: &t, y: &ext, rgb: EXTENDED, width: 1.5, label: "extended" },
    ];
    let legend = format!(
        "Run {}: {} {} {}",
        escape(&run.name),
        swatch(MEASURED, "measured"),
        swatch(BASELINE, &format!("baseline (fit {})", super::percent(a.baseline_fit_percent))),
        swatch(EXTENDED, &format!("extended (fit {})", super::percent(a.extended_fit_percent)))
    );
    let axes = Axes { x: "t [s]", y: "speed [rad/s]" };
    let figure = Figure { dir, motor: wheel, size: (900, 320), units: ("s", "rad/s"), axes };
    figure.write(out, "fit", "measured and simulated speed", &fits, &legend)?;

    let rb: Vec<f64> = s.speed_rad_s.iter().zip(&base).map(|(y, p)| y - p).collect();
    let re: Vec<f64> = s.speed_rad_s.iter().zip(&ext).map(|(y, p)| y - p).collect();
    let before_after = format!("{} {}", swatch(BASELINE, "baseline"), swatch(EXTENDED, "extended"));
    let figure = Figure { size: (900, 240), axes: Axes { x: "t [s]", y: "error [rad/s]" }, ..figure };
    figure.write(
        out,
        "residuals",
        "residuals",
        &[
            Trace { x: &t, y: &rb, rgb: BASELINE, width: 1.0, label: "baseline" },
            Trace { x: &t, y: &re, rgb: EXTENDED, width: 1.0, label: "extended" },
        ],
        &format!("Simulation error: {before_after}"),
    )?;

    spectra(out, &figure, a, &before_after)?;
    let b = &a.baseline;
    let _ = writeln!(
        out,
        "<p>Baseline: gain {:.3} rad/s/V, T {:.3} s, delay {:.0} ms. Residuals {:.3} rad/s rms, {}.</p>",
        b.gain_rad_s_per_v,
        b.time_constant_s,
        b.delay_s * 1000.0,
        a.residuals_before.rms_rad_s,
        if a.residuals_before.ljung_box_rejects_white {
            "not white (Ljung–Box, 99 %)"
        } else {
            "white (Ljung–Box, 99 %)"
        }
    );
    Ok(())
}

/// The residual spectra before and after, against wheel angle and in time.
fn spectra(out: &mut String, figure: &Figure<'_>, a: &MotorAnalysis, before_after: &str) -> Result<(), AnalysisError> {
    let spectra = [
        (
            "angle_spectrum",
            "residual spectrum against wheel angle",
            "per ripple order (per wheel revolution)",
            "per rev",
            "ripple order [per wheel revolution]",
            &a.residuals_before.angle_spectrum,
            &a.residuals_after.angle_spectrum,
        ),
        (
            "time_spectrum",
            "residual spectrum in time",
            "per frequency in time",
            "Hz",
            "frequency [Hz]",
            &a.residuals_before.time_spectrum,
            &a.residuals_after.time_spectrum,
        ),
    ];
    for (name, alt, per, unit, x_axis, before, after) in spectra {
        let x: Vec<f64> = before.iter().map(|p| p.0).collect();
        let (yb, ya): (Vec<f64>, Vec<f64>) =
            (before.iter().map(|p| p.1).collect(), after.iter().map(|p| p.1).collect());
        let axes = Axes { x: x_axis, y: "amplitude [rad/s]" };
        let figure = Figure { size: (450, 260), units: (unit, "rad/s"), axes, ..*figure };
        figure.write(
            out,
            name,
            alt,
            &[
                Trace { x: &x, y: &yb, rgb: BASELINE, width: 1.5, label: "baseline" },
                Trace { x: &x, y: &ya, rgb: EXTENDED, width: 1.5, label: "extended" },
            ],
            &format!("Residual amplitude {per}, held-out data: {before_after}"),
        )?;
    }
    Ok(())
}

/// Every effect of the catalogue gets a verdict: what the findings do not name is listed here.
fn verdicts_table(out: &mut String, report: &Report) {
    let rest: Vec<&ident::Considered> =
        report.motors.iter().flat_map(|a| &a.considered).filter(|c| c.verdict != ident::Verdict::Named).collect();
    if !rest.is_empty() {
        let _ = writeln!(
            out,
            "<h2>Undecided and not seen</h2><p>Every other effect of the catalogue: undecided where these runs can \
             neither confirm nor rule it out (with the experiment that would decide it), not seen where a test rules \
             it out.</p><table><tr><th>motor</th><th>effect</th><th>verdict</th><th>why</th><th>to decide</th></tr>"
        );
        for c in rest {
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                c.motor + 1,
                c.effect,
                c.verdict.name(),
                escape(&c.reason),
                escape(c.suggestion.as_deref().unwrap_or(""))
            );
        }
        let _ = writeln!(out, "</table>");
    }
}

/// Writes `dir/index.html` and its PNGs; returns the page's path.
pub fn write(report: &Report, dir: &Path) -> Result<PathBuf, AnalysisError> {
    std::fs::create_dir_all(dir).map_err(|source| AnalysisError::Write { path: dir.to_owned(), source })?;
    let mut out = String::from(
        "<!doctype html><html><head><meta charset=utf-8><title>TurtleBot analysis</title><style>\
         body{font-family:sans-serif;max-width:960px;margin:2em auto;color:#222}\
         table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 8px;vertical-align:top}\
         .sw{display:inline-block;width:12px;height:12px;margin:0 4px 0 10px}figure{margin:1em 0}\
         </style></head><body><h1>Why the simulation disagrees with the robot</h1>\n",
    );
    let _ = writeln!(
        out,
        "<p>{} run(s); every fit figure is {} validation.</p><ul>",
        report.runs.len(),
        report.validation()
    );
    for r in &report.runs {
        let lp = if r.closed_loop() { "closed loop" } else { "open loop" };
        let _ = writeln!(out, "<li>{}: {} samples, {:.1} s, {lp}</li>", escape(&r.name), r.t_s.len(), r.duration_s());
    }
    let _ = writeln!(
        out,
        "</ul><h2>Findings</h2><p>Parameters with their 95 % intervals (jackknife over held-out runs).</p>\
         <table><tr><th>motor</th><th>effect</th><th>parameters</th><th>evidence</th><th>fit before</th><th>fit after</th></tr>"
    );
    for a in &report.motors {
        for f in &a.findings {
            let why = f
                .statistic
                .map_or(String::new(), |s| format!("<br><small>{}</small>", escape(&super::statistic_text(&s))));
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}{why}</td><td>{}</td><td>{}</td></tr>",
                a.motor + 1,
                f.effect,
                escape(&super::parameters_text(f).join("<br>")).replace("&lt;br&gt;", "<br>"),
                escape(&f.evidence),
                super::percent(f.fit_before_percent),
                super::percent(f.fit_after_percent)
            );
        }
    }
    let _ = writeln!(out, "</table>");
    verdicts_table(&mut out, report);
    for a in &report.motors {
        motor_section(&mut out, dir, report, a)?;
    }
    // Where the runs move the voltage, what they say frequency by frequency.
    let frfs = super::bode::measure(report, |_| true, BODE_SEGMENT);
    if !frfs.is_empty() {
        super::bode::section(&mut out, dir, &frfs)?;
    }
    if let Some((_, text)) = super::comparison(&report.motors) {
        let _ = writeln!(out, "<h2>Left and right</h2><p>{}</p>", escape(&text));
    }
    out.push_str("</body></html>\n");
    let page = dir.join("index.html");
    std::fs::write(&page, out).map_err(|source| AnalysisError::Write { path: page.clone(), source })?;
    Ok(page)
}
