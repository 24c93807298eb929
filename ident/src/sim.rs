//! The models the analysis fits, simulated on recorded voltages: first order plus delay and
//! the catalogue's terms around it.
//!
//! The simulation matches how the robot measures: a speed sample is the encoder's count
//! difference over the last period, i.e. the *average* speed over it, and the voltage logged
//! with a sample is held until the next. So each period is integrated exactly (the delay may
//! split it in two constant-input pieces) and averaged, rather than sampling a discrete model
//! at the ticks — otherwise the averaging itself would look like a second pole.

use alloc::vec::Vec;

/// How sharp the fitted ceiling's knee starts (the `n` of [`model::plant::soft_ceiling`]); it
/// is fitted with the ceiling, since a knee of the wrong shape biases everything else.
pub const CEILING_SHARPNESS: f64 = 6.0;

/// A ripple: `tanh(|ω|)·(a·sin(n·φ) + b·cos(n·φ))`, per run `(a, b)` since each run starts with
/// the wheel at another angle. `φ` is the wheel angle (angle-locked) or `2π·f·t` (time-locked).
#[derive(Debug, Clone, PartialEq)]
pub struct Ripple {
    /// Ripples per revolution, or per second for a time-locked one.
    pub order: f64,
    /// The shared amplitude, rad/s.
    pub amplitude_rad_s: f64,
}

/// One motor's model: the core FOPTD and its terms (each off at its neutral value).
#[derive(Debug, Clone, PartialEq)]
pub struct MotorModel {
    pub gain_rad_s_per_v: f64,
    pub time_constant_s: f64,
    pub delay_s: f64,
    /// Dead zone (0 = off).
    pub breakaway_v: f64,
    /// How static friction acts on a turning wheel whose voltage is below the threshold: 1 =
    /// Coulomb friction (braked towards `K·(v − threshold)`, stopping at zero), 0 = it coasts
    /// down on its time constant. The selection tries both shapes with the dead zone.
    pub friction_braking: f64,
    /// Speed ceiling (infinity = off).
    pub max_speed_rad_s: f64,
    /// The knee's sharpness `n` in `w / (1 + |w/max|^n)^(1/n)`.
    pub ceiling_sharpness: f64,
    /// Second lag (0 = off).
    pub second_pole_s: f64,
    /// Gain change over a run.
    pub gain_drift_percent_per_min: f64,
    /// Reverse gain over forward gain (1 = symmetric).
    pub reverse_gain_ratio: f64,
    /// Angle-locked ripple.
    pub ripple: Option<Ripple>,
    /// A ripple at a fixed time frequency (not in the catalogue: it names the look-alike).
    pub disturbance: Option<Ripple>,
}

impl MotorModel {
    pub fn foptd(gain_rad_s_per_v: f64, time_constant_s: f64, delay_s: f64) -> Self {
        MotorModel {
            gain_rad_s_per_v,
            time_constant_s,
            delay_s,
            breakaway_v: 0.0,
            friction_braking: 0.0,
            max_speed_rad_s: f64::INFINITY,
            ceiling_sharpness: CEILING_SHARPNESS,
            second_pole_s: 0.0,
            gain_drift_percent_per_min: 0.0,
            reverse_gain_ratio: 1.0,
            ripple: None,
            disturbance: None,
        }
    }

    /// A simulated motor as the identification names it: the same plant, term by term (the
    /// built-in robot's model, where no fit of the robot exists yet).
    pub fn of_params(p: &model::MotorParams) -> Self {
        MotorModel {
            breakaway_v: p.breakaway_v,
            max_speed_rad_s: p.max_speed_rad_s,
            ceiling_sharpness: p.ceiling_sharpness,
            second_pole_s: p.second_pole_s,
            gain_drift_percent_per_min: p.gain_drift_percent_per_min,
            reverse_gain_ratio: p.reverse_gain_ratio,
            ripple: (p.ripple_amplitude_rad_s > 0.0)
                .then(|| Ripple { order: f64::from(p.ripple_order), amplitude_rad_s: p.ripple_amplitude_rad_s }),
            ..MotorModel::foptd(p.gain_rad_s_per_v, p.time_constant_s, p.delay_s)
        }
    }

    /// The slope of the steady speed against the voltage at `speed_rad_s` (rad/s per V):
    /// the gain of the model linearised where the wheel turns at that speed. `None` where the
    /// model cannot reach it.
    pub fn local_gain_at(&self, speed_rad_s: f64) -> Option<f64> {
        let dir = if speed_rad_s < 0.0 { -1.0 } else { 1.0 };
        let want = speed_rad_s.abs();
        let steady = |v: f64| self.target(dir * v, 0.0).abs();
        let (mut lo, mut hi) = (self.breakaway_v, self.breakaway_v + 100.0);
        if steady(hi) < want {
            return None;
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if steady(mid) < want { lo = mid } else { hi = mid }
        }
        let v = 0.5 * (lo + hi);
        let (a, b) = ((v - 0.01).max(self.breakaway_v), v + 0.01);
        Some((steady(b) - steady(a)) / (b - a))
    }

    /// Speed the core settles at under `voltage_v`, `t_s` into a run.
    pub fn target(&self, voltage_v: f64, t_s: f64) -> f64 {
        let dir = if f64::abs(voltage_v) > self.breakaway_v { f64::copysign(1.0, voltage_v) } else { 0.0 };
        if dir == 0.0 { 0.0 } else { self.target_turning(voltage_v, t_s, dir) }
    }

    /// Speed the core heads for under `voltage_v` while the wheel turns in `dir` (±1). Above
    /// the threshold this is the dead zone, `K·(|v| − threshold)`. Below it a coasting wheel
    /// heads for zero on its time constant; with Coulomb friction
    /// ([`MotorModel::friction_braking`] = 1) it is braked towards `K·(v − threshold·dir)`, a
    /// speed of the other sign, and stops at zero.
    #[inline]
    pub fn target_turning(&self, voltage_v: f64, t_s: f64, dir: f64) -> f64 {
        let drive = if self.friction_braking > 0.0 {
            voltage_v - self.breakaway_v * dir
        } else {
            model::plant::dead_zone(voltage_v, self.breakaway_v)
        };
        let mut gain = self.gain_rad_s_per_v * (1.0 + self.gain_drift_percent_per_min / 100.0 * t_s / 60.0);
        if drive < 0.0 {
            gain *= self.reverse_gain_ratio;
        }
        let w = gain * drive;
        if !self.max_speed_rad_s.is_finite() {
            return w;
        }
        let x = w / self.max_speed_rad_s;
        if self.ceiling_sharpness == CEILING_SHARPNESS {
            // soft_ceiling with n = 6, without pow: this runs for every sample of every fit.
            let x2 = x * x;
            return w / (1.0 + x2 * x2 * x2).sqrt().cbrt();
        }
        // `model::plant::soft_ceiling`, `w/(1 + |x|ⁿ)^(1/n)`, through std's `exp`/`ln` rather
        // than two `libm::pow`, which took 40 % of an analysis: the ceiling's sharpness is
        // fitted, so this runs for every sample of every fit.
        if x == 0.0 {
            return w;
        }
        let n = self.ceiling_sharpness;
        let r = (n * x.abs().ln()).exp();
        w * (-r.ln_1p() / n).exp()
    }
}

/// One motor's data over one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub dt_s: f64,
    pub voltage_v: Vec<f64>,
    pub speed_rad_s: Vec<f64>,
    /// Wheel angle mid-period, from the integral of the measured speed.
    pub angle_rad: Vec<f64>,
    /// `tanh(|ω|)`: ripples fade out at standstill (a wheel at rest does not wobble).
    pub(crate) fade: Vec<f64>,
    /// `sin` and `cos` of `n·angle` for orders `n = 1..=MAX_ORDER`, computed once: the fit
    /// evaluates ripple terms thousands of times.
    harmonics: Vec<[(f64, f64); MAX_ORDER]>,
}

/// Highest angle-locked ripple order considered (per revolution).
pub const MAX_ORDER: usize = 4;

impl Series {
    pub fn new(dt_s: f64, voltage_v: Vec<f64>, speed_rad_s: Vec<f64>) -> Self {
        let mut angle = 0.0;
        let angle_rad: Vec<f64> = speed_rad_s
            .iter()
            .map(|w| {
                angle += w * dt_s;
                angle - 0.5 * w * dt_s
            })
            .collect();
        let fade = speed_rad_s.iter().map(|w| libm::tanh(f64::abs(*w))).collect();
        let harmonics = angle_rad.iter().map(|a| core::array::from_fn(|i| libm::sincos((i + 1) as f64 * a))).collect();
        Series { dt_s, voltage_v, speed_rad_s, angle_rad, fade, harmonics }
    }

    pub fn len(&self) -> usize {
        self.speed_rad_s.len().min(self.voltage_v.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A part of a series to simulate: from `start` (state taken from the measured speed there,
/// earlier voltages as the delay's history) to `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub start: usize,
    pub end: usize,
}

/// `exp(−h/τ)`: how much of a first-order lag's distance to its target remains after `h_s`.
fn decay(h_s: f64, tau_s: f64) -> f64 {
    if tau_s <= 0.0 { 0.0 } else { libm::exp(-h_s / tau_s) }
}

/// The core's simulated speed (no ripples) over `seg`; `out[i]` is for sample `seg.start + i`.
pub fn simulate_core(m: &MotorModel, s: &Series, seg: Segment, out: &mut Vec<f64>) {
    let x0 = s.speed_rad_s.get(seg.start).copied().unwrap_or(0.0);
    simulate_core_from(m, s, seg, x0, out);
}

/// [`simulate_core`] from the state `x0_rad_s` instead of the measured speed.
pub fn simulate_core_from(m: &MotorModel, s: &Series, seg: Segment, x0_rad_s: f64, out: &mut Vec<f64>) {
    out.clear();
    let end = seg.end.min(s.len());
    if seg.start >= end {
        return;
    }
    let mut core = Core::new(m, s.dt_s, x0_rad_s);
    out.push(x0_rad_s);
    let u = |j: isize| -> f64 { s.voltage_v[j.clamp(0, end as isize - 1) as usize] };
    for k in seg.start + 1..end {
        out.push(core.period(k, u));
    }
}

/// The core's state between ticks, advanced one period at a time: open loop over recorded
/// voltages, or closed loop with a controller choosing each voltage from the last speed.
#[derive(Debug, Clone)]
pub struct Core<'a> {
    m: &'a MotorModel,
    dt_s: f64,
    whole: isize,
    frac: f64,
    decays: [(f64, f64); 2],
    x1: f64,
    x2: f64,
    /// The last two `(voltage, direction, target)`: inputs hold for many periods, and without
    /// drift the target depends on the voltage alone (this saves most of the fit's time). Two,
    /// because a period with a fractional delay spans two inputs, the first of which was the
    /// second of the period before: where the input moves every tick, one entry would miss
    /// every time.
    last_target: [Option<(f64, f64, f64)>; 2],
}

impl<'a> Core<'a> {
    pub fn new(m: &'a MotorModel, dt_s: f64, x0_rad_s: f64) -> Self {
        let delay_samples = (m.delay_s / dt_s).max(0.0);
        let whole = libm::floor(delay_samples);
        let frac = delay_samples - whole;
        let decays =
            [frac * dt_s, (1.0 - frac) * dt_s].map(|h| (decay(h, m.time_constant_s), decay(h, m.second_pole_s)));
        Core { m, dt_s, whole: whole as isize, frac, decays, x1: x0_rad_s, x2: x0_rad_s, last_target: [None; 2] }
    }

    /// The average speed over the period ending at tick `k`; `u(j)` is the voltage logged at
    /// tick `j` (only `j < k` is asked for).
    #[inline]
    pub fn period(&mut self, k: usize, u: impl Fn(isize) -> f64) -> f64 {
        let dt = self.dt_s;
        let t_s = k as f64 * dt;
        let k = k as isize;
        // Over the period ending at tick k the motor sees u[k−2−whole] for frac·dt, then u[k−1−whole].
        let pieces = [
            (u(k - 2 - self.whole), self.frac * dt, self.decays[0]),
            (u(k - 1 - self.whole), (1.0 - self.frac) * dt, self.decays[1]),
        ];
        let two = self.m.second_pole_s > 0.0;
        let mut area = 0.0;
        for (v, h, (d1, d2)) in pieces {
            if h <= 0.0 {
                continue;
            }
            let (x1_new, x1_area) = self.first_lag(v, h, d1, t_s);
            if two {
                let mid = x1_area / h;
                let x2_new = mid + (self.x2 - mid) * d2;
                area += 0.5 * (self.x2 + x2_new) * h;
                self.x2 = x2_new;
            } else {
                area += x1_area;
            }
            self.x1 = x1_new;
        }
        area / dt
    }

    /// The target under `v` while turning in `dir` (cached: inputs hold for many periods, and
    /// without drift the target depends on the voltage and direction alone). Inlined, as
    /// [`Core::first_lag`] is, into the period's loop: called apart, the two took 14 % more
    /// of an analysis.
    #[inline]
    fn target(&mut self, v: f64, t_s: f64, dir: f64) -> f64 {
        if self.m.gain_drift_percent_per_min == 0.0 {
            for (lv, ld, lt) in self.last_target.iter().flatten() {
                if *lv == v && *ld == dir {
                    return *lt;
                }
            }
        }
        let t = self.m.target_turning(v, t_s, dir);
        self.last_target = [Some((v, dir, t)), self.last_target[0]];
        t
    }

    /// The first lag over `h_s` under `v` (`d1` = its decay over `h_s`): the new state and the
    /// area under it. With static friction a wheel that reaches zero stops there, and stays
    /// stuck unless `|v|` exceeds the threshold (then it starts the other way).
    #[inline]
    fn first_lag(&mut self, v: f64, h_s: f64, d1: f64, t_s: f64) -> (f64, f64) {
        let x0 = self.x1;
        let threshold = self.m.breakaway_v;
        let dir = if x0 != 0.0 {
            f64::copysign(1.0, x0)
        } else if f64::abs(v) > threshold {
            f64::copysign(1.0, v)
        } else {
            return (0.0, 0.0);
        };
        let target = self.target(v, t_s, dir);
        let x = target + (x0 - target) * d1;
        if threshold <= 0.0 || self.m.friction_braking <= 0.0 || x * dir >= 0.0 {
            return (x, 0.5 * (x0 + x) * h_s);
        }
        // Braked through zero within the piece: stops at t_c, where x(t_c) = 0.
        let tau = self.m.time_constant_s;
        let t_c = (tau * libm::log((x0 - target) / -target)).clamp(0.0, h_s);
        let mut area = 0.5 * x0 * t_c;
        let rest = h_s - t_c;
        if f64::abs(v) <= threshold || rest <= 0.0 {
            return (0.0, area);
        }
        let back = self.target(v, t_s, -dir);
        let x = back * (1.0 - decay(rest, tau));
        area += 0.5 * x * rest;
        (x, area)
    }
}

/// The two regressors `(fade·sin φ, fade·cos φ)` of a ripple over `seg`, in order. Angle-locked
/// orders come from the table; time-locked ones by phasor rotation (no trigonometry per sample).
pub fn regressors(s: &Series, seg: Segment, order: f64, angle_locked: bool) -> impl Iterator<Item = (f64, f64)> + '_ {
    let table = angle_locked.then(|| (libm::round(order) as usize).clamp(1, MAX_ORDER) - 1);
    let w = core::f64::consts::TAU * order * s.dt_s;
    let (s1, c1) = libm::sincos(w);
    let (mut sn, mut cs) = libm::sincos(w * seg.start as f64);
    (seg.start..seg.end.min(s.len())).map(move |k| {
        let f = s.fade[k];
        match table {
            Some(i) => {
                let (a, b) = s.harmonics[k][i];
                (f * a, f * b)
            }
            None => {
                let out = (f * sn, f * cs);
                let sn_next = sn * c1 + cs * s1;
                cs = cs * c1 - sn * s1;
                sn = sn_next;
                out
            }
        }
    })
}

/// Least-squares `(a, b)` of one ripple on `residual` over `seg`, and the residual left.
pub fn fit_ripple(s: &Series, seg: Segment, residual: &mut [f64], order: f64, angle_locked: bool) -> (f64, f64) {
    fit_ripple_normal(s, seg, residual, order, angle_locked).0
}

/// [`fit_ripple`], also returning the normal-equation sums `(Σsin², Σsin·cos, Σcos²)` of the
/// regressors, from which the fit's variances follow.
pub fn fit_ripple_normal(
    s: &Series,
    seg: Segment,
    residual: &mut [f64],
    order: f64,
    angle_locked: bool,
) -> ((f64, f64), (f64, f64, f64)) {
    let (mut ss, mut sc, mut cc, mut rs, mut rc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (r, (sn, cs)) in residual.iter().zip(regressors(s, seg, order, angle_locked)) {
        ss += sn * sn;
        sc += sn * cs;
        cc += cs * cs;
        rs += r * sn;
        rc += r * cs;
    }
    let det = ss * cc - sc * sc;
    if det.abs() < 1e-12 {
        return ((0.0, 0.0), (ss, sc, cc));
    }
    let a = (rs * cc - rc * sc) / det;
    let b = (rc * ss - rs * sc) / det;
    for (r, (sn, cs)) in residual.iter_mut().zip(regressors(s, seg, order, angle_locked)) {
        *r -= a * sn + b * cs;
    }
    ((a, b), (ss, sc, cc))
}

/// Simulation error `y − ŷ` of the whole model over `seg`. Ripple phases are the run's own,
/// since each run starts with the wheel at another angle. Fitting: phases and amplitudes
/// fitted on the segment itself. With `fixed_amplitude` (held-out scoring) the amplitude is
/// the model's and the phase is *cross-fitted*: each half of the segment gets the phase read
/// off the other half, so no sample is predicted with a parameter fitted on it — otherwise two
/// free parameters per held-out run would let a ripple "explain" any structured residual.
pub fn residual(m: &MotorModel, s: &Series, seg: Segment, fixed_amplitude: bool, scratch: &mut Vec<f64>) -> Vec<f64> {
    simulate_core(m, s, seg, scratch);
    let mut r: Vec<f64> = scratch.iter().enumerate().map(|(i, yh)| s.speed_rad_s[seg.start + i] - yh).collect();
    for (term, angle_locked) in [(&m.ripple, true), (&m.disturbance, false)] {
        let Some(rip) = term else { continue };
        if !fixed_amplitude {
            fit_ripple(s, seg, &mut r, rip.order, angle_locked);
            continue;
        }
        let mid = (r.len() / 2).max(1).min(r.len());
        let halves =
            [Segment { start: seg.start, end: seg.start + mid }, Segment { start: seg.start + mid, end: seg.end }];
        let phase = |h: Segment, r: &[f64]| {
            let mut copy = r[h.start - seg.start..h.end - seg.start].to_vec();
            fit_ripple(s, h, &mut copy, rip.order, angle_locked)
        };
        let (p0, p1) = (phase(halves[0], &r), phase(halves[1], &r));
        for (h, (a, b)) in [(halves[0], p1), (halves[1], p0)] {
            let amp = libm::hypot(a, b);
            let scale = if amp > 1e-12 { rip.amplitude_rad_s / amp } else { 0.0 };
            let part = &mut r[h.start - seg.start..h.end - seg.start];
            for (x, (sn, cs)) in part.iter_mut().zip(regressors(s, h, rip.order, angle_locked)) {
                *x -= scale * (a * sn + b * cs);
            }
        }
    }
    r
}

/// MATLAB `compare`'s fit: `100·(1 − ‖y − ŷ‖/‖y − mean(y)‖)`, from the measured `y` and the
/// simulation error `y − ŷ`.
pub fn fit_percent(y: &[f64], error: &[f64]) -> f64 {
    let n = y.len().min(error.len());
    if n == 0 {
        return 0.0;
    }
    let mean = y[..n].iter().sum::<f64>() / n as f64;
    let spread: f64 = y[..n].iter().map(|v| (v - mean) * (v - mean)).sum();
    let err: f64 = error[..n].iter().map(|e| e * e).sum();
    if spread <= 0.0 {
        return if err <= 0.0 { 100.0 } else { f64::NEG_INFINITY };
    }
    100.0 * (1.0 - libm::sqrt(err / spread))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_ceiling_is_the_plants() {
        let mut m = MotorModel::foptd(2.0, 0.2, 0.0);
        m.max_speed_rad_s = 12.0;
        for n in [1.5, 3.7, 6.0, 11.0, 40.0] {
            m.ceiling_sharpness = n;
            for v in [-6.0, -2.5, -0.1, 0.0, 0.3, 3.0, 5.9, 6.0] {
                let want = model::plant::soft_ceiling(2.0 * v, 12.0, n);
                let got = m.target(v, 0.0);
                assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0), "n {n} v {v}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn fit_percent_is_matlabs() {
        let y = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(fit_percent(&y, &[0.0; 4]), 100.0);
        // ‖y − mean‖ = √5; an error of the same norm scores 0, half of it 50.
        let e = [libm::sqrt(5.0) / 2.0; 4];
        assert!(fit_percent(&y, &e).abs() < 1e-12);
        let half = e.map(|x| x / 2.0);
        assert!((fit_percent(&y, &half) - 50.0).abs() < 1e-12);
    }

    #[test]
    fn a_step_reaches_63_percent_one_time_constant_after_the_delay() {
        let dt = 0.01;
        let u: Vec<f64> = (0..300).map(|k| if k >= 10 { 2.0 } else { 0.0 }).collect();
        let s = Series::new(dt, u, alloc::vec![0.0; 300]);
        let m = MotorModel::foptd(3.0, 0.5, 0.05);
        let mut y = Vec::new();
        simulate_core(&m, &s, Segment { start: 0, end: 300 }, &mut y);
        // The step at tick 10 acts from 0.10 + 0.05 s; sample k averages (k−1, k]·dt.
        assert_eq!(y[15], 0.0);
        let at = |t: f64| 6.0 * (1.0 - libm::exp(-(t - 0.15).max(0.0) / 0.5));
        let k = 65; // average over (0.64, 0.65] s
        let exact = (at(0.64) + at(0.65)) / 2.0;
        assert!((y[k] - exact).abs() < 1e-4, "{} vs {exact}", y[k]);
        assert!((y[299] - 6.0 * (1.0 - libm::exp(-(2.985 - 0.15) / 0.5))).abs() < 1e-3);
    }
}
