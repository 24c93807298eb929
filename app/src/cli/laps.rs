//! `groundstation laps`: each run's laps (from the start line in the line byte, the student's
//! lap marks, or where odometry closes on itself) and the whole run as the lab's Table 7 gives
//! it.

use serde::Serialize;
use station::analysis::laps::{self, Lap, LapSource, RunFigures, TrackWidth};
use station::analysis::{LoadOptions, load_with};

use super::args::LapsArgs;

/// One run of `laps --json`.
#[derive(Debug, Serialize)]
struct RunJson {
    file: String,
    /// A MAT file's layout, as its code (`w1,w2,r1,r2`); `null` for the station's own files.
    layout: Option<String>,
    /// How the file was read and why that layout, where it says.
    layout_note: Option<String>,
    #[serde(flatten)]
    whole: RunFigures,
    /// How the laps were found: `start_line`, `marks` or `odometry`.
    laps_from: LapSource,
    laps: Vec<Lap>,
    /// The track width the robot turns with, from laps known to be one circuit each.
    effective_track: Option<TrackWidth>,
}

#[derive(Debug, Serialize)]
struct LapsJson {
    runs: Vec<RunJson>,
}

/// `groundstation laps`.
pub fn run(args: &LapsArgs) -> anyhow::Result<()> {
    // A lap's time on the clamp must be measured: a voltage the file lacks stays unknown.
    let options = LoadOptions { mat_layout: args.mat.layout.clone(), gains: None, recorded_only: true };
    let mut runs = Vec::new();
    for file in &station::labreport::expand(&args.files)? {
        let run = load_with(file, &options)?;
        let w = [run.speed_rad_s[0].as_slice(), run.speed_rad_s[1].as_slice()];
        let v = [run.voltage_v[0].as_slice(), run.voltage_v[1].as_slice()];
        let (laps_from, found) = laps::laps_of(&run.t_s, w, Some(v), &run.line, &run.lap_marks);
        runs.push(RunJson {
            file: file.display().to_string(),
            layout: run.layout.clone(),
            layout_note: run.note.clone(),
            whole: laps::whole_run(&run.t_s, w),
            laps_from,
            effective_track: laps::effective_track_width(&found, laps_from),
            laps: found,
        });
    }
    if args.json {
        println!("{}", serde_json::to_string(&LapsJson { runs })?);
        return Ok(());
    }
    for r in &runs {
        print_run(r);
    }
    Ok(())
}

fn print_run(r: &RunJson) {
    let w = &r.whole;
    println!("{}", r.file);
    if let Some(how) = &r.layout_note {
        println!("  {how}");
    }
    println!(
        "  whole run (Table 7's form): {:.2} s, mean wheel speed {:.2} rad/s, {:.2} m/s, {:.2} m (r·ω̄·T; odometry {:.2} m)",
        w.duration_s, w.mean_wheel_speed_rad_s, w.mean_speed_m_s, w.distance_m, w.odometry_distance_m
    );
    if r.laps.is_empty() {
        println!(
            "  no lap: the odometry path never came back within {:.0} cm of where it started; its heading turned \
             {:.0}° in all, where a lap turns 360° (a run shorter than a lap, or odometry drifting: wheels slip, and \
             the track width that turns the robot is not quite {} m)",
            laps::CLOSE_M * 100.0,
            w.heading_turned_deg,
            protocol::contract::TRACK_M
        );
        return;
    }
    println!("  laps {}:", r.laps_from.describe());
    println!("  lap   start      time   ω̄ rad/s   r·ω̄ m/s   r·ω̄·T m   odometry m   on clamp   line lost   yaw err RMS");
    let dash = || "—".to_owned();
    for l in &r.laps {
        println!(
            "  {:>3}{} {:>7.2} s {:>7.2} s {:>9.2} {:>9.3} {:>10.2} {:>12.2} {:>10} {:>11} {:>13}",
            l.lap,
            if l.best { "*" } else { " " },
            l.start_s,
            l.time_s,
            l.mean_wheel_speed_rad_s,
            l.mean_speed_m_s,
            l.distance_m,
            l.odometry_distance_m,
            l.clamped_s.map_or_else(dash, |s| format!("{s:.2} s")),
            match (l.line_lost, l.line_lost_s) {
                (Some(n), Some(s)) => format!("{n}× {s:.2} s"),
                _ => dash(),
            },
            l.yaw_error_rms.map_or_else(dash, |e| format!("{e:.3}")),
        );
    }
    println!("  * best lap");
    if let Some(t) = &r.effective_track {
        println!("  track width: {}", t.verdict);
    }
}
