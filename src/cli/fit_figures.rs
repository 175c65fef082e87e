//! `avc-tui fit --figures FILE --profile P`: fit a profile's unknowns to
//! published figures by simulating the experiments they come from
//! ([`avc_tui::identify::figures`]), print each figure's residual and, with
//! `--out`, write the profile with the fitted values and their provenance.
//!
//! Only the calibration values change in the written profile (the first
//! mode, ζ₁, the sensor circuit's corner and sensitivity, the base amplitude
//! of every sine excitation, the robot's joint acceleration), through
//! [`avc_tui::identify::profile_edit`]; every other line is kept byte for
//! byte. It is read back and must rebuild to the fitted values, and
//! `--out` refuses a file avc-tui did not write (exit 2, nothing written).
//! `--svg` draws every figure's residual ([`super::fit_figures_svg`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use avc_tui::identify::figures::{
    applicable, current_values, default_free, evaluate, fit_figures, markdown_rows, significant, with_unit,
    FigureResult, FigureSet, FiguresFit, FiguresOptions, Unknown, Values, MARKDOWN_HEADER,
};
use avc_tui::identify::profile_edit::{
    convergence_line, edit_profile, figures_fit_values, figures_provenance, restart_line, sigma_text,
    FiguresProvenance,
};
use avc_tui::identify::IdentifyError;
use avc_tui::profile::load::{parse_profile, read_input_text};
use avc_tui::profile::{resolve_profile_path, Profile, ProfileError};

use super::fit_cmd::{output_error, utc_now, FitArgs};
use super::fit_figures_svg;
use super::UsageError;

#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// Fit to a file of published figures (profiles/data/paper_figures.toml)
    /// instead of recordings, by simulating the experiments they come from.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["recordings", "decays"])]
    pub figures: Option<PathBuf>,
    /// With --figures: the unknowns to fit, comma-separated (default: those
    /// the weighted figures bear on): first_mode_hz, zeta1, base_amplitude_m,
    /// volts_per_tip_metre, corner_hz, joint_acceleration_deg_s2; `none` to
    /// fit nothing (with --values-from: copy those values, with provenance).
    #[arg(long, value_name = "LIST", requires = "figures", value_delimiter = ',')]
    pub free: Option<Vec<String>>,
    /// With --figures: take the starting (and, for unknowns not fitted,
    /// final) values from this profile instead of --profile's own.
    #[arg(long, value_name = "PROFILE", requires = "figures")]
    pub values_from: Option<String>,
    /// With --values-from: take only these unknowns from it (comma-separated).
    #[arg(long, value_name = "LIST", requires = "values_from", value_delimiter = ',')]
    pub take: Option<Vec<String>>,
    /// With --figures: start the fit of an unknown here (NAME=VALUE, repeatable).
    #[arg(long = "start", value_name = "NAME=VALUE", requires = "figures")]
    pub starts: Vec<String>,
    /// With --figures: only evaluate the figures at the profile's values.
    #[arg(long, requires = "figures", conflicts_with = "out")]
    pub no_fit: bool,
    /// With --figures: also print the residuals as markdown table rows.
    #[arg(long, requires = "figures")]
    pub markdown: bool,
    /// With --figures: Nelder–Mead iterations at most.
    #[arg(long, value_name = "N", default_value_t = 100, requires = "figures",
          value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub max_iters: u64,
}

fn load(name: &str) -> anyhow::Result<(Profile, String, PathBuf)> {
    let path = resolve_profile_path(name)?;
    let text = read_input_text(&path).map_err(|error| ProfileError::Io { path: path.clone(), error })?;
    let profile = parse_profile(&text, &path)?;
    Ok((profile, text, path))
}

pub fn run(args: &FitArgs, figures_path: &Path) -> anyhow::Result<()> {
    let f = &args.figures;
    let bad = |e: IdentifyError| anyhow::Error::from(UsageError(e.to_string()));
    super::fit_cmd::check_input(figures_path)?;
    let set = FigureSet::from_file(figures_path).map_err(bad)?;
    let (profile, text, profile_path) = load(&args.profile)?;
    let (out_file, svg_file) = super::fit_cmd::check_fit_outputs(args)?;
    let own = current_values(&profile).map_err(bad)?;
    let mut start = own.clone();
    let mut taken: Vec<Unknown> = Vec::new();
    if let Some(other) = &f.values_from {
        let (p, _, _) = load(other)?;
        let take: Vec<Unknown> = match &f.take {
            Some(names) => {
                names.iter().map(|n| unknown(n, "--take", &own, &profile)).collect::<Result<Vec<_>, _>>()?
            }
            None => own.keys().copied().collect(),
        };
        for (u, v) in current_values(&p).map_err(bad)? {
            if take.contains(&u) {
                start.insert(u, v);
                taken.push(u);
            }
        }
    }
    for s in &f.starts {
        let (name, value) =
            s.split_once('=').ok_or_else(|| UsageError(format!("--start {s}: write NAME=VALUE")))?;
        let u = unknown(name, "--start", &own, &profile)?;
        match value.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => {
                start.insert(u, v);
                // The provenance says where each value came from: this one is --start's.
                taken.retain(|t| *t != u);
            }
            _ => return Err(UsageError(format!("--start {s}: `{value}` must be a finite number > 0")).into()),
        }
    }
    check_values(&profile, &start)?;
    let (figs, skipped) = applicable(&profile, &set);
    let fit_nothing = f.free.as_ref().is_some_and(|n| n.iter().any(|n| n.trim() == "none"));
    if fit_nothing && f.free.as_ref().is_some_and(|n| n.len() > 1) {
        return Err(UsageError(format!(
            "--free {}: `none` fits nothing and stands alone; give `none` or a list of unknowns",
            f.free.as_deref().unwrap_or_default().join(",")
        ))
        .into());
    }
    if figs.is_empty() && !fit_nothing {
        return Err(UsageError(format!(
            "{}: no figure applies to profile \"{}\" ({})",
            figures_path.display(),
            profile.name,
            skipped.iter().map(|(f, why)| format!("{}: {why}", f.id)).collect::<Vec<_>>().join("; ")
        ))
        .into());
    }
    let free = match &f.free {
        Some(names) => {
            let mut free = Vec::new();
            for n in names.iter().filter(|n| n.trim() != "none") {
                free.push(unknown(n, "--free", &own, &profile)?);
            }
            free
        }
        None => default_free(&profile, &figs, &own),
    };
    let base_dir = profile_path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let started = Instant::now();
    if f.no_fit || fit_nothing {
        let results = evaluate(&profile, &base_dir, &figs, &start)?;
        outln!(
            "Figures of {} on profile \"{}\" at its values ({:.1} s):",
            figures_path.display(),
            profile.name,
            started.elapsed().as_secs_f64()
        );
        print_values(&start);
        print_results(&results, f.markdown, &profile.name)?;
        print_skipped(&skipped)?;
        let svg = match &svg_file {
            Some(path) => Some((path, fit_figures_svg::chart(&profile.name, figures_path, &results, &[])?)),
            None => None,
        };
        if let Some(out) = &out_file {
            let fit = avc_tui::identify::figures::FiguresFit {
                values: start.clone(),
                free: Vec::new(),
                objective: f64::NAN,
                results,
                relative_sigmas: Vec::new(),
                warnings: Vec::new(),
                iterations: 0,
                converged: true,
                evaluations: 1,
                simplex_size: 0.0,
                sigmas_per_percent: Vec::new(),
                residual_scale: f64::NAN,
                restart: None,
            };
            write_fitted(
                args,
                figures_path,
                &text,
                &fit,
                &skipped,
                &taken,
                started.elapsed().as_secs_f64(),
                out,
                (&base_dir, &figs, &own),
            )?;
        }
        if let Some((path, svg)) = svg {
            fit_figures_svg::write(path, svg)?;
        }
        return Ok(());
    }
    let fit = fit_figures(
        &profile,
        &base_dir,
        &figs,
        &FiguresOptions { free: free.clone(), start: start.clone(), max_iters: f.max_iters },
    )?;
    let elapsed = started.elapsed().as_secs_f64();
    outln!(
        "Fitted {} to {} figure(s) of {} on profile \"{}\": {} evaluations, {:.1} s",
        names(&fit.free),
        figs.iter().filter(|f| f.weight > 0.0).count(),
        figures_path.display(),
        profile.name,
        fit.evaluations,
        elapsed
    );
    outln!("  {}", convergence_line(&fit));
    if let Some(r) = &fit.restart {
        outln!("  {}", restart_line(r));
    }
    print_fitted(&fit)?;
    outln!("  objective Σ w (sim/paper − 1)² = {:.3e}", fit.objective);
    print_results(&fit.results, f.markdown, &profile.name)?;
    print_skipped(&skipped)?;
    for w in &fit.warnings {
        errln!("warning: {w}");
    }
    let svg = match &svg_file {
        Some(path) => {
            Some((path, fit_figures_svg::chart(&profile.name, figures_path, &fit.results, &fit.free)?))
        }
        None => None,
    };
    if let Some(out) = &out_file {
        write_fitted(
            args,
            figures_path,
            &text,
            &fit,
            &skipped,
            &taken,
            elapsed,
            out,
            (&base_dir, &figs, &own),
        )?;
    }
    if let Some((path, svg)) = svg {
        fit_figures_svg::write(path, svg)?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn write_fitted(
    args: &FitArgs,
    figures_path: &Path,
    text: &str,
    fit: &avc_tui::identify::figures::FiguresFit,
    skipped: &[(&avc_tui::identify::figures::Figure, String)],
    taken: &[Unknown],
    elapsed: f64,
    out: &avc_tui::report::OutputFile,
    (base_dir, figs, own): (&Path, &[&avc_tui::identify::figures::Figure], &Values),
) -> anyhow::Result<()> {
    let f = &args.figures;
    let bad = |e: IdentifyError| anyhow::Error::from(UsageError(e.to_string()));
    let (values, held) = figures_fit_values(&fit.values, own, &fit.free);
    let edited = edit_profile(text, &values).map_err(|e| anyhow::anyhow!("{}: {e}", args.profile))?;
    // It replaces the profile: read it back where the profile is (its data
    // files are relative to that directory).
    let profile_path = resolve_profile_path(&args.profile)?;
    let check =
        parse_profile(&edited.body, &profile_path).context("the fitted profile does not load (a bug)")?;
    let back = current_values(&check).map_err(bad)?;
    for (u, v) in &held {
        let b = back.get(u).copied().unwrap_or(f64::NAN);
        anyhow::ensure!(
            (b / v - 1.0).abs() < 1e-9,
            "the fitted profile does not rebuild to the fitted {} ({b} vs {v}): not written",
            u.name()
        );
    }
    // The header gives the figures as the profile written reproduces them:
    // its values are rounded (to 5 significant digits), so they are
    // evaluated again when that changed any of them.
    let results = if held.iter().any(|(u, v)| fit.values.get(u) != Some(v)) {
        evaluate(&check, base_dir, figs, &back).map_err(bad)?
    } else {
        fit.results.clone()
    };
    let skipped: Vec<(String, String)> = skipped.iter().map(|(f, w)| (f.id.clone(), w.clone())).collect();
    let command: Vec<String> =
        std::iter::once("avc-tui".to_string()).chain(std::env::args().skip(1)).collect();
    let header = figures_provenance(
        &FiguresProvenance {
            signature_tail: &format!(
                "{}: calibration fitted to published figures (avc-tui fit --figures), {}",
                env!("CARGO_PKG_VERSION"),
                utc_now()
            ),
            command: &command.join(" "),
            from_profile: &avc_tui::profile::builtin::label(Path::new(&args.profile)),
            figures: figures_path,
            fit,
            held: &held,
            results: &results,
            skipped: &skipped,
            values_from: f.values_from.as_deref(),
            taken,
            elapsed_s: elapsed,
        },
        &edited.written,
    );
    out.write(edited.with_header(&header)).map_err(output_error)?;
    outln!("wrote {}", super::shown(out.path()));
    Ok(())
}

/// The starting values (`--start`, `--values-from`) put into the profile
/// must pass its own range checks (ζ₁ below 1, a first mode in 0.1–1000 Hz
/// …): refused here (exit 2) rather than by a simulation that cannot run.
fn check_values(profile: &Profile, values: &Values) -> anyhow::Result<()> {
    let problems = avc_tui::profile::validate::validate(&avc_tui::identify::figures::apply(profile, values));
    if problems.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = problems.iter().map(|p| format!("  {p}")).collect();
    Err(UsageError(format!(
        "the starting values (--start, --values-from) put into profile \"{}\" are out of range:\n{}",
        profile.name,
        list.join("\n")
    ))
    .into())
}

/// An unknown named on the command line, which the profile must have.
fn unknown(name: &str, flag: &str, own: &Values, profile: &Profile) -> Result<Unknown, UsageError> {
    let u = Unknown::from_name(name.trim()).ok_or_else(|| {
        UsageError(format!(
            "{flag} {name}: not an unknown (allowed: first_mode_hz, zeta1, base_amplitude_m, \
             volts_per_tip_metre, corner_hz, joint_acceleration_deg_s2)"
        ))
    })?;
    if !own.contains_key(&u) {
        return Err(UsageError(format!("{flag} {name}: profile \"{}\" has no such value", profile.name)));
    }
    Ok(u)
}

fn names(free: &[Unknown]) -> String {
    free.iter().map(|u| u.name()).collect::<Vec<_>>().join(", ")
}

/// The values at which the figures were evaluated, as given.
fn print_values(values: &Values) {
    for (u, v) in values {
        // Printing to stdout can only fail on a closed pipe; the caller's
        // next outln! reports it.
        let _ = super::print_out(&format!("  {:<26} {}\n", u.name(), significant(*v, 5)));
    }
}

/// The fitted values, each free one with its standard error, the others fixed.
fn print_fitted(fit: &FiguresFit) -> anyhow::Result<()> {
    for (u, v) in &fit.values {
        let how = match fit.free.iter().position(|w| w == u) {
            Some(k) => format!("fitted, {}", sigma_text(fit, k)),
            None => "fixed".into(),
        };
        outln!("  {:<26} {}  {how}", u.name(), significant(*v, 5));
    }
    Ok(())
}

fn print_results(results: &[FigureResult], markdown: bool, profile: &str) -> anyhow::Result<()> {
    outln!(
        "  {:<30} {:>6} {:>12} {:>12} {:>9} {:>7}  how",
        "figure",
        "Kp",
        "paper",
        "simulated",
        "residual",
        "weight"
    );
    for r in results {
        outln!(
            "  {:<30} {:>6} {:>12} {:>12} {:>+8.2} % {:>7}  {}",
            r.id,
            r.kp,
            with_unit(r.published, &r.unit),
            with_unit(r.simulated, &r.unit),
            100.0 * r.residual,
            significant(r.weight, 3),
            r.note
        );
    }
    if markdown {
        outln!();
        out!("{MARKDOWN_HEADER}");
        out!("{}", markdown_rows(profile, results));
    }
    Ok(())
}

fn print_skipped(skipped: &[(&avc_tui::identify::figures::Figure, String)]) -> anyhow::Result<()> {
    for (f, why) in skipped {
        outln!("  not used: {} ({why})", f.id);
    }
    Ok(())
}
