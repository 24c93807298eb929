//! Gains and setpoints per motor, each write confirmed by the robot's read-back.

use egui::{Color32, RichText, TextEdit, Ui};
use protocol::{Motor, Params};

use super::Intent;
use station::link::Command;
use station::store::{CommandRecord, CommandState};

/// What the user is typing, per motor (index 0 = motor 1 = left).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GainsForm {
    pub kp: [String; 2],
    pub ki: [String; 2],
    pub reference: [String; 2],
    /// Fields typed in and not yet taken by the robot, `[motor][kp, ki, reference]`: they keep
    /// what was typed; the others show the robot's read-back as it changes.
    pub edited: [[bool; 3]; 2],
    /// The value sent from an edited field, until the read-back shows it (then the field
    /// follows the robot again) or the write fails (then it stays, with the reason).
    sent: [[Option<f32>; 3]; 2],
}

/// What the panel shows.
#[derive(Debug, Clone, Copy)]
pub struct GainsState<'a> {
    pub params: Option<&'a Params>,
    pub recent: &'a [CommandRecord],
    pub enabled: bool,
    /// The robot's line follower is driving: it sets the wheel references every tick.
    pub line_following: bool,
}

const MOTORS: [Motor; 2] = [Motor::Left, Motor::Right];
const EDITED: Color32 = Color32::from_rgb(240, 200, 80);
/// A gain or reference field's width: room for "10.000" and a sign.
const FIELD_W: f32 = 56.0;

fn parse(field: &str, what: &str) -> Result<f32, String> {
    field.trim().replace(',', ".").parse::<f32>().map_err(|_| format!("{what}: “{}” is not a number", field.trim()))
}

/// The last write of this row: its gains (`gains`) or its reference.
fn last_write(recent: &[CommandRecord], motor: Motor, gains: bool) -> Option<&CommandRecord> {
    recent.iter().rev().find(|r| match r.cmd {
        Command::SetGains { motor: m, .. } => gains && m == motor,
        Command::SetReference { motor: m, .. } => !gains && m == motor,
        _ => false,
    })
}

/// Why the last write of this row (gains, or the reference) failed, if it did.
fn refusal(recent: &[CommandRecord], motor: Motor, gains: bool) -> Option<String> {
    match &last_write(recent, motor, gains)?.state {
        CommandState::Failed(f) => Some(f.to_string()),
        _ => None,
    }
}

/// [`refusal`], while the row's fields still hold the refused values: once the user has
/// typed another value, the old reason no longer applies to it.
fn stale_free_refusal(recent: &[CommandRecord], motor: Motor, gains: bool, fields: [&str; 3]) -> Option<String> {
    let last = last_write(recent, motor, gains)?;
    let CommandState::Failed(f) = &last.state else { return None };
    let holds = |text: &str, v: f32| parse(text, "").is_ok_and(|x| x == v);
    let still = match last.cmd {
        Command::SetGains { kp, ki, .. } => holds(fields[0], kp) && holds(fields[1], ki),
        Command::SetReference { rad_s, .. } => holds(fields[2], rad_s),
        _ => false,
    };
    still.then(|| f.to_string())
}

impl GainsForm {
    /// Fields nobody is editing show the robot's values; a sent value that the robot now
    /// holds ends its field's editing.
    fn follow(&mut self, p: &Params, recent: &[CommandRecord]) {
        for (m, motor) in MOTORS.into_iter().enumerate() {
            let robot = [p.kp[m], p.ki[m], p.reference_rad_s[m]];
            let failed = [refusal(recent, motor, true), refusal(recent, motor, false)];
            for i in 0..3 {
                if let Some(v) = self.sent[m][i] {
                    if (v - robot[i]).abs() <= 1e-6 * v.abs().max(1.0) {
                        self.edited[m][i] = false;
                        self.sent[m][i] = None;
                    } else if failed[usize::from(i == 2)].is_some() {
                        self.sent[m][i] = None;
                    }
                }
                if !self.edited[m][i] {
                    let field = match i {
                        0 => &mut self.kp[m],
                        1 => &mut self.ki[m],
                        _ => &mut self.reference[m],
                    };
                    *field = robot[i].to_string();
                }
            }
        }
    }
}

/// The Gains panel: per motor kp, ki and reference with their set buttons and what is wrong
/// with each row, anti-windup, then what the robot reports and the writes sent lately.
pub fn gains_ui(ui: &mut Ui, form: &mut GainsForm, state: &GainsState<'_>) -> Option<Intent> {
    let mut intent = None;
    if let Some(p) = state.params {
        form.follow(p, state.recent);
    }
    ui.heading("Gains and setpoints");
    let mut error = None;
    let mut notes = Vec::new();
    ui.add_enabled_ui(state.enabled, |ui| {
        // Every column at least a field's width: a grid column takes the width its widgets
        // used the frame before, and the ki column (fields only, no button under them) never
        // grew past its first frame's, which clipped the ki fields.
        egui::Grid::new("gains").num_columns(4).striped(true).min_col_width(FIELD_W + 4.0).show(ui, |ui| {
            ui.label("");
            let headers = [ui.label("kp").id, ui.label("ki").id, ui.label("reference [rad/s]").id];
            ui.end_row();
            for (m, motor) in MOTORS.into_iter().enumerate() {
                let row = ui.label(protocol::Wheel::from_index(m).map_or("motor", protocol::Wheel::label)).id;
                fields_row(ui, form, m, row, headers);
                ui.end_row();
                ui.label("");
                if ui.button(format!("set gains {}", m + 1)).clicked() {
                    match (parse(&form.kp[m], "kp"), parse(&form.ki[m], "ki")) {
                        (Ok(kp), Ok(ki)) => {
                            intent = Some(Intent::Send(Command::SetGains { motor, kp, ki }));
                            form.sent[m][0] = form.edited[m][0].then_some(kp);
                            form.sent[m][1] = form.edited[m][1].then_some(ki);
                        }
                        (Err(e), _) | (_, Err(e)) => error = Some(e),
                    }
                }
                ui.label("");
                if ui.button(format!("set reference {}", m + 1)).clicked() {
                    match parse(&form.reference[m], "reference") {
                        Ok(rad_s) => {
                            intent = Some(Intent::Send(Command::SetReference { motor, rad_s }));
                            form.sent[m][2] = form.edited[m][2].then_some(rad_s);
                        }
                        Err(e) => error = Some(e),
                    }
                }
                ui.end_row();
                notes.extend(row_note(form, state, m, motor));
            }
        });
        for n in &notes {
            ui.colored_label(Color32::RED, n);
        }
        let mut aw = state.params.is_none_or(|p| p.anti_windup);
        if ui.checkbox(&mut aw, "anti-windup (back-calculation)").changed() {
            intent = Some(Intent::Send(Command::SetAntiWindup(aw)));
        }
    });
    if let Some(e) = error {
        ui.colored_label(Color32::RED, e);
    }
    ui.separator();
    readback_ui(ui, state.params, state.line_following);
    ui.separator();
    recent_ui(ui, state.recent);
    intent
}

/// One motor's kp, ki and reference fields, labelled by the row and the column headers (so
/// named "motor 1 (left) kp" etc. for screen readers and UI tests); an edited field is coloured
/// until the robot takes it.
fn fields_row(ui: &mut Ui, form: &mut GainsForm, m: usize, row: egui::Id, headers: [egui::Id; 3]) {
    let edited = form.edited[m];
    let fields = [(&mut form.kp[m], "kp"), (&mut form.ki[m], "ki"), (&mut form.reference[m], "ref")];
    let mut changed = [false; 3];
    for (i, ((text, salt), header)) in fields.into_iter().zip(headers).enumerate() {
        let mut edit = TextEdit::singleline(text).desired_width(FIELD_W).id_salt((salt, m));
        if edited[i] {
            edit = edit.text_color(EDITED);
        }
        let r = ui.add(edit).labelled_by(row).labelled_by(header);
        let r = if edited[i] { r.on_hover_text("edited: not yet taken by the robot") } else { r };
        changed[i] = r.changed();
    }
    for (i, c) in changed.into_iter().enumerate() {
        form.edited[m][i] |= c;
    }
}

/// What is wrong with motor `m`'s row, to show beside it: a field that is not a number (as it
/// is typed), or why the robot or the station refused the last write; `None` when nothing is.
fn row_note(form: &GainsForm, state: &GainsState<'_>, m: usize, motor: Motor) -> Option<String> {
    let typed = [("kp", &form.kp[m], 0), ("ki", &form.ki[m], 1), ("reference", &form.reference[m], 2)];
    let bad: Vec<String> = typed
        .iter()
        .filter(|(_, t, i)| form.edited[m][*i] && parse(t, "").is_err())
        .map(|(w, t, _)| format!("{w}: “{}” is not a number", t.trim()))
        .collect();
    // A refusal is shown while its fields still hold the refused (edited) value.
    let [kp_edited, ki_edited, reference_edited] = form.edited[m];
    let refused: Vec<String> = [("gains", true, kp_edited || ki_edited), ("reference", false, reference_edited)]
        .into_iter()
        .filter(|(_, _, edited)| *edited)
        .filter_map(|(w, g, _)| {
            let fields = [form.kp[m].as_str(), form.ki[m].as_str(), form.reference[m].as_str()];
            stale_free_refusal(state.recent, motor, g, fields).map(|why| format!("{w} {why}"))
        })
        .collect();
    (!bad.is_empty() || !refused.is_empty()).then(|| {
        let all: Vec<String> = bad.into_iter().chain(refused).collect();
        format!("{}: {}", protocol::Wheel::from_index(m).map_or("motor", protocol::Wheel::label), all.join("; "))
    })
}

/// What the robot says it holds: the only truth about its gains.
fn readback_ui(ui: &mut Ui, params: Option<&Params>, line_following: bool) {
    ui.label(RichText::new("Read-back from the robot").strong());
    let Some(p) = params else {
        ui.label("– (no Params received yet)");
        return;
    };
    for m in 0..2 {
        // While the line follower drives, the held reference is not what the wheel follows.
        let reference = if line_following {
            "reference: the line follower's".to_owned()
        } else {
            format!("reference {:.2} rad/s", p.reference_rad_s[m])
        };
        ui.monospace(format!("motor {}: kp {:.3}  ki {:.3}  {reference}", m + 1, p.kp[m], p.ki[m]));
    }
    if line_following {
        ui.small("The line follower sets both wheel references every tick (the plots draw them).");
    }
    ui.monospace(format!("anti-windup {}", if p.anti_windup { "on" } else { "off" }));
}

/// One line of the Writes list: a command and what became of it, with the repeats folded in
/// (an experiment's keep-alive "stream on" every 200 ms would otherwise push everything else
/// down the panel).
#[derive(Debug, Clone, PartialEq)]
pub struct WriteRow {
    /// The seq of the newest and the oldest write the row stands for.
    pub seqs: (Option<u16>, Option<u16>),
    pub cmd: String,
    pub outcome: String,
    pub color: Color32,
    pub count: usize,
}

/// The newest `rows` lines of `recent` (newest first), consecutive writes of the same
/// command with the same outcome folded into one.
pub fn write_rows(recent: &[CommandRecord], rows: usize) -> Vec<WriteRow> {
    let mut out: Vec<WriteRow> = Vec::new();
    for r in recent.iter().rev() {
        let (outcome, color) = match &r.state {
            CommandState::Sending { attempt: 1 } => ("waiting for ack".to_owned(), Color32::GRAY),
            CommandState::Sending { attempt } => (format!("resent ({attempt}. try)"), Color32::YELLOW),
            CommandState::Confirmed { attempts: 1 } => ("confirmed".to_owned(), Color32::GREEN),
            CommandState::Confirmed { attempts } => (format!("confirmed after {attempts} tries"), Color32::GREEN),
            CommandState::Failed(f) => (f.to_string(), Color32::RED),
        };
        let cmd = r.cmd.to_string();
        if let Some(last) = out.last_mut().filter(|l| l.cmd == cmd && l.outcome == outcome) {
            last.count += 1;
            last.seqs.1 = r.seq;
            continue;
        }
        if out.len() == rows {
            break;
        }
        out.push(WriteRow { seqs: (r.seq, r.seq), cmd, outcome, color, count: 1 });
    }
    out
}

fn recent_ui(ui: &mut Ui, recent: &[CommandRecord]) {
    ui.label(RichText::new("Writes").strong());
    if recent.is_empty() {
        ui.label("–");
    }
    for row in write_rows(recent, 6) {
        let seq = |s: Option<u16>| s.map_or_else(|| "–".to_owned(), |s| format!("#{s}"));
        let seqs = if row.count > 1 {
            format!("{}–{}", seq(row.seqs.1), seq(row.seqs.0))
        } else {
            format!("{:>3}", seq(row.seqs.0))
        };
        ui.horizontal_wrapped(|ui| {
            ui.monospace(format!("{seqs} {}", row.cmd));
            ui.colored_label(row.color, row.outcome);
            if row.count > 1 {
                ui.weak(format!("×{}", row.count));
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(seq: u16, cmd: Command, state: CommandState) -> CommandRecord {
        CommandRecord { cmd, seq: Some(seq), state }
    }

    /// Issue #23 item 10: 30 keep-alives during an experiment fold into one line, so the gain
    /// written before them is still in the list.
    #[test]
    fn repeated_writes_fold_into_one_line() {
        let ok = CommandState::Confirmed { attempts: 1 };
        let mut recent = vec![write(1, Command::SetGains { motor: Motor::Left, kp: 2.0, ki: 3.0 }, ok.clone())];
        recent.extend((2..32).map(|s| write(s, Command::Stream(true), ok.clone())));
        recent.push(write(32, Command::Stream(true), CommandState::Sending { attempt: 1 }));
        let rows = write_rows(&recent, 6);
        assert_eq!(rows.len(), 3, "{rows:?}");
        assert_eq!((rows[0].count, rows[0].outcome.as_str()), (1, "waiting for ack"));
        assert_eq!((rows[1].count, rows[1].seqs, rows[1].outcome.as_str()), (30, (Some(31), Some(2)), "confirmed"));
        assert!(rows[2].cmd.contains("gains") || rows[2].cmd.contains("kp"), "{:?}", rows[2]);
        // Different commands are never folded, and the list stops at its length.
        let keys: Vec<CommandRecord> = (0..10)
            .map(|s| {
                let k = if s % 2 == 0 { protocol::Key::Digit1 } else { protocol::Key::Digit2 };
                write(s, Command::Key(k), ok.clone())
            })
            .collect();
        assert_eq!(write_rows(&keys, 6).len(), 6);
    }

    /// Issue #23 item 10: a refused gain's reason shows while the field holds the refused
    /// value, and goes once the user has typed another.
    #[test]
    fn a_refusal_is_said_only_while_the_refused_value_is_there() {
        let refused = CommandState::Failed(station::link::Failure::Refused(protocol::Status::OutOfRange));
        let recent = [write(3, Command::SetGains { motor: Motor::Left, kp: 500.0, ki: 1.0 }, refused)];
        let why = stale_free_refusal(&recent, Motor::Left, true, ["500", "1", "0"]);
        assert!(why.is_some());
        assert_eq!(stale_free_refusal(&recent, Motor::Left, true, ["5", "1", "0"]), None, "fixed: no stale reason");
        assert_eq!(stale_free_refusal(&recent, Motor::Right, true, ["500", "1", "0"]), None, "another motor");
    }
}
