//! Reading the workspace's own source for its shape: which module uses which, how long functions
//! and files are. A small scanner, not a parser: it blanks out comments (doc comments included),
//! string and character literals, drops `#[cfg(test)]` items, and then looks at what is left.
//!
//! - Module graph: every `crate::…` and `super::…` path in a crate's `src/` (its library: `main.rs`
//!   and `src/bin/` are left out) is resolved to the module it names, through the `pub use`
//!   re-exports of `lib.rs` and of each directory module. A path from inside module `a::x` to
//!   `a::y::…` is an edge `x → y` of directory module `a`; a path from `a::…` to `b::…` is an edge
//!   `a → b` of the crate root. A module's use of its own parent's items is no edge. Test code
//!   (`#[cfg(test)]` modules and the files they name) is left out: tests may reach anywhere.
//! - Shape: the length of every `fn` (from the line of `fn` to that of its closing brace) and the
//!   lines of a file outside its test modules.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One source file of a crate's library, as the scanner sees it.
#[derive(Clone, Debug)]
pub struct SourceFile {
    /// The file.
    pub path: PathBuf,
    /// Its module path inside the crate (`[]` for `lib.rs`, `["sim", "ode"]` for `sim/ode.rs`).
    pub module: Vec<String>,
    /// Whether it is a directory module (`lib.rs`, `x/mod.rs`, or `x.rs` beside a folder `x/`).
    pub directory: bool,
    /// The text with comments and literals blanked and test items removed (byte offsets and lines
    /// kept).
    pub code: String,
    /// The original text with only the test items removed (byte offsets and lines kept).
    pub non_test_text: String,
    /// Whether the whole file is test code (named by a `#[cfg(test)] mod …;`).
    pub test_only: bool,
}

/// A crate's library sources.
#[derive(Clone, Debug)]
pub struct CrateSources {
    /// The crate's folder name (`runtime`, `model-spec`, …).
    pub name: String,
    /// Every file of the library's module tree.
    pub files: Vec<SourceFile>,
}

/// `text` with comments, string literals and character literals replaced by spaces (one per byte,
/// newlines kept, so byte offsets and line numbers stay).
pub fn blank_comments_and_literals(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, c: char| {
        if c == '\n' {
            out.push('\n');
        } else {
            out.extend(std::iter::repeat_n(' ', c.len_utf8()));
        }
    };
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                blank(&mut out, chars[i]);
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < chars.len() {
                if chars[i] == '/' && chars.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
            }
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && !ident_before(&chars, i) {
            // a raw string r"…" or r#"…"#
            let mut j = i + 1;
            let mut hashes = 0;
            while chars.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if chars.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            let end: String = std::iter::once('"')
                .chain(std::iter::repeat_n('#', hashes))
                .collect();
            let body_start = j + 1;
            let mut k = body_start;
            while k < chars.len() && !chars[k..].starts_with(&end.chars().collect::<Vec<_>>()[..]) {
                k += 1;
            }
            for &ch in &chars[i..(k + end.len()).min(chars.len())] {
                blank(&mut out, ch);
            }
            i = k + end.len();
        } else if c == '"' {
            blank(&mut out, c);
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                if chars[i] == '\\' {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
                if i < chars.len() {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
            }
            if i < chars.len() {
                blank(&mut out, chars[i]);
                i += 1;
            }
        } else if c == '\'' {
            // a character literal ('a', '\n', '\u{1F600}'), not a lifetime ('a without a closing ')
            let close = if next == Some('\\') {
                (i + 2..chars.len().min(i + 12)).find(|&k| chars[k] == '\'')
            } else if chars.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match close {
                Some(k) => {
                    for &ch in &chars[i..=k] {
                        blank(&mut out, ch);
                    }
                    i = k + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn ident_before(chars: &[char], i: usize) -> bool {
    i > 0 && (chars[i - 1].is_alphanumeric() || chars[i - 1] == '_')
}

/// The byte index of the brace that closes the one opening at `open` in blanked `code`.
fn matching_brace(code: &[u8], open: usize) -> Option<usize> {
    let mut depth = 0usize;
    for (k, &b) in code.iter().enumerate().skip(open) {
        match b {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return Some(k);
                }
            }
            _ => {}
        }
    }
    None
}

/// The byte ranges of the `#[cfg(test)]` items of blanked `code`, and the names of the modules
/// declared `#[cfg(test)] mod name;` (whose files are test code).
pub fn test_items(code: &str) -> (Vec<std::ops::Range<usize>>, Vec<String>) {
    let mut ranges = Vec::new();
    let mut test_modules = Vec::new();
    let mut from = 0;
    while let Some(found) = code[from..].find("#[cfg(test)]") {
        let start = from + found;
        let after = start + "#[cfg(test)]".len();
        // the item: up to its `;` or its braced body, whichever comes first
        let semi = code[after..].find(';').map(|k| after + k);
        let brace = code[after..].find('{').map(|k| after + k);
        let end = match (semi, brace) {
            (Some(s), brace) if brace.is_none_or(|b| s < b) => {
                let decl = code[after..s].trim();
                let name = decl
                    .strip_prefix("mod ")
                    .or_else(|| decl.strip_prefix("pub mod "))
                    .or_else(|| decl.strip_prefix("pub(crate) mod "));
                if let Some(name) = name {
                    test_modules.push(name.trim().to_string());
                }
                s
            }
            (_, Some(b)) => matching_brace(code.as_bytes(), b).unwrap_or(code.len() - 1),
            (_, None) => code.len() - 1,
        };
        ranges.push(start..end + 1);
        from = end + 1;
    }
    (ranges, test_modules)
}

/// `text` with the byte `ranges` replaced by spaces (newlines kept). The ranges start and end on
/// ASCII characters (`#` and `;` or `}`), so what is left is valid UTF-8.
fn without(text: &str, ranges: &[std::ops::Range<usize>]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for range in ranges {
        for b in &mut bytes[range.clone()] {
            if *b != b'\n' {
                *b = b' ';
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// The library sources of the crate in `dir` (`dir/src/lib.rs` and the module tree below it).
pub fn crate_sources(dir: &Path) -> CrateSources {
    let src = dir.join("src");
    let mut files = Vec::new();
    collect(&src.join("lib.rs"), Vec::new(), true, false, &mut files);
    CrateSources {
        name: dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        files,
    }
}

/// Reads `path` as the module `module` and, for a directory module, the files of its children.
fn collect(
    path: &Path,
    module: Vec<String>,
    directory: bool,
    test_only: bool,
    files: &mut Vec<SourceFile>,
) {
    let Ok(text) = std::fs::read_to_string(path) else {
        return;
    };
    let blanked = blank_comments_and_literals(&text);
    let (ranges, test_modules) = test_items(&blanked);
    let code = without(&blanked, &ranges);
    let non_test_text = without(&text, &ranges);
    // the folder of this module's children
    let children_dir = if directory {
        path.parent().map(Path::to_path_buf)
    } else {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        path.parent().zip(stem).map(|(p, s)| p.join(s))
    };
    let mut declared = Vec::new();
    for line in blanked.lines() {
        let line = line.trim();
        let decl = line
            .strip_prefix("pub mod ")
            .or_else(|| line.strip_prefix("pub(crate) mod "))
            .or_else(|| line.strip_prefix("mod "));
        if let Some(name) = decl.and_then(|d| d.strip_suffix(';')) {
            declared.push(name.trim().to_string());
        }
    }
    let has_children = !declared.is_empty();
    files.push(SourceFile {
        path: path.to_path_buf(),
        module: module.clone(),
        directory: directory || has_children,
        code,
        non_test_text,
        test_only,
    });
    let Some(dir) = children_dir else { return };
    for name in declared {
        let child_test = test_only || test_modules.contains(&name);
        let mut child = module.clone();
        child.push(name.clone());
        let flat = dir.join(format!("{name}.rs"));
        let nested = dir.join(&name).join("mod.rs");
        if flat.is_file() {
            collect(&flat, child, false, child_test, files);
        } else if nested.is_file() {
            collect(&nested, child, true, child_test, files);
        }
    }
}

/// The identifiers of a `use` group or path after `crate::`/`super::` at byte `at` of `code`:
/// every path it names, as segments (`crate::{a::X, b}` gives `[a, X]` and `[b]`).
fn paths_at(code: &str, at: usize) -> Vec<Vec<String>> {
    let rest = &code[at..];
    if let Some(group) = rest.strip_prefix('{') {
        let end = matching_brace(rest.as_bytes(), 0).unwrap_or(rest.len());
        let inner = &group[..end.saturating_sub(1)];
        let mut out = Vec::new();
        let mut depth = 0;
        let mut start = 0;
        for (k, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    out.extend(paths_at(inner[start..k].trim_start(), 0));
                    start = k + 1;
                }
                _ => {}
            }
        }
        out.extend(paths_at(inner[start..].trim_start(), 0));
        return out;
    }
    let mut segments = Vec::new();
    let mut rest = rest;
    loop {
        let ident: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if ident.is_empty() {
            if rest.starts_with('{') {
                // a nested group: each of its paths continues these segments
                return paths_at(rest, 0)
                    .into_iter()
                    .map(|tail| segments.iter().cloned().chain(tail).collect())
                    .collect();
            }
            break;
        }
        rest = &rest[ident.len()..];
        segments.push(ident);
        match rest.strip_prefix("::") {
            Some(r) => rest = r,
            None => break,
        }
    }
    if segments.is_empty() {
        Vec::new()
    } else {
        vec![segments]
    }
}

/// Every `crate::…` and `super::…` path of `file`, as absolute module-tree paths (items included).
fn absolute_paths(file: &SourceFile) -> Vec<Vec<String>> {
    let code = &file.code;
    let bytes = code.as_bytes();
    let mut out = Vec::new();
    for keyword in ["crate::", "super::"] {
        let mut from = 0;
        while let Some(found) = code[from..].find(keyword) {
            let start = from + found;
            from = start + keyword.len();
            let preceded = start > 0
                && (bytes[start - 1].is_ascii_alphanumeric()
                    || bytes[start - 1] == b'_'
                    || bytes[start - 1] == b':');
            if preceded {
                continue;
            }
            let mut base: Vec<String> = if keyword == "crate::" {
                Vec::new()
            } else {
                // `super` of a file module is its parent; of a directory module, its parent too
                let mut m = file.module.clone();
                m.pop();
                m
            };
            let mut at = from;
            if keyword == "super::" {
                while code[at..].starts_with("super::") {
                    base.pop();
                    at += "super::".len();
                }
            }
            for tail in paths_at(code, at) {
                out.push(base.iter().cloned().chain(tail).collect());
            }
        }
    }
    out
}

/// `pub use child::{A, B};` of a directory module's file: item name → child module.
fn re_exports(file: &SourceFile) -> BTreeMap<String, String> {
    let mut map = BTreeMap::new();
    for statement in file.code.split(';') {
        let s = statement.trim();
        let Some(path) = s.strip_prefix("pub use ") else {
            continue;
        };
        let path = path.trim_start_matches("self::");
        for segments in paths_at(path, 0) {
            if segments.len() >= 2 {
                map.insert(segments[segments.len() - 1].clone(), segments[0].clone());
            }
        }
    }
    map
}

/// The module graphs of a crate: for every directory module (`[]` for the root), the edges
/// `child → child` between its direct children.
pub fn module_graphs(sources: &CrateSources) -> BTreeMap<Vec<String>, BTreeSet<(String, String)>> {
    let modules: BTreeMap<Vec<String>, &SourceFile> = sources
        .files
        .iter()
        .map(|f| (f.module.clone(), f))
        .collect();
    // resolves an absolute path to the deepest module it names
    let resolve = |path: &[String]| -> Vec<String> {
        let mut module: Vec<String> = Vec::new();
        for segment in path {
            let mut candidate = module.clone();
            candidate.push(segment.clone());
            if modules.contains_key(&candidate) {
                module = candidate;
                continue;
            }
            // an item re-exported by the module reached so far
            match modules.get(&module).map(|f| re_exports(f)) {
                Some(map) if map.contains_key(segment) => {
                    let mut child = module.clone();
                    child.push(map[segment].clone());
                    if modules.contains_key(&child) {
                        module = child;
                    }
                }
                _ => {}
            }
            break;
        }
        module
    };
    let mut graphs: BTreeMap<Vec<String>, BTreeSet<(String, String)>> = BTreeMap::new();
    for file in sources.files.iter().filter(|f| f.directory) {
        graphs.entry(file.module.clone()).or_default();
    }
    for file in sources.files.iter().filter(|f| !f.test_only) {
        for path in absolute_paths(file) {
            let target = resolve(&path);
            let common = file
                .module
                .iter()
                .zip(&target)
                .take_while(|(a, b)| a == b)
                .count();
            if common < file.module.len() && common < target.len() {
                let directory = file.module[..common].to_vec();
                graphs
                    .entry(directory)
                    .or_default()
                    .insert((file.module[common].clone(), target[common].clone()));
            }
        }
    }
    graphs
}

/// The cycles of one graph: per strongly connected component of more than one node, one cycle
/// through it, as node names (first repeated at the end).
pub fn cycles(edges: &BTreeSet<(String, String)>) -> Vec<Vec<String>> {
    let nodes: BTreeSet<&String> = edges.iter().flat_map(|(a, b)| [a, b]).collect();
    let successors = |n: &String| -> Vec<&String> {
        edges
            .iter()
            .filter(|(a, _)| a == n)
            .map(|(_, b)| b)
            .collect()
    };
    let reaches = |from: &String, to: &String| -> Option<Vec<String>> {
        // breadth-first, with the path back
        let mut previous: BTreeMap<&String, &String> = BTreeMap::new();
        let mut queue = std::collections::VecDeque::from([from]);
        while let Some(n) = queue.pop_front() {
            for s in successors(n) {
                if s == to {
                    let mut path = vec![to.clone()];
                    let mut k = n;
                    while k != from {
                        path.push(k.clone());
                        k = previous[k];
                    }
                    path.push(from.clone());
                    path.reverse();
                    return Some(path);
                }
                if s != from && !previous.contains_key(s) {
                    previous.insert(s, n);
                    queue.push_back(s);
                }
            }
        }
        None
    };
    let mut seen: BTreeSet<String> = BTreeSet::new();
    let mut out = Vec::new();
    for n in nodes {
        if seen.contains(n) {
            continue;
        }
        if let Some(cycle) = reaches(n, n) {
            seen.extend(cycle.iter().cloned());
            out.push(cycle);
        }
    }
    out
}

/// Every cycle of every module graph of the crates in `dirs`, as `crate: a::b → c → b` lines.
pub fn workspace_cycles(dirs: &[PathBuf]) -> Vec<String> {
    let mut out = Vec::new();
    for dir in dirs {
        let sources = crate_sources(dir);
        for (directory, edges) in module_graphs(&sources) {
            for cycle in cycles(&edges) {
                let prefix = if directory.is_empty() {
                    String::new()
                } else {
                    format!("{}::", directory.join("::"))
                };
                let names: Vec<String> = cycle.iter().map(|n| format!("{prefix}{n}")).collect();
                out.push(format!("{}: {}", sources.name, names.join(" → ")));
            }
        }
    }
    out
}

/// A function longer than allowed: file, first line (from 1), name, length in lines.
#[derive(Clone, Debug, PartialEq)]
pub struct LongFunction {
    /// The file.
    pub path: PathBuf,
    /// Line of `fn`, from 1.
    pub line: usize,
    /// The function's name.
    pub name: String,
    /// Lines from `fn` to the closing brace, both included.
    pub lines: usize,
}

/// Every function of `file` outside its test code, with its length in lines.
pub fn function_lengths(file: &SourceFile) -> Vec<LongFunction> {
    let code = &file.code;
    let bytes = code.as_bytes();
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(found) = code[from..].find("fn ") {
        let start = from + found;
        from = start + 3;
        if start > 0 && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_') {
            continue;
        }
        let name: String = code[from..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue; // a `fn(…)` type
        }
        // the body: the first `{` before any `;` (a trait method without a body has none)
        let Some(open) = code[from..].find(['{', ';']).map(|k| from + k) else {
            break;
        };
        if bytes[open] == b';' {
            continue;
        }
        let Some(close) = matching_brace(bytes, open) else {
            break;
        };
        let line = code[..start].matches('\n').count() + 1;
        let end_line = code[..close].matches('\n').count() + 1;
        out.push(LongFunction {
            path: file.path.clone(),
            line,
            name,
            lines: end_line - line + 1,
        });
    }
    out
}

/// Lines of `file` outside its test code, blank lines not counted (comments are: they are part of
/// what a reader reads).
pub fn non_test_lines(file: &SourceFile) -> usize {
    if file.test_only {
        return 0;
    }
    file.non_test_text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .count()
}
