//! `summary.json`: what a script reads after a headless run.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use super::cases::{signal_of_criterion, Case, CaseOutcome, CaseRun};
use super::HeadlessError;
use crate::experiment::sustained::SustainedResult;
use crate::experiment::sweep::SweepPoint;
use crate::experiment::Signal;
use crate::measure::{percent_decrease, SpreadStats};
use crate::model::report::ModelReport;
use crate::model::ModalModel;
use crate::profile::{Chain, Experiment, ExperimentKind, MeasureOn, Profile};

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub program: &'static str,
    pub version: &'static str,
    pub profile: String,
    pub profile_file: String,
    /// First natural frequency of the (calibrated) model, Hz.
    pub natural_frequency_hz: f64,
    pub model: ModelSummary,
    pub results: Vec<ResultRow>,
    pub references: Vec<ReferenceRow>,
    pub run: RunInfo,
    /// The plan's cost as estimated before it ran (`super::cost`).
    pub cost: Option<super::cost::PlanCost>,
}

/// The model a run used: `avc-tui model`'s report without its FRF table
/// (modes, calibration, sensor corner, the sampled loop's stability limit),
/// and the signal chain.
#[derive(Debug, Clone, Serialize)]
pub struct ModelSummary {
    #[serde(flatten)]
    pub report: ModelReport,
    pub chain: &'static str,
}

/// One (experiment, Kp) result. Fields that do not apply to the experiment's
/// kind are left out of the JSON.
#[derive(Debug, Clone, Serialize)]
pub struct ResultRow {
    pub experiment: String,
    pub kind: ExperimentKind,
    pub kp: f64,
    /// Settling: the mean over the stop phases that settled, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_time_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_spread_s: Option<SpreadStats>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_phases: Option<usize>,
    /// Stop phases that had not settled when the record ended.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unsettled_phases: Option<usize>,
    /// The observer law: stop phases in which it fell back to P (a
    /// sustained case: 1 if it did).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fell_back_phases: Option<usize>,
    /// Settling: the band; sustained: the measured peak amplitude.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    /// Unit of `band` and `amplitude`: "m" or "V".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub percent_decrease: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub natural_frequency_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frf: Option<Vec<SweepPoint>>,
    /// Why a sweep gave no half-power damping.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_power_problem: Option<String>,
    /// Sweeps: whether the peak and both half-power frequencies are resolved
    /// (refined until they were, or not within `max_points`: see `notes`),
    /// and how many points the refinement inserted after the grid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resolved: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refined_points: Option<usize>,
    /// Sustained: the signal `amplitude` and `percent_decrease` are taken on.
    /// It is the profile's `measure`, except where that is the sensor
    /// reading and the reading clipped at the chain's full scale at some gain
    /// of the experiment: then every row of it is taken on the true
    /// `|tip − base|` of the simulated bench.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured_on: Option<Signal>,
    /// Sustained: the peak sensor reading (V) and whether it sat at full scale.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_reading_peak_v: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reading_clipped: Option<bool>,
    /// Sustained: the Kp = 0 reference's sensor reading clipped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference_clipped: Option<bool>,
    /// What this row's measurement cannot support, in words; the table
    /// prints them on the row. Empty (and left out of the JSON) when nothing.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Largest actuator command, V, and the fraction of ticks at the limit.
    pub peak_actuator_v: f64,
    pub saturated_fraction: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ReferenceRow {
    pub experiment: String,
    pub label: String,
    /// `[Kp, value]` in the experiment's unit.
    pub points: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RunInfo {
    pub cases: usize,
    pub jobs: usize,
    /// The cases' control ticks, each case from its t = 0.
    pub control_ticks: u64,
    /// The control ticks actually stepped: fewer than `control_ticks` when
    /// cases shared their excitation (settling on a sine: the part before
    /// the earliest stop runs once per experiment and every case is forked
    /// from it, with the same results bit for bit).
    pub simulated_ticks: u64,
    pub simulated_s: f64,
    pub wall_s: f64,
}

impl Summary {
    pub(crate) fn assemble(
        profile: &Profile,
        profile_path: &Path,
        model: &ModalModel,
        cases: &[Case],
        runs: &[CaseRun],
        jobs: usize,
        started: Instant,
    ) -> Result<Self, HeadlessError> {
        let mut results = Vec::new();
        for (i, e) in profile.experiments.iter().enumerate() {
            let mine: Vec<(&Case, &CaseRun)> =
                cases.iter().zip(runs).filter(|(c, _)| c.experiment == i).collect();
            let sustained = SustainedBasis::of(e, &mine);
            for &kp in &e.kp {
                let at: Vec<&CaseRun> =
                    mine.iter().filter(|(c, _)| c.kp == kp && !c.reference_only).map(|(_, r)| *r).collect();
                let mut row = ResultRow {
                    experiment: e.name.clone(),
                    kind: e.kind,
                    kp,
                    settling_time_s: None,
                    settling_spread_s: None,
                    stop_phases: None,
                    unsettled_phases: None,
                    fell_back_phases: None,
                    band: None,
                    amplitude: None,
                    unit: None,
                    percent_decrease: None,
                    natural_frequency_hz: None,
                    damping_ratio: None,
                    frf: None,
                    half_power_problem: None,
                    resolved: None,
                    refined_points: None,
                    measured_on: None,
                    sensor_reading_peak_v: None,
                    reading_clipped: None,
                    reference_clipped: None,
                    notes: Vec::new(),
                    peak_actuator_v: 0.0,
                    saturated_fraction: 0.0,
                };
                let mut saturated = 0.0;
                for r in &at {
                    let use_ = match &r.outcome {
                        CaseOutcome::Settling(s) => s.actuators,
                        CaseOutcome::Sustained(s) => s.actuators,
                        CaseOutcome::Sweep(s) => s.actuators,
                    };
                    row.peak_actuator_v = row.peak_actuator_v.max(use_.peak_v);
                    saturated += use_.saturated_fraction / at.len() as f64;
                }
                row.saturated_fraction = saturated;
                match e.kind {
                    ExperimentKind::Settling => {
                        let times: Vec<f64> = at
                            .iter()
                            .filter_map(|r| match &r.outcome {
                                CaseOutcome::Settling(s) => s.settling_time_s,
                                _ => None,
                            })
                            .collect();
                        let zetas: Vec<f64> = at
                            .iter()
                            .filter_map(|r| match &r.outcome {
                                CaseOutcome::Settling(s) => s.free_decay_damping_ratio,
                                _ => None,
                            })
                            .collect();
                        if !zetas.is_empty() {
                            row.damping_ratio = Some(zetas.iter().sum::<f64>() / zetas.len() as f64);
                        }
                        row.stop_phases = Some(at.len());
                        row.unsettled_phases = Some(at.len() - times.len());
                        let fell_back = at
                            .iter()
                            .filter(
                                |r| matches!(&r.outcome, CaseOutcome::Settling(s) if s.fell_back_s.is_some()),
                            )
                            .count();
                        if fell_back > 0 {
                            row.fell_back_phases = Some(fell_back);
                            row.notes.push(format!(
                                "the observer fell back to P (its readings disagreed with its model) in \
                                 {fell_back} of {} stop phases",
                                at.len()
                            ));
                        }
                        if !times.is_empty() {
                            let spread =
                                SpreadStats::from_values(&times).map_err(|err| HeadlessError::Case {
                                    experiment: e.name.clone(),
                                    kp,
                                    message: err.to_string(),
                                })?;
                            row.settling_time_s = Some(spread.mean);
                            row.settling_spread_s = Some(spread);
                        }
                        if let Some(c) = &e.criterion {
                            let (signal, band) = signal_of_criterion(c);
                            row.band = Some(band);
                            row.unit = Some(signal.unit());
                        }
                        let unsettled = at.len() - times.len();
                        if unsettled == at.len() {
                            row.notes.push("never settled within the record".into());
                        } else if unsettled > 0 {
                            row.notes.push(format!(
                                "{unsettled} of {} stop phases never settled: the mean is over the others",
                                at.len()
                            ));
                        }
                    }
                    ExperimentKind::Sustained | ExperimentKind::Response => {
                        if let Some(CaseOutcome::Sustained(s)) = at.first().map(|r| &r.outcome) {
                            sustained.fill(&mut row, s);
                        }
                    }
                    ExperimentKind::Sweep => {
                        if let Some(CaseOutcome::Sweep(s)) = at.first().map(|r| &r.outcome) {
                            row.natural_frequency_hz = s.natural_frequency_hz;
                            row.damping_ratio = s.half_power.as_ref().map(|h| h.damping_ratio);
                            row.frf = Some(s.points.clone());
                            row.half_power_problem = s.half_power_problem.clone();
                            row.resolved = Some(s.resolved);
                            row.refined_points = Some(s.refined_points);
                            if let Some(p) = &s.resolution_problem {
                                row.notes.push(format!("f_n and zeta not resolved: {p}"));
                            }
                            if kp > 0.0 && matches!(profile.chain, Chain::Rpi(_)) {
                                row.notes.push("amplitude dependent (the Pi chain's dead zone)".into());
                            }
                            let clipped = s.points.iter().filter(|p| p.reading_clipped).count();
                            if clipped > 0 {
                                row.notes.push(format!(
                                    "sensor reading clipped at {clipped} of {} points: |v/base| there is too low",
                                    s.points.len()
                                ));
                            }
                        }
                    }
                }
                results.push(row);
            }
        }
        let references = profile
            .experiments
            .iter()
            .filter_map(|e| {
                e.reference.as_ref().map(|r| ReferenceRow {
                    experiment: e.name.clone(),
                    label: r.label.clone(),
                    points: r.points.clone(),
                })
            })
            .collect();
        Ok(Summary {
            program: env!("CARGO_PKG_NAME"),
            version: env!("CARGO_PKG_VERSION"),
            profile: profile.name.clone(),
            profile_file: crate::profile::builtin::label(profile_path),
            natural_frequency_hz: model.first().frequency_hz,
            model: ModelSummary {
                report: ModelReport::new(model, profile.controller.sample_rate_hz, &[], &[], None)?,
                chain: profile.chain.kind_name(),
            },
            results,
            references,
            run: RunInfo {
                cases: cases.len(),
                jobs,
                control_ticks: runs.iter().map(|r| r.ticks).sum(),
                // Without the shared excitations, which the caller adds.
                simulated_ticks: runs.iter().map(|r| r.ticks - r.shared_ticks).sum(),
                simulated_s: runs.iter().map(|r| r.simulated_s).sum(),
                wall_s: started.elapsed().as_secs_f64(),
            },
            cost: None,
        })
    }
}

/// What a sustained experiment's decrease is taken on, decided once for all
/// its gains: the profile's signal, or the true `|tip − base|` when the
/// profile asks for the sensor reading and the reading clipped somewhere
/// (a clipped reading is the ADC's full scale, not the vibration).
struct SustainedBasis {
    requested: Signal,
    measured_on: Signal,
    /// Any run's reading clipped, and the Kp = 0 reference's.
    any_clipped: bool,
    reference_clipped: bool,
    reference: Option<f64>,
}

impl SustainedBasis {
    fn of(e: &Experiment, runs: &[(&Case, &CaseRun)]) -> Self {
        let requested = Signal::from(e.measure.unwrap_or(MeasureOn::RelativeTip));
        let results: Vec<(f64, &SustainedResult)> = runs
            .iter()
            .filter_map(|(c, r)| match &r.outcome {
                CaseOutcome::Sustained(s) => Some((c.kp, s)),
                _ => None,
            })
            .collect();
        let any_clipped = results.iter().any(|(_, s)| s.reading_clipped);
        let truth_everywhere = results.iter().all(|(_, s)| s.relative_tip_peak_m.is_some());
        let measured_on = if requested == Signal::SensorVoltage && any_clipped && truth_everywhere {
            Signal::RelativeTip
        } else {
            requested
        };
        let reference_run = results.iter().find(|(kp, _)| *kp == 0.0).map(|(_, s)| *s);
        let mut me = Self {
            requested,
            measured_on,
            any_clipped,
            reference_clipped: reference_run.is_some_and(|s| s.reading_clipped),
            reference: None,
        };
        me.reference = reference_run.and_then(|s| me.amplitude(s));
        me
    }

    fn amplitude(&self, s: &SustainedResult) -> Option<f64> {
        if self.measured_on == self.requested {
            Some(s.amplitude)
        } else {
            s.relative_tip_peak_m
        }
    }

    fn fill(&self, row: &mut ResultRow, s: &SustainedResult) {
        row.amplitude = self.amplitude(s);
        row.unit = Some(self.measured_on.unit());
        row.measured_on = Some(self.measured_on);
        row.sensor_reading_peak_v = Some(s.reading_peak_v);
        row.reading_clipped = Some(s.reading_clipped);
        row.reference_clipped = Some(self.reference_clipped);
        if let Some(t) = s.fell_back_at_s {
            row.fell_back_phases = Some(1);
            row.notes.push(format!(
                "the observer fell back to P (its readings disagreed with its model) at {t:.2} s"
            ));
        }
        row.percent_decrease =
            self.reference.zip(row.amplitude).and_then(|(r0, a)| percent_decrease(r0, a).ok());
        let on_reading = self.measured_on == Signal::SensorVoltage;
        if self.measured_on != self.requested {
            row.notes.push(match (s.reading_clipped, self.reference_clipped) {
                (true, _) => "reading clipped at full scale: measured on the true |tip − base|".into(),
                (false, true) => "measured on the true |tip − base|: the Kp 0 reading clipped".into(),
                (false, false) => {
                    "measured on the true |tip − base|: a reading clipped at another gain".into()
                }
            });
        } else if on_reading && self.any_clipped {
            if s.reading_clipped && row.kp != 0.0 {
                row.notes.push(
                    "sensor reading clipped at full scale: the peak is the ADC's, not the tip's".into(),
                );
            }
            if self.reference_clipped {
                row.notes.push("the Kp 0 reading clipped: the decrease is a lower bound".into());
            }
        }
        if row.kp > 0.0 && row.peak_actuator_v == 0.0 {
            row.notes.push(if s.reading_peak_v == 0.0 {
                "the sensor never left the chain's dead zone (reading 0 V): no control, 0 V on the actuators"
                    .into()
            } else {
                "0 V on the actuators throughout: the command never reached one output step".into()
            });
        }
    }
}
