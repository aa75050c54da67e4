//! The finishing touches of a formatted kernel that tokens cannot carry: comments and filled lists.

use std::collections::HashMap;

use proc_macro2::Ident;

use super::Output;

/// Finishes a formatted kernel: `// doc` above the first `let` of each heading's block (`let xN =`
/// indented by eight spaces: a block's own `let` of `xN`, which a function has once), ` // name`
/// after each output assignment of the function's own body (`out[3] = …;`, indented by four spaces;
/// it may continue over several lines), and the names a block passes on (which prettyplease puts one
/// per line) filled into lines of at most [`LINE_WIDTH`] characters.
pub(super) fn annotate(source: &str, headings: &[(Ident, &str)], outputs: &[Output]) -> String {
    let headings: HashMap<String, &str> = headings
        .iter()
        .map(|(name, doc)| (format!("        let {name} ="), *doc))
        .collect();
    let labels: HashMap<String, &str> = outputs
        .iter()
        .flat_map(|output| {
            output
                .labels
                .iter()
                .enumerate()
                .map(move |(i, label)| (format!("    {}[{i}] =", output.name), label.as_str()))
        })
        .collect();
    let mut text = String::with_capacity(source.len() + 16 * labels.len());
    let mut label: Option<&str> = None;
    let mut names = NameFill::default();
    for line in source.lines() {
        if names.take(line, &mut text) {
            continue;
        }
        let heading = line
            .find(" =")
            .and_then(|end| headings.get(&line[..end + 2]));
        if let Some(doc) = heading {
            text.push_str("        // ");
            text.push_str(doc);
            text.push('\n');
        }
        if label.is_none() {
            label = line
                .find("] =")
                .and_then(|end| labels.get(&line[..end + 3]).copied());
        }
        text.push_str(line);
        if let Some(name) = label.filter(|_| line.ends_with(';')) {
            text.push_str(" // ");
            text.push_str(name);
            label = None;
        }
        text.push('\n');
    }
    text
}

/// Width to which [`annotate`] fills the lists of names, as prettyplease's own.
const LINE_WIDTH: usize = 100;

/// A list of names being filled into lines (`x12, x40, x41,`), each line at one indentation.
#[derive(Default)]
struct NameFill {
    indent: usize,
    line: String,
}

impl NameFill {
    /// Takes `line` if it is a name of a list (`xN,` alone, indented as the list so far), writing a
    /// full line to `text`; otherwise writes what it holds and leaves the line.
    fn take(&mut self, line: &str, text: &mut String) -> bool {
        let code = line.trim_start();
        let indent = line.len() - code.len();
        let is_name = code
            .strip_prefix('x')
            .and_then(|rest| rest.strip_suffix(','))
            .is_some_and(|digits| !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()));
        if is_name && (self.line.is_empty() || indent == self.indent) {
            if !self.line.is_empty() && self.line.len() + 1 + code.len() > LINE_WIDTH {
                self.flush(text);
            }
            if self.line.is_empty() {
                self.indent = indent;
                self.line.push_str(&line[..indent]);
            } else {
                self.line.push(' ');
            }
            self.line.push_str(code);
            return true;
        }
        self.flush(text);
        is_name && self.take(line, text)
    }

    fn flush(&mut self, text: &mut String) {
        if !self.line.is_empty() {
            text.push_str(&self.line);
            text.push('\n');
            self.line.clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Node;

    #[test]
    fn multi_line_outputs_are_labelled_at_their_end() {
        let text =
            "pub fn f(out: &mut [f64]) {\n    out[0] = x1\n        + x2;\n    out[1] = x3;\n}\n";
        let outputs = [Output {
            name: "out".into(),
            values: vec![Node::from_index(0); 2],
            labels: vec!["a.x".into(), "a.y".into()],
        }];
        let labelled = annotate(text, &[], &outputs);
        assert_eq!(
            labelled,
            "pub fn f(out: &mut [f64]) {\n    out[0] = x1\n        + x2; // a.x\n    out[1] = x3; // a.y\n}\n"
        );
    }
}
