//! Command-line values that several binaries take, parsed the same way
//! everywhere (clap value parsers: a bad value is a usage error, exit 2).

/// The slowest and fastest tick rates: below, a tick would outlast any
/// run; above, a tick is shorter than one wake-up of a planner.
pub const RATE_RANGE: std::ops::RangeInclusive<f64> = 0.001..=100_000.0;

/// A tick rate in Hz, within [`RATE_RANGE`].
pub fn tick_rate(text: &str) -> Result<f64, String> {
    let hz: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a number of Hz"))?;
    if RATE_RANGE.contains(&hz) {
        Ok(hz)
    } else {
        Err(format!(
            "the rate must be between {} and {} Hz, got {text}",
            RATE_RANGE.start(),
            RATE_RANGE.end()
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_must_be_positive_and_finite() {
        assert_eq!(tick_rate("10"), Ok(10.0));
        assert_eq!(tick_rate("0.5"), Ok(0.5));
        for bad in ["0", "-1", "1e-300", "inf", "NaN", "fast", ""] {
            assert!(tick_rate(bad).is_err(), "{bad}");
        }
    }
}
