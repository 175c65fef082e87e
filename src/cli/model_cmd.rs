//! `avc-tui model`: the modal summary, a short FRF table and the sampled
//! loop's stability for a profile's link. `--json` gives the same for scripts.

use anyhow::Context;
use clap::Args;

use avc_tui::model::build::build_model;
use avc_tui::model::frf::{linear_grid, Lambda};
use avc_tui::model::report::{ModelReport, TipLoad};
use avc_tui::profile::load_profile;

use super::{print_out, UsageError};

#[derive(Debug, Args)]
pub struct ModelArgs {
    #[arg(long, short, help = super::PROFILE_HELP)]
    pub profile: String,
    /// Print JSON for scripts (SI units; the fields: docs/reference.md).
    #[arg(long)]
    pub json: bool,
    /// Gains for the FRF table, comma separated (e.g. 0,120), each ≥ 0.
    #[arg(
        long,
        value_name = "KP,…",
        value_delimiter = ',',
        allow_hyphen_values = true,
        default_value = "0,260,520,1040"
    )]
    pub kp: Vec<f64>,
    /// Lowest frequency of the FRF, Hz.
    #[arg(long, default_value_t = 1.5, allow_negative_numbers = true)]
    pub from_hz: f64,
    /// Highest frequency of the FRF, Hz.
    #[arg(long, default_value_t = 6.75, allow_negative_numbers = true)]
    pub to_hz: f64,
    /// Number of frequencies (linearly spaced).
    #[arg(long, default_value_t = 8)]
    pub points: usize,
    /// Keep this many modes instead of the profile's `model.modes` (1 to 6):
    /// the multi-mode stability check.
    #[arg(long)]
    pub modes: Option<usize>,
    /// Eq 24 weight on RE(ω) (default: the profile's `model.lambda_re`; the paper fitted 1.1).
    /// Giving only one of the two weights leaves the other at 1.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda_re: Option<f64>,
    /// Eq 24 weight on IMG(ω) (default: the profile's `model.lambda_img`; the paper fitted 0.8).
    #[arg(long, allow_negative_numbers = true)]
    pub lambda_img: Option<f64>,
}

/// Most frequencies in the FRF table (each is a row of output).
const MAX_POINTS: usize = 10_000;
/// Highest FRF frequency, Hz: the fastest control loop of any bench here.
const MAX_HZ: f64 = 1e5;

pub fn run(args: &ModelArgs) -> anyhow::Result<()> {
    let kp_max = avc_tui::profile::validate::KP_MAX;
    if let Some(bad) = args.kp.iter().find(|k| !(k.is_finite() && **k >= 0.0 && **k <= kp_max)) {
        let bad = avc_tui::profile::validate::display_number(*bad);
        return Err(UsageError(format!("--kp {bad}: gains must be in [0, {kp_max}]")).into());
    }
    // Bounds a bench could use: a table of 10⁴ frequencies up to 100 kHz
    // (the fastest loop here), at most 64 gains as in a profile.
    if args.points > MAX_POINTS {
        return Err(UsageError(format!("--points {}: at most {MAX_POINTS} frequencies", args.points)).into());
    }
    if args.kp.len() > avc_tui::profile::validate::MAX_GAINS {
        return Err(
            UsageError(format!("--kp: at most {} gains", avc_tui::profile::validate::MAX_GAINS)).into()
        );
    }
    if let Some(bad) = [args.from_hz, args.to_hz].into_iter().find(|f| !(0.0..=MAX_HZ).contains(f)) {
        let bad = avc_tui::profile::validate::display_number(bad);
        return Err(UsageError(format!(
            "--from-hz/--to-hz {bad}: must be from 0 to {MAX_HZ} Hz (a frequency of the FRF, not negative)"
        ))
        .into());
    }
    let freqs = linear_grid(args.from_hz, args.to_hz, args.points)
        .map_err(|e| UsageError(format!("--from-hz/--to-hz/--points: {e}")))?;
    let mut profile = load_profile(&args.profile)?;
    if let Some(n) = args.modes {
        if !(1..=avc_tui::model::build::MAX_MODES).contains(&n) {
            return Err(UsageError(format!(
                "--modes {n}: the model keeps 1 to {} modes",
                avc_tui::model::build::MAX_MODES
            ))
            .into());
        }
        profile.model.modes = n;
    }
    let model = build_model(&profile).with_context(|| format!("building the model of {}", profile.name))?;
    let lambda =
        match (args.lambda_re.or(profile.model.lambda_re), args.lambda_img.or(profile.model.lambda_img)) {
            (None, None) => None,
            (re, img) => {
                let (re, img) = (re.unwrap_or(1.0), img.unwrap_or(1.0));
                // The profile's own range for model.lambda_re and lambda_img.
                if ![re, img].iter().all(|l| (0.1..=10.0).contains(l)) {
                    let num = avc_tui::profile::validate::display_number;
                    return Err(UsageError(format!(
                        "--lambda-re {} / --lambda-img {}: each weight must be from 0.1 to 10 \
                         (a correction of the model: the paper fitted 1.1 and 0.8)",
                        num(re),
                        num(img)
                    ))
                    .into());
                }
                Some(Lambda { re, img })
            }
        };
    let mut report = ModelReport::new(&model, profile.controller.sample_rate_hz, &args.kp, &freqs, lambda)?;
    report.tip = Some(TipLoad {
        tip_mass_kg: profile.link.tip_mass_kg,
        tip_inertia_kg_m2: profile.link.tip_inertia_kg_m2,
    });
    if args.json {
        print_out(&(avc_tui::report::json::to_string_pretty(&report)? + "\n"))
    } else {
        print_out(&render(&profile.name, &report))
    }
}

/// What an FRF cell of an unstable loop shows.
const UNSTABLE: &str = "unstable";

fn render(name: &str, r: &ModelReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let c = &r.calibration;
    let _ = writeln!(s, "{name}: first mode {:.3} Hz", r.natural_frequency_hz);
    let _ = writeln!(
        s,
        "  Table 2 dimensions alone give {:.3} Hz; EI scaled by {:.4} to match the calibration",
        c.uncalibrated_first_mode_hz, c.stiffness_scale
    );
    if let Some(t) = r.tip {
        let _ = writeln!(s, "  tip mass {} kg, rotary inertia {} kg·m²", t.tip_mass_kg, t.tip_inertia_kg_m2);
    }
    let _ = writeln!(s, "  sensor corner {:.3} Hz\n", r.sensor_corner_hz);
    let _ = writeln!(
        s,
        "{:>4} {:>10} {:>8} {:>12} {:>12} {:>12} {:>12} {:>10}",
        "mode", "f (Hz)", "zeta", "phi(L)", "Gamma", "chi", "kappa", "V/mm tip"
    );
    let _ = writeln!(
        s,
        "{:>4} {:>10} {:>8} {:>12} {:>12} {:>12} {:>12} {:>10}",
        "", "", "", "1/sqrt(kg)", "sqrt(kg)", "N/(V√kg)", "C/(m√kg)", ""
    );
    for (i, m) in r.modes.iter().enumerate() {
        let _ = writeln!(
            s,
            "{:>4} {:>10.4} {:>8.5} {:>12.5} {:>12.5} {:>12.4e} {:>12.4e} {:>10.4}",
            i + 1,
            m.frequency_hz,
            m.damping_ratio,
            m.tip_shape,
            m.participation,
            m.actuator_coupling,
            m.sensor_coupling,
            m.sensor_sensitivity / m.tip_shape / 1000.0
        );
    }
    let _ = writeln!(s, "\nFRF per metre of base displacement (continuous | sampled at the control rate)");
    let weighted = r.frf.first().is_some_and(|f| f.weighted_sensor_volts_per_m.is_some());
    let _ = writeln!(
        s,
        "{:>10} {:>8} {:>10} {:>10} {:>12} {:>12}{}",
        "Kp",
        "f (Hz)",
        "|tip/base|",
        "sampled",
        "|v/base| V/m",
        "sampled",
        if weighted { "   Eq 24 V/m" } else { "" }
    );
    // An unstable loop has no steady-state response: its cells say so
    // instead of showing the formal transfer function as a number.
    let cell = |stable: bool, v: f64, width: usize, digits: usize| {
        if stable {
            format!("{v:>width$.digits$}")
        } else {
            format!("{:>width$}", UNSTABLE)
        }
    };
    for row in &r.frf {
        let _ = writeln!(
            s,
            "{:>10} {:>8.3} {} {} {} {}{}",
            row.kp,
            row.frequency_hz,
            cell(row.continuous_stable, row.tip_over_base, 10, 3),
            cell(row.sampled_stable, row.sampled_tip_over_base, 10, 3),
            cell(row.continuous_stable, row.sensor_volts_per_m, 12, 1),
            cell(row.sampled_stable, row.sampled_sensor_volts_per_m, 12, 1),
            row.weighted_sensor_volts_per_m
                .map_or(String::new(), |w| format!(" {}", cell(row.continuous_stable, w, 12, 1)))
        );
    }
    if r.frf.iter().any(|row| !row.sampled_stable || !row.continuous_stable) {
        let _ = writeln!(
            s,
            "{UNSTABLE}: that loop is unstable at this Kp (a closed-loop pole with |z| ≥ 1, or Re s ≥ 0 for the \
             continuous loop):\n  it has no steady-state response and a bench would diverge; --json keeps the formal \
             values with \"sampled_stable\": false"
        );
    }
    let st = &r.stability;
    let _ = writeln!(s, "\nSampled loop at {} Hz (one-sample delay):", st.sample_rate_hz);
    for p in &st.poles {
        let _ = writeln!(
            s,
            "  Kp {:>8}: spectral radius {:.6}{}, first mode {:.3} Hz, zeta {:.4}",
            p.kp,
            p.spectral_radius,
            if p.spectral_radius < 1.0 { "" } else { " (unstable)" },
            p.first_mode_hz,
            p.first_mode_damping_ratio
        );
    }
    match st.unstable_from_kp {
        Some(kp) => {
            let _ = writeln!(s, "  the loop goes unstable from Kp = {kp:.1} (linear chain)");
        }
        None => {
            let _ = writeln!(s, "  stable for every Kp up to {} (linear chain)", st.searched_up_to_kp);
        }
    }
    s
}
