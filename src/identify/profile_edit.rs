//! Writing a fitted profile: the original profile's text with the fitted
//! values put in by a format-preserving TOML editor (`toml_edit`), and a
//! provenance block at the top that states the values as written.
//!
//! Only the values the fit changes are touched: every comment, blank line,
//! inline table and spacing elsewhere comes out byte for byte as it went in,
//! and the comments around a changed value stay where they were. A value is
//! written as the shortest text that parses back to the same `f64`, so the
//! profile rebuilds to exactly the number the fit gave (a caller that
//! rounds, as the figures fit does, rounds before). `[calibration.damping]`
//! goes when ζ₁ is written (ζ₁ is then given directly), with the comment
//! block above its header.
//!
//! The provenance block is a run of comment lines at the very top, from a
//! line starting with [`SIGNATURE`] to one starting with [`PROVENANCE_END`].
//! An earlier block (of either kind of fit, or the unterminated header that
//! recording fits wrote before) is replaced, never kept: the header of a
//! profile always describes the values in its body.

use toml_edit::{DocumentMut, Item, Table, TableLike, Value};

use crate::report::SIGNATURE;

use std::path::Path;

use super::figures::{
    significant, with_unit, FigureResult, FiguresFit, RestartCheck, Unknown, Values, RESTART_OFFSET,
};
use super::{FitReport, LambdaFit, MeasuredFrf};

/// First line of the block of a fit from recordings (after the signature line).
pub const PROVENANCE_RECORDINGS: &str = "# ── calibration fitted to recordings";
/// First line of the block of a fit to published figures.
pub const PROVENANCE_FIGURES: &str = "# ── calibration fitted to published figures";
/// Last line of either block.
pub const PROVENANCE_END: &str = "# ── end of the fitted calibration ";

/// Why a fitted profile could not be written (nothing is).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileEditError {
    #[error("the profile is not TOML the editor can read: {0}")]
    Parse(String),
    #[error("{key} = {value}: not a finite number: not written")]
    NotFinite { key: String, value: f64 },
    #[error("the profile has no {0} to rewrite: not written")]
    Missing(String),
    #[error("{0} is not a table: not written")]
    NotATable(String),
}

/// The values a fit writes; `None` leaves a value as it is.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FittedValues {
    /// The profile's `name`.
    pub name: Option<String>,
    /// `[calibration] first_mode_hz` (the table is made when missing).
    pub first_mode_hz: Option<f64>,
    /// `[calibration] source`.
    pub calibration_source: Option<String>,
    /// `[link] damping_ratios[0]`; `[calibration.damping]` goes.
    pub zeta1: Option<f64>,
    /// `[sensor_circuit] corner_hz`. A physical circuit becomes
    /// `kind = "identified"`, which needs both the corner and the sensitivity.
    pub corner_hz: Option<f64>,
    /// `[sensor_circuit] volts_per_tip_metre`.
    pub volts_per_tip_metre: Option<f64>,
    /// `amplitude_m` of every `sine` excitation and every `stepped_sine`
    /// without `constant_acceleration_m_s2`.
    pub base_amplitude_m: Option<f64>,
    /// `[robot] joint_acceleration_deg_s2`.
    pub joint_acceleration_deg_s2: Option<f64>,
    /// `[model] lambda_re`, `lambda_img` (the table is made when missing),
    /// with the comment put above `lambda_re` (one that a fit put there
    /// before is replaced).
    pub lambda: Option<(f64, f64, String)>,
}

/// What a fit from recordings writes: the name, f₁ and ζ₁, the circuit when
/// the recordings had a sensor voltage, and the λ weights when given.
pub fn recording_fit_values(r: &FitReport, name: &str, lambda: Option<&LambdaFit>) -> FittedValues {
    let p = &r.params;
    let with_sensor = r.circuit.points > 0;
    FittedValues {
        name: Some(name.to_string()),
        first_mode_hz: Some(p.first_mode_hz),
        calibration_source: Some(format!("avc-tui fit (FRF least squares over Kp {})", kp_list(r))),
        zeta1: Some(p.zeta1),
        corner_hz: with_sensor.then_some(p.corner_hz),
        volts_per_tip_metre: with_sensor.then_some(p.volts_per_tip_metre),
        lambda: lambda.map(|l| {
            (
                l.lambda_re,
                l.lambda_img,
                format!(
                    "{LAMBDA_NOTE} (± {:.4}, ± {:.4}; correlation {:+.2})",
                    l.lambda_re_sigma, l.lambda_img_sigma, l.correlation
                ),
            )
        }),
        ..FittedValues::default()
    }
}

/// The start of the comment a `--lambda` fit puts above `lambda_re`.
pub const LAMBDA_NOTE: &str = "# λ weights of Eq 24 fitted by avc-tui fit --lambda";

fn kp_list(r: &FitReport) -> String {
    r.cases.iter().map(|c| format!("{}", c.kp)).collect::<Vec<_>>().join(", ")
}

/// The provenance block of a fit from recordings: `signature_tail` (version
/// and date), the command, the profile it started from, the recordings, the
/// fitted values with their standard errors, the residuals, the warnings and
/// the values as written.
pub fn recording_provenance(
    signature_tail: &str,
    command: &str,
    from_profile: &str,
    r: &FitReport,
    frfs: &[MeasuredFrf],
    written: &[Written],
) -> String {
    let p = &r.params;
    let mut lines =
        vec![format!("command: {command}"), format!("from profile {from_profile}"), "recordings:".into()];
    for f in frfs {
        lines.push(format!("  {} (Kp {}, {} steps)", f.source.display(), f.kp, f.points.len()));
    }
    lines.push(format!(
        "first mode and ζ1 by least squares on the complex tip/base FRF over Kp = {}: f1 {:.4} ± {:.4} Hz, \
         ζ1 {:.5} ± {:.5}",
        kp_list(r),
        p.first_mode_hz,
        r.first_mode_sigma_hz,
        p.zeta1,
        r.zeta1_sigma
    ));
    if r.circuit.points > 0 {
        lines.push(format!(
            "sensor circuit fitted to v/w_rel = S·jω/(jω + ω_c) over {} points: corner {:.4} ± {:.4} Hz, \
             S {:.1} ± {:.1} V/m, rms residual {:.2} %",
            r.circuit.points,
            p.corner_hz,
            r.circuit.corner_sigma_hz,
            p.volts_per_tip_metre,
            r.circuit.volts_per_tip_metre_sigma,
            100.0 * r.circuit.rms_relative_residual
        ));
    }
    lines.push("FRF fit residuals per case (√χ²: over the points' standard errors; rms |ΔH|/|H|):".into());
    for c in &r.frf.cases {
        lines.push(format!(
            "  Kp {:>6}: {:.2}, {:.2} %",
            c.kp,
            c.chi2_reduced.sqrt(),
            100.0 * c.rms_relative_residual
        ));
    }
    lines.push("half-power cross-check, Eq 25 residuals (ω_ana/ω_exp − 1, ζ_ana/ζ_exp − 1) per case:".into());
    for c in &r.cases {
        lines.push(format!(
            "  Kp {:>6}: {:+.3} %, {:+.2} %",
            c.kp,
            100.0 * c.frequency_residual,
            100.0 * c.zeta_residual
        ));
    }
    for w in &r.warnings {
        lines.push(format!("warning: {w}"));
    }
    let mut block = provenance_block(signature_tail, PROVENANCE_RECORDINGS, &lines, written);
    if r.circuit.points == 0 {
        // Said where the circuit is too: [sensor_circuit] is the profile's.
        let end = block.rfind(PROVENANCE_END).unwrap_or(block.len());
        block.insert_str(
            end,
            &format!(
                "# Sensor circuit: the profile's (the recordings have no sensor voltage; corner {} Hz, S {} V/m): \
                 not written\n",
                p.corner_hz, p.volts_per_tip_metre
            ),
        );
    }
    block
}

/// One value as it stands in the written profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// Where: `calibration.first_mode_hz`, `link.damping_ratios[0]`,
    /// `experiment[2].excitation.amplitude_m` …
    pub key: String,
    /// Its text in the profile (`3.5901`, `"identified"`).
    pub text: String,
}

/// The text of a fitted profile and what it has written.
#[derive(Debug, Clone, PartialEq)]
pub struct EditedProfile {
    /// The profile's text without its provenance block.
    pub body: String,
    /// Every value written, read back from the edited document.
    pub written: Vec<Written>,
}

impl EditedProfile {
    /// The profile with `header` (a provenance block, see
    /// [`provenance_block`]) on top.
    pub fn with_header(&self, header: &str) -> String {
        format!("{header}{}", self.body)
    }
}

/// `x` as the shortest TOML float that parses back to the same `f64`.
pub fn float_text(x: f64) -> Option<String> {
    // Rust's `{:?}` of an f64 is the shortest round-trip form, with a `.` or
    // an exponent, which TOML reads as a float.
    x.is_finite().then(|| format!("{x:?}"))
}

fn number(key: &str, x: f64) -> Result<Value, ProfileEditError> {
    float_text(x)
        .and_then(|t| t.parse::<Value>().ok())
        .ok_or_else(|| ProfileEditError::NotFinite { key: key.into(), value: x })
}

/// `value` in place of `slot`'s, with `slot`'s decor (spacing, comments).
fn replace_keeping_decor(slot: &mut Value, mut value: Value) {
    *value.decor_mut() = slot.decor().clone();
    *slot = value;
}

/// `key = value` in `table`: in place (decor kept) when it is there.
fn set(table: &mut dyn TableLike, key: &str, value: Value) {
    match table.get_mut(key).and_then(Item::as_value_mut) {
        Some(slot) => replace_keeping_decor(slot, value),
        None => {
            table.insert(key, Item::Value(value));
        }
    }
}

/// A value's own text, without the spacing and comments around it.
fn text_of(item: Option<&Item>) -> String {
    item.and_then(Item::as_value)
        .map(|v| {
            let mut v = v.clone();
            v.decor_mut().clear();
            v.to_string()
        })
        .unwrap_or_default()
}

/// The table `name` at the top of `doc`, made when missing.
fn table_mut<'a>(
    doc: &'a mut DocumentMut,
    name: &str,
    make: bool,
) -> Result<&'a mut Table, ProfileEditError> {
    if doc.get(name).is_none() {
        if !make {
            return Err(ProfileEditError::Missing(format!("[{name}] table")));
        }
        doc.insert(name, Item::Table(Table::new()));
    }
    doc.get_mut(name)
        .and_then(Item::as_table_mut)
        .ok_or_else(|| ProfileEditError::NotATable(format!("[{name}]")))
}

/// `original` (a profile's text) with `values` written, its provenance block
/// (if any) taken off ([`strip_provenance`]).
pub fn edit_profile(original: &str, values: &FittedValues) -> Result<EditedProfile, ProfileEditError> {
    let body = strip_provenance(original);
    let mut doc: DocumentMut =
        body.parse().map_err(|e: toml_edit::TomlError| ProfileEditError::Parse(e.to_string()))?;
    let mut written: Vec<String> = Vec::new();
    if let Some(name) = &values.name {
        set(doc.as_table_mut(), "name", Value::from(name.as_str()));
        written.push("name".into());
    }
    if values.first_mode_hz.is_some() || values.calibration_source.is_some() || values.zeta1.is_some() {
        let make = values.first_mode_hz.is_some() || values.calibration_source.is_some();
        if make || doc.get("calibration").is_some() {
            let cal = table_mut(&mut doc, "calibration", true)?;
            if let Some(f) = values.first_mode_hz {
                set(cal, "first_mode_hz", number("calibration.first_mode_hz", f)?);
                written.push("calibration.first_mode_hz".into());
            }
            if let Some(s) = &values.calibration_source {
                set(cal, "source", Value::from(s.as_str()));
                written.push("calibration.source".into());
            }
            if values.zeta1.is_some() {
                cal.remove("damping");
            }
        }
    }
    if let Some(z) = values.zeta1 {
        let link = table_mut(&mut doc, "link", false)?;
        let ratios = link
            .get_mut("damping_ratios")
            .and_then(Item::as_array_mut)
            .ok_or_else(|| ProfileEditError::Missing("[link] damping_ratios array".into()))?;
        let first =
            ratios.get_mut(0).ok_or_else(|| ProfileEditError::Missing("link.damping_ratios[0]".into()))?;
        replace_keeping_decor(first, number("link.damping_ratios[0]", z)?);
        written.push("link.damping_ratios[0]".into());
    }
    if values.corner_hz.is_some() || values.volts_per_tip_metre.is_some() {
        let circuit = table_mut(&mut doc, "sensor_circuit", false)?;
        let identified = circuit.get("kind").and_then(Item::as_str) == Some("identified");
        if !identified {
            let (Some(_), Some(_)) = (values.corner_hz, values.volts_per_tip_metre) else {
                return Err(ProfileEditError::Missing(
                    "identified sensor circuit (kind = \"identified\") for a corner or sensitivity alone"
                        .into(),
                ));
            };
            // A physical circuit (R, C) becomes the two identified numbers.
            let keys: Vec<String> = circuit.iter().map(|(k, _)| k.to_string()).collect();
            for k in
                keys.iter().filter(|k| !["kind", "corner_hz", "volts_per_tip_metre"].contains(&k.as_str()))
            {
                circuit.remove(k);
            }
            set(circuit, "kind", Value::from("identified"));
            written.push("sensor_circuit.kind".into());
        }
        if let Some(c) = values.corner_hz {
            set(circuit, "corner_hz", number("sensor_circuit.corner_hz", c)?);
            written.push("sensor_circuit.corner_hz".into());
        }
        if let Some(s) = values.volts_per_tip_metre {
            set(circuit, "volts_per_tip_metre", number("sensor_circuit.volts_per_tip_metre", s)?);
            written.push("sensor_circuit.volts_per_tip_metre".into());
        }
    }
    if let Some(a) = values.base_amplitude_m {
        let value = number("amplitude_m", a)?;
        let experiments = doc
            .get_mut("experiment")
            .and_then(Item::as_array_of_tables_mut)
            .ok_or_else(|| ProfileEditError::Missing("[[experiment]] with a sine excitation".into()))?;
        let mut any = false;
        for (i, e) in experiments.iter_mut().enumerate() {
            let Some(x) = e.get_mut("excitation").and_then(Item::as_table_like_mut) else { continue };
            let kind = x.get("kind").and_then(Item::as_str);
            let sine = kind == Some("sine")
                || (kind == Some("stepped_sine") && x.get("constant_acceleration_m_s2").is_none());
            if sine && x.get("amplitude_m").is_some() {
                set(x, "amplitude_m", value.clone());
                written.push(format!("experiment[{i}].excitation.amplitude_m"));
                any = true;
            }
        }
        if !any {
            return Err(ProfileEditError::Missing("sine or stepped_sine excitation amplitude_m".into()));
        }
    }
    if let Some(a) = values.joint_acceleration_deg_s2 {
        let robot = table_mut(&mut doc, "robot", false)?;
        if robot.get("joint_acceleration_deg_s2").is_none() {
            return Err(ProfileEditError::Missing("[robot] joint_acceleration_deg_s2".into()));
        }
        set(robot, "joint_acceleration_deg_s2", number("robot.joint_acceleration_deg_s2", a)?);
        written.push("robot.joint_acceleration_deg_s2".into());
    }
    if let Some((re, img, note)) = &values.lambda {
        let model = table_mut(&mut doc, "model", true)?;
        set(model, "lambda_re", number("model.lambda_re", *re)?);
        set(model, "lambda_img", number("model.lambda_img", *img)?);
        if let Some(mut key) = model.key_mut("lambda_re") {
            let decor = key.leaf_decor_mut();
            let before = decor.prefix().and_then(|p| p.as_str()).unwrap_or("").to_string();
            // The user's comment above it stays; one a fit put there goes.
            let kept: String = before
                .split_inclusive('\n')
                .filter(|l| !l.trim_start().starts_with(LAMBDA_NOTE) && l.trim_end() != note.trim_end())
                .collect();
            decor.set_prefix(format!("{kept}{note}\n"));
        }
        written.push("model.lambda_re".into());
        written.push("model.lambda_img".into());
    }
    // The notes older versions wrote above the tables they replaced describe
    // values that are no longer these: they go with the rewrite.
    for name in ["sensor_circuit", "calibration"] {
        let rewritten = written.iter().any(|k| k.starts_with(&format!("{name}.")));
        if let Some(t) = doc.get_mut(name).and_then(Item::as_table_mut).filter(|_| rewritten) {
            let decor = t.decor_mut();
            if let Some(prefix) = decor.prefix().and_then(|p| p.as_str()).map(str::to_string) {
                let kept: String = prefix
                    .split_inclusive('\n')
                    .filter(|l| !LEGACY_TABLE_NOTES.iter().any(|n| l.trim_start().starts_with(n)))
                    .collect();
                if kept != prefix {
                    decor.set_prefix(kept);
                }
            }
        }
    }
    let written = written.into_iter().map(|key| Written { text: lookup(&doc, &key), key }).collect();
    Ok(EditedProfile { body: doc.to_string(), written })
}

/// The text of the value at `key` (the forms [`Written::key`] takes) in `doc`.
fn lookup(doc: &DocumentMut, key: &str) -> String {
    let mut item: Option<&Item> = Some(doc.as_item());
    for part in key.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((n, i)) => (n, i.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        item = item.and_then(|i| i.get(name));
        if let Some(k) = index {
            item = item.and_then(|i| i.get(k));
        }
    }
    text_of(item)
}

/// Whether `line` opens a provenance header (its first line).
fn is_signature(line: &str) -> bool {
    line.starts_with(SIGNATURE)
}

/// `text` without the provenance block at its top: from a signature line to
/// a [`PROVENANCE_END`] line, or, for the header recording fits wrote before
/// there was an end line, the signature line and the lines of that header.
/// Repeated while the top is such a block. A profile without one is returned
/// as it is.
pub fn strip_provenance(text: &str) -> &str {
    let mut rest = text;
    loop {
        let Some(first) = rest.lines().next() else { return rest };
        if !is_signature(first) {
            return rest;
        }
        let mut offset = 0;
        let mut lines = rest.split_inclusive('\n');
        let first = lines.next().unwrap_or("");
        offset += first.len();
        let terminated =
            rest.lines().take_while(|l| l.starts_with('#')).any(|l| l.starts_with(PROVENANCE_END));
        for line in lines {
            let t = line.trim_end();
            if terminated {
                offset += line.len();
                if t.starts_with(PROVENANCE_END) {
                    break;
                }
            } else if LEGACY.iter().any(|p| t.starts_with(p)) {
                offset += line.len();
            } else {
                break;
            }
        }
        rest = &rest[offset..];
    }
}

/// The comments recording fits wrote above `[sensor_circuit]` and
/// `[calibration]` before the values went in through the editor.
const LEGACY_TABLE_NOTES: [&str; 4] = [
    "# Sensor circuit fitted to v/w_rel = S·jω/(jω + ω_c) over the recordings' points",
    "# (corner ",
    "# First mode and ζ1 (link.damping_ratios[0]) by least squares on the complex tip/base FRF",
    "# Sensor circuit: the profile's (the recordings have no sensor voltage",
];

/// The lines of the header recording fits wrote before it had an end line.
const LEGACY: [&str; 6] = [
    "# from profile ",
    "# recordings:",
    "#   ",
    "# FRF fit residuals",
    "# half-power cross-check",
    "# warning: ",
];

/// A provenance block: the signature line (`what` said after it), the
/// opening line of its kind, `lines` (each made a comment), the values as
/// written, and the end line.
pub fn provenance_block(
    signature_tail: &str,
    opening: &str,
    lines: &[String],
    written: &[Written],
) -> String {
    let mut head = format!("{SIGNATURE} {signature_tail}\n{opening} ─────────────────────────────\n");
    for l in lines {
        for part in l.lines() {
            head.push_str("# ");
            head.push_str(part);
            head.push('\n');
        }
    }
    if !written.is_empty() {
        head.push_str("# written into this profile:\n");
        for w in written {
            head.push_str(&format!("#   {}: {}\n", w.key, w.text));
        }
    }
    head.push_str(&format!("{PROVENANCE_END}───────────────────────────────────────\n"));
    head
}

/// What a figures fit writes: each free unknown, and each other whose value
/// differs from the profile's own (taken from another profile or started
/// elsewhere), rounded to 5 significant digits (the figures fix none of them
/// better); the others are left as the profile has them. Also returns the
/// values as the profile will hold them.
pub fn figures_fit_values(values: &Values, own: &Values, free: &[Unknown]) -> (FittedValues, Values) {
    let mut out = FittedValues::default();
    let mut held = own.clone();
    for (&u, &v) in values {
        if !free.contains(&u) && own.get(&u) == Some(&v) {
            continue;
        }
        let rounded = significant(v, 5).parse::<f64>().unwrap_or(v);
        held.insert(u, rounded);
        let slot = match u {
            Unknown::FirstMode => &mut out.first_mode_hz,
            Unknown::Zeta1 => &mut out.zeta1,
            Unknown::BaseAmplitude => &mut out.base_amplitude_m,
            Unknown::Sensitivity => &mut out.volts_per_tip_metre,
            Unknown::Corner => &mut out.corner_hz,
            Unknown::JointAcceleration => &mut out.joint_acceleration_deg_s2,
        };
        *slot = Some(rounded);
    }
    (out, held)
}

/// What the provenance block of a figures fit says.
#[derive(Debug, Clone, Copy)]
pub struct FiguresProvenance<'a> {
    /// After the signature: version and date.
    pub signature_tail: &'a str,
    pub command: &'a str,
    pub from_profile: &'a str,
    pub figures: &'a Path,
    /// The fit (its values are the search's; `held` are the profile's).
    pub fit: &'a FiguresFit,
    /// The values as the written profile holds them.
    pub held: &'a Values,
    /// The figures evaluated at `held`.
    pub results: &'a [FigureResult],
    /// Figures that do not apply, with why.
    pub skipped: &'a [(String, String)],
    pub values_from: Option<&'a str>,
    pub taken: &'a [Unknown],
    pub elapsed_s: f64,
}

/// The provenance block of a figures fit (see [`FiguresProvenance`]).
pub fn figures_provenance(p: &FiguresProvenance<'_>, written: &[Written]) -> String {
    let fit = p.fit;
    let names = |free: &[Unknown]| free.iter().map(|u| u.name()).collect::<Vec<_>>().join(", ");
    let mut lines = vec![
        format!("command: {}", p.command),
        format!("from profile {} and the figures of {}", p.from_profile, p.figures.display()),
    ];
    if fit.free.is_empty() {
        lines.push(
            "fitted: nothing here (the values are another profile's fit or kept); the figures evaluated at them"
                .into(),
        );
    } else {
        lines.push(format!(
            "fitted: {} (Nelder–Mead on Σ w (sim/paper − 1)², {} evaluations, {:.0} s)",
            names(&fit.free),
            fit.evaluations,
            p.elapsed_s
        ));
        lines.push(convergence_line(fit));
        if let Some(r) = &fit.restart {
            lines.push(restart_line(r));
        }
    }
    for (u, v) in p.held {
        let how = if let Some(k) = fit.free.iter().position(|w| w == u) {
            format!("fitted, {}", sigma_text(fit, k))
        } else if let (Some(o), true) = (p.values_from, p.taken.contains(u)) {
            format!("from profile {o}")
        } else if written_has(written, *u) {
            "set by --start".to_string()
        } else {
            "kept".to_string()
        };
        lines.push(format!("  {:<26} {:<12} {how}", u.name(), significant(*v, 5)));
    }
    lines.push("figure, Kp: paper → simulated with the values as written (residual, weight):".into());
    for r in p.results {
        lines.push(format!(
            "  {}, Kp {}: {} → {} ({:+.2} %, {})",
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
        lines.push(format!("  not used: {id} ({why})"));
    }
    let others = p.skipped.iter().filter(|(_, why)| other_bench(why)).count();
    if others > 0 {
        lines.push(format!("  not used: {others} figure(s) of the other bench"));
    }
    for w in &fit.warnings {
        lines.push(format!("warning: {w}"));
    }
    provenance_block(p.signature_tail, PROVENANCE_FIGURES, &lines, written)
}

fn written_has(written: &[Written], u: Unknown) -> bool {
    let key = match u {
        Unknown::FirstMode => "calibration.first_mode_hz",
        Unknown::Zeta1 => "link.damping_ratios[0]",
        Unknown::BaseAmplitude => "].excitation.amplitude_m",
        Unknown::Sensitivity => "sensor_circuit.volts_per_tip_metre",
        Unknown::Corner => "sensor_circuit.corner_hz",
        Unknown::JointAcceleration => "robot.joint_acceleration_deg_s2",
    };
    written.iter().any(|w| w.key.ends_with(key))
}

/// "converged after N iterations (the simplex's costs within 10⁻¹²; final
/// simplex size S in ln x)" or the cap it stopped at.
pub fn convergence_line(fit: &FiguresFit) -> String {
    if fit.converged {
        format!(
            "converged after {} Nelder–Mead iterations (the simplex's costs within 1e-12; final simplex size \
             {:.1e} in ln x)",
            fit.iterations, fit.simplex_size
        )
    } else {
        format!(
            "NOT converged: stopped at the cap of {} iterations (--max-iters), final simplex size {:.1e} in ln x",
            fit.iterations, fit.simplex_size
        )
    }
}

/// The restart check in one line.
pub fn restart_line(r: &RestartCheck) -> String {
    let shifts: Vec<String> = r
        .shifts
        .iter()
        .map(|(u, d, t)| format!("{} {:.2} % (≤ {:.2} %)", u.name(), 100.0 * d, 100.0 * t))
        .collect();
    format!(
        "restart check: a second search from {:.0} % off the optimum ({} iterations) {}: shifts {}",
        100.0 * RESTART_OFFSET,
        r.iterations,
        if r.agrees {
            "reached the same values within their errors"
        } else {
            "did NOT reach the same values"
        },
        shifts.join(", ")
    )
}

/// The standard error of free unknown `k` as printed: from the residual
/// scatter when the figures leave one, and per 1 % in the figures always.
pub fn sigma_text(fit: &FiguresFit, k: usize) -> String {
    let per = fit.sigmas_per_percent.get(k).copied().unwrap_or(f64::NAN);
    let per_text = if per.is_finite() {
        format!("± {} % per 1 % in the figures", significant(100.0 * per, 2))
    } else {
        "no standard error (the Jacobian is singular: the figures do not fix it)".to_string()
    };
    let s = fit.relative_sigmas.get(k).copied().unwrap_or(f64::NAN);
    if !fit.residual_scale.is_finite() {
        format!("{per_text} (no residual scatter: not more weighted figures than free unknowns)")
    } else if fit.residual_scale < 1e-3 || !s.is_finite() {
        format!("{per_text} (the figures are matched within 0.1 %: the residual gives no error)")
    } else {
        format!(
            "± {} % (residual scatter {:.2} %), {per_text}",
            significant(100.0 * s, 2),
            100.0 * fit.residual_scale
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_are_written_as_their_shortest_round_trip() {
        for x in [3.5901234567891234, 0.0057415, 7.0223e-5, 1507.6, 1.0, 1e-7, 2.5e20] {
            let t = float_text(x).expect("finite");
            assert_eq!(t.parse::<f64>().expect("parses"), x, "{t}");
            let v: Value = t.parse().expect("a TOML value");
            assert_eq!(v.as_float(), Some(x), "{t} is a TOML float");
        }
        assert_eq!(float_text(f64::NAN), None);
        assert_eq!(float_text(f64::INFINITY), None);
    }

    #[test]
    fn only_a_leading_provenance_block_is_stripped() {
        let body = "# my comment\nname = \"x\"\n";
        assert_eq!(strip_provenance(body), body);
        let block = provenance_block("0.1.0: test", PROVENANCE_FIGURES, &["fitted: zeta1".into()], &[]);
        let twice = format!("{block}{block}{body}");
        assert_eq!(strip_provenance(&twice), body);
        let legacy = format!(
            "{SIGNATURE} 0.1.0: fitted profile (avc-tui fit), 2026-01-01 00:00 UTC\n# from profile p by: avc-tui fit\n\
             # recordings:\n#   a_kp0.csv (Kp 0, 41 steps)\n# FRF fit residuals per case (…):\n#   Kp      0: 1.00, 0.50 %\n\
             # half-power cross-check, Eq 25 residuals (…) per case:\n#   Kp      0: +0.001 %, +0.10 %\n\
             # warning: something\n{body}"
        );
        assert_eq!(strip_provenance(&legacy), body);
        // The notes older fits put above the tables they rewrote go when the
        // tables are rewritten again; the user's own stay.
        let old_fit = "[sensor_circuit]\nkind = \"identified\"\ncorner_hz = 2.0\nvolts_per_tip_metre = 1000.0\n\n\
             # mine\n# First mode and ζ1 (link.damping_ratios[0]) by least squares on the complex tip/base FRF over Kp = 0 \
             (f1 3.5 ± 0.1 Hz, ζ1 0.01 ± 0.001).\n[calibration]\nfirst_mode_hz = 3.5\n";
        let v = FittedValues { first_mode_hz: Some(3.6), ..FittedValues::default() };
        let e = edit_profile(old_fit, &v).expect("edit");
        assert!(e.body.contains("# mine\n[calibration]\nfirst_mode_hz = 3.6\n"), "{}", e.body);
        // A signature further down is the user's business.
        let later = format!("{body}{block}");
        assert_eq!(strip_provenance(&later), later);
    }
}
