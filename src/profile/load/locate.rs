//! Where things are in a profile's text: byte offsets to line and column, and
//! field paths (`patch[1].start_m`, `experiment[0].excitation.kind`) to the
//! spans of their keys and values, from toml's spanned document tree
//! ([`toml::de::DeTable`]). The serde pass only knows offsets; the range checks
//! only know field paths; this module joins both to the file.

use std::ops::Range;

use toml::de::{DeTable, DeValue};

/// One step of a field path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// 1-based line and column (in characters) of a byte offset. An offset past
/// the end, as toml gives for an unexpected end of file, lands after the last
/// character.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// Splits `a.b[2].c` into keys and indices. A malformed path yields the steps
/// that parsed; callers only use paths built by the range checks.
fn steps(path: &str) -> Vec<Step<'_>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            out.push(Step::Key(name));
        }
        while let Some(close) = rest.find(']') {
            match rest[1..close].parse() {
                Ok(i) => out.push(Step::Index(i)),
                Err(_) => return out,
            }
            rest = &rest[close + 1..];
        }
    }
    out
}

/// The span of the value at `path`, or of its deepest ancestor present in the
/// file (a field left to its default points at its table). `None` only when
/// not even the first step is in the file.
pub fn value_span(doc: &DeTable<'_>, path: &str) -> Option<Range<usize>> {
    let mut found: Option<Range<usize>> = None;
    let mut table = Some(doc);
    let mut array: Option<&[toml::Spanned<DeValue<'_>>]> = None;
    for step in steps(path) {
        let value = match step {
            Step::Key(k) => table.and_then(|t| t.get(k)),
            Step::Index(i) => array.and_then(|a| a.get(i)),
        };
        let Some(value) = value else { break };
        found = Some(value.span());
        table = value.get_ref().as_table();
        array = value.get_ref().as_array().map(|a| &a[..]);
    }
    found
}

/// The span of the key `key` directly inside the table at `table_path`
/// (`""` for the document root).
pub fn key_span(doc: &DeTable<'_>, table_path: &str, key: &str) -> Option<Range<usize>> {
    let table = if table_path.is_empty() { Some(doc) } else { table_at(doc, table_path) };
    table?.iter().find(|(k, _)| k.get_ref() == key).map(|(k, _)| k.span())
}

fn table_at<'d, 'i>(doc: &'d DeTable<'i>, path: &str) -> Option<&'d DeTable<'i>> {
    let mut value: Option<&DeValue<'i>> = None;
    let mut table = Some(doc);
    for step in steps(path) {
        let next = match step {
            Step::Key(k) => table?.get(k),
            Step::Index(i) => value?.as_array()?.get(i),
        }?;
        value = Some(next.get_ref());
        table = next.get_ref().as_table();
    }
    table
}

/// The field path of the most specific key or value whose span holds all of
/// `target` (`controller.kp`, `patch[1]`), or `None` when no entry does (an
/// error about the whole document). A `[table]`'s span is its header only, so
/// the whole tree is searched and the smallest span wins.
pub fn path_at(doc: &DeTable<'_>, target: Range<usize>) -> Option<String> {
    let mut best: Option<(usize, String)> = None;
    visit_table(doc, "", &target, &mut best);
    best.map(|(_, path)| path)
}

fn consider(span: Range<usize>, path: &str, target: &Range<usize>, best: &mut Option<(usize, String)>) {
    let hit = span.start <= target.start && target.end <= span.end;
    if hit && best.as_ref().is_none_or(|(len, _)| span.len() < *len) {
        *best = Some((span.len(), path.to_string()));
    }
}

fn visit_table(t: &DeTable<'_>, prefix: &str, target: &Range<usize>, best: &mut Option<(usize, String)>) {
    for (key, value) in t.iter() {
        let path =
            if prefix.is_empty() { key.get_ref().to_string() } else { format!("{prefix}.{}", key.get_ref()) };
        consider(key.span(), &path, target, best);
        consider(value.span(), &path, target, best);
        visit_value(value.get_ref(), &path, target, best);
    }
}

fn visit_value(v: &DeValue<'_>, path: &str, target: &Range<usize>, best: &mut Option<(usize, String)>) {
    match v {
        DeValue::Table(t) => visit_table(t, path, target, best),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let path = format!("{path}[{i}]");
                consider(item.span(), &path, target, best);
                visit_value(item.get_ref(), &path, target, best);
            }
        }
        _ => {}
    }
}

/// The value span of the one entry of the table at `table_path` that serde
/// describes as `unexpected` (`string "fast"`, `integer `-3``, `floating
/// point `3.5``, `boolean `true``: serde's `Unexpected` wording), when
/// exactly one entry fits.
pub fn entry_described_as(doc: &DeTable<'_>, table_path: &str, unexpected: &str) -> Option<Range<usize>> {
    let table = table_at(doc, table_path)?;
    let mut hits = table.iter().filter(|(_, v)| describe(v.get_ref()).is_some_and(|d| d == unexpected));
    let first = hits.next()?;
    hits.next().is_none().then(|| first.1.span())
}

fn describe(v: &DeValue<'_>) -> Option<String> {
    let clean = |s: &str| s.replace('_', "");
    match v {
        DeValue::String(s) => Some(format!("string {:?}", s.as_ref())),
        DeValue::Integer(i) => {
            let n = i128::from_str_radix(&clean(i.as_str()), i.radix()).ok()?;
            Some(format!("integer `{n}`"))
        }
        DeValue::Float(x) => {
            let f: f64 = clean(x.as_str()).parse().ok()?;
            // serde prints floats with a decimal point always (`3.0`, not `3`).
            let text = f.to_string();
            let text = if f.is_finite() && !text.contains(['.', 'e']) { format!("{text}.0") } else { text };
            Some(format!("floating point `{text}`"))
        }
        DeValue::Boolean(b) => Some(format!("boolean `{b}`")),
        DeValue::Array(_) => Some("sequence".into()),
        DeValue::Table(_) => Some("map".into()),
        DeValue::Datetime(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str =
        "name = \"x\"\n[link]\nlength_m = 0.2\n\n[[patch]]\nstart_m = 1.0\n[[patch]]\nstart_m = 2.0\n";

    #[test]
    fn line_and_column_are_one_based_in_characters() {
        assert_eq!(line_col("abc", 0), (1, 1));
        assert_eq!(line_col("a\nbc", 3), (2, 2));
        // "é" is two bytes but one column.
        assert_eq!(line_col("é = 1", 2), (1, 2));
        assert_eq!(line_col("ab\n", 99), (2, 1));
    }

    #[test]
    fn field_paths_map_to_value_spans() {
        let doc = DeTable::parse(DOC).expect("test document parses");
        let span = value_span(doc.get_ref(), "patch[1].start_m").expect("present");
        assert_eq!(&DOC[span], "2.0");
        let span = value_span(doc.get_ref(), "link.length_m").expect("present");
        assert_eq!(&DOC[span], "0.2");
        // Missing leaf: falls back to the table that would hold it.
        let missing = value_span(doc.get_ref(), "link.width_m").expect("parent present");
        assert_eq!(
            line_col(DOC, missing.start).0,
            line_col(DOC, value_span(doc.get_ref(), "link").expect("link").start).0
        );
        assert!(value_span(doc.get_ref(), "robot.model").is_none());
    }

    #[test]
    fn spans_map_back_to_field_paths() {
        let doc = DeTable::parse(DOC).expect("test document parses");
        let at = DOC.rfind("2.0").expect("in DOC");
        assert_eq!(path_at(doc.get_ref(), at..at + 3).as_deref(), Some("patch[1].start_m"));
        let at = DOC.find("length_m").expect("in DOC");
        assert_eq!(path_at(doc.get_ref(), at..at + 8).as_deref(), Some("link.length_m"));
        // A span over the whole document is about no entry in particular.
        assert_eq!(path_at(doc.get_ref(), 0..DOC.len()), None);
        let key = key_span(doc.get_ref(), "patch[0]", "start_m").expect("key present");
        assert_eq!(line_col(DOC, key.start), (6, 1));
    }
}
