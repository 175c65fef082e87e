//! A small x-y plot for the measurement, FRF and settling screens, in place
//! of ratatui's `Chart`, whose axis lines and markers are not ASCII and whose
//! datasets differ only by colour. Here every series has its own mark: braille
//! dots (braille themes), or a character; lines are solid or dashed. So with
//! colours off the curves stay told apart by shape, and in ASCII the plot is
//! ASCII (its marks, its axis `|`, `-`, `+`). X ticks sit at their own values
//! (a label says the value under it), and every label goes through
//! [`super::text`], so one that does not fit is reported, not cut silently.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;

use super::{style, text};
use crate::tui::app::Theme;

/// How a series joins its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Draw {
    /// Segments between consecutive points (a NaN breaks the line).
    Line,
    /// Segments, drawn in dashes.
    Dashed,
    /// Each point alone.
    Points,
}

/// What a series puts in a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// Braille dots, 2 × 4 per cell (braille themes only).
    Braille,
    /// One character per cell.
    Char(&'static str),
}

impl Mark {
    /// Braille dots where the theme has them, else `ascii`.
    pub fn line(theme: Theme, ascii: &'static str) -> Mark {
        if theme.braille {
            Mark::Braille
        } else {
            Mark::Char(ascii)
        }
    }

    /// `unicode` on braille themes, `ascii` otherwise.
    pub fn char(theme: Theme, unicode: &'static str, ascii: &'static str) -> Mark {
        Mark::Char(if theme.braille { unicode } else { ascii })
    }

    /// A short sample for a legend: what the series looks like.
    pub fn sample(self, draw: Draw) -> String {
        match (self, draw) {
            (Mark::Braille, Draw::Dashed) => "\u{2812} \u{2812}".into(),
            (Mark::Braille, _) => "\u{2812}\u{2812}\u{2812}".into(),
            (Mark::Char(c), Draw::Dashed) => format!("{c} {c}"),
            (Mark::Char(c), Draw::Line) => format!("{c}{c}{c}"),
            (Mark::Char(c), Draw::Points) => c.to_string(),
        }
    }
}

#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// What it shows, as the legend says (series of one name share a mark).
    pub name: &'static str,
    pub data: &'a [(f64, f64)],
    pub draw: Draw,
    pub mark: Mark,
    pub style: Style,
}

impl<'a> Series<'a> {
    pub fn new(name: &'static str, data: &'a [(f64, f64)], draw: Draw, mark: Mark, style: Style) -> Self {
        Self { name, data, draw, mark, style }
    }
}

/// One series as the last render drew it: its name, mark and line, and the
/// cells it shows in (those another series did not draw over).
#[derive(Debug, Clone, PartialEq)]
pub struct Drawn {
    pub name: &'static str,
    pub mark: Mark,
    pub draw: Draw,
    pub cells: Vec<(u16, u16)>,
}

thread_local! {
    static DRAWN: std::cell::RefCell<Vec<Vec<Drawn>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The plots of the last render on this thread, each its series (for the
/// tests: every curve on screen has a mark of its own).
pub fn drawn() -> Vec<Vec<Drawn>> {
    DRAWN.with(|d| d.borrow().clone())
}

/// Forget the plots drawn (the start of each render).
pub fn reset() {
    DRAWN.with(|d| d.borrow_mut().clear());
}

/// The axes: bounds, X ticks at their values, Y labels top and bottom.
#[derive(Debug, Clone, Default)]
pub struct Axes {
    pub x: (f64, f64),
    pub y: (f64, f64),
    /// (x, label): drawn under the axis at x, in this order; one that would
    /// overlap a label already drawn is left out (so the first ones matter most).
    pub x_ticks: Vec<(f64, String)>,
    /// Top and bottom Y labels.
    pub y_top: String,
    pub y_bottom: String,
}

/// Dashes: on for this many steps along the line, then off as many.
const DASH_ON: usize = 3;
const DASH_OFF: usize = 2;

/// Braille dot bits, by (dot column 0..2, dot row 0..4).
const BRAILLE: [[u8; 4]; 2] = [[0x01, 0x02, 0x04, 0x40], [0x08, 0x10, 0x20, 0x80]];

/// The rectangle the data goes in, inside `area` (left of it the Y labels
/// and axis, under it the X axis and ticks).
pub fn inner(area: Rect, axes: &Axes) -> Rect {
    let lw = axes.y_top.chars().count().max(axes.y_bottom.chars().count()) as u16;
    let left = lw + 1;
    if area.width <= left + 2 || area.height < 3 {
        return Rect::new(area.x, area.y, 0, 0);
    }
    Rect::new(area.x + left, area.y, area.width - left, area.height - 2)
}

pub fn draw(buf: &mut Buffer, area: Rect, axes: &Axes, series: &[Series], theme: Theme) {
    let plot = inner(area, axes);
    if plot.width == 0 || plot.height == 0 {
        return;
    }
    let dim = style::dim(theme);
    let (vert, corner, horiz) = if theme.braille { ("│", "└", "─") } else { ("|", "+", "-") };
    let axis_x = plot.x - 1;
    let axis_y = plot.y + plot.height;
    for y in plot.y..axis_y {
        buf[(axis_x, y)].set_symbol(vert).set_style(dim);
    }
    buf[(axis_x, axis_y)].set_symbol(corner).set_style(dim);
    for x in plot.x..plot.x + plot.width {
        buf[(x, axis_y)].set_symbol(horiz).set_style(dim);
    }
    let lw = usize::from(axis_x - area.x);
    text::put(buf, area.x, plot.y, &format!("{:>lw$}", axes.y_top), lw, dim);
    if plot.height >= 2 {
        text::put(buf, area.x, axis_y - 1, &format!("{:>lw$}", axes.y_bottom), lw, dim);
    }
    ticks(buf, area, plot, axes, dim);
    let cells = usize::from(plot.width) * usize::from(plot.height);
    let mut bits = vec![0u8; cells];
    let mut owner: Vec<Option<usize>> = vec![None; cells];
    for (i, s) in series.iter().enumerate() {
        rasterize(s, i, plot, axes, &mut bits, &mut owner);
    }
    let mut record: Vec<Drawn> = series
        .iter()
        .map(|s| Drawn { name: s.name, mark: s.mark, draw: s.draw, cells: Vec::new() })
        .collect();
    for (c, o) in owner.iter().enumerate() {
        let Some(i) = *o else { continue };
        let x = plot.x + (c % usize::from(plot.width)) as u16;
        let y = plot.y + (c / usize::from(plot.width)) as u16;
        record[i].cells.push((x, y));
        let mut tmp = [0u8; 4];
        let symbol: &str = match series[i].mark {
            Mark::Braille => char::from_u32(0x2800 + u32::from(bits[c])).unwrap_or(' ').encode_utf8(&mut tmp),
            Mark::Char(ch) => ch,
        };
        buf[(x, y)].set_symbol(symbol).set_style(series[i].style);
    }
    DRAWN.with(|d| d.borrow_mut().push(record));
}

fn ticks(buf: &mut Buffer, area: Rect, plot: Rect, axes: &Axes, dim: Style) {
    let row = plot.y + plot.height + 1;
    let (x0, x1) = axes.x;
    let span = if x1 > x0 { x1 - x0 } else { 1.0 };
    let right = area.x + area.width;
    // Columns taken by the labels drawn so far, [start, end) with a space after.
    let mut taken: Vec<(u16, u16)> = Vec::new();
    for (x, label) in &axes.x_ticks {
        let w = label.chars().count() as u16;
        if w == 0 || w > area.width || !(x0 - 1e-9 * span..=x1 + 1e-9 * span).contains(x) {
            continue;
        }
        let col = plot.x as f64 + (x - x0) / span * (f64::from(plot.width) - 1.0);
        let col = col.round() as u16;
        let start = col.saturating_sub(w / 2).max(area.x).min(right - w);
        if taken.iter().any(|&(a, b)| start < b + 1 && a < start + w + 1) {
            continue;
        }
        text::put(buf, start, row, label, usize::from(right - start), dim);
        taken.push((start, start + w));
    }
}

/// Cell grid of one series: dots of `s` into `bits`, cells it takes in `owner`.
fn rasterize(s: &Series, i: usize, plot: Rect, axes: &Axes, bits: &mut [u8], owner: &mut [Option<usize>]) {
    let (sx, sy) = match s.mark {
        Mark::Braille => (2i64, 4i64),
        Mark::Char(_) => (1, 1),
    };
    let w = i64::from(plot.width) * sx;
    let h = i64::from(plot.height) * sy;
    let (x0, x1) = axes.x;
    let (y0, y1) = axes.y;
    let xs = if x1 > x0 { x1 - x0 } else { 1.0 };
    let ys = if y1 > y0 { y1 - y0 } else { 1.0 };
    let to_dot = |(x, y): (f64, f64)| -> Option<(i64, i64)> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let dx = ((x - x0) / xs * (w as f64 - 1.0)).round();
        let dy = ((y1 - y) / ys * (h as f64 - 1.0)).round();
        // Far outside: a line towards it still clips at the edge.
        Some((dx.clamp(-1e6, 1e6) as i64, dy.clamp(-1e6, 1e6) as i64))
    };
    let pw = usize::from(plot.width);
    let mut set = |dx: i64, dy: i64| {
        if dx < 0 || dy < 0 || dx >= w || dy >= h {
            return;
        }
        let c = (dy / sy) as usize * pw + (dx / sx) as usize;
        if owner[c] != Some(i) {
            owner[c] = Some(i);
            bits[c] = 0;
        }
        if s.mark == Mark::Braille {
            bits[c] |= BRAILLE[(dx % 2) as usize][(dy % 4) as usize];
        }
    };
    match s.draw {
        Draw::Points => {
            for &p in s.data {
                if let Some((dx, dy)) = to_dot(p) {
                    set(dx, dy);
                }
            }
        }
        Draw::Line | Draw::Dashed => {
            let dashed = s.draw == Draw::Dashed;
            let mut step = 0usize;
            let mut last: Option<(i64, i64)> = None;
            let mut prev: Option<(i64, i64)> = None;
            for &p in s.data {
                let Some(b) = to_dot(p) else {
                    prev = None;
                    continue;
                };
                let a = prev.unwrap_or(b);
                for (dx, dy) in segment(a, b) {
                    if last == Some((dx, dy)) {
                        continue;
                    }
                    last = Some((dx, dy));
                    if !dashed || step % (DASH_ON + DASH_OFF) < DASH_ON {
                        set(dx, dy);
                    }
                    step += 1;
                }
                prev = Some(b);
            }
        }
    }
}

/// The dots from `a` to `b` (Bresenham), both ends included; a segment far
/// longer than any screen is cut to its first 4096 dots.
fn segment(a: (i64, i64), b: (i64, i64)) -> impl Iterator<Item = (i64, i64)> {
    let (dx, dy) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
    let (sx, sy) = (if a.0 < b.0 { 1 } else { -1 }, if a.1 < b.1 { 1 } else { -1 });
    let n = dx.max(-dy).min(4096) + 1;
    let mut p = a;
    let mut err = dx + dy;
    (0..n).map(move |_| {
        let out = p;
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            p.0 += sx;
        }
        if e2 <= dx {
            err += dx;
            p.1 += sy;
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::style::Style;

    const ASCII: Theme = Theme { color: false, braille: false };

    fn screen(buf: &Buffer) -> Vec<String> {
        (0..buf.area.height)
            .map(|y| (0..buf.area.width).map(|x| buf[(x, y)].symbol().to_string()).collect())
            .collect()
    }

    #[test]
    fn a_line_and_a_dashed_line_in_ascii_keep_their_marks_and_the_axes() {
        let area = Rect::new(0, 0, 20, 6);
        let mut buf = Buffer::empty(area);
        let up = [(0.0, 0.0), (10.0, 10.0)];
        let flat = [(0.0, 5.0), (10.0, 5.0)];
        let axes = Axes {
            x: (0.0, 10.0),
            y: (0.0, 10.0),
            x_ticks: vec![(0.0, "0".into()), (10.0, "10".into())],
            y_top: "10".into(),
            y_bottom: "0".into(),
        };
        let s = [
            Series::new("up", &up, Draw::Line, Mark::Char("*"), Style::new()),
            Series::new("flat", &flat, Draw::Dashed, Mark::Char("-"), Style::new()),
        ];
        draw(&mut buf, area, &axes, &s, ASCII);
        let rows = screen(&buf);
        // 3 label columns; plot 17 × 4; axis row 4, ticks row 5.
        assert_eq!(rows[4], "  +-----------------");
        assert!(rows[0].starts_with("10|") && rows[0].ends_with('*'), "{rows:?}");
        assert!(rows[3].starts_with(" 0|*"), "{rows:?}");
        // The flat line at 5 (dot row 1.5 → 2 of 0..3), dashed: 3 on, 2 off,
        // drawn over the rising line (its marks show in the gaps).
        assert_eq!(&rows[2][3..], "---**---  ---  --", "{rows:?}");
        assert!(rows[5].starts_with("   0") && rows[5].ends_with("10"), "{rows:?}");
        assert!(rows.iter().all(|r| r.is_ascii()));
    }

    #[test]
    fn braille_dots_fill_two_by_four_per_cell() {
        let area = Rect::new(0, 0, 6, 4);
        let mut buf = Buffer::empty(area);
        // One horizontal line on the top dot row of a 2-row plot.
        let top = [(0.0, 1.0), (1.0, 1.0)];
        let axes =
            Axes { x: (0.0, 1.0), y: (0.0, 1.0), y_top: "1".into(), y_bottom: "0".into(), ..Axes::default() };
        draw(
            &mut buf,
            area,
            &axes,
            &[Series::new("top", &top, Draw::Line, Mark::Braille, Style::new())],
            Theme { color: true, braille: true },
        );
        // Plot columns 2..6: each cell's two top dots, 0x01 | 0x08 = ⠉.
        for x in 2..6 {
            assert_eq!(buf[(x, 0)].symbol(), "\u{2809}");
        }
        assert_eq!(buf[(1, 2)].symbol(), "└");
    }

    #[test]
    fn ticks_that_would_overlap_are_left_out() {
        let area = Rect::new(0, 0, 12, 4);
        let mut buf = Buffer::empty(area);
        let axes = Axes {
            x: (0.0, 1.0),
            y: (0.0, 1.0),
            x_ticks: vec![(0.0, "0".into()), (0.5, "long".into()), (1.0, "1".into())],
            y_top: "1".into(),
            y_bottom: "0".into(),
        };
        draw(&mut buf, area, &axes, &[], ASCII);
        let rows = screen(&buf);
        assert_eq!(rows[3], "  0  long  1");
        let axes = Axes { x_ticks: vec![(0.0, "left".into()), (0.1, "no".into())], ..axes };
        let mut buf = Buffer::empty(area);
        draw(&mut buf, area, &axes, &[], ASCII);
        assert_eq!(screen(&buf)[3], "left        ");
    }
}
