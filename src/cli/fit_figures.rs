//! `avc-tui fit --figures FILE --profile P`: fit a profile's unknowns to
//! published figures by simulating the experiments they come from
//! ([`avc_tui::identify::figures`]), print each figure's residual and, with
//! `--out`, write the profile with the fitted values and their provenance.
//!
//! Only the calibration values change in the written profile (the first
//! mode, ζ₁, the sensor circuit's corner and sensitivity, the base amplitude
//! of every sine excitation, the robot's joint acceleration); every other
//! line is kept. It is read back and must rebuild to the fitted values, and
//! `--out` refuses a file avc-tui did not write (exit 2, nothing written).
//! `--svg` draws every figure's residual ([`super::fit_figures_svg`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use avc_tui::identify::figures::{
    applicable, current_values, default_free, evaluate, fit_figures, markdown_rows, significant, with_unit,
    FigureResult, FigureSet, FiguresOptions, Unknown, Values, MARKDOWN_HEADER,
};
use avc_tui::identify::IdentifyError;
use avc_tui::profile::load::{parse_profile, read_input_text};
use avc_tui::profile::{resolve_profile_path, Profile, ProfileError};
use avc_tui::report::SIGNATURE;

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
        print_values(&start, &[]);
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
            };
            write_fitted(
                args,
                figures_path,
                &text,
                &profile,
                &fit,
                &skipped,
                &taken,
                started.elapsed().as_secs_f64(),
                out,
                (&base_dir, &figs),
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
        "Fitted {} to {} figure(s) of {} on profile \"{}\": {} Nelder–Mead iterations ({}), {} evaluations, {:.1} s",
        names(&fit.free),
        figs.iter().filter(|f| f.weight > 0.0).count(),
        figures_path.display(),
        profile.name,
        fit.iterations,
        if fit.converged {
            "converged: the simplex's costs agree within 1e-12".to_string()
        } else {
            format!("NOT converged: stopped at the cap of {} (--max-iters)", f.max_iters)
        },
        fit.evaluations,
        elapsed
    );
    print_values(
        &fit.values,
        &fit.free.iter().zip(&fit.relative_sigmas).map(|(u, s)| (*u, *s)).collect::<Vec<_>>(),
    );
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
            &profile,
            &fit,
            &skipped,
            &taken,
            elapsed,
            out,
            (&base_dir, &figs),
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
    profile: &Profile,
    fit: &avc_tui::identify::figures::FiguresFit,
    skipped: &[(&avc_tui::identify::figures::Figure, String)],
    taken: &[Unknown],
    elapsed: f64,
    out: &avc_tui::report::OutputFile,
    (base_dir, figs): (&Path, &[&avc_tui::identify::figures::Figure]),
) -> anyhow::Result<()> {
    let f = &args.figures;
    let bad = |e: IdentifyError| anyhow::Error::from(UsageError(e.to_string()));
    // The header gives the figures as the profile written reproduces them:
    // its values are rounded (to 4 or 5 significant digits), so they are
    // evaluated again once read back when that changed any of them.
    let mut results = std::borrow::Cow::Borrowed(&fit.results);
    for _round in 0..2 {
        let written = fitted_text(
            text,
            profile,
            &fit.values,
            &Provenance {
                figures: figures_path,
                profile_path: Path::new(&args.profile),
                free: &fit.free,
                results: &results,
                skipped: &skipped.iter().map(|(f, w)| (f.id.clone(), w.clone())).collect::<Vec<_>>(),
                warnings: &fit.warnings,
                values_from: f.values_from.as_deref(),
                taken,
                evaluations: fit.evaluations,
                elapsed_s: elapsed,
            },
        )?;
        // It replaces the profile: read it back where the profile is (its data
        // files are relative to that directory).
        let profile_path = resolve_profile_path(&args.profile)?;
        let check =
            parse_profile(&written, &profile_path).context("the fitted profile does not load (a bug)")?;
        let back = current_values(&check).map_err(bad)?;
        for (u, v) in &fit.values {
            let b = back.get(u).copied().unwrap_or(f64::NAN);
            anyhow::ensure!(
                (b / v - 1.0).abs() < 1e-4,
                "the fitted profile does not rebuild to the fitted {} ({b} vs {v}): not written",
                u.name()
            );
        }
        let rounded = fit.values.iter().any(|(u, v)| back.get(u) != Some(v));
        if rounded && matches!(results, std::borrow::Cow::Borrowed(_)) {
            results = std::borrow::Cow::Owned(evaluate(&check, base_dir, figs, &back).map_err(bad)?);
            continue;
        }
        out.write(&written).map_err(output_error)?;
        outln!("wrote {}", super::shown(out.path()));
        return Ok(());
    }
    unreachable!("the second round writes")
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

fn print_values(values: &Values, sigmas: &[(Unknown, f64)]) {
    for (u, v) in values {
        let s = match sigmas.iter().find(|(w, _)| w == u) {
            Some((_, s)) if s.is_finite() => format!("  fitted, ± {} %", significant(100.0 * s, 2)),
            Some(_) => "  fitted (no uncertainty: not more weighted figures than free unknowns)".into(),
            None if sigmas.is_empty() => String::new(),
            None => "  fixed".into(),
        };
        // Printing to stdout can only fail on a closed pipe; the caller's
        // next outln! reports it.
        let _ = super::print_out(&format!("  {:<26} {}{s}\n", u.name(), significant(*v, 5)));
    }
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

struct Provenance<'a> {
    figures: &'a Path,
    profile_path: &'a Path,
    free: &'a [Unknown],
    results: &'a [FigureResult],
    skipped: &'a [(String, String)],
    warnings: &'a [String],
    values_from: Option<&'a str>,
    taken: &'a [Unknown],
    evaluations: usize,
    elapsed_s: f64,
}

const BEGIN: &str = "# ── calibration fitted to published figures";
const END: &str = "# ── end of the fitted calibration ";

/// The value of `key = …` on a line, replaced; the trailing comment kept.
fn replace_value(line: &str, key: &str, value: &str) -> Option<String> {
    let t = line.trim_start();
    let rest = t.strip_prefix(key)?.trim_start().strip_prefix('=')?;
    let comment = rest.find('#').map(|i| &rest[i..]);
    let indent = &line[..line.len() - t.len()];
    Some(match comment {
        Some(c) => format!("{indent}{key} = {value}   {c}"),
        None => format!("{indent}{key} = {value}"),
    })
}

/// `amplitude_m = X` inside an inline excitation table of a sine or stepped sine.
fn replace_inline_amplitude(line: &str, value: &str) -> Option<String> {
    let t = line.trim_start();
    if !t.starts_with("excitation") || t.contains("constant_acceleration_m_s2") {
        return None;
    }
    if !(t.contains("\"sine\"") || t.contains("\"stepped_sine\"")) {
        return None;
    }
    let i = line.find("amplitude_m")?;
    let after = &line[i + "amplitude_m".len()..];
    let eq = after.find('=')?;
    let num_start = i + "amplitude_m".len() + eq + 1;
    let tail = &line[num_start..];
    let end = tail.find([',', '}']).unwrap_or(tail.len());
    let suffix = &tail[end..];
    let sep = if suffix.starts_with('}') { " " } else { "" };
    Some(format!("{} {value}{sep}{suffix}", &line[..num_start]))
}

/// The line with `u`'s value rewritten, when it is the line that holds it.
fn rewrite_line(l: &str, table: &str, u: Unknown, v: f64, profile: &Profile) -> Option<String> {
    let s = significant(v, 5);
    let key = |tbl: &str, key: &str| if table == tbl { replace_value(l, key, &s) } else { None };
    match u {
        Unknown::FirstMode => key("[calibration]", "first_mode_hz"),
        Unknown::Sensitivity => key("[sensor_circuit]", "volts_per_tip_metre"),
        Unknown::Corner => key("[sensor_circuit]", "corner_hz"),
        Unknown::JointAcceleration => key("[robot]", "joint_acceleration_deg_s2"),
        Unknown::Zeta1 => (table == "[link]" && l.trim_start().starts_with("damping_ratios")).then(|| {
            let rest = profile.link.damping_ratios.iter().skip(1).map(|z| format!("{z}"));
            let all = std::iter::once(s.clone()).chain(rest).collect::<Vec<_>>().join(", ");
            format!("damping_ratios = [{all}]   # ζ1: see the calibration at the top")
        }),
        Unknown::BaseAmplitude => {
            if table == "[[experiment]]" {
                replace_inline_amplitude(l, &s)
            } else {
                None
            }
        }
    }
}

/// The profile's text with the fitted values in place and a provenance block
/// at the top (an earlier one replaced).
fn fitted_text(
    original: &str,
    profile: &Profile,
    values: &Values,
    p: &Provenance<'_>,
) -> anyhow::Result<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut in_block = false;
    for l in original.lines() {
        if l.starts_with(BEGIN) {
            in_block = true;
            continue;
        }
        if in_block {
            if l.starts_with(END) {
                in_block = false;
            }
            continue;
        }
        if l.starts_with(SIGNATURE) {
            continue;
        }
        lines.push(l.to_string());
    }
    // Drop [calibration.damping] (ζ₁ is now given directly) with the comment block above it.
    if values.contains_key(&Unknown::Zeta1) {
        if let Some(i) = lines.iter().position(|l| l.trim() == "[calibration.damping]") {
            let mut from = i;
            while from > 0 && lines[from - 1].trim_start().starts_with('#') {
                from -= 1;
            }
            let mut to = i + 1;
            while to < lines.len() && !lines[to].trim_start().starts_with('[') {
                to += 1;
            }
            // Keep the comment block that introduces the next table.
            let mut keep_from = to;
            while keep_from > i + 1 && lines[keep_from - 1].trim_start().starts_with('#') {
                keep_from -= 1;
            }
            let tail: Vec<String> = lines[keep_from..to].to_vec();
            lines.splice(from..to, tail);
        }
    }
    let mut table = String::new();
    let mut done: Vec<Unknown> = Vec::new();
    for l in lines.iter_mut() {
        let t = l.trim_start();
        if t.starts_with('[') {
            table = t.split('#').next().unwrap_or("").trim().to_string();
            continue;
        }
        for (&u, &v) in values {
            if let Some(new) = rewrite_line(l, &table, u, v, profile) {
                *l = new;
                done.push(u);
            }
        }
    }
    for u in values.keys() {
        anyhow::ensure!(done.contains(u), "the profile has no line for {} to rewrite: not written", u.name());
    }
    let command: Vec<String> =
        std::iter::once("avc-tui".to_string()).chain(std::env::args().skip(1)).collect();
    let mut head = format!(
        "{SIGNATURE} {}: calibration fitted to published figures (avc-tui fit --figures), {}\n",
        env!("CARGO_PKG_VERSION"),
        utc_now()
    );
    head.push_str(&format!("{BEGIN} ─────────────────────────────\n"));
    head.push_str(&format!("# command: {}\n", command.join(" ")));
    head.push_str(&format!(
        "# from profile {} and the figures of {}\n",
        avc_tui::profile::builtin::label(p.profile_path),
        p.figures.display()
    ));
    if p.free.is_empty() {
        head.push_str("# fitted: nothing here (the values are another profile's fit or kept); the figures evaluated at them\n");
    } else {
        head.push_str(&format!(
            "# fitted: {} (Nelder–Mead on Σ w (sim/paper − 1)², {} evaluations, {:.0} s)\n",
            names(p.free),
            p.evaluations,
            p.elapsed_s
        ));
    }
    for (u, v) in values {
        let how = if p.free.contains(u) {
            "fitted".to_string()
        } else if let (Some(o), true) = (p.values_from, p.taken.contains(u)) {
            format!("from profile {o}")
        } else {
            "kept".to_string()
        };
        head.push_str(&format!("#   {:<26} {:<12} {how}\n", u.name(), significant(*v, 5)));
    }
    head.push_str("# figure, Kp: paper → simulated with the values as written (residual, weight):\n");
    for r in p.results {
        head.push_str(&format!(
            "#   {}, Kp {}: {} → {} ({:+.2} %, {})\n",
            r.id,
            r.kp,
            with_unit(r.published, &r.unit),
            with_unit(r.simulated, &r.unit),
            100.0 * r.residual,
            if r.weight > 0.0 { format!("w {}", significant(r.weight, 3)) } else { "not fitted".into() }
        ));
    }
    let other_bench = |why: &str| why.starts_with("a shaker figure") || why.starts_with("a robot figure");
    for (id, why) in p.skipped.iter().filter(|(_, why)| !other_bench(why)) {
        head.push_str(&format!("#   not used: {id} ({why})\n"));
    }
    let others = p.skipped.iter().filter(|(_, why)| other_bench(why)).count();
    if others > 0 {
        head.push_str(&format!("#   not used: {others} figure(s) of the other bench\n"));
    }
    for w in p.warnings {
        head.push_str(&format!("# warning: {w}\n"));
    }
    head.push_str(&format!("{END}───────────────────────────────────────\n"));
    let mut body = lines.join("\n");
    body.push('\n');
    Ok(format!("{head}{body}"))
}
