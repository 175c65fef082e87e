//! The shipped profiles load and validate cleanly, and so do the fault-free
//! versions of the additions the bad-profile corpus makes (an experiment plan,
//! a robot mount, a dSPACE chain, an identified sensor circuit), so that each
//! corpus file fails for its one fault only.

use std::path::{Path, PathBuf};

use avc_tui::profile::load::parse_profile;
use avc_tui::profile::{load_profile, Chain, ExperimentKind, SensorCircuit};

const SHIPPED: &str = include_str!("fixtures/reference_bench.toml");

/// The plan appended by the experiment cases of tests/bad_profiles.
const PLAN: &str = r#"
[[experiment]]
name = "settling"
kind = "settling"
kp = [0.0, 120.0, 240.0]
excitation = { kind = "sine", frequency_hz = 3.59, amplitude_m = 0.002 }
criterion = { on = "relative_tip", band_m = 0.00035 }
excite_s = 10.0
record_s = 30.0
stop_phases = 4

[[experiment]]
name = "decrease"
kind = "sustained"
kp = [0.0, 520.0, 1040.0]
excitation = { kind = "sine", frequency_hz = 3.59, amplitude_m = 0.002 }
excite_s = 10.0
record_s = 5.0

[[experiment]]
name = "frf"
kind = "sweep"
kp = [0.0, 250.0, 520.0, 1040.0]
excitation = { kind = "stepped_sine", start_hz = 1.5, stop_hz = 6.75, steps = 22, dwell_s = 4.0, settle_s = 2.0, amplitude_m = 0.001 }
csv_rate_hz = 200.0
"#;

/// The robot mount and impulse experiment appended by the robot cases.
const ROBOT: &str = r#"
[robot]
model = "kuka_iiwa7_r800"
mount_joints_deg = [0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0]
bending_axis_flange = [1.0, 0.0, 0.0]
joint_acceleration_deg_s2 = 500.0

[[experiment]]
name = "impulse"
kind = "settling"
kp = [0.0, 340.0]
excitation = { kind = "joint_move", joint = 1, angle_deg = 10.0, velocity_deg_s = 98.0 }
criterion = { on = "sensor_voltage", band_v = 0.05 }
record_s = 20.0
"#;

const DSPACE_CHAIN: &str = "[chain]\nkind = \"dspace\"\ninput_range_v = 10.0\nadc_bits = 16\n\
                            output_max_v = 10.0\ndriver_gain_v_per_v = 35.0\n";

fn shipped_profiles() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("profiles/ exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_shipped_profile_loads_by_path_and_by_name() {
    let files = shipped_profiles();
    assert!(!files.is_empty(), "no profiles/*.toml");
    let mut failures = Vec::new();
    for file in &files {
        if let Err(e) = load_profile(file.to_str().expect("utf-8 path")) {
            failures.push(format!("{}: {e}", file.display()));
        }
        let stem = file.file_stem().expect("stem").to_string_lossy().into_owned();
        match avc_tui::profile::resolve_profile_path(&stem) {
            Ok(found) if found.file_name() == file.file_name() => {}
            other => failures.push(format!("name {stem:?} resolves to {other:?}")),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn bench_shaker_reads_as_written() {
    let p = load_profile("bench_shaker").expect("bench_shaker is good");
    assert_eq!(p.link.length_m, 0.272);
    assert_eq!(p.patches[1].start_m, 0.0);
    assert_eq!(p.model.modes, 1);
    assert!(matches!(
        p.sensor_circuit,
        SensorCircuit::Identified { corner_hz, volts_per_tip_metre } if corner_hz == 2.763 && volts_per_tip_metre == 1507.6
    ));
    assert!(matches!(&p.chain, Chain::Rpi(r) if r.spi_clock_hz == 1.35e6 && r.pwm_steps == 1000));
}

#[test]
fn corpus_additions_are_good_without_their_fault() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_profiles/good.toml");
    let plan = format!("{SHIPPED}{PLAN}");
    let p = parse_profile(&plan, &path).expect("plan is good");
    assert_eq!(p.experiments.len(), 3);
    assert_eq!(p.experiments[2].kind, ExperimentKind::Sweep);
    parse_profile(&format!("{SHIPPED}{ROBOT}"), &path).expect("robot mount is good");

    let chain_at = SHIPPED.find("[chain]").expect("shipped profile has [chain]");
    let dspace = format!("{}{DSPACE_CHAIN}", &SHIPPED[..chain_at]);
    parse_profile(&dspace, &path).expect("dSPACE chain is good");

    let circuit_at = SHIPPED.find("[sensor_circuit]").expect("shipped profile has [sensor_circuit]");
    let circuit_end = circuit_at + SHIPPED[circuit_at..].find("\n[").expect("a table follows");
    let physical = format!(
        "{}[sensor_circuit]\nkind = \"physical\"\nresistance_ohm = 15.0e6\ncapacitance_f = 7.89e-9\n{}",
        &SHIPPED[..circuit_at],
        &SHIPPED[circuit_end..]
    );
    parse_profile(&physical, &path).expect("physical circuit is good");
}

#[test]
fn every_shipped_profile_builds_its_model() {
    for file in shipped_profiles() {
        let p = load_profile(&file.display().to_string()).expect("loads");
        let m = avc_tui::model::build::build_model(&p).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert!((m.first().frequency_hz - 3.59).abs() < 1e-9, "{}", file.display());
        assert_eq!(m.modes.len(), p.model.modes);
    }
}
