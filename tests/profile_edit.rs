//! The fitted profile (`avc-tui fit --out`) is the original's text with the
//! fitted values put in by a TOML editor: on a profile with comments, odd
//! spacing, inline and dotted tables and an earlier provenance block, every
//! comment and untouched line comes out byte for byte, the values parse back
//! to exactly the numbers given, the provenance block lists the values as
//! they stand in the file, and an earlier block is replaced, not kept.

use std::path::Path;

use avc_tui::identify::profile_edit::{
    edit_profile, provenance_block, strip_provenance, FittedValues, LAMBDA_NOTE, PROVENANCE_END,
    PROVENANCE_FIGURES, PROVENANCE_RECORDINGS,
};
use avc_tui::profile::load::parse_profile;
use avc_tui::profile::{Excitation, SensorCircuit};
use avc_tui::report::SIGNATURE;

/// An earlier fit's block, of the kind `fit --figures` wrote, with values
/// that are no longer the profile's.
fn old_block() -> String {
    provenance_block(
        "0.1.0: calibration fitted to published figures (avc-tui fit --figures), 2026-01-01 00:00 UTC",
        PROVENANCE_FIGURES,
        &["fitted: zeta1".into(), "  zeta1   0.0061   fitted".into()],
        &[],
    )
}

/// The body: comments everywhere, odd spacing, an inline excitation table,
/// a dotted-header excitation, a physical circuit, `[calibration.damping]`.
const BODY: &str = r#"# A test bench.   Comments  with  odd   spacing stay.
name = "edit_me"
description = "a profile to edit"

[link]                      # Table 2, aluminium
length_m = 0.272
width_m = 0.0397
thickness_m = 0.0004
density_kg_m3 = 2700.0
youngs_modulus_pa = 70.0e9
tip_mass_kg = 0.012
damping_ratios = [ 0.006 ,  0.01, 0.01 ]   # mode 1 replaced by the calibration

[[patch]]
role = "sensor"
start_m = 0.066
end_m = 0.082
width_m = 0.016
thickness_m = 0.0003
active_length_m = 0.007
active_width_m = 0.014
density_kg_m3 = 5440.0
youngs_modulus_pa = 60.48e9
e31_c_m2 = -11.6
capacitance_f = 7.89e-9

[[patch]]
role = "actuator"
start_m = 0.0
end_m = 0.066
width_m = 0.031
thickness_m = 0.0003
active_length_m = 0.05
active_width_m = 0.028
density_kg_m3 = 5440.0
youngs_modulus_pa = 60.48e9
e31_c_m2 = -11.6
capacitance_f = 113.06e-9

[model]
modes   =   1     # odd spacing around a value
elements = 60

# The physical circuit of Fig 4.
[sensor_circuit]
kind = "physical"
resistance_ohm = 15.0e6     # Fig 4
capacitance_f = 7.89e-9     # Table 2

[calibration]
first_mode_hz    =   3.59   # the bench's
source = "measured on the bench"

# The free decay this comment describes goes with its table.
[calibration.damping]
settling_time_s = 22.7
initial_amplitude_m = 0.002
band_m = 0.00035

# This comment introduces [controller] and stays.
[controller]
kp = 120.0
actuator_limit_v = 350.0
sample_rate_hz = 1000.0

[chain]
kind = "ideal"

[[experiment]]
name = "settling"
kind = "settling"
kp = [0.0, 120.0]
excitation = { kind = "sine",   frequency_hz = 3.59, amplitude_m = 0.002 }   # inline, odd spacing
criterion = { on = "relative_tip", band_m = 0.00035 }
excite_s = 10.0
record_s = 30.0

[[experiment]]
name = "frf"
kind = "sweep"
kp = [0.0]
csv_rate_hz = 200.0

[experiment.excitation]     # a dotted header
kind = "stepped_sine"
start_hz = 1.5
stop_hz = 6.75
steps = 22
dwell_s = 4.0
settle_s = 2.0
amplitude_m = 0.001         # the shaker's

[[experiment]]
name = "accel"
kind = "sweep"
kp = [0.0]
excitation = { kind = "stepped_sine", start_hz = 1.5, stop_hz = 6.75, steps = 22, dwell_s = 4.0, settle_s = 2.0, amplitude_m = 0.001, constant_acceleration_m_s2 = 0.5 }
"#;

/// Lines a fit of these values rewrites (or removes, with the damping table).
fn touched(line: &str) -> bool {
    [
        "name =",
        "damping_ratios",
        "kind = \"physical\"",
        "kind = \"identified\"",
        "resistance_ohm",
        "capacitance_f = 7.89e-9     #",
        "corner_hz",
        "volts_per_tip_metre",
    ]
    .iter()
    .any(|k| line.starts_with(k))
        || ["first_mode_hz", "source =", "amplitude_m = 0.00", "amplitude_m = 7.0", "kind = \"sine\""]
            .iter()
            .any(|k| line.contains(k))
}

#[test]
fn a_fit_keeps_every_comment_and_untouched_line_and_writes_exact_values() {
    let original = format!("{}{BODY}", old_block());
    assert!(parse_profile(&original, Path::new("edit_me.toml")).is_ok(), "the test profile loads");
    let values = FittedValues {
        name: Some("fitted".into()),
        first_mode_hz: Some(3.590_123_456_789_123),
        calibration_source: Some("avc-tui fit (test)".into()),
        zeta1: Some(0.005_741_512_345_678_9),
        corner_hz: Some(2.763_456_789_012_3),
        volts_per_tip_metre: Some(1_505.312_345_678_9),
        base_amplitude_m: Some(7.022_312_345e-5),
        joint_acceleration_deg_s2: None,
        lambda: Some((1.1234567890123, 0.81234567890123, format!("{LAMBDA_NOTE} (test)"))),
    };
    let edited = edit_profile(&original, &values).expect("edit");
    let text = edited.body.clone();

    // Untouched lines, comments and blank lines: byte for byte, in order, and
    // nothing else, once the damping table (and its comment) is left out.
    let damping = BODY.find("# The free decay").expect("damping comment");
    let after = BODY[damping..].find("\n\n").expect("end of the damping table") + damping + 2;
    let expected: Vec<&str> =
        BODY[..damping].lines().chain(BODY[after..].lines()).filter(|l| !touched(l)).collect();
    let lambda_lines = ["lambda_re", "lambda_img", LAMBDA_NOTE];
    let got: Vec<&str> =
        text.lines().filter(|l| !touched(l) && !lambda_lines.iter().any(|k| l.starts_with(k))).collect();
    assert_eq!(got, expected, "{text}");
    assert!(!text.contains("[calibration.damping]") && !text.contains("The free decay"), "{text}");
    assert!(text.contains("# This comment introduces [controller] and stays.\n[controller]"), "{text}");

    // Touched lines keep their spacing and trailing comments.
    for line in [
        "name = \"fitted\"",
        "damping_ratios = [ 0.0057415123456789 ,  0.01, 0.01 ]   # mode 1 replaced by the calibration",
        "first_mode_hz    =   3.590123456789123   # the bench's",
        "source = \"avc-tui fit (test)\"",
        "kind = \"identified\"",
        "excitation = { kind = \"sine\",   frequency_hz = 3.59, amplitude_m = 7.022312345e-5 }   # inline, odd spacing",
        "amplitude_m = 7.022312345e-5         # the shaker's",
    ] {
        assert!(text.lines().any(|l| l == line), "no line `{line}` in\n{text}");
    }
    // The constant-acceleration sweep's amplitude is not the base amplitude.
    assert!(text.contains("amplitude_m = 0.001, constant_acceleration_m_s2 = 0.5 }"), "{text}");
    assert!(!text.contains("resistance_ohm"), "the physical circuit's R goes: {text}");

    // The values parse back exactly.
    let p = parse_profile(&text, Path::new("fitted.toml")).expect("the edited profile loads");
    assert_eq!(p.name, "fitted");
    assert_eq!(p.link.damping_ratios, vec![0.005_741_512_345_678_9, 0.01, 0.01]);
    let cal = p.calibration.as_ref().expect("calibration");
    assert_eq!(cal.first_mode_hz, Some(3.590_123_456_789_123));
    assert_eq!(cal.damping, None);
    assert_eq!(
        p.sensor_circuit,
        SensorCircuit::Identified {
            corner_hz: 2.763_456_789_012_3,
            volts_per_tip_metre: 1_505.312_345_678_9
        }
    );
    assert_eq!((p.model.lambda_re, p.model.lambda_img), (Some(1.1234567890123), Some(0.81234567890123)));
    let amplitudes: Vec<f64> = p
        .experiments
        .iter()
        .map(|e| match e.excitation {
            Excitation::Sine { amplitude_m, .. } | Excitation::SteppedSine { amplitude_m, .. } => amplitude_m,
            _ => f64::NAN,
        })
        .collect();
    assert_eq!(amplitudes, vec![7.022_312_345e-5, 7.022_312_345e-5, 0.001]);

    // What it says it wrote is what stands in the file, and parses back to
    // the values given.
    let keys: Vec<&str> = edited.written.iter().map(|w| w.key.as_str()).collect();
    assert_eq!(
        keys,
        [
            "name",
            "calibration.first_mode_hz",
            "calibration.source",
            "link.damping_ratios[0]",
            "sensor_circuit.kind",
            "sensor_circuit.corner_hz",
            "sensor_circuit.volts_per_tip_metre",
            "experiment[0].excitation.amplitude_m",
            "experiment[1].excitation.amplitude_m",
            "model.lambda_re",
            "model.lambda_img"
        ]
    );
    let number = |key: &str| -> f64 {
        let w = edited.written.iter().find(|w| w.key == key).expect(key);
        w.text.parse().unwrap_or_else(|_| panic!("{key} = {} is a number", w.text))
    };
    assert_eq!(number("calibration.first_mode_hz"), 3.590_123_456_789_123);
    assert_eq!(number("link.damping_ratios[0]"), 0.005_741_512_345_678_9);
    assert_eq!(number("sensor_circuit.corner_hz"), 2.763_456_789_012_3);
    assert_eq!(number("experiment[1].excitation.amplitude_m"), 7.022_312_345e-5);
    assert_eq!(number("model.lambda_img"), 0.81234567890123);

    // The header: the new block replaces the old one, which is gone.
    let header = provenance_block("0.1.0: test", PROVENANCE_RECORDINGS, &["a line".into()], &edited.written);
    let full = edited.with_header(&header);
    assert!(full.starts_with(SIGNATURE), "{full}");
    assert_eq!(full.matches(SIGNATURE).count(), 1, "{full}");
    assert_eq!(full.matches(PROVENANCE_END).count(), 1, "{full}");
    assert!(!full.contains("0.0061"), "the old block's values are gone: {full}");
    assert!(full.contains("#   link.damping_ratios[0]: 0.0057415123456789\n"), "{full}");
    assert!(full.contains("#   sensor_circuit.corner_hz: 2.7634567890123\n"), "{full}");
    // Edited again (a profile fitted twice), the body is unchanged and one
    // block stands on top.
    let again = edit_profile(&full, &values).expect("edit again");
    assert_eq!(again.body, edited.body);
    assert_eq!(strip_provenance(&full), edited.body);
}

#[test]
fn a_value_the_profile_cannot_hold_is_refused_and_nothing_is_made_up() {
    let nan = FittedValues { zeta1: Some(f64::NAN), ..FittedValues::default() };
    let e = edit_profile(BODY, &nan).expect_err("NaN");
    assert!(e.to_string().contains("link.damping_ratios[0] = NaN: not a finite number"), "{e}");
    // A corner alone cannot make a physical circuit identified.
    let corner = FittedValues { corner_hz: Some(2.0), ..FittedValues::default() };
    let e = edit_profile(BODY, &corner).expect_err("corner alone");
    assert!(e.to_string().contains("identified sensor circuit"), "{e}");
    // No [robot] table to hold a joint acceleration.
    let robot = FittedValues { joint_acceleration_deg_s2: Some(500.0), ..FittedValues::default() };
    assert!(edit_profile(BODY, &robot).expect_err("no robot").to_string().contains("[robot]"));
    // No values: the text unchanged.
    assert_eq!(edit_profile(BODY, &FittedValues::default()).expect("nothing").body, BODY);
}

/// `fit --figures --free none` over a profile fitted before: the values it
/// takes are the profile's own, so the body comes out byte for byte and only
/// the provenance block is new; fitted again from that output, one block
/// stands on top. A value set by `--start` is written exactly and said.
#[test]
fn a_figures_fit_replaces_the_provenance_of_a_fitted_profile_and_keeps_its_body() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let figures = root.join("profiles/data/paper_figures.toml");
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |profile: &Path, out: &Path, extra: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_avc-tui"))
            .args(["fit", "--figures"])
            .arg(&figures)
            .arg("--profile")
            .arg(profile)
            .args(["--values-from", "bench_shaker", "--take", "zeta1,base_amplitude_m,volts_per_tip_metre"])
            .args(["--free", "none"])
            .args(extra)
            .arg("--out")
            .arg(out)
            .output()
            .expect("run avc-tui fit --figures");
        assert!(
            o.status.success(),
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        std::fs::read_to_string(out).expect("written")
    };
    let shipped_path = root.join("profiles/bench_dspace.toml");
    let shipped = std::fs::read_to_string(&shipped_path).expect("bench_dspace");
    assert!(shipped.starts_with(SIGNATURE), "the shipped profile carries a block to replace");
    // Its data files are relative to it: the copy sits beside nothing, and
    // bench_dspace has none.
    let copy = dir.path().join("dspace.toml");
    std::fs::write(&copy, &shipped).expect("copy");
    let once = run(&copy, &dir.path().join("once.toml"), &[]);
    assert_eq!(
        strip_provenance(&once),
        strip_provenance(&shipped),
        "the body is the shipped one, byte for byte"
    );
    assert_eq!(once.matches(SIGNATURE).count(), 1, "{once}");
    assert!(!once.contains("# written into this profile:"), "nothing changed, nothing written: {once}");
    let twice =
        run(&dir.path().join("once.toml"), &dir.path().join("twice.toml"), &["--start", "zeta1=0.0061234"]);
    assert_eq!(twice.matches(SIGNATURE).count(), 1, "{twice}");
    assert_eq!(twice.matches(PROVENANCE_END).count(), 1, "{twice}");
    assert!(twice.contains("#   link.damping_ratios[0]: 0.0061234\n"), "{twice}");
    assert!(twice.contains("zeta1                      0.0061234    set by --start"), "{twice}");
    let p = parse_profile(&twice, &dir.path().join("twice.toml")).expect("loads");
    assert_eq!(p.link.damping_ratios[0], 0.0061234);
    // Only the ζ₁ line differs from the shipped body.
    let (a, b) = (strip_provenance(&shipped), strip_provenance(&twice));
    let differ: Vec<(&str, &str)> = a.lines().zip(b.lines()).filter(|(x, y)| x != y).collect();
    assert_eq!(a.lines().count(), b.lines().count());
    assert_eq!(differ.len(), 1, "{differ:?}");
    assert!(differ[0].1.starts_with("damping_ratios = [0.0061234,"), "{differ:?}");
}
