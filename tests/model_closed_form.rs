//! The finite-element link against closed-form beam theory: the uniform
//! clamped-free cantilever with and without a tip mass, the convergence rate
//! of Hermite cubics, the mass normalisation, the effective modal mass, and
//! the static response to a patch's moment pair.

use avc_tui::model::fe::{BeamLayout, FeModes};

// The paper's link (Table 2): L 0.272 m, W 0.0397 m, h 0.0004 m, E 70 GPa, ρ 2700 kg/m³.
// EI = 70e9·0.0397·0.0004³/12 = 0.0148213 N·m²;  ρA = 2700·0.0397·0.0004 = 0.042876 kg/m;
// ρAL = 0.0116623 kg.
const L: f64 = 0.272;
const EI: f64 = 70e9 * 0.0397 * 0.0004 * 0.0004 * 0.0004 / 12.0;
const RHO_A: f64 = 2700.0 * 0.0397 * 0.0004;
const MT: f64 = 0.012;

/// The frequency equation of the uniform cantilever with tip mass `mt`, in x = βL:
/// `1 + cos x cosh x + μ x (cos x sinh x − sin x cosh x) = 0`, μ = Mt/(ρAL).
fn frequency_equation(x: f64, mt: f64) -> f64 {
    let mu = mt / (RHO_A * L);
    1.0 + x.cos() * x.cosh() + mu * x * (x.cos() * x.sinh() - x.sin() * x.cosh())
}

/// The first `count` roots βL by scanning for sign changes and bisecting.
fn roots(mt: f64, count: usize) -> Vec<f64> {
    let mut out = Vec::new();
    let step = 1e-3;
    let mut x = 0.05;
    while out.len() < count {
        let (mut a, mut b) = (x, x + step);
        if frequency_equation(a, mt).signum() != frequency_equation(b, mt).signum() {
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if frequency_equation(a, mt).signum() == frequency_equation(m, mt).signum() {
                    a = m;
                } else {
                    b = m;
                }
            }
            out.push(0.5 * (a + b));
        }
        x += step;
        assert!(x < 50.0, "roots not found");
    }
    out
}

/// ω = β² √(EI/ρA) from βL.
fn omega(beta_l: f64) -> f64 {
    (beta_l / L).powi(2) * (EI / RHO_A).sqrt()
}

#[test]
fn root_finder_reproduces_the_textbook_roots() {
    // Without tip mass: βL = 1.87510, 4.69409, 7.85476 (every vibration text).
    let r = roots(0.0, 3);
    for (got, want) in r.iter().zip([1.875104, 4.694091, 7.854757]) {
        assert!((got - want).abs() < 2e-6, "{got} vs {want}");
    }
}

#[test]
fn uniform_cantilever_with_tip_mass_matches_closed_form() {
    // μ = 0.012/0.0116623 = 1.02896. Roots (scipy brentq, checked by hand
    // substitution): βL = 1.2407263, 4.0285778, 7.1324243, giving
    // ω = βL²/L²·√(0.0148213/0.042876) = 12.2335, 128.974, 404.271 rad/s
    // (1.94702, 20.5269, 64.3418 Hz).
    let r = roots(MT, 3);
    for (got, want) in r.iter().zip([1.2407263, 4.0285778, 7.1324243]) {
        assert!((got - want).abs() < 1e-6, "root {got} vs hand {want}");
    }
    let hand_hz = [1.94702, 20.5269, 64.3418];
    let fe = FeModes::solve(&BeamLayout::uniform(L, EI, RHO_A, MT), 60, 3).unwrap();
    for n in 0..3 {
        let exact = omega(r[n]);
        let got = fe.omega(n).unwrap();
        let rel = (got / exact - 1.0).abs();
        // Asked for: better than 0.01 %. At 60 elements the error is ≤ 1.3e-7.
        assert!(rel < 1e-6, "mode {}: FE {got} rad/s vs exact {exact} ({rel:e})", n + 1);
        assert!((fe.frequency_hz(n).unwrap() / hand_hz[n] - 1.0).abs() < 1e-4);
    }
}

#[test]
fn uniform_cantilever_without_tip_mass_matches_closed_form() {
    // βL = 1.8751041, 4.6940911, 7.8547574:
    // ω = 27.9415, 175.106, 490.303 rad/s (4.44703, 27.8690, 78.0341 Hz).
    let hand_hz = [4.44703, 27.8690, 78.0341];
    let r = roots(0.0, 3);
    let fe = FeModes::solve(&BeamLayout::uniform(L, EI, RHO_A, 0.0), 60, 3).unwrap();
    for n in 0..3 {
        let exact = omega(r[n]);
        let rel = (fe.omega(n).unwrap() / exact - 1.0).abs();
        assert!(rel < 1e-6, "mode {}: {rel:e}", n + 1);
        assert!((fe.frequency_hz(n).unwrap() / hand_hz[n] - 1.0).abs() < 1e-5);
    }
}

#[test]
fn frequency_error_falls_like_h_to_the_fourth() {
    // Hermite cubics with consistent mass: eigenvalue error O(h⁴), so halving
    // the element length divides the error by about 16. Measured on this beam
    // (tip mass 12 g), relative error of ω at 4, 8, 16, 32 elements:
    //   mode 1: 1.18e-6, 7.50e-8, 4.71e-9, (2.8e-10: at the rounding floor)
    //   mode 2: 6.30e-4, 4.04e-5, 2.54e-6, 1.59e-7
    //   mode 3: 6.16e-3, 4.15e-4, 2.64e-5, 1.65e-6
    // so mode 1 is checked on 4, 8, 16 only (see fe::lowest_modes on the floor).
    let r = roots(MT, 3);
    let layout = BeamLayout::uniform(L, EI, RHO_A, MT);
    let meshes: [&[usize]; 3] = [&[4, 8, 16], &[4, 8, 16, 32], &[4, 8, 16, 32]];
    for (n, &root) in r.iter().enumerate() {
        let errors: Vec<f64> = meshes[n]
            .iter()
            .map(|&ne| (FeModes::solve(&layout, ne, 3).unwrap().omega(n).unwrap() / omega(root) - 1.0).abs())
            .collect();
        for pair in errors.windows(2) {
            assert!(pair[1] < pair[0], "mode {}: error did not fall: {errors:?}", n + 1);
            let rate = (pair[0] / pair[1]).log2();
            assert!((3.8..4.2).contains(&rate), "mode {}: rate {rate} from {errors:?}", n + 1);
        }
    }
}

/// ∫ f(y) dy over each element by 5-point Gauss–Legendre (exact to degree 9;
/// products of two Hermite cubics are degree 6).
fn integrate(fe: &FeModes, f: impl Fn(f64, f64) -> f64) -> f64 {
    let x = [0.0, 0.5384693101056831, 0.906179845938664];
    let w = [0.5688888888888889, 0.47862867049936647, 0.23692688505618908];
    fe.elements()
        .iter()
        .map(|e| {
            let (c, hl) = (0.5 * (e.start_m + e.end_m), 0.5 * (e.end_m - e.start_m));
            let mut s = w[0] * f(c, e.mass_per_length_kg_m);
            for k in 1..3 {
                s += w[k]
                    * (f(c - hl * x[k], e.mass_per_length_kg_m) + f(c + hl * x[k], e.mass_per_length_kg_m));
            }
            s * hl
        })
        .sum()
}

#[test]
fn modes_are_mass_normalised_and_orthogonal_on_a_stepped_beam() {
    use avc_tui::model::fe::SectionAddition;
    // A stepped beam with a heavy stiff patch near the root and a tip mass.
    let layout = BeamLayout::uniform(L, EI, RHO_A, MT).with_addition(SectionAddition {
        start_m: 0.025,
        end_m: 0.091,
        bending_stiffness_n_m2: 0.146,
        mass_per_length_kg_m: 0.101,
    });
    let fe = FeModes::solve(&layout, 40, 4).unwrap();
    for i in 0..4 {
        for j in 0..4 {
            let body = integrate(&fe, |y, ra| ra * fe.shape(i, y).unwrap() * fe.shape(j, y).unwrap());
            let total = body + MT * fe.tip_shape(i).unwrap() * fe.tip_shape(j).unwrap();
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((total - want).abs() < 1e-10, "⟨φ{i}, φ{j}⟩ = {total}");
        }
        let gamma = integrate(&fe, |y, ra| ra * fe.shape(i, y).unwrap()) + MT * fe.tip_shape(i).unwrap();
        assert!((gamma - fe.participation(i).unwrap()).abs() < 1e-12 * gamma.abs().max(1.0));
    }
}

#[test]
fn effective_modal_mass_of_the_bare_cantilever() {
    // Uniform cantilever, no tip mass: Γ₁²/(ρAL) = 0.6131 (first-mode effective
    // mass fraction; e.g. Blevins, and Σ over all modes = 1).
    let fe = FeModes::solve(&BeamLayout::uniform(L, EI, RHO_A, 0.0), 60, 6).unwrap();
    let fraction = |n| fe.participation(n).unwrap().powi(2) / (RHO_A * L);
    assert!((fraction(0) - 0.6131).abs() < 1e-4, "{}", fraction(0));
    // Second mode 0.1883, third 0.0647 (same references): the sum creeps to 1.
    assert!((fraction(1) - 0.1883).abs() < 1e-4, "{}", fraction(1));
    assert!((fraction(2) - 0.0647).abs() < 1e-4, "{}", fraction(2));
    // Tip shape of the bare cantilever: |φ(L)| = 2/√(ρAL) for every mode. At 60
    // elements the FE is within 1.3e-9 (mode 1) to 1.6e-6 (mode 4) of it.
    let tip = 2.0 / (RHO_A * L).sqrt();
    for n in 0..6 {
        let rel = (fe.tip_shape(n).unwrap() / tip - 1.0).abs();
        assert!(rel < 2e-5, "mode {}: φ(L) off by {rel:e}", n + 1);
    }
}

#[test]
fn moment_pair_static_tip_deflection_from_modes() {
    // A moment pair ±M at a, b (what a patch exerts) bends [a, b] with constant
    // curvature M/EI and leaves the rest straight, so the tip deflects
    // M/EI·(b − a)·(L − (a + b)/2). Here M = 1e-3 N·m, a = 0.030, b = 0.086:
    // 1e-3/0.0148213·0.056·(0.272 − 0.058) = 8.0856e-4 m.
    let (a, b, moment) = (0.030, 0.086, 1e-3);
    let exact = moment / EI * (b - a) * (L - 0.5 * (a + b));
    assert!((exact - 8.0856e-4).abs() < 1e-8, "{exact}");
    let layout = BeamLayout::uniform(L, EI, RHO_A, MT).with_node(a).with_node(b);
    let modal_sum = |fe: &FeModes, count: usize| -> f64 {
        (0..count)
            .map(|n| {
                let chi = moment * (fe.slope(n, b).unwrap() - fe.slope(n, a).unwrap());
                fe.tip_shape(n).unwrap() * chi / fe.omega(n).unwrap().powi(2)
            })
            .sum()
    };
    // Every mode of the mesh: the modal sum is the FE static solution, and
    // cubics with nodes at a and b represent the constant curvature exactly.
    let all = FeModes::solve(&layout, 30, 2 * 32).unwrap();
    assert_eq!(all.elements().len(), 32);
    let full = modal_sum(&all, 64);
    assert!((full / exact - 1.0).abs() < 1e-8, "all modes: {full} vs {exact}");
    // Six modes: truncation leaves a small residual (the pair sits near the
    // root, where the higher modes' slopes change fastest).
    let six = FeModes::solve(&layout, 60, 6).unwrap();
    let truncated = modal_sum(&six, 6);
    // Measured: 8.08556e-4 m, 1.04e-5 below the exact value.
    assert!((truncated / exact - 1.0).abs() < 3e-5, "six modes: {truncated} vs {exact}");
    // The first mode alone already carries most of it, from the right side.
    let one = modal_sum(&six, 1);
    assert!(one > 0.9 * exact && one < exact * 1.1, "one mode: {one}");
}

/// The frequency equation of the uniform cantilever whose tip mass `mt` has a
/// rotary inertia `jt` (Laura, Pombo and Susemihl 1974; Blevins, "Formulas for
/// natural frequency and mode shape", table 8-1), in x = βL with
/// μ = Mt/(ρAL) and j = Jt/(ρAL³):
///
/// ```text
/// 1 + cos x cosh x + μ x (cos x sinh x − sin x cosh x)
///   − j x³ (sin x cosh x + cos x sinh x) + μ j x⁴ (1 − cos x cosh x) = 0
/// ```
///
/// It is twice the determinant of the free-end conditions
/// `EI w''(L) = Jt ω² w'(L)` and `EI w'''(L) = −Mt ω² w(L)` on
/// `w = A(cosh βy − cos βy) + B(sinh βy − sin βy)`, and has the right limits:
/// j = 0 is the tip-mass equation above; j → ∞ gives `tan x + tanh x = 0`
/// (clamped–sliding, x₁ = 2.3650); μ, j → ∞ gives `cos x cosh x = 1`
/// (clamped–clamped, x₁ = 4.7300).
fn frequency_equation_with_inertia(x: f64, mt: f64, jt: f64) -> f64 {
    let mu = mt / (RHO_A * L);
    let j = jt / (RHO_A * L.powi(3));
    let (c, s, ch, sh) = (x.cos(), x.sin(), x.cosh(), x.sinh());
    1.0 + c * ch + mu * x * (c * sh - s * ch) - j * x.powi(3) * (s * ch + c * sh)
        + mu * j * x.powi(4) * (1.0 - c * ch)
}

/// Twice the free-end determinant, written from the boundary conditions
/// directly (the check that the closed form above is transcribed right).
fn free_end_determinant(x: f64, mt: f64, jt: f64) -> f64 {
    let mu = mt / (RHO_A * L);
    let j = jt / (RHO_A * L.powi(3));
    let (c, s, ch, sh) = (x.cos(), x.sin(), x.cosh(), x.sinh());
    // w/β⁰, w'/β, w''/β², w'''/β³ at y = L for the A and B terms.
    let w = [(ch - c, sh - s), (sh + s, ch - c), (ch + c, sh + s), (sh - s, ch + c)];
    let moment = (w[2].0 - j * x.powi(3) * w[1].0, w[2].1 - j * x.powi(3) * w[1].1);
    let shear = (w[3].0 + mu * x * w[0].0, w[3].1 + mu * x * w[0].1);
    0.5 * (moment.0 * shear.1 - moment.1 * shear.0)
}

/// The first `count` roots of `f` by a sign-change scan and bisection.
fn roots_of(f: impl Fn(f64) -> f64, count: usize) -> Vec<f64> {
    let mut out = Vec::new();
    let step = 1e-3;
    let mut x = 0.05;
    while out.len() < count {
        let (mut a, mut b) = (x, x + step);
        if f(a).signum() != f(b).signum() {
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if f(a).signum() == f(m).signum() {
                    a = m;
                } else {
                    b = m;
                }
            }
            out.push(0.5 * (a + b));
        }
        x += step;
        assert!(x < 50.0, "roots not found");
    }
    out
}

#[test]
fn rotary_inertia_closed_form_is_the_free_end_determinant_and_has_its_limits() {
    for (mt, jt) in [(0.0, 0.0), (MT, 0.0), (MT, 2e-5), (0.005, 1e-4)] {
        for x in [0.7, 1.3, 2.9, 5.5] {
            let (a, b) = (frequency_equation_with_inertia(x, mt, jt), free_end_determinant(x, mt, jt));
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "x {x}, Mt {mt}, Jt {jt}: {a} vs {b}");
        }
    }
    // j = 0 is the tip-mass equation of the tests above.
    for x in [0.7, 1.3, 2.9] {
        assert_eq!(frequency_equation_with_inertia(x, MT, 0.0), frequency_equation(x, MT));
    }
    // A huge inertia (j = 10⁴) and no mass: the first root is the inertia
    // turning on the beam's rotational stiffness EI/L (ω² = EI/(L Jt), so
    // x⁴ = 1/j = 10⁻⁴), the next is clamped–sliding, tan x + tanh x = 0,
    // x = 2.36502 (every table).
    let big = roots_of(|x| frequency_equation_with_inertia(x, 0.0, 1e4 * RHO_A * L.powi(3)), 2);
    assert!((big[0] / 0.1 - 1.0).abs() < 1e-4, "{big:?}");
    assert!((big[1] - 2.365020).abs() < 1e-4, "{big:?}");
}

#[test]
fn uniform_cantilever_with_tip_rotary_inertia_matches_closed_form() {
    // ρAL³ = 0.042876·0.272³ = 8.628e-4 kg·m². The 12 g camera, about 3 cm
    // across, has Jt ≈ Mt a²/6 ≈ 2e-6 kg·m² (j ≈ 0.002); the larger values
    // make the inertia's effect on modes 1 and 2 unmistakable.
    for jt in [2e-6, 2e-5, 1e-4] {
        let r = roots_of(|x| frequency_equation_with_inertia(x, MT, jt), 2);
        let without = roots(MT, 2);
        // Rotary inertia lowers every frequency.
        assert!(r[0] < without[0] && r[1] < without[1], "Jt {jt}: {r:?} vs {without:?}");
        let layout = BeamLayout::uniform(L, EI, RHO_A, MT).with_tip_inertia(jt);
        let fe = FeModes::solve(&layout, 80, 3).unwrap();
        for (n, &root) in r.iter().enumerate() {
            let exact = omega(root);
            let rel = (fe.omega(n).unwrap() / exact - 1.0).abs();
            assert!(
                rel < 1e-6,
                "Jt {jt}, mode {}: FE {} vs exact {exact} ({rel:e})",
                n + 1,
                fe.omega(n).unwrap()
            );
        }
    }
    // Mode 2 moves far more than mode 1 (its tip slope is larger): at Jt = 1e-4,
    // βL₁ falls from 1.2407 to 1.1823 (−4.7 %), βL₂ from 4.0286 to 2.4356 (−40 %).
    let r = roots_of(|x| frequency_equation_with_inertia(x, MT, 1e-4), 2);
    assert!((r[0] - 1.1823006).abs() < 1e-6 && (r[1] - 2.4356078).abs() < 1e-6, "{r:?}");
}

#[test]
fn zero_rotary_inertia_reproduces_the_point_mass_exactly() {
    let point = FeModes::solve(&BeamLayout::uniform(L, EI, RHO_A, MT), 40, 4).unwrap();
    let zero = FeModes::solve(&BeamLayout::uniform(L, EI, RHO_A, MT).with_tip_inertia(0.0), 40, 4).unwrap();
    assert_eq!(point, zero);
    // A shipped profile: an explicit `tip_inertia_kg_m2 = 0` builds the same
    // model, bit for bit, as the profile without the key.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/bench_shaker.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(!text.contains("tip_inertia_kg_m2"));
    let with_zero = text.replacen("tip_mass_kg", "tip_inertia_kg_m2 = 0.0\ntip_mass_kg", 1);
    let mut a = avc_tui::profile::load::parse_profile(&text, &path).unwrap();
    let mut b = avc_tui::profile::load::parse_profile(&with_zero, &path).unwrap();
    (a.model.modes, b.model.modes) = (3, 3);
    assert_eq!(b.link.tip_inertia_kg_m2, 0.0);
    let (ma, mb) =
        (avc_tui::model::build::build_model(&a).unwrap(), avc_tui::model::build::build_model(&b).unwrap());
    assert_eq!(ma, mb);
    // And a non-zero one changes it (the field reaches the FE).
    let with_j = text.replacen("tip_mass_kg", "tip_inertia_kg_m2 = 2e-6\ntip_mass_kg", 1);
    let mut c = avc_tui::profile::load::parse_profile(&with_j, &path).unwrap();
    c.model.modes = 3;
    let mc = avc_tui::model::build::build_model(&c).unwrap();
    // (The profile calibrates mode 1's frequency, so compare mode 2 against it.)
    let ratio = |m: &avc_tui::model::ModalModel| m.modes[1].frequency_hz / m.modes[0].frequency_hz;
    assert!(ratio(&mc) < ratio(&ma), "{} vs {}", ratio(&mc), ratio(&ma));
}
