//! Aligned plain-text tables for the headless summary on stdout.
//!
//! Alignment is decided per column: a column whose cells are all numbers
//! (placeholders such as "-" or "n/a" allowed) is right-aligned, header
//! included, so that digits line up; other columns are left-aligned. Columns
//! are separated by two spaces, the header is underlined with dashes, and no
//! line carries trailing spaces. Widths count `char`s, which is exact for
//! ASCII and the Latin/Greek letters and symbols used in units (µ, Ω, °).

use std::fmt;

/// Horizontal alignment of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
}

/// A table of strings with a header row.
#[derive(Debug, Clone, Default)]
pub struct Table {
    headers: Vec<String>,
    rows: Vec<Vec<String>>,
    align: Vec<Option<Align>>,
}

/// Cells that stand for a missing number and should not make a column textual.
const PLACEHOLDERS: [&str; 6] = ["", "-", "—", "n/a", "NaN", "nan"];

impl Table {
    pub fn new<I, S>(headers: I) -> Table
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Table { headers: headers.into_iter().map(Into::into).collect(), rows: Vec::new(), align: Vec::new() }
    }

    /// Appends a row. A short row is padded with empty cells; a long row adds
    /// columns with empty headers, so no cell is ever dropped.
    pub fn row<I, S>(&mut self, cells: I) -> &mut Table
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.rows.push(cells.into_iter().map(Into::into).collect());
        self
    }

    /// Overrides the automatic alignment of column `col`.
    pub fn align(&mut self, col: usize, align: Align) -> &mut Table {
        if self.align.len() <= col {
            self.align.resize(col + 1, None);
        }
        self.align[col] = Some(align);
        self
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    fn column_count(&self) -> usize {
        self.rows.iter().map(Vec::len).chain(std::iter::once(self.headers.len())).max().unwrap_or(0)
    }

    fn cell(row: &[String], col: usize) -> &str {
        row.get(col).map_or("", String::as_str)
    }

    fn column_align(&self, col: usize) -> Align {
        if let Some(Some(a)) = self.align.get(col) {
            return *a;
        }
        let mut any_number = false;
        for row in &self.rows {
            let cell = Self::cell(row, col).trim();
            if PLACEHOLDERS.contains(&cell) {
                continue;
            }
            if !is_number(cell) {
                return Align::Left;
            }
            any_number = true;
        }
        if any_number {
            Align::Right
        } else {
            Align::Left
        }
    }

    /// The table as text, one line per row, each ending in '\n'.
    pub fn render(&self) -> String {
        let n = self.column_count();
        let width: Vec<usize> = (0..n)
            .map(|c| {
                self.rows
                    .iter()
                    .map(|r| Self::cell(r, c).chars().count())
                    .chain(std::iter::once(Self::cell(&self.headers, c).chars().count()))
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let align: Vec<Align> = (0..n).map(|c| self.column_align(c)).collect();
        let mut out = String::new();
        let mut push_line = |cells: &[String]| {
            let mut line = String::new();
            for c in 0..n {
                if c > 0 {
                    line.push_str("  ");
                }
                let text = Self::cell(cells, c);
                let pad = width[c] - text.chars().count();
                match align[c] {
                    Align::Left => {
                        line.push_str(text);
                        line.push_str(&" ".repeat(pad));
                    }
                    Align::Right => {
                        line.push_str(&" ".repeat(pad));
                        line.push_str(text);
                    }
                }
            }
            out.push_str(line.trim_end());
            out.push('\n');
        };
        push_line(&self.headers);
        let rule: Vec<String> = width.iter().map(|&w| "-".repeat(w)).collect();
        push_line(&rule);
        for row in &self.rows {
            push_line(row);
        }
        out
    }
}

impl fmt::Display for Table {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

/// A plain number (sign, decimals, exponent), optionally followed by '%'.
/// Thousands separators are not numbers: "1,000" stays text.
fn is_number(cell: &str) -> bool {
    let s = cell.strip_suffix('%').unwrap_or(cell).trim_end();
    // f64's parser also takes "inf" and "infinity"; fine for a numeric column.
    !s.is_empty() && s.parse::<f64>().is_ok()
}
