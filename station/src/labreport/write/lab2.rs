//! Lab 2's blocks: the held steps (Tables 2–3, Table 4 for the combined runs) with the
//! tangent and the station's fit, what the tangent misreads, and a figure per run.

use super::{Block, mode_cell, opt};
use crate::labreport::LabReport;

/// One table of held steps (Tables 2–3, or Table 4 for the combined runs).
fn steps_table(rows: &[crate::labreport::StepRow], csv: &'static str) -> Block {
    let rows = rows
        .iter()
        .map(|s| {
            vec![
                s.file.clone(),
                s.motor.to_string(),
                mode_cell(s.drive_mode),
                format!("{:.2}", s.input_v),
                format!("{:.2}", s.omega_rad_s),
                format!("{:.3}", s.mu),
                opt(s.t_s, 3),
                opt(s.tau_s, 3),
                fit_cell(s.fit.as_ref().map(|f| (f.gain, f.intervals.gain)), 1.0, 3),
                fit_cell(s.fit.as_ref().map(|f| (f.time_constant_s, f.intervals.time_constant_s)), 1.0, 3),
                fit_cell(s.fit.as_ref().map(|f| (f.delay_s, f.intervals.delay_s)), 1000.0, 0),
                format!("{:.2}–{:.2}", s.span_s[0], s.span_s[1]),
            ]
        })
        .collect();
    Block::Table {
        csv,
        header: vec![
            "file",
            "motor",
            "driver",
            "u [V]",
            "ω [rad/s]",
            "μ [rad/s/V]",
            "T [s]",
            "τ [s]",
            "fit μ [rad/s/V]",
            "fit T [s]",
            "fit τ [ms]",
            "hold [s]",
        ],
        rows,
    }
}

/// Lab 2: one row per held step (Tables 2–3, and Table 4 for the runs that drove both
/// motors), and what the tangent method misreads.
pub(super) fn open_loop_blocks(r: &LabReport) -> Vec<Block> {
    let mut b = Vec::new();
    if r.steps().next().is_some() {
        b.push(Block::Heading(2, "Open-loop identification (Lab 2)".into()));
        b.push(Block::Para(
            "One row per held voltage step from rest: ω is the mean speed over the hold's last second, μ = ω/u, and \
             T and τ are the lab's tangent method on that run. Beside them, the station fits first order plus delay \
             to the same step, from rest to the end of the hold, with 95 % intervals counted on the residuals' \
             effective samples (they are correlated over tens of ticks)."
                .into(),
        ));
        if !r.per_run.is_empty() {
            b.push(steps_table(&r.per_run, "per_run.csv"));
        }
        if !r.combined.is_empty() {
            b.push(Block::Heading(3, "Combined runs (Table 4)".into()));
            b.push(Block::Para("The runs that drove both motors together, one row per motor.".into()));
            b.push(steps_table(&r.combined, "combined.csv"));
        }
        let notes: Vec<String> =
            r.steps().filter_map(|s| s.note.as_ref().map(|n| format!("{} motor {}: {n}.", s.file, s.motor))).collect();
        if !notes.is_empty() {
            b.push(Block::Para(format!("What the tangent method misreads here: {}", notes.join(" "))));
        }
        if r.steps().any(|s| s.note.as_deref().is_some_and(|n| n.contains(crate::labreport::open_loop::AT_ONCE_NOTE))) {
            b.push(Block::Para(
                "Where the speed moves at once, the tangent reads no delay, and Ziegler–Nichols (the lab's Eq. 2, \
                 Kp = 0.9/μ·T/τ) has no finite answer: a delay read off a plot is the reader's, not the motor's. The \
                 fit's delay interval says what the data allow."
                    .into(),
            ));
        }
        b.extend(figure_blocks(r));
    }
    b
}

/// `value (lo–hi)` of a fitted parameter, scaled (1000: s to ms).
fn fit_cell(p: Option<(f64, [f64; 2])>, scale: f64, digits: usize) -> String {
    p.map_or_else(
        || "—".to_owned(),
        |(v, [lo, hi])| format!("{:.digits$} ({:.digits$}–{:.digits$})", v * scale, lo * scale, hi * scale),
    )
}

/// A figure per run and motor: measured, baseline, extended.
fn figure_blocks(r: &LabReport) -> Vec<Block> {
    if r.figures.is_empty() {
        return Vec::new();
    }
    let mut b = vec![Block::Para(
        "Each run's speed, measured (grey), beside the first-order baseline (orange) and the extended model \
         (blue), both simulated on the run's own voltages. The fit figures are in-sample: each run was among those \
         the models were fitted on; the gap section gives the held-out figures."
            .into(),
    )];
    for f in &r.figures {
        b.push(Block::Figure {
            png: f.png.clone(),
            alt: format!("{} motor {}: measured and simulated speed", f.file, f.motor),
            caption: format!(
                "{}, motor {}: baseline fit {:.1} %, extended fit {:.1} % ({}).",
                f.file, f.motor, f.baseline_fit_percent, f.extended_fit_percent, f.terms
            ),
        });
    }
    b
}
