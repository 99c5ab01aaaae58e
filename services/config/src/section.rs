//! One declaration per config key: [`config_section!`] writes the section's struct (serde,
//! unknown keys refused, every key optional), its `Default` from the declared values and
//! its range checks, so that a key's type, default and allowed range stand on one line.

/// Declare a config section.
///
/// ```text
/// config_section! {
///     /// `[watchdog]`.
///     pub struct WatchdogParams in "watchdog" |s| {
///         /// Actuator speed limit, m/s.
///         max_stroke_speed_m_s: f64 = 1.0, above(0.0, 10.0);
///         /// Speed of the return to the middle, m/s.
///         parking_speed_m_s: f64 = 0.05, above(0.0, s.max_stroke_speed_m_s);
///         /// A key without a range check (an enum, a string, a table).
///         format: PlcFormat = PlcFormat::V1;
///     }
/// }
/// ```
///
/// Each key is `name: Type = default` and, for numbers, one of the checks of
/// [`crate::check`]: `in_range(min, max)`, `above(min, max)` (min excluded) or
/// `int(min, max)`; a bound may name another key of the section through the binding
/// after the section name (`s.max_stroke_speed_m_s`). The generated `check_keys()` runs
/// the checks in declaration order (declare a key after the keys its bounds read) and its
/// error names `section.key`, the value and what is allowed, as every hand-written check
/// does; `check_keys_in(prefix)` does the same for a table nested under another name.
/// Checks that relate keys in other ways stay in the section's own `validate()`.
macro_rules! config_section {
    (
        $(#[$meta:meta])*
        pub struct $name:ident in $section:literal |$s:ident| {
            $(
                $(#[$field_meta:meta])*
                $field:ident : $ty:ty = $default:expr $(, $check:ident ( $lo:expr, $hi:expr ))? ;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, ::serde::Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $(
                $(#[$field_meta])*
                pub $field: $ty,
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                Self {
                    $($field: $default,)*
                }
            }
        }

        impl $name {
            /// The section's name in the config file.
            pub const SECTION: &'static str = $section;

            /// Range-check every key declared with a check, in declaration order.
            pub fn check_keys(&self) -> Result<(), $crate::ConfigError> {
                self.check_keys_in(Self::SECTION)
            }

            /// [`Self::check_keys`] for the section as it is nested under `prefix`
            /// (the keys are named `prefix.key`).
            #[allow(unused_variables)]
            pub fn check_keys_in(&self, prefix: &str) -> Result<(), $crate::ConfigError> {
                let $s = self;
                $($(
                    $crate::section::config_section!(@check $check,
                        &format!("{prefix}.{}", stringify!($field)), $s.$field, $lo, $hi);
                )?)*
                Ok(())
            }
        }
    };
    (@check in_range, $key:expr, $value:expr, $lo:expr, $hi:expr) => {
        $crate::check::in_range($key, $value, $lo, $hi)?
    };
    (@check above, $key:expr, $value:expr, $lo:expr, $hi:expr) => {
        $crate::check::above($key, $value, $lo, $hi)?
    };
    (@check int, $key:expr, $value:expr, $lo:expr, $hi:expr) => {
        $crate::check::int_in_range($key, i64::from($value), $lo, $hi)?
    };
}

pub(crate) use config_section;

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {

    config_section! {
        /// A section for the macro's own test.
        pub struct Sample in "sample" |s| {
            /// A bounded float.
            speed_m_s: f64 = 1.0, above(0.0, 10.0);
            /// Bounded by the key before it.
            slow_m_s: f64 = 0.5, in_range(0.0, s.speed_m_s);
            /// An integer.
            count: u32 = 3, int(1, 5);
            /// No check.
            name: String = "x".to_string();
        }
    }

    #[test]
    fn defaults_parsing_and_checks_come_from_the_one_declaration() {
        let sample = Sample::default();
        assert_eq!(
            (sample.speed_m_s, sample.slow_m_s, sample.count),
            (1.0, 0.5, 3)
        );
        assert_eq!(sample.name, "x");
        sample.check_keys().unwrap();
        // Every key is optional; an unknown one is refused by name.
        let parsed: Sample = toml::from_str("count = 4").unwrap();
        assert_eq!(
            parsed,
            Sample {
                count: 4,
                ..Sample::default()
            }
        );
        let err = toml::from_str::<Sample>("cuont = 4")
            .unwrap_err()
            .to_string();
        assert!(err.contains("cuont"), "{err}");
        // Each check names the key, the value and what is allowed; NaN never passes.
        let text = |s: Sample| s.check_keys().unwrap_err().to_string();
        let err = text(Sample {
            speed_m_s: 0.0,
            ..Sample::default()
        });
        assert!(
            err.contains("`sample.speed_m_s` = 0") && err.contains("greater than 0"),
            "{err}"
        );
        let err = text(Sample {
            slow_m_s: 2.0,
            ..Sample::default()
        });
        assert!(
            err.contains("`sample.slow_m_s` = 2") && err.contains("from 0 to 1"),
            "{err}"
        );
        let err = text(Sample {
            count: 9,
            ..Sample::default()
        });
        assert!(
            err.contains("`sample.count` = 9") && err.contains("integer from 1 to 5"),
            "{err}"
        );
        let err = text(Sample {
            speed_m_s: f64::NAN,
            ..Sample::default()
        });
        assert!(err.contains("sample.speed_m_s"), "{err}");
        let nested = Sample {
            count: 0,
            ..Sample::default()
        }
        .check_keys_in("outer.inner");
        assert_eq!(nested.unwrap_err().key(), Some("outer.inner.count"));
    }
}
