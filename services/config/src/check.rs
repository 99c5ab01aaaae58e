//! Range checks that name the key, the value and what is allowed.

use crate::ConfigError;

/// `value` must be finite and within `[min, max]`.
pub fn in_range(key: &str, value: f64, min: f64, max: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= min && value <= max {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            value,
            format!("a finite number from {min} to {max}"),
        ))
    }
}

/// `value` must be finite and strictly greater than `min` and at most `max`.
pub fn above(key: &str, value: f64, min: f64, max: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > min && value <= max {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            value,
            format!("a finite number greater than {min} and at most {max}"),
        ))
    }
}

/// An integer `value` within `[min, max]`.
pub fn int_in_range(key: &str, value: i64, min: i64, max: i64) -> Result<(), ConfigError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            value,
            format!("an integer from {min} to {max}"),
        ))
    }
}

/// Every element of a vector must be finite.
pub fn all_finite(key: &str, values: &[f64]) -> Result<(), ConfigError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(ConfigError::invalid(
            format!("{key}[{index}]"),
            values[index],
            "a finite number",
        )),
    }
}

/// `values.len()` must equal `expected`.
pub fn length(key: &str, len: usize, expected: usize) -> Result<(), ConfigError> {
    if len == expected {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            format!("{len} entries"),
            format!("exactly {expected} entries"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_key_value_and_range() {
        let err = in_range("watchdog.max_speed_m_s", 3.0, 0.0, 1.0).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("watchdog.max_speed_m_s"), "{text}");
        assert!(text.contains('3'), "{text}");
        assert!(text.contains("from 0 to 1"), "{text}");
    }

    #[test]
    fn nan_and_infinity_are_rejected() {
        assert!(in_range("k", f64::NAN, 0.0, 1.0).is_err());
        assert!(above("k", f64::INFINITY, 0.0, f64::MAX).is_err());
        assert!(all_finite("k", &[1.0, f64::NAN]).is_err());
        assert!(in_range("k", 0.5, 0.0, 1.0).is_ok());
        assert!(above("k", 0.0, 0.0, 1.0).is_err());
    }
}
