//! `avc-tui fit --figures FILE --profile P --svg PLOT`: one chart of every
//! figure of FILE that applies to P, the simulated value against the paper's
//! as the relative residual in % (the paper at 0), fitted-to figures as
//! filled circles and predictions (weight 0) as hollow diamonds, each row
//! naming the figure, its Kp and both values in the figure's unit.
//!
//! Like the recordings fit's `--svg`, it refuses (before any simulation) a
//! file that is not an avc-tui fit plot, and is written atomically.

use std::path::Path;

use avc_tui::identify::figures::{with_unit, FigureResult, Unknown};
use avc_tui::report::{DotChart, DotGroup, DotRow, MarkerShape, OKABE_ITO};

use super::fit_cmd::SVG_MARK;
use super::UsageError;

/// The chart's SVG document, marked as an avc-tui fit plot.
pub(super) fn chart(
    profile: &str,
    figures: &Path,
    results: &[FigureResult],
    free: &[Unknown],
) -> anyhow::Result<String> {
    if results.is_empty() {
        return Err(UsageError(format!(
            "--svg: no figure of {} applies to profile \"{profile}\": nothing to draw",
            figures.display()
        ))
        .into());
    }
    let fitted = DotGroup {
        name: "fitted to (weight > 0)".into(),
        marker: MarkerShape::Circle,
        hollow: false,
        colour: OKABE_ITO[0],
    };
    let predicted = DotGroup {
        name: "prediction (weight 0, not fitted to)".into(),
        marker: MarkerShape::Diamond,
        hollow: true,
        colour: OKABE_ITO[1],
    };
    // Only the groups that have a row get a legend entry.
    let mut groups: Vec<DotGroup> = Vec::new();
    let rows = results
        .iter()
        .map(|r| DotRow {
            label: format!("{}, Kp {}", r.id, r.kp),
            value: 100.0 * r.residual,
            note: format!(
                "{} → {} ({:+.1} %)",
                with_unit(r.published, &r.unit),
                with_unit(r.simulated, &r.unit),
                100.0 * r.residual
            ),
            group: group_index(if r.weight > 0.0 { &fitted } else { &predicted }, &mut groups),
        })
        .collect();
    let how = if free.is_empty() {
        "at the profile's values (nothing fitted)".to_string()
    } else {
        format!("fitted: {}", free.iter().map(|u| u.name()).collect::<Vec<_>>().join(", "))
    };
    let chart = DotChart {
        title: format!("Profile \"{profile}\": simulated against the published figures"),
        subtitle: format!("figures of {}; {how}", figures.display()),
        x_label: "residual, simulated / paper − 1 (%)".into(),
        label_header: "figure, Kp".into(),
        note_header: "paper → simulated (figure's unit)".into(),
        zero_label: "paper (0 %)".into(),
        groups,
        rows,
    };
    chart.check()?;
    let svg = chart.to_svg();
    Ok(match svg.split_once('\n') {
        Some((decl, rest)) => format!("{decl}\n{SVG_MARK}\n{rest}"),
        None => svg,
    })
}

/// The index of `g` in `groups`, which it joins when it is not there yet.
fn group_index(g: &DotGroup, groups: &mut Vec<DotGroup>) -> usize {
    match groups.iter().position(|h| h == g) {
        Some(i) => i,
        None => {
            groups.push(g.clone());
            groups.len() - 1
        }
    }
}

/// Writes the chart atomically (the path was checked with `check_svg`).
pub(super) fn write(path: &avc_tui::report::OutputFile, svg: String) -> anyhow::Result<()> {
    path.write(svg).map_err(super::fit_cmd::output_error)?;
    outln!("wrote {}", super::shown(path.path()));
    Ok(())
}
