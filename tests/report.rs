//! Tests of the output writers: ticks against hand-picked values, SVG checked
//! by a small independent XML/path reader, CSV read back field by field,
//! atomic directories inspected on disk, tables compared to hand-written text.

// Test helpers outside #[test] fns are test code too: a panic is the failure report.
#![allow(clippy::unwrap_used)]

#[path = "support/xml.rs"]
mod xml;
use std::fs;
use std::path::Path;
use xml::{parse_xml, Element};

use avc_tui::report::ticks::{linear_ticks, log_ticks};
use avc_tui::report::{
    decimate_sorted, write_atomic, Align, Colour, Column, CsvWriter, Decimator, Figure, LegendPlace,
    LinePlot, MarkerShape, OutputDir, ReportError, Series, Span, Style, Table, VerticalMarker, MARKER_FILE,
    PREVIOUS_SUFFIX,
};

// ---------------------------------------------------------------- ticks

fn values(t: &avc_tui::report::ticks::AxisTicks) -> Vec<f64> {
    t.major.iter().map(|t| t.value).collect()
}

fn labels(t: &avc_tui::report::ticks::AxisTicks) -> Vec<&str> {
    t.major.iter().map(|t| t.label.as_str()).collect()
}

#[test]
fn linear_ticks_by_hand() {
    // 3040/7 = 434 → between √10·100 and √50·100 → step 500; ticks inside [0, 3040].
    let t = linear_ticks(0.0, 3040.0, 7);
    assert_eq!(values(&t), [0.0, 500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0]);
    assert_eq!(labels(&t), ["0", "500", "1000", "1500", "2000", "2500", "3000"]);
    // 5.25/6 = 0.875 ≥ √50·0.1 → step 1; multiples of 1 in [1.5, 6.75].
    let t = linear_ticks(1.5, 6.75, 6);
    assert_eq!(values(&t), [2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(labels(&t), ["2", "3", "4", "5", "6"]);
    // 1/5 = 0.2 → step 0.2: labels need one decimal, and 0.6 must not print as 0.6000000000000001.
    let t = linear_ticks(0.0, 1.0, 5);
    assert_eq!(labels(&t), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
    // Symmetric range through zero: -2.5..2.5 over 5 → step 1; zero is "0", not "-0".
    let t = linear_ticks(-2.5, 2.5, 5);
    assert_eq!(labels(&t), ["-2", "-1", "0", "1", "2"]);
}

#[test]
fn tiny_and_huge_values_get_a_multiplier() {
    // Tip displacement ±1.2 mm: 2.4e-3/6 = 4e-4 → step 5e-4 < 1e-3 → scaled by 10^-3
    // (largest tick 1e-3 has exponent -3), labels -1.0, -0.5, 0.0, 0.5, 1.0.
    let t = linear_ticks(-1.2e-3, 1.2e-3, 6);
    assert_eq!(t.multiplier_exp, Some(-3));
    assert_eq!(labels(&t), ["-1.0", "-0.5", "0.0", "0.5", "1.0"]);
    // 0..3e6 over 6 → step 5e5; max 3e6 ≥ 1e6 → scaled by 10^6: 0.0, 0.5, …, 3.0.
    let t = linear_ticks(0.0, 3e6, 6);
    assert_eq!(t.multiplier_exp, Some(6));
    assert_eq!(labels(&t), ["0.0", "0.5", "1.0", "1.5", "2.0", "2.5", "3.0"]);
}

#[test]
fn log_ticks_by_hand() {
    // 1e-3..2: decades 1e-3, 1e-2, 1e-1, 1 inside; minors 2..9 × each decade up to 2.
    let t = log_ticks(1e-3, 2.0, 10);
    assert_eq!(values(&t), [1e-3, 1e-2, 1e-1, 1.0]);
    assert_eq!(labels(&t), ["0.001", "0.01", "0.1", "1"]);
    assert_eq!(t.minor.len(), 3 * 8 + 1, "2..9 × 1e-3, 1e-2, 1e-1 and 2 × 1");
    assert!((t.minor.last().copied().unwrap() - 2.0).abs() < 1e-12);
    // 1e-9..1e3 is 13 decades; with at most 5 labels every 3rd decade is labelled.
    let t = log_ticks(1e-9, 1e3, 5);
    assert_eq!(labels(&t), ["10⁻⁹", "10⁻⁶", "0.001", "1", "1000"]);
    // 3..40 holds one decade (10) only: label 5, 10, 20 (the 1-2-5 mantissas inside).
    let t = log_ticks(3.0, 40.0, 10);
    assert_eq!(labels(&t), ["5", "10", "20"]);
}

// ---------------------------------------------------------------- SVG reader

/// Every point a path visits (M L H V absolute, h v relative, a relative arcs, Z).
fn path_points(d: &str) -> Vec<(f64, f64)> {
    let mut tokens: Vec<String> = Vec::new();
    let mut num = String::new();
    for c in d.chars() {
        if c.is_ascii_alphabetic() && c != 'e' {
            if !num.is_empty() {
                tokens.push(std::mem::take(&mut num));
            }
            tokens.push(c.to_string());
        } else if c == ' ' || c == ',' {
            if !num.is_empty() {
                tokens.push(std::mem::take(&mut num));
            }
        } else if c == '-' && !num.is_empty() && !num.ends_with('e') {
            tokens.push(std::mem::take(&mut num));
            num.push(c);
        } else {
            num.push(c);
        }
    }
    if !num.is_empty() {
        tokens.push(num);
    }
    let mut pts = Vec::new();
    let (mut x, mut y) = (0.0, 0.0);
    let mut start = (0.0, 0.0);
    let mut i = 0;
    let n = |i: usize| -> f64 { tokens[i].parse().expect("number in path") };
    while i < tokens.len() {
        let cmd = tokens[i].clone();
        i += 1;
        match cmd.as_str() {
            "M" | "L" => {
                x = n(i);
                y = n(i + 1);
                i += 2;
                if cmd == "M" {
                    start = (x, y);
                }
            }
            "Z" => (x, y) = start,
            "H" => {
                x = n(i);
                i += 1;
            }
            "V" => {
                y = n(i);
                i += 1;
            }
            "h" => {
                x += n(i);
                i += 1;
            }
            "v" => {
                y += n(i);
                i += 1;
            }
            "a" => {
                x += n(i + 5);
                y += n(i + 6);
                i += 7;
            }
            c => panic!("unexpected path command {c} in {d}"),
        }
        pts.push((x, y));
    }
    pts
}

fn count_class(els: &[Element], name: &str, class: &str) -> usize {
    els.iter().filter(|e| e.name == name && e.attr("class") == Some(class)).count()
}

fn frame(els: &[Element]) -> (f64, f64, f64, f64) {
    let f = els.iter().find(|e| e.attr("class") == Some("frame")).expect("frame rect");
    let g = |k: &str| f.attr(k).unwrap().parse::<f64>().unwrap();
    (g("x"), g("y"), g("x") + g("width"), g("y") + g("height"))
}

/// Checks root, viewBox, and that every coordinate lies inside the viewBox.
fn check_svg(doc: &str) -> Vec<Element> {
    let els = parse_xml(doc);
    assert_eq!(els[0].name, "svg");
    assert_eq!(els[0].attr("viewBox"), Some("0 0 800 500"));
    for e in &els {
        for (k, v) in &e.attrs {
            let limit = match k.as_str() {
                "x" | "x1" | "x2" | "cx" | "width" => 800.0,
                "y" | "y1" | "y2" | "cy" | "height" => 500.0,
                _ => continue,
            };
            let v: f64 = v.parse().unwrap_or_else(|_| panic!("{k}={v:?} not a number"));
            assert!((0.0..=limit).contains(&v), "<{}> {k}={v} outside the viewBox", e.name);
        }
        if let Some(d) = e.attr("d") {
            for (x, y) in path_points(d) {
                assert!(
                    (0.0..=800.0).contains(&x) && (0.0..=500.0).contains(&y),
                    "path point ({x}, {y}) outside the viewBox in {:?}",
                    e.attr("class")
                );
            }
        }
    }
    els
}

// ---------------------------------------------------------------- SVG tests

#[test]
fn svg_structure_counts_and_escaping() {
    let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.05).collect();
    let mut with_gap: Vec<(f64, f64)> = t.iter().map(|&t| (t, (2.0 * t).sin())).collect();
    with_gap[100].1 = f64::NAN; // breaks the line into two subpaths
    let plot = LinePlot {
        title: "Tip <displacement> & \"control\"".into(),
        x_label: "time (s)".into(),
        y_label: "tip (m)".into(),
        series: vec![
            Series::line("a<b & c", with_gap),
            Series::new("dashed", t.iter().map(|&t| (t, 0.5 * t.cos())).collect(), Style::Dashed),
            Series::new("both", t.iter().step_by(20).map(|&t| (t, -0.8)).collect(), Style::LineMarkers),
            Series::markers("", vec![(1.0, 0.1), (2.0, f64::INFINITY), (3.0, 0.3)]),
        ],
        vertical_markers: vec![VerticalMarker::new(2.5, "stop 1"), VerticalMarker::new(7.5, "stop 2")],
        ..LinePlot::default()
    };
    plot.check().unwrap();
    let doc = plot.to_svg();
    let els = check_svg(&doc);
    // Three series have lines, two have markers; the unnamed one has no legend entry.
    assert_eq!(count_class(&els, "path", "series-line"), 3);
    assert_eq!(count_class(&els, "path", "series-markers"), 2);
    assert_eq!(count_class(&els, "g", "legend-entry"), 3);
    assert_eq!(count_class(&els, "path", "marker-line"), 2);
    // Escaped on the wire, intact after decoding.
    assert!(doc.contains("a&lt;b &amp; c"));
    assert!(els.iter().any(|e| e.text == "a<b & c"));
    assert!(els
        .iter()
        .any(|e| e.attr("class") == Some("title") && e.text == "Tip <displacement> & \"control\""));
    // The NaN splits the first line: two "M" subpaths.
    let first = els.iter().find(|e| e.attr("class") == Some("series-line")).unwrap();
    assert_eq!(first.attr("d").unwrap().matches('M').count(), 2);
    // The infinite marker is skipped: two circles of two arcs each.
    let unnamed = els.iter().filter(|e| e.attr("class") == Some("series-markers")).nth(1).unwrap();
    assert_eq!(unnamed.attr("d").unwrap().matches('a').count(), 4);
    // Legend box and every series point lie inside the plot frame.
    let (x0, y0, x1, y1) = frame(&els);
    for e in els.iter().filter(|e| matches!(e.attr("class"), Some("series-line") | Some("series-markers"))) {
        for (x, y) in path_points(e.attr("d").unwrap()) {
            assert!(x >= x0 - 4.1 && x <= x1 + 4.1 && y >= y0 - 4.1 && y <= y1 + 4.1);
        }
    }
}

#[test]
fn fixed_ranges_map_corners_and_clip() {
    // y = x/10 on x∈[0,10], y∈[0,1] runs from the frame's bottom-left to its
    // top-right corner. Points beyond x = 10 are clipped at the right edge.
    let plot = LinePlot {
        series: vec![Series::line("", vec![(0.0, 0.0), (10.0, 1.0), (20.0, 2.0)])],
        x_range: Some((0.0, 10.0)),
        y_range: Some((0.0, 1.0)),
        ..LinePlot::default()
    };
    let els = check_svg(&plot.to_svg());
    let (x0, y0, x1, y1) = frame(&els);
    let line = els.iter().find(|e| e.attr("class") == Some("series-line")).unwrap();
    let pts = path_points(line.attr("d").unwrap());
    let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() <= 0.1 && (a.1 - b.1).abs() <= 0.1;
    assert_eq!(pts.len(), 2, "{pts:?}");
    assert!(close(pts[0], (x0, y1)), "{pts:?} vs frame {x0},{y1}");
    assert!(close(pts[1], (x1, y0)), "{pts:?} vs frame {x1},{y0}");
    // y ticks: a 438 px tall plot asks for 438/60 ≈ 7 intervals; 1/7 = 0.143 ≥ √2·0.1 → step 0.2.
    let y_labels: Vec<&str> = els
        .iter()
        .filter(|e| e.attr("class") == Some("tick-label") && e.attr("text-anchor") == Some("end"))
        .map(|e| e.text.as_str())
        .collect();
    assert_eq!(y_labels, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
}

#[test]
fn log_axes_break_at_non_positive_values() {
    // A magnitude with a zero in the middle: on a log y axis the zero cannot be
    // drawn, so the line has two parts; decades 0.01..100 are labelled.
    let pts: Vec<(f64, f64)> = (0..50)
        .map(|i| {
            let f = 10f64.powf(i as f64 / 49.0 * 3.0); // 1..1000 Hz
            (f, if i == 25 { 0.0 } else { 100.0 / f })
        })
        .collect();
    let plot = LinePlot {
        series: vec![Series::line("open loop", pts)],
        x_log: true,
        y_log: true,
        ..LinePlot::default()
    };
    let els = check_svg(&plot.to_svg());
    let line = els.iter().find(|e| e.attr("class") == Some("series-line")).unwrap();
    assert_eq!(line.attr("d").unwrap().matches('M').count(), 2);
    let x_labels: Vec<&str> = els
        .iter()
        .filter(|e| e.attr("class") == Some("tick-label") && e.attr("text-anchor") == Some("middle"))
        .map(|e| e.text.as_str())
        .collect();
    assert_eq!(x_labels, ["1", "10", "100", "1000"]);
    assert_eq!(count_class(&els, "path", "grid-minor"), 1);
}

#[test]
fn empty_plot_says_no_data() {
    let plot = LinePlot::new("Nothing yet", "Kp", "settling time (s)");
    let els = check_svg(&plot.to_svg());
    assert!(els.iter().any(|e| e.name == "text" && e.text == "no data"));
    assert_eq!(count_class(&els, "path", "series-line"), 0);
    // No made-up numbers on automatic axes without data.
    assert_eq!(count_class(&els, "text", "tick-label"), 0);
    // A series with only NaNs is no data either, but keeps its legend entry.
    let plot = plot.with_series(Series::line("gone", vec![(f64::NAN, 1.0), (2.0, f64::NAN)]));
    let els = check_svg(&plot.to_svg());
    assert!(els.iter().any(|e| e.text == "no data"));
    assert_eq!(count_class(&els, "g", "legend-entry"), 1);
}

#[test]
fn error_bars_drawn_and_checked() {
    // Settling time vs Kp: mean at 3 s with spread 2..4 s for each of three gains.
    let plot = LinePlot::new("Settling", "Kp", "settling time (s)").with_series(
        Series::markers("sim", vec![(1.0, 3.0), (2.0, 3.0), (3.0, 3.0)]).with_error_bars(vec![(2.0, 4.0); 3]),
    );
    plot.check().unwrap();
    let els = check_svg(&plot.to_svg());
    let bars = els.iter().find(|e| e.attr("class") == Some("error-bars")).unwrap();
    let d = bars.attr("d").unwrap();
    // Per bar: one vertical stroke and two caps.
    assert_eq!(d.matches('V').count(), 3);
    assert_eq!(d.matches('h').count(), 6);
    // y auto range covers 2..4 plus 5 %: the bar ends are strictly inside the frame.
    let (_, y0, _, y1) = frame(&els);
    for (_, y) in path_points(d) {
        assert!(y > y0 && y < y1);
    }
    // Mismatched lengths and reversed bars are reported by check().
    let bad = LinePlot::default()
        .with_series(Series::markers("s", vec![(1.0, 1.0), (2.0, 2.0)]).with_error_bars(vec![(0.0, 1.0)]));
    let msg = bad.check().unwrap_err().to_string();
    assert!(msg.contains("1 error bars for 2 points"), "{msg}");
    let bad = LinePlot::default()
        .with_series(Series::markers("s", vec![(1.0, 1.0)]).with_error_bars(vec![(2.0, 1.0)]));
    assert!(matches!(bad.check(), Err(ReportError::Plot { .. })));
    let bad = LinePlot { y_log: true, y_range: Some((0.0, 10.0)), ..LinePlot::default() };
    assert!(bad.check().unwrap_err().to_string().contains("log axis"));
}

#[test]
fn long_series_are_decimated() {
    // 25 s at 1 kHz: 25 001 points. Per-pixel decimation keeps ≤ 4 per column
    // of a ~700 px plot, so the path holds at most ~2 900 points.
    let pts: Vec<(f64, f64)> = (0..=25_000)
        .map(|i| {
            let t = i as f64 * 1e-3;
            (t, (-0.2 * t).exp() * (2.0 * std::f64::consts::PI * 8.0 * t).sin())
        })
        .collect();
    let plot = LinePlot::default().with_series(Series::line("tip", pts));
    let doc = plot.to_svg();
    let els = check_svg(&doc);
    let line = els.iter().find(|e| e.attr("class") == Some("series-line")).unwrap();
    let n = path_points(line.attr("d").unwrap()).len();
    assert!(n < 2_900, "{n} points");
    assert!(doc.len() < 80_000, "{} bytes", doc.len());
}

// ---------------------------------------------------------------- decimation

/// An amplitude-modulated 3.59 Hz sine, so every column has its own extremes.
fn modulated(t: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    (1.0 + 0.5 * (tau * t / 97.0).sin()) * (tau * 3.59 * t).sin()
}

/// The column of `t`: k with k·w ≤ t < (k+1)·w, the right edge in the last.
fn column(t: f64, w: f64, n: usize) -> usize {
    let mut k = (t / w).floor() as usize;
    if k > 0 && t < k as f64 * w {
        k -= 1;
    } else if t >= (k + 1) as f64 * w {
        k += 1;
    }
    k.min(n - 1)
}

#[test]
fn min_max_decimation_keeps_every_peak_of_a_long_sine() {
    // 790 s at 1 kHz (790 001 samples) into 800 columns of 0.9875 s, with a
    // single-sample spike of 10 at t = 400.123 s.
    let n = 790_001;
    let samples: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let t = i as f64 * 1e-3;
            (t, if i == 400_123 { 10.0 } else { modulated(t) })
        })
        .collect();
    let columns = 800;
    let width = 790.0 / columns as f64;
    // The true extremes of each column, straight from the samples.
    let mut true_max = vec![f64::NEG_INFINITY; columns];
    let mut true_min = vec![f64::INFINITY; columns];
    for &(t, y) in &samples {
        let k = column(t, width, columns);
        true_max[k] = true_max[k].max(y);
        true_min[k] = true_min[k].min(y);
    }
    let mut d = Decimator::with_range(0.0, 790.0, columns);
    for &(t, y) in &samples {
        d.push(t, y);
    }
    assert_eq!(d.dropped(), 0);
    let cols: Vec<_> = d.column_summaries().collect();
    assert_eq!(cols.len(), columns, "every column has samples");
    for (k, (lo, _, col)) in cols.iter().enumerate() {
        let col = col.expect("no gaps in this signal");
        assert!((lo - k as f64 * width).abs() < 1e-9);
        assert_eq!(col.max.1, true_max[k], "column {k} max");
        assert_eq!(col.min.1, true_min[k], "column {k} min");
    }
    // The polyline: at most four points per column, in time order, through every extreme.
    let pts = d.points();
    assert!(pts.len() <= 4 * columns, "{} points", pts.len());
    assert!(pts.windows(2).all(|w| w[1].0 >= w[0].0));
    assert!(pts.iter().any(|&(t, y)| y == 10.0 && (t - 400.123).abs() < 1e-9), "the spike survives");
    for (k, &want) in true_max.iter().enumerate() {
        let in_col = pts.iter().filter(|p| column(p.0, width, columns) == k);
        let m = in_col.map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(m, want, "polyline max in column {k}");
    }
    // The slice helper gives the same polyline.
    assert_eq!(decimate_sorted(&samples, 0.0, 790.0, columns), pts);
    // What taking every 988th point (800 of them) would show instead: peaks
    // lost by far more than the modulation explains, and the spike gone.
    let thinned: Vec<(f64, f64)> = samples.iter().step_by(988).copied().collect();
    let worst = (0..columns)
        .map(|k| {
            let m = thinned
                .iter()
                .filter(|p| column(p.0, width, columns) == k)
                .map(|p| p.1)
                .fold(f64::NEG_INFINITY, f64::max);
            true_max[k] - m
        })
        .fold(0.0, f64::max);
    assert!(worst > 0.5, "thinning loses {worst}");
    assert!(!thinned.iter().any(|p| p.1 == 10.0));
}

#[test]
fn growing_decimator_matches_the_fixed_one_in_fixed_memory() {
    // 1024 columns from 1 ms: 790 s needs width 1.024 s (1024 · 1.024 s =
    // 1048.6 s ≥ 790 s > 524.3 s), so after ten doublings the columns are
    // exactly those of a fixed range 0..1048.576 s.
    let mut grow = Decimator::growing(1024, 1e-3);
    let mut fixed = Decimator::with_range(0.0, 1048.576, 1024);
    let mut max_len = 0;
    for i in 0..790_001u64 {
        let t = i as f64 * 1e-3;
        grow.push(t, modulated(t));
        fixed.push(t, modulated(t));
        if i % 50_000 == 0 {
            max_len = max_len.max(grow.points().len());
        }
    }
    assert_eq!(grow.column_width(), 1.024);
    assert_eq!(grow.columns(), 1024);
    assert_eq!(grow.points(), fixed.points());
    assert!(max_len <= 4 * 1024, "memory stays fixed: {max_len}");
    // clear() starts again from the next sample.
    grow.clear();
    assert!(grow.points().is_empty());
    assert_eq!(grow.column_width(), 1e-3);
    grow.push(5.0, 1.0);
    assert_eq!(grow.points(), [(5.0, 1.0)]);
    // Equal inputs, equal decimators (a trace is part of a comparable result).
    let mut again = Decimator::growing(1024, 1e-3);
    again.push(5.0, 1.0);
    assert_eq!(grow, again);
}

#[test]
fn decimation_edge_cases() {
    let d = Decimator::with_range(0.0, 1.0, 10);
    assert!(d.points().is_empty(), "empty");
    let mut d = Decimator::with_range(0.0, 1.0, 10);
    d.push(0.5, 2.0);
    assert_eq!(d.points(), [(0.5, 2.0)], "one point");
    // The right edge belongs to the last column; outside and non-finite x are counted.
    d.push(1.0, 3.0);
    d.push(1.5, 3.0);
    d.push(-0.1, 3.0);
    d.push(f64::NAN, 3.0);
    assert_eq!(d.dropped(), 3);
    assert_eq!(d.points(), [(0.5, 2.0), (1.0, 3.0)]);
    // A NaN marks a gap: the output breaks there and is not joined across.
    let mut d = Decimator::with_range(0.0, 3.0, 3);
    for (x, y) in [(0.2, 1.0), (0.8, f64::NAN), (1.5, f64::NAN), (2.5, 4.0)] {
        d.push(x, y);
    }
    let p = d.points();
    assert_eq!(p.len(), 3, "{p:?}");
    assert_eq!(p[0], (0.2, 1.0));
    assert!(p[1].1.is_nan());
    assert_eq!(p[2], (2.5, 4.0));
    // A gap before a column's first sample comes before it.
    let mut d = Decimator::with_range(0.0, 2.0, 2);
    for (x, y) in [(0.5, 1.0), (1.1, f64::INFINITY), (1.2, 2.0)] {
        d.push(x, y);
    }
    let p = d.points();
    assert!(p.len() == 3 && p[1].1.is_nan() && p[2] == (1.2, 2.0), "{p:?}");
    // A degenerate range takes nothing; short or unsorted slices pass unchanged.
    let mut d = Decimator::with_range(1.0, 1.0, 4);
    d.push(1.0, 1.0);
    assert!(d.points().is_empty() && d.dropped() == 1);
    let unsorted = [(1.0, 1.0), (0.0, 2.0), (0.5, 3.0)];
    assert_eq!(decimate_sorted(&unsorted, 0.0, 1.0, 1), unsorted);
    // Points outside a slice's range shrink to the ones next to it.
    let pts: Vec<(f64, f64)> = (0..100).map(|i| (i as f64 - 20.0, (i % 7) as f64)).collect();
    let d = decimate_sorted(&pts, 0.0, 50.0, 5);
    assert_eq!(d.first(), Some(&(-1.0, (19 % 7) as f64)));
    assert_eq!(d.last(), Some(&(51.0, (71 % 7) as f64)));
}

#[test]
fn svg_lines_keep_a_spike_between_pixels() {
    // 200 000 samples of a small sine with one spike: after per-pixel
    // decimation the drawn line still reaches the spike's height.
    let pts: Vec<(f64, f64)> = (0..200_000)
        .map(|i| (i as f64, if i == 123_457 { 5.0 } else { 0.01 * (i as f64 * 0.3).sin() }))
        .collect();
    let plot =
        LinePlot { y_range: Some((-1.0, 6.0)), ..LinePlot::default() }.with_series(Series::line("", pts));
    let els = check_svg(&plot.to_svg());
    let (_, y0, _, y1) = frame(&els);
    let line = els.iter().find(|e| e.attr("class") == Some("series-line")).unwrap();
    let top = path_points(line.attr("d").unwrap()).iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    // y = 5 on −1..6 is 1/7 of the height below the top edge.
    assert!((top - (y0 + (y1 - y0) / 7.0)).abs() < 0.2, "top {top}, frame {y0}..{y1}");
}

// ---------------------------------------------------------------- figures

fn panel_frames(els: &[Element]) -> Vec<(f64, f64, f64, f64)> {
    els.iter()
        .filter(|e| e.attr("class") == Some("frame"))
        .map(|f| {
            let g = |k: &str| f.attr(k).unwrap().parse::<f64>().unwrap();
            (g("x"), g("y"), g("x") + g("width"), g("y") + g("height"))
        })
        .collect()
}

fn check_figure(doc: &str, w: f64, h: f64) -> Vec<Element> {
    let els = parse_xml(doc);
    assert_eq!(els[0].attr("viewBox"), Some(format!("0 0 {w} {h}").as_str()));
    for e in &els {
        if let Some(d) = e.attr("d") {
            for (x, y) in path_points(d) {
                assert!((0.0..=w).contains(&x) && (0.0..=h).contains(&y), "({x}, {y}) outside");
            }
        }
    }
    els
}

fn legend_texts(els: &[Element]) -> Vec<String> {
    // Each legend entry is a <g> followed by its samples and one <text>.
    let mut out = Vec::new();
    let mut inside = false;
    for e in els {
        if e.name == "g" {
            inside = e.attr("class") == Some("legend-entry");
        } else if inside && e.name == "text" {
            out.push(e.text.clone());
            inside = false;
        }
    }
    out
}

#[test]
fn figure_panels_share_their_x_edges_and_one_legend() {
    let f: Vec<f64> = (1..=100).map(|i| i as f64 * 0.1).collect();
    let mut mag = LinePlot::new("magnitude", "", "|H|");
    mag.y_log = true;
    mag.legend = LegendPlace::Right;
    mag.series.push(Series::line("model", f.iter().map(|&f| (f, 1.0 / f)).collect()));
    mag.series.push(Series::new("other model", f.iter().map(|&f| (f, 2.0 / f)).collect(), Style::Dashed));
    mag.series.push(Series::markers("measured", f.iter().step_by(10).map(|&f| (f, 1.1 / f)).collect()));
    // Long y labels on the phase panel: the magnitude panel must move its left edge too.
    let mut phase = LinePlot::new("", "frequency (Hz)", "phase (°)");
    phase.legend = LegendPlace::Hidden;
    phase.series.push(Series::line("", f.iter().map(|&f| (f, -1000.0 * f)).collect()));
    let fig = Figure::new("FRF").with_panel(mag, 440.0).with_panel(phase, 260.0);
    fig.check().unwrap();
    let els = check_figure(&fig.to_svg(), 800.0, 700.0);
    let frames = panel_frames(&els);
    assert_eq!(frames.len(), 2);
    assert_eq!((frames[0].0, frames[0].2), (frames[1].0, frames[1].2), "x edges line up");
    assert!(frames[0].3 <= 440.0 && frames[1].1 >= 440.0, "each panel in its own box");
    assert_eq!(legend_texts(&els), ["model", "other model", "measured"]);
    // The legend sits right of the plots.
    let legend_box = els.iter().skip_while(|e| e.attr("class") != Some("legend")).nth(1).unwrap();
    assert!(legend_box.attr("x").unwrap().parse::<f64>().unwrap() > frames[0].2);
}

#[test]
fn reference_markers_spans_instants_and_the_zero_slot() {
    let kps = [0.0, 20.0, 40.0, 80.0, 160.0, 320.0, 1040.0, 3040.0];
    let mut plot = LinePlot::new("settling", "Kp, log; 0 left of the break", "settling time (s)")
        .with_series(Series::new(
            "simulated",
            kps.iter().map(|&k| (k, 20.0 / (1.0 + k / 10.0) + 2.0)).collect(),
            Style::LineMarkers,
        ))
        .with_series(
            Series::markers("paper", vec![(0.0, 22.7), (120.0, 2.3), (3040.0, 2.3)])
                .with_colour(Colour::rgb(213, 94, 0))
                .with_marker(MarkerShape::Diamond),
        );
    plot.x_log = true;
    plot.x_zero_slot = true;
    plot.vertical_markers.push(VerticalMarker::instant(160.0, "settled", Colour::rgb(0, 158, 115)));
    plot.x_spans.push(Span {
        lo: 100.0,
        hi: 200.0,
        label: "window".into(),
        colour: Colour::rgb(230, 159, 0),
    });
    plot.check().unwrap();
    let els = check_svg(&plot.to_svg());
    let (x0, _, x1, _) = frame(&els);
    // Reference points: markers only, diamonds, not joined by a line.
    let markers: Vec<&Element> = els.iter().filter(|e| e.attr("class") == Some("series-markers")).collect();
    assert_eq!(markers.len(), 2);
    assert_eq!(markers[0].attr("data-shape"), Some("circle"));
    assert_eq!(markers[1].attr("data-shape"), Some("diamond"));
    assert_ne!(markers[0].attr("fill"), markers[1].attr("fill"));
    assert_eq!(markers[1].attr("d").unwrap().matches('Z').count(), 3, "three diamonds");
    assert_eq!(count_class(&els, "path", "series-line"), 1, "only the simulation is a line");
    // Kp 0 sits in the zero slot, left of the break; the line starts right of it.
    let brk = els.iter().find(|e| e.attr("class") == Some("axis-break")).expect("axis break");
    let break_x = path_points(brk.attr("d").unwrap()).iter().map(|p| p.0).sum::<f64>() / 8.0;
    let line = els.iter().find(|e| e.attr("class") == Some("series-line")).unwrap();
    let line_pts = path_points(line.attr("d").unwrap());
    assert!(line_pts.iter().all(|p| p.0 > break_x), "no line to Kp 0");
    let circle_xs: Vec<f64> = path_points(markers[0].attr("d").unwrap()).iter().map(|p| p.0).collect();
    let leftmost = circle_xs.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(leftmost > x0 && leftmost < break_x, "Kp 0 marker at {leftmost}, break {break_x}");
    let x_labels: Vec<&str> = els
        .iter()
        .filter(|e| e.attr("class") == Some("tick-label") && e.attr("text-anchor") == Some("middle"))
        .map(|e| e.text.as_str())
        .collect();
    assert_eq!(x_labels.first(), Some(&"0"));
    assert!(x_labels.contains(&"100") && x_labels.contains(&"1000"), "{x_labels:?}");
    // The shaded span lies between Kp 100 and 200 on the log scale; the
    // instant at 160 is inside it, coloured, labelled.
    let span = els.iter().find(|e| e.attr("class") == Some("span")).expect("span");
    let sx: f64 = span.attr("x").unwrap().parse().unwrap();
    let sw: f64 = span.attr("width").unwrap().parse().unwrap();
    let inst = els.iter().find(|e| e.attr("class") == Some("instant-line")).expect("instant");
    let ix = path_points(inst.attr("d").unwrap())[0].0;
    assert!(sx < ix && ix < sx + sw && sx + sw < x1);
    // log10(160/100)/log10(2) = 0.678 of the span's width.
    assert!(((ix - sx) / sw - 0.678).abs() < 0.01, "{}", (ix - sx) / sw);
    assert_eq!(inst.attr("stroke"), Some("#009e73"));
    assert!(els.iter().any(|e| e.attr("class") == Some("instant-label") && e.text == "settled"));
    // Every series and the span in the legend.
    assert_eq!(legend_texts(&els), ["simulated", "paper", "window"]);
    assert_eq!(count_class(&els, "rect", "legend-swatch"), 1);
    // A bad span is reported.
    let mut bad = plot.clone();
    bad.x_spans[0].hi = f64::NAN;
    assert!(bad.check().unwrap_err().to_string().contains("span"));
}

// ---------------------------------------------------------------- headless plots

/// Elements of each `<g class="panel">` of a figure.
fn panels(els: &[Element]) -> Vec<&[Element]> {
    let starts: Vec<usize> =
        els.iter().enumerate().filter(|(_, e)| e.attr("class") == Some("panel")).map(|(i, _)| i).collect();
    starts
        .iter()
        .enumerate()
        .map(|(k, &a)| &els[a..starts.get(k + 1).copied().unwrap_or(els.len())])
        .collect()
}

fn drawn_series(els: &[Element]) -> usize {
    els.iter().filter(|e| matches!(e.attr("class"), Some("series-line") | Some("series-markers"))).count()
}

#[test]
fn headless_plots_show_references_instants_windows_and_phase() {
    use avc_tui::headless::{run_plan, HeadlessOptions};
    use avc_tui::profile::{load_profile, resolve_profile_path, Excitation};
    let mut p = load_profile("bench_shaker").unwrap();
    let path = resolve_profile_path("bench_shaker").unwrap();
    // A short plan: Kp 0, 20 and 1040 (a 52× span of positive gains: log
    // axis), one stop phase; a short decrease; a six-point sweep.
    p.experiments[0].kp = vec![0.0, 20.0, 1040.0];
    p.experiments[0].stop_phases = Some(1);
    p.experiments[1].kp = vec![0.0, 1040.0];
    p.experiments[1].excite_s = Some(5.0);
    p.experiments[1].record_s = Some(2.0);
    let mut sweep = load_profile("bench_sweep").unwrap().experiments.remove(0);
    sweep.kp = vec![0.0, 520.0];
    if let Excitation::SteppedSine { steps, dwell_s, settle_s, start_hz, stop_hz, .. } = &mut sweep.excitation
    {
        (*steps, *dwell_s, *settle_s, *start_hz, *stop_hz) = (6, 4.0, 3.0, 3.0, 4.5);
    }
    p.experiments.push(sweep);
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("run");
    run_plan(&p, &path, &HeadlessOptions { out_dir: dir.clone(), jobs: 2, progress: false }).unwrap();
    let read = |name: &str| parse_xml(&fs::read_to_string(dir.join(name)).unwrap());

    // Settling against Kp: the published values are hollow diamonds in
    // their own colour, not joined; Kp 0 sits left of the axis break.
    let els = read("settling.svg");
    let markers: Vec<&Element> = els.iter().filter(|e| e.attr("class") == Some("series-markers")).collect();
    assert_eq!(markers.len(), 2);
    assert_eq!(markers[1].attr("data-shape"), Some("diamond"));
    assert_ne!(markers[0].attr("fill"), markers[1].attr("fill"));
    assert_ne!(markers[0].attr("stroke"), markers[1].attr("stroke"));
    assert_eq!(count_class(&els, "path", "series-line"), 1, "the published points are not joined");
    assert_eq!(count_class(&els, "path", "axis-break"), 1);
    assert_eq!(legend_texts(&els), ["simulated", "paper Fig 5, RPi (s)"]);

    // The decay: an overview and a zoom; every gain's settling instant marked
    // in its colour, labelled where it is not crowded; the band drawn.
    let els = read("settling_time.svg");
    let ps = panels(&els);
    assert_eq!(ps.len(), 2);
    assert_eq!(count_class(ps[0], "path", "instant-line"), 3, "Kp 0, 20, 1040 in the overview");
    assert_eq!(count_class(ps[1], "path", "instant-line"), 2, "the controlled gains in the zoom");
    let labels: Vec<&str> =
        ps[1].iter().filter(|e| e.attr("class") == Some("instant-label")).map(|e| e.text.as_str()).collect();
    assert!(labels.iter().any(|l| l.starts_with("Kp 20 settled: ")) && labels.len() == 2, "{labels:?}");
    // Each label's white halo is a text of its own, under it (cairo-based
    // renderers ignore paint-order and would paint the stroke over the glyphs).
    let raw = fs::read_to_string(dir.join("settling_time.svg")).unwrap();
    assert!(!raw.contains("paint-order"));
    let halos: Vec<&str> =
        ps[1].iter().filter(|e| e.attr("class") == Some("label-halo")).map(|e| e.text.as_str()).collect();
    let all_labels: Vec<&str> = ps[1]
        .iter()
        .filter(|e| matches!(e.attr("class"), Some("instant-label" | "marker-label")))
        .map(|e| e.text.as_str())
        .collect();
    assert!(all_labels.contains(&"stop"), "{all_labels:?}");
    assert_eq!(halos, all_labels, "one halo per label, drawn first");
    assert!(ps[1]
        .iter()
        .filter(|e| e.attr("class") == Some("instant-label"))
        .all(|e| e.attr("stroke").is_none()));
    let legend = legend_texts(ps[0]);
    assert!(legend[0].starts_with("Kp 0: settled "), "{legend:?}");
    assert!(legend.iter().any(|l| l == "±0.35 mm band"), "{legend:?}");
    // Every named series of the overview is in its legend (the band's second line is unnamed).
    assert_eq!(legend.len(), drawn_series(ps[0]) - 1);
    // The zoom shows only the controlled gains and the band, 2 + 2 lines.
    assert_eq!(drawn_series(ps[1]), 4);

    // Sustained: the window the amplitude is measured over, shaded in both panels.
    let els = read("decrease_time.svg");
    assert_eq!(count_class(&els, "rect", "span"), 2);
    assert!(legend_texts(&els).iter().any(|l| l == "amplitude window 5–7 s"));

    // The FRF: magnitude with every drawn series in the legend (the dashed
    // continuous-loop curves too), and phase below it.
    for name in ["frf.svg", "frf_sensor.svg"] {
        let els = read(name);
        let ps = panels(&els);
        assert_eq!(ps.len(), 2, "{name}");
        let legend = legend_texts(ps[0]);
        assert_eq!(legend.len(), drawn_series(ps[0]), "{name}: {legend:?}");
        assert_eq!(legend.iter().filter(|l| l.ends_with("continuous loop")).count(), 2, "{legend:?}");
        assert_eq!(legend.iter().filter(|l| l.ends_with("simulated bench")).count(), 2);
        assert!(ps[1].iter().any(|e| e.attr("class") == Some("axis-label") && e.text == "phase (°)"));
        assert_eq!(drawn_series(ps[1]), drawn_series(ps[0]), "the same series in phase");
        assert_eq!(count_class(ps[1], "g", "legend-entry"), 0, "one legend per figure");
    }
}

#[test]
#[ignore = "renders example plots to /tmp/report_examples for a human to look at"]
fn render_examples() {
    let dir = Path::new("/tmp/report_examples");
    fs::create_dir_all(dir).unwrap();
    let two_pi = 2.0 * std::f64::consts::PI;
    // Tip displacement: free decay vs controlled decay after each robot stop.
    let tip = |zeta: f64| -> Vec<(f64, f64)> {
        (0..=25_000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                let since_stop = if t < 5.0 {
                    t + 10.0
                } else if t < 15.0 {
                    t - 5.0
                } else {
                    t - 15.0
                };
                let wn = two_pi * 7.9;
                (t, 1.2e-3 * (-zeta * wn * since_stop).exp() * (wn * since_stop).sin())
            })
            .collect()
    };
    let time = LinePlot {
        title: "Tip displacement, robot stops at 5 s and 15 s".into(),
        x_label: "time (s)".into(),
        y_label: "tip displacement (m)".into(),
        series: vec![Series::line("control off", tip(0.004)), Series::line("Kp = 40", tip(0.03))],
        vertical_markers: vec![VerticalMarker::new(5.0, "stop 1"), VerticalMarker::new(15.0, "stop 2")],
        ..LinePlot::default()
    };
    time.write(dir.join("time.svg")).unwrap();
    // FRF magnitude of a two-mode link, open and closed loop.
    let frf = |zeta: f64| -> Vec<(f64, f64)> {
        (0..600)
            .map(|i| {
                let f = 10f64.powf(i as f64 / 599.0 * 3.0);
                let mag = [(7.9, 1.0), (49.5, 0.3)]
                    .iter()
                    .map(|&(fn_, g)| {
                        let r = f / fn_;
                        g / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
                    })
                    .sum::<f64>();
                (f, mag)
            })
            .collect()
    };
    let frf_plot = LinePlot {
        title: "Base acceleration → tip, magnitude".into(),
        x_label: "frequency (Hz)".into(),
        y_label: "|H| (m/(m/s²))".into(),
        series: vec![Series::line("open loop", frf(0.004)), Series::new("Kp = 40", frf(0.03), Style::Dashed)],
        x_log: true,
        y_log: true,
        ..LinePlot::default()
    };
    frf_plot.write(dir.join("frf.svg")).unwrap();
    let kp: Vec<f64> = (0..=8).map(|i| i as f64 * 10.0).collect();
    let settling = LinePlot {
        title: "Settling time vs Kp (mean, min–max over 4 stops)".into(),
        x_label: "Kp".into(),
        y_label: "settling time (s)".into(),
        series: vec![
            Series::new(
                "simulated",
                kp.iter().map(|&k| (k, 12.0 / (1.0 + k / 15.0))).collect(),
                Style::LineMarkers,
            )
            .with_error_bars(
                kp.iter().map(|&k| (11.0 / (1.0 + k / 15.0), 13.5 / (1.0 + k / 15.0))).collect(),
            ),
            Series::markers("bench", kp.iter().map(|&k| (k + 0.8, 12.8 / (1.0 + k / 17.0))).collect())
                .with_error_bars(
                    kp.iter().map(|&k| (11.2 / (1.0 + k / 17.0), 14.9 / (1.0 + k / 17.0))).collect(),
                ),
        ],
        ..LinePlot::default()
    };
    settling.write(dir.join("settling.svg")).unwrap();
    LinePlot::new("No stops detected", "Kp", "settling time (s)").write(dir.join("empty.svg")).unwrap();
    // Stress: long title and names, 9 series (palette wraps), a 10⁻⁵ x scale,
    // a fixed y range that clips, crowded marker labels, one at the right edge.
    let stress = LinePlot {
        title: "A very long title that goes on and on about the phases of the experiment and what the robot did in each one".into(),
        x_label: "time (s)".into(),
        y_label: "strain sensor voltage after the charge amplifier (V)".into(),
        series: (0..9)
            .map(|k| {
                Series::line(
                    format!("series number {k} with a long descriptive name"),
                    (0..200)
                        .map(|i| {
                            let t = i as f64 * 1e-7;
                            (t, -3.0 + (k as f64 * 0.4) + (t * 1e6 * (k + 1) as f64).sin())
                        })
                        .collect(),
                )
            })
            .collect(),
        y_range: Some((-3.0, 2.0)),
        vertical_markers: vec![
            VerticalMarker::new(2e-6, "phase A"),
            VerticalMarker::new(2.1e-6, "phase B"),
            VerticalMarker::new(2.2e-6, "phase C"),
            VerticalMarker::new(1.98e-5, "end"),
        ],
        ..LinePlot::default()
    };
    stress.write(dir.join("stress.svg")).unwrap();
}

// ---------------------------------------------------------------- CSV

#[test]
fn csv_round_trip_and_header() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.csv");
    let cols = [Column::new("time", "s"), Column::new("tip", "m"), Column::new("count", "")];
    let rows: Vec<[f64; 3]> = vec![
        [0.0, 1.0 / 3.0, 1.0],
        [1e-3, -1.234_567_890_123_456_7e-7, 2.0],
        [0.1 + 0.2, 1e-300, f64::NAN],
        [12345.678, f64::INFINITY, f64::NEG_INFINITY],
        [1e20, -0.0, 5e-324],
    ];
    let mut w = CsvWriter::create(&path, &cols).unwrap();
    for r in &rows {
        w.write_row(r).unwrap();
    }
    assert_eq!(w.rows(), 5);
    w.finish().unwrap();

    let text = fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time_s,tip_m,count"));
    let back: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|f| if f.is_empty() { f64::NAN } else { f.parse().unwrap() }).collect())
        .collect();
    assert_eq!(back.len(), rows.len());
    for (a, b) in rows.iter().zip(&back) {
        for (x, y) in a.iter().zip(b) {
            assert!(x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()), "{x} vs {y}");
        }
    }
    // 1e-300 in exponent form, not 300 zeros; NaN as an empty field.
    assert!(text.contains("1e-300"));
    assert!(text.lines().nth(3).unwrap().ends_with(','));
}

#[test]
fn csv_rejects_wrong_row_length_and_bad_names() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.csv");
    let mut w = CsvWriter::create(&path, &[Column::new("time", "s"), Column::new("u", "V")]).unwrap();
    w.write_row(&[0.0, 1.0]).unwrap();
    let e = w.write_row(&[1.0, 2.0, 3.0]).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
    assert!(e.to_string().contains("row 2: 3 values for 2 columns"), "{e}");
    w.finish().unwrap();
    // The bad row left nothing behind.
    assert_eq!(fs::read_to_string(&path).unwrap(), "time_s,u_V\n0,1\n");
    let e = CsvWriter::create(dir.path().join("y.csv"), &[Column::new("a,b", "")]).unwrap_err();
    assert!(e.to_string().contains("a,b"), "{e}");
}

#[test]
fn csv_streams_to_disk_before_finish() {
    // 10 000 rows × ~30 bytes ≫ the 8 KiB buffer: most of it must already be
    // on disk before finish(), i.e. rows are not held in memory.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.csv");
    let mut w = CsvWriter::create(&path, &[Column::new("t", "s"), Column::new("y", "m")]).unwrap();
    for i in 0..10_000 {
        w.write_row(&[i as f64 * 1e-3, (i as f64).sin()]).unwrap();
    }
    let on_disk = fs::metadata(&path).unwrap().len();
    assert!(on_disk > 200_000, "{on_disk} bytes on disk before finish");
    w.finish().unwrap();
}

// ---------------------------------------------------------------- atomic output

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn output_dir_appears_only_on_commit() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("results").join("run1");
    let out = OutputDir::create(&target).unwrap();
    out.write("summary.json", "{}").unwrap();
    fs::write(out.join("tip.csv"), "t_s\n0\n").unwrap();
    assert!(!target.exists(), "visible before commit");
    assert!(out.path().starts_with(fs::canonicalize(root.path()).unwrap().join("results")));
    let done = out.commit().unwrap();
    assert_eq!(done, fs::canonicalize(&target).unwrap());
    assert_eq!(names(&target), [MARKER_FILE, "summary.json", "tip.csv"]);
    assert_eq!(names(&root.path().join("results")), ["run1"], "temporary left behind");
}

#[test]
fn output_dir_dropped_without_commit_leaves_no_trace() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("run1");
    {
        let out = OutputDir::create(&target).unwrap();
        out.write("half.csv", "t_s\n").unwrap();
        assert!(out.path().exists());
    }
    assert!(names(root.path()).is_empty(), "{:?}", names(root.path()));
    // Parent directories made for the run go too (only those it made).
    fs::create_dir(root.path().join("kept")).unwrap();
    drop(OutputDir::create(root.path().join("kept/a/b/run1")).unwrap());
    assert_eq!(names(root.path()), ["kept"]);
    assert!(names(&root.path().join("kept")).is_empty());
}

#[test]
fn output_dir_never_replaces_files_it_did_not_write() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("run1");
    fs::create_dir(&target).unwrap();
    fs::write(target.join("old.csv"), "old").unwrap();
    let e = OutputDir::create(&target).unwrap_err();
    assert!(matches!(e, ReportError::NotOurs { .. }), "{e}");
    assert!(e.to_string().contains(MARKER_FILE), "{e}");
    assert_eq!(names(&target), ["old.csv"]);
    assert_eq!(names(root.path()), ["run1"], "nothing written beside");
}

#[test]
fn output_dir_keeps_an_earlier_result_as_previous() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("run1");
    let previous = root.path().join(format!("run1{PREVIOUS_SUFFIX}"));
    let run = |text: &str| {
        let out = OutputDir::create(&target).unwrap();
        out.write("new.csv", text).unwrap();
        out
    };
    run("first").commit().unwrap();
    // Abandoned attempt: the earlier result stays exactly as it was.
    drop(run("abandoned"));
    assert_eq!(fs::read_to_string(target.join("new.csv")).unwrap(), "first");
    assert_eq!(names(root.path()), ["run1"]);
    // Committed attempts: the last result is kept beside, the one before it deleted.
    run("second").commit().unwrap();
    assert_eq!(fs::read_to_string(target.join("new.csv")).unwrap(), "second");
    assert_eq!(fs::read_to_string(previous.join("new.csv")).unwrap(), "first");
    run("third").commit().unwrap();
    assert_eq!(fs::read_to_string(target.join("new.csv")).unwrap(), "third");
    assert_eq!(fs::read_to_string(previous.join("new.csv")).unwrap(), "second");
    assert_eq!(names(root.path()), ["run1", "run1.previous"]);
    // A file changed after it was written makes the result no longer ours.
    fs::write(target.join("new.csv"), "edited by hand").unwrap();
    let e = OutputDir::create(&target).unwrap_err();
    assert!(e.to_string().contains("changed"), "{e}");
}

#[test]
fn output_dir_refuses_to_replace_a_file() {
    let root = tempfile::tempdir().unwrap();
    let target = root.path().join("run1");
    fs::write(&target, "not a dir").unwrap();
    let e = OutputDir::create(&target).unwrap_err();
    assert!(matches!(e, ReportError::NotADirectory { .. }));
    assert!(e.to_string().contains("run1"), "{e}");
}

#[test]
fn write_atomic_replaces_whole_files() {
    let root = tempfile::tempdir().unwrap();
    let path = root.path().join("summary.json");
    write_atomic(&path, "first").unwrap();
    write_atomic(&path, "second, longer").unwrap();
    assert_eq!(fs::read_to_string(&path).unwrap(), "second, longer");
    assert_eq!(names(root.path()), ["summary.json"]);
    let e = write_atomic(root.path(), "x").unwrap_err();
    assert!(e.to_string().contains("directory"), "{e}");
    let e = write_atomic(root.path().join("missing").join("f"), "x").unwrap_err();
    assert!(e.to_string().contains("parent directory exists"), "{e}");
}

// ---------------------------------------------------------------- tables

#[test]
fn table_alignment_by_hand() {
    let mut t = Table::new(["phase", "Kp", "settling (s)", "note"]);
    t.row(["stop 1", "40", "1.25", "ok"]);
    t.row(["stop 2", "40", "-", "never settled"]);
    t.row(["stop 10", "120", "12.5", "ok"]);
    // Widths: 7, 3, 12, 13. Kp and settling are numeric ("-" is a placeholder)
    // and right-aligned, header included; text columns left-aligned; no trailing spaces.
    let expected = "\
phase     Kp  settling (s)  note
-------  ---  ------------  -------------
stop 1    40          1.25  ok
stop 2    40             -  never settled
stop 10  120          12.5  ok
";
    assert_eq!(t.render(), expected);
    assert_eq!(t.to_string(), expected);
    // An override, a short row padded, a long row kept.
    let mut t = Table::new(["id", "v"]);
    t.align(0, Align::Right).row(["7"]).row(["12", "3", "extra"]);
    assert_eq!(t.render(), "id  v\n--  -  -----\n 7\n12  3  extra\n");
}
