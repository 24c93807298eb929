//! One wheel, named three ways in one place: its index in every pair (0 = left), the number
//! the lab and the robot's keypad use (1 = left), and its label. Motor 1 is the left wheel.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::Motor;

/// One of the robot's two wheels (one motor each).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Wheel {
    /// Motor 1.
    Left,
    /// Motor 2.
    Right,
}

impl Wheel {
    pub const ALL: [Wheel; 2] = [Wheel::Left, Wheel::Right];

    /// Its index in a pair (`speed_rad_s[0]` is the left wheel's).
    pub const fn index(self) -> usize {
        match self {
            Wheel::Left => 0,
            Wheel::Right => 1,
        }
    }

    /// Its motor number, as the lab and the keypad (`B` motor 1, `C` motor 2) say it.
    pub const fn number(self) -> u8 {
        match self {
            Wheel::Left => 1,
            Wheel::Right => 2,
        }
    }

    /// "motor 1 (left)", "motor 2 (right)".
    pub const fn label(self) -> &'static str {
        match self {
            Wheel::Left => "motor 1 (left)",
            Wheel::Right => "motor 2 (right)",
        }
    }

    /// The wheel at index `i` of a pair.
    pub const fn from_index(i: usize) -> Option<Wheel> {
        match i {
            0 => Some(Wheel::Left),
            1 => Some(Wheel::Right),
            _ => None,
        }
    }

    /// The wheel of motor number `n` (1 or 2).
    pub const fn from_number(n: u8) -> Option<Wheel> {
        match n {
            1 => Some(Wheel::Left),
            2 => Some(Wheel::Right),
            _ => None,
        }
    }

    /// The other wheel.
    pub const fn other(self) -> Wheel {
        match self {
            Wheel::Left => Wheel::Right,
            Wheel::Right => Wheel::Left,
        }
    }
}

impl From<Wheel> for Motor {
    fn from(w: Wheel) -> Motor {
        match w {
            Wheel::Left => Motor::Left,
            Wheel::Right => Motor::Right,
        }
    }
}

impl core::fmt::Display for Wheel {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.label())
    }
}

/// Recorded and printed as its motor number, 1 or 2, as recordings always had it.
impl Serialize for Wheel {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(self.number())
    }
}

impl<'de> Deserialize<'de> for Wheel {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Wheel, D::Error> {
        let n = u8::deserialize(d)?;
        Wheel::from_number(n).ok_or_else(|| serde::de::Error::custom("a motor number is 1 (left) or 2 (right)"))
    }
}

#[cfg(feature = "schema")]
impl schemars::JsonSchema for Wheel {
    fn schema_name() -> alloc::borrow::Cow<'static, str> {
        "Wheel".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "description": "Motor number: 1 (left) or 2 (right).",
            "type": "integer",
            "enum": [1, 2]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_names_of_a_wheel_agree() {
        for w in Wheel::ALL {
            assert_eq!(Wheel::from_index(w.index()), Some(w));
            assert_eq!(Wheel::from_number(w.number()), Some(w));
            assert_eq!(usize::from(w.number()), w.index() + 1, "motor 1 is index 0");
            assert!(Motor::from(w).includes(w.index()));
            assert!(!Motor::from(w).includes(w.other().index()));
        }
        assert_eq!(Wheel::Left.label(), "motor 1 (left)");
        assert_eq!(Wheel::Right.label(), "motor 2 (right)");
        assert_eq!(Wheel::from_index(2), None);
        assert_eq!(Wheel::from_number(0), None);
    }
}
