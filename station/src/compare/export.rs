//! The aligned traces of a comparison, on one time axis relative to the alignment point: what
//! a plot draws and what `--csv` writes (one column per trace, named with its run and unit).

use std::io::Write;

use super::{ComparedRun, Comparison, Input, MAX_RUNS, RUN_RGB};
use crate::export::{Figure, FigureLine, FigurePanel, Table};

/// One run's traces of one motor, on its own samples, `t` relative to its alignment point.
#[derive(Debug, Clone, PartialEq)]
pub struct Aligned {
    pub label: String,
    pub t_rel_s: Vec<f64>,
    /// Aligned at a lap: the distance travelled from the lap's start at each sample, m (the
    /// axis the traces are laid along).
    pub distance_rel_m: Option<Vec<f64>>,
    pub speed_rad_s: Vec<f64>,
    pub reference_rad_s: Vec<f64>,
    pub voltage_v: Vec<f64>,
    /// The model's prediction of the speed, on the same samples, where one was asked for.
    pub predicted_speed_rad_s: Option<Vec<f64>>,
}

/// The runs that have an alignment point, shifted to it.
pub fn aligned(inputs: &[Input], runs: &[ComparedRun], motor: protocol::Wheel) -> Vec<Aligned> {
    aligned_predicted(inputs, runs, motor, &[])
}

/// As [`aligned`], with run `i`'s speed as `models[i]` predicts it (see [`super::predict`]).
pub fn aligned_predicted(
    inputs: &[Input],
    runs: &[ComparedRun],
    motor: protocol::Wheel,
    models: &[Option<super::predict::PredictModel>],
) -> Vec<Aligned> {
    let m = motor.index();
    inputs
        .iter()
        .zip(runs)
        .enumerate()
        .filter_map(|(i, (input, run))| {
            let t0 = run.t0_s?;
            let model = models.get(i).and_then(Option::as_ref);
            let predicted = model.and_then(|p| super::predict::predicted_input(input, m, &p.model).ok());
            let distance_rel_m = run.lap.as_ref().map(|_| {
                let d = super::lap::distance_along(input);
                let k0 = input.t_s.partition_point(|&t| t < t0).min(d.len().saturating_sub(1));
                let d0 = d.get(k0).copied().unwrap_or(0.0);
                d.iter().map(|x| x - d0).collect()
            });
            Some(Aligned {
                label: run.label.clone(),
                t_rel_s: input.t_s.iter().map(|t| t - t0).collect(),
                distance_rel_m,
                speed_rad_s: input.speed_rad_s[m].clone(),
                reference_rad_s: input.reference_rad_s[m].clone(),
                voltage_v: input.voltage_v[m].clone(),
                predicted_speed_rad_s: predicted.map(|p| p.speed_rad_s[m].clone()),
            })
        })
        .collect()
}

impl Aligned {
    /// The axis the run is laid along: the distance from its lap's start, or the time.
    pub fn x(&self) -> &[f64] {
        self.distance_rel_m.as_deref().unwrap_or(&self.t_rel_s)
    }
}

/// The comparison over `span` of its axis, as a figure (each run's speed, reference and
/// prediction; its voltage on a panel below when `voltage`) and a table (each run's samples in
/// the span: its own axis column beside its traces).
pub fn figure(c: &Comparison, traces: &[Aligned], span: (f64, f64), voltage: bool) -> (Figure, Table) {
    let n = c.align.motor;
    let (x_name, x_unit) = if c.align.axis == "distance_m" {
        ("distance from the lap's start [m]", "distance from the lap's start [m]")
    } else {
        ("time from the alignment point [s]", "t from the alignment [s]")
    };
    let mut speed = FigurePanel {
        title: format!("aligned at {} (motor {n})", c.align.spec),
        x_name: x_name.to_owned(),
        y_name: format!("speed m{n} [rad/s]"),
        x_span: Some(span),
        ..FigurePanel::default()
    };
    let mut volts = FigurePanel { title: String::new(), y_name: format!("voltage m{n} [V]"), ..speed.clone() };
    let mut table = Table::default();
    for a in traces {
        let i = c.runs.iter().position(|r| r.label == a.label).unwrap_or(0);
        let rgb = RUN_RGB[i % MAX_RUNS];
        let x = a.x();
        let (lo, hi) = (x.partition_point(|&t| t < span.0), x.partition_point(|&t| t <= span.1));
        let cut = |ys: &[f64]| ys.get(lo..hi.min(ys.len())).unwrap_or_default().to_vec();
        let line =
            |name: String, ys: &[f64], width: f32| FigureLine { name, x: cut(x), y: cut(ys), rgb, width, dots: false };
        speed.lines.push(line(format!("{} speed", a.label), &a.speed_rad_s, 2.0));
        speed.lines.push(line(format!("{} reference", a.label), &a.reference_rad_s, 1.0));
        volts.lines.push(line(format!("{} voltage", a.label), &a.voltage_v, 2.0));
        table.push(format!("{} {x_unit}", a.label), cut(x));
        table.push(format!("{} speed m{n} [rad/s]", a.label), cut(&a.speed_rad_s));
        table.push(format!("{} reference m{n} [rad/s]", a.label), cut(&a.reference_rad_s));
        table.push(format!("{} voltage m{n} [V]", a.label), cut(&a.voltage_v));
        if let Some(p) = &a.predicted_speed_rad_s {
            speed.lines.push(line(format!("{} predicted", a.label), p, 1.0));
            table.push(format!("{} predicted speed m{n} [rad/s]", a.label), cut(p));
        }
    }
    let panels = if voltage { vec![speed, volts] } else { vec![speed] };
    (Figure { panels, cols: 1 }, table)
}

/// The span a comparison is first shown over: every run's, but no more than 5 before the
/// alignment point and 15 after it (s, or m on a lap's distance).
pub fn first_view(spans: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
    let (lo, hi) = spans.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (lo, hi)| (a.min(lo), b.max(hi)));
    if lo < hi { (lo.max(-5.0), hi.min(15.0)) } else { (-1.0, 5.0) }
}

/// The value of `xs` at the sample of `t` nearest `at`, if one lies within `half_dt`.
fn at(t: &[f64], xs: &[f64], at: f64, half_dt: f64) -> Option<f64> {
    let k = t.partition_point(|&x| x < at);
    let near = [k.checked_sub(1), Some(k)]
        .into_iter()
        .flatten()
        .filter(|&i| i < t.len() && i < xs.len())
        .min_by(|&a, &b| (t[a] - at).abs().total_cmp(&(t[b] - at).abs()))?;
    ((t[near] - at).abs() <= half_dt && xs[near].is_finite()).then_some(xs[near])
}

/// The grid step of a CSV laid along the distance from a lap's start, m (a few samples' travel
/// at the lab's 0.2 m/s).
pub const DISTANCE_STEP_M: f64 = 0.01;

/// Writes the aligned traces as CSV: `t_rel_s` (`d_rel_m` for runs aligned at a lap, on a grid of
/// [`DISTANCE_STEP_M`]), then per run `A speed m1 [rad/s]`,
/// `A reference m1 [rad/s]`, `A voltage m1 [V]` (and `A predicted speed m1 [rad/s]` for a run
/// with a prediction), on a grid of `dt_s` over every run's span; a cell is empty where the run
/// has no sample within half a tick.
pub fn write_csv(out: &mut impl Write, traces: &[Aligned], motor: protocol::Wheel, dt_s: f64) -> std::io::Result<()> {
    let n = motor.number();
    let by_distance = traces.iter().any(|a| a.distance_rel_m.is_some());
    let x = |a: &'_ Aligned| -> Vec<f64> {
        if by_distance { a.distance_rel_m.clone().unwrap_or_default() } else { a.t_rel_s.clone() }
    };
    let xs: Vec<Vec<f64>> = traces.iter().map(x).collect();
    let dt_s = if by_distance { DISTANCE_STEP_M } else { dt_s };
    let mut header = vec![if by_distance { "d_rel_m" } else { "t_rel_s" }.to_owned()];
    for a in traces {
        header.push(format!("{} speed m{n} [rad/s]", a.label));
        header.push(format!("{} reference m{n} [rad/s]", a.label));
        header.push(format!("{} voltage m{n} [V]", a.label));
        if a.predicted_speed_rad_s.is_some() {
            header.push(format!("{} predicted speed m{n} [rad/s]", a.label));
        }
    }
    writeln!(out, "{}", header.join(","))?;
    let lo = xs.iter().filter_map(|x| x.first().copied()).fold(f64::INFINITY, f64::min);
    let hi = xs.iter().filter_map(|x| x.last().copied()).fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite() && dt_s > 0.0) {
        return Ok(());
    }
    // Grid points on multiples of dt from the alignment point, so t = 0 is a row.
    let (first, last) = ((lo / dt_s).floor() as i64, (hi / dt_s).ceil() as i64);
    let cell = |x: Option<f64>| x.map_or_else(String::new, |v| format!("{v}"));
    for i in first..=last {
        let t = i as f64 * dt_s;
        let mut row = vec![format!("{t:.4}")];
        for (a, x) in traces.iter().zip(&xs) {
            for ys in [&a.speed_rad_s, &a.reference_rad_s, &a.voltage_v].into_iter().chain(&a.predicted_speed_rad_s) {
                row.push(cell(at(x, ys, t, dt_s / 2.0)));
            }
        }
        writeln!(out, "{}", row.join(","))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_takes_the_nearest_sample_within_half_a_tick() {
        let t = [0.0, 0.01, 0.02];
        let x = [1.0, 2.0, 3.0];
        assert_eq!(at(&t, &x, 0.012, 0.005), Some(2.0));
        assert_eq!(at(&t, &x, 0.035, 0.005), None);
        assert_eq!(at(&t, &x, -0.004, 0.005), Some(1.0));
    }
}
