//! The house's rules, read from the source: every module imports only modules on the floors
//! below its own, in the order `src/lib.rs` states them, and the files of one folder import
//! each other without circles.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module path below the crate root (`["fit", "shared", "energy"]`).
type ModPath = Vec<String>;

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `src/` by its module path (`mod.rs` names its folder).
fn modules() -> BTreeMap<ModPath, String> {
    fn walk(dir: &Path, prefix: &[String], out: &mut BTreeMap<ModPath, String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_stem().unwrap().to_string_lossy().to_string();
            if path.is_dir() {
                let mut p = prefix.to_vec();
                p.push(path.file_name().unwrap().to_string_lossy().to_string());
                walk(&path, &p, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let mut p = prefix.to_vec();
                if !matches!(name.as_str(), "mod" | "lib" | "main") {
                    p.push(name);
                }
                out.insert(p, std::fs::read_to_string(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(&src(), &[], &mut out);
    out
}

/// The code of a file without its unit tests, comments and string literals.
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let mut in_str = false;
        let mut prev = ' ';
        let mut kept = String::new();
        for c in line.chars() {
            if !in_str && c == '/' && prev == '/' {
                kept.pop();
                break;
            }
            if c == '"' && prev != '\\' {
                in_str = !in_str;
            } else if !in_str {
                kept.push(c);
            }
            prev = c;
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// The paths a file names: `crate::…`, `super::…` and `self::…` paths in its code, with the
/// braces of `use` lists expanded (`use super::{a, b::c}` names `super::a` and `super::b::c`).
fn named_paths(code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    // `use` declarations, braces expanded.
    let mut rest = code;
    while let Some(i) = rest.find("use ") {
        let before = rest[..i].chars().last();
        rest = &rest[i + 4..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let Some(end) = rest.find(';') else { break };
        let decl = rest[..end].split_whitespace().collect::<Vec<_>>().join(" ");
        expand(&decl, &mut out);
        rest = &rest[end..];
    }
    // Paths in expressions and types.
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let starts = |w: &str| {
            w.chars()
                .enumerate()
                .all(|(k, c)| bytes.get(i + k) == Some(&c))
                && (i == 0 || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_'))
        };
        if ["crate::", "super::", "self::"].iter().any(|w| starts(w)) {
            let mut j = i;
            while j < bytes.len()
                && (bytes[j].is_alphanumeric() || bytes[j] == '_' || bytes[j] == ':')
            {
                j += 1;
            }
            let path: String = bytes[i..j].iter().collect();
            out.push(
                path.split("::")
                    .filter(|s| !s.is_empty())
                    .map(String::from)
                    .collect(),
            );
            i = j;
        } else {
            i += 1;
        }
    }
    out.retain(|p| {
        matches!(
            p.first().map(String::as_str),
            Some("crate" | "super" | "self")
        )
    });
    out
}

/// `a::b::{c, d::{e, f}}` into its paths.
fn expand(decl: &str, out: &mut Vec<Vec<String>>) {
    let decl = decl.trim();
    let Some(open) = decl.find('{') else {
        let path = decl.split(" as ").next().unwrap_or(decl);
        out.push(
            path.split("::")
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect(),
        );
        return;
    };
    let prefix = decl[..open].trim().trim_end_matches("::");
    let inner = &decl[open + 1..decl.rfind('}').unwrap_or(decl.len())];
    let mut depth = 0;
    let mut start = 0;
    let mut parts = Vec::new();
    for (k, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..k]);
                start = k + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    for part in parts.into_iter().map(str::trim).filter(|p| !p.is_empty()) {
        if part == "self" {
            expand(prefix, out);
        } else {
            expand(&format!("{prefix}::{part}"), out);
        }
    }
}

/// The module a path names, from module `at`: the longest module path it starts with.
fn resolve(path: &[String], at: &[String], mods: &BTreeMap<ModPath, String>) -> Option<ModPath> {
    let (mut base, mut rest) = (Vec::new(), path);
    match rest.first().map(String::as_str) {
        Some("crate") => rest = &rest[1..],
        Some("super" | "self") => {
            base = at.to_vec();
            while let Some(first) = rest.first() {
                match first.as_str() {
                    "super" => {
                        base.pop();
                    }
                    "self" => {}
                    _ => break,
                }
                rest = &rest[1..];
            }
        }
        _ => return None,
    }
    let full: Vec<String> = base.into_iter().chain(rest.iter().cloned()).collect();
    (1..=full.len())
        .rev()
        .map(|n| full[..n].to_vec())
        .find(|p| mods.contains_key(p))
}

/// Each module's imports of other modules.
fn imports(mods: &BTreeMap<ModPath, String>) -> BTreeMap<ModPath, BTreeSet<ModPath>> {
    mods.iter()
        .map(|(m, text)| {
            let to = named_paths(&code(text))
                .iter()
                .filter_map(|p| resolve(p, m, mods))
                .filter(|t| t != m)
                .collect();
            (m.clone(), to)
        })
        .collect()
}

/// The floors `src/lib.rs`'s doc states: module name → floor number.
fn floors() -> BTreeMap<String, usize> {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let mut out = BTreeMap::new();
    let mut floor = 0;
    for line in lib.lines().filter_map(|l| l.strip_prefix("//!")) {
        let line = line.trim_start();
        if let Some((n, _)) = line.split_once(". ")
            && let Ok(n) = n.parse::<usize>()
        {
            floor = n;
        }
        if floor == 0 {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("[`") {
            rest = &rest[i + 2..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            out.entry(name).or_insert(floor);
        }
        if line.contains("`app` (feature") {
            out.entry("app".to_string()).or_insert(floor);
        }
        if line.contains("binary's `cli`") {
            // Above it all.
            out.entry("cli".to_string()).or_insert(floor + 1);
        }
    }
    out
}

#[test]
fn no_module_imports_a_module_on_its_floor_or_above() {
    let mods = modules();
    let floors = floors();
    let mut bad = Vec::new();
    for top in mods.keys().filter_map(|m| m.first()) {
        assert!(
            floors.contains_key(top),
            "src/lib.rs states no floor for `{top}`"
        );
    }
    for (from, to) in imports(&mods) {
        let (Some(a), true) = (from.first(), !from.is_empty()) else {
            continue;
        };
        for t in to {
            let Some(b) = t.first().filter(|b| *b != a) else {
                continue;
            };
            if floors[b] >= floors[a] {
                bad.push(format!("{} → {}", from.join("/"), t.join("/")));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "imports that run up or across the floors: {bad:#?}"
    );
}

#[test]
fn the_files_of_a_folder_import_each_other_without_circles() {
    let mods = modules();
    // Within each folder, file → sibling file (imports of a sibling's children count as the
    // sibling's).
    let mut graph: BTreeMap<ModPath, BTreeSet<ModPath>> = BTreeMap::new();
    for (from, to) in imports(&mods) {
        for t in to {
            let common = from.iter().zip(&t).take_while(|(a, b)| a == b).count();
            if common < from.len() && common < t.len() {
                graph
                    .entry(from[..=common].to_vec())
                    .or_default()
                    .insert(t[..=common].to_vec());
            }
        }
    }
    // A circle: a node that reaches itself.
    let mut circles = Vec::new();
    for start in graph.keys() {
        let mut seen = BTreeSet::new();
        let mut stack: Vec<&ModPath> = graph[start].iter().collect();
        while let Some(n) = stack.pop() {
            if n == start {
                circles.push(start.join("/"));
                break;
            }
            if seen.insert(n.clone())
                && let Some(next) = graph.get(n)
            {
                stack.extend(next);
            }
        }
    }
    assert!(circles.is_empty(), "files in an import circle: {circles:?}");
}

#[test]
fn the_path_reader_sees_uses_braces_and_paths() {
    let mut out = Vec::new();
    expand("super::{a, b::{c, self}, crate_x as y}", &mut out);
    assert_eq!(
        out,
        [
            vec!["super", "a"],
            vec!["super", "b", "c"],
            vec!["super", "b"],
            vec!["super", "crate_x"]
        ]
    );
    let c = code("use crate::x::Y; // crate::z\nlet s = \"crate::q\"; crate::w::f();\n");
    let named = named_paths(&c);
    assert!(named.contains(&vec!["crate".to_string(), "x".into(), "Y".into()]));
    assert!(named.contains(&vec!["crate".to_string(), "w".into(), "f".into()]));
    assert!(
        !named
            .iter()
            .any(|p| p.contains(&"z".to_string()) || p.contains(&"q".to_string()))
    );
}
