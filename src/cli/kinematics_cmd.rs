//! `avc-tui kinematics`: the KUKA iiwa 7 R800 model from the command line —
//! forward kinematics of a joint vector, the flange path of a recorded joints
//! CSV (section 3.4), the joint-rate check of the excitation circles (section
//! 3.3) and the validation helix as a joints CSV.
//!
//! Bad joint angles, files or motion parameters exit with status 2
//! ([`super::UsageError`]); a circle the robot cannot perform exits with 1
//! after the table has been printed.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use serde::Serialize;

use avc_tui::profile::load_profile;
use avc_tui::report::{check_not_input, OutputFile, OwnMark, SIGNATURE};
use avc_tui::robot::joints_csv::{joints_csv_text, read_joints_csv, PATH_CSV_HEADER};
use avc_tui::robot::motion::{check_circle_frequency, HelixPath};
use avc_tui::robot::trajectory::track_path;
use avc_tui::robot::{
    circle_motion, flange_pose, joints_from_deg, limits, rpy_from_rotation, RobotError, RobotMount, JOINTS,
};

use super::UsageError;

#[derive(Debug, Args)]
pub struct KinematicsArgs {
    #[command(subcommand)]
    pub command: KinematicsCommand,
}

#[derive(Debug, Subcommand)]
pub enum KinematicsCommand {
    /// Flange position and orientation for seven joint angles (Eq 20–21).
    Fk(FkArgs),
    /// Flange path of a recorded joints CSV (time_s + 7 angles in degrees).
    Path(PathArgs),
    /// Radius and peak joint rates of the constant-acceleration circles.
    Circle(CircleArgs),
    /// Joint angles along the validation helix (section 3.4), as a joints CSV.
    Helix(HelixArgs),
}

#[derive(Debug, Args)]
pub struct FkArgs {
    /// The seven joint angles in degrees, joint 1 first, comma separated (e.g. 0,30,0,-60,0,90,0).
    #[arg(long, value_name = "Q1,…,Q7", value_delimiter = ',', allow_hyphen_values = true, required = true)]
    pub deg: Vec<f64>,
    /// Print `{"position", "rotation", "rpy_deg"}` as JSON: metres and matrix
    /// entries rounded to 12 decimal places, degrees to 9 (a zero is 0.0).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct PathArgs {
    /// Joints CSV as exported from the KUKA Sunrise Workbench.
    #[arg(long)]
    pub joints: PathBuf,
    /// Write the path here (CSV: time_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg); stdout if absent.
    /// Written atomically; an existing FILE is replaced only if avc-tui wrote
    /// it (its first line is `# written by avc-tui …`), else refused (exit 2).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CircleArgs {
    /// Profile whose `[robot]` table gives the mount (default: the built-in mount pose).
    /// A NAME is looked up in $AVC_PROFILES, ./profiles, then among the built-in profiles; or a .toml path.
    #[arg(long, short)]
    pub profile: Option<String>,
    /// Circle frequencies, Hz, comma separated (e.g. 3.59,4).
    #[arg(
        long,
        value_name = "HZ,…",
        value_delimiter = ',',
        allow_hyphen_values = true,
        default_value = "1.5,3.59,6.75"
    )]
    pub frequency: Vec<f64>,
    /// Radius at the reference frequency, m.
    #[arg(long, default_value_t = 0.0015, allow_negative_numbers = true)]
    pub radius_at_ref: f64,
    /// Reference frequency, Hz.
    #[arg(long, default_value_t = 3.59, allow_negative_numbers = true)]
    pub ref_frequency: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct HelixArgs {
    /// Output joints CSV. Written atomically; an existing FILE is replaced
    /// only if avc-tui wrote it (its first line is `# written by avc-tui …`),
    /// else refused (exit 2).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Profile whose `[robot]` table gives the start pose (default: the built-in mount pose).
    /// A NAME is looked up in $AVC_PROFILES, ./profiles, then among the built-in profiles; or a .toml path.
    #[arg(long, short)]
    pub profile: Option<String>,
    /// Helix radius, m.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub radius: f64,
    /// Rise per turn, m.
    #[arg(long, default_value_t = 0.02, allow_negative_numbers = true)]
    pub rise_per_turn: f64,
    /// Number of turns.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub turns: f64,
    /// Duration, s.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Rows per second in the CSV.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub rate: f64,
}

pub fn run(args: &KinematicsArgs) -> anyhow::Result<()> {
    match &args.command {
        KinematicsCommand::Fk(a) => fk(a),
        KinematicsCommand::Path(a) => path(a),
        KinematicsCommand::Circle(a) => circle(a),
        KinematicsCommand::Helix(a) => helix(a),
    }
}

fn usage(e: RobotError) -> anyhow::Error {
    UsageError(e.to_string()).into()
}

#[derive(Serialize)]
struct FkJson {
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
    rpy_deg: [f64; 3],
}

fn fk(args: &FkArgs) -> anyhow::Result<()> {
    if args.deg.len() != JOINTS {
        return Err(UsageError(format!(
            "--deg takes the {JOINTS} joint angles in degrees, comma separated (e.g. 0,30,0,-60,0,90,0); got {}",
            args.deg.len()
        ))
        .into());
    }
    let mut deg = [0.0; JOINTS];
    deg.copy_from_slice(&args.deg);
    let q = joints_from_deg(&deg);
    limits::check_range(&q, None).map_err(usage)?;
    let pose = flange_pose(&q);
    let p = pose.translation.vector;
    let r = pose.rotation.matrix();
    let rpy = rpy_from_rotation(r);
    let rows: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)]));
    if args.json {
        // Rounded (see `decimals`): the pose's own rounding error, 1e-16 in
        // place of a zero, is not printed as a value.
        let out = FkJson {
            position: [p.x, p.y, p.z].map(|v| decimals(v, 12)),
            rotation: rows.map(|r| r.map(|v| decimals(v, 12))),
            rpy_deg: rpy.to_deg().map(|v| decimals(v, 9)),
        };
        outln!("{}", avc_tui::report::json::to_string_pretty(&out)?);
        return Ok(());
    }
    let [roll, pitch, yaw] = rpy.to_deg().map(tidy);
    let rows = rows.map(|r| r.map(tidy));
    outln!("flange position (m): x = {:.6}  y = {:.6}  z = {:.6}", tidy(p.x), tidy(p.y), tidy(p.z));
    outln!("orientation (deg), R = Rz(yaw)·Ry(pitch)·Rx(roll) (KUKA A = yaw, B = pitch, C = roll):");
    outln!("  roll = {roll:.6}  pitch = {pitch:.6}  yaw = {yaw:.6}");
    if rpy.is_gimbal_locked() {
        outln!("  (pitch at ±90°: only yaw ∓ roll is defined; roll set to 0)");
    }
    outln!("rotation matrix:");
    for row in rows {
        outln!("  [{:>10.6} {:>10.6} {:>10.6}]", row[0], row[1], row[2]);
    }
    Ok(())
}

/// Rounding residue (|v| < 1e-12) printed as 0 rather than "-0.000000".
/// `v` rounded to `n` decimal places (the nearest double to the decimal
/// shown by `{:.n$}`): `fk --json` gives metres and matrix entries to 1e-12
/// and angles to 1e-9 degrees, well above the kinematics' own error
/// (about 1e-16 m) and far below anything a bench can resolve, so a zero
/// prints as 0.0 and 0.214 as 0.214.
fn decimals(v: f64, n: usize) -> f64 {
    let r: f64 = format!("{v:.n$}").parse().unwrap_or(v);
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn tidy(v: f64) -> f64 {
    if v.abs() < 1e-12 {
        0.0
    } else {
        v
    }
}

fn path(args: &PathArgs) -> anyhow::Result<()> {
    if let Some(out) = &args.out {
        check_not_input("--out", out, &[("--joints", &args.joints)]).map_err(super::fit_cmd::output_error)?;
    }
    let out_file = args.out.as_deref().map(check_out).transpose()?;
    let samples = read_joints_csv(&args.joints).map_err(usage)?;
    let points = samples.end_effector_path();
    match (&args.out, &out_file) {
        (Some(out), Some(out_file)) => {
            let mut text =
                format!("{SIGNATURE} {}: kinematics path\n{PATH_CSV_HEADER}\n", env!("CARGO_PKG_VERSION"));
            for p in &points {
                text.push_str(&p.csv_row());
                text.push('\n');
            }
            out_file.write(&text).map_err(super::fit_cmd::output_error)?;
            let (first, last) = (points[0], points[points.len() - 1]);
            outln!(
                "{} rows, t = {} … {} s; flange from ({:.4}, {:.4}, {:.4}) to ({:.4}, {:.4}, {:.4}) m; written to {}",
                points.len(),
                first.time_s,
                last.time_s,
                first.position_m[0],
                first.position_m[1],
                first.position_m[2],
                last.position_m[0],
                last.position_m[1],
                last.position_m[2],
                super::shown(out)
            );
        }
        _ => {
            outln!("{PATH_CSV_HEADER}");
            for p in &points {
                outln!("{}", p.csv_row());
            }
        }
    }
    Ok(())
}

fn mount_of(profile: Option<&str>) -> anyhow::Result<RobotMount> {
    let Some(name) = profile else {
        return Ok(RobotMount::default());
    };
    let p = load_profile(name)?;
    let robot = p.robot.ok_or_else(|| UsageError(format!("profile \"{name}\" has no [robot] table")))?;
    RobotMount::from_profile(&robot).map_err(usage)
}

#[derive(Serialize)]
struct CircleRow {
    frequency_hz: f64,
    radius_m: f64,
    centripetal_m_s2: f64,
    feasible: bool,
    peak_rate_percent: Option<[f64; JOINTS]>,
    refusal: Option<String>,
}

fn circle(args: &CircleArgs) -> anyhow::Result<()> {
    let mount = mount_of(args.profile.as_deref())?;
    let robot = mount.to_profile();
    for &f in &args.frequency {
        check_circle_frequency(f).map_err(usage)?;
    }
    check_circle_frequency(args.ref_frequency).map_err(|e| UsageError(format!("--ref-frequency: {e}")))?;
    // A circle wider than the arm can reach is bad input, found before any
    // row: the table's REFUSED rows are for circles within reach that the
    // joints cannot follow.
    let num = avc_tui::profile::validate::display_number;
    if !(args.radius_at_ref > 0.0 && args.radius_at_ref <= CIRCLE_MAX_RADIUS_M) {
        return Err(UsageError(format!(
            "--radius-at-ref {} m: must be > 0 and at most {CIRCLE_MAX_RADIUS_M} m (the arm reaches 0.8 m)",
            num(args.radius_at_ref)
        ))
        .into());
    }
    for &f in &args.frequency {
        let r = avc_tui::robot::circle_radius_m(f, args.radius_at_ref, args.ref_frequency);
        if r > CIRCLE_MAX_RADIUS_M {
            return Err(UsageError(format!(
                "--radius-at-ref {} m at {} Hz: the circle at {} Hz has a radius of {} m, more than \
                 {CIRCLE_MAX_RADIUS_M} m (the arm reaches 0.8 m)",
                num(args.radius_at_ref),
                num(args.ref_frequency),
                num(f),
                num(r)
            ))
            .into());
        }
    }
    let mut rows = Vec::new();
    for &f in &args.frequency {
        // Two periods of fade-in and three at full radius cover the peak rates.
        let radius = avc_tui::robot::circle_radius_m(f, args.radius_at_ref, args.ref_frequency);
        let centripetal = (std::f64::consts::TAU * f).powi(2) * radius;
        match circle_motion(&robot, f, args.radius_at_ref, args.ref_frequency, 5.0 / f) {
            Ok(m) => rows.push(CircleRow {
                frequency_hz: f,
                radius_m: radius,
                centripetal_m_s2: centripetal,
                feasible: true,
                peak_rate_percent: Some(m.joint_rates().percent_of_limit),
                refusal: None,
            }),
            Err(e @ RobotError::InvalidParameter { .. }) => return Err(usage(e)),
            Err(e) => rows.push(CircleRow {
                frequency_hz: f,
                radius_m: radius,
                centripetal_m_s2: centripetal,
                feasible: false,
                peak_rate_percent: None,
                refusal: Some(e.to_string()),
            }),
        }
    }
    if args.json {
        outln!("{}", avc_tui::report::json::to_string_pretty(&rows)?);
    } else {
        outln!(
            "circle in the world x–z plane, r(f) = {} m · ({} Hz / f)²",
            args.radius_at_ref,
            args.ref_frequency
        );
        outln!("peak joint rate as % of the Table 1 maximum:");
        outln!("  f (Hz)  r (mm)  a (m/s²)     J1     J2     J3     J4     J5     J6     J7");
        for r in &rows {
            out!("  {:>6.3}  {:>6.3}  {:>8.4}", r.frequency_hz, r.radius_m * 1e3, r.centripetal_m_s2);
            match (&r.peak_rate_percent, &r.refusal) {
                (Some(p), _) => {
                    for v in p {
                        out!("  {v:>5.1}");
                    }
                    outln!();
                }
                (None, Some(msg)) => outln!("  REFUSED: {msg}"),
                (None, None) => outln!(),
            }
        }
    }
    if let Some(bad) = rows.iter().find(|r| !r.feasible) {
        anyhow::bail!("the robot cannot perform the circle at {} Hz", bad.frequency_hz);
    }
    Ok(())
}

/// Largest circle radius, m: half the iiwa 7 R800's 0.8 m reach, so that the
/// circle's diameter fits inside it.
const CIRCLE_MAX_RADIUS_M: f64 = 0.4;

/// Longest helix, s, and fastest row rate, Hz (the robot motions' own 1 kHz);
/// at most 10⁶ rows (about 150 MB of CSV).
const HELIX_MAX_S: f64 = 3600.0;
const HELIX_MAX_RATE_HZ: f64 = 1000.0;
const HELIX_MAX_ROWS: f64 = 1e6;

fn helix(args: &HelixArgs) -> anyhow::Result<()> {
    let num = avc_tui::profile::validate::display_number;
    let (duration, rate) = (num(args.duration), num(args.rate));
    if !(args.duration > 0.0 && args.duration <= HELIX_MAX_S) {
        return Err(UsageError(format!("--duration {duration}: must be in (0, {HELIX_MAX_S}] s")).into());
    }
    if !(args.rate > 0.0 && args.rate <= HELIX_MAX_RATE_HZ) {
        return Err(UsageError(format!("--rate {rate}: must be in (0, {HELIX_MAX_RATE_HZ}] Hz")).into());
    }
    if args.duration * args.rate > HELIX_MAX_ROWS {
        let rows = HELIX_MAX_ROWS;
        return Err(
            UsageError(format!("--duration {duration} × --rate {rate}: at most {rows:e} rows")).into()
        );
    }
    let out_file = check_out(&args.out)?;
    let mount = mount_of(args.profile.as_deref())?;
    let path = HelixPath::new(
        flange_pose(&mount.joints),
        args.radius,
        args.rise_per_turn,
        args.turns,
        args.duration,
    )
    .map_err(usage)?;
    let traj = track_path(&path, &mount.joints, args.rate).map_err(usage)?;
    let report = traj.check_limits().map_err(usage)?;
    let times: Vec<f64> = (0..traj.joints.len()).map(|k| k as f64 / args.rate).collect();
    let text = format!(
        "{SIGNATURE} {}: kinematics helix\n{}",
        env!("CARGO_PKG_VERSION"),
        joints_csv_text(&times, &traj.joints)
    );
    out_file.write(&text).map_err(super::fit_cmd::output_error)?;
    let (j, pct) = report.worst();
    outln!(
        "{} rows over {} s written to {}; peak joint rate {pct:.1} % of limit (joint {j})",
        times.len(),
        args.duration,
        super::shown(&args.out)
    );
    Ok(())
}

/// `--out FILE` checked before any work: a new file, or one avc-tui wrote
/// (replaced atomically, nothing kept), in a directory that exists or can be
/// made (exit 2 otherwise, nothing written).
fn check_out(path: &Path) -> anyhow::Result<OutputFile> {
    OutputFile::check("--out", path, OwnMark::Signature, false).map_err(super::fit_cmd::output_error)
}
