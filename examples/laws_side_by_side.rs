//! P and the observer law side by side on bench_shaker's twin: the settling
//! time against Kp (mean and range over the stop phases) and the decrease of
//! the steady vibration against Kp, both laws in each panel, on the paper's
//! chain (docs/control-laws.md has the same figures as tables).
//!
//! ```sh
//! cargo run --release --example laws_side_by_side -- OUT.svg
//! ```
//!
//! OUT.svg must not exist yet: the example writes a new file only.

use anyhow::{bail, Context};
use avc_tui::headless::{run_plan, HeadlessOptions, ResultRow};
use avc_tui::profile::{load_profile, resolve_profile_path, ControlLaw};
use avc_tui::report::svg::{Figure, LinePlot, MarkerShape, Series, Style, HEIGHT, OKABE_ITO};

fn rows(law: ControlLaw) -> anyhow::Result<Vec<ResultRow>> {
    let mut p = load_profile("bench_shaker")?;
    p.controller.law = law;
    let out = tempfile::tempdir()?;
    let options = HeadlessOptions { out_dir: out.path().join("run"), jobs: 2, progress: false };
    Ok(run_plan(&p, &resolve_profile_path("bench_shaker")?, &options)?.results)
}

fn main() -> anyhow::Result<()> {
    let Some(path) = std::env::args().nth(1) else { bail!("give the SVG file to write: OUT.svg") };
    if std::path::Path::new(&path).exists() {
        bail!("{path} exists: give a new file (this example never overwrites one)");
    }
    let mut settling = LinePlot::new(
        "bench_shaker: settling time against Kp, P and the observer law",
        "",
        "settling time (s)",
    );
    let mut decrease = LinePlot::new(
        "decrease of the steady |tip − base| against Kp",
        "Kp (actuator V per sensor V), log scale",
        "decrease (%)",
    );
    // The observer's markers hollow diamonds over P's circles: where it fell
    // back to P the two series coincide and both still show.
    for (k, (law, name)) in [(ControlLaw::P, "P"), (ControlLaw::Observer, "observer")].into_iter().enumerate()
    {
        let rows = rows(law).with_context(|| format!("running the plan with {name}"))?;
        let colour = OKABE_ITO[k];
        let look = |s: Series| match law {
            ControlLaw::P => s.with_colour(colour),
            ControlLaw::Observer => s.with_colour(colour).with_marker(MarkerShape::Diamond).hollow(),
        };
        let (mut points, mut bars) = (Vec::new(), Vec::new());
        for r in rows.iter().filter(|r| r.experiment == "settling" && r.kp > 0.0) {
            if let (Some(t), Some(s)) = (r.settling_time_s, &r.settling_spread_s) {
                points.push((r.kp, t));
                bars.push((s.min, s.max));
            }
        }
        settling.series.push(look(
            Series::new(format!("{name}: mean and range"), points, Style::LineMarkers).with_error_bars(bars),
        ));
        let d = rows
            .iter()
            .filter(|r| r.experiment == "decrease" && r.kp > 0.0)
            .filter_map(|r| r.percent_decrease.map(|d| (r.kp, d)))
            .collect();
        let fell_back = rows.iter().any(|r| r.experiment == "decrease" && r.fell_back_phases.is_some());
        let label = if fell_back { format!("{name} (fell back to P)") } else { name.into() };
        decrease.series.push(look(Series::new(label, d, Style::LineMarkers)));
    }
    settling.x_log = true;
    decrease.x_log = true;
    settling.x_label = "Kp (actuator V per sensor V), log scale".into();
    let figure = Figure::new("bench_shaker: P and the observer law")
        .with_panel(settling, HEIGHT)
        .with_panel(decrease, HEIGHT);
    figure.write(&path).with_context(|| format!("writing {path}"))?;
    println!("wrote {path}");
    Ok(())
}
