//! Axes every plot of the window shares: ticks of 1, 2 or 5 × 10ⁿ chosen for the plot's size
//! (at least four labelled on a short plot), labels with as many decimals as the step needs
//! (a 0.5 step reads 3.5, 4.0, 4.5, not 4, 4, 5), never "−0", and a name with its unit on
//! each axis.
//!
//! egui_plot's own formatter takes its decimals from `round(−log10 step)`, which is 0 for a
//! step of 0.5, and its default spacer steps by powers of ten, so a short plot labelled only
//! its "0" line and a 10 s time axis at 1024 px had one labelled tick.

use std::cell::Cell;
use std::rc::Rc;

use egui_plot::{AxisHints, GridInput, GridMark, HoverPosition, Plot};

/// Most labelled ticks wanted on an axis; fewer on a small plot.
const MOST_LABELS: f64 = 8.0;
/// Least room between two labels: a line of text on the y axis, a label's width on x.
const Y_LABEL_PX: f64 = 18.0;
const X_LABEL_PX: f64 = 40.0;
/// The y axis's least width, so the plots side by side line up whatever their labels.
const Y_AXIS_MIN_PX: f32 = 44.0;
/// egui_plot's default `grid_spacing.min`, which scales `GridInput::base_step_size`.
const GRID_MIN_PX: f64 = 8.0;

/// The grid's `[minor, labelled, coarse]` steps over `span` drawn across `pixels`: the
/// smallest 1, 2 or 5 × 10ⁿ that gives at most [`MOST_LABELS`] labels and keeps them
/// `label_px` apart.
pub fn tick_steps(span: f64, pixels: f64, label_px: f64) -> [f64; 3] {
    if !span.is_finite() || span <= 0.0 {
        return [0.1, 1.0, 10.0];
    }
    let by_room = if pixels.is_finite() && pixels > 0.0 { span * label_px / pixels } else { 0.0 };
    let raw = (span / MOST_LABELS).max(by_room);
    let p = 10f64.powf(raw.log10().floor());
    let major = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * p).find(|s| *s >= raw * (1.0 - 1e-9)).unwrap_or(10.0 * p);
    [major / 5.0, major, major * 5.0]
}

/// Decimals that write every multiple of `step` exactly (0.5 → 1, 0.25 → 2, 2 → 0), at most 6.
pub fn decimals_for(step: f64) -> usize {
    if !step.is_finite() || step <= 0.0 {
        return 0;
    }
    (0..=6)
        .find(|&d| {
            let scaled = step * 10f64.powi(d);
            (scaled - scaled.round()).abs() <= 1e-6 * scaled.max(1.0)
        })
        .unwrap_or(6) as usize
}

/// A tick's label: `value` with the decimals of `step`, and "0" rather than "−0".
pub fn tick_label(value: f64, step: f64) -> String {
    let d = decimals_for(step);
    let text = format!("{value:.d$}");
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') { text[1..].to_owned() } else { text }
}

/// `plot` with the window's axes: `x_name` and `y_name` (each with its unit), the ticks of
/// [`tick_steps`] for the plot's size, and labels by [`tick_label`] on the labelled step's
/// lines only, all with its decimals.
pub fn with_axes<'a>(plot: Plot<'a>, x_name: &str, y_name: &str) -> Plot<'a> {
    // The spacer decides the labelled step for the plot's size; the formatter (called after
    // it, each frame) labels those lines and the coarser ones, and leaves the fine grid lines
    // unlabelled — egui_plot would label any line with room for text, so a tall plot read
    // 0.0, 0.04, 0.08 … 0.2 with mixed decimals.
    let labelled = [Rc::new(Cell::new(f64::NAN)), Rc::new(Cell::new(f64::NAN))];
    let spacer = |label_px: f64, labelled: Rc<Cell<f64>>| {
        egui_plot::uniform_grid_spacer(move |g: GridInput| {
            let span = g.bounds.1 - g.bounds.0;
            let pixels = if g.base_step_size > 0.0 { span / g.base_step_size * GRID_MIN_PX } else { f64::NAN };
            let steps = tick_steps(span, pixels, label_px);
            labelled.set(steps[1]);
            steps
        })
    };
    let formatter = |labelled: Rc<Cell<f64>>| {
        move |mark: GridMark, range: &std::ops::RangeInclusive<f64>| {
            let step = labelled.get();
            let step = if step.is_finite() { step } else { tick_steps(range.end() - range.start(), f64::NAN, 0.0)[1] };
            if mark.step_size < step * (1.0 - 1e-9) { String::new() } else { tick_label(mark.value, step) }
        }
    };
    let x = AxisHints::new_x()
        .label(x_name)
        .formatter(formatter(labelled[0].clone()))
        .label_spacing(X_LABEL_PX as f32..=X_LABEL_PX as f32 + 16.0);
    let y = AxisHints::new_y()
        .label(y_name)
        .formatter(formatter(labelled[1].clone()))
        .min_thickness(Y_AXIS_MIN_PX)
        .label_spacing(Y_LABEL_PX as f32..=Y_LABEL_PX as f32 + 6.0);
    plot.custom_x_axes(vec![x])
        .custom_y_axes(vec![y])
        .x_grid_spacer(spacer(X_LABEL_PX, labelled[0].clone()))
        .y_grid_spacer(spacer(Y_LABEL_PX, labelled[1].clone()))
}

/// The label of a tick at `log10_hz` on a logarithmic frequency axis: `0.1`, `0.2`, `1`, `10`.
pub fn log_tick_label(log10_hz: f64) -> String {
    let hz = 10f64.powf(log10_hz);
    let decimals = (-log10_hz.floor()).max(0.0) as usize;
    format!("{hz:.decimals$}")
}

/// The marks of a logarithmic axis over `[lo, hi]` (in log10 units): each decade's 1…9, the
/// decades and their 2 and 5 labelled (step sizes 1 and 0.5), the rest fine grid (0.1).
pub fn log_marks(lo: f64, hi: f64) -> Vec<GridMark> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || hi - lo > 12.0 {
        return Vec::new();
    }
    let mut marks = Vec::new();
    for decade in (lo.floor() as i32)..=(hi.ceil() as i32) {
        for k in 1..=9 {
            let value = f64::from(decade) + f64::from(k).log10();
            if value < lo || value > hi {
                continue;
            }
            let step_size = match k {
                1 => 1.0,
                2 | 5 => 0.5,
                _ => 0.1,
            };
            marks.push(GridMark { value, step_size });
        }
    }
    marks
}

/// `plot` with a logarithmic x axis of frequency (the data's x is log10 of hertz, the labels
/// say hertz: 0.1, 0.2, 0.5, 1, 2 …) named `x_name`, and the window's y axis named `y_name`.
pub fn with_log_hz_axes<'a>(plot: Plot<'a>, x_name: &str, y_name: &str) -> Plot<'a> {
    let x = AxisHints::new_x()
        .label(x_name)
        .formatter(
            |mark: GridMark, _range: &std::ops::RangeInclusive<f64>| {
                if mark.step_size >= 0.5 { log_tick_label(mark.value) } else { String::new() }
            },
        )
        .label_spacing(X_LABEL_PX as f32..=X_LABEL_PX as f32 + 16.0);
    let y_unit = axis_unit(y_name).to_owned();
    with_axes(plot, x_name, y_name)
        .custom_x_axes(vec![x])
        .x_grid_spacer(|g: GridInput| log_marks(g.bounds.0, g.bounds.1))
        .label_formatter(move |pos| hover_text(pos, true, "Hz", &y_unit))
}

/// The unit inside an axis name's brackets: `rad/s` of `amplitude [rad/s]`, `dB re 1 V` of
/// `amplitude [dB re 1 V]`; nothing where there are none.
pub fn axis_unit(name: &str) -> &str {
    name.rsplit_once('[').and_then(|(_, u)| u.strip_suffix(']')).unwrap_or("")
}

/// The hover label: the nearest line's name, then x and y with their units. On a log axis
/// the x is log10 of hertz and is said in hertz.
pub fn hover_text(pos: &HoverPosition<'_>, log_x: bool, x_unit: &str, y_unit: &str) -> Option<String> {
    let (name, p) = match pos {
        HoverPosition::NearDataPoint { plot_name, position, .. } => (*plot_name, position),
        HoverPosition::Elsewhere { position } => ("", position),
    };
    let x = if log_x { 10f64.powf(p.x) } else { p.x };
    let x = if x.abs() >= 10.0 { format!("{x:.1}") } else { format!("{x:.2}") };
    let y = format!("{:.2}", p.y);
    let head = if name.is_empty() { String::new() } else { format!("{name}\n") };
    Some(format!("{head}{x} {x_unit}, {y} {y_unit}").trim_end().to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Bode plot's axis from 0.045 to 10 Hz: decades and their 2 and 5 labelled, in hertz.
    /// Hovering a log-frequency plot says hertz, not log10 of them, with the y axis's unit.
    #[test]
    fn hover_says_hertz_and_units() {
        let near = HoverPosition::NearDataPoint {
            plot_name: "measured",
            position: egui_plot::PlotPoint::new(0.2, -3.214),
            index: 0,
        };
        assert_eq!(
            hover_text(&near, true, "Hz", axis_unit("gain [dB]")).as_deref(),
            Some("measured\n1.58 Hz, -3.21 dB")
        );
        let elsewhere = HoverPosition::Elsewhere { position: egui_plot::PlotPoint::new(1.0, 0.5) };
        assert_eq!(hover_text(&elsewhere, true, "Hz", axis_unit("coherence")).as_deref(), Some("10.0 Hz, 0.50"));
        assert_eq!(axis_unit("amplitude [dB re 1 rad/s]"), "dB re 1 rad/s");
    }

    #[test]
    fn a_log_axis_labels_hertz_at_1_2_5() {
        let marks = log_marks(0.045f64.log10(), 1.0);
        let labelled: Vec<String> =
            marks.iter().filter(|m| m.step_size >= 0.5).map(|m| log_tick_label(m.value)).collect();
        assert_eq!(labelled, ["0.05", "0.1", "0.2", "0.5", "1", "2", "5", "10"]);
        assert_eq!(
            marks.iter().filter(|m| m.step_size < 0.5).count(),
            4 + 6 + 6,
            "0.06…0.09, then 3, 4, 6…9 of a decade"
        );
        assert!(log_marks(1.0, 0.0).is_empty() && log_marks(f64::NAN, 1.0).is_empty());
    }

    /// The axes: a zoomed speed axis around 4 rad/s, start-up around 0, the ceiling.
    #[test]
    fn labels_tell_ticks_apart_and_never_read_minus_zero() {
        for (lo, hi, px) in [(3.0, 5.0, 150.0), (-1.0, 1.0, 120.0), (11.0, 12.5, 150.0), (0.0, 10.0, 600.0)] {
            let [_, step, _] = tick_steps(hi - lo, px, Y_LABEL_PX);
            let first = (lo / step).ceil() as i64;
            let last = (hi / step).floor() as i64;
            let labels: Vec<String> = (first..=last).map(|k| tick_label(k as f64 * step, step)).collect();
            let mut unique = labels.clone();
            unique.dedup();
            assert_eq!(unique, labels, "{lo}..{hi}: repeated labels");
            assert!(labels.len() >= 4, "{lo}..{hi} over {px} px: {labels:?}");
            let minus_zero = |l: &String| l.starts_with('-') && l.parse::<f64>().is_ok_and(|v| v == 0.0);
            assert!(!labels.iter().any(minus_zero), "{labels:?}");
        }
        assert_eq!(tick_label(-1e-17, 0.5), "0.0");
        assert_eq!(tick_label(-0.0, 1.0), "0");
        assert_eq!(tick_label(-0.5, 0.5), "-0.5");
        assert_eq!(tick_label(3.5, 0.5), "3.5");
        assert_eq!(tick_label(4.0, 2.0), "4");
        assert_eq!((decimals_for(0.5), decimals_for(0.25), decimals_for(2.0), decimals_for(0.02)), (1, 2, 0, 2));
    }

    /// A 10 s window: 2 s ticks on a wide plot, and at least four labels where the plot is
    /// narrow (a 1024 px window puts two plots of 270 px side by side); a short plot spaces
    /// its labels wider.
    #[test]
    fn steps_suit_the_plot_size() {
        assert_eq!(tick_steps(10.0, 1000.0, X_LABEL_PX)[1], 2.0);
        let narrow = tick_steps(10.0, 270.0, X_LABEL_PX)[1];
        assert!(10.0 / narrow >= 4.0, "{narrow}");
        assert_eq!(tick_steps(13.0, 400.0, Y_LABEL_PX)[1], 2.0);
        // 110 px tall: 6 V over it takes 1 V steps (labels 18 px apart), not 0.2.
        let short = tick_steps(6.0, 110.0, Y_LABEL_PX)[1];
        assert!(6.0 * Y_LABEL_PX / 110.0 <= short && 6.0 / short >= 4.0, "{short}");
    }
}
