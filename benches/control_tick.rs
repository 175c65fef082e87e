//! Ticks per second of the control loop on the simulated bench: one mode,
//! Raspberry Pi chain, armed at Kp 120, resonant sine on the base, simulated
//! clock (unpaced). One iteration is 10⁶ ticks; criterion reports the time
//! per iteration and the throughput in ticks per second.
//!
//! The observer law's row runs the same loop with the law on
//! (`[controller] law = "observer"`), in a free decay from 1 mm of tip that
//! is started again at every iteration: P's row against it is the law's own
//! cost per tick (predict, update, lead, the innovation monitor).
//!
//! Run: `cargo bench --bench control_tick -- --warm-up-time 1 --measurement-time 5`

use std::hint::black_box;

use avc_tui::bench::chain::SignalChain;
use avc_tui::bench::sim::SimBench;
use avc_tui::bench::Bench;
use avc_tui::control::{ControlLoop, Controller, LawStatus, Observer, SimClock};
use avc_tui::excitation::Sine;
use avc_tui::model::{CalibrationReport, ModalModel, Mode};
use avc_tui::profile::{Chain, RpiChain};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};

const TICKS: u64 = 1_000_000;

fn model() -> ModalModel {
    ModalModel {
        modes: vec![Mode {
            frequency_hz: 3.59,
            damping_ratio: 0.006,
            tip_shape: 8.0,
            participation: 0.12,
            actuator_coupling: 1e-3,
            sensor_coupling: 1e-6,
            // About 1 V per mm of tip (model notes §2), so the chain and the relay work.
            sensor_sensitivity: 8000.0,
        }],
        sensor_corner_rad_s: 17.4,
        length_m: 0.272,
        calibration: CalibrationReport { uncalibrated_first_mode_hz: 3.1, stiffness_scale: 1.34 },
    }
}

fn bench_loop(record_truth: bool) -> ControlLoop<SimBench, SimClock> {
    let model = model();
    let chain = Chain::Rpi(RpiChain::paper());
    let mut bench = SimBench::new(&model, &chain, 1000.0).expect("valid bench");
    bench.set_base_motion(Some(Box::new(Sine::new(3.59, 1e-3).expect("valid sine")))).expect("motion");
    let controller = Controller::new(120.0, 350.0).expect("valid gain");
    let mut lp = ControlLoop::new(bench, SimClock::new(), controller, 1000.0).expect("valid loop");
    lp.controller_mut().arm();
    lp.set_record_truth(record_truth);
    lp
}

fn control_tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("control_tick");
    group.throughput(Throughput::Elements(TICKS));
    group.sample_size(10);
    for (name, truth) in [("sim_rpi_1mode_kp120_sine", true), ("sim_rpi_1mode_kp120_sine_no_truth", false)] {
        let mut lp = bench_loop(truth);
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for _ in 0..TICKS {
                    let frame = lp.tick().expect("sim bench does not fail");
                    acc += frame.actuator_v[0] + frame.truth.map_or(0.0, |t| t.tip_m);
                }
                black_box(acc)
            })
        });
    }
    let model = model();
    let chain = Chain::Rpi(RpiChain::paper());
    let observer =
        Observer::new(&model, &Default::default(), &SignalChain::new(&chain).expect("chain"), 0.0, 1000.0)
            .expect("observer");
    // A fresh loop for every iteration (built outside the timing): the
    // observer's estimate starts from rest with the plant and warms up, as in
    // a settling run; the same decay restarted on a converged estimate
    // would read as a model error and fall back to P.
    let decaying = |law: Option<&Observer>| {
        let mut controller = Controller::new(120.0, 350.0).expect("valid gain");
        controller.set_observer(law.cloned().map(Box::new)).expect("disarmed");
        let mut bench = SimBench::new(&model, &chain, 1000.0).expect("valid bench");
        bench.set_modal_state(0, 1e-3 / 8.0, 0.0).expect("state");
        let mut lp = ControlLoop::new(bench, SimClock::new(), controller, 1000.0).expect("valid loop");
        lp.set_record_truth(false);
        lp.controller_mut().arm();
        lp
    };
    for (name, law) in
        [("sim_rpi_1mode_kp120_decay_p", None), ("sim_rpi_1mode_kp120_decay_observer", Some(&observer))]
    {
        group.bench_function(name, |b| {
            b.iter_batched_ref(
                || decaying(law),
                |lp| {
                    let mut acc = 0.0;
                    for _ in 0..TICKS {
                        let frame = lp.tick().expect("sim bench does not fail");
                        acc += frame.actuator_v[0];
                    }
                    let status = lp.controller().law_status();
                    assert!(!status.fell_back(), "the observer fell back: P was measured");
                    assert_eq!(
                        matches!(status, LawStatus::Observer { .. }),
                        law.is_some(),
                        "{name}: the law"
                    );
                    black_box(acc)
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, control_tick);
criterion_main!(benches);
