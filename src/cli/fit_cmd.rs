//! `avc-tui fit`: identify a profile's first mode, ζ₁ and sensor circuit from
//! stepped-sine recordings (paper section 3.2) and write a new profile with
//! the fitted values and their provenance.
//!
//! This file parses the flags, runs the library's stages
//! ([`avc_tui::identify::stages`]), the fit and the profile editor
//! ([`avc_tui::identify::profile_edit`]), and prints what they return.
//!
//! Bad input — an unreadable or malformed recording, a recording that does
//! not match the schedule, no Kp for a recording, an output path that is not
//! a file this program wrote — exits with status 2 before anything is
//! written. The profile is written atomically ([`write_own_file`]) and is
//! first read back and rebuilt, so a profile that would not load is never
//! written.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};

use avc_tui::identify::profile_edit::{edit_profile, recording_fit_values, recording_provenance};
use avc_tui::identify::stages::{self, StageError};
use avc_tui::identify::{
    fit, free_decay, gamma_v, line_fit, model_tip_over_base, stepped_frf, ChirpOptions, Figure, FitOptions,
    FitReport, IdentifyError, LambdaFit, MeasuredFrf, Params, Recording, SensorSignal, StepSchedule,
};
use avc_tui::model::build::build_model;
use avc_tui::profile::load::{parse_profile, read_input_text};
use avc_tui::profile::{resolve_profile_path, ProfileError};
use avc_tui::report::{
    check_distinct, check_not_input, LinePlot, OutputFile, OwnMark, ReportError, Series, Style,
};

use super::UsageError;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SensorArg {
    /// From the profile's chain: rpi → read-difference, others → read-half-difference.
    Auto,
    /// `sensor_true_V` (simulated benches only).
    True,
    /// `sensor0_read_V − sensor1_read_V`.
    ReadDifference,
    /// `(sensor0_read_V − sensor1_read_V)/2`.
    ReadHalfDifference,
}

#[derive(Debug, Args)]
pub struct FitArgs {
    /// Profile of the bench (name in profiles/ or path): the link, patches,
    /// chain and the stepped-sine schedule of its `sweep` experiment.
    #[arg(long, short)]
    pub profile: String,
    /// A stepped-sine recording (the program's CSV format), as PATH or
    /// PATH@KP. Without @KP the gain is read from a `_kp<K>` in the file name
    /// (the headless `<experiment>_kp<K>.csv`). Give one per gain.
    #[arg(long = "recording", value_name = "PATH[@KP]", required_unless_present_any = ["chirps", "figures"])]
    pub recordings: Vec<String>,
    /// A chirp recording (the program's CSV format; a `response` experiment
    /// with a `chirp` excitation, its decay included), as PATH or PATH@KP:
    /// its FRF and coherence per bin join the fit like a stepped sine's.
    #[arg(long = "chirp", value_name = "PATH[@KP]")]
    pub chirps: Vec<String>,
    /// The band of the chirp FRFs, Hz (default: the profile's chirp
    /// experiment's sweep, 10 % of its span in from each end).
    #[arg(long, value_name = "FROM,TO", value_delimiter = ',', num_args = 1..=2, allow_hyphen_values = true)]
    pub chirp_band: Option<Vec<f64>>,
    /// DFT bins averaged per chirp FRF point (the coherence needs at least 2;
    /// more than 1024 would average a 1 mHz record into one point).
    #[arg(long, value_name = "N", default_value_t = 4,
          value_parser = clap::value_parser!(u64).range(2..=1024))]
    pub chirp_bins: u64,
    /// Also fit the λ_RE, λ_IMG weights of Eq 24 to the measured sensor
    /// voltages (after the other constants), and write them to [model].
    #[arg(long)]
    pub lambda: bool,
    /// The profile's sweep experiment whose schedule the recordings follow
    /// (default: the first `sweep` with a `stepped_sine` excitation).
    #[arg(long)]
    pub experiment: Option<String>,
    /// Which columns are the sensor voltage.
    #[arg(long, value_enum, default_value_t = SensorArg::Auto)]
    pub sensor: SensorArg,
    /// The fitted profile to write (a new file, or one avc-tui wrote, which
    /// is kept as FILE.previous: even the --profile itself). Checked before
    /// any work; missing parent directories are made.
    #[arg(long, value_name = "FILE", required_unless_present = "figures")]
    pub out: Option<PathBuf>,
    /// A free-decay recording (excitation, then the base stops; Kp 0): its
    /// logarithmic-decrement ζ is printed beside the fit as a cross-check.
    #[arg(long = "decay", value_name = "PATH")]
    pub decays: Vec<PathBuf>,
    /// The run's summary.json, for the steps an adaptive sweep inserted
    /// after its grid (default: a summary.json beside each recording, if
    /// any; without one their frequencies are measured from the base).
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Also plot measured against fitted |tip/base| as SVG (with --figures:
    /// each figure's simulated value against the paper's, as a residual in %).
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    #[command(flatten)]
    pub figures: super::fit_figures::FiguresArgs,
}

pub(super) const SVG_MARK: &str = "<!-- written by avc-tui: fit -->";

pub fn run(args: &FitArgs) -> anyhow::Result<()> {
    if let Some(figures) = &args.figures.figures {
        return super::fit_figures::run(args, figures);
    }
    let out =
        args.out.as_ref().ok_or_else(|| UsageError("--out FILE is required with --recording".into()))?;
    let profile_path = resolve_profile_path(&args.profile)?;
    let profile_text = read_input_text(&profile_path)
        .map_err(|error| ProfileError::Io { path: profile_path.clone(), error })?;
    let profile = parse_profile(&profile_text, &profile_path)?;
    if let Some(band) = &args.chirp_band {
        stages::chirp_band(band, profile.controller.sample_rate_hz).map_err(stage_error)?;
    }
    check_inputs(args)?;
    let (out_file, svg_file) = check_fit_outputs(args)?;
    let out_file = out_file.expect("--out is given");
    let schedule = if args.recordings.is_empty() {
        StepSchedule::linear(1.0, 1.0, 1, 1.0, 0.0)?
    } else {
        stages::schedule(&profile, args.experiment.as_deref()).map_err(stage_error)?
    };
    let sensor = match args.sensor {
        SensorArg::Auto => SensorSignal::for_chain(profile.chain.kind_name()),
        SensorArg::True => SensorSignal::True,
        SensorArg::ReadDifference => SensorSignal::ReadDifference,
        SensorArg::ReadHalfDifference => SensorSignal::ReadHalfDifference,
    };
    let bad = |e: IdentifyError| anyhow::Error::from(UsageError(e.to_string()));
    let mut frfs: Vec<MeasuredFrf> = Vec::new();
    for spec in &args.recordings {
        let (path, kp) = recording_spec(spec)?;
        let rec = Recording::from_file(&path).map_err(bad)?;
        let (rec, grid, notes) = stages::aligned(rec, &schedule);
        for n in &notes {
            outln!("{n}");
        }
        let (ran, note) = stages::ran_schedule(
            &profile,
            args.experiment.as_deref(),
            args.summary.as_deref(),
            &grid,
            &rec,
            kp,
        )
        .map_err(stage_error)?;
        if let Some(n) = note {
            outln!("{n}");
        }
        // A recording of time, base and tip only is read without its sensor.
        let with_sensor = rec.sensor_v(sensor).is_ok().then_some(sensor);
        if with_sensor.is_none() {
            outln!(
                "{}: no sensor voltage columns (for --sensor {}): its tip/base is fitted, the sensor circuit is not",
                rec.path.display(),
                match sensor {
                    SensorSignal::True => "true: sensor_true_V",
                    _ => "sensor0_read_V, sensor1_read_V",
                }
            );
        }
        frfs.push(stepped_frf(&rec, &ran, kp, with_sensor).map_err(bad)?);
    }
    if !args.chirps.is_empty() {
        let (from_hz, to_hz) =
            stages::chirp_band_of(&profile, args.chirp_band.as_deref()).map_err(stage_error)?;
        let options = ChirpOptions { from_hz, to_hz, bins_per_point: args.chirp_bins as usize };
        for spec in &args.chirps {
            let (path, kp) = recording_spec(spec)?;
            let rec = Recording::from_file(&path).map_err(bad)?;
            let (frf, note) = stages::chirp_stage(&rec, kp, sensor, &options).map_err(stage_error)?;
            outln!("{note}");
            frfs.push(frf);
        }
    }
    let mut decays = Vec::new();
    for path in &args.decays {
        let rec = Recording::from_file(path).map_err(bad)?;
        decays.push((path.clone(), free_decay(&rec, 0.1).map_err(bad)?));
    }
    let base = build_model(&profile)?;
    let dead_zone_v = match (&profile.chain, sensor) {
        (_, SensorSignal::True) => None,
        (avc_tui::profile::Chain::Rpi(c), _) => Some(c.diode_drop_v),
        _ => None,
    };
    let options = FitOptions {
        delay_s: 1.5 / profile.controller.sample_rate_hz,
        initial: Params::of_model(&base),
        dead_zone_v,
    };
    let report = fit(&base, &frfs, &options)?;
    let (report, lambda) = if args.lambda {
        let (r, l) = stages::lambda_stage(&base, report, &frfs, options.delay_s)?;
        (r, Some(l))
    } else {
        (report, None)
    };

    print_report(&report, &frfs)?;
    if let Some(l) = &lambda {
        print_lambda(l)?;
    }
    for (path, d) in &decays {
        outln!(
            "Free decay {}: ζ {:.5} (log decrement over {} cycles), {:.5} ± {:.5} (envelope), f_d {:.4} Hz, from {:.2} s",
            path.display(),
            d.log_decrement_zeta,
            d.cycles,
            d.envelope_zeta,
            d.envelope_zeta_sigma,
            d.damped_hz,
            d.start_s
        );
    }
    for w in &report.warnings {
        errln!("warning: {w}");
    }
    let lambda = lambda.filter(|l| {
        if !l.usable {
            errln!("warning: the Eq 24 weights are not written to the profile (see the warnings above)");
        }
        l.usable
    });
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "fitted".into());
    let edited = edit_profile(&profile_text, &recording_fit_values(&report, &stem, lambda.as_ref()))
        .map_err(|e| anyhow::anyhow!("{}: {e}", profile_path.display()))?;
    let header = recording_provenance(
        &format!("{}: fitted profile (avc-tui fit), {}", env!("CARGO_PKG_VERSION"), utc_now()),
        &std::env::args().collect::<Vec<_>>().join(" "),
        &avc_tui::profile::builtin::label(&profile_path),
        &report,
        &frfs,
        &edited.written,
    );
    let text = edited.with_header(&header);
    // Read it back: what is written must load and give the fitted constants.
    let check = parse_profile(&text, out).context("the fitted profile does not load (a bug)")?;
    let back = Params::of_model(&build_model(&check)?);
    let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-5;
    let p = report.params;
    if let Some(l) = &lambda {
        anyhow::ensure!(
            check.model.lambda_re == Some(l.lambda_re) && check.model.lambda_img == Some(l.lambda_img),
            "the fitted profile does not carry the fitted λ weights (a bug): not written"
        );
    }
    // The values are written as their shortest round-trip text: exact.
    anyhow::ensure!(
        check.link.damping_ratios.first() == Some(&p.zeta1)
            && check.calibration.as_ref().and_then(|c| c.first_mode_hz) == Some(p.first_mode_hz),
        "the fitted profile does not hold the fitted f1 and ζ1 exactly (a bug): not written"
    );
    anyhow::ensure!(
        close(back.first_mode_hz, p.first_mode_hz)
            && close(back.zeta1, p.zeta1)
            && close(back.corner_hz, p.corner_hz)
            && close(back.volts_per_tip_metre, p.volts_per_tip_metre),
        "the fitted profile does not rebuild to the fitted values ({back:?} vs {p:?}): not written"
    );
    if let Some(svg) = &svg_file {
        write_svg(svg, &base, &report, &frfs, options.delay_s)?;
    }
    out_file.write(&text).map_err(output_error)?;
    outln!("wrote {}", super::shown(out));
    if let Some(svg) = &svg_file {
        outln!("wrote {}", super::shown(svg.path()));
    }
    Ok(())
}

/// Every file `fit` will read, checked before the first is read: a FIFO, a
/// device, a missing or oversized file and a bad `@KP` are refused (exit 2)
/// before any work.
fn check_inputs(args: &FitArgs) -> anyhow::Result<()> {
    let mut paths: Vec<PathBuf> = Vec::new();
    for spec in args.recordings.iter().chain(&args.chirps) {
        paths.push(recording_spec(spec)?.0);
    }
    paths.extend(args.decays.iter().cloned());
    paths.extend(args.summary.iter().cloned());
    for p in &paths {
        check_input(p)?;
    }
    Ok(())
}

/// [`avc_tui::profile::load::check_input_file`] as a usage error naming the file.
pub(super) fn check_input(path: &Path) -> Result<(), UsageError> {
    avc_tui::profile::load::check_input_file(path)
        .map(|_| ())
        .map_err(|e| UsageError(format!("{}: cannot read: {e}", path.display())))
}

/// An output that cannot be used is bad input (exit 2); a failure while
/// writing (a full disk) is exit 1.
pub(super) fn output_error(e: ReportError) -> anyhow::Error {
    if e.is_unusable_output() {
        UsageError(e.to_string()).into()
    } else {
        e.into()
    }
}

/// `--out` and `--svg` checked before any work ([`OutputFile::check`]),
/// distinct from each other and from every file in `inputs`.
pub(super) fn check_outputs(
    out: Option<&Path>,
    svg: Option<&Path>,
    inputs: &[(&str, &Path)],
) -> anyhow::Result<(Option<OutputFile>, Option<OutputFile>)> {
    for (flag, path) in [("--out", out), ("--svg", svg)] {
        if let Some(path) = path {
            check_not_input(flag, path, inputs).map_err(output_error)?;
        }
    }
    let out = out
        .map(|p| OutputFile::check("--out", p, OwnMark::Signature, true))
        .transpose()
        .map_err(output_error)?;
    let svg = svg
        .map(|p| OutputFile::check("--svg", p, OwnMark::Contains(SVG_MARK), false))
        .transpose()
        .map_err(output_error)?;
    let all: Vec<&OutputFile> = out.iter().chain(svg.iter()).collect();
    check_distinct(&all).map_err(output_error)?;
    Ok((out, svg))
}

/// The files `fit` reads besides the profile, with the flag naming each.
fn input_files(args: &FitArgs) -> anyhow::Result<Vec<(&'static str, PathBuf)>> {
    let mut files = Vec::new();
    for spec in &args.recordings {
        files.push(("--recording", recording_spec(spec)?.0));
    }
    for spec in &args.chirps {
        files.push(("--chirp", recording_spec(spec)?.0));
    }
    files.extend(args.decays.iter().map(|p| ("--decay", p.clone())));
    files.extend(args.summary.iter().map(|p| ("--summary", p.clone())));
    files.extend(args.figures.figures.iter().map(|p| ("--figures", p.clone())));
    Ok(files)
}

/// [`check_outputs`] for `args` (every input file of `fit` in `inputs`).
pub(super) fn check_fit_outputs(args: &FitArgs) -> anyhow::Result<(Option<OutputFile>, Option<OutputFile>)> {
    let files = input_files(args)?;
    let inputs: Vec<(&str, &Path)> = files.iter().map(|(f, p)| (*f, p.as_path())).collect();
    check_outputs(args.out.as_deref(), args.svg.as_deref(), &inputs)
}

fn print_lambda(l: &LambdaFit) -> anyhow::Result<()> {
    outln!(
        "Eq 24 weights (sensor voltage over {} case(s)): λ_RE {:.4} ± {:.4}, λ_IMG {:.4} ± {:.4} (correlation {:+.2}; the paper: 1.1, 0.8)",
        l.cases.len(),
        l.lambda_re,
        l.lambda_re_sigma,
        l.lambda_img,
        l.lambda_img_sigma,
        l.correlation
    );
    for c in &l.cases {
        outln!(
            "  Kp {:>8}: rms ln|v/base| residual {:.4} (λ = 1: {:.4}) over {} points",
            c.kp,
            c.rms_log_residual,
            c.rms_log_residual_unweighted,
            c.points
        );
    }
    Ok(())
}

/// A stage's refusal is bad input (exit 2), as the stage's own words.
fn stage_error(e: StageError) -> anyhow::Error {
    UsageError(e.to_string()).into()
}

/// `PATH@KP`, or `PATH` with `_kp<K>` in its file stem.
fn recording_spec(spec: &str) -> anyhow::Result<(PathBuf, f64)> {
    let (path, kp) = match spec.rsplit_once('@') {
        Some((p, k)) => (PathBuf::from(p), Some(k.to_string())),
        None => {
            let path = PathBuf::from(spec);
            let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let kp = stem.rsplit_once("_kp").map(|(_, k)| k.to_string());
            (path, kp)
        }
    };
    let kp = kp.ok_or_else(|| {
        UsageError(format!("--recording {spec}: no gain: write {spec}@KP, or name the file …_kp<K>.csv"))
    })?;
    let kp_max = avc_tui::profile::validate::KP_MAX;
    match kp.parse::<f64>() {
        Ok(k) if (0.0..=kp_max).contains(&k) => Ok((path, k)),
        _ => Err(UsageError(format!(
            "--recording {}: Kp `{}` must be a number from 0 to {kp_max:e} V/V (the largest gain a profile takes)",
            super::shown(Path::new(spec)),
            super::shown(Path::new(&kp))
        ))
        .into()),
    }
}

fn print_report(r: &FitReport, frfs: &[MeasuredFrf]) -> anyhow::Result<()> {
    let p = &r.params;
    let f = &r.frf;
    let flags = |figure: &Figure| -> anyhow::Result<()> {
        for flag in r.flags.iter().filter(|g| &g.figure == figure) {
            outln!("      warning: {}", flag.text);
        }
        Ok(())
    };
    outln!(
        "Identified (weighted least squares on the complex tip/base FRF over {} case(s), {} residuals; \
         Levenberg–Marquardt, {} evaluations, {})",
        f.cases.len(),
        f.residuals,
        f.evaluations,
        if f.converged { "converged" } else { "NOT converged" }
    );
    // A value with its standard error, to the error's second significant digit.
    let pm = |value: f64, sigma: f64, digits: usize| {
        if sigma.is_finite() && sigma > 0.0 {
            let d = ((1.0 - sigma.log10().floor()) as usize).clamp(digits, 9);
            format!("{value:.d$} ± {sigma:.d$}")
        } else {
            format!("{value:.digits$} (no standard error: the Jacobian is singular)")
        }
    };
    outln!(
        "  first mode        {} Hz   (half-power, Eq 25: {:.4} Hz)",
        pm(p.first_mode_hz, r.first_mode_sigma_hz, 4),
        r.eq25_first_mode_hz
    );
    flags(&Figure::FirstMode)?;
    outln!(
        "  ζ1                {}   (half-power, Eq 25: {:.5}; correlation with f1 {:+.2})",
        pm(p.zeta1, r.zeta1_sigma, 5),
        r.eq25_zeta1,
        f.correlation_f1_zeta1
    );
    flags(&Figure::Zeta1)?;
    outln!("  participation Γ1  {} × the model's", pm(f.participation, f.participation_sigma, 4));
    outln!(
        "  residual          {:.2}× the points' standard errors (√ of SSR/(m − n) = {:.3})",
        f.chi2_reduced.sqrt(),
        f.chi2_reduced
    );
    if r.circuit.points == 0 {
        outln!("  sensor corner     {:.4} Hz (the profile's: no sensor voltage recorded)", p.corner_hz);
        outln!("  sensitivity       {:.1} V/m (the profile's)", p.volts_per_tip_metre);
        flags(&Figure::Sensitivity)?;
    } else {
        outln!("  sensor corner     {:.4} Hz ± {:.4}", p.corner_hz, r.circuit.corner_sigma_hz);
        outln!(
        "  sensitivity       {:.1} V/m ± {:.1} (sign {:+}, corr. with corner {:+.2}, {} points, rms residual {:.2} %)",
        p.volts_per_tip_metre,
        r.circuit.volts_per_tip_metre_sigma,
        r.circuit.sign,
        r.circuit.correlation,
        r.circuit.points,
        100.0 * r.circuit.rms_relative_residual
    );
        flags(&Figure::Sensitivity)?;
    }
    outln!("FRF residuals per case (√χ²: residual over the points' standard errors, 1 when they agree):");
    outln!("  {:>8}  {:>6} {:>8} {:>10} {:>9}  source", "Kp", "points", "√χ²", "rms |Δ| %", "> 4σ");
    for c in &f.cases {
        outln!(
            "  {:>8}  {:>6} {:>8.2} {:>10.2} {:>9}  {}",
            c.kp,
            c.points,
            c.chi2_reduced.sqrt(),
            100.0 * c.rms_relative_residual,
            c.outliers,
            c.source
        );
        flags(&Figure::Case { kp: c.kp, source: c.source.clone() })?;
    }
    outln!(
        "Half-power cross-check (Eq 25, Λ1 = 0.9, Λ2 = 0.1; objective {:.3e} at its own optimum):",
        r.objective
    );
    outln!(
        "  {:>8}  {:>11} {:>11} {:>8}  {:>9} {:>9} {:>8}",
        "Kp",
        "peak exp",
        "peak fit",
        "Δ %",
        "ζ exp",
        "ζ fit",
        "Δ %"
    );
    for c in &r.cases {
        outln!(
            "  {:>8}  {:>8.4} Hz {:>8.4} Hz {:>+8.3}  {:>9.5} {:>9.5} {:>+8.2}",
            c.kp,
            c.measured_peak_hz,
            c.fitted_peak_hz,
            100.0 * c.frequency_residual,
            c.measured_zeta,
            c.fitted_zeta,
            100.0 * c.zeta_residual
        );
    }
    let gammas: Vec<(f64, f64)> = frfs.iter().filter_map(|f| gamma_v(f).map(|(g, _)| (f.kp, g))).collect();
    let no_gamma: Vec<String> =
        frfs.iter().filter(|f| gamma_v(f).is_none()).map(|f| format!("{}", f.kp)).collect();
    if !gammas.is_empty() {
        outln!("γ_v (relative tip per sensor volt at the peak, mm/V):");
        for (kp, g) in &gammas {
            outln!("  Kp {kp:>8}: {:.4}", 1e3 * g);
        }
        if !no_gamma.is_empty() {
            outln!("  Kp {}: no usable sensor fit at the peak (goodness below 0.5, e.g. a reading in the dead zone)", no_gamma.join(", "));
        }
        if let Some(l) = line_fit(&gammas) {
            outln!(
                "  linear in Kp: {:.4} + {:.3e}·Kp mm/V (± {:.1e} per Kp)",
                1e3 * l.intercept,
                1e3 * l.slope,
                1e3 * l.slope_sigma
            );
        }
    }
    Ok(())
}

/// Civil date (UTC) of a Unix time, `YYYY-MM-DD HH:MM UTC` (Howard Hinnant's
/// days-from-civil inverse).
pub(super) fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

fn write_svg(
    path: &OutputFile,
    base: &avc_tui::model::ModalModel,
    r: &FitReport,
    frfs: &[MeasuredFrf],
    delay_s: f64,
) -> anyhow::Result<()> {
    let mut plot = LinePlot::new(
        "Measured (markers) and the fitted model (lines) |tip/base|",
        "frequency (Hz)",
        "|tip / base|",
    );
    plot.y_log = true;
    for (n, f) in frfs.iter().enumerate() {
        // A recording and its model share a colour. A case left out of
        // Eq 25 (no linear resonance at its gain) has its model dashed and
        // says so: the line is the fitted model at that gain, not a fit to it.
        let colour = avc_tui::report::OKABE_ITO[n % avc_tui::report::OKABE_ITO.len()];
        let source = f.source.display().to_string();
        let fitted_to = r.cases.iter().any(|c| c.kp == f.kp && c.source == source);
        let freqs: Vec<f64> = f.points.iter().map(|q| q.frequency_hz).collect();
        let measured: Vec<(f64, f64)> =
            f.points.iter().map(|q| (q.frequency_hz, q.tip_over_base.norm())).collect();
        let model = model_tip_over_base(base, &r.params, f.kp, &freqs, delay_s);
        let (name, style) = if fitted_to {
            (format!("fitted model, Kp {}", f.kp), Style::Line)
        } else {
            (format!("model, Kp {} (left out of the fit)", f.kp), Style::Dashed)
        };
        let measured_name = if fitted_to {
            format!("measured Kp {}", f.kp)
        } else {
            format!("measured Kp {} (not fitted)", f.kp)
        };
        plot = plot.with_series(Series::markers(measured_name, measured).with_colour(colour)).with_series(
            Series::new(name, freqs.iter().zip(&model).map(|(&x, h)| (x, h.norm())).collect(), style)
                .with_colour(colour),
        );
    }
    plot.check()?;
    let svg = plot.to_svg();
    let svg = match svg.split_once('\n') {
        Some((decl, rest)) => format!("{decl}\n{SVG_MARK}\n{rest}"),
        None => svg,
    };
    path.write(svg).map_err(output_error)?;
    Ok(())
}
