//! The house rules of the source tree, checked: small files and functions, the pipeline's layer
//! order, no import cycle between files, and docs that stand alone (nothing points outside the
//! repository or to an issue tracker).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

#[path = "support/functions.rs"]
mod functions;
use functions::function_lengths;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const MAX_LINES: usize = 600;
/// The longest function allowed, in lines of code (blank and comment-only lines not counted).
const MAX_FN_LINES: usize = 100;

/// The library's top-level modules in dependency order: a module may use only modules of a
/// lower or equal layer (equal: siblings that do not use each other).
const LAYERS: [(&str, u8); 10] = [
    ("config", 0),
    ("robot", 1),
    ("trajectory", 1),
    ("export", 2),
    ("control", 3),
    ("plant", 3),
    ("run", 4),
    ("record", 5),
    ("identify", 6),
    ("experiments", 7),
];

fn files_under(dir: &Path, ext: &[&str], out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if p.is_dir() {
            if name != "target" && !name.starts_with('.') && name != "img" {
                files_under(&p, ext, out);
            }
        } else if ext.iter().any(|x| name.ends_with(x)) {
            out.push(p);
        }
    }
}

fn rust_sources() -> Vec<PathBuf> {
    let mut v = Vec::new();
    files_under(&Path::new(ROOT).join("src"), &[".rs"], &mut v);
    v.sort();
    v
}

/// `src/a/b.rs` -> ["a", "b"]; `src/a/mod.rs` -> ["a"]; `src/lib.rs` -> [].
fn module_path(file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(Path::new(ROOT).join("src")).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts
}

fn layer(top: &str) -> Option<u8> {
    LAYERS.iter().find(|(m, _)| *m == top).map(|(_, l)| *l)
}

/// The `crate::...` paths a file names (in `use` items and inline), with `super::` resolved,
/// ignoring comment lines and test modules.
fn crate_paths(file: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(file).unwrap();
    let me = module_path(file);
    let is_mod = file.ends_with("mod.rs") || file.ends_with("lib.rs");
    let mut out = Vec::new();
    for line in text.lines() {
        let l = line.trim_start();
        if l.starts_with("//") {
            continue;
        }
        if l.starts_with("#[cfg(test)]") {
            break; // tests may reach further down the pipeline than the module itself
        }
        for (prefix, base) in [
            ("crate::", Vec::new()),
            ("super::", {
                // `super` of a file module is its parent module; of a mod.rs, the grandparent.
                let mut b = me.clone();
                b.pop();
                if is_mod {
                    b.pop();
                }
                b
            }),
        ] {
            let mut rest = l;
            while let Some(i) = rest.find(prefix) {
                let before = rest[..i].chars().last();
                rest = &rest[i + prefix.len()..];
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                    continue;
                }
                let mut path = base.clone();
                for seg in rest.split("::") {
                    let seg: String = seg
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if seg.is_empty() || seg.chars().next().unwrap().is_uppercase() {
                        break;
                    }
                    path.push(seg);
                }
                if !path.is_empty() {
                    out.push(path);
                }
            }
        }
    }
    out
}

/// The source file a module path lands in (the longest prefix that is a file), or None for a
/// module index (`mod.rs`), which only lists and re-exports.
fn file_of(path: &[String]) -> Option<PathBuf> {
    let src = Path::new(ROOT).join("src");
    for n in (1..=path.len()).rev() {
        let mut p = src.clone();
        for s in &path[..n] {
            p.push(s);
        }
        let file = p.with_extension("rs");
        if file.is_file() {
            return Some(file);
        }
        if p.join("mod.rs").is_file() {
            return None;
        }
    }
    None
}

#[test]
fn no_source_file_is_over_600_lines() {
    let mut long = Vec::new();
    let mut all = rust_sources();
    for dir in ["tests", "benches", "examples"] {
        files_under(&Path::new(ROOT).join(dir), &[".rs"], &mut all);
    }
    files_under(&Path::new(ROOT).join("validation"), &[".py"], &mut all);
    for f in all {
        let n = std::fs::read_to_string(&f).unwrap().lines().count();
        if n > MAX_LINES {
            long.push(format!("{} ({n} lines)", f.display()));
        }
    }
    assert!(long.is_empty(), "over {MAX_LINES} lines: {long:?}");
}

#[test]
fn the_function_length_counter_counts_what_it_should() {
    let text = "fn a() {\n    let s = \"}\"; // }\n\n    /* { */ let c = '{';\n}\n\
                fn b<'x>(v: &'x str) -> &'x str {\n    let r = r#\"{\"#;\n    v\n}\n\
                trait T { fn c(&self); }\n";
    let got = function_lengths(text);
    let names: Vec<(&str, usize)> = got.iter().map(|(n, _, l)| (n.as_str(), *l)).collect();
    assert_eq!(names, [("a", 4), ("b", 4)]);
    // Nested functions count inside their parent too.
    assert_eq!(function_lengths("fn p() {\n fn q() {\n }\n}\n")[0].2, 4);
}

#[test]
fn no_function_is_over_100_lines() {
    let mut long = Vec::new();
    for f in rust_sources() {
        let text = std::fs::read_to_string(&f).unwrap();
        for (name, line, n) in function_lengths(&text) {
            if n > MAX_FN_LINES {
                long.push(format!("{}:{line}: fn {name} ({n} lines)", f.display()));
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines of code (split them along what they do): {long:#?}"
    );
}

#[test]
fn the_src_root_holds_the_pipeline_and_little_else() {
    let entries: Vec<String> = std::fs::read_dir(Path::new(ROOT).join("src"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert!(entries.len() <= 12, "src/ has {entries:?}");
    for e in &entries {
        let m = e.trim_end_matches(".rs");
        assert!(
            layer(m).is_some() || m == "lib" || m == "bin",
            "src/{e} is not a pipeline stage"
        );
    }
}

#[test]
fn modules_use_only_earlier_stages_of_the_pipeline() {
    let mut wrong = Vec::new();
    for f in rust_sources() {
        let me = module_path(&f);
        let Some(my_layer) = me.first().and_then(|m| layer(m)) else {
            continue; // lib.rs
        };
        for p in crate_paths(&f) {
            if let Some(l) = layer(&p[0]) {
                if l > my_layer {
                    wrong.push(format!("{} uses crate::{}", f.display(), p.join("::")));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
}

#[test]
fn no_import_cycle_between_files() {
    let mut graph: BTreeMap<PathBuf, BTreeSet<PathBuf>> = BTreeMap::new();
    for f in rust_sources() {
        let deps = crate_paths(&f)
            .iter()
            .filter_map(|p| file_of(p))
            .filter(|d| *d != f)
            .collect();
        graph.insert(f, deps);
    }
    // Depth-first search with colours; a grey node reached again closes a cycle.
    fn visit(
        n: &PathBuf,
        g: &BTreeMap<PathBuf, BTreeSet<PathBuf>>,
        colour: &mut BTreeMap<PathBuf, u8>,
        stack: &mut Vec<PathBuf>,
        cycles: &mut Vec<String>,
    ) {
        colour.insert(n.clone(), 1);
        stack.push(n.clone());
        for d in g.get(n).into_iter().flatten() {
            match colour.get(d).copied().unwrap_or(0) {
                0 => visit(d, g, colour, stack, cycles),
                1 => {
                    let i = stack.iter().position(|s| s == d).unwrap();
                    let names: Vec<String> = stack[i..]
                        .iter()
                        .map(|p| p.strip_prefix(ROOT).unwrap().display().to_string())
                        .collect();
                    cycles.push(names.join(" -> "));
                }
                _ => {}
            }
        }
        stack.pop();
        colour.insert(n.clone(), 2);
    }
    let mut colour = BTreeMap::new();
    let mut cycles = Vec::new();
    for n in graph.keys() {
        if colour.get(n).copied().unwrap_or(0) == 0 {
            visit(n, &graph, &mut colour, &mut Vec::new(), &mut cycles);
        }
    }
    assert!(cycles.is_empty(), "import cycles: {cycles:#?}");
}

/// The tracker's word for an entry. Texts are matched against it and the names below at run
/// time, so that this file does not itself contain what it looks for.
const TRACKER_WORD: &str = "issue";

/// Files that live beside the repository, never in a clone: a reference to them cannot be
/// followed.
fn outside_files() -> [String; 2] {
    [["MODEL", "md"].join("."), ["..", "shared"].join("/")]
}

/// The tracker's word, optionally plural, then a number (`#` allowed): a reference to an entry
/// of a tracker a reader cannot see.
fn names_an_issue(line: &str) -> bool {
    let lower = line.to_lowercase();
    let b = lower.as_bytes();
    let mut from = 0;
    while let Some(i) = lower[from..].find(TRACKER_WORD) {
        let at = from + i;
        from = at + 5;
        if at > 0 && b[at - 1].is_ascii_alphanumeric() {
            continue;
        }
        let mut j = at + 5;
        if b.get(j) == Some(&b's') {
            j += 1;
        }
        while matches!(b.get(j), Some(b' ' | b'#')) {
            j += 1;
        }
        if j > at + 5 && b.get(j).is_some_and(u8::is_ascii_digit) {
            return true;
        }
    }
    false
}

#[test]
fn docs_and_code_stand_alone() {
    let root = Path::new(ROOT);
    let mut files = Vec::new();
    for dir in [
        "src",
        "tests",
        "benches",
        "examples",
        "docs",
        "validation",
        "models",
        "scripts",
        "deploy",
        ".ci",
    ] {
        files_under(
            &root.join(dir),
            &[
                ".rs", ".md", ".py", ".toml", ".sh", ".xml", ".urdf", ".yaml", ".c", "run",
            ],
            &mut files,
        );
    }
    for f in ["README.md", "CONTRIBUTING.md", "Cargo.toml"] {
        files.push(root.join(f));
    }
    let outside = outside_files();
    let mut hits = Vec::new();
    for f in &files {
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        for (n, line) in text.lines().enumerate() {
            if outside.iter().any(|o| line.contains(o.as_str())) || names_an_issue(line) {
                hits.push(format!(
                    "{}:{}: {}",
                    f.strip_prefix(root).unwrap().display(),
                    n + 1,
                    line.trim()
                ));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "{} references outside the repository: {hits:#?}",
        hits.len()
    );
}

#[test]
fn the_issue_reference_detector_sees_what_it_should() {
    let w = TRACKER_WORD;
    let cap = format!("{}{}", w[..1].to_uppercase(), &w[1..]);
    assert!(names_an_issue(&format!("see {w} 4 item 7")));
    assert!(names_an_issue(&format!("({cap}s 3 and 8)")));
    assert!(names_an_issue(&format!("{w} #12")));
    assert!(!names_an_issue(&format!("an {w} with the solver")));
    assert!(!names_an_issue(&format!("t{w} 3")));
}

/// Relative link targets of a markdown text: `](target)` not starting with a scheme or `#`.
fn relative_links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        let Some(end) = rest.find(')') else { break };
        let target = rest[..end].split('#').next().unwrap_or("").trim();
        if !target.is_empty() && !target.contains("://") && !target.starts_with("mailto:") {
            out.push(target.to_string());
        }
    }
    out
}

#[test]
fn readme_is_a_short_orientation_whose_links_resolve() {
    let root = Path::new(ROOT);
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    assert!(
        readme.len() <= 10_500,
        "README.md is {} bytes",
        readme.len()
    );
    let first_block = readme.split("```").nth(1).unwrap_or("");
    assert!(
        first_block.contains("cargo run --release -- simulate")
            && first_block.contains("bash scripts/test-all.sh"),
        "the README must open with the two commands"
    );
    let mut pages = vec![root.join("README.md"), root.join("CONTRIBUTING.md")];
    files_under(&root.join("docs"), &[".md"], &mut pages);
    let mut broken = Vec::new();
    for page in pages {
        let text = std::fs::read_to_string(&page).unwrap();
        for link in relative_links(&text) {
            if !page.parent().unwrap().join(&link).exists() {
                broken.push(format!(
                    "{}: {link}",
                    page.strip_prefix(root).unwrap().display()
                ));
            }
        }
    }
    assert!(broken.is_empty(), "broken links: {broken:#?}");
}

#[test]
fn module_indexes_only_list_and_re_export() {
    let mut items = Vec::new();
    for f in rust_sources().iter().filter(|f| f.ends_with("mod.rs")) {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let l = line.trim_start();
            let l = l
                .strip_prefix("pub ")
                .or(l.strip_prefix("pub(crate) "))
                .unwrap_or(l);
            let item = [
                "fn ", "struct ", "enum ", "trait ", "impl", "const ", "static ", "type ",
            ];
            if item.iter().any(|k| l.starts_with(k)) {
                items.push(format!("{}:{}: {}", f.display(), n + 1, line.trim()));
            }
        }
    }
    assert!(items.is_empty(), "mod.rs files that hold code: {items:#?}");
}

/// Files whose `Result<_, String>` are still to be given a typed error; the list may only
/// shrink (a listed file that has none left fails the check, so that it is taken off).
const STRING_ERRORS_PENDING: [&str; 0] = [];

/// The error types written as `Result<T, E>` in a line, nested ones included: each `E`.
fn result_error_types(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(i) = line[from..].find("Result<") {
        let start = from + i + "Result<".len();
        from = start;
        if line[..start - "Result<".len()]
            .chars()
            .last()
            .is_some_and(|c| c.is_alphanumeric() || c == '_')
        {
            continue; // `FooResult<`
        }
        let (mut depth, mut last_comma) = (0i32, None);
        for (k, c) in line[start..].char_indices() {
            match c {
                '<' | '(' | '[' => depth += 1,
                ',' if depth == 0 => last_comma = Some(start + k + 1),
                '>' | ')' | ']' if depth > 0 => depth -= 1,
                '>' => {
                    if let Some(comma) = last_comma {
                        out.push(line[comma..start + k].trim().to_string());
                    }
                    break;
                }
                _ => {}
            }
        }
    }
    out
}

#[test]
fn the_string_error_detector_sees_what_it_should() {
    assert_eq!(
        result_error_types("fn f() -> Result<Result<T, String>, BenchError> {"),
        ["BenchError", "String"]
    );
    assert_eq!(
        result_error_types("pub x: Result<Vec<(u8, f64)>, String>,"),
        ["String"]
    );
    assert!(result_error_types("fn f() -> anyhow::Result<()>").is_empty());
    assert!(result_error_types("fn f() -> IoResult<u8, String>").is_empty());
}

/// Library errors are `thiserror` types whose variants carry the facts (file, key, value,
/// range): no library signature or field returns `Result<_, String>` (the CLI uses anyhow).
#[test]
fn library_errors_are_typed_not_strings() {
    let src = Path::new(ROOT).join("src");
    let mut found = Vec::new();
    let mut pending_seen = BTreeSet::new();
    for f in rust_sources() {
        let rel = f.strip_prefix(ROOT).unwrap().display().to_string();
        if f.starts_with(src.join("bin")) {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let l = line.trim_start();
            if l.starts_with("#[cfg(test)]") {
                break;
            }
            if l.starts_with("//") || !result_error_types(l).iter().any(|e| e == "String") {
                continue;
            }
            if STRING_ERRORS_PENDING.contains(&rel.as_str()) {
                pending_seen.insert(rel.clone());
            } else {
                found.push(format!("{rel}:{}: {}", n + 1, l));
            }
        }
    }
    assert!(
        found.is_empty(),
        "library code returns Result<_, String>; give the module a thiserror enum: {found:#?}"
    );
    let done: Vec<_> = STRING_ERRORS_PENDING
        .iter()
        .filter(|p| !pending_seen.contains(**p))
        .collect();
    assert!(
        done.is_empty(),
        "{done:?} no longer return Result<_, String>: take them off STRING_ERRORS_PENDING"
    );
}
