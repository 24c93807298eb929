//! `firmware-shim`: the TurtleBot firmware's logic running against a simulated robot, in real
//! time at 100 Hz, over a pty, a serial device or UDP — a robot on the desk for the station.

use std::io::Write;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::{ArgGroup, Parser};
use firmware_shim::Firmware;
use firmware_shim::sim::{SimOptions, SimulatedRobot};
use model::EffectsSpec;
use protocol::PERIOD_US;

use firmware_shim::transport::{OnStall, Serial, Transport, Udp};

/// How often a lost serial device is tried again (USB unplugged, pty closed).
const REOPEN_EVERY: Duration = Duration::from_millis(500);

/// The TurtleBot firmware logic against a simulated robot, in real time (100 Hz).
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
#[command(group(ArgGroup::new("link").required(true).args(["pty", "port", "udp"])))]
struct Args {
    /// Create a pty and print the path to open (the first stdout line).
    #[arg(long)]
    pty: bool,
    /// Open an existing serial device or pty.
    #[arg(long, value_name = "PATH")]
    port: Option<String>,
    /// Baud rate for --port.
    #[arg(long, default_value_t = protocol::BAUD_RATE, value_name = "N")]
    baud: u32,
    /// Listen for frames on this UDP address (like the Wi-Fi bridge); needs --station.
    #[arg(long, value_name = "LISTEN_ADDR", requires = "station")]
    udp: Option<SocketAddr>,
    /// Where to send frames over UDP (the station's address, port 9090 in the course).
    #[arg(long, value_name = "ADDR")]
    station: Option<SocketAddr>,
    /// Behave exactly like the course firmware: silent until 'A' (0x41), then one
    /// {w1, w2, u1, u2} frame per 10 ms, stopping on any other byte.
    #[arg(long)]
    legacy: bool,
    /// Which real-robot effects to simulate: `lab` (all the lab measured), `none` (the lab's
    /// fitted first-order-plus-delay motors), or a list like `dead_zone,speed_ripple=0.5`.
    #[arg(long, default_value = "lab", value_name = "lab|none|LIST")]
    effects: EffectsSpec,
    /// Seed of the simulated noise: the same seed gives the same run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Reference for both motors at boot, rad/s (the course firmware has no remote commands).
    #[arg(long, default_value_t = 0.0, value_name = "RAD_S", allow_hyphen_values = true)]
    reference: f32,
    /// Ignore the first copy of every new command, to exercise the station's resends.
    #[arg(long)]
    drop_first_copy: bool,
    /// The newest protocol version to speak: 1 behaves as a robot not yet reflashed for v2
    /// (no open loop, no watchdog).
    #[arg(long, default_value_t = protocol::PROTOCOL_VERSION, value_name = "N")]
    protocol: u16,
    /// Put the robot on a line-following track: `oval`, `circuit-a`, `circuit-b`,
    /// `oval-dashed`, or a track file (`straight M`, `arc RADIUS_M ANGLE_DEG`, per line).
    #[arg(long, value_name = "NAME|FILE", value_parser = firmware_shim::sim::track_from_arg)]
    track: Option<model::track::Track>,
    /// The lab's Lab 5 recovery (report, Listing 19): after 40 ticks without a line, turn.
    #[arg(long)]
    lost_turn: bool,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long, value_name = "SECS")]
    duration: Option<f64>,
}

/// Errors print as one line, each cause once (not anyhow's `Caused by:` list and backtrace).
fn main() -> std::process::ExitCode {
    match start() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            let mut text = e.to_string();
            for cause in e.chain().skip(1).map(ToString::to_string) {
                if !text.contains(&cause) {
                    text = format!("{text}: {cause}");
                }
            }
            eprintln!("firmware-shim: {text}");
            std::process::ExitCode::from(2)
        }
    }
}

fn start() -> anyhow::Result<()> {
    let args = Args::parse();
    if !Firmware::new().limits().reference_ok(args.reference) {
        let max = protocol::Limits::FIRMWARE.max_reference_rad_s;
        anyhow::bail!("--reference {} is outside the firmware's limit of ±{max} rad/s", args.reference);
    }
    let mut link: Box<dyn Transport> = if args.pty {
        let (link, path) = Serial::pty(OnStall::Drop).context("creating a pty pair")?;
        let mut out = std::io::stdout().lock();
        writeln!(out, "{path}").and_then(|()| out.flush()).context("printing the pty path")?;
        Box::new(link)
    } else if let Some(path) = &args.port {
        Box::new(Serial::open(path, args.baud, OnStall::Drop).with_context(|| format!("opening serial port {path}"))?)
    } else if let (Some(listen), Some(station)) = (args.udp, args.station) {
        Box::new(Udp::bind(listen, station, OnStall::Drop).with_context(|| format!("binding UDP {listen}"))?)
    } else {
        anyhow::bail!("choose one of --pty, --port PATH, --udp LISTEN --station ADDR");
    };
    eprintln!(
        "firmware-shim: {} robot, effects {}, seed {}{}{}",
        if args.legacy { "course (legacy)".to_owned() } else { format!("protocol v{}", args.protocol) },
        args.effects,
        args.seed,
        if args.drop_first_copy { ", dropping first copies" } else { "" },
        args.track.as_ref().map_or_else(String::new, |t| format!(", on track {} ({:.2} m)", t.name, t.length_m()))
    );
    run(link.as_mut(), &args)
}

/// The simulated robot's clock: the tick count, and how many ticks the host ran late.
#[derive(Debug, Default)]
struct RobotClock {
    ticks: u64,
    late: u64,
    /// `late` when it was last said, so a slow host is reported once a burst, not every tick.
    said: u64,
    last_said_tick: u64,
}

impl RobotClock {
    /// The scheduled time of the coming tick.
    fn t_us(&self) -> u64 {
        self.ticks * u64::from(PERIOD_US)
    }

    /// Counts a tick run `late_by` after its time; returns what to say about lateness, at most
    /// once a second.
    fn ran(&mut self, late_by: Duration, period: Duration) -> Option<String> {
        self.ticks += 1;
        if late_by >= period {
            self.late += 1;
        }
        let due = self.late > self.said && self.ticks - self.last_said_tick >= 100;
        due.then(|| {
            self.said = self.late;
            self.last_said_tick = self.ticks;
            format!("host behind: {} of {} ticks ran late", self.late, self.ticks)
        })
    }
}

/// The link as the robot keeps it: a lost device is reported once and tried again every
/// `REOPEN_EVERY` while the control loop runs on, as a robot whose cable is pulled does.
struct Kept<'a> {
    link: &'a mut dyn Transport,
    down_since: Option<Instant>,
}

impl Kept<'_> {
    fn lost(&mut self, e: &std::io::Error) {
        if self.down_since.is_none() {
            eprintln!("firmware-shim: {} lost ({e}); reopening every {REOPEN_EVERY:?}", self.link.describe());
        }
        self.down_since = Some(Instant::now());
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> usize {
        if let Some(since) = self.down_since {
            if since.elapsed() >= REOPEN_EVERY {
                match self.link.reopen() {
                    Ok(()) => {
                        eprintln!("firmware-shim: {} is back", self.link.describe());
                        self.down_since = None;
                    }
                    Err(_) => self.down_since = Some(Instant::now()),
                }
            }
            std::thread::sleep(timeout);
            return 0;
        }
        self.link.read(buf, timeout).unwrap_or_else(|e| {
            self.lost(&e);
            0
        })
    }

    fn send(&mut self, frame: &[u8]) {
        if self.down_since.is_none()
            && let Err(e) = self.link.write(frame)
        {
            self.lost(&e);
        }
    }
}

fn run(link: &mut dyn Transport, args: &Args) -> anyhow::Result<()> {
    let mut link = Kept { link, down_since: None };
    let mut robot = SimulatedRobot::new(&SimOptions {
        effects: args.effects,
        seed: args.seed,
        legacy: args.legacy,
        reference_rad_s: args.reference,
        drop_first_copy: args.drop_first_copy,
        protocol: args.protocol,
        track: args.track.clone(),
    });
    robot.firmware_mut().set_lost_turn(args.lost_turn);
    let period = Duration::from_micros(u64::from(PERIOD_US));
    let boot = Instant::now();
    let end = args.duration.map(|s| boot + Duration::from_secs_f64(s.max(0.0)));
    let mut next_tick = boot + period;
    let mut buf = [0u8; 1024];
    let mut out = Vec::with_capacity(1024);
    let (mut dropped, mut bad) = (0, 0);
    let mut clock = RobotClock::default();
    loop {
        let now = Instant::now();
        if end.is_some_and(|e| now >= e) {
            return Ok(());
        }
        if now >= next_tick {
            // The robot's clock is its timer: tick k is at k × 10 ms, however late the host
            // runs it. A late tick is counted and said, never stamped with the host's time.
            let late_by = now.duration_since(next_tick);
            robot.tick(clock.t_us(), &mut out);
            if let Some(note) = clock.ran(late_by, period) {
                eprintln!("firmware-shim: {note}");
                robot.log(&note, &mut out);
            }
            next_tick += period;
            // Far behind (machine suspended, debugger): resume the rhythm instead of bursting.
            if now > next_tick + 10 * period {
                next_tick = now + period;
            }
        } else {
            let n = link.recv(&mut buf, next_tick - now);
            robot.receive(&buf[..n], &mut out);
        }
        if !out.is_empty() {
            link.send(&out);
            out.clear();
        }
        if robot.dropped_copies() != dropped || robot.bad_frames() != bad {
            (dropped, bad) = (robot.dropped_copies(), robot.bad_frames());
            eprintln!("firmware-shim: {dropped} first copies dropped on purpose, {bad} bad frames");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robots_clock_is_its_ticks_and_late_ticks_are_counted_and_said_once_a_second() {
        let period = Duration::from_millis(10);
        let mut c = RobotClock::default();
        for k in 0..50 {
            assert_eq!(c.t_us(), k * 10_000);
            assert_eq!(c.ran(Duration::from_micros(300), period), None, "on time");
        }
        // Ticks run back to back after a stall: each keeps its own time, 10 ms apart.
        let mut said = Vec::new();
        for k in 50..400 {
            assert_eq!(c.t_us(), k * 10_000);
            said.extend(c.ran(Duration::from_millis(25), period));
        }
        assert_eq!(said.len(), 4, "{said:?}");
        assert_eq!(said[0], "host behind: 50 of 100 ticks ran late");
        assert_eq!(c.late, 350);
    }
}
