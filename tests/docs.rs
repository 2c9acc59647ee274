//! The README and the guide cannot go stale (issue 23; the rules are in
//! docs/src/contributing.md, "Writing documentation"):
//! - every ```` ```console ```` example is run and its output compared with the text;
//! - every `odolab …` command line anywhere in the docs parses with odolab's own clap definition,
//!   and every `--flag` in code is one of odolab's (or a named other tool's);
//! - a shell block that is not run here names the script that runs it;
//! - the reference's generated parts (`--help` of every subcommand, the config keys) are what the
//!   code says now (`ODOLAB_DOCS=regenerate cargo test --test docs` rewrites them);
//! - every key of the `--summary` JSON is in the JSON reference, and every key pattern there is
//!   one the JSON has;
//! - relative links resolve, anchors included; the README stays a front page.

use clap::{Args, CommandFactory};
use odolab::cli::Cli;
use odolab::config::flags::RunArgs;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A Markdown file of the documentation, by its path relative to the repository.
struct Doc {
    path: PathBuf,
    text: String,
}

fn docs() -> Vec<Doc> {
    let mut paths = vec![
        PathBuf::from("README.md"),
        PathBuf::from("scenes/README.md"),
        PathBuf::from("scenes/coppeliasim/README.md"),
    ];
    let mut stack = vec![root().join("docs/src")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("docs/src") {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                paths.push(path.strip_prefix(root()).unwrap().to_path_buf());
            }
        }
    }
    paths.sort();
    paths
        .into_iter()
        .map(|path| Doc {
            text: std::fs::read_to_string(root().join(&path)).expect("read a doc"),
            path,
        })
        .collect()
}

/// A fenced code block: its info string, the line of its opening fence (1-based), its lines, and
/// the `<!-- … -->` comment on the line before it, if any.
struct Block {
    lang: String,
    line: usize,
    lines: Vec<String>,
    marker: Option<String>,
}

fn blocks(text: &str) -> Vec<Block> {
    let mut found = Vec::new();
    let mut open: Option<Block> = None;
    let mut previous = "";
    for (n, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(info) = trimmed.strip_prefix("```") {
            match open.take() {
                Some(block) => found.push(block),
                None => {
                    let prev = previous.trim();
                    open = Some(Block {
                        lang: info.trim().to_string(),
                        line: n + 1,
                        lines: Vec::new(),
                        marker: (prev.starts_with("<!--") && prev.ends_with("-->"))
                            .then(|| prev.to_string()),
                    });
                }
            }
        } else if let Some(block) = open.as_mut() {
            block.lines.push(line.to_string());
        }
        previous = line;
    }
    found
}

/// The text outside fenced blocks, line by line (1-based numbers), fences blanked.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut inside = false;
    let mut lines = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            inside = !inside;
        } else if !inside {
            lines.push((n + 1, line));
        }
    }
    lines
}

/// Inline code spans outside fenced blocks, with their line; a span may continue on the next
/// line (Markdown joins them), so paragraphs are scanned as a whole.
fn inline_code(text: &str) -> Vec<(usize, String)> {
    let mut spans = Vec::new();
    let lines = prose_lines(text);
    let mut i = 0;
    while i < lines.len() {
        // A paragraph: consecutive non-blank lines.
        let start = i;
        while i < lines.len() && !lines[i].1.trim().is_empty() {
            i += 1;
        }
        let paragraph: Vec<(usize, &str)> = lines[start..i].to_vec();
        let mut joined = String::new();
        let mut line_of = Vec::new();
        for (n, l) in &paragraph {
            for _ in 0..=l.len() {
                line_of.push(*n);
            }
            joined.push_str(l);
            joined.push('\n');
        }
        let bytes = joined.as_bytes();
        let mut k = 0;
        while k < bytes.len() {
            if bytes[k] == b'`' {
                let mut ticks = 0;
                while k + ticks < bytes.len() && bytes[k + ticks] == b'`' {
                    ticks += 1;
                }
                let fence = "`".repeat(ticks);
                let from = k + ticks;
                if let Some(len) = joined[from..].find(&fence) {
                    let code = joined[from..from + len].replace('\n', " ");
                    spans.push((line_of[k], code.trim().to_string()));
                    k = from + len + ticks;
                    continue;
                }
                k = from;
                continue;
            }
            k += 1;
        }
        i += 1;
    }
    spans
}

fn at(doc: &Doc, line: usize) -> String {
    format!("{}:{line}", doc.path.display())
}

// ---------------------------------------------------------------------------------------------
// Command lines
// ---------------------------------------------------------------------------------------------

/// Programs other than odolab that the docs show; their flags are theirs.
const OTHER_TOOLS: &[&str] = &[
    "cargo",
    "rerun",
    "pip",
    "python3",
    "python",
    "bash",
    "evo_ape",
    "evo_rpe",
    "evo_traj",
    "mdbook",
    "apt-get",
    "git",
    "venv/bin/python",
    "/usr/bin/time",
    "SHOTS=3",
    "tools/web-screenshot.py",
    "rerun-sdk",
];

/// `--flags` of other tools that the docs mention in code without naming the tool first.
const OTHER_FLAGS: &[&str] = &[
    // evo
    "--delta",
    "--delta_unit",
    "--delta_tol",
    "--all_pairs",
    "--save_results",
    "-r",
    // rerun
    "--drop-entity",
    "--headless",
    "--screenshot-to",
    "--window-size",
    "--port",
    // cargo
    "--release",
    "--bench",
    "--test",
    "--profile",
    "--nocapture",
    "--locked",
    "--root",
    "--help",
    "--version",
];

/// The odolab command in a line of shell, if it runs one: `odolab …` or `cargo run [--release]
/// -- …`, cut at a comment, a pipe, a redirection or a background `&`; as argv without
/// `odolab`.
fn odolab_command(line: &str) -> Option<Vec<String>> {
    let line = line.trim().trim_start_matches("$ ").trim();
    let rest = if let Some(rest) = line.strip_prefix("odolab ") {
        rest
    } else if line == "odolab" {
        ""
    } else {
        line.strip_prefix("cargo run -- ")
            .or_else(|| line.strip_prefix("cargo run --release -- "))?
    };
    let cut = [" #", " |", " >", " 2>", " &", ";"]
        .iter()
        .filter_map(|stop| rest.find(stop))
        .min()
        .unwrap_or(rest.len());
    let words = shlex::split(&rest[..cut])?;
    // `odolab serve-sim: serving on …` is what odolab prints, not a command.
    if words.first().is_some_and(|w| w.ends_with(':')) {
        return None;
    }
    Some(
        words
            .into_iter()
            // Placeholders: `…`, `...`; `[--flag]` choices are for synopses only.
            .filter(|w| !w.contains('…') && w != "..." && !w.starts_with('<'))
            .collect(),
    )
}

/// A placeholder the docs write for a value: capitals (`SECONDS`, `RUN.rrd`, `D`).
fn is_placeholder(word: &str) -> bool {
    word.chars().next().is_some_and(|c| c.is_ascii_uppercase())
        && word
            .chars()
            .take_while(|c| *c != '.')
            .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
}

/// Why clap refuses a command line, or None if it parses — or only lacks a required value, as
/// "`odolab replay`" or "`run --export`" in prose do, or has a placeholder where a number goes.
fn refused(argv: &[String]) -> Option<String> {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    let full = std::iter::once("odolab".to_string()).chain(argv.iter().cloned());
    match Cli::command().try_get_matches_from(full) {
        Ok(_) => None,
        Err(e)
            if matches!(
                e.kind(),
                ErrorKind::InvalidValue | ErrorKind::ValueValidation
            ) =>
        {
            let value = match e.get(ContextKind::InvalidValue) {
                Some(ContextValue::String(v)) => v.clone(),
                _ => String::new(),
            };
            if value.is_empty() || is_placeholder(&value) {
                None
            } else {
                Some(e.to_string().lines().next().unwrap_or("").to_string())
            }
        }
        Err(e) => match e.kind() {
            ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::MissingRequiredArgument
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            | ErrorKind::MissingSubcommand => None,
            _ => Some(
                e.to_string()
                    .lines()
                    .find(|l| l.starts_with("error:"))
                    .unwrap_or("")
                    .to_string(),
            ),
        },
    }
}

/// Every long flag of every odolab subcommand (hidden ones included), and per subcommand.
fn odolab_flags() -> (BTreeSet<String>, Vec<(String, BTreeSet<String>)>) {
    let cli = Cli::command();
    let mut all = BTreeSet::new();
    let mut per = Vec::new();
    for sub in cli.get_subcommands() {
        let flags: BTreeSet<String> = sub
            .get_arguments()
            .filter_map(|a| a.get_long())
            .map(|l| format!("--{l}"))
            .chain(["--help".to_string()])
            .collect();
        all.extend(flags.iter().cloned());
        per.push((sub.get_name().to_string(), flags));
    }
    (all, per)
}

/// The `--flags` a piece of code mentions (`--wheel-radius…` counts as `--wheel-radius`).
fn flags_in(code: &str) -> Vec<String> {
    let mut found = Vec::new();
    let bytes = code.as_bytes();
    let mut i = 0;
    while let Some(pos) = code[i..].find("--") {
        let start = i + pos;
        let before_ok = start == 0 || matches!(bytes[start - 1], b' ' | b'[' | b'(' | b'|');
        let mut end = start + 2;
        while end < bytes.len()
            && (bytes[end].is_ascii_alphanumeric() || b"-_".contains(&bytes[end]))
        {
            end += 1;
        }
        let flag = code[start..end].trim_end_matches('-');
        if before_ok && flag.len() > 2 && bytes[start + 2].is_ascii_lowercase() {
            found.push(flag.to_string());
        }
        i = end.max(start + 2);
    }
    found
}

fn starts_with_other_tool(code: &str) -> bool {
    let first = code
        .trim()
        .trim_start_matches("$ ")
        .split_whitespace()
        .next()
        .unwrap_or("");
    OTHER_TOOLS.contains(&first) && !code.trim().starts_with("cargo run")
        || first.ends_with(".py")
        || first.ends_with(".sh")
        || first.contains('=') && !first.starts_with("--")
}

#[test]
fn every_odolab_command_in_the_docs_parses_and_every_flag_exists() {
    let (all_flags, per_command) = odolab_flags();
    let mut problems = Vec::new();
    let mut checked = 0;
    let mut check_line = |doc: &Doc, line: usize, code: &str, problems: &mut Vec<String>| {
        if let Some(argv) = odolab_command(code) {
            checked += 1;
            if let Some(why) = refused(&argv) {
                problems.push(format!("{}: `{}`: {why}", at(doc, line), code.trim()));
            }
        } else if !starts_with_other_tool(code) {
            for flag in flags_in(code) {
                if !all_flags.contains(&flag) && !OTHER_FLAGS.contains(&flag.as_str()) {
                    problems.push(format!(
                        "{}: `{flag}` (in `{}`) is no flag of odolab; if it is another tool's, \
                         name the tool first or add it to OTHER_FLAGS in tests/docs.rs",
                        at(doc, line),
                        code.trim()
                    ));
                }
            }
        }
    };
    for doc in docs() {
        for (line, code) in inline_code(&doc.text) {
            check_line(&doc, line, &code, &mut problems);
        }
        for block in blocks(&doc.text) {
            if block.lang == "text" {
                // A synopsis: `odolab SUB [--flag …]` (continued on indented lines); its flags
                // must be SUB's.
                let mut sub: Option<&str> = None;
                for (k, l) in block.lines.iter().enumerate() {
                    if let Some(rest) = l.trim().strip_prefix("odolab ") {
                        let name = rest.split_whitespace().next().unwrap_or("");
                        if !per_command.iter().any(|(n, _)| n == name) {
                            problems.push(format!(
                                "{}: no subcommand `{name}`",
                                at(&doc, block.line + 1 + k)
                            ));
                        }
                        sub = Some(name);
                    }
                    let Some(sub) = sub else { continue };
                    let Some((_, flags)) = per_command.iter().find(|(n, _)| n == sub) else {
                        continue;
                    };
                    for flag in flags_in(l) {
                        if !flags.contains(&flag) {
                            problems.push(format!(
                                "{}: `{flag}` is no flag of `odolab {sub}`",
                                at(&doc, block.line + 1 + k)
                            ));
                        }
                    }
                }
                continue;
            }
            if !matches!(block.lang.as_str(), "console" | "sh" | "bash" | "") {
                continue;
            }
            // Console blocks are run (below): a flag there that does not exist fails by its
            // output, and one may show a refused command on purpose.
            if block.lang != "console" {
                for (number, line) in joined_lines(&block) {
                    check_line(&doc, number, &line, &mut problems);
                }
            }
        }
    }
    assert!(
        checked > 30,
        "only {checked} odolab command lines found: the scan is broken"
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn a_shell_block_that_is_not_run_here_names_what_runs_it() {
    let mut problems = Vec::new();
    for doc in docs() {
        for block in blocks(&doc.text) {
            if block.lang == "console" || block.lang == "text" {
                continue;
            }
            let runs_odolab = block.lines.iter().any(|l| odolab_command(l).is_some());
            if !runs_odolab {
                continue;
            }
            let script = block.marker.as_deref().and_then(|m| {
                m.trim_start_matches("<!--")
                    .trim_end_matches("-->")
                    .trim()
                    .strip_prefix("run by ")
                    .map(|s| s.split_whitespace().next().unwrap_or("").to_string())
            });
            match script {
                None => problems.push(format!(
                    "{}: a ```{} block runs odolab but is not run by the tests: make it a \
                     ```console block, or put `<!-- run by .ci/checks/SCRIPT.sh -->` on the line \
                     before it (docs/src/contributing.md)",
                    at(&doc, block.line),
                    block.lang
                )),
                Some(script) if !root().join(&script).is_file() => problems.push(format!(
                    "{}: `{script}`, named as what runs this block, does not exist",
                    at(&doc, block.line)
                )),
                Some(script) => {
                    let text = std::fs::read_to_string(root().join(&script)).unwrap();
                    for (line, argv) in commands_of(&block) {
                        for word in what_the_script_must_run(&argv) {
                            if !script_runs(&text, &word) {
                                problems.push(format!(
                                    "{}: `{script}`, named as what runs `odolab {}`, never \
                                     uses `{word}`: run the line there, or name the script that \
                                     does",
                                    at(&doc, line),
                                    argv.join(" ")
                                ));
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The lines of a block with `\` continuations joined, each with its line number in the file.
fn joined_lines(block: &Block) -> Vec<(usize, String)> {
    let mut joined = Vec::new();
    let mut k = 0;
    while k < block.lines.len() {
        let first = k;
        let mut line = block.lines[k].clone();
        while line.trim_end().ends_with('\\') && k + 1 < block.lines.len() {
            line = line.trim_end().trim_end_matches('\\').to_string();
            k += 1;
            line.push(' ');
            line.push_str(block.lines[k].trim());
        }
        joined.push((block.line + 1 + first, line));
        k += 1;
    }
    joined
}

/// The odolab command lines of a block (`\` continuations joined), with their line numbers.
fn commands_of(block: &Block) -> Vec<(usize, Vec<String>)> {
    joined_lines(block)
        .into_iter()
        .filter_map(|(number, line)| odolab_command(&line).map(|argv| (number, argv)))
        .collect()
}

/// What a script must use to run a documented command: its subcommand and each of its flags.
fn what_the_script_must_run(argv: &[String]) -> Vec<String> {
    let sub = argv.iter().find(|w| !w.starts_with('-')).cloned();
    let flags = argv
        .iter()
        .filter(|w| w.starts_with("--") && w.len() > 2)
        .map(|w| w.split('=').next().unwrap_or(w).to_string());
    sub.into_iter().chain(flags).collect()
}

/// Whether a script's text uses `word` as a word of a command (not inside a longer one).
fn script_runs(text: &str, word: &str) -> bool {
    text.match_indices(word).any(|(at, _)| {
        let before = text[..at].chars().next_back();
        let after = text[at + word.len()..].chars().next();
        let bounded = |c: Option<char>| c.is_none_or(|c| !(c.is_alphanumeric() || c == '-'));
        bounded(before) && bounded(after)
    })
}

// ---------------------------------------------------------------------------------------------
// Running the console examples
// ---------------------------------------------------------------------------------------------

/// One `$ odolab …` of a console block with what the text shows it prints.
struct Example {
    line: usize,
    argv: Vec<String>,
    expected: Vec<String>,
    code: i32,
}

fn examples(block: &Block) -> Vec<Example> {
    let mut found: Vec<Example> = Vec::new();
    for (k, l) in block.lines.iter().enumerate() {
        if let Some(cmd) = l.strip_prefix("$ ") {
            let argv = odolab_command(cmd).unwrap_or_else(|| {
                panic!(
                    "line {}: a console block runs only odolab: {l}",
                    block.line + 1 + k
                )
            });
            found.push(Example {
                line: block.line + 1 + k,
                argv,
                expected: Vec::new(),
                code: 0,
            });
        } else if let Some(example) = found.last_mut() {
            if let Some(code) = l.strip_prefix("? ") {
                example.code = code.trim().parse().expect("`? CODE`");
            } else {
                example.expected.push(l.clone());
            }
        }
    }
    found
}

/// Whether `actual` matches `expected`: `...` alone on a line stands for any lines, `[..]` for
/// any text within a line.
fn matches(expected: &[String], actual: &[&str]) -> bool {
    fn line_matches(pattern: &str, line: &str) -> bool {
        let parts: Vec<&str> = pattern.split("[..]").collect();
        if parts.len() == 1 {
            return pattern.trim_end() == line.trim_end();
        }
        let line = line.trim_end();
        let mut rest = line;
        for (i, part) in parts.iter().enumerate() {
            let part = if i == parts.len() - 1 {
                part.trim_end()
            } else {
                part
            };
            if i == 0 {
                match rest.strip_prefix(part) {
                    Some(r) => rest = r,
                    None => return false,
                }
            } else if i == parts.len() - 1 {
                return rest.ends_with(part);
            } else {
                match rest.find(part) {
                    Some(p) => rest = &rest[p + part.len()..],
                    None => return false,
                }
            }
        }
        true
    }
    match expected.split_first() {
        None => actual.is_empty(),
        Some((first, rest)) if first.trim() == "..." => {
            (0..=actual.len()).any(|skip| matches(rest, &actual[skip..]))
        }
        Some((first, rest)) => {
            !actual.is_empty() && line_matches(first, actual[0]) && matches(rest, &actual[1..])
        }
    }
}

/// Runs odolab with `argv` in `dir`, with a generous deadline; (exit code, stdout then stderr).
fn run_odolab(argv: &[String], dir: &Path) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args(argv)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .env("RERUN_ANALYTICS", "0")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start odolab");
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("odolab {} did not end within 300 s", argv.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code().unwrap_or(-1), text)
}

/// `NAME` of a `<!-- file: NAME -->` marker: the block below it is a file the examples use.
fn file_marker(marker: &str) -> Option<&str> {
    let name = marker
        .trim_start_matches("<!--")
        .trim_end_matches("-->")
        .trim()
        .strip_prefix("file: ")?
        .trim();
    assert!(
        !name.contains('/') && !name.starts_with('.'),
        "`<!-- file: {name} -->`: a plain file name, please"
    );
    Some(name)
}

/// A fresh directory for one page, with the repository's scenes and layouts at hand.
fn sandbox() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in ["scenes", "blueprints"] {
        #[cfg(unix)]
        std::os::unix::fs::symlink(root().join(name), dir.path().join(name)).expect("symlink");
    }
    dir
}

#[test]
fn console_examples_run_and_print_what_the_text_shows() {
    let mut problems = Vec::new();
    let mut ran = 0;
    for doc in docs() {
        // One directory per page: its blocks run in order, so a later block can use what an
        // earlier one wrote, and a block marked `<!-- file: NAME -->` is written there as NAME.
        let dir = sandbox();
        for block in blocks(&doc.text) {
            if let Some(name) = block.marker.as_deref().and_then(file_marker) {
                let mut content = block.lines.join("\n");
                content.push('\n');
                std::fs::write(dir.path().join(name), content).expect("write an example's file");
                continue;
            }
            if block.lang != "console" {
                continue;
            }
            for example in examples(&block) {
                ran += 1;
                let (code, output) = run_odolab(&example.argv, dir.path());
                let lines: Vec<&str> = output.lines().collect();
                if code != example.code || !matches(&example.expected, &lines) {
                    problems.push(format!(
                        "{}: `odolab {}` exited {code} (the text expects {}) and printed:\n{}\n\
                         the text shows:\n{}\n",
                        at(&doc, example.line),
                        example.argv.join(" "),
                        example.code,
                        output.trim_end(),
                        example.expected.join("\n")
                    ));
                }
            }
        }
    }
    assert!(ran > 0, "no console examples found");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Generated parts of the reference
// ---------------------------------------------------------------------------------------------

/// Replaces what lies between `<!-- generated: NAME … -->` and `<!-- end generated: NAME -->`
/// in `file` with `content` when regenerating; otherwise requires it to be `content`.
fn generated(file: &str, name: &str, content: &str, stale: &mut Vec<String>) {
    let path = root().join(file);
    let text = std::fs::read_to_string(&path).expect("read");
    let begin = format!("<!-- generated: {name}");
    let end = format!("<!-- end generated: {name} -->");
    let start = text
        .find(&begin)
        .unwrap_or_else(|| panic!("{file} has no `{begin} … -->` marker"));
    let start = start + text[start..].find("-->").expect("marker's end") + 3;
    let stop = text[start..]
        .find(&end)
        .unwrap_or_else(|| panic!("{file} has no `{end}` marker"))
        + start;
    let wanted = format!("\n{content}");
    if text[start..stop] == wanted {
        return;
    }
    if std::env::var("ODOLAB_DOCS").as_deref() == Ok("regenerate") {
        let new = format!("{}{wanted}{}", &text[..start], &text[stop..]);
        std::fs::write(&path, new).expect("write");
    } else {
        stale.push(format!(
            "{file}: the generated `{name}` part is stale; run `ODOLAB_DOCS=regenerate cargo test \
             --test docs` and commit the result"
        ));
    }
}

/// The `--help` of odolab and of each of its subcommands, as console examples.
fn help_reference() -> String {
    let mut commands = vec![Vec::new()];
    for sub in Cli::command().get_subcommands() {
        if !sub.is_hide_set() {
            commands.push(vec![sub.get_name().to_string()]);
        }
    }
    let mut out = String::new();
    let dir = tempfile::tempdir().unwrap();
    for command in commands {
        let mut argv = command.clone();
        argv.push("--help".to_string());
        let (code, text) = run_odolab(&argv, dir.path());
        assert_eq!(code, 0, "odolab {} failed", argv.join(" "));
        let title = format!("odolab {}", argv.join(" "));
        out.push_str(&format!(
            "### `{title}`\n\n```console\n$ {title}\n{}\n```\n\n",
            text.trim_end()
        ));
    }
    out
}

/// The `--config` keys: `run`'s long flags but `--config`, with what each takes and means.
fn config_keys_reference() -> String {
    let mut command = RunArgs::augment_args(clap::Command::new("run"));
    command.build();
    let mut out = String::from("| key | value | meaning |\n|---|---|---|\n");
    for arg in command.get_arguments() {
        let Some(long) = arg.get_long() else { continue };
        if long == "config" || long == "help" {
            continue;
        }
        let takes_value = arg.get_action().takes_values();
        let value = if !takes_value {
            "`true`".to_string()
        } else if let Some(names) = arg.get_value_names() {
            let name = names[0].to_string();
            let possible: Vec<String> = arg
                .get_possible_values()
                .iter()
                .filter(|p| !p.is_hide_set())
                .map(|p| format!("`\"{}\"`", p.get_name()))
                .collect();
            if possible.is_empty() {
                name
            } else {
                possible.join(", ")
            }
        } else {
            let possible: Vec<String> = arg
                .get_possible_values()
                .iter()
                .map(|p| format!("`\"{}\"`", p.get_name()))
                .collect();
            possible.join(", ")
        };
        let help = arg
            .get_help()
            .map(|h| h.to_string())
            .unwrap_or_default()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
            .replace('|', "\\|");
        let help = if arg.is_hide_set() {
            format!("(not in `--help`) {help}")
        } else {
            help
        };
        out.push_str(&format!("| `{long}` | {value} | {help} |\n"));
    }
    out
}

#[test]
fn the_generated_reference_is_what_the_code_says() {
    let mut stale = Vec::new();
    generated(
        "docs/src/reference/commands.md",
        "help",
        &help_reference(),
        &mut stale,
    );
    generated(
        "docs/src/reference/config.md",
        "config-keys",
        &config_keys_reference(),
        &mut stale,
    );
    assert!(stale.is_empty(), "{}", stale.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// The JSON summary's keys
// ---------------------------------------------------------------------------------------------

fn json_keys(value: &serde_json::Value, into: &mut BTreeSet<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                into.insert(k.clone());
                json_keys(v, into);
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| json_keys(v, into)),
        _ => {}
    }
}

/// A key pattern of the JSON reference as a predicate: `{a,b}` is one of a or b, `…` any text.
fn key_pattern_matches(pattern: &str, key: &str) -> bool {
    if let Some(open) = pattern.find('{') {
        let close = pattern[open..].find('}').map(|c| c + open).expect("`}`");
        return pattern[open + 1..close].split(',').any(|alt| {
            let candidate = format!(
                "{}{}{}",
                &pattern[..open],
                alt.trim(),
                &pattern[close + 1..]
            );
            key_pattern_matches(&candidate, key)
        });
    }
    match pattern.split_once('…') {
        None => pattern == key,
        Some((head, tail)) => {
            key.len() >= head.len() + tail.len() && key.starts_with(head) && key.ends_with(tail)
        }
    }
}

#[test]
fn every_summary_json_key_is_in_the_reference_and_back() {
    let dir = tempfile::tempdir().unwrap();
    let argv: Vec<String> = [
        "run",
        "--duration",
        "12",
        "--compare",
        "--summary",
        "s.json",
        "--save",
        "s.rrd",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let (code, output) = run_odolab(&argv, dir.path());
    assert_eq!(code, 0, "{output}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    let mut keys = BTreeSet::new();
    json_keys(&json, &mut keys);
    assert!(keys.len() > 60, "{keys:?}");

    let reference =
        std::fs::read_to_string(root().join("docs/src/reference/summary-json.md")).unwrap();
    let mut patterns = Vec::new(); // (pattern, must match a key)
    for line in reference.lines().filter(|l| l.starts_with("| `")) {
        let first_cell = line.split(" | ").next().unwrap_or("");
        let whole_row = line;
        for (i, span) in whole_row.split('`').enumerate() {
            if i % 2 == 0 {
                continue;
            }
            let in_first_cell = first_cell.contains(&format!("`{span}`"));
            if span.contains('"') {
                // `{"kind": "builtin", "scene", …}`: the quoted words are keys or values.
                for (j, word) in span.split('"').enumerate() {
                    if j % 2 == 1 {
                        patterns.push((word.to_string(), false));
                    }
                }
            } else if span
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "_{},…".contains(c))
            {
                patterns.push((span.to_string(), in_first_cell));
            }
        }
    }
    let undocumented: Vec<&String> = keys
        .iter()
        .filter(|k| !patterns.iter().any(|(p, _)| key_pattern_matches(p, k)))
        .collect();
    let unknown: Vec<&String> = patterns
        .iter()
        .filter(|(p, must)| *must && !keys.iter().any(|k| key_pattern_matches(p, k)))
        .map(|(p, _)| p)
        .collect();
    assert!(
        undocumented.is_empty() && unknown.is_empty(),
        "docs/src/reference/summary-json.md: keys the JSON has but the reference does not: \
         {undocumented:?}; keys the reference names but the JSON has not: {unknown:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// Links, and the front page
// ---------------------------------------------------------------------------------------------

/// A heading's anchor as GitHub and mdBook make it: lower case, letters, digits, `-` and `_`
/// kept, spaces to `-`, the rest dropped; a repeated heading gets `-1`, `-2`, ….
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: Vec<String> = Vec::new();
    let mut found = BTreeSet::new();
    for (_, line) in prose_lines(text) {
        let Some(title) = line.strip_prefix('#').map(|t| t.trim_start_matches('#')) else {
            continue;
        };
        if !title.starts_with(' ') {
            continue;
        }
        let slug: String = title
            .trim()
            .to_lowercase()
            .chars()
            .filter_map(|c| {
                if c.is_alphanumeric() || c == '-' || c == '_' {
                    Some(c)
                } else if c.is_whitespace() {
                    Some('-')
                } else {
                    None
                }
            })
            .collect();
        let n = seen.iter().filter(|s| **s == slug).count();
        found.insert(if n == 0 {
            slug.clone()
        } else {
            format!("{slug}-{n}")
        });
        seen.push(slug);
    }
    found
}

#[test]
fn every_relative_link_resolves_anchors_included() {
    let mut problems = Vec::new();
    let mut checked = 0;
    for doc in docs() {
        let dir = doc.path.parent().unwrap_or(Path::new(""));
        for (line, text) in prose_lines(&doc.text) {
            // Code spans are not links.
            let text: String = text.split('`').step_by(2).collect::<Vec<_>>().join("");
            let mut rest = text.as_str();
            while let Some(pos) = rest.find("](") {
                let after = &rest[pos + 2..];
                let Some(end) = after.find(')') else { break };
                let target = &after[..end];
                rest = &after[end..];
                if target.contains("://") || target.starts_with("mailto:") || target.contains(' ') {
                    continue;
                }
                checked += 1;
                let (path, anchor) = target.split_once('#').unwrap_or((target, ""));
                let file = if path.is_empty() {
                    doc.path.clone()
                } else {
                    dir.join(path)
                };
                let full = root().join(&file);
                if !full.exists() {
                    problems.push(format!("{}: `{target}`: no such file", at(&doc, line)));
                    continue;
                }
                if !anchor.is_empty() && file.extension().is_some_and(|e| e == "md") {
                    let text = std::fs::read_to_string(&full).unwrap();
                    if !anchors(&text).contains(anchor) {
                        problems.push(format!(
                            "{}: `{target}`: {} has no heading with the anchor `#{anchor}`",
                            at(&doc, line),
                            file.display()
                        ));
                    }
                }
            }
        }
    }
    assert!(
        checked > 40,
        "only {checked} links found: the scan is broken"
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn every_chapter_is_in_the_summary_and_the_readme_is_a_front_page() {
    let summary = std::fs::read_to_string(root().join("docs/src/SUMMARY.md")).unwrap();
    for doc in docs() {
        if let Ok(chapter) = doc.path.strip_prefix("docs/src")
            && chapter != Path::new("SUMMARY.md")
        {
            assert!(
                summary.contains(&format!("]({})", chapter.display())),
                "docs/src/SUMMARY.md does not list {}",
                chapter.display()
            );
        }
    }
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(
        lines <= 250,
        "README.md has {lines} lines; the front page keeps to 250 (issue 23): move the detail into the guide"
    );
}

// ---------------------------------------------------------------------------------------------
// The keys
// ---------------------------------------------------------------------------------------------

/// A word the description of each control must contain, by the control's `Debug` name.
fn key_word(control: &str) -> &'static str {
    match control {
        "TogglePause" => "pause",
        "Step" => "step",
        "Restart" => "restart",
        "Faster" => "twice",
        "Slower" => "half",
        "Quit" => "quit",
        "Help" => "keys",
        "Experiment(RotDown)" | "Experiment(RotUp)" => "ROT_DEG",
        "Experiment(TxDown)" | "Experiment(TxUp)" => "TX",
        "Experiment(TyDown)" | "Experiment(TyUp)" => "TY",
        "Experiment(Reset)" => "configured",
        "Drive(Stop)" => "stop",
        "Drive(HandBack)" => "back",
        other => panic!("tests/docs.rs knows no word for the control {other}: add one"),
    }
}

/// The rows of the first `| key | … |` table of a page: (keys as bytes, description).
fn key_table(text: &str) -> Vec<(Vec<u8>, String)> {
    let mut rows = Vec::new();
    let mut inside = false;
    for line in text.lines() {
        if line.starts_with("| key |") {
            inside = true;
            continue;
        }
        if !inside || line.starts_with("|---") {
            continue;
        }
        let Some(row) = line.strip_prefix("| ") else {
            break;
        };
        let (keys, what) = row.split_once(" | ").expect("a key table row");
        let mut bytes: Vec<u8> = keys
            .split('`')
            .skip(1)
            .step_by(2)
            .filter(|k| k.len() == 1)
            .map(|k| k.as_bytes()[0])
            .collect();
        if keys.starts_with("space") {
            bytes.push(b' ');
        }
        rows.push((bytes, what.to_string()));
    }
    rows
}

#[test]
fn the_key_tables_say_what_each_key_does() {
    use odolab::controls::Control;
    let mut problems = Vec::new();
    for page in ["README.md", "docs/src/teacher.md"] {
        let text = std::fs::read_to_string(root().join(page)).unwrap();
        let rows = key_table(&text);
        assert!(rows.len() >= 10, "{page}: no key table found");
        let mut listed = BTreeSet::new();
        for (keys, what) in &rows {
            for &key in keys {
                listed.insert(key);
                match Control::of_key(key) {
                    None => problems.push(format!("{page}: `{}` is no key of odolab", key as char)),
                    Some(control) => {
                        let word = key_word(&format!("{control:?}"));
                        if !what.contains(word) {
                            problems.push(format!(
                                "{page}: `{}` is {control:?}, but its row says `{what}`",
                                key as char
                            ));
                        }
                    }
                }
            }
        }
        // The guide's table lists every key, aliases included.
        if page.starts_with("docs/") {
            for key in 0u8..128 {
                if Control::of_key(key).is_some() && !listed.contains(&key) {
                    problems.push(format!(
                        "{page}: the key `{}` is not in the table",
                        key as char
                    ));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
