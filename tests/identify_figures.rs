//! Fitting to published figures (`avc-tui fit --figures`): the fit recovers
//! known constants from figures made by simulation with those constants; a
//! figure that does not fix a parameter is warned about; bad figures files
//! are refused with `file:line:` and the field, exit 2, nothing written.

#[path = "support/xml.rs"]
mod xml;
use std::path::Path;
use std::process::Command;
use xml::{parse_xml, Element};

use avc_tui::identify::figures::{
    applicable, current_values, evaluate, fit_figures, FigureSet, FiguresOptions, Unknown, Values,
};
use avc_tui::profile::load::load_profile;
use avc_tui::profile::{Excitation, Profile};

fn avc_tui() -> Command {
    Command::new(env!("CARGO_BIN_EXE_avc-tui"))
}

/// bench_shaker with a cheaper plan: two stop phases, 30 s of excitation
/// (4 time constants of the slowest ζ used here), a 2 s steady window.
fn cheap_shaker() -> Profile {
    let mut p = load_profile("bench_shaker").expect("bench_shaker");
    for e in &mut p.experiments {
        e.excite_s = Some(30.0);
        match e.excitation {
            Excitation::Sine { .. } if e.stop_phases.is_some() => {
                e.stop_phases = Some(2);
                e.record_s = Some(40.0);
            }
            _ => e.record_s = Some(2.0),
        }
    }
    p
}

/// A figures file with these figures and placeholder values.
fn figures_text(figs: &[(&str, &str, &str, &str, f64)]) -> String {
    let mut s = String::new();
    for (id, quantity, unit, chain, kp) in figs {
        s.push_str(&format!(
            "[[figure]]\nid = \"{id}\"\nquantity = \"{quantity}\"\nvalue = 1.0\nunit = \"{unit}\"\n\
             bench = \"shaker\"\nchain = \"{chain}\"\nkp = {kp:?}\nsource = \"made by simulation in this test\"\n\n"
        ));
    }
    s
}

/// Figures simulated with `truth`, then a fit from the profile's own values
/// must give `truth` back.
#[test]
fn the_figures_fit_recovers_known_constants_from_simulated_figures() {
    let profile = cheap_shaker();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
    let text = figures_text(&[
        ("f1", "natural_frequency", "Hz", "rpi", 0.0),
        ("settle0", "settling_time", "s", "rpi", 0.0),
        ("amp0", "sensor_amplitude", "V", "rpi", 0.0),
        ("gamma", "gamma_v", "mm/V", "rpi", 0.0),
        ("corner", "sensor_corner", "Hz", "rpi", 0.0),
    ]);
    let placeholder = FigureSet::parse(&text, Path::new("made.toml")).expect("figures parse");
    let start = current_values(&profile).expect("values");
    // The truth: every unknown 15–30 % away from the profile's values.
    let mut truth: Values = start.clone();
    truth.insert(Unknown::Zeta1, 0.0072);
    truth.insert(Unknown::BaseAmplitude, 5.6e-5);
    truth.insert(Unknown::Sensitivity, 1300.0);
    truth.insert(Unknown::Corner, 3.3);
    let (figs, _) = applicable(&profile, &placeholder);
    assert_eq!(figs.len(), 5);
    let made = evaluate(&profile, &dir, &figs, &truth).expect("simulate the figures");
    // Independent check of two of them: γ_v = 1/(S·f/√(f² + f_c²)) at 3.59 Hz
    // = 1/(1300 · 3.59/√(3.59² + 3.3²)) = 1/(1300 · 0.73623) = 1.0449 mm/V.
    let gamma = made.iter().find(|r| r.id == "gamma").expect("gamma").simulated;
    assert!((gamma - 1.0449).abs() < 1e-3, "γ_v {gamma}");
    // The uncontrolled decay from A₀ to the band takes ln(A₀/b)/(ζω); A₀ is
    // the steady amplitude the sensor figure saw: A₀ = V/(S·0.73623).
    let amp = made.iter().find(|r| r.id == "amp0").expect("amp").simulated;
    let a0 = amp / (1300.0 * 0.73623);
    let t_expected = (a0 / 0.00035).ln() / (0.0072 * std::f64::consts::TAU * 3.59);
    let settle = made.iter().find(|r| r.id == "settle0").expect("settle").simulated;
    assert!((settle / t_expected - 1.0).abs() < 0.02, "settling {settle} s vs {t_expected} s");

    let mut with_values = String::new();
    for (block, r) in text.split("[[figure]]\n").skip(1).zip(&made) {
        with_values.push_str("[[figure]]\n");
        with_values.push_str(&block.replace("value = 1.0", &format!("value = {:?}", r.simulated)));
    }
    let set = FigureSet::parse(&with_values, Path::new("made.toml")).expect("figures parse");
    let (figs, _) = applicable(&profile, &set);
    let free = vec![Unknown::Zeta1, Unknown::BaseAmplitude, Unknown::Sensitivity, Unknown::Corner];
    let fit =
        fit_figures(&profile, &dir, &figs, &FiguresOptions { free, start, max_iters: 150 }).expect("fit");
    for (u, tol) in [
        (Unknown::Zeta1, 0.02),
        (Unknown::BaseAmplitude, 0.02),
        (Unknown::Sensitivity, 0.01),
        (Unknown::Corner, 0.01),
    ] {
        let (got, want) = (fit.values[&u], truth[&u]);
        assert!((got / want - 1.0).abs() < tol, "{}: {got} vs {want} ({:?})", u.name(), fit.results);
    }
    for r in &fit.results {
        assert!(r.residual.abs() < 0.01, "{}: {:+.3} %", r.id, 100.0 * r.residual);
    }
    assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
}

/// γ_v alone fixes only S·|jω/(jω + ω_c)|: sensitivity and corner together
/// are not identifiable from it, and the fit says so.
#[test]
fn a_figure_that_fixes_only_a_combination_is_warned_about() {
    let profile = cheap_shaker();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
    let text =
        figures_text(&[("gamma", "gamma_v", "mm/V", "rpi", 0.0)]).replace("value = 1.0", "value = 0.9");
    let set = FigureSet::parse(&text, Path::new("g.toml")).expect("parse");
    let (figs, _) = applicable(&profile, &set);
    let start = current_values(&profile).expect("values");
    let free = vec![Unknown::Sensitivity, Unknown::Corner];
    let fit =
        fit_figures(&profile, &dir, &figs, &FiguresOptions { free, start, max_iters: 100 }).expect("fit");
    assert!(fit.results[0].residual.abs() < 1e-4, "{:?}", fit.results);
    let all = fit.warnings.join("\n");
    assert!(
        all.contains("volts_per_tip_metre") && all.contains("corner_hz") && all.contains("not identifiable"),
        "{all}"
    );
}

/// A search stopped by its iteration cap says it has not converged; one
/// that reaches its tolerance says it has.
#[test]
fn the_figures_fit_says_whether_it_converged() {
    let profile = cheap_shaker();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
    let text =
        figures_text(&[("gamma", "gamma_v", "mm/V", "rpi", 0.0)]).replace("value = 1.0", "value = 0.9");
    let set = FigureSet::parse(&text, Path::new("g.toml")).expect("parse");
    let (figs, _) = applicable(&profile, &set);
    let start = current_values(&profile).expect("values");
    let options =
        |max_iters| FiguresOptions { free: vec![Unknown::Sensitivity], start: start.clone(), max_iters };
    let capped = fit_figures(&profile, &dir, &figs, &options(3)).expect("fit");
    assert!(!capped.converged && capped.iterations == 3, "{capped:?}");
    assert!(capped.warnings.iter().any(|w| w.contains("did not converge") && w.contains("cap of 3")));
    let done = fit_figures(&profile, &dir, &figs, &options(500)).expect("fit");
    assert!(done.converged && done.iterations < 500, "{done:?}");
    assert!(done.warnings.iter().all(|w| !w.contains("converge")), "{:?}", done.warnings);
}

/// A figure for another bench or chain is not used, and says why.
#[test]
fn figures_for_another_bench_or_chain_do_not_apply() {
    let set =
        FigureSet::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/data/paper_figures.toml"))
            .expect("the committed figures load");
    let dspace = load_profile("bench_dspace").expect("bench_dspace");
    let (yes, no) = applicable(&dspace, &set);
    let ids: Vec<&str> = yes.iter().map(|f| f.id.as_str()).collect();
    assert!(ids.contains(&"settling_uncontrolled") && !ids.contains(&"gamma_v_uncontrolled"), "{ids:?}");
    assert!(no.iter().any(|(f, why)| f.id == "sensor_amplitude" && why.contains("rpi")), "{no:?}");
    assert!(
        no.iter().any(|(f, why)| f.id == "robot_settling_uncontrolled" && why.contains("robot")),
        "{no:?}"
    );
}

const GOOD: &str = "[[figure]]\nid = \"f1\"\nquantity = \"natural_frequency\"\nvalue = 3.59\nunit = \"Hz\"\n\
                    bench = \"shaker\"\nkp = 0.0\nsource = \"section 3.1\"\n";

/// Each bad file is refused with `file:line:` naming the field, exit 2, and
/// the --out file is not written.
#[test]
fn bad_figures_files_are_refused_with_file_line_and_field() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases: [(&str, String, usize, &str); 9] = [
        ("negative", GOOD.replace("value = 3.59", "value = -3.59"), 4, "figure \"f1\".value"),
        ("unit", GOOD.replace("unit = \"Hz\"", "unit = \"rad/s\""), 5, "figure \"f1\".unit"),
        ("bench", GOOD.replace("bench = \"shaker\"", "bench = \"car\""), 6, "figure \"f1\".bench"),
        ("kp", GOOD.replace("kp = 0.0", "kp = -1.0"), 7, "figure \"f1\".kp"),
        ("quantity", GOOD.replace("natural_frequency", "speed"), 3, "unknown variant `speed`"),
        ("unknown field", GOOD.replace("kp = 0.0", "kp = 0.0\ncolour = 1"), 8, "unknown field `colour`"),
        ("twice", format!("{GOOD}\n{GOOD}"), 11, "\"f1\" is given twice"),
        ("weight", GOOD.replace("kp = 0.0", "kp = 0.0\nweight = -2.0"), 8, "figure \"f1\".weight"),
        (
            "decrease at zero",
            GOOD.replace("natural_frequency", "percent_decrease")
                .replace("\"Hz\"", "\"%\"")
                .replace("3.59", "50.0"),
            7,
            "a decrease needs Kp > 0",
        ),
    ];
    for (name, text, line, field) in cases {
        let path = dir.path().join(format!("{}.toml", name.replace(' ', "_")));
        std::fs::write(&path, &text).expect("write");
        let out = dir.path().join("never.toml");
        let run = avc_tui()
            .args(["fit", "--profile", "bench_shaker", "--figures"])
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run avc-tui fit");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{name}: {stderr}");
        let at = format!("{}:{line}:", path.display());
        assert!(
            stderr.contains(&at) && stderr.contains(field),
            "{name}: expected `{at}` and `{field}` in {stderr}"
        );
        assert!(!out.exists(), "{name}: nothing may be written");
    }
}

/// --out refuses a file avc-tui did not write, before any simulation.
#[test]
fn the_figures_fit_does_not_overwrite_a_file_it_did_not_write() {
    let dir = tempfile::tempdir().expect("tempdir");
    let figures = dir.path().join("f.toml");
    std::fs::write(&figures, GOOD).expect("write");
    let out = dir.path().join("mine.toml");
    std::fs::write(&out, "name = \"mine\"\n").expect("write");
    let run = avc_tui()
        .args(["fit", "--profile", "bench_shaker", "--figures"])
        .arg(&figures)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run");
    assert_eq!(run.status.code(), Some(2), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(std::fs::read_to_string(&out).expect("read"), "name = \"mine\"\n");
}

/// The table of the paper's figures against the simulation (docs/results.md)
/// is what the figures evaluation gives on the committed profiles, row for row.
#[test]
fn the_results_figures_table_is_what_the_committed_profiles_give() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("docs/results.md")).expect("docs/results.md");
    let begin = "<!-- figures table: generated, checked by tests/identify_figures.rs -->\n";
    let from = readme.find(begin).expect("docs/results.md has the figures table") + begin.len();
    let to = from + readme[from..].find("<!-- end of figures table -->").expect("its end");
    let set = FigureSet::from_file(&root.join("profiles/data/paper_figures.toml")).expect("figures");
    let mut expected = avc_tui::identify::figures::MARKDOWN_HEADER.to_string();
    for name in ["bench_shaker", "bench_dspace", "kuka_impulse", "kuka_circle"] {
        let p = load_profile(name).expect("profile");
        let (figs, _) = applicable(&p, &set);
        let values = current_values(&p).expect("values");
        let results = evaluate(&p, &root.join("profiles"), &figs, &values).expect("evaluate");
        expected.push_str(&avc_tui::identify::figures::markdown_rows(name, &results));
    }
    assert_eq!(&readme[from..to], expected, "regenerate with `avc-tui fit --figures … --no-fit --markdown`");
}

/// `fit --figures --svg`: one marker per figure that applies (a filled
/// circle for the fitted-to one, a hollow diamond for the prediction), the
/// labels, title and axis label; it rewrites its own plot, refuses a file it
/// did not write, and writes nothing on a bad figures file.
#[test]
fn the_figures_svg_draws_each_figure_and_overwrites_only_its_own_plot() {
    let dir = tempfile::tempdir().expect("tempdir");
    let figures = dir.path().join("f.toml");
    // f1 (Hz, fitted to) and γ_v (a prediction) come from the model alone;
    // the robot figure does not apply to bench_shaker: no marker for it.
    let text = format!(
        "{GOOD}\n[[figure]]\nid = \"gamma\"\nquantity = \"gamma_v\"\nvalue = 0.0837\nunit = \"cm/V\"\n\
         bench = \"shaker\"\nchain = \"rpi\"\nkp = 0.0\nweight = 0.0\nsource = \"this test\"\n\n\
         [[figure]]\nid = \"robot\"\nquantity = \"natural_frequency\"\nvalue = 3.0\nunit = \"Hz\"\n\
         bench = \"robot\"\nkp = 0.0\nsource = \"this test\"\n"
    );
    std::fs::write(&figures, text).expect("write");
    let svg = dir.path().join("figures.svg");
    fn run(svg: &Path, figures: &Path) -> std::process::Output {
        avc_tui()
            .args(["fit", "--profile", "bench_shaker", "--no-fit", "--figures"])
            .arg(figures)
            .arg("--svg")
            .arg(svg)
            .output()
            .expect("run avc-tui fit")
    }
    for pass in ["new file", "its own plot again"] {
        let r = run(&svg, &figures);
        assert_eq!(r.status.code(), Some(0), "{pass}: {}", String::from_utf8_lossy(&r.stderr));
        assert!(String::from_utf8_lossy(&r.stdout).contains(&format!("wrote {}", svg.display())), "{pass}");
    }
    let doc = std::fs::read_to_string(&svg).expect("the plot");
    let els = parse_xml(&doc);
    assert_eq!(els[0].name, "svg");
    let markers: Vec<&Element> = els.iter().filter(|e| e.attr("class") == Some("dot-marker")).collect();
    let shapes: Vec<&str> = markers.iter().filter_map(|e| e.attr("data-shape")).collect();
    assert_eq!(shapes, ["circle", "diamond"], "one marker per applicable figure, fitted-to first");
    assert_eq!(markers[1].attr("fill"), Some("none"), "the prediction's marker is hollow");
    let texts: Vec<&str> = els.iter().filter(|e| e.name == "text").map(|e| e.text.as_str()).collect();
    let has = |s: &str| texts.iter().any(|t| t.contains(s));
    let figures_name = figures.display().to_string();
    for want in [
        "Profile \"bench_shaker\"",
        figures_name.as_str(),
        "residual, simulated / paper − 1 (%)",
        "f1, Kp 0",
        "gamma, Kp 0",
        "3.59 Hz → ",
        "0.0837 cm/V → ",
        "fitted to (weight > 0)",
        "prediction (weight 0, not fitted to)",
        "paper",
    ] {
        assert!(has(want), "no text `{want}` in {texts:?}");
    }
    assert!(!has("robot"), "a figure that does not apply is not drawn: {texts:?}");

    // A file avc-tui did not write is left as it is, before any simulation.
    let foreign = dir.path().join("mine.svg");
    std::fs::write(&foreign, "<svg>mine</svg>\n").expect("write");
    let r = run(&foreign, &figures);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--svg") && stderr.contains("mine.svg"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&foreign).expect("read"), "<svg>mine</svg>\n");

    // A bad figures file: exit 2 and no plot.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, GOOD.replace("value = 3.59", "value = -3.59")).expect("write");
    let never = dir.path().join("never.svg");
    let r = run(&never, &bad);
    assert_eq!(r.status.code(), Some(2), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(!never.exists(), "nothing may be written on bad input");
}

/// The fit states its final simplex, its standard errors from the local
/// curvature, and a second search from 10 % off the optimum. γ_v alone with
/// the sensitivity free: γ_v ∝ 1/S, so a 1 % error in the figure moves S by
/// exactly 1 % (d ln γ_v / d ln S = −1), and the restart finds the same S.
/// With the corner free too only S·|jω/(jω + ω_c)| is fixed: the restart
/// stops elsewhere along the valley, and the fit says so.
#[test]
fn the_figures_fit_states_its_simplex_errors_and_restart() {
    let profile = cheap_shaker();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
    let text =
        figures_text(&[("gamma", "gamma_v", "mm/V", "rpi", 0.0)]).replace("value = 1.0", "value = 0.9");
    let set = FigureSet::parse(&text, Path::new("g.toml")).expect("parse");
    let (figs, _) = applicable(&profile, &set);
    let start = current_values(&profile).expect("values");
    let one = fit_figures(
        &profile,
        &dir,
        &figs,
        &FiguresOptions { free: vec![Unknown::Sensitivity], start: start.clone(), max_iters: 500 },
    )
    .expect("fit");
    assert!(one.converged, "{one:?}");
    assert!(one.simplex_size > 0.0 && one.simplex_size < 1e-3, "final simplex {:e}", one.simplex_size);
    assert!((one.sigmas_per_percent[0] - 0.01).abs() < 1e-4, "{:?}", one.sigmas_per_percent);
    assert!(one.residual_scale.is_nan(), "one figure, one unknown: no residual scatter");
    let r = one.restart.as_ref().expect("a restart");
    assert!(r.converged && r.agrees, "{r:?}");
    let (u, shift, tolerance) = r.shifts[0];
    assert_eq!(u, Unknown::Sensitivity);
    assert!(shift <= tolerance && tolerance >= 1e-3, "{r:?}");
    assert!(((r.start[&u] / one.values[&u]).ln() - 0.1).abs() < 1e-9, "started 10 % (in ln) up: {r:?}");
    assert!(one.warnings.is_empty(), "{:?}", one.warnings);

    let two = fit_figures(
        &profile,
        &dir,
        &figs,
        &FiguresOptions { free: vec![Unknown::Sensitivity, Unknown::Corner], start, max_iters: 500 },
    )
    .expect("fit");
    let r = two.restart.as_ref().expect("a restart");
    assert!(!r.agrees, "{r:?}");
    assert!(two.warnings.iter().any(|w| w.contains("stopped elsewhere")), "{:?}", two.warnings);
}
