//! The report laid out: one list of blocks (headings, paragraphs, tables) rendered as
//! Markdown and as HTML, so the two hold the same content, and each table as a CSV of its
//! own. Nothing here depends on the clock or the machine: the same files give the same bytes.

use std::path::{Path, PathBuf};

use super::LabReport;
use crate::analysis::AnalysisError;

mod lab2;
use lab2::open_loop_blocks;

/// A piece of the report.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    Heading(u8, String),
    Para(String),
    /// A table: its CSV's name, the header and the rows.
    Table {
        csv: &'static str,
        header: Vec<&'static str>,
        rows: Vec<Vec<String>>,
    },
    /// A figure: its PNG's name in the report's folder, the alternative text and the caption.
    Figure {
        png: String,
        alt: String,
        caption: String,
    },
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "—".to_owned(), |v| format!("{v:.digits$}"))
}

fn fit(before: Option<f64>, after: Option<f64>) -> String {
    let p = |x: Option<f64>| x.map_or_else(|| "not scored".to_owned(), |v| format!("{v:.1} %"));
    format!("{} → {}", p(before), p(after))
}

/// The report as blocks, in the order it reads.
pub fn blocks(r: &LabReport) -> Vec<Block> {
    let mut b = vec![
        Block::Heading(1, "Lab report from the recordings".into()),
        Block::Para(format!(
            "Made by groundstation {} with `{}`. Every number names the file it came from; the provenance at the \
             end lists every file given.",
            r.provenance.version, r.provenance.command
        )),
    ];
    b.extend(open_loop_blocks(r));
    b.extend(averaged_blocks(r));
    b.extend(gap_blocks(r));
    b.extend(built_in_blocks(r));
    b.extend(design_blocks(r));
    b.extend(pairs_blocks(r));
    b.extend(laps_blocks(r));
    b.extend(omitted_and_provenance_blocks(r));
    b
}

/// The PNG of the report's pair `i`.
fn pair_png(i: usize) -> String {
    format!("pair_{}.png", i + 1)
}

/// The drive mode as the lab writes it, or a dash where the run does not say.
fn mode_cell(m: Option<crate::recorded::DriveMode>) -> String {
    m.map_or_else(|| "—".to_owned(), |m| m.label().to_owned())
}

/// The gap: each effect named, its parameters and fit.
fn gap_blocks(r: &LabReport) -> Vec<Block> {
    let mut b = Vec::new();
    if !r.gap.is_empty() {
        b.push(Block::Heading(2, "The gap: what the first-order simulation gets wrong".into()));
        b.push(Block::Para(
            "Each effect the analysis names on these runs, with its parameters' 95 % intervals and the held-out fit \
             without and with it. Runs from another session (another battery, another load) are analysed apart, and so are runs of each drive mode."
                .into(),
        ));
        let rows = r
            .gap
            .iter()
            .map(|g| {
                vec![
                    g.session.to_string(),
                    mode_cell(g.drive_mode),
                    g.motor.to_string(),
                    g.effect.to_owned(),
                    g.parameters.join(", "),
                    fit(g.fit_before_percent, g.fit_after_percent),
                ]
            })
            .collect();
        b.push(Block::Table {
            csv: "gap.csv",
            header: vec!["session", "driver", "motor", "effect", "parameters", "fit"],
            rows,
        });
        for g in &r.gap {
            b.push(Block::Para(format!("Session {}, {}: {}", g.session, g.effect, g.sentence)));
        }
    }
    if !r.verdicts.is_empty() {
        b.push(Block::Heading(3, "Every effect considered".into()));
        b.push(Block::Para(
            "Each effect the analysis looks for, with its verdict: named (above), undecided (the runs can neither \
             confirm nor rule it out, and the experiment that would decide it), or not seen (tested, and the test that \
             rules it out)."
                .into(),
        ));
        let rows = r
            .verdicts
            .iter()
            .map(|v| {
                vec![
                    v.session.to_string(),
                    mode_cell(v.drive_mode),
                    v.motor.to_string(),
                    v.effect.to_owned(),
                    v.verdict.to_owned(),
                    v.reason.clone(),
                    v.suggestion.clone().unwrap_or_default(),
                ]
            })
            .collect();
        b.push(Block::Table {
            csv: "verdicts.csv",
            header: vec![
                "session",
                "driver",
                "motor",
                "effect",
                "verdict",
                "why",
                "the experiment that would decide it",
            ],
            rows,
        });
    }
    b
}

/// Lab 3: the closed-loop pairs, compared at each step.
fn pairs_blocks(r: &LabReport) -> Vec<Block> {
    let mut b = Vec::new();
    if !r.pairs.is_empty() {
        b.push(Block::Heading(2, "Closed loop (Lab 3)".into()));
        b.push(Block::Para(
            "Each pair aligned at each reference step both runs have and compared as `groundstation compare` does: \
             B − A, and the interval the true difference lies in given the encoder's counts and the noise."
                .into(),
        ));
        let rows = r
            .pairs
            .iter()
            .flat_map(|p| {
                let head = [p.kind.to_owned(), p.a.clone(), p.b.clone(), p.motor.to_string(), p.step.to_string()];
                if let Some(why) = &p.missing {
                    return vec![head.into_iter().chain([why.clone(), String::new(), String::new()]).collect()];
                }
                p.differences
                    .iter()
                    .map(|d| {
                        let side = |x: Option<f64>| x.map_or_else(|| "unbounded".to_owned(), |v| format!("{v:+.3}"));
                        head.iter()
                            .cloned()
                            .chain([
                                d.metric.to_owned(),
                                format!("{:+.3}", d.value),
                                format!("{} … {}", side(d.interval[0]), side(d.interval[1])),
                            ])
                            .collect()
                    })
                    .collect()
            })
            .collect();
        b.push(Block::Table {
            csv: "pairs.csv",
            header: vec!["pair", "A", "B", "motor", "step", "metric", "B − A", "interval"],
            rows,
        });
        for (i, p) in r.pairs.iter().enumerate().filter(|(_, p)| p.figure.is_some()) {
            b.push(Block::Figure {
                png: pair_png(i),
                alt: format!("{} against {}, motor {}, step {}", p.b, p.a, p.motor, p.step),
                caption: format!(
                    "{} pair, motor {}, step {}: A {} and B {} aligned at the step, speed and voltage.",
                    p.kind, p.motor, p.step, p.a, p.b
                ),
            });
        }
    }
    b
}

/// Lab 4: Table 7, each lap file and its laps.
fn laps_blocks(r: &LabReport) -> Vec<Block> {
    let mut b = Vec::new();
    if !r.laps.is_empty() {
        b.push(Block::Heading(2, "Line following (Lab 4)".into()));
        b.push(Block::Para(
            "Table 7's figures: lap 0 is the whole run as the lab's script gives it (mean wheel speed ω̄, r·ω̄, \
             r·ω̄·T), then each lap found."
                .into(),
        ));
        let rows = r
            .laps
            .iter()
            .map(|l| {
                vec![
                    l.file.clone(),
                    mode_cell(l.drive_mode),
                    if l.lap == 0 { "whole run".into() } else { l.lap.to_string() },
                    format!("{:.2}", l.duration_s),
                    format!("{:.2}", l.mean_wheel_speed_rad_s),
                    format!("{:.3}", l.mean_speed_m_s),
                    format!("{:.2}", l.distance_m),
                ]
            })
            .collect();
        b.push(Block::Table {
            csv: "laps.csv",
            header: vec![
                "file",
                "driver",
                "lap",
                "time [s]",
                "mean wheel speed [rad/s]",
                "mean speed [m/s]",
                "distance [m]",
            ],
            rows,
        });
    }
    b
}

/// What was left out and why, then where every number came from.
fn omitted_and_provenance_blocks(r: &LabReport) -> Vec<Block> {
    let mut b = Vec::new();
    if !r.omitted.is_empty() {
        b.push(Block::Heading(2, "Left out".into()));
        for o in &r.omitted {
            b.push(Block::Para(format!("{}: {}.", o.section, o.reason)));
        }
    }
    b.push(Block::Heading(2, "Provenance".into()));
    let rows = r
        .provenance
        .files
        .iter()
        .map(|f| {
            let read = if f.read { "read".into() } else { "not read".into() };
            vec![f.file.clone(), read, f.reason.clone(), gains_text(f.gains.as_ref())]
        })
        .collect();
    let header = vec!["file", "read", "as, or why not", "gains (the robot's last read-back)"];
    b.push(Block::Table { csv: "provenance.csv", header, rows });
    b
}

fn span(i: Option<[f64; 2]>, digits: usize) -> String {
    i.map_or_else(|| "—".to_owned(), |[lo, hi]| format!("{lo:.digits$}–{hi:.digits$}"))
}

/// Table 5: the averaged model per motor, with its intervals and the runs it came from.
fn averaged_blocks(r: &LabReport) -> Vec<Block> {
    let Some(first) = r.averaged.first() else { return Vec::new() };
    let mut b = vec![
        Block::Heading(2, "The averaged model (Table 5)".into()),
        Block::Para(format!(
            "The single-motor rows above whose steady speed lies in {}–{} rad/s, averaged as the lab did; each \
             interval is the mean's 95 % (Student's t over the runs).",
            first.range_rad_s[0], first.range_rad_s[1]
        )),
    ];
    let rows = r
        .averaged
        .iter()
        .map(|a| {
            let i = a.intervals.as_ref();
            vec![
                a.motor.to_string(),
                format!("{:.3}", a.mu),
                span(i.map(|i| i.mu), 3),
                format!("{:.3}", a.t_s),
                span(i.map(|i| i.t_s), 3),
                format!("{:.3}", a.tau_s),
                span(i.map(|i| i.tau_s), 3),
                a.runs.join(" "),
            ]
        })
        .collect();
    b.push(Block::Table {
        csv: "averaged.csv",
        header: vec!["motor", "μ [rad/s/V]", "μ 95 %", "T [s]", "T 95 %", "τ [s]", "τ 95 %", "runs"],
        rows,
    });
    b
}

/// The built-in robot beside each open-loop step: the simulation the station offers, driven by
/// the run's own voltages.
fn built_in_blocks(r: &LabReport) -> Vec<Block> {
    let rows: Vec<Vec<String>> = r
        .steps()
        .filter_map(|s| {
            let t = s.built_in.as_ref()?;
            let off = 100.0 * (t.omega_rad_s - s.omega_rad_s) / s.omega_rad_s.abs().max(1e-9);
            Some(vec![
                s.file.clone(),
                s.motor.to_string(),
                format!("{:.2}", s.input_v),
                format!("{:.2}", s.omega_rad_s),
                format!("{:.2}", t.omega_rad_s),
                format!("{off:+.1} %"),
                opt(s.t_s, 3),
                opt(t.t_s, 3),
            ])
        })
        .collect();
    if rows.is_empty() {
        return Vec::new();
    }
    vec![
        Block::Heading(3, "The built-in robot beside each run".into()),
        Block::Para(
            "The station's simulated lab robot (dead zone, ceiling, ripple, encoder counts), driven by each run's own \
             voltages: its steady speed and tangent T over the same hold, beside the run's."
                .into(),
        ),
        Block::Table {
            csv: "built_in.csv",
            header: vec!["file", "motor", "u [V]", "ω [rad/s]", "built-in ω [rad/s]", "off", "T [s]", "built-in T [s]"],
            rows,
        },
    ]
}

/// Overshoot, settling and IAE of a step, or "—".
fn step_text(m: Option<&crate::analysis::steps::StepMetrics>) -> String {
    let Some(m) = m else { return "—".to_owned() };
    let settled = if m.settled { format!("{} s", opt(m.settling_s, 2)) } else { "never".to_owned() };
    format!("{} % / {settled} / {:.2}", opt(m.overshoot_percent, 1), m.iae)
}

/// Table 6: each design's gains, what it was designed on, its predicted steps and margins,
/// and the measured step where a run used it.
fn design_blocks(r: &LabReport) -> Vec<Block> {
    if r.designs.is_empty() {
        return Vec::new();
    }
    let mut b = vec![
        Block::Heading(2, "PI design (Table 6)".into()),
        Block::Para(format!(
            "Each design's step {} → {} rad/s as predicted on the linear model it came from and on the extended \
             model the analysis fitted (dead zone, ceiling, ripple behind the firmware's PI, ±6 V clamp and \
             anti-windup), as overshoot / settling / IAE; the phase margin is of the linear model sampled as the \
             robot runs the loop. Ziegler–Nichols is the lab's Eqs 2–3; the margin design is pidtune's rule (the \
             PI's zero at a crossover with 60°), which gives the lab's 0.54/2.07 on its Table 5 model.",
            super::designs::DESIGN_STEP.from_rad_s,
            super::designs::DESIGN_STEP.to_rad_s
        )),
    ];
    let rows = r
        .designs
        .iter()
        .map(|d| {
            vec![
                d.motor.to_string(),
                d.design.to_owned(),
                opt(d.kp, 3),
                opt(d.ki, 3),
                d.designed_on.clone(),
                step_text(d.predicted_linear.as_ref()),
                step_text(d.predicted_extended.as_ref()),
                opt(d.margins.as_ref().and_then(|m| m.phase_margin_deg), 0),
                match (&d.measured, &d.measured_in) {
                    // The step it was measured at: the predicted one is 0 → 10 rad/s, a run may hold
                    // only another, and its IAE scales with the step.
                    (Some(m), Some(f)) => {
                        format!("{} ({f}, {:.1} → {:.1} rad/s)", step_text(Some(m)), m.from_rad_s, m.to_rad_s)
                    }
                    // Why not is in the notes below: no run used the gains, or none records a step.
                    _ => "—".to_owned(),
                },
            ]
        })
        .collect();
    b.push(Block::Table {
        csv: "designs.csv",
        header: vec![
            "motor",
            "design",
            "kp",
            "ki",
            "designed on",
            "linear model",
            "extended model",
            "phase margin [°]",
            "measured",
        ],
        rows,
    });
    let notes: Vec<String> = r
        .designs
        .iter()
        .filter_map(|d| d.note.as_ref().map(|n| format!("motor {} {}: {n}.", d.motor, d.design)))
        .collect();
    if !notes.is_empty() {
        b.push(Block::Para(notes.join(" ")));
    }
    b
}

/// `kp 3.98 / 3.6, ki 10 / 6.9, anti-windup on` (motor 1 / motor 2), or why there are none.
fn gains_text(g: Option<&crate::runs::Gains>) -> String {
    match g {
        Some(g) => format!(
            "kp {} / {}, ki {} / {}, anti-windup {}",
            g.kp[0],
            g.kp[1],
            g.ki[0],
            g.ki[1],
            if g.anti_windup { "on" } else { "off" }
        ),
        None => "not in the file".into(),
    }
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The blocks as Markdown.
pub fn markdown(blocks: &[Block]) -> String {
    let mut out = String::new();
    for b in blocks {
        match b {
            Block::Heading(level, text) => out.push_str(&format!("{} {text}\n\n", "#".repeat(usize::from(*level)))),
            Block::Para(text) => out.push_str(&format!("{text}\n\n")),
            Block::Table { header, rows, .. } => {
                out.push_str(&format!("| {} |\n", header.join(" | ")));
                out.push_str(&format!("|{}\n", "---|".repeat(header.len())));
                for r in rows {
                    out.push_str(&format!("| {} |\n", r.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | ")));
                }
                out.push('\n');
            }
            Block::Figure { png, alt, caption } => {
                out.push_str(&format!("![{}]({png})\n\n*{caption}*\n\n", md_cell(alt)))
            }
        }
    }
    out
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The blocks as one HTML page.
pub fn html(blocks: &[Block]) -> String {
    let mut out = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Lab report</title><style>body{font-family:sans-serif;\
         max-width:70em;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}\
         </style></head><body>\n",
    );
    for b in blocks {
        match b {
            Block::Heading(level, text) => out.push_str(&format!("<h{level}>{}</h{level}>\n", esc(text))),
            Block::Para(text) => out.push_str(&format!("<p>{}</p>\n", esc(text))),
            Block::Table { header, rows, .. } => {
                out.push_str("<table><tr>");
                for h in header {
                    out.push_str(&format!("<th>{}</th>", esc(h)));
                }
                out.push_str("</tr>\n");
                for r in rows {
                    out.push_str("<tr>");
                    for c in r {
                        out.push_str(&format!("<td>{}</td>", esc(c)));
                    }
                    out.push_str("</tr>\n");
                }
                out.push_str("</table>\n");
            }
            Block::Figure { png, alt, caption } => out.push_str(&format!(
                "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
                esc(png),
                esc(alt).replace('"', "&quot;"),
                esc(caption)
            )),
        }
    }
    out.push_str("</body></html>\n");
    out
}

/// Writes `report.md`, `report.html` and a CSV per table into `dir`; gives the Markdown's path.
pub fn write(report: &LabReport, dir: &Path) -> Result<PathBuf, AnalysisError> {
    let io = |path: PathBuf| move |source| AnalysisError::Write { path: path.clone(), source };
    std::fs::create_dir_all(dir).map_err(io(dir.to_owned()))?;
    let b = blocks(report);
    let md = dir.join("report.md");
    std::fs::write(&md, markdown(&b)).map_err(io(md.clone()))?;
    let page = dir.join("report.html");
    std::fs::write(&page, html(&b)).map_err(io(page.clone()))?;
    for (i, p) in report.pairs.iter().enumerate() {
        if let Some(png) = p.figure.as_ref().and_then(|f| f.png(900, 480)) {
            let path = dir.join(pair_png(i));
            std::fs::write(&path, png).map_err(io(path.clone()))?;
        }
    }
    for f in &report.figures {
        // A figure that cannot be drawn (no font) is left out; its caption still says what it was.
        if let Some(png) = super::figures::draw(f) {
            let path = dir.join(&f.png);
            std::fs::write(&path, png).map_err(io(path.clone()))?;
        }
    }
    for block in &b {
        if let Block::Table { csv, header, rows } = block {
            let path = dir.join(csv);
            let fail = |e: csv::Error| AnalysisError::Write { path: path.clone(), source: e.into() };
            let mut w = csv::Writer::from_path(&path).map_err(fail)?;
            w.write_record(header).map_err(fail)?;
            for r in rows {
                w.write_record(r).map_err(fail)?;
            }
            w.flush().map_err(io(path.clone()))?;
        }
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_runs_gains_read_motor_1_then_motor_2() {
        let g = crate::runs::Gains { kp: [3.98, 3.6], ki: [10.0, 6.9], anti_windup: true };
        assert_eq!(super::gains_text(Some(&g)), "kp 3.98 / 3.6, ki 10 / 6.9, anti-windup on");
        assert_eq!(super::gains_text(None), "not in the file");
    }
}
