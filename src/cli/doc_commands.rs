//! The documentation's commands and links stay true: every `phrit ...` line in a fenced shell
//! block (```sh, ```bash, ```console) of README.md or docs/*.md must parse with the real CLI
//! definition, and every relative markdown link must point at an existing file (and, where it
//! names one, an existing heading).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use clap::Parser;
use clap::error::ErrorKind;

use super::Cli;

/// README.md, then docs/*.md in name order.
fn doc_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ is readable")
        .map(|entry| entry.expect("docs/ entry").path())
        .filter(|path| path.extension().is_some_and(|ext| ext == "md"))
        .collect();
    docs.sort();
    let mut files = vec![root.join("README.md")];
    files.extend(docs);
    files
}

/// A file's name relative to the crate root, for messages.
fn shown_name(path: &Path) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    path.strip_prefix(root)
        .unwrap_or(path)
        .display()
        .to_string()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A fence line's marker and info string, if the line opens or closes a fenced block.
fn fence(line: &str) -> Option<(&str, &str)> {
    let trimmed = line.trim_start();
    for marker in ["```", "~~~"] {
        if trimmed.starts_with(marker) {
            let ch = marker.as_bytes()[0] as char;
            let len = trimmed.len() - trimmed.trim_start_matches(ch).len();
            return Some((&trimmed[..len], trimmed[len..].trim()));
        }
    }
    None
}

/// The lines of a markdown text outside fenced blocks, with their 0-based index.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut lines = Vec::new();
    let mut in_fence: Option<&str> = None;
    for (index, line) in text.lines().enumerate() {
        if let Some((marker, _)) = fence(line) {
            match in_fence {
                None => in_fence = Some(marker),
                Some(open) if marker.starts_with(open) => in_fence = None,
                Some(_) => {}
            }
            continue;
        }
        if in_fence.is_none() {
            lines.push((index, line));
        }
    }
    lines
}

/// The commands of a markdown text's shell blocks: (1-based line of the command's first line,
/// the command with backslash continuations joined). Comments and empty lines are dropped; in
/// ```console blocks only `$ ` prompt lines are commands.
fn shell_commands(text: &str) -> Vec<(usize, String)> {
    let mut commands = Vec::new();
    let mut open: Option<(String, bool, bool)> = None; // (marker, is shell, is console)
    let mut pending: Option<(usize, String)> = None;
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        match &open {
            None => {
                if let Some((marker, info)) = fence(line) {
                    let lang = info
                        .split(|c: char| c.is_whitespace() || c == ',' || c == '{')
                        .next()
                        .unwrap_or("")
                        .to_ascii_lowercase();
                    let shell = matches!(lang.as_str(), "sh" | "bash" | "shell" | "console");
                    open = Some((marker.to_string(), shell, lang == "console"));
                }
            }
            Some((marker, shell, console)) => {
                if let Some((closing, info)) = fence(line)
                    && closing.starts_with(marker.as_str())
                    && info.is_empty()
                {
                    if let Some(command) = pending.take() {
                        commands.push(command);
                    }
                    open = None;
                    continue;
                }
                if !*shell {
                    continue;
                }
                let (start, mut joined) = match pending.take() {
                    Some((start, so_far)) => (start, so_far + " " + line.trim()),
                    None => {
                        let trimmed = line.trim();
                        let command = match trimmed.strip_prefix("$ ") {
                            Some(command) => command,
                            None if *console => continue,
                            None => trimmed,
                        };
                        if command.is_empty() || command.starts_with('#') {
                            continue;
                        }
                        (number, command.to_string())
                    }
                };
                if joined.ends_with('\\') {
                    joined.pop();
                    pending = Some((start, joined.trim_end().to_string()));
                } else {
                    commands.push((start, joined));
                }
            }
        }
    }
    if let Some(command) = pending {
        commands.push(command);
    }
    commands
}

/// Splits a command line into words the way a POSIX shell would (quotes, backslashes,
/// comments), stopping at the first unquoted `|`, `&`, `;`, `<` or `>`: the words of the first
/// simple command. A file-descriptor number written against a redirection (`2>`) is dropped.
fn shell_words(line: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(ch) => word.push(ch),
                        None => return Err("unterminated single quote".into()),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some(ch @ ('"' | '\\' | '$' | '`')) => word.push(ch),
                            Some(ch) => {
                                word.push('\\');
                                word.push(ch);
                            }
                            None => return Err("unterminated double quote".into()),
                        },
                        Some(ch) => word.push(ch),
                        None => return Err("unterminated double quote".into()),
                    }
                }
            }
            '\\' => {
                in_word = true;
                if let Some(ch) = chars.next() {
                    word.push(ch);
                }
            }
            '#' if !in_word => break,
            '|' | '&' | ';' | '<' | '>' => {
                let fd_number =
                    in_word && !word.is_empty() && word.chars().all(|d| d.is_ascii_digit());
                if in_word && !fd_number {
                    words.push(std::mem::take(&mut word));
                }
                return Ok(words);
            }
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            c => {
                in_word = true;
                word.push(c);
            }
        }
    }
    if in_word {
        words.push(word);
    }
    Ok(words)
}

fn is_phrit(word: &str) -> bool {
    word == "phrit" || word.ends_with("/phrit")
}

/// Programs that run the command after them (`time phrit ...`, `xvfb-run ... phrit ...`).
const WRAPPERS: &[&str] = &["time", "/usr/bin/time", "xvfb-run", "env", "nice"];

/// The `phrit` argument vector a shell line runs, or None when it runs something else.
fn phrit_args(line: &str) -> Result<Option<Vec<String>>, String> {
    let mut words = shell_words(line)?;
    // Leading environment assignments: `PHRIT_STUDIO_PROBE=FILE phrit studio`.
    let assignments = words
        .iter()
        .take_while(|w| {
            w.split_once('=').is_some_and(|(name, _)| {
                !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            })
        })
        .count();
    words.drain(..assignments);
    let Some(first) = words.first() else {
        return Ok(None);
    };
    if is_phrit(first) {
        return Ok(Some(words));
    }
    if first == "cargo" && words.get(1).is_some_and(|w| w == "run") {
        // Only `cargo run [--release] [-- ARGS]` runs phrit; `--example`, `--bin` etc. do not.
        let mut rest = words[2..].iter();
        let mut args = vec!["phrit".to_string()];
        for word in rest.by_ref() {
            match word.as_str() {
                "--release" | "-r" => {}
                "--" => break,
                _ => return Ok(None),
            }
        }
        args.extend(rest.cloned());
        return Ok(Some(args));
    }
    if WRAPPERS.contains(&first.as_str())
        && let Some(at) = words.iter().position(|w| is_phrit(w))
    {
        return Ok(Some(words[at..].to_vec()));
    }
    Ok(None)
}

/// Checks every phrit command of one markdown text; returns (commands checked, failures).
fn check_commands(name: &str, text: &str) -> (usize, Vec<String>) {
    let mut checked = 0;
    let mut failures = Vec::new();
    for (line, command) in shell_commands(text) {
        let args = match phrit_args(&command) {
            Ok(Some(args)) => args,
            Ok(None) => continue,
            Err(e) => {
                failures.push(format!("{name}:{line}: `{command}`: {e}"));
                continue;
            }
        };
        checked += 1;
        match Cli::try_parse_from(&args) {
            Ok(_) => {}
            Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {}
            Err(e) => failures.push(format!(
                "{name}:{line}: `{command}`:\n{}",
                e.render().to_string().trim_end()
            )),
        }
    }
    (checked, failures)
}

#[test]
fn every_phrit_command_in_the_docs_parses() {
    let mut checked = 0;
    let mut failures = Vec::new();
    let mut per_file = Vec::new();
    for path in doc_files() {
        let name = shown_name(&path);
        let (n, mut failed) = check_commands(&name, &read(&path));
        per_file.push(format!("{name}: {n}"));
        checked += n;
        failures.append(&mut failed);
    }
    println!("{checked} phrit commands checked ({})", per_file.join(", "));
    assert!(
        failures.is_empty(),
        "{} of {checked} documented phrit commands do not parse:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    // The docs show several times this many; fewer means the extraction broke.
    assert!(
        checked >= 20,
        "only {checked} phrit commands found in the docs"
    );
}

#[test]
fn the_checker_catches_a_broken_command() {
    let text = "intro\n\n```sh\n# a comment\nphrit presets\nphrit pose --preset fist \\\n  --out a.glb --no-such-flag\n\
                cargo run --release -- pose --preset ok --out b.glb | tee log\n\
                time phrit data synth --out d 2> err.txt\n\
                cargo run --example pose_hand -- --whatever\n```\n\n```text\nphrit [--not-run]\n```\n\n\
                ```console\n$ phrit template --out r.json\nsome output\n```\n";
    let (checked, failures) = check_commands("inline.md", text);
    assert_eq!(checked, 5, "{failures:?}");
    assert_eq!(failures.len(), 1, "{failures:?}");
    assert!(failures[0].starts_with("inline.md:6: "), "{}", failures[0]);
    assert!(failures[0].contains("--no-such-flag"), "{}", failures[0]);
}

#[test]
fn shell_words_follow_the_shell() {
    let words = |line: &str| shell_words(line).unwrap();
    assert_eq!(
        words(r#"xvfb-run -a -s "-screen 0 1280x800x24" phrit studio # note"#),
        [
            "xvfb-run",
            "-a",
            "-s",
            "-screen 0 1280x800x24",
            "phrit",
            "studio"
        ]
    );
    assert_eq!(
        words("phrit bench --json>out.json"),
        ["phrit", "bench", "--json"]
    );
    assert_eq!(words("phrit presets 2>/dev/null"), ["phrit", "presets"]);
    assert_eq!(words("phrit a\\ b 'c d' && next"), ["phrit", "a b", "c d"]);
    assert!(shell_words("phrit 'open").is_err());
}

/// GitHub's anchor for a heading: lower case, inline-code backticks and punctuation dropped,
/// spaces as hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a markdown text's headings (outside fenced blocks), with GitHub's `-1`, `-2`
/// suffixes for repeats.
fn anchors(text: &str) -> Vec<String> {
    let mut anchors = Vec::new();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for (_, line) in prose_lines(text) {
        let hashes = line.len() - line.trim_start_matches('#').len();
        if (1..=6).contains(&hashes) && line[hashes..].starts_with(' ') {
            let base = slug(&line[hashes..]);
            let count = seen.entry(base.clone()).or_insert(0);
            anchors.push(if *count == 0 {
                base
            } else {
                format!("{base}-{count}")
            });
            *count += 1;
        }
    }
    anchors
}

/// The link targets of a markdown text outside fenced blocks and inline code: (line, target).
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut targets = Vec::new();
    for (index, line) in prose_lines(text) {
        // Drop inline code spans (odd-numbered pieces between backticks).
        let prose: String = line
            .split('`')
            .enumerate()
            .filter(|(i, _)| i % 2 == 0)
            .map(|(_, piece)| piece)
            .collect::<Vec<_>>()
            .join(" ");
        let mut rest = prose.as_str();
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else { break };
            let target = after[..end].trim();
            let target = target.split_whitespace().next().unwrap_or("");
            let target = target.trim_start_matches('<').trim_end_matches('>');
            targets.push((index + 1, target.to_string()));
            rest = &after[end..];
        }
    }
    targets
}

#[test]
fn every_relative_link_in_the_docs_resolves() {
    let mut checked = 0;
    let mut failures = Vec::new();
    for path in doc_files() {
        let name = shown_name(&path);
        let text = read(&path);
        let dir = path.parent().expect("a doc file has a folder");
        for (line, target) in link_targets(&text) {
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            let (file, anchor) = match target.split_once('#') {
                Some((file, anchor)) => (file, Some(anchor)),
                None => (target.as_str(), None),
            };
            let linked = if file.is_empty() {
                path.clone()
            } else {
                dir.join(file)
            };
            if !linked.exists() {
                failures.push(format!(
                    "{name}:{line}: `{target}`: {} does not exist",
                    shown_name(&linked)
                ));
                continue;
            }
            if let Some(anchor) = anchor
                && linked.extension().is_some_and(|ext| ext == "md")
                && !anchors(&read(&linked)).iter().any(|a| a == anchor)
            {
                failures.push(format!(
                    "{name}:{line}: `{target}`: no heading with anchor #{anchor} in {}",
                    shown_name(&linked)
                ));
            }
        }
    }
    println!("{checked} relative links checked");
    assert!(
        failures.is_empty(),
        "{} of {checked} relative links are broken:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(
        checked >= 10,
        "only {checked} relative links found in the docs"
    );
}

/// Every subcommand path of the CLI (`["data", "synth"]`, ...) with its long flags.
fn subcommands(
    command: &clap::Command,
    path: &mut Vec<String>,
    out: &mut Vec<(String, Vec<String>)>,
) {
    for sub in command.get_subcommands().filter(|sub| !sub.is_hide_set()) {
        path.push(sub.get_name().to_string());
        let flags = sub
            .get_arguments()
            .filter(|arg| !arg.is_hide_set())
            .filter_map(|arg| arg.get_long())
            .map(|long| format!("--{long}"))
            .collect();
        out.push((path.join(" "), flags));
        subcommands(sub, path, out);
        path.pop();
    }
}

#[test]
fn the_cli_page_has_every_command_and_flag() {
    use clap::CommandFactory;
    let page = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/cli.md"));
    let lines: Vec<&str> = page.lines().map(str::trim).collect();
    let mut all = Vec::new();
    subcommands(&Cli::command(), &mut Vec::new(), &mut all);
    let mut missing = Vec::new();
    for (path, flags) in &all {
        let help = format!("$ phrit {path} --help");
        let Some(at) = lines.iter().position(|line| *line == help) else {
            missing.push(format!("`phrit {path}`: no `{help}` block"));
            continue;
        };
        // The block runs from its `$ phrit ... --help` line to the closing fence.
        let block: Vec<&str> = lines[at..]
            .iter()
            .take_while(|l| !l.starts_with("```"))
            .copied()
            .collect();
        for flag in flags {
            let shown = block.iter().any(|line| {
                line.split(|c: char| {
                    c.is_whitespace() || c == ',' || c == '=' || c == '[' || c == ']'
                })
                .any(|word| word == flag)
            });
            if !shown {
                missing.push(format!("`phrit {path}`: {flag} not in its --help block"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "docs/cli.md is out of date with the CLI (regenerate its blocks from `--help`):\n{}",
        missing.join("\n")
    );
}

/// `phrit ARGS --help` as the binary prints it.
fn rendered_help(args: &[&str]) -> String {
    use clap::CommandFactory;
    let argv = std::iter::once("phrit").chain(args.iter().copied());
    match Cli::command().try_get_matches_from(argv) {
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelp => e.render().to_string(),
        other => panic!("phrit {} gave no help: {other:?}", args.join(" ")),
    }
}

/// docs/cli.md with every `$ phrit ... --help` block replaced by the current output.
fn refreshed_cli_page(page: &str) -> String {
    let mut out = Vec::new();
    let mut lines = page.lines();
    while let Some(line) = lines.next() {
        out.push(line.to_string());
        let Some(args) = line.strip_prefix("$ phrit ").and_then(|rest| {
            rest.strip_suffix(" --help")
                .or((rest == "--help").then_some(""))
        }) else {
            continue;
        };
        let args: Vec<&str> = args.split_whitespace().chain(["--help"]).collect();
        out.extend(rendered_help(&args).trim_end().lines().map(str::to_string));
        // Skip the old block up to its closing fence.
        for old in lines.by_ref() {
            if old.starts_with("```") {
                out.push(old.to_string());
                break;
            }
        }
    }
    out.join("\n") + "\n"
}

#[test]
fn the_cli_page_blocks_are_the_current_help() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/cli.md");
    let page = read(&path);
    let fresh = refreshed_cli_page(&page);
    if std::env::var_os("PHRIT_WRITE_DOCS").is_some() {
        std::fs::write(&path, &fresh).expect("write docs/cli.md");
        return;
    }
    let stale: Vec<&str> = page
        .lines()
        .zip(fresh.lines())
        .filter(|(a, b)| a != b)
        .map(|(a, _)| a)
        .take(5)
        .collect();
    assert!(
        page == fresh,
        "docs/cli.md's --help blocks are not the current --help (refresh them with \
         `PHRIT_WRITE_DOCS=1 cargo test --bin phrit the_cli_page_blocks`); first stale lines: \
         {stale:#?}"
    );
}
