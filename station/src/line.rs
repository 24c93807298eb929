//! Line following (the lab's Lab 4 and 5), as the station sees it: the firmware's controller
//! constants and the simulated tracks, for the faces; the lap finder lives in
//! [`crate::analysis::laps`].

pub use firmware_shim::line::{LAB_BASE_SPEED_RAD_S, LAB_K, PITCH_M, SENSOR_AHEAD_M, SENSORS, esl_m, yaw_error};
pub use firmware_shim::sim::{START_BEFORE_M, TrackArgError, track_from_arg};
pub use model::track::{BUILT_IN, START_LINE_ACROSS_M, Track};

/// Photodiodes that must be lit for the start line: a 2 cm line under an 8 mm pitch lights 3 at
/// most, the start line across the track all 8 — or 6 or 7 when the robot meets it a little
/// askew (the bar is 56 mm wide, the start line 2 cm deep).
pub const START_LINE_LIT: u32 = 6;

/// Whether the byte is the start line.
pub fn is_start_line(line: u8) -> bool {
    line.count_ones() >= START_LINE_LIT
}
