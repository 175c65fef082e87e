//! Axis ticks: where to put them and how to label them.
//!
//! Linear axes step by 1, 2 or 5 × 10^k, the step nearest (in log terms) to
//! span / target; the thresholds √2, √10, √50 between the candidates are the
//! geometric midpoints, as in d3-array's `tickIncrement`. Only ticks inside the
//! range are returned, so 0..3040 gives 0, 500, …, 3000 rather than stretching
//! the axis to 3500.
//!
//! Labels get just enough decimals to tell neighbouring ticks apart. When the
//! step is below 10⁻³ or the values reach 10⁶, the labels are scaled by a
//! common power of ten which the plot prints once beside the axis ("×10⁻⁴"),
//! the way matplotlib's offset text does, instead of repeating an exponent.
//!
//! Log axes label decades (10^k) with minor ticks at 2..9 × 10^k. A range
//! of two or three decades also labels 2 and 5 × 10^k when they fit; one
//! shorter than two decades labels 1, 2, 5 × 10^k, and failing that 1..9 ×
//! 10^k, so a narrow log axis still carries numbers.

/// One labelled tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    pub value: f64,
    pub label: String,
}

/// The ticks of one axis.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxisTicks {
    /// Labelled ticks with grid lines, in increasing order.
    pub major: Vec<Tick>,
    /// Unlabelled ticks (log axes only), in increasing order.
    pub minor: Vec<f64>,
    /// Power of ten the labels are scaled by: a label `2` with
    /// `multiplier_exp = Some(-4)` stands for 2 × 10⁻⁴.
    pub multiplier_exp: Option<i32>,
}

/// Relative slack when deciding whether a tick lies inside the range, so that
/// 0.1 + 0.2 style rounding does not drop an end tick.
const EDGE_EPS: f64 = 1e-9;

/// The 1-2-5 × 10^k step nearest to `span / target`.
///
/// Returns `None` when the span is not finite and positive.
pub fn nice_step(span: f64, target: usize) -> Option<f64> {
    if !(span.is_finite() && span > 0.0) {
        return None;
    }
    let raw = span / target.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let normalised = raw / magnitude;
    let factor = if normalised >= 50f64.sqrt() {
        10.0
    } else if normalised >= 10f64.sqrt() {
        5.0
    } else if normalised >= 2f64.sqrt() {
        2.0
    } else {
        1.0
    };
    Some(factor * magnitude)
}

/// The next coarser 1-2-5 step after `step` (1 → 2 → 5 → 10).
pub fn coarser_step(step: f64) -> f64 {
    let magnitude = 10f64.powf(step.log10().floor());
    let normalised = (step / magnitude).round();
    if normalised < 2.0 {
        2.0 * magnitude
    } else if normalised < 5.0 {
        5.0 * magnitude
    } else {
        10.0 * magnitude
    }
}

/// Multiples of `step` inside `[lo, hi]`.
pub fn ticks_with_step(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !(step.is_finite() && step > 0.0 && lo.is_finite() && hi.is_finite() && hi >= lo) {
        return Vec::new();
    }
    let first = (lo / step - EDGE_EPS).ceil() as i64;
    let last = (hi / step + EDGE_EPS).floor() as i64;
    // Computing i * step (not accumulating) keeps 0.1-steps free of drift.
    (first..=last)
        .map(|i| {
            let v = i as f64 * step;
            if v.abs() < step * EDGE_EPS {
                0.0
            } else {
                v
            }
        })
        .collect()
}

/// Linear ticks for `[lo, hi]` with about `target` intervals.
pub fn linear_ticks(lo: f64, hi: f64, target: usize) -> AxisTicks {
    match nice_step(hi - lo, target) {
        Some(step) => linear_ticks_with_step(lo, hi, step),
        None => AxisTicks::default(),
    }
}

/// Linear ticks for `[lo, hi]` at multiples of `step`, labelled.
pub fn linear_ticks_with_step(lo: f64, hi: f64, step: f64) -> AxisTicks {
    let values = ticks_with_step(lo, hi, step);
    let max_abs = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let multiplier_exp = if step < 1e-3 || max_abs >= 1e6 {
        // Scale so the largest label has one digit before the point.
        let reference = if max_abs > 0.0 { max_abs } else { step };
        Some((reference.log10() + EDGE_EPS).floor() as i32)
    } else {
        None
    };
    let scale = 10f64.powi(multiplier_exp.unwrap_or(0));
    let decimals = decimals_for_step(step / scale);
    let major = values
        .into_iter()
        .map(|value| Tick { value, label: format_fixed(value / scale, decimals) })
        .collect();
    AxisTicks { major, minor: Vec::new(), multiplier_exp }
}

/// Log ticks for `[lo, hi]` (both > 0) with at most about `max_labels` labels.
pub fn log_ticks(lo: f64, hi: f64, max_labels: usize) -> AxisTicks {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return AxisTicks::default();
    }
    let max_labels = max_labels.max(2);
    let k_min = (lo.log10() - EDGE_EPS).ceil() as i32;
    let k_max = (hi.log10() + EDGE_EPS).floor() as i32;
    let inside = |v: f64| v >= lo * (1.0 - EDGE_EPS) && v <= hi * (1.0 + EDGE_EPS);
    let decade_count = (k_max - k_min + 1).max(0) as usize;

    // Two or three decades: 1, 2, 5 × 10^k as well, if they fit.
    if (2..=3).contains(&decade_count) {
        if let Some(t) = mantissa_ticks(lo, hi, k_min, k_max, &[1, 2, 5]) {
            if t.major.len() <= max_labels {
                return t;
            }
        }
    }
    if decade_count >= 2 {
        let stride = decade_count.div_ceil(max_labels).max(1);
        let mut major = Vec::new();
        let mut minor = Vec::new();
        for k in (k_min - 1)..=k_max {
            let decade = 10f64.powi(k);
            if k >= k_min {
                if ((k - k_min) as usize).is_multiple_of(stride) {
                    major.push(Tick { value: decade, label: decade_label(k) });
                } else {
                    minor.push(decade);
                }
            }
            // With many decades per label, 2..9 minors would turn the grid grey.
            if stride == 1 {
                minor.extend((2..=9).map(|m| m as f64 * decade).filter(|&v| inside(v)));
            }
        }
        minor.sort_by(f64::total_cmp);
        return AxisTicks { major, minor, multiplier_exp: None };
    }

    // Under two decades: label mantissas 1, 2, 5, or all of 1..9 if that is too few.
    for mantissas in [&[1u32, 2, 5][..], &[1, 2, 3, 4, 5, 6, 7, 8, 9][..]] {
        if let Some(t) = mantissa_ticks(lo, hi, k_min, k_max, mantissas) {
            return t;
        }
    }
    // Less than a factor of ~2 wide: a log axis looks linear, so tick it linearly.
    linear_ticks(lo, hi, max_labels)
}

/// Ticks at m × 10^k inside [lo, hi], labelled for m in `mantissas`;
/// `None` if fewer than three are labelled.
fn mantissa_ticks(lo: f64, hi: f64, k_min: i32, k_max: i32, mantissas: &[u32]) -> Option<AxisTicks> {
    let inside = |v: f64| v >= lo * (1.0 - EDGE_EPS) && v <= hi * (1.0 + EDGE_EPS);
    let mut major = Vec::new();
    let mut minor = Vec::new();
    for k in (k_min - 1)..=k_max {
        for m in 1..=9u32 {
            let v = m as f64 * 10f64.powi(k);
            if !inside(v) {
                continue;
            }
            if mantissas.contains(&m) {
                major.push(Tick { value: v, label: mantissa_label(m, k) });
            } else {
                minor.push(v);
            }
        }
    }
    (major.len() >= 3).then_some(AxisTicks { major, minor, multiplier_exp: None })
}

/// Decimals needed for labels `step` apart (step 0.5 → 1, step 20 → 0).
pub fn decimals_for_step(step: f64) -> usize {
    if !(step.is_finite() && step > 0.0) {
        return 0;
    }
    (-(step.log10() + EDGE_EPS).floor()).max(0.0) as usize
}

/// `v` with `decimals` decimals, never "-0".
pub fn format_fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// Label of 10^k: plain digits from 0.001 to 10000, "10ᵏ" outside.
pub fn decade_label(k: i32) -> String {
    if (-3..=4).contains(&k) {
        format_fixed(10f64.powi(k), (-k).max(0) as usize)
    } else {
        format!("10{}", superscript(k))
    }
}

fn mantissa_label(m: u32, k: i32) -> String {
    if (-3..=4).contains(&k) {
        format_fixed(m as f64 * 10f64.powi(k), (-k).max(0) as usize)
    } else if m == 1 {
        decade_label(k)
    } else {
        format!("{m}×10{}", superscript(k))
    }
}

/// An integer in Unicode superscript digits: -4 → "⁻⁴".
pub fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut out = String::new();
    if n < 0 {
        out.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        let d = c.to_digit(10).unwrap_or(0) as usize;
        out.push(DIGITS[d]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_thresholds() {
        // 10/5 = 2 exactly → 2; 10/3 = 3.33 ≥ √10 → 5; 10/7 = 1.43 ≥ √2 → 2; 10/8 = 1.25 → 1.
        assert_eq!(nice_step(10.0, 5), Some(2.0));
        assert_eq!(nice_step(10.0, 3), Some(5.0));
        assert_eq!(nice_step(10.0, 7), Some(2.0));
        assert_eq!(nice_step(10.0, 8), Some(1.0));
        assert_eq!(nice_step(0.0, 5), None);
        assert_eq!(coarser_step(0.2), 0.5);
        assert!((coarser_step(0.5) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn superscripts() {
        assert_eq!(superscript(-12), "⁻¹²");
        assert_eq!(decade_label(6), "10⁶");
        assert_eq!(decade_label(-2), "0.01");
        assert_eq!(format_fixed(-0.0001, 2), "0.00");
    }
}
