//! The robot's 4x4 keypad as the lab programmed it (report §3.3): digits build a number,
//! `*` clears it, `#` sets both references, `A` sets both to its negative, `B` motor 1,
//! `C` motor 2, `D` negates the pending number.

use protocol::{Key, Motor};

/// What a key press did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KeyOutcome {
    /// The pending number changed (digit, `*`, `D`).
    Entry(i32),
    /// A set key applied the pending number to `motor`'s reference.
    Set { motor: Motor, rad_s: f32 },
    /// A set key's number was outside `±limit`; nothing was set.
    Refused { motor: Motor, value: i32 },
}

/// The pending number and the limit a set key checks it against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypad {
    entry: i32,
    limit_rad_s: f32,
}

impl Keypad {
    pub const fn new(limit_rad_s: f32) -> Self {
        Keypad { entry: 0, limit_rad_s }
    }

    /// The number typed so far (`Params.entry`).
    pub fn entry(&self) -> i32 {
        self.entry
    }

    /// The number typed so far, cleared: what a key the caller handles itself (the line
    /// follower's `A` and `#`) consumes, as a set key would.
    pub fn take_entry(&mut self) -> i32 {
        core::mem::take(&mut self.entry)
    }

    /// Applies one key press. A set key clears the pending number whether it set or refused,
    /// as the lab's firmware did, so the next number starts from zero.
    pub fn press(&mut self, key: Key) -> KeyOutcome {
        let set = |motor, value: i32| (motor, value);
        let (motor, value) = match key {
            Key::Star => {
                self.entry = 0;
                return KeyOutcome::Entry(0);
            }
            Key::D => {
                self.entry = self.entry.saturating_neg();
                return KeyOutcome::Entry(self.entry);
            }
            Key::Hash => set(Motor::Both, self.entry),
            Key::A => set(Motor::Both, self.entry.saturating_neg()),
            Key::B => set(Motor::Left, self.entry),
            Key::C => set(Motor::Right, self.entry),
            digit => {
                let d = i32::from(digit.as_digit().unwrap_or(0));
                // After `D` the number is negative: further digits grow its magnitude, so
                // `D 7 5` means −75 rather than the −65 that `entry·10 + d` would give.
                let d = if self.entry < 0 { -d } else { d };
                self.entry = self.entry.saturating_mul(10).saturating_add(d);
                return KeyOutcome::Entry(self.entry);
            }
        };
        self.entry = 0;
        // i32 → f32 is exact for anything within the limit; beyond it only the refusal matters.
        let rad_s = value as f32;
        if rad_s.abs() > self.limit_rad_s {
            KeyOutcome::Refused { motor, value }
        } else {
            KeyOutcome::Set { motor, rad_s }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn type_keys(k: &mut Keypad, keys: &str) -> Vec<KeyOutcome> {
        keys.chars().filter(|c| *c != ' ').map(|c| k.press(Key::from_char(c).unwrap())).collect()
    }

    #[test]
    fn the_lab_sequences() {
        let mut k = Keypad::new(20.0);
        assert_eq!(type_keys(&mut k, "10#").last(), Some(&KeyOutcome::Set { motor: Motor::Both, rad_s: 10.0 }));
        assert_eq!(type_keys(&mut k, "5B").last(), Some(&KeyOutcome::Set { motor: Motor::Left, rad_s: 5.0 }));
        assert_eq!(type_keys(&mut k, "7D C").last(), Some(&KeyOutcome::Set { motor: Motor::Right, rad_s: -7.0 }));
        assert_eq!(type_keys(&mut k, "25#").last(), Some(&KeyOutcome::Refused { motor: Motor::Both, value: 25 }));
        assert_eq!(k.entry(), 0, "a refused number is cleared");
        assert_eq!(type_keys(&mut k, "12A").last(), Some(&KeyOutcome::Set { motor: Motor::Both, rad_s: -12.0 }));
    }

    #[test]
    fn entry_editing() {
        let mut k = Keypad::new(20.0);
        type_keys(&mut k, "42");
        assert_eq!(k.entry(), 42);
        type_keys(&mut k, "*");
        assert_eq!(k.entry(), 0);
        type_keys(&mut k, "7D5");
        assert_eq!(k.entry(), -75);
        type_keys(&mut k, "D");
        assert_eq!(k.entry(), 75);
        // Far too many digits saturate instead of wrapping into a valid-looking number.
        type_keys(&mut k, "*99999999999999");
        assert_eq!(k.entry(), i32::MAX);
        assert!(matches!(type_keys(&mut k, "#").last(), Some(KeyOutcome::Refused { .. })));
        assert_eq!(type_keys(&mut k, "20#").last(), Some(&KeyOutcome::Set { motor: Motor::Both, rad_s: 20.0 }));
    }
}
