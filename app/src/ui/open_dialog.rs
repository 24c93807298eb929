//! The "Open recording" dialog: every run in the recordings folder as `groundstation runs`
//! lists it (start, duration, source, plan, gains, drive mode; a file that cannot be read with
//! why), filtered by source, plan, motor and date; a click opens one run as a replay, ticks
//! pick several for the Compare view or one analysis. The folder is read on a thread of its own
//! (its index beside it makes the next time quick), so the window never waits on it.

use std::path::{Path, PathBuf};

use egui::{Color32, RichText, Ui};
use station::background::Background;
use station::runs::{ListError, Listing, RunEntry};

use super::Intent;

/// The dialog's state between frames.
#[derive(Debug)]
pub struct OpenDialog {
    pub open: bool,
    pub path: String,
    dir: PathBuf,
    reading: Option<Background<Result<Listing, ListError>>>,
    runs: Result<Vec<RunEntry>, String>,
    pub filter: Filter,
    /// The runs ticked for comparing, in the order ticked (A, B, C…).
    ticked: Vec<PathBuf>,
}

impl Default for OpenDialog {
    fn default() -> Self {
        OpenDialog {
            open: false,
            path: String::new(),
            dir: PathBuf::new(),
            reading: None,
            runs: Ok(Vec::new()),
            filter: Filter::default(),
            ticked: Vec::new(),
        }
    }
}

/// Which runs the list shows: `None` is any.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Filter {
    pub source: Option<String>,
    pub plan: Option<String>,
    /// 0 = motor 1: runs that drove it (an experiment on it, or a reference other than 0 it
    /// held).
    pub motor: Option<usize>,
    /// `YYYY-MM-DD`, UTC, of the run's start.
    pub date: Option<String>,
}

impl Filter {
    pub fn admits(&self, r: &RunEntry) -> bool {
        let motor_ok = self.motor.is_none_or(|m| {
            let named = r.plan_motor.as_deref().is_some_and(|pm| pm == "both" || pm == motor_name(m));
            named || r.references_rad_s[m].iter().any(|x| *x != 0.0)
        });
        self.source.as_ref().is_none_or(|s| &r.source == s)
            && self.plan.as_ref().is_none_or(|p| r.plan.as_ref() == Some(p))
            && motor_ok
            && self.date.as_ref().is_none_or(|d| date_of(r).is_some_and(|x| x == d))
    }
}

fn motor_name(m: usize) -> &'static str {
    if m == 0 { "left" } else { "right" }
}

fn date_of(r: &RunEntry) -> Option<&str> {
    r.start.as_deref().and_then(|s| s.get(..10))
}

impl OpenDialog {
    /// Opens the dialog on `dir`, reading it anew on a thread (`waker` wakes the window when
    /// the list is in).
    pub fn show(&mut self, dir: &Path, waker: station::link::Waker) {
        self.open = true;
        self.dir = dir.to_owned();
        let d = dir.to_owned();
        let list = move || {
            let mut listing = station::runs::list(&d)?;
            // Newest first, as the files were last written (a run's start has whole seconds).
            let modified = |f: &str| std::fs::metadata(d.join(f)).and_then(|m| m.modified()).ok();
            listing.runs.sort_by_cached_key(|r| std::cmp::Reverse(modified(&r.file)));
            Ok(listing)
        };
        match Background::spawn("runs-list", waker, list) {
            Ok(job) => self.reading = Some(job),
            Err(e) => self.runs = Err(format!("cannot read the folder: {e}")),
        }
    }

    /// Takes the listing in, once it is there.
    fn poll(&mut self) {
        let Some(job) = &self.reading else { return };
        let Some(done) = job.poll() else { return };
        self.reading = None;
        self.runs = match done {
            Ok(Ok(listing)) => Ok(listing.runs),
            Ok(Err(e)) => Err(e.to_string()),
            Err(_) => Err("the folder's listing stopped unexpectedly".into()),
        };
        let files: Vec<PathBuf> = self.runs.iter().flatten().map(|r| self.dir.join(&r.file)).collect();
        self.ticked.retain(|p| files.contains(p));
    }

    /// The runs listed, newest first (as their files were last written).
    pub fn runs(&self) -> &[RunEntry] {
        self.runs.as_deref().unwrap_or(&[])
    }

    pub fn reading(&self) -> bool {
        self.reading.is_some()
    }
}

/// The filters' combo boxes, each offering the values the listed runs have.
fn filters_ui(ui: &mut Ui, f: &mut Filter, runs: &[RunEntry]) {
    let distinct = |get: &dyn Fn(&RunEntry) -> Option<String>| {
        let mut v: Vec<String> = runs.iter().filter_map(get).collect();
        v.sort();
        v.dedup();
        v
    };
    let sources = distinct(&|r| Some(r.source.clone()).filter(|s| !s.is_empty()));
    let plans = distinct(&|r| r.plan.clone());
    let dates = distinct(&|r| date_of(r).map(str::to_owned));
    ui.horizontal_wrapped(|ui| {
        for (name, value, options) in
            [("source", &mut f.source, sources), ("plan", &mut f.plan, plans), ("date", &mut f.date, dates)]
        {
            let label = ui.label(name).id;
            egui::ComboBox::from_id_salt(("open filter", name))
                .selected_text(value.clone().unwrap_or_else(|| "any".into()))
                .show_ui(ui, |ui| {
                    ui.selectable_value(value, None, "any");
                    for o in options {
                        ui.selectable_value(value, Some(o.clone()), o);
                    }
                })
                .response
                .labelled_by(label);
        }
        let label = ui.label("motor").id;
        egui::ComboBox::from_id_salt(("open filter", "motor"))
            .selected_text(f.motor.map_or_else(|| "any".to_owned(), |m| format!("motor {}", m + 1)))
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut f.motor, None, "any");
                ui.selectable_value(&mut f.motor, Some(0), "motor 1");
                ui.selectable_value(&mut f.motor, Some(1), "motor 2");
            })
            .response
            .labelled_by(label);
    });
}

/// One run's line: what `runs` says of it, in a few words.
fn described(r: &RunEntry) -> String {
    if let Some(why) = &r.unreadable {
        return format!("{}: cannot be read ({why})", r.file);
    }
    let mut parts = vec![r.file.clone()];
    parts.push(r.start.as_deref().map_or_else(|| "no clock".to_owned(), |s| s.replace('T', " ").replace('Z', "")));
    parts.push(format!("{:.1} s", r.duration_s));
    parts.push(r.source.clone());
    if let Some(p) = &r.plan {
        parts.push(format!("{p} on {}", r.plan_motor.as_deref().unwrap_or("?")));
    }
    if let Some(g) = &r.gains {
        parts.push(format!(
            "kp {}/{} ki {}/{}{}",
            g.kp[0],
            g.kp[1],
            g.ki[0],
            g.ki[1],
            if g.anti_windup { "" } else { " no anti-windup" }
        ));
    }
    if let Some(d) = &r.drive_mode {
        parts.push(d.clone());
    }
    // What a recorded analysis found, by effect (the parameters are in `runs`).
    let effects: Vec<&str> = r
        .findings
        .iter()
        .flat_map(|f| f.split_once(": ").map_or("", |(_, rest)| rest).split("; "))
        .filter_map(|f| f.split(' ').next())
        .filter(|e| !e.is_empty())
        .collect();
    if !effects.is_empty() {
        let mut unique = effects.clone();
        unique.sort_unstable();
        unique.dedup();
        parts.push(format!("found {}", unique.join(", ")));
    }
    parts.join(" · ")
}

pub fn open_dialog_ui(ctx: &egui::Context, dialog: &mut OpenDialog) -> Option<Intent> {
    dialog.poll();
    let mut intent = None;
    let mut open = dialog.open;
    egui::Window::new("Open recording").open(&mut open).collapsible(false).show(ctx, |ui| {
        ui.label(RichText::new(format!("In {}:", dialog.dir.display())).strong());
        if dialog.reading() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("reading the folder…");
            });
        }
        if let Err(e) = &dialog.runs {
            ui.colored_label(Color32::from_rgb(200, 60, 60), e);
        }
        let reading = dialog.reading();
        // The list is borrowed beside the filter and the ticks, not copied every frame.
        let runs: &[RunEntry] = dialog.runs.as_deref().unwrap_or(&[]);
        filters_ui(ui, &mut dialog.filter, runs);
        let shown: Vec<&RunEntry> = runs.iter().filter(|r| dialog.filter.admits(r)).collect();
        if runs.is_empty() && !reading {
            ui.label("no recordings yet");
        } else if shown.len() < runs.len() {
            ui.small(format!("{} of {} runs match the filters", shown.len(), runs.len()));
        }
        egui::ScrollArea::vertical().max_height(260.0).show(ui, |ui| {
            for r in shown {
                let path = dialog.dir.join(&r.file);
                ui.horizontal(|ui| {
                    if r.unreadable.is_some() {
                        ui.label(RichText::new(described(r)).weak());
                        return;
                    }
                    let at = dialog.ticked.iter().position(|p| *p == path);
                    let mut on = at.is_some();
                    let tick = ui.checkbox(&mut on, "compare").on_hover_text("tick runs, then Compare ticked");
                    if tick.changed() {
                        match at {
                            Some(i) => drop(dialog.ticked.remove(i)),
                            None => dialog.ticked.push(path.clone()),
                        }
                    }
                    if ui.selectable_label(false, described(r)).on_hover_text("open as a replay").clicked() {
                        intent = Some(Intent::OpenReplay(path.clone()));
                    }
                });
            }
        });
        let n = dialog.ticked.len();
        let max = station::compare::MAX_RUNS;
        let compare = ui.add_enabled((1..=max).contains(&n), egui::Button::new(format!("Compare ticked ({n})")));
        ui.horizontal(|ui| {
            if compare.on_disabled_hover_text(format!("tick 1 to {max} runs")).clicked() {
                intent = Some(Intent::PickForCompare(std::mem::take(&mut dialog.ticked)));
            }
            let analyse = ui.add_enabled(n > 0, egui::Button::new(format!("Analyse ticked ({n})")));
            if analyse.on_hover_text("Fit the models on all of them together, as `analyze` does").clicked() {
                intent = Some(Intent::AnalyseFiles(std::mem::take(&mut dialog.ticked)));
            }
        });
        ui.separator();
        ui.horizontal(|ui| {
            let label = ui.label("file").id;
            let r = ui.add(egui::TextEdit::singleline(&mut dialog.path).desired_width(320.0)).labelled_by(label);
            let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if (ui.button("Open").clicked() || enter) && !dialog.path.trim().is_empty() {
                let path = PathBuf::from(dialog.path.trim());
                // A folder is its runs, analysed together; a file is replayed.
                intent = Some(if path.is_dir() {
                    Intent::AnalyseFiles(station::labreport::expand(std::slice::from_ref(&path)).unwrap_or_default())
                } else {
                    Intent::OpenReplay(path)
                });
            }
        });
        ui.small("A folder's runs are analysed together. Or drop an .mcap file on the window.");
    });
    dialog.open = open && intent.is_none();
    intent
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(source: &str, plan: Option<&str>, motor: Option<&str>, start: Option<&str>, refs: [usize; 2]) -> RunEntry {
        RunEntry {
            file: "a.mcap".into(),
            format: "mcap".into(),
            unreadable: None,
            start: start.map(str::to_owned),
            duration_s: 10.0,
            source: source.into(),
            source_detail: None,
            firmware: None,
            protocol: None,
            plan: plan.map(str::to_owned),
            plan_motor: motor.map(str::to_owned),
            gains: None,
            references_rad_s: refs.map(|n| vec![5.0; n]),
            lap_marks: 0,
            line_ticks: 0,
            drive_mode: None,
            findings: Vec::new(),
            note: None,
        }
    }

    #[test]
    fn each_filter_admits_only_its_runs() {
        let ramp = entry("simulated", Some("ramp"), Some("left"), Some("2026-12-22T10:00:00Z"), [0, 0]);
        let steps = entry("live", None, None, Some("2026-12-21T09:00:00Z"), [0, 2]);
        let mat = entry("imported", None, None, None, [1, 0]);
        let any = Filter::default();
        assert!([&ramp, &steps, &mat].iter().all(|r| any.admits(r)));
        let f = |source: Option<&str>, plan: Option<&str>, motor: Option<usize>, date: Option<&str>| Filter {
            source: source.map(str::to_owned),
            plan: plan.map(str::to_owned),
            motor,
            date: date.map(str::to_owned),
        };
        assert!(f(Some("live"), None, None, None).admits(&steps) && !f(Some("live"), None, None, None).admits(&ramp));
        assert!(f(None, Some("ramp"), None, None).admits(&ramp) && !f(None, Some("ramp"), None, None).admits(&mat));
        let motor1 = f(None, None, Some(0), None);
        assert!(motor1.admits(&ramp) && motor1.admits(&mat) && !motor1.admits(&steps), "by plan or by references");
        let day = f(None, None, None, Some("2026-12-21"));
        assert!(day.admits(&steps) && !day.admits(&ramp) && !day.admits(&mat), "a run without a clock has no date");
    }
}
