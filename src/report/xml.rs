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
    let mut out = String::new();
    push_px(&mut out, v);
    out
}

/// [`px`] appended to `out` (a plot's paths: thousands of coordinates
/// without a `String` each).
pub fn push_px(out: &mut String, v: f64) {
    let r = (v * 10.0).round() / 10.0;
    if r == 0.0 {
        out.push('0');
    } else if r.abs() < 1e12 {
        // `{}`'s digits: zmij's shortest round trip, in plain decimals
        // from 1e-5 up to 1e16, whole numbers with a ".0" that `{}` leaves
        // out. (The two differ only on an exact tie between two shortest
        // candidates, which needs more significant digits than a tenth of
        // a pixel below 10¹² has.)
        let mut buf = zmij::Buffer::new();
        let text = buf.format_finite(r);
        out.push_str(text.strip_suffix(".0").unwrap_or(text));
    } else {
        use std::fmt::Write;
        let _ = write!(out, "{r}");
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
        assert_eq!(
            (px(-1234.56), px(1e13), px(f64::NAN)),
            ("-1234.6".into(), "10000000000000".into(), "NaN".into())
        );
    }

    /// What `px` wrote before it went through zmij: `format!("{}")`.
    fn px_by_core_fmt(v: f64) -> String {
        let r = (v * 10.0).round() / 10.0;
        if r == 0.0 {
            "0".to_string()
        } else {
            format!("{r}")
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(20_000))]
        #[test]
        fn px_is_the_text_of_core_fmt(bits in proptest::prelude::any::<u64>(), plot in -5e3f64..5e3, scale in -3i32..14) {
            for v in [f64::from_bits(bits), plot, plot * 10f64.powi(scale), f64::INFINITY] {
                proptest::prop_assert_eq!(px(v), px_by_core_fmt(v), "{}", v);
            }
        }
    }
}
