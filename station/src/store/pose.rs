//! The robot's pose, plain data: what odometry computes and where the store says a session's
//! odometry starts.

/// The robot's pose: position in metres from where the session began, heading in radians
/// (0 = the starting direction, counter-clockwise positive). A recording started mid-run
/// carries the pose it began at (its session metadata's `start_x_m`, `start_y_m`,
/// `start_heading_rad`), so its replay is drawn where the robot was.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub t_s: f64,
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
}
