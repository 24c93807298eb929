//! Stability margins of the speed loop: gain margin, phase margin, delay margin and the
//! crossover frequency, for a first-order-plus-delay plant under a PI.
//!
//! The loop is taken as the robot runs it ([`Loop::sampled`]): the firmware's PI in its
//! discrete form (`u = I + kp·e`, `I += ki·T·e`: `C(z) = kp + ki·T/(z − 1)`), the voltage held
//! over the 10 ms tick (`(1 − e^{−sT})/(sT)`), the speed as the encoder's average over the tick
//! before its stamp (the same factor again), and the plant's delay. Sampling and averaging
//! cost one tick of delay beyond the plant's own, which is what a measured frequency response
//! of the sampled robot reads. [`Loop::continuous`] is the textbook loop (`C(s) = kp + ki/s`)
//! that MATLAB's `margin` and `pidtune` take on the lab's first-order model; both are given so
//! a student can see what the tick costs.

use core::f64::consts::PI;

/// One complex number, as (re, im): enough for a loop's frequency response.
#[derive(Debug, Clone, Copy, PartialEq)]
struct C64(f64, f64);

impl C64 {
    fn mul(self, o: C64) -> C64 {
        C64(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C64) -> C64 {
        let d = o.0 * o.0 + o.1 * o.1;
        C64((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
    }
    fn add(self, o: C64) -> C64 {
        C64(self.0 + o.0, self.1 + o.1)
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
    fn arg(self) -> f64 {
        self.1.atan2(self.0)
    }
    /// `e^{−jθ}`.
    fn rot(theta: f64) -> C64 {
        C64(theta.cos(), -theta.sin())
    }
}

/// The loop: plant `K·e^{−Ls}/(τs + 1)` under a PI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loop {
    pub gain_rad_s_per_v: f64,
    pub time_constant_s: f64,
    pub delay_s: f64,
    pub kp: f64,
    pub ki: f64,
    /// The control period; `None` for the continuous textbook loop.
    pub period_s: Option<f64>,
}

impl Loop {
    /// The loop as the robot runs it, every 10 ms.
    pub fn sampled(plant: (f64, f64, f64), kp: f64, ki: f64) -> Loop {
        let (gain_rad_s_per_v, time_constant_s, delay_s) = plant;
        Loop { gain_rad_s_per_v, time_constant_s, delay_s, kp, ki, period_s: Some(model::PERIOD_S) }
    }

    /// The continuous loop MATLAB's `margin` takes.
    pub fn continuous(plant: (f64, f64, f64), kp: f64, ki: f64) -> Loop {
        Loop { period_s: None, ..Loop::sampled(plant, kp, ki) }
    }

    /// The open loop's response at `w` rad/s.
    fn at(&self, w: f64) -> C64 {
        let plant =
            C64(self.gain_rad_s_per_v, 0.0).mul(C64::rot(w * self.delay_s)).div(C64(1.0, w * self.time_constant_s));
        match self.period_s {
            None => C64(self.kp, -self.ki / w).mul(plant),
            Some(t) => {
                // C(z) = kp + ki·T/(z − 1), z = e^{jωT}.
                let z_minus_1 = C64((w * t).cos() - 1.0, (w * t).sin());
                let c = C64(self.kp, 0.0).add(C64(self.ki * t, 0.0).div(z_minus_1));
                // The hold and the encoder's average: each (1 − e^{−jωT})/(jωT).
                let one_tick = C64(1.0, 0.0).add(C64::rot(w * t).mul(C64(-1.0, 0.0))).div(C64(0.0, w * t));
                c.mul(one_tick).mul(one_tick).mul(plant)
            }
        }
    }

    /// The highest frequency looked at: just under Nyquist for the sampled loop.
    fn top_rad_s(&self) -> f64 {
        self.period_s.map_or(2000.0, |t| 0.999 * PI / t)
    }
}

pub use crate::recorded::Margins;

/// Points per decade of the search before each crossing is refined.
const PER_DECADE: usize = 400;

/// The loop's margins: the first crossing of 0 dB and the first of −180°, each found on a
/// log grid and refined by bisection.
pub fn margins(l: &Loop) -> Margins {
    let lo = 0.01f64;
    let hi = l.top_rad_s();
    let n = ((hi / lo).log10() * PER_DECADE as f64) as usize;
    let w = |k: usize| lo * (hi / lo).powf(k as f64 / n as f64);
    // The phase unwrapped along the grid, so −180° is found however far the delay turns it.
    let mut phase = Vec::with_capacity(n + 1);
    let mut prev = l.at(w(0)).arg();
    let mut acc = prev;
    phase.push(acc);
    for k in 1..=n {
        let a = l.at(w(k)).arg();
        let mut d = a - prev;
        if d > PI {
            d -= 2.0 * PI;
        } else if d <= -PI {
            d += 2.0 * PI;
        }
        acc += d;
        prev = a;
        phase.push(acc);
    }
    let bisect = |mut a: f64, mut b: f64, f: &dyn Fn(f64) -> f64| {
        for _ in 0..60 {
            let m = (a * b).sqrt();
            if (f(a) > 0.0) == (f(m) > 0.0) {
                a = m;
            } else {
                b = m;
            }
        }
        (a * b).sqrt()
    };
    let gain = |x: f64| l.at(x).abs() - 1.0;
    let crossover = (0..n).find(|&k| gain(w(k)) > 0.0 && gain(w(k + 1)) <= 0.0).map(|k| bisect(w(k), w(k + 1), &gain));
    // The unwrapped phase at a frequency between two grid points: its wrapped value moved
    // onto the branch the grid was on.
    let unwrapped = |x: f64, near: f64| {
        let a = l.at(x).arg();
        a + ((near - a) / (2.0 * PI)).round() * 2.0 * PI
    };
    let phase_crossover = (0..n).find(|&k| phase[k] > -PI && phase[k + 1] <= -PI).map(|k| {
        let near = phase[k];
        bisect(w(k), w(k + 1), &|x| unwrapped(x, near) + PI)
    });
    let at_phase = |x: f64| {
        let k = ((x / lo).log10() / (hi / lo).log10() * n as f64).round() as usize;
        unwrapped(x, phase[k.min(n)])
    };
    let pm = crossover.map(|wc| (at_phase(wc) + PI).to_degrees());
    Margins {
        crossover_hz: crossover.map(|wc| wc / (2.0 * PI)),
        phase_margin_deg: pm,
        delay_margin_s: crossover.zip(pm).map(|(wc, pm)| pm.to_radians() / wc),
        phase_crossover_hz: phase_crossover.map(|w| w / (2.0 * PI)),
        gain_margin_db: phase_crossover.map(|w| -20.0 * l.at(w).abs().log10()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lab's Table 5 model of motor 1: 2.668 rad/s/V, 0.47 s, 63.6 ms.
    const TABLE5: (f64, f64, f64) = (2.668, 0.47, 0.0636);

    fn close(got: Option<f64>, want: f64, tol: f64) -> bool {
        got.is_some_and(|g| (g - want).abs() <= tol)
    }

    #[test]
    fn the_lab_manual_gains_on_its_own_model_are_close_to_unstable_on_paper() {
        // As MATLAB's margin gives it on the continuous loop: about 6.5° and 0.7 dB.
        let m = margins(&Loop::continuous(TABLE5, 4.0, 10.0));
        assert!(close(m.phase_margin_deg, 6.2, 0.5), "{m:?}");
        assert!(close(m.gain_margin_db, 0.63, 0.1), "{m:?}");
        assert!(close(m.crossover_hz, 22.74 / (2.0 * PI), 0.01), "{m:?}");
        // The delay margin is the phase margin's worth of delay at the crossover.
        let dm = m.delay_margin_s.unwrap();
        assert!((dm - 6.2f64.to_radians() / 22.74).abs() < 0.001, "{dm}");
        // With the 20 ms the recordings show instead of 64, about 63°.
        let m = margins(&Loop::continuous((2.668, 0.47, 0.02), 4.0, 10.0));
        assert!(close(m.phase_margin_deg, 63.0, 0.5), "{m:?}");
        // The lab's pidtune gains (0.54, 2.07): about 60°, pidtune's own target.
        let m = margins(&Loop::continuous(TABLE5, 0.54, 2.07));
        assert!(close(m.phase_margin_deg, 60.1, 0.5), "{m:?}");
    }

    #[test]
    fn the_tick_costs_phase_and_can_tip_a_thin_margin_over() {
        // Sampled as the robot runs it, the manual gains on Table 5's model are unstable: the
        // hold and the encoder's average add a tick of delay to the 64 ms.
        let m = margins(&Loop::sampled(TABLE5, 4.0, 10.0));
        assert!(close(m.phase_margin_deg, -5.3, 0.5) && m.gain_margin_db.unwrap() < 0.0, "{m:?}");
        assert!(m.unstable(), "no phase margin and no gain margin: {m:?}");
        let m = margins(&Loop::sampled((2.668, 0.47, 0.02), 4.0, 10.0));
        assert!(close(m.phase_margin_deg, 50.6, 0.5), "{m:?}");
        assert!(!m.unstable());
        // Past the sampling's reach the gain never falls to 1: the gain margin says it.
        let wild = margins(&Loop::sampled((2.668, 0.47, 0.02), 50.0, 200.0));
        assert!(wild.unstable(), "{wild:?}");
        // One tick of delay more, continuous, is close to the sampled loop at crossover.
        let c = margins(&Loop::continuous((2.668, 0.47, 0.03), 4.0, 10.0));
        assert!((c.phase_margin_deg.unwrap() - m.phase_margin_deg.unwrap()).abs() < 2.0, "{c:?} vs {m:?}");
    }

    #[test]
    fn a_pure_integral_loop_of_a_lag_without_delay_has_no_phase_crossover() {
        // kp = 0: C = ki/s; with no delay the phase tends to −180° but never crosses it.
        let m = margins(&Loop::continuous((2.0, 0.4, 0.0), 0.0, 1.0));
        assert!(m.phase_crossover_hz.is_none() && m.gain_margin_db.is_none(), "{m:?}");
        assert!(m.phase_margin_deg.unwrap() > 0.0);
    }
}

/// The margins of `kp`, `ki` on an analysis's first-order model (the loop sampled as the robot
/// runs it), and over that model and its refits without each held-out part: what the data
/// allow, not one fit's word.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FittedMargins {
    pub nominal: Margins,
    /// The lowest and highest phase margin over the fits (`None` where no fit crosses 0 dB
    /// below the sampling's Nyquist frequency).
    pub phase_margin_range_deg: Option<[f64; 2]>,
    /// The lowest and highest gain margin over the fits, dB.
    pub gain_margin_range_db: Option<[f64; 2]>,
    pub fits: usize,
    /// Fits on which the closed loop is unstable: no phase margin, or no gain margin.
    pub unstable_fits: usize,
}

/// The least phase margin and gain margin gains may leave to go to the robot unasked: the
/// gate's defaults, and what the station's own design keeps.
pub const SAFE_PHASE_MARGIN_DEG: f64 = 30.0;
pub const SAFE_GAIN_MARGIN_DB: f64 = 6.0;

/// `model` linearised halfway up the step `from → to`, where the loop spends its transient:
/// the slope of its steady speed against the voltage there (its own gain where it cannot
/// reach that speed), its lags summed, its delay. What the gate's margins are of.
pub fn linearised(model: &ident::MotorModel, from_rad_s: f64, to_rad_s: f64) -> (f64, f64, f64) {
    let local = model.local_gain_at(0.5 * (from_rad_s + to_rad_s)).filter(|g| g.is_finite() && *g > 0.0);
    (local.unwrap_or(model.gain_rad_s_per_v), model.time_constant_s + model.second_pole_s, model.delay_s)
}

impl Margins {
    /// At least `phase_deg` of phase margin and `gain_db` of gain margin (a loop whose gain
    /// never reaches 1, or whose phase never reaches −180°, has that margin without limit).
    pub fn meets(&self, phase_deg: f64, gain_db: f64) -> bool {
        self.phase_margin_deg.map_or(!self.unstable(), |p| p >= phase_deg)
            && self.gain_margin_db.is_none_or(|g| g >= gain_db)
    }

    /// The closed loop is unstable: negative phase margin, or gain above 0 dB where the phase
    /// crosses −180°.
    pub fn unstable(&self) -> bool {
        self.phase_margin_deg.is_some_and(|p| p < 0.0) || self.gain_margin_db.is_some_and(|g| g < 0.0)
    }
}

impl FittedMargins {
    /// Unstable on every fit: even the most favourable refit has no margin left.
    pub fn unstable_on_every_fit(&self) -> bool {
        self.fits > 0 && self.unstable_fits == self.fits
    }

    /// "phase margin −12° to −5°", or the gain margins where no fit crosses 0 dB.
    pub fn range_text(&self) -> String {
        match (self.phase_margin_range_deg, self.gain_margin_range_db) {
            // Past −180° the phase margin's number says only how far the delay turned it.
            (Some([lo, hi]), _) if lo >= -180.0 => format!("phase margin {lo:.0}° to {hi:.0}°"),
            (_, Some([lo, hi])) => format!("gain margin {lo:.1} to {hi:.1} dB"),
            (Some(_), None) => "the phase passes −180° long before the gain falls to 1".to_owned(),
            (None, None) => "no margins found".to_owned(),
        }
    }
}

pub fn fitted(a: &ident::MotorAnalysis, kp: f64, ki: f64) -> FittedMargins {
    let of =
        |m: &ident::MotorModel| margins(&Loop::sampled((m.gain_rad_s_per_v, m.time_constant_s, m.delay_s), kp, ki));
    let all: Vec<Margins> =
        std::iter::once(&a.baseline).chain(a.held_out.iter().map(|h| &h.baseline)).map(of).collect();
    let range = |xs: Vec<f64>| {
        (!xs.is_empty()).then(|| {
            [xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max)]
        })
    };
    FittedMargins {
        nominal: all[0],
        phase_margin_range_deg: range(all.iter().filter_map(|m| m.phase_margin_deg).collect()),
        gain_margin_range_db: range(all.iter().filter_map(|m| m.gain_margin_db).collect()),
        fits: all.len(),
        unstable_fits: all.iter().filter(|m| m.unstable()).count(),
    }
}
