//! Value parsers clap calls for the flags: each says what it expected, with an example.

use protocol::{Key, Motor};
use station::analysis::tune::Target;

pub fn parse_key(s: &str) -> Result<Key, String> {
    let mut chars = s.chars();
    match (chars.next().and_then(Key::from_char), chars.next()) {
        (Some(k), None) => Ok(k),
        _ => Err(format!("“{s}” is not a key: use 0–9, *, #, A, B, C or D")),
    }
}

pub fn parse_motor(s: &str) -> Result<Motor, String> {
    Motor::parse(s).map_err(|e| format!("“{}” is {e}", s.trim()))
}

pub fn parse_number(s: &str) -> Result<f32, String> {
    let v: f32 = s.trim().parse().map_err(|_| format!("“{s}” is not a number"))?;
    if v.is_finite() { Ok(v) } else { Err(format!("“{s}” is not a finite number")) }
}

pub fn parse_reference(s: &str) -> Result<(Motor, f32), String> {
    let (m, v) = s.split_once('=').ok_or_else(|| format!("“{s}”: expected MOTOR=RAD_S, e.g. left=10"))?;
    Ok((parse_motor(m)?, parse_number(v)?))
}

pub fn parse_gains(s: &str) -> Result<(Motor, f32, f32), String> {
    let (m, v) = s.split_once('=').ok_or_else(|| format!("“{s}”: expected MOTOR=KP,KI, e.g. right=3.6,6.9"))?;
    let (kp, ki) = v.split_once(',').ok_or_else(|| format!("“{s}”: expected MOTOR=KP,KI, e.g. right=3.6,6.9"))?;
    Ok((parse_motor(m)?, parse_number(kp)?, parse_number(ki)?))
}

pub fn parse_four_gains(s: &str) -> Result<([f32; 2], [f32; 2]), String> {
    let v: Vec<f32> = s.split(',').map(parse_number).collect::<Result<_, _>>()?;
    match v[..] {
        [kp1, ki1, kp2, ki2] => Ok(([kp1, kp2], [ki1, ki2])),
        _ => Err(format!("“{s}”: expected four numbers KP1,KI1,KP2,KI2, e.g. 3.98,10,3.6,6.9")),
    }
}

pub fn parse_on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" | "true" | "1" => Ok(true),
        "off" | "false" | "0" => Ok(false),
        _ => Err(format!("“{s}”: use on or off")),
    }
}

/// `LO:HI`, two numbers with LO < HI: a range of speeds.
pub fn parse_range(s: &str) -> Result<[f64; 2], String> {
    let bad = || format!("“{s}”: expected LO:HI, e.g. 9:12");
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let (lo, hi) = (a.trim().parse::<f64>().map_err(|_| bad())?, b.trim().parse::<f64>().map_err(|_| bad())?);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad());
    }
    Ok([lo, hi])
}

/// `phase_margin_deg=D,gain_margin_db=G,oscillation_rad_s=W,clamped_s=S`, as
/// [`station::analysis::gate::parse_limits`].
pub fn parse_gate(s: &str) -> Result<station::analysis::gate::GateLimits, String> {
    station::analysis::gate::parse_limits(s).map_err(|e| e.to_string())
}

/// `settle_s=S,overshoot_pct=P,step=FROM:TO`, as [`station::analysis::tune::parse_target`].
pub fn parse_target(s: &str) -> Result<Target, String> {
    station::analysis::tune::parse_target(s).map_err(|e| e.to_string())
}

/// A MATLAB file's layout: the course stream's (`w1,w2,u1,u2`, …) or `w1,w2,line`, the line
/// sensor's byte in the second pair — read as the speeds and, where the byte is one, line
/// ticks (the reader's `w1,w2,_,_`).
pub fn parse_mat_layout(s: &str) -> Result<protocol::legacy::Layout, String> {
    let squashed: String = s.chars().filter(|c| !c.is_whitespace()).collect();
    let s = if squashed == "w1,w2,line" { "w1,w2,_,_" } else { s };
    s.parse().map_err(|e| format!("“{s}”: {e}"))
}

/// `--plan`: one of [`PlanKind::ALL`](station::experiment::plan::PlanKind::ALL) by name, so
/// `--help` lists every plan the runner knows, from the list itself.
pub fn plan_parser() -> impl clap::builder::TypedValueParser<Value = station::experiment::plan::PlanKind> {
    use clap::builder::TypedValueParser as _;
    use station::experiment::plan::PlanKind;
    clap::builder::PossibleValuesParser::new(PlanKind::ALL.map(PlanKind::name)).try_map(|s| s.parse::<PlanKind>())
}

pub fn parse_align(s: &str) -> Result<station::compare::Align, String> {
    s.parse().map_err(|e: station::compare::AlignError| e.to_string())
}

/// One wheel: 1 (left) or 2 (right); `both` is not one.
pub fn parse_wheel(s: &str) -> Result<protocol::Wheel, String> {
    match parse_motor(s)? {
        Motor::Left => Ok(protocol::Wheel::Left),
        Motor::Right => Ok(protocol::Wheel::Right),
        Motor::Both => Err(format!("“{}”: one motor, 1 (left) or 2 (right), not both", s.trim())),
    }
}

/// `K,T,L`: a first-order-plus-delay model's gain (rad/s/V), time constant (s) and delay (s).
pub fn parse_plant(s: &str) -> Result<(f64, f64, f64), String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?} is not a model: expected gain,time constant,delay, e.g. 2.668,0.47,0.0636"))?;
    match v[..] {
        [k, t, l] if k > 0.0 && t > 0.0 && l >= 0.0 && k.is_finite() && t.is_finite() && l.is_finite() => Ok((k, t, l)),
        [_, _, _] => Err(format!("{s:?}: the gain and time constant must be above 0, the delay at least 0")),
        _ => Err(format!("{s:?} is not a model: expected three numbers, gain,time constant,delay")),
    }
}
