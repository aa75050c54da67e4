//! `report.html`: the run's `report.md` as one page to open in a browser, with the same text and
//! tables, the SVG plots embedded (the page stands alone) and, when the run has one, a link to its
//! animation page at the top.

use std::path::Path;

use base64::Engine as _;
use pulldown_cmark::{html, CowStr, Event, Options, Parser, Tag};

use super::{ReportError, REPORT_FILE};

/// The page file written beside `report.md`.
pub const REPORT_HTML_FILE: &str = "report.html";

const STYLE: &str = "body { font: 15px/1.45 system-ui, 'DejaVu Sans', sans-serif; color: #1d2230; \
  max-width: 1100px; margin: 24px auto; padding: 0 16px; } \
  table { border-collapse: collapse; margin: 8px 0 16px; font-variant-numeric: tabular-nums; } \
  th, td { border: 1px solid #c9ced8; padding: 3px 8px; } th { background: #eef0f4; } \
  img { max-width: 100%; border: 1px solid #e2e5ea; } code { background: #f4f5f7; padding: 0 3px; } \
  .animation { display: inline-block; padding: 8px 14px; background: #eef4fb; \
  border: 1px solid #7f98b3; border-radius: 6px; font-weight: 600; }";

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The page of the markdown `markdown` of the run in `dir`: its images that are files of `dir`
/// embedded as data URLs, a link to `animation` (a file name in `dir`) when given.
pub fn report_html(dir: &Path, markdown: &str, animation: Option<&str>) -> String {
    let embed = |url: CowStr<'_>| -> Option<String> {
        if url.contains(['/', ':']) {
            return None;
        }
        let bytes = std::fs::read(dir.join(url.as_ref())).ok()?;
        let kind = if url.ends_with(".svg") {
            "image/svg+xml"
        } else if url.ends_with(".png") {
            "image/png"
        } else {
            return None;
        };
        let data = base64::engine::general_purpose::STANDARD.encode(bytes);
        Some(format!("data:{kind};base64,{data}"))
    };
    let events = Parser::new_ext(markdown, Options::ENABLE_TABLES).map(|event| match event {
        Event::Start(Tag::Image {
            link_type,
            dest_url,
            title,
            id,
        }) => {
            let dest_url = embed(dest_url.clone()).map_or(dest_url, CowStr::from);
            Event::Start(Tag::Image {
                link_type,
                dest_url,
                title,
                id,
            })
        }
        other => other,
    });
    let mut body = String::new();
    html::push_html(&mut body, events);
    let title = markdown
        .lines()
        .find_map(|l| l.strip_prefix("# "))
        .unwrap_or("Run report");
    let animation = animation.map_or_else(String::new, |file| {
        let file = escape(file).replace('"', "&quot;");
        format!(
            "<p><a class=\"animation\" href=\"{file}\">Open the 3D animation of this run \
             ({file})</a></p>\n"
        )
    });
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n\
         <style>{STYLE}</style>\n</head>\n<body>\n{animation}{body}</body>\n</html>\n",
        escape(title)
    )
}

/// Writes `dir/report.html` from `dir/report.md`, linking to `animation` (a file of `dir`) when
/// given.
pub fn write_report_html(dir: &Path, animation: Option<&str>) -> Result<(), ReportError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ReportError::Io { path, source }
    };
    let markdown_path = dir.join(REPORT_FILE);
    let markdown = std::fs::read_to_string(&markdown_path).map_err(io(&markdown_path))?;
    let path = dir.join(REPORT_HTML_FILE);
    std::fs::write(&path, report_html(dir, &markdown, animation)).map_err(io(&path))
}
