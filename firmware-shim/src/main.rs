//! `firmware-shim`: the TurtleBot firmware's logic running against a simulated robot, in real
//! time at 100 Hz, over a pty, a serial device or UDP — a robot on the desk for the station.

use std::io::Write;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::{ArgGroup, Parser};
use firmware_shim::{Firmware, PERIOD_US};
use model::{EffectsSpec, RobotConfig, SimRobot};
use protocol::legacy;
use protocol::{Decoder, Downlink, MAX_FRAME_LEN, Motor, Uplink};

mod host_link;
use host_link::{Link, SerialLink, UdpLink};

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
    #[arg(long, default_value_t = 115_200, value_name = "N")]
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
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "RAD_S",
        allow_hyphen_values = true
    )]
    reference: f32,
    /// Ignore the first copy of every new command, to exercise the station's resends.
    #[arg(long)]
    drop_first_copy: bool,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long, value_name = "SECS")]
    duration: Option<f64>,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if !Firmware::new().limits().reference_ok(args.reference) {
        anyhow::bail!("--reference {} is outside ±20 rad/s", args.reference);
    }
    let mut link: Box<dyn Link> = if args.pty {
        let (link, path) = SerialLink::pty()?;
        let mut out = std::io::stdout().lock();
        writeln!(out, "{path}")
            .and_then(|()| out.flush())
            .context("printing the pty path")?;
        Box::new(link)
    } else if let Some(path) = &args.port {
        Box::new(SerialLink::open(path, args.baud)?)
    } else if let (Some(listen), Some(station)) = (args.udp, args.station) {
        Box::new(UdpLink::bind(listen, station)?)
    } else {
        anyhow::bail!("choose one of --pty, --port PATH, --udp LISTEN --station ADDR");
    };
    eprintln!(
        "firmware-shim: {} robot, effects {}, seed {}{}",
        if args.legacy {
            "course (legacy)"
        } else {
            "protocol v1"
        },
        args.effects,
        args.seed,
        if args.drop_first_copy {
            ", dropping first copies"
        } else {
            ""
        }
    );
    run(link.as_mut(), &args)
}

/// The simulated robot: firmware logic, plant, and what the link has half-received.
struct Robot {
    firmware: Firmware,
    sim: SimRobot,
    voltage_v: [f32; 2],
    decoder: Decoder<Downlink>,
    legacy_streaming: bool,
    last_dropped_seq: Option<u16>,
}

fn run(link: &mut dyn Link, args: &Args) -> anyhow::Result<()> {
    let mut robot = Robot {
        firmware: Firmware::new(),
        sim: SimRobot::new(RobotConfig::from_effects(&args.effects, args.seed)),
        voltage_v: [0.0; 2],
        decoder: Decoder::new(),
        legacy_streaming: false,
        last_dropped_seq: None,
    };
    robot.firmware.set_reference(Motor::Both, args.reference);
    let period = Duration::from_micros(u64::from(PERIOD_US));
    let boot = Instant::now();
    let end = args
        .duration
        .map(|s| boot + Duration::from_secs_f64(s.max(0.0)));
    let mut next_tick = boot + period;
    let mut buf = [0u8; 1024];
    loop {
        let now = Instant::now();
        if end.is_some_and(|e| now >= e) {
            return Ok(());
        }
        if now >= next_tick {
            robot.tick(link, boot, args.legacy)?;
            next_tick += period;
            // Far behind (machine suspended, debugger): resume the rhythm instead of bursting.
            if now > next_tick + 10 * period {
                next_tick = now + period;
            }
            continue;
        }
        let n = link.recv(&mut buf, next_tick - now)?;
        if args.legacy {
            robot.legacy_bytes(&buf[..n]);
        } else {
            robot.v1_bytes(link, &buf[..n], args.drop_first_copy)?;
        }
    }
}

impl Robot {
    fn tick(
        &mut self,
        link: &mut dyn Link,
        boot: Instant,
        legacy_mode: bool,
    ) -> anyhow::Result<()> {
        let speed = self.sim.step(self.voltage_v);
        let t_us = u64::try_from(boot.elapsed().as_micros()).unwrap_or(u64::MAX);
        let out = self.firmware.tick(t_us, speed);
        self.voltage_v = out.voltage_v;
        let mut frame = [0u8; MAX_FRAME_LEN];
        if legacy_mode {
            if self.legacy_streaming {
                let values = [speed[0], speed[1], out.voltage_v[0], out.voltage_v[1]];
                if let Some(n) = legacy::encode(&values, &mut frame) {
                    link.send(&frame[..n])?;
                }
            }
        } else if let Some(sample) = out.sample {
            send(link, &Uplink::Sample(sample))?;
        }
        Ok(())
    }

    /// The course firmware: `A` starts the stream, any other byte stops it.
    fn legacy_bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.legacy_streaming = b == legacy::START;
        }
    }

    fn v1_bytes(
        &mut self,
        link: &mut dyn Link,
        bytes: &[u8],
        drop_first_copy: bool,
    ) -> anyhow::Result<()> {
        for &b in bytes {
            let Some(result) = self.decoder.push(b) else {
                continue;
            };
            let replies = match result {
                Ok(cmd) => {
                    if drop_first_copy && cmd.seq().is_some() && cmd.seq() != self.last_dropped_seq
                    {
                        self.last_dropped_seq = cmd.seq();
                        eprintln!("firmware-shim: dropping the first copy of {cmd:?}");
                        continue;
                    }
                    self.firmware.handle(cmd, &mut |_| {})
                }
                Err(err) => {
                    eprintln!("firmware-shim: bad frame: {err}");
                    self.firmware.frame_error(err)
                }
            };
            for m in replies {
                send(link, &m)?;
            }
        }
        Ok(())
    }
}

fn send(link: &mut dyn Link, msg: &Uplink) -> anyhow::Result<()> {
    let mut frame = [0u8; MAX_FRAME_LEN];
    let n = protocol::encode(msg, &mut frame).context("encoding a frame")?;
    link.send(&frame[..n]).context("sending a frame")?;
    Ok(())
}
