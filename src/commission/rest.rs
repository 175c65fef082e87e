//! Step 1: rest noise and ADC liveness per sensor channel, with the drivers
//! at the safe state. The link at rest reads near code 0 on both channels
//! (the half-wave rectifier passes nothing below its drop); what it reads
//! is the noise the deadband must swallow. A channel at the ADC's ceiling,
//! or far above the noise of a resting link, is a floating input, a
//! missing divider or a biased op-amp: the step fails.
//!
//! What rest cannot show: an open MISO reads all zeros, exactly like a
//! quiet link. The sign test (step 3) requires each channel to leave zero
//! when the link is driven, which catches that.

use serde::{Deserialize, Serialize};

use super::{CommissionError, Rig};
use crate::bench::{ActuatorCommand, Bench};
use crate::control::Clock;

/// At rest, a code above this (10 % of the MCP3008's full scale) is no
/// noise: the step fails.
pub const REST_CODE_MAX: u16 = 102;

/// Statistics of one channel's codes at rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelNoise {
    pub samples: usize,
    pub mean_code: f64,
    /// Standard deviation of the code (population), codes.
    pub std_code: f64,
    pub max_code: u16,
    /// Samples with a code above 0.
    pub nonzero: usize,
}

impl ChannelNoise {
    pub fn of(codes: &[u16]) -> Self {
        let n = codes.len().max(1) as f64;
        let mean = codes.iter().map(|&c| f64::from(c)).sum::<f64>() / n;
        let var = codes.iter().map(|&c| (f64::from(c) - mean).powi(2)).sum::<f64>() / n;
        Self {
            samples: codes.len(),
            mean_code: mean,
            std_code: var.sqrt(),
            max_code: codes.iter().copied().max().unwrap_or(0),
            nonzero: codes.iter().filter(|&&c| c > 0).count(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestResult {
    pub passed: bool,
    pub verdict: String,
    pub duration_s: f64,
    /// Sensor channel 0 and 1.
    pub channels: [ChannelNoise; 2],
    /// The `[chain] deadband_codes` this rest noise calls for: the largest
    /// code seen at rest on either channel, plus one code of margin for
    /// what a record of a few seconds did not catch.
    pub recommended_deadband_codes: u16,
}

/// Judge two channels' rest statistics.
pub fn judge(channels: [ChannelNoise; 2], duration_s: f64) -> RestResult {
    let worst = channels[0].max_code.max(channels[1].max_code);
    let deadband = worst.saturating_add(1);
    let mut problems = Vec::new();
    for (i, c) in channels.iter().enumerate() {
        if c.samples == 0 {
            problems.push(format!("channel {i}: no samples"));
        } else if c.max_code >= 1023 {
            problems.push(format!(
                "channel {i} reached code 1023 at rest: a floating input or a missing divider (check the wiring \
                 from the rectifier to the MCP3008)"
            ));
        } else if c.max_code > REST_CODE_MAX {
            problems.push(format!(
                "channel {i} reads up to code {} (mean {:.1}) at rest, above the {REST_CODE_MAX} codes a resting \
                 link can give: the link moves, or the input is biased or floating",
                c.max_code, c.mean_code
            ));
        }
    }
    let stats = |c: &ChannelNoise| {
        format!(
            "mean {:.2}, sd {:.2}, max {} codes, {} of {} non-zero",
            c.mean_code, c.std_code, c.max_code, c.nonzero, c.samples
        )
    };
    let passed = problems.is_empty();
    let verdict = if passed {
        format!(
            "rest noise PASS: channel 0 {}; channel 1 {}; recommended [chain] deadband_codes = {deadband}",
            stats(&channels[0]),
            stats(&channels[1])
        )
    } else {
        format!("rest noise FAIL: {}", problems.join("; "))
    };
    RestResult { passed, verdict, duration_s, channels, recommended_deadband_codes: deadband }
}

/// Record `rest_s` of both channels with the outputs at 0 V and judge them.
pub fn run<B: Bench, C: Clock>(rig: &mut Rig<B, C>, rest_s: f64) -> Result<RestResult, CommissionError> {
    rig.safe()?;
    rig.pause();
    let n = rig.ticks_of(rest_s);
    let readings = rig.hold(ActuatorCommand::SAFE, n)?;
    let codes = |ch: usize| readings.iter().map(|r| rig.code_of(r.volts[ch])).collect::<Vec<_>>();
    let channels = [ChannelNoise::of(&codes(0)), ChannelNoise::of(&codes(1))];
    Ok(judge(channels, n as f64 * rig.period_s()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_by_hand() {
        // Codes 0, 0, 1, 3: mean 1, variance (1 + 1 + 0 + 4)/4 = 1.5.
        let c = ChannelNoise::of(&[0, 0, 1, 3]);
        assert_eq!((c.samples, c.max_code, c.nonzero), (4, 3, 2));
        assert!((c.mean_code - 1.0).abs() < 1e-15);
        assert!((c.std_code - 1.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn quiet_channels_pass_with_the_deadband_above_the_noise() {
        let r = judge([ChannelNoise::of(&[0, 1, 0, 2]), ChannelNoise::of(&[0; 4])], 1.0);
        assert!(r.passed, "{}", r.verdict);
        assert_eq!(r.recommended_deadband_codes, 3);
        let r = judge([ChannelNoise::of(&[0; 4]), ChannelNoise::of(&[0; 4])], 1.0);
        assert!(r.passed);
        assert_eq!(r.recommended_deadband_codes, 1);
    }

    #[test]
    fn a_floating_or_biased_channel_fails() {
        let r = judge([ChannelNoise::of(&[1023, 1023]), ChannelNoise::of(&[0, 0])], 1.0);
        assert!(!r.passed && r.verdict.contains("channel 0 reached code 1023"), "{}", r.verdict);
        let r = judge([ChannelNoise::of(&[0, 0]), ChannelNoise::of(&[300, 301])], 1.0);
        assert!(!r.passed && r.verdict.contains("channel 1 reads up to code 301"), "{}", r.verdict);
    }
}
