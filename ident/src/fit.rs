//! Fitting models on simulation error: a coarse grid for the baseline's delay and time
//! constant, then Nelder–Mead on every continuous parameter. Ripple coefficients are linear
//! and projected out inside the objective (variable projection), so the search never sees them.

use alloc::vec::Vec;

use model::Effect;

use super::sim::{
    MotorModel, Ripple, Segment, Series, fit_ripple, fit_ripple_normal, residual, simulate_core, simulate_core_from,
};

/// A model term the selection can add to the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Term {
    DeadZone,
    Saturation,
    SpeedRipple,
    SecondPole,
    GainDrift,
    DirectionAsymmetry,
    /// A ripple at a fixed time frequency: the look-alike of `SpeedRipple`, outside the catalogue.
    TimeRipple,
}

impl Term {
    pub const ALL: [Term; 7] = [
        Term::DeadZone,
        Term::Saturation,
        Term::SpeedRipple,
        Term::SecondPole,
        Term::GainDrift,
        Term::DirectionAsymmetry,
        Term::TimeRipple,
    ];

    /// The catalogue effect this term models; `None` for the look-alike outside it.
    pub fn effect(self) -> Option<Effect> {
        Some(match self {
            Term::DeadZone => Effect::DeadZone,
            Term::Saturation => Effect::Saturation,
            Term::SpeedRipple => Effect::SpeedRipple,
            Term::SecondPole => Effect::SecondPole,
            Term::GainDrift => Effect::GainDrift,
            Term::DirectionAsymmetry => Effect::DirectionAsymmetry,
            Term::TimeRipple => return None,
        })
    }

    /// The name reports use: the effect's own name (one vocabulary with the simulator's
    /// `--effects`), or `periodic_disturbance` for the look-alike.
    pub fn name(self) -> &'static str {
        self.effect().map_or("periodic_disturbance", Effect::name)
    }
}

/// Parts of some runs to fit on (or score on): `(run index, segment)`.
pub type Data<'a> = [(&'a Series, Segment)];

/// Sum of squared simulation errors and the number of samples.
pub fn sse(m: &MotorModel, data: &Data<'_>, scratch: &mut Vec<f64>) -> (f64, usize) {
    let mut total = 0.0;
    let mut n = 0;
    for (s, seg) in data {
        let r = residual(m, s, *seg, false, scratch);
        total += r.iter().map(|e| e * e).sum::<f64>();
        n += r.len();
    }
    (total, n)
}

/// Which parameters a term set frees, as a vector Nelder–Mead can move (logs for the positive
/// ones, so steps are relative and signs cannot flip).
fn to_vector(m: &MotorModel, terms: &[Term], fit_delay: bool) -> Vec<f64> {
    let mut x = alloc::vec![libm::log(m.gain_rad_s_per_v.max(1e-6)), libm::log(m.time_constant_s.max(1e-3))];
    if fit_delay {
        x.push(m.delay_s * 10.0);
    }
    for t in terms {
        match t {
            Term::DeadZone => x.push(m.breakaway_v),
            Term::Saturation => {
                x.push(libm::log(m.max_speed_rad_s));
                x.push(libm::log(m.ceiling_sharpness));
            }
            Term::SecondPole => x.push(libm::log(m.second_pole_s.max(1e-3))),
            Term::GainDrift => x.push(m.gain_drift_percent_per_min / 10.0),
            Term::DirectionAsymmetry => x.push(libm::log(m.reverse_gain_ratio)),
            // A vibration's frequency is refined with everything else (its phase and amplitude
            // are projected out), so each fold's refit says how well the runs know it.
            Term::TimeRipple => x.push(libm::log(m.disturbance.as_ref().map_or(1.0, |r| r.order))),
            Term::SpeedRipple => {}
        }
    }
    x
}

/// The model a vector stands for; `None` outside the plausible region.
fn from_vector(base: &MotorModel, terms: &[Term], fit_delay: bool, x: &[f64]) -> Option<MotorModel> {
    let mut m = base.clone();
    let mut it = x.iter().copied();
    m.gain_rad_s_per_v = libm::exp(it.next()?);
    m.time_constant_s = libm::exp(it.next()?);
    if fit_delay {
        m.delay_s = it.next()? / 10.0;
    }
    for t in terms {
        match t {
            Term::DeadZone => m.breakaway_v = it.next()?,
            Term::Saturation => {
                m.max_speed_rad_s = libm::exp(it.next()?);
                m.ceiling_sharpness = libm::exp(it.next()?);
            }
            Term::SecondPole => m.second_pole_s = libm::exp(it.next()?),
            Term::GainDrift => m.gain_drift_percent_per_min = it.next()? * 10.0,
            Term::DirectionAsymmetry => m.reverse_gain_ratio = libm::exp(it.next()?),
            Term::TimeRipple => {
                let f = libm::exp(it.next()?);
                if !(0.2..=20.0).contains(&f) {
                    return None;
                }
                if let Some(r) = m.disturbance.as_mut() {
                    r.order = f;
                }
            }
            Term::SpeedRipple => {}
        }
    }
    let plausible = (0.01..=10.0).contains(&m.time_constant_s)
        && (0.0..=0.5).contains(&m.delay_s)
        && (1e-3..=1e3).contains(&m.gain_rad_s_per_v)
        && (0.0..=6.0).contains(&m.breakaway_v)
        && (0.0..=1.0).contains(&m.friction_braking)
        && (m.max_speed_rad_s.is_infinite() || (0.5..=1e4).contains(&m.max_speed_rad_s))
        && (1.5..=40.0).contains(&m.ceiling_sharpness)
        && m.second_pole_s <= 3.0
        && m.gain_drift_percent_per_min.abs() <= 100.0
        && (0.1..=10.0).contains(&m.reverse_gain_ratio);
    plausible.then_some(m)
}

/// Minimises `f` from `x0` (steps `step` per coordinate) for at most `max_evals` evaluations.
pub fn nelder_mead(f: &mut dyn FnMut(&[f64]) -> f64, x0: &[f64], step: &[f64], max_evals: usize) -> (Vec<f64>, f64) {
    let n = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((x0.to_vec(), f(x0)));
    for i in 0..n {
        let mut x = x0.to_vec();
        x[i] += step[i];
        let v = f(&x);
        simplex.push((x, v));
    }
    let mut evals = n + 1;
    while evals < max_evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let best = simplex[0].1;
        let worst = simplex[n].1;
        if (worst - best).abs() <= 1e-10 * (best.abs() + 1e-12) {
            break;
        }
        let centroid: Vec<f64> = (0..n).map(|j| simplex[..n].iter().map(|p| p.0[j]).sum::<f64>() / n as f64).collect();
        let along =
            |t: f64| -> Vec<f64> { (0..n).map(|j| centroid[j] + t * (simplex[n].0[j] - centroid[j])).collect() };
        let xr = along(-1.0);
        let fr = f(&xr);
        evals += 1;
        if fr < simplex[0].1 {
            let xe = along(-2.0);
            let fe = f(&xe);
            evals += 1;
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let (xc, fc) = if fr < simplex[n].1 {
                let x = along(-0.5);
                let v = f(&x);
                (x, v)
            } else {
                let x = along(0.5);
                let v = f(&x);
                (x, v)
            };
            evals += 1;
            if fc < simplex[n].1.min(fr) {
                simplex[n] = (xc, fc);
            } else {
                // Shrink towards the best.
                let x_best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    for (x, b) in p.0.iter_mut().zip(&x_best) {
                        *x = b + 0.5 * (*x - b);
                    }
                    p.1 = f(&p.0);
                }
                evals += n;
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, v) = simplex.swap_remove(0);
    (x, v)
}

/// Fits the continuous parameters of `terms` (and the core's) from `init` on `data`.
pub fn fit(init: &MotorModel, terms: &[Term], data: &Data<'_>, max_evals: usize) -> MotorModel {
    fit_near(init, terms, data, max_evals, 1.0)
}

/// [`fit`] with the first simplex scaled by `step_scale`: a refit that starts next to its
/// optimum (a fold without one run of many) converges with small steps, where large ones
/// would spend the budget finding the way back — and a refit that stops near its start makes
/// every fold agree and every jackknife interval too narrow.
pub fn fit_near(init: &MotorModel, terms: &[Term], data: &Data<'_>, max_evals: usize, step_scale: f64) -> MotorModel {
    let fit_delay = true;
    let x0 = to_vector(init, terms, fit_delay);
    let step: Vec<f64> = to_vector_steps(terms, fit_delay).iter().map(|s| s * step_scale).collect();
    let mut scratch = Vec::new();
    let mut objective = |x: &[f64]| match from_vector(init, terms, fit_delay, x) {
        Some(m) => sse(&m, data, &mut scratch).0,
        None => f64::INFINITY,
    };
    // A restart from the first result with a fresh simplex: Nelder–Mead can stall on a
    // collapsed simplex, and a stalled fit would make any extra term look like an improvement.
    let (x, _) = nelder_mead(&mut objective, &x0, &step, max_evals * 2 / 3);
    let small: Vec<f64> = step.iter().map(|s| s * 0.2).collect();
    let (x, _) = nelder_mead(&mut objective, &x, &small, max_evals / 3);
    let mut m = from_vector(init, terms, fit_delay, &x).unwrap_or_else(|| init.clone());
    set_ripple_amplitudes(&mut m, data);
    m
}

fn to_vector_steps(terms: &[Term], fit_delay: bool) -> Vec<f64> {
    let mut s = alloc::vec![0.1, 0.1];
    if fit_delay {
        s.push(0.1);
    }
    for t in terms {
        match t {
            Term::DeadZone => s.push(0.2),
            Term::Saturation => {
                s.push(0.1);
                s.push(0.3);
            }
            Term::SecondPole => s.push(0.7),
            Term::GainDrift => s.push(0.1),
            Term::DirectionAsymmetry => s.push(0.1),
            Term::TimeRipple => s.push(0.01),
            Term::SpeedRipple => {}
        }
    }
    s
}

/// The shared amplitude of each ripple: the mean of the per-run amplitudes, weighted by length.
pub fn set_ripple_amplitudes(m: &mut MotorModel, data: &Data<'_>) {
    let mut scratch = Vec::new();
    for angle_locked in [true, false] {
        let order = match (angle_locked, &m.ripple, &m.disturbance) {
            (true, Some(r), _) | (false, _, Some(r)) => r.order,
            _ => continue,
        };
        let (mut sum, mut n) = (0.0, 0usize);
        for (s, seg) in data {
            simulate_core(m, s, *seg, &mut scratch);
            let mut r: Vec<f64> = scratch.iter().enumerate().map(|(i, yh)| s.speed_rad_s[seg.start + i] - yh).collect();
            // The other ripple first, so each amplitude is its own.
            let other = if angle_locked { &m.disturbance } else { &m.ripple };
            if let Some(o) = other {
                fit_ripple(s, *seg, &mut r, o.order, !angle_locked);
            }
            let (ab, normal) = fit_ripple_normal(s, *seg, &mut r, order, angle_locked);
            // A wheel-locked ripple is read against the noise at its own frequency; a vibration
            // at a fixed frequency keeps the residual's long-run variance (`None`), which on
            // the independent generator holds its amplitude's bias inside its interval (the
            // noise at its frequency alone left it 2–4 % high, outside the interval, in 7 of 20).
            let omega = angle_locked.then(|| core::f64::consts::TAU * order * s.dt_s * mean_turns_per_s(s, *seg));
            sum += debiased_amplitude(&r, ab, normal, omega) * r.len() as f64;
            n += r.len();
        }
        let amplitude_rad_s = if n > 0 { sum / n as f64 } else { 0.0 };
        let rip = Some(Ripple { order, amplitude_rad_s });
        if angle_locked {
            m.ripple = rip;
        } else {
            m.disturbance = rip;
        }
    }
}

/// The mean |speed| over `seg` where the wheel turns (above 0.5 rad/s); `None` if it never
/// does. A wheel-locked ripple's frequency in time in that run follows from it.
pub(crate) fn mean_moving_speed_rad_s(s: &Series, seg: Segment) -> Option<f64> {
    let moving: Vec<f64> =
        s.speed_rad_s[seg.start..seg.end.min(s.len())].iter().map(|w| libm::fabs(*w)).filter(|w| *w > 0.5).collect();
    (!moving.is_empty()).then(|| moving.iter().sum::<f64>() / moving.len() as f64)
}

/// Wheel revolutions per second over `seg` (0 where the wheel never turns).
fn mean_turns_per_s(s: &Series, seg: Segment) -> f64 {
    mean_moving_speed_rad_s(s, seg).map_or(0.0, |w| w / core::f64::consts::TAU)
}

/// `|(a, b)|` less what noise adds to it: a sine fitted to noise has an amplitude too, so
/// `E[a² + b²] = A² + var a + var b`. The variances are those of the least-squares fit with
/// the noise the regressors see: with `omega_rad` (per sample), the residual's spectral density
/// at the ripple's frequency; without, its long-run variance (σ² times the correlation time).
/// Without this a ripple's amplitude comes out a few percent high, more than its interval is
/// wide. For a wheel-locked ripple the long-run variance would not do: where a step's start-up
/// error dominates the residual, it is slow, and counted at the ripple's frequency it had taken
/// the lab's motor 2 ripple (±0.06 rad/s at 9 and 12 rad/s) to zero.
fn debiased_amplitude(
    residual: &[f64],
    (a, b): (f64, f64),
    (ss, sc, cc): (f64, f64, f64),
    omega_rad: Option<f64>,
) -> f64 {
    let det = ss * cc - sc * sc;
    let n = residual.len();
    if det <= 1e-12 || n < 10 {
        return libm::hypot(a, b);
    }
    let density = match omega_rad {
        Some(w) => super::stats::spectral_density_at(&[residual.to_vec()], w, 100),
        None => {
            let sigma2 = residual.iter().map(|e| e * e).sum::<f64>() / (n - 2) as f64;
            sigma2 * n as f64 / super::stats::effective_samples_up_to(&[residual.to_vec()], 100).max(1.0)
        }
    };
    let noise = density * (ss + cc) / det;
    libm::sqrt((a * a + b * b - noise).max(0.0))
}

/// The baseline: first order plus delay, gain from least squares on a grid of delays and
/// time constants, then every parameter polished together.
pub fn fit_baseline(data: &Data<'_>) -> MotorModel {
    let mut scratch = Vec::new();
    let mut best = (f64::INFINITY, MotorModel::foptd(1.0, 0.5, 0.05));
    for d in 0..=20 {
        for t in [0.05, 0.08, 0.12, 0.18, 0.27, 0.4, 0.6, 0.9, 1.3, 2.0, 3.0] {
            let unit = MotorModel::foptd(1.0, t, f64::from(d) * 0.01);
            let (mut sy, mut ss) = (0.0, 0.0);
            for (s, seg) in data {
                // Starting from rest with unit gain, the response is linear in the gain.
                simulate_core_from(&unit, s, *seg, 0.0, &mut scratch);
                for (i, yh) in scratch.iter().enumerate() {
                    sy += s.speed_rad_s[seg.start + i] * yh;
                    ss += yh * yh;
                }
            }
            if ss <= 0.0 {
                continue;
            }
            let m = MotorModel { gain_rad_s_per_v: (sy / ss).max(1e-3), ..unit };
            let e = sse(&m, data, &mut scratch).0;
            if e < best.0 {
                best = (e, m);
            }
        }
    }
    let m = fit(&best.1, &[], data, 600);
    fit(&m, &[], data, 300)
}

/// Initial value of a term's parameters, from the model so far and the data.
pub fn with_term(m: &MotorModel, term: Term, data: &Data<'_>) -> MotorModel {
    let mut m = m.clone();
    let max_speed =
        data.iter().flat_map(|(s, seg)| s.speed_rad_s[seg.start..seg.end].iter()).fold(0.0f64, |a, w| a.max(w.abs()));
    match term {
        Term::DeadZone => m.breakaway_v = 0.5,
        Term::Saturation => {
            m.max_speed_rad_s = (1.2 * max_speed).max(1.0);
            m.ceiling_sharpness = super::sim::CEILING_SHARPNESS;
        }
        Term::SecondPole => m.second_pole_s = 0.05,
        Term::GainDrift => m.gain_drift_percent_per_min = 0.0,
        Term::DirectionAsymmetry => m.reverse_gain_ratio = 1.0,
        Term::SpeedRipple => m.ripple = Some(Ripple { order: best_order(&m, data, true), amplitude_rad_s: 0.0 }),
        Term::TimeRipple => m.disturbance = Some(Ripple { order: best_order(&m, data, false), amplitude_rad_s: 0.0 }),
    }
    m
}

/// The ripple order (angle-locked: per revolution) or frequency (time-locked: Hz) that explains
/// most of the model's residual.
fn best_order(m: &MotorModel, data: &Data<'_>, angle_locked: bool) -> f64 {
    let mut scratch = Vec::new();
    let residuals: Vec<Vec<f64>> = data.iter().map(|(s, seg)| residual(m, s, *seg, false, &mut scratch)).collect();
    if !angle_locked {
        return peak_frequency_hz(data, &residuals);
    }
    let mut best = (f64::NEG_INFINITY, 1.0);
    for order in [1.0, 2.0, 3.0, 4.0] {
        let mut explained = 0.0;
        for ((s, seg), r) in data.iter().zip(&residuals) {
            let before: f64 = r.iter().map(|e| e * e).sum();
            let mut copy = r.clone();
            fit_ripple(s, *seg, &mut copy, order, angle_locked);
            explained += before - copy.iter().map(|e| e * e).sum::<f64>();
        }
        if explained > best.0 {
            best = (explained, order);
        }
    }
    best.1
}

/// The strongest frequency (0.5–15 Hz) of the residuals, summed over runs: a periodogram by
/// phasor rotation (no trigonometry per sample), refined around its peak.
fn peak_frequency_hz(data: &Data<'_>, residuals: &[Vec<f64>]) -> f64 {
    let power = |f_hz: f64| -> f64 {
        let mut total = 0.0;
        for ((s, seg), r) in data.iter().zip(residuals) {
            let w = core::f64::consts::TAU * f_hz * s.dt_s;
            let (c1, s1) = (libm::cos(w), libm::sin(w));
            let (mut c, mut sn) = (1.0, 0.0);
            let (mut re, mut im) = (0.0, 0.0);
            for (i, e) in r.iter().enumerate() {
                let x = e * s.fade[seg.start + i];
                re += x * c;
                im += x * sn;
                let c_next = c * c1 - sn * s1;
                sn = sn * c1 + c * s1;
                c = c_next;
            }
            total += (re * re + im * im) / r.len().max(1) as f64;
        }
        total
    };
    // At least four cycles in the shortest run: slower "ripples" are model error, not vibration.
    let shortest_s = data.iter().map(|(s, seg)| (seg.end - seg.start) as f64 * s.dt_s).fold(f64::INFINITY, f64::min);
    let mut f = (4.0 / shortest_s).max(0.5);
    let mut best = (f64::NEG_INFINITY, f);
    while f <= 15.0 {
        let p = power(f);
        if p > best.0 {
            best = (p, f);
        }
        f += 0.02;
    }
    let mut step = 0.01;
    for _ in 0..6 {
        for cand in [best.1 - step, best.1 + step] {
            let p = power(cand);
            if p > best.0 {
                best = (p, cand);
            }
        }
        step /= 2.0;
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ±0.06 rad/s sine at 1.5 Hz beside a slow start-up error ten times its size: the
    /// debiasing must take off what noise at 1.5 Hz adds, not what the slow error's long-run
    /// variance would (that had taken the lab's motor 2 ripple to zero).
    #[test]
    fn a_small_ripple_beside_a_slow_error_keeps_its_amplitude() {
        let dt_s = 0.01;
        let n = 1000;
        let omega = core::f64::consts::TAU * 1.5 * dt_s;
        let mut state = 12345u64;
        let mut noise = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.16
        };
        let mut r: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 * dt_s;
                0.06 * libm::sin(omega * k as f64) + 0.6 * libm::exp(-t / 0.8) + noise()
            })
            .collect();
        let (mut ss, mut sc, mut cc, mut rs, mut rc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (k, x) in r.iter().enumerate() {
            let (s, c) = libm::sincos(omega * k as f64);
            ss += s * s;
            sc += s * c;
            cc += c * c;
            rs += x * s;
            rc += x * c;
        }
        let det = ss * cc - sc * sc;
        let (a, b) = ((rs * cc - rc * sc) / det, (rc * ss - rs * sc) / det);
        for (k, x) in r.iter_mut().enumerate() {
            let (s, c) = libm::sincos(omega * k as f64);
            *x -= a * s + b * c;
        }
        let amp = debiased_amplitude(&r, (a, b), (ss, sc, cc), Some(omega));
        // The raw fit carries a little of the slow error too (they are not orthogonal over 10 s).
        assert!((amp - 0.06).abs() < 0.015 && amp <= libm::hypot(a, b), "debiased amplitude {amp}");
        // The long-run variance counts the slow error at 1.5 Hz and takes it all.
        let old = debiased_amplitude(&r, (a, b), (ss, sc, cc), None);
        assert!(old < 0.5 * amp, "the long-run variance left {old}");
    }
}
