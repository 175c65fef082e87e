//! Text into the buffer, and a record of what did not fit. Every panel's
//! text goes through here ([`lines`], [`put`]); a line wider than its area, or
//! lines past its last row, are drawn cut as before but also recorded, and
//! [`cuts`] returns what the last [`super::render`] had to cut. The tests
//! render every screen at 80×24 and 120×40 and require none; the program
//! itself never reads the record.
//!
//! [`wrap`] breaks a long line at spaces, but never between a number and
//! the word after it ("1500 Hz" stays whole), so a value is not torn from
//! its unit.

use std::cell::RefCell;

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;
use ratatui::Frame;

thread_local! {
    static CUTS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// Start a new record (the start of each render).
pub fn reset() {
    CUTS.with(|c| c.borrow_mut().clear());
}

/// What the last render on this thread could not show whole.
pub fn cuts() -> Vec<String> {
    CUTS.with(|c| c.borrow().clone())
}

fn record(what: String) {
    CUTS.with(|c| c.borrow_mut().push(what));
}

fn line_text(line: &Line) -> String {
    line.spans.iter().map(|s| s.content.as_ref()).collect()
}

/// `lines` into `area`, one row each, left aligned, not wrapped.
pub fn lines(frame: &mut Frame, area: Rect, lines: Vec<Line<'_>>) {
    check(area, &lines);
    frame.render_widget(Paragraph::new(lines), area);
}

/// Record the lines of `lines` that do not fit `area`.
pub fn check(area: Rect, lines: &[Line<'_>]) {
    for (i, l) in lines.iter().enumerate() {
        if i >= usize::from(area.height) {
            record(format!("no row for: {:?}", line_text(l)));
        } else if l.width() > usize::from(area.width) {
            record(format!("cut at {} columns: {:?}", area.width, line_text(l)));
        }
    }
}

/// One string at (x, y), at most `width` columns.
pub fn put(buf: &mut Buffer, x: u16, y: u16, s: &str, width: usize, style: Style) {
    if unicode_width(s) > width {
        record(format!("cut at {width} columns: {s:?}"));
    }
    buf.set_stringn(x, y, s, width, style);
}

/// One line at (x, y), at most `width` columns.
pub fn put_line(buf: &mut Buffer, x: u16, y: u16, line: &Line<'_>, width: u16) {
    if line.width() > usize::from(width) {
        record(format!("cut at {width} columns: {:?}", line_text(line)));
    }
    buf.set_line(x, y, line, width);
}

fn unicode_width(s: &str) -> usize {
    Line::raw(s).width()
}

/// A token after which a space does not break: a number (digits with
/// `.`, `-`, `+`, `/`, `:`, `%`, or a leading `±`/`~`).
fn numeric(token: &str) -> bool {
    let t = token.trim_start_matches(['(', '~', '-', '+']);
    t.chars().next().is_some_and(|c| c.is_ascii_digit())
        && t.chars().all(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | '/' | ':' | '%' | ','))
}

/// `s` in rows of at most `width` columns, broken at spaces (not after a
/// number); continuation rows start with `indent`. A word longer than a row
/// stays whole on its own row (and is recorded as cut when drawn).
pub fn wrap(s: &str, width: usize, indent: &str) -> Vec<String> {
    // Words, with the spaces after numbers kept inside them.
    let mut words: Vec<String> = Vec::new();
    for w in s.split(' ') {
        match words.last_mut() {
            Some(last) if numeric(last) && !w.is_empty() => {
                last.push(' ');
                last.push_str(w);
            }
            _ => words.push(w.to_string()),
        }
    }
    let mut rows: Vec<String> = Vec::new();
    let mut row = String::new();
    for w in words {
        let sep = usize::from(!row.is_empty() && row != indent);
        if !row.is_empty() && row != indent && unicode_width(&row) + sep + unicode_width(&w) > width {
            rows.push(std::mem::replace(&mut row, indent.to_string()));
        }
        if !row.is_empty() && row != indent {
            row.push(' ');
        }
        row.push_str(&w);
    }
    if !row.is_empty() || rows.is_empty() {
        rows.push(row);
    }
    rows
}

/// `lines` with each one wider than `width` wrapped ([`wrap`]) in the style
/// of its first span.
pub fn fit(lines: Vec<Line<'static>>, width: u16) -> Vec<Line<'static>> {
    let mut out = Vec::new();
    for l in lines {
        if l.width() <= usize::from(width) {
            out.push(l);
            continue;
        }
        let style = l.spans.first().map_or(l.style, |s| l.style.patch(s.style));
        out.extend(
            wrap(&line_text(&l), usize::from(width), "  ").into_iter().map(|r| Line::styled(r, style)),
        );
    }
    out
}

/// Spans (legend entries, each kept whole) packed into lines of `width`
/// columns, two spaces between entries.
pub fn pack(entries: Vec<Span<'static>>, width: usize) -> Vec<Line<'static>> {
    let mut out: Vec<Line<'static>> = Vec::new();
    let mut cur: Vec<Span<'static>> = Vec::new();
    let mut used = 0usize;
    for e in entries {
        let w = e.width();
        if !cur.is_empty() && used + 2 + w > width {
            out.push(Line::from(std::mem::take(&mut cur)));
            used = 0;
        }
        if !cur.is_empty() {
            cur.push(Span::raw("  "));
            used += 2;
        }
        used += w;
        cur.push(e);
    }
    if !cur.is_empty() {
        out.push(Line::from(cur));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_keeps_a_number_with_its_unit() {
        let rows = wrap("simulated bench (1 mode(s), rpi chain, 1500 Hz)", 46, "");
        assert_eq!(rows, ["simulated bench (1 mode(s), rpi chain,", "1500 Hz)"]);
        let rows = wrap("rate 1499.9 of 1500 Hz", 12, "  ");
        assert_eq!(rows, ["rate", "  1499.9 of", "  1500 Hz"]);
        assert_eq!(wrap("short", 40, ""), ["short"]);
        assert_eq!(wrap("", 40, ""), [""]);
    }

    #[test]
    fn pack_keeps_entries_whole() {
        let l = pack(vec![Span::raw("o run"), Span::raw("# mean"), Span::raw("x paper")], 14);
        let t: Vec<String> = l.iter().map(line_text).collect();
        assert_eq!(t, ["o run  # mean", "x paper"]);
    }

    #[test]
    fn what_does_not_fit_is_recorded() {
        reset();
        let area = Rect::new(0, 0, 5, 1);
        check(area, &[Line::raw("12345"), Line::raw("second")]);
        let mut buf = Buffer::empty(area);
        put(&mut buf, 0, 0, "toolong", 5, Style::new());
        let c = cuts();
        assert_eq!(c.len(), 2, "{c:?}");
        assert!(c[0].contains("second") && c[1].contains("toolong"));
        reset();
        assert!(cuts().is_empty());
    }
}
