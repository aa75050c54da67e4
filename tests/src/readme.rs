//! The README's numbers convention, as code (the tests in `tests/tests/readme.rs` apply it; the
//! rule is documented in `ARCHITECTURE.md`, "Numbers in the README"):
//!
//! - A measured number lives only in a *fragment*: the text between the marker lines
//!   `<!-- BEGIN docs/evidence/NAME.md -->` and `<!-- END docs/evidence/NAME.md -->`, which must be
//!   byte-identical to that file, written by the command the README names beside it
//!   ([`fragments`], [`with_fragments_from`]).
//! - Outside fragments, prose holds no number that looks measured ([`stray_numbers`]): no number
//!   with a decimal point or an exponent (`2.3`, `1e-6`), and no integer with a unit or a factor
//!   sign after it (`85 s`, `133×`, `10 %`). Fenced code blocks and inline code (commands, option
//!   values, keys, file names) are not prose; plain counts (`14 bodies`, `Eq. 3`) are allowed, and
//!   so is a short allow-list of a scene's inputs that the caller passes.

/// One fragment of a markdown file: the file it copies and where its text lies.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fragment {
    /// The file named by its markers, relative to the repository root (`docs/evidence/bench.md`).
    pub file: String,
    /// Line number (from 1) of its BEGIN marker.
    pub line: usize,
    /// Byte range of the text between the markers (after the BEGIN line's newline, up to the
    /// start of the END line).
    pub text: std::ops::Range<usize>,
}

const BEGIN: &str = "<!-- BEGIN ";
const END: &str = "<!-- END ";
const CLOSE: &str = " -->";

/// The file a marker line names, if `line` is a marker of `kind` (`BEGIN` or `END`).
fn marker<'a>(line: &'a str, kind: &str) -> Option<&'a str> {
    line.trim_end()
        .strip_prefix(kind)?
        .strip_suffix(CLOSE)
        .map(str::trim)
}

/// The fragments of `markdown`, in order. Errors name the line: an END without its BEGIN, a BEGIN
/// inside a fragment, a fragment never closed, a file outside `docs/evidence/`.
pub fn fragments(markdown: &str) -> Result<Vec<Fragment>, String> {
    let mut found = Vec::new();
    let mut open: Option<(String, usize, usize)> = None;
    let mut offset = 0;
    for (k, line) in markdown.split_inclusive('\n').enumerate() {
        let number = k + 1;
        if let Some(file) = marker(line, BEGIN) {
            if let Some((other, at, _)) = &open {
                return Err(format!(
                    "line {number}: BEGIN {file} inside the fragment {other} of line {at}"
                ));
            }
            if !file.starts_with("docs/evidence/") || file.contains("..") {
                return Err(format!(
                    "line {number}: a fragment copies a file under docs/evidence/, not {file}"
                ));
            }
            open = Some((file.to_string(), number, offset + line.len()));
        } else if let Some(file) = marker(line, END) {
            match open.take() {
                Some((begun, at, start)) if begun == file => found.push(Fragment {
                    file: begun,
                    line: at,
                    text: start..offset,
                }),
                Some((begun, at, _)) => {
                    return Err(format!(
                        "line {number}: END {file} closes the fragment {begun} of line {at}"
                    ))
                }
                None => return Err(format!("line {number}: END {file} without its BEGIN")),
            }
        }
        offset += line.len();
    }
    match open {
        Some((file, at, _)) => Err(format!("line {at}: the fragment {file} is never closed")),
        None => Ok(found),
    }
}

/// `markdown` with the text of every fragment replaced by what `read` gives for its file: how
/// the README is brought up to date after a command rewrote its files.
pub fn with_fragments_from(
    markdown: &str,
    mut read: impl FnMut(&str) -> Result<String, String>,
) -> Result<String, String> {
    let mut out = String::with_capacity(markdown.len());
    let mut rest = 0;
    for fragment in fragments(markdown)? {
        out.push_str(&markdown[rest..fragment.text.start]);
        let text = read(&fragment.file)?;
        if !text.is_empty() && !text.ends_with('\n') {
            return Err(format!("{} does not end with a newline", fragment.file));
        }
        out.push_str(&text);
        rest = fragment.text.end;
    }
    out.push_str(&markdown[rest..]);
    Ok(out)
}

/// Units and factor signs that make an integer look measured when they follow it.
const UNITS: [&str; 35] = [
    "s", "ms", "µs", "us", "ns", "min", "minutes", "seconds", "h", "hours", "Hz", "kHz", "m", "mm",
    "cm", "µm", "km", "N", "kN", "MN", "J", "kJ", "W", "kW", "kg", "g", "rad", "deg", "°", "×",
    "%", "flops", "GB", "MB", "KB",
];

/// A number that looks measured at the start of `text` (which starts with a digit): the token,
/// with its unit when one follows.
fn measured_at(text: &str) -> Option<String> {
    let digits = |s: &str| s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len());
    let mut end = digits(text);
    let mut decimal = false;
    let rest = &text[end..];
    if rest.starts_with('.') && rest[1..].starts_with(|c: char| c.is_ascii_digit()) {
        end += 1 + digits(&rest[1..]);
        decimal = true;
    }
    let rest = &text[end..];
    if let Some(exp) = rest.strip_prefix('e') {
        let signed = exp.strip_prefix(['-', '+']).unwrap_or(exp);
        if signed.starts_with(|c: char| c.is_ascii_digit()) {
            end += 1 + (exp.len() - signed.len()) + digits(signed);
            decimal = true;
        }
    }
    let number = &text[..end];
    let after = &text[end..];
    let spaced = after
        .strip_prefix([' ', '\u{a0}', '\u{202f}'])
        .unwrap_or(after);
    let unit = UNITS.iter().filter(|u| spaced.starts_with(*u)).find(|u| {
        let next = spaced[u.len()..].chars().next();
        // a unit ends where a word would: `85 s,` and `5 m/s` but not `2 stages`
        !next.is_some_and(|c| c.is_alphanumeric() || c == '_')
    });
    match unit {
        Some(u) => Some(format!(
            "{number}{}{u}",
            &after[..after.len() - spaced.len()]
        )),
        None if decimal => Some(number.to_string()),
        None => None,
    }
}

/// The numbers of `markdown` that look measured outside its fragments, fenced code blocks and
/// inline code, except the tokens of `allowed` (exact, e.g. `"0.1 s"`): `(line from 1, token)`.
pub fn stray_numbers(markdown: &str, allowed: &[&str]) -> Result<Vec<(usize, String)>, String> {
    let inside: Vec<std::ops::Range<usize>> =
        fragments(markdown)?.into_iter().map(|f| f.text).collect();
    let mut found = Vec::new();
    let mut fenced = false;
    let mut offset = 0;
    // an inline code span may run over the lines of a paragraph, not past its end
    let mut code = false;
    for (k, line) in markdown.split_inclusive('\n').enumerate() {
        let start = offset;
        offset += line.len();
        if line.trim().is_empty() {
            code = false;
        }
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || inside.iter().any(|r| r.contains(&start)) {
            continue;
        }
        let mut previous: Option<char> = None;
        // the end of the last token found: its exponent's digits are not a number of their own
        let mut skip = 0;
        for (i, c) in line.char_indices() {
            if c == '`' {
                code = !code;
            } else if !code
                && i >= skip
                && c.is_ascii_digit()
                && !previous.is_some_and(|p| p.is_alphanumeric() || p == '.' || p == '_')
            {
                if let Some(token) = measured_at(&line[i..]) {
                    skip = i + token.len();
                    if !allowed.contains(&token.as_str()) {
                        found.push((k + 1, token));
                    }
                }
            }
            previous = Some(c);
        }
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    const README: &str = "# Title\n\
        Takes 85 s and is 133× faster, error 2.3e-8 m.\n\
        <!-- BEGIN docs/evidence/a.md -->\n\
        | 1.5 s | 9.6 |\n\
        <!-- END docs/evidence/a.md -->\n\
        Run `stewart run --tol 1e-6` (T = 0.1 s): 14 bodies, Eq. 3, leg2, 2 stages.\n\
        ```sh\n\
        cargo run  # 40 s\n\
        ```\n";

    #[test]
    fn fragments_are_found_with_their_text() {
        let found = fragments(README).expect("well formed");
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].file, "docs/evidence/a.md");
        assert_eq!(found[0].line, 3);
        assert_eq!(&README[found[0].text.clone()], "| 1.5 s | 9.6 |\n");
    }

    #[test]
    fn badly_formed_fragments_are_refused_with_their_line() {
        let cases = [
            ("<!-- END docs/evidence/a.md -->\n", "line 1: END"),
            (
                "<!-- BEGIN docs/evidence/a.md -->\n<!-- BEGIN docs/evidence/b.md -->\n",
                "line 2: BEGIN docs/evidence/b.md inside",
            ),
            (
                "<!-- BEGIN docs/evidence/a.md -->\n<!-- END docs/evidence/b.md -->\n",
                "line 2: END docs/evidence/b.md closes",
            ),
            (
                "x\n<!-- BEGIN docs/evidence/a.md -->\n",
                "line 2: the fragment",
            ),
            ("<!-- BEGIN README.md -->\n", "under docs/evidence/"),
        ];
        for (text, message) in cases {
            let err = fragments(text).expect_err(text);
            assert!(err.contains(message), "{err} for {text:?}");
        }
    }

    #[test]
    fn fragments_are_replaced_by_their_files() {
        let updated = with_fragments_from(README, |file| {
            assert_eq!(file, "docs/evidence/a.md");
            Ok("new\n".to_string())
        })
        .expect("replaced");
        assert!(updated.contains("a.md -->\nnew\n<!-- END"));
        assert_eq!(updated.len(), README.len() - "| 1.5 s | 9.6 |\n".len() + 4);
    }

    #[test]
    fn inline_code_may_run_over_the_lines_of_a_paragraph_only() {
        let text = "Run `stewart run\n--tol 1e-6` now.\n\n`open\n\nThen 2.5 s.\n";
        let found = stray_numbers(text, &[]).expect("well formed");
        assert_eq!(found, [(6, "2.5 s".to_string())]);
    }

    #[test]
    fn numbers_in_prose_are_found_and_the_rest_left_alone() {
        let found = stray_numbers(README, &[]).expect("well formed");
        let tokens: Vec<&str> = found.iter().map(|(_, t)| t.as_str()).collect();
        assert_eq!(tokens, ["85 s", "133×", "2.3e-8 m", "0.1 s"]);
        assert_eq!(found[0].0, 2);
        // an allowed input passes
        let found = stray_numbers(README, &["0.1 s"]).expect("well formed");
        assert_eq!(found.len(), 3);
    }
}
