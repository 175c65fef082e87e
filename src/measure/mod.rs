//! The measurements of the paper's section 3, as small analyzers that know
//! nothing of the bench: they take `(time, value)` samples, one at a time
//! (online, bounded memory, so a headless run of many simulated minutes does not
//! grow) or from a slice (offline).
//!
//! - [`settling`]: settling time after a stop (Figs 5, 12) — when `|value|`
//!   last entered a band, with a margin check against truncated records.
//! - [`stats`]: mean and spread over several stop phases (docs/model.md §4: the
//!   relay makes one run's settling time discontinuous in the stop phase), and
//!   the compensated sums the accumulators use.
//! - [`amplitude`]: steady-state amplitude over a sliding window and the
//!   percentage decrease (Figs 7, 13).
//! - [`sine_fit`]: least-squares sine fit at a known frequency, and the
//!   output/input ratio that is one point of a measured FRF (Figs 8, 9, 16).
//! - [`damping`]: half-power bandwidth on a measured |H(f)| (paper, text under
//!   Eq 8: "ζ is obtained experimentally … using the half-power bandwidth").
//! - [`decay`]: peaks of a free decay, logarithmic decrement and the
//!   least-squares envelope decay rate.
//!
//! All inputs are SI (s, Hz, m or V); the analyzers do not care which unit the
//! value is in as long as band, amplitude and value agree.

pub mod amplitude;
pub mod damping;
pub mod decay;
pub mod settling;
pub mod sine_fit;
pub mod stats;

pub use amplitude::{percent_decrease, AmplitudeMeter, AmplitudeSummary};
pub use damping::{half_power, HalfPower, ResponseKind};
pub use decay::{log_decrement, DecayFit, DecayRate, LogDecrement, Peak, PeakTracker};
pub use settling::SettlingDetector;
pub use sine_fit::{frf_point, ratio, FrfFit, FrfPair, FrfPoint, SineEstimate, SineFit};
pub use stats::{CompensatedSum, SpreadStats};

/// Why a measurement could not be made. Each message names the quantity and
/// what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasureError {
    #[error("{what} = {value} is not valid: it must be {expected}")]
    InvalidParameter { what: &'static str, value: f64, expected: &'static str },
    #[error("{what} needs at least {needed} samples but has {got}: record longer")]
    TooFewSamples { what: &'static str, needed: usize, got: usize },
    #[error("{what}: value {index} is not finite (NaN or infinite): check the recording")]
    NonFinite { what: &'static str, index: usize },
    #[error(
        "{what}: frequencies must be strictly increasing, but point {index} is not above the one before"
    )]
    NotIncreasing { what: &'static str, index: usize },
    #[error("sine fit at {frequency_hz} Hz is ill-conditioned: the window covers too little of a cycle; record at least half a period")]
    IllConditioned { frequency_hz: f64 },
    #[error("{what} is zero: there is no reference to divide by ({hint})")]
    ZeroReference { what: &'static str, hint: &'static str },
    #[error(
        "the |H| peak at {peak_hz:.3} Hz is at the edge of the sweep: extend the sweep past the resonance"
    )]
    PeakAtEdge { peak_hz: f64 },
    #[error("no -3 dB point {side} the peak at {peak_hz:.3} Hz: extend the sweep on that side")]
    NoHalfPowerCrossing { side: &'static str, peak_hz: f64 },
    #[error(
        "the |H| peak near {peak_hz:.3} Hz is not resolved by the sweep (fewer than two samples \
         above its half-power level): step the sweep finer there"
    )]
    PeakUnresolved { peak_hz: f64 },
}

/// Rejects a parameter that is not finite and strictly positive.
pub(crate) fn require_positive(what: &'static str, value: f64) -> Result<f64, MeasureError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(MeasureError::InvalidParameter { what, value, expected: "finite and > 0" })
    }
}

/// Vertex of the parabola through three points `(x, y)` (any spacing), as
/// `(x_vertex, y_vertex)`. `None` when the points are collinear or the
/// vertex falls outside `[x0, x2]` (then the middle point was no extremum).
pub(crate) fn parabola_vertex(p0: (f64, f64), p1: (f64, f64), p2: (f64, f64)) -> Option<(f64, f64)> {
    let (x0, y0) = p0;
    let (x1, y1) = p1;
    let (x2, y2) = p2;
    // Divided differences; the Newton form keeps the arithmetic relative to x1,
    // which matters when x is an absolute time of many minutes.
    let d01 = (y1 - y0) / (x1 - x0);
    let d12 = (y2 - y1) / (x2 - x1);
    let a = (d12 - d01) / (x2 - x0);
    if !(a.is_finite() && a != 0.0) {
        return None;
    }
    // y = y1 + b (x − x1) + a (x − x1)²  with b = slope at x1.
    let b = d01 + a * (x1 - x0);
    let dx = -b / (2.0 * a);
    let xv = x1 + dx;
    if !(xv >= x0 && xv <= x2) {
        return None;
    }
    Some((xv, y1 + b * dx + a * dx * dx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parabola_vertex_of_an_exact_parabola() {
        // y = 3 − 2 (x − 1.25)²  sampled at 0.5, 1.0, 2.0 (uneven spacing).
        let y = |x: f64| 3.0 - 2.0 * (x - 1.25) * (x - 1.25);
        let (xv, yv) = parabola_vertex((0.5, y(0.5)), (1.0, y(1.0)), (2.0, y(2.0))).expect("vertex");
        assert!((xv - 1.25).abs() < 1e-12, "{xv}");
        assert!((yv - 3.0).abs() < 1e-12, "{yv}");
    }

    #[test]
    fn parabola_vertex_rejects_collinear_and_outside() {
        assert!(parabola_vertex((0.0, 0.0), (1.0, 1.0), (2.0, 2.0)).is_none());
        // y = −(x − 5)²: the vertex at 5 is outside [0, 2].
        let y = |x: f64| -(x - 5.0) * (x - 5.0);
        assert!(parabola_vertex((0.0, y(0.0)), (1.0, y(1.0)), (2.0, y(2.0))).is_none());
    }
}
