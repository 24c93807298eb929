//! Byte transports under the link: a serial device or UDP (the transports the robot's host
//! binary uses too, from `firmware_shim::transport`), or the robot simulated in process.

use std::collections::VecDeque;
use std::io;
use std::time::{Duration, Instant};

use firmware_shim::sim::{SimOptions, SimulatedRobot};

pub use firmware_shim::transport::{OnStall, Serial, Transport, Udp};

/// Whether the simulated robot follows the wall clock or one tick per read (tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    RealTime,
    /// Each `read` runs exactly one 10 ms tick without sleeping: deterministic, for tests.
    Stepped,
}

/// Keypad presses the demo robot makes by itself, `(tick, keys)`, repeating every 30 s: steps
/// both ways, one motor at a time and an unreachable reference, so a first look at the station
/// shows the PI at work, the ceiling and the markers.
const DEMO_SCRIPT: [(u64, &str); 6] =
    [(100, "8#"), (600, "12#"), (1100, "4B"), (1600, "6DC"), (2100, "20#"), (2600, "0#")];
const DEMO_PERIOD_TICKS: u64 = 3000;

/// The firmware logic and plant in process: the station's built-in demo robot.
#[derive(Debug)]
pub struct Sim {
    robot: SimulatedRobot,
    clock: Clock,
    boot: Instant,
    ticks: u64,
    pending: VecDeque<u8>,
    scratch: Vec<u8>,
    options: SimOptions,
    /// Scripted keypad presses until the station sends its first command.
    demo: bool,
}

impl Sim {
    pub fn new(options: SimOptions, clock: Clock, demo: bool) -> Self {
        Sim {
            robot: SimulatedRobot::new(&options),
            clock,
            boot: Instant::now(),
            ticks: 0,
            pending: VecDeque::new(),
            scratch: Vec::new(),
            options,
            demo,
        }
    }

    fn tick(&mut self) {
        self.ticks += 1;
        if self.demo && self.options.track.is_some() {
            // On a track the demo is a lap run: the robot starts following the line after a
            // second, as a student starts it, and keeps going.
            if self.ticks == 100 {
                self.robot.start_line_following(&mut self.scratch);
            }
        } else if self.demo {
            let phase = self.ticks % DEMO_PERIOD_TICKS;
            if let Some((_, keys)) = DEMO_SCRIPT.iter().find(|(at, _)| *at == phase) {
                let keys: Vec<protocol::Key> = keys.chars().filter_map(protocol::Key::from_char).collect();
                self.robot.press_keys(&keys, &mut self.scratch);
            }
        }
        // Real time reads the wall clock, so the loop's jitter is the host's, as on a robot.
        let t_us = match self.clock {
            Clock::RealTime => u64::try_from(self.boot.elapsed().as_micros()).unwrap_or(u64::MAX),
            Clock::Stepped => self.ticks * 10_000,
        };
        self.robot.tick(t_us, &mut self.scratch);
        self.pending.extend(self.scratch.drain(..));
    }
}

impl Transport for Sim {
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if self.pending.is_empty() {
            match self.clock {
                Clock::Stepped => self.tick(),
                Clock::RealTime => {
                    let due = self.boot + Duration::from_millis(10 * (self.ticks + 1));
                    let now = Instant::now();
                    if due > now {
                        std::thread::sleep((due - now).min(timeout));
                    }
                    // Catch up at most a few ticks if the thread was descheduled.
                    let mut caught_up = 0;
                    while Instant::now() >= self.boot + Duration::from_millis(10 * (self.ticks + 1)) && caught_up < 5 {
                        self.tick();
                        caught_up += 1;
                    }
                }
            }
        }
        let n = buf.len().min(self.pending.len());
        for (slot, b) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }

    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.robot.receive(bytes, &mut self.scratch);
        // The user has taken over (Hello is not a command): the demo stops pressing keys.
        if self.robot.commands_handled() > 0 {
            self.demo = false;
        }
        self.pending.extend(self.scratch.drain(..));
        Ok(())
    }

    fn reopen(&mut self) -> io::Result<()> {
        Ok(())
    }

    fn describe(&self) -> String {
        format!(
            "simulated robot ({}effects {}, seed {}{})",
            if self.options.legacy { "course firmware, " } else { "" },
            self.options.effects,
            self.options.seed,
            self.options.track.as_ref().map_or_else(String::new, |t| format!(", on track {}", t.name))
        )
    }
}
