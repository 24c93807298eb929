//! What the measurement alone allows a parameter: the noise at a vibration's frequency puts a
//! floor under its amplitude's standard error, the voltage steps that probe a threshold one
//! under a breakaway's. A jackknife over four folds has three degrees of freedom and comes out
//! narrower than that now and then; an interval is never narrower than these floors allow.

use alloc::vec::Vec;

use super::fit::{Data, Term};
use super::sim::{self, MotorModel};
use super::stats;

/// The standard error the residual noise alone puts on the amplitude of a vibration (a ripple
/// at a fixed frequency `f`): `√(2·S(ω)/Σ fade²)`, with `S(ω)` the residuals' spectral density
/// at `ω = 2π·f·dt` — the long-run variance a sine regressor sees, so a wandering load counts
/// only as far as it reaches that frequency. `None` for other terms: a wheel-locked ripple's
/// frequency in time moves with the speed.
pub fn amplitude_se(t: Term, m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    let r = match t {
        Term::TimeRipple => m.disturbance.as_ref()?,
        _ => return None,
    };
    amplitude_se_of(r, m, data)
}

/// The standard error the measurement alone puts on a term's main parameter: a vibration's
/// amplitude ([`amplitude_se`]), a wheel-locked ripple's ([`wheel_ripple_se`]: two runs'
/// jackknife had put the lab's ±0.30 rad/s at 0.302–0.304) or a breakaway voltage
/// ([`breakaway_se`]); `None` for others.
pub fn floor_se(t: Term, m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    match t {
        Term::TimeRipple => amplitude_se(t, m, data),
        Term::SpeedRipple => wheel_ripple_se(m, data),
        Term::DeadZone => breakaway_se(m, data),
        _ => None,
    }
}

/// A breakaway voltage is only located as finely as the voltage moves near it: the median
/// change between samples within the threshold's band (a ramp's increment, a staircase's
/// step), spread uniformly, `step/√12`. However well the model fits, a threshold probed in
/// 0.25 V steps is not known to 0.001 V.
pub fn breakaway_se(m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    let th = m.breakaway_v;
    let band = (0.5 * th).max(0.3);
    let mut steps: Vec<f64> = data
        .iter()
        .flat_map(|(s, seg)| {
            let v = &s.voltage_v;
            (seg.start + 1..seg.end.min(v.len())).filter_map(move |k| {
                let (a, b) = (libm::fabs(v[k - 1]), libm::fabs(v[k]));
                (libm::fabs(b - th) <= band && a != b).then(|| libm::fabs(b - a))
            })
        })
        .collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    Some(steps[steps.len() / 2] / libm::sqrt(12.0))
}

fn amplitude_se_of(r: &sim::Ripple, m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    let dt_s = data.first()?.0.dt_s;
    let mut scratch = Vec::new();
    let res: Vec<Vec<f64>> = data.iter().map(|(s, seg)| sim::residual(m, s, *seg, false, &mut scratch)).collect();
    let fade2: f64 =
        data.iter().flat_map(|(s, seg)| s.fade[seg.start..seg.end.min(s.len())].iter().map(|f| f * f)).sum();
    if fade2 <= 0.0 {
        return None;
    }
    let density = stats::spectral_density_at(&res, core::f64::consts::TAU * r.order * dt_s, 100);
    Some(libm::sqrt(2.0 * density / fade2))
}

/// The standard error the residual noise puts on a wheel-locked ripple's shared amplitude.
/// Its frequency in time is the run's own (`order · |ω̄| / 2π`), so each run's residual is
/// read at its own frequency, `var_run = 2·S_run(ω_run)/Σ fade²`, and the runs combine as
/// independent estimates of one amplitude (inverse-variance). A ripple well above this is
/// seen by averaging over many revolutions even where it is smaller than one encoder step.
pub fn wheel_ripple_se(m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    let r = m.ripple.as_ref()?;
    let mut scratch = Vec::new();
    let mut information = 0.0;
    for (s, seg) in data {
        let end = seg.end.min(s.len());
        if end <= seg.start + 20 {
            continue;
        }
        let fade2: f64 = s.fade[seg.start..end].iter().map(|f| f * f).sum();
        let Some(mean_speed) = super::fit::mean_moving_speed_rad_s(s, *seg) else { continue };
        if fade2 <= 0.0 {
            continue;
        }
        let res = sim::residual(m, s, *seg, false, &mut scratch);
        let omega = r.order * mean_speed * s.dt_s;
        let density = stats::spectral_density_at(&[res], omega, 100);
        if density > 0.0 {
            information += fade2 / (2.0 * density);
        }
    }
    (information > 0.0).then(|| libm::sqrt(1.0 / information))
}
