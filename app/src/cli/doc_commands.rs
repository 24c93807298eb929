//! Docs that cannot drift: every `groundstation …` line in a `sh` block of the README and of
//! `docs/` is parsed by the real command line, and every subcommand's `--help` names the values
//! its parser accepts.

use std::path::{Path, PathBuf};

use clap::{CommandFactory, Parser};

use super::Cli;

/// The workspace's documents with command lines in them.
fn documents() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = vec![root.join("README.md"), root.join("CONTRIBUTING.md")];
    let mut pages: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ is there")
        .map(|e| e.expect("a readable docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    pages.sort();
    files.extend(pages);
    files
}

/// One command line of a document, where it stands.
#[derive(Debug)]
struct Line {
    at: String,
    words: Vec<String>,
}

/// The `groundstation …` (or `cargo run -p groundstation -- …`) lines of `sh` blocks, as words.
fn command_lines(file: &Path) -> Vec<Line> {
    let text = std::fs::read_to_string(file).expect("a readable document");
    let mut out = Vec::new();
    let mut in_sh = false;
    for (n, raw) in text.lines().enumerate() {
        let t = raw.trim();
        if t.starts_with("```") {
            in_sh = !in_sh && t == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let words = split_words(t);
        let rest = match words.as_slice() {
            [first, rest @ ..] if first == "groundstation" => rest,
            [c, r, p, g, rest @ ..] if [c, r, p, g] == ["cargo", "run", "-p", "groundstation"] => match rest {
                [dashes, rest @ ..] if dashes == "--" => rest,
                rest => rest,
            },
            _ => continue,
        };
        out.push(Line { at: format!("{}:{}", file.display(), n + 1), words: rest.to_vec() });
    }
    out
}

/// Shell words: single and double quotes, and `#` at a word's start begins a comment.
fn split_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word: Option<String> = None;
    let mut quote: Option<char> = None;
    for c in line.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => word.get_or_insert_default().push(c),
            (None, '\'' | '"') => {
                quote = Some(c);
                word.get_or_insert_default();
            }
            (None, '#') if word.is_none() => break,
            (None, c) if c.is_whitespace() => words.extend(word.take()),
            (None, c) => word.get_or_insert_default().push(c),
        }
    }
    words.extend(word);
    words
}

/// A synopsis line shows the options' shape (`[--motor 1|2|both]`, `FILE...`) rather than a
/// command to type.
fn is_synopsis(words: &[String]) -> bool {
    words.iter().any(|w| w.contains('[') || w.contains('…') || w.contains("...") || w.contains('|'))
}

#[test]
fn every_command_line_in_the_docs_parses() {
    let mut checked = 0;
    let mut wrong = Vec::new();
    for file in documents() {
        for line in command_lines(&file) {
            checked += 1;
            if is_synopsis(&line.words) {
                if let Err(e) = synopsis_flags_exist(&line.words) {
                    wrong.push(format!("{}: {e}", line.at));
                }
                continue;
            }
            let argv = std::iter::once("groundstation".to_owned()).chain(line.words.iter().cloned());
            if let Err(e) = Cli::try_parse_from(argv) {
                wrong.push(format!("{}: `groundstation {}`: {}", line.at, line.words.join(" "), e.render()));
            }
        }
    }
    assert!(checked >= 40, "only {checked} command lines found in the docs: is the search right?");
    assert!(
        wrong.is_empty(),
        "{} of {checked} command lines in the docs do not parse:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}

/// A synopsis names a subcommand and flags it has.
fn synopsis_flags_exist(words: &[String]) -> Result<(), String> {
    let cli = Cli::command();
    let name = words.first().ok_or("no subcommand")?;
    let sub = cli.find_subcommand(name).ok_or_else(|| format!("no subcommand `{name}`"))?;
    for w in words.iter().skip(1) {
        let w = w.trim_start_matches('[');
        let Some(flag) = w.strip_prefix("--") else { continue };
        let flag = flag.split(['=', ']']).next().unwrap_or(flag);
        if !sub.get_arguments().any(|a| a.get_long() == Some(flag)) {
            return Err(format!("`{name}` has no --{flag}"));
        }
    }
    Ok(())
}

#[test]
fn the_splitter_reads_quotes_and_comments() {
    assert_eq!(split_words("send --key '#' --json   # a comment"), ["send", "--key", "#", "--json"]);
    assert_eq!(split_words(r#"a "b c" d#e"#), ["a", "b c", "d#e"]);
    assert!(is_synopsis(&split_words("frf prbs.mcap [--motor 1|2|both]")));
    assert!(!is_synopsis(&split_words("frf prbs.mcap --motor 1")));
    assert!(synopsis_flags_exist(&split_words("frf x [--nonsense]")).is_err());
    assert!(synopsis_flags_exist(&split_words("frf x [--motor 1|2|both] [--json]")).is_ok());
}

/// Every subcommand, rendered as `groundstation SUB --help` renders it.
fn helps() -> Vec<(String, clap::Command, String)> {
    let mut cli = Cli::command();
    cli.build();
    cli.get_subcommands()
        .map(|s| {
            let mut s = s.clone();
            (s.get_name().to_owned(), s.clone(), s.render_long_help().to_string())
        })
        .collect()
}

/// Whether `arg`'s own parser takes `value`: the flag alone, in a command of its own (so the
/// other flags it requires or conflicts with do not come into it).
fn accepts(arg: &clap::Arg, value: &str) -> bool {
    let probe = clap::Arg::new("probe").long("probe").num_args(1).value_parser(arg.get_value_parser().clone());
    clap::Command::new("probe").arg(probe).try_get_matches_from(["probe", "--probe", value]).is_ok()
}

#[test]
fn every_help_names_the_values_its_parser_accepts() {
    let mut wrong = Vec::new();
    for (name, cmd, help) in helps() {
        for arg in cmd.get_arguments() {
            let id = arg.get_long().map_or_else(|| arg.get_id().to_string(), |l| format!("--{l}"));
            // A fixed set of values: each is named in the help.
            for v in arg.get_possible_values() {
                if !v.is_hide_set() && !help.contains(v.get_name()) {
                    wrong.push(format!("`{name} --help` does not name {id} {}", v.get_name()));
                }
            }
            // Values the help offers as `a|b|c`: each is one the parser accepts.
            for value_name in arg.get_value_names().unwrap_or_default() {
                let offered: Vec<&str> = value_name.split('|').collect();
                if offered.len() < 2 {
                    continue;
                }
                for v in offered.into_iter().filter(|v| !v.chars().any(|c| c.is_ascii_uppercase())) {
                    if !accepts(arg, v) {
                        wrong.push(format!("`{name} --help` offers {id} {v}, which its parser refuses"));
                    }
                }
            }
        }
        // Motors: the parser takes 1 and 2 (and both, where the help does not say otherwise).
        if let Some(m) = cmd.get_arguments().find(|a| a.get_long() == Some("motor")) {
            let one_only = m.get_value_names().is_some_and(|n| n.iter().any(|n| n.as_str() == "1|2"));
            let values: &[&str] = if one_only { &["1", "2"] } else { &["1", "2", "both"] };
            for v in values {
                if !help.contains(v) || !accepts(m, v) {
                    wrong.push(format!("`{name} --help`: --motor {v} not named or not accepted"));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn experiment_help_lists_every_plan() {
    use station::experiment::plan::PlanKind;
    let (_, _, help) = helps().into_iter().find(|(n, ..)| n == "experiment").expect("an experiment command");
    for plan in PlanKind::ALL {
        assert!(help.contains(plan.name()), "`experiment --help` does not name the plan {}:\n{help}", plan.name());
    }
    assert!(Cli::try_parse_from(["groundstation", "experiment", "--plan", "Chirp", "--preview"]).is_ok());
    assert!(Cli::try_parse_from(["groundstation", "experiment", "--plan", "walk", "--preview"]).is_err());
}

#[test]
fn laps_help_says_where_laps_come_from() {
    let (_, cmd, _) = helps().into_iter().find(|(n, ..)| n == "laps").expect("a laps command");
    let about = cmd.get_about().map(|a| a.to_string()).unwrap_or_default();
    for source in ["start line", "marks", "odometry"] {
        assert!(about.contains(source), "`laps --help` does not say laps come from the {source}: {about}");
    }
}
