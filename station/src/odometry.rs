//! Where the robot went: differential-drive odometry from the two wheel speeds (motor 1 =
//! left), wheel radius and track from the protocol's contract. Pure: speeds in, poses out.

use protocol::contract::{TRACK_M, WHEEL_RADIUS_M};

/// The pose type lives with the store, which keeps where a replay's odometry starts; it is
/// this module's output.
pub use crate::store::Pose;

/// Integrates wheel speeds (rad/s, sampled at `t_s`) into poses, one per sample, starting at
/// the origin facing +x. Each interval moves along an arc at the interval's start speeds
/// (exact for speeds held over the period, as the firmware's are).
pub fn integrate(t_s: &[f64], left_rad_s: &[f64], right_rad_s: &[f64]) -> Vec<Pose> {
    integrate_with(t_s, left_rad_s, right_rad_s, WHEEL_RADIUS_M, TRACK_M)
}

/// The poses of a session's samples up to `until_t_s` (all of them live): what the path
/// view draws.
pub fn of_store(store: &crate::store::Store, until_t_s: Option<f64>) -> Vec<Pose> {
    of_store_with(store, until_t_s, TRACK_M)
}

/// [`of_store`] with another track width (the effective one the laps show).
pub fn of_store_with(store: &crate::store::Store, until_t_s: Option<f64>, track_m: f64) -> Vec<Pose> {
    use crate::store::Signal;
    let s = &store.series;
    let n = until_t_s.map_or(s.t_s.len(), |t| s.t_s.partition_point(|&x| x <= t));
    let col = |sig: Signal| s.trace(sig).values()[..n].iter().map(|v| f64::from(*v)).collect::<Vec<f64>>();
    let (left, right) = (col(Signal::Speed(0)), col(Signal::Speed(1)));
    integrate_from(store.start_pose, &s.t_s[..n], &left, &right, WHEEL_RADIUS_M, track_m)
}

/// The session metadata's keys for the pose a recording began at.
pub const START_KEYS: [&str; 3] = ["start_x_m", "start_y_m", "start_heading_rad"];

/// `pose` as session metadata entries.
pub fn start_entries(pose: Pose) -> [(String, String); 3] {
    let [x, y, h] = START_KEYS;
    [(x.into(), pose.x_m.to_string()), (y.into(), pose.y_m.to_string()), (h.into(), pose.heading_rad.to_string())]
}

/// The pose session metadata says a recording began at; `None` without all three, or with
/// one that is not a finite number.
pub fn start_of(metadata: &std::collections::BTreeMap<String, String>) -> Option<Pose> {
    let [x, y, h] = START_KEYS.map(|k| metadata.get(k).and_then(|v| v.parse::<f64>().ok()).filter(|v| v.is_finite()));
    Some(Pose { t_s: 0.0, x_m: x?, y_m: y?, heading_rad: h? })
}

/// The robot's forward speed, m/s, from its wheel speeds (rad/s).
pub fn forward_speed_m_s(left_rad_s: f64, right_rad_s: f64) -> f64 {
    WHEEL_RADIUS_M * (left_rad_s + right_rad_s) / 2.0
}

/// How far the poses went, m: the length of the path through them.
pub fn distance_m(poses: &[Pose]) -> f64 {
    poses.windows(2).map(|w| (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m)).sum()
}

/// [`integrate`] for another robot's wheel radius and track.
pub fn integrate_with(t_s: &[f64], left: &[f64], right: &[f64], radius_m: f64, track_m: f64) -> Vec<Pose> {
    integrate_from(Pose::default(), t_s, left, right, radius_m, track_m)
}

/// [`integrate_with`] from the pose `start` (its time is the first sample's).
pub fn integrate_from(start: Pose, t_s: &[f64], left: &[f64], right: &[f64], radius_m: f64, track_m: f64) -> Vec<Pose> {
    let n = t_s.len().min(left.len()).min(right.len());
    let mut out = Vec::with_capacity(n);
    let mut p = Pose { t_s: t_s.first().copied().unwrap_or(0.0), ..start };
    for k in 0..n {
        if k > 0 {
            let dt = t_s[k] - t_s[k - 1];
            let (wl, wr) = (left[k - 1], right[k - 1]);
            // A gap in the data (NaN) moves nothing rather than everything.
            if dt > 0.0 && wl.is_finite() && wr.is_finite() {
                let v = radius_m * (wl + wr) / 2.0;
                let omega = radius_m * (wr - wl) / track_m;
                let dth = omega * dt;
                let (dx, dy) = if dth.abs() < 1e-9 {
                    (v * dt * p.heading_rad.cos(), v * dt * p.heading_rad.sin())
                } else {
                    let r = v / omega;
                    (
                        r * ((p.heading_rad + dth).sin() - p.heading_rad.sin()),
                        -r * ((p.heading_rad + dth).cos() - p.heading_rad.cos()),
                    )
                };
                p.x_m += dx;
                p.y_m += dy;
                p.heading_rad += dth;
            }
        }
        p.t_s = t_s[k];
        out.push(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ticks(n: usize) -> Vec<f64> {
        (0..n).map(|k| k as f64 * 0.01).collect()
    }

    #[test]
    fn equal_speeds_drive_a_straight_line_of_the_right_length() {
        let t = ticks(1001); // 10 s
        let w = vec![10.0; t.len()];
        let end = *integrate(&t, &w, &w).last().unwrap();
        // 10 rad/s × 0.034 m × 10 s = 3.4 m along x.
        assert!((end.x_m - 3.4).abs() < 1e-9 && end.y_m.abs() < 1e-12 && end.heading_rad == 0.0, "{end:?}");
    }

    #[test]
    fn opposite_speeds_turn_on_the_spot_by_the_right_angle() {
        let t = ticks(201); // 2 s
        let (l, r) = (vec![-5.0; t.len()], vec![5.0; t.len()]);
        let end = *integrate(&t, &l, &r).last().unwrap();
        // ω = 0.034·(5 − (−5))/0.165 = 2.0606 rad/s, for 2 s: 4.1212 rad, counter-clockwise.
        assert!((end.heading_rad - 0.034 * 10.0 / 0.165 * 2.0).abs() < 1e-9, "{end:?}");
        assert!(end.x_m.abs() < 1e-12 && end.y_m.abs() < 1e-12);
    }

    #[test]
    fn a_steady_turn_closes_a_circle_of_the_right_radius() {
        // Left 4, right 6 rad/s: v = 0.17 m/s, ω = 0.034·2/0.165; radius v/ω = 0.4125 m.
        let omega = WHEEL_RADIUS_M * 2.0 / TRACK_M;
        let period = std::f64::consts::TAU / omega;
        let n = (period / 0.001).round() as usize;
        let t: Vec<f64> = (0..=n).map(|k| k as f64 * period / n as f64).collect();
        let poses = integrate(&t, &vec![4.0; t.len()], &vec![6.0; t.len()]);
        let end = poses.last().unwrap();
        assert!(end.x_m.abs() < 1e-6 && end.y_m.abs() < 1e-6, "back where it started: {end:?}");
        let far = poses.iter().map(|p| p.y_m).fold(0.0, f64::max);
        assert!((far - 2.0 * 0.4125).abs() < 1e-3, "diameter {far}");
    }

    #[test]
    fn a_straight_run_goes_as_far_as_its_wheels_roll() {
        // Both wheels at 10 rad/s for 2 s: 0.34 m/s, 0.68 m straight ahead.
        let t: Vec<f64> = (0..=200).map(|k| f64::from(k) * 0.01).collect();
        let poses = integrate(&t, &vec![10.0; t.len()], &vec![10.0; t.len()]);
        assert!((forward_speed_m_s(10.0, 10.0) - 0.34).abs() < 1e-12);
        assert!((distance_m(&poses) - 0.68).abs() < 1e-9, "{}", distance_m(&poses));
        assert_eq!(forward_speed_m_s(5.0, -5.0), 0.0, "turning on the spot goes nowhere");
    }
}
