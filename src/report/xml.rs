//! Small helpers for writing SVG by hand: XML escaping, compact coordinates,
//! and a text-width estimate for layout.

/// Escapes text for XML content and attribute values. Control characters
/// that XML 1.0 forbids are replaced by U+FFFD so the file still parses.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(' '),
            c if (c as u32) < 0x20 => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

/// A pixel coordinate rounded to 0.1 px, without a trailing ".0" or "-0".
pub fn px(v: f64) -> String {
    let r = (v * 10.0).round() / 10.0;
    if r == 0.0 {
        "0".to_string()
    } else {
        format!("{r}")
    }
}

/// Estimated rendered width of `s` in pixels at `font_size`. 0.62 em is the
/// advance of a digit in DejaVu Sans (the default sans font on Raspberry Pi
/// OS) and a little wider than the average letter, so layouts err on the
/// roomy side.
pub fn text_width(s: &str, font_size: f64) -> f64 {
    s.chars().count() as f64 * 0.62 * font_size
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_and_rounds() {
        assert_eq!(escape("a<b & \"c\"'\u{1}"), "a&lt;b &amp; &quot;c&quot;&apos;\u{FFFD}");
        assert_eq!(px(12.34), "12.3");
        assert_eq!(px(-0.04), "0");
        assert_eq!(px(7.0), "7");
    }
}
