//! Tuned gains written into the firmware: a C header a student includes in `main.c` instead of
//! copying numbers by hand. It holds each motor's kp and ki as `#define`s, the back-calculation
//! gain the firmware derives from them, and the anti-windup switch. Comments say where they
//! came from: the model, the predicted step and margins, and the measured step where
//! `tune --verify` measured one. `_Static_assert`s keep them inside the firmware's limits, so
//! a header edited out of range does not compile.

use std::fmt::Write as _;

use protocol::Limits;

use crate::analysis::steps::StepMetrics;
use crate::recorded::Margins;

/// One motor's gains and what is known of them.
#[derive(Debug, Clone)]
pub struct HeaderMotor {
    pub motor: protocol::Wheel,
    /// Which design they are (`proposed`, `simc`, …).
    pub design: String,
    pub kp: f64,
    pub ki: f64,
    /// The model they were designed on, in words.
    pub model: String,
    /// The predicted step and which one (from → to rad/s).
    pub predicted: Option<StepMetrics>,
    /// On the sampled loop, the linear region.
    pub margins: Option<Margins>,
    /// The step measured on the robot with them, and the recording it is in.
    pub measured: Option<(StepMetrics, String)>,
}

/// What the header says about where it came from.
#[derive(Debug, Clone)]
pub struct HeaderSource {
    /// The station's command line.
    pub command: String,
    /// The recordings the model was fitted on.
    pub files: Vec<String>,
    pub anti_windup: bool,
}

/// A motor's gains as designed on its analysis: the prediction on the extended model for
/// `target`, the margins on the fitted first-order model's sampled loop.
pub fn header_motor(
    a: &ident::MotorAnalysis,
    design: &str,
    (kp, ki): (f64, f64),
    target: &crate::analysis::tune::Target,
) -> HeaderMotor {
    let terms = a.term_labels();
    HeaderMotor {
        motor: crate::analysis::tune::wheel_of(a.motor),
        design: design.to_owned(),
        kp,
        ki,
        model: format!(
            "the extended model ({})",
            if terms.is_empty() { "first order".into() } else { terms.join(", ") }
        ),
        predicted: crate::analysis::tune::predict(&a.extended, kp, ki, target),
        margins: Some(crate::analysis::margins::fitted(a, kp, ki).nominal),
        measured: None,
    }
}

/// The firmware's back-calculation gain for `kp`, `ki`: `sqrt(kp/ki)` (see `model::Pi`).
pub fn anti_windup_gain(kp: f64, ki: f64) -> f64 {
    if ki > 0.0 { (kp / ki).sqrt() } else { 0.0 }
}

fn step_text(m: &StepMetrics) -> String {
    let f = |x: Option<f64>, unit: &str| x.map_or_else(|| "none".to_owned(), |v| format!("{v:.2}{unit}"));
    format!(
        "step {:.1} -> {:.1} rad/s: overshoot {}, settling {}, IAE {:.2}",
        m.from_rad_s,
        m.to_rad_s,
        f(m.overshoot_percent, " %"),
        if m.settled { f(m.settling_s, " s") } else { "never".into() },
        m.iae
    )
}

fn margins_text(m: &Margins) -> String {
    let f = |x: Option<f64>, unit: &str, scale: f64| {
        x.map_or_else(|| "none".to_owned(), |v| format!("{:.1}{unit}", v * scale))
    };
    format!(
        "phase {}, gain {}, delay {} (the sampled loop, in its linear region)",
        f(m.phase_margin_deg, " deg", 1.0),
        f(m.gain_margin_db, " dB", 1.0),
        f(m.delay_margin_s, " ms", 1000.0)
    )
}

/// A float as C reads it back to the same `f32`: nine significant digits, an `f` suffix.
fn c_float(x: f64) -> String {
    let s = format!("{:.9e}", x as f32);
    format!("{s}f")
}

/// `/*` and `*/` cannot end a comment early: a file name or model text holding them is defused.
fn comment_safe(s: &str) -> String {
    s.replace("*/", "* /").replace("/*", "/ *")
}

/// The header, for the motors given.
pub fn c_header(motors: &[HeaderMotor], source: &HeaderSource) -> String {
    let limits = Limits::FIRMWARE;
    let mut h = String::new();
    let _ = writeln!(h, "/* Gains tuned by groundstation {}.", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(h, " * Command: {}", comment_safe(&source.command));
    let _ = writeln!(h, " * Model fitted on: {}", comment_safe(&source.files.join(", ")));
    for m in motors {
        let _ = writeln!(h, " *");
        let _ = writeln!(
            h,
            " * {}: kp {:.4}, ki {:.4} (design: {}).",
            m.motor.label(),
            m.kp,
            m.ki,
            comment_safe(&m.design)
        );
        let _ = writeln!(h, " *   designed on {}", comment_safe(&m.model));
        if let Some(p) = &m.predicted {
            let _ = writeln!(h, " *   predicted {}", step_text(p));
        }
        if let Some(g) = &m.margins {
            let _ = writeln!(h, " *   margins: {}", margins_text(g));
        }
        match &m.measured {
            Some((s, file)) => {
                let _ = writeln!(h, " *   measured on the robot ({}): {}", comment_safe(file), step_text(s));
            }
            None => {
                let _ = writeln!(h, " *   not measured on the robot (groundstation tune --verify measures it)");
            }
        }
    }
    let _ = writeln!(h, " */");
    h.push_str("#ifndef GROUNDSTATION_TUNED_GAINS_H\n#define GROUNDSTATION_TUNED_GAINS_H\n\n");
    for m in motors {
        let n = m.motor.number();
        let _ = writeln!(h, "#define TUNED_KP_M{n} {}", c_float(m.kp));
        let _ = writeln!(h, "#define TUNED_KI_M{n} {}", c_float(m.ki));
        let _ = writeln!(
            h,
            "/* The back-calculation gain the firmware derives, sqrt(kp/ki): for a PI of your own. */\n#define TUNED_KAW_M{n} {}",
            c_float(anti_windup_gain(m.kp, m.ki))
        );
    }
    let _ = writeln!(h, "#define TUNED_ANTI_WINDUP {}\n", u8::from(source.anti_windup));
    let _ = writeln!(
        h,
        "/* The firmware refuses gains outside these; so does the compiler (gcc and clang take float\n * comparisons here; with -pedantic-errors, define TUNED_NO_STATIC_ASSERT). */\n#ifndef TUNED_NO_STATIC_ASSERT"
    );
    for m in motors {
        let n = m.motor.number();
        for (name, (lo, hi)) in [("KP", limits.kp), ("KI", limits.ki)] {
            let _ = writeln!(
                h,
                "_Static_assert(TUNED_{name}_M{n} >= {} && TUNED_{name}_M{n} <= {}, \"{} {} outside the firmware's \
                 {lo}-{hi}\");",
                c_float(f64::from(lo)),
                c_float(f64::from(hi)),
                m.motor.label(),
                name.to_ascii_lowercase(),
            );
        }
    }
    h.push_str("#endif\n\n#endif\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_float_is_written_so_that_c_reads_the_same_f32_back() {
        for x in [3.98f64, 0.54, 26.94, 1.0 / 3.0, 50.0] {
            let s = c_float(x);
            let back: f32 = s.trim_end_matches('f').parse().unwrap();
            assert_eq!(back, x as f32, "{s}");
        }
    }

    #[test]
    fn a_comment_cannot_be_closed_by_a_file_name() {
        let clean = HeaderSource { command: "tune evil.mcap".into(), files: vec!["ab".into()], anti_windup: true };
        let src = HeaderSource { command: "tune */evil.mcap".into(), files: vec!["a*/b".into()], anti_windup: true };
        let closers = |h: &str| h.matches("*/").count();
        assert_eq!(closers(&c_header(&[], &src)), closers(&c_header(&[], &clean)));
    }
}
