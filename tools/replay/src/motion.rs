//! Recorded vehicle motion for `replay --motion FILE.csv`: a CSV with the columns
//! [`MOTION_COLUMNS`] (any order; other columns ignored; `#` comments and blank lines
//! skipped), any sample rate, resampled to the tick by linear interpolation; and for
//! `replay --from-mcap FILE.mcap`: the recorded `VehicleMotion` samples
//! ([`MotionTrack::from_samples`], [`MotionTrack::from_vehicle_motion`]).
//!
//! `f_z_m_s2` is the specific force including gravity (+9.81 m/s² standing still,
//! docs/models.md §0); rates are body rates p, q, r.

use shared_types::VehicleMotion;

/// The columns a motion CSV must have.
pub const MOTION_COLUMNS: [&str; 7] = [
    "t_s",
    "f_x_m_s2",
    "f_y_m_s2",
    "f_z_m_s2",
    "roll_rate_rad_s",
    "pitch_rate_rad_s",
    "yaw_rate_rad_s",
];

/// Why a motion CSV was refused: the line (1-based) and column it concerns.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionCsvError {
    /// No header line.
    #[error("motion CSV is empty: expected a header line with the columns {}", MOTION_COLUMNS.join(","))]
    Empty,
    /// A required column is missing from the header.
    #[error("motion CSV line {line}: missing column {column:?} (required: {})", MOTION_COLUMNS.join(","))]
    MissingColumn {
        /// The header's line.
        line: usize,
        /// The column missing.
        column: &'static str,
    },
    /// A column appears twice.
    #[error("motion CSV line {line}: column {column:?} appears twice")]
    DuplicateColumn {
        /// The header's line.
        line: usize,
        /// The column.
        column: String,
    },
    /// A row has fewer fields than the header.
    #[error("motion CSV line {line}: {found} fields, the header has {expected}")]
    FieldCount {
        /// The line.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field is not a finite number.
    #[error("motion CSV line {line}, column {column:?}: {value:?} is not a finite number")]
    NotANumber {
        /// The line.
        line: usize,
        /// The column.
        column: &'static str,
        /// The text found.
        value: String,
    },
    /// Time does not increase.
    #[error("motion CSV line {line}, column \"t_s\": {t_s} s is not after the previous row's {previous_s} s (time must increase)")]
    TimeNotIncreasing {
        /// The line.
        line: usize,
        /// Its time, s.
        t_s: f64,
        /// The previous row's time, s.
        previous_s: f64,
    },
    /// Fewer than two rows.
    #[error("motion CSV has {rows} data rows: at least 2 are needed")]
    TooShort {
        /// Rows found.
        rows: usize,
    },
}

/// Why recorded motion samples were refused: the sample (0-based, in the order given)
/// it concerns.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionSamplesError {
    /// A time or value is NaN or infinite.
    #[error("motion sample {index} (t_s = {t_s}): {field} is not a finite number")]
    NotFinite {
        /// The sample.
        index: usize,
        /// Its time, s.
        t_s: f64,
        /// Which value.
        field: &'static str,
    },
    /// Time does not increase (and the sample is not an exact repeat of the previous one).
    #[error("motion sample {index}: t_s = {t_s} s is not after the previous sample's {previous_s} s (time must increase; only exact repeats of a sample are skipped)")]
    TimeNotIncreasing {
        /// The sample.
        index: usize,
        /// Its time, s.
        t_s: f64,
        /// The previous kept sample's time, s.
        previous_s: f64,
    },
    /// Fewer than two distinct samples.
    #[error("{samples} distinct motion samples: at least 2 are needed")]
    TooShort {
        /// Distinct samples found.
        samples: usize,
    },
}

/// A [`MotionTrack`] made from samples, and how many exact repeats were skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledTrack {
    /// The track.
    pub track: MotionTrack,
    /// Samples identical (time and every value) to the one before, skipped.
    pub duplicates_skipped: usize,
}

/// A recorded vehicle motion: times and (f_x, f_y, f_z, p, q, r) per row.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionTrack {
    t_s: Vec<f64>,
    rows: Vec<[f64; 6]>,
}

impl MotionTrack {
    /// Parse the CSV text.
    pub fn parse(text: &str) -> Result<Self, MotionCsvError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let (header_line, header) = lines.next().ok_or(MotionCsvError::Empty)?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        for (i, name) in names.iter().enumerate() {
            if names[..i].contains(name) {
                return Err(MotionCsvError::DuplicateColumn {
                    line: header_line,
                    column: (*name).to_string(),
                });
            }
        }
        let mut index = [0_usize; 7];
        for (slot, column) in index.iter_mut().zip(MOTION_COLUMNS) {
            *slot =
                names
                    .iter()
                    .position(|n| *n == column)
                    .ok_or(MotionCsvError::MissingColumn {
                        line: header_line,
                        column,
                    })?;
        }
        let mut t_s = Vec::new();
        let mut rows = Vec::new();
        for (line, text) in lines {
            let fields: Vec<&str> = text.split(',').map(str::trim).collect();
            if fields.len() < names.len() {
                return Err(MotionCsvError::FieldCount {
                    line,
                    found: fields.len(),
                    expected: names.len(),
                });
            }
            let mut values = [0.0; 7];
            for ((value, &i), column) in values.iter_mut().zip(&index).zip(MOTION_COLUMNS) {
                let field = fields[i];
                *value = field
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| MotionCsvError::NotANumber {
                        line,
                        column,
                        value: field.to_string(),
                    })?;
            }
            if let Some(&previous_s) = t_s.last() {
                if values[0] <= previous_s {
                    return Err(MotionCsvError::TimeNotIncreasing {
                        line,
                        t_s: values[0],
                        previous_s,
                    });
                }
            }
            t_s.push(values[0]);
            rows.push([
                values[1], values[2], values[3], values[4], values[5], values[6],
            ]);
        }
        if rows.len() < 2 {
            return Err(MotionCsvError::TooShort { rows: rows.len() });
        }
        Ok(Self { t_s, rows })
    }

    /// A track from samples `(t_s, [f_x, f_y, f_z, p, q, r])` in time order. A sample
    /// identical in time and every value to the previous one (the same sample recorded
    /// twice) is skipped and counted; any other time that does not increase is refused,
    /// as are non-finite values and fewer than two distinct samples.
    pub fn from_samples(samples: &[(f64, [f64; 6])]) -> Result<SampledTrack, MotionSamplesError> {
        const FIELDS: [&str; 6] = [
            "f_x_m_s2",
            "f_y_m_s2",
            "f_z_m_s2",
            "roll_rate_rad_s",
            "pitch_rate_rad_s",
            "yaw_rate_rad_s",
        ];
        let mut t_s: Vec<f64> = Vec::with_capacity(samples.len());
        let mut rows: Vec<[f64; 6]> = Vec::with_capacity(samples.len());
        let mut duplicates_skipped = 0;
        for (index, &(t, row)) in samples.iter().enumerate() {
            if !t.is_finite() {
                return Err(MotionSamplesError::NotFinite {
                    index,
                    t_s: t,
                    field: "t_s",
                });
            }
            if let Some(i) = row.iter().position(|v| !v.is_finite()) {
                return Err(MotionSamplesError::NotFinite {
                    index,
                    t_s: t,
                    field: FIELDS[i],
                });
            }
            if let (Some(&previous_s), Some(previous_row)) = (t_s.last(), rows.last()) {
                if t == previous_s && row == *previous_row {
                    duplicates_skipped += 1;
                    continue;
                }
                if t <= previous_s {
                    return Err(MotionSamplesError::TimeNotIncreasing {
                        index,
                        t_s: t,
                        previous_s,
                    });
                }
            }
            t_s.push(t);
            rows.push(row);
        }
        if rows.len() < 2 {
            return Err(MotionSamplesError::TooShort {
                samples: rows.len(),
            });
        }
        Ok(SampledTrack {
            track: Self { t_s, rows },
            duplicates_skipped,
        })
    }

    /// A track from recorded vehicle motion (`replay --from-mcap`): time = the sample's
    /// `t_s`, rows = `specific_force_head_m_s2` and `angular_velocity_rad_s`; see
    /// [`Self::from_samples`].
    pub fn from_vehicle_motion(
        samples: &[VehicleMotion],
    ) -> Result<SampledTrack, MotionSamplesError> {
        let rows: Vec<(f64, [f64; 6])> = samples
            .iter()
            .map(|m| {
                let [f_x, f_y, f_z] = m.specific_force_head_m_s2;
                let [p, q, r] = m.angular_velocity_rad_s;
                (m.t_s, [f_x, f_y, f_z, p, q, r])
            })
            .collect();
        Self::from_samples(&rows)
    }

    /// The first sample's time, s.
    pub fn start_s(&self) -> f64 {
        self.t_s.first().copied().unwrap_or(0.0)
    }

    /// The span from the first to the last sample, s.
    pub fn duration_s(&self) -> f64 {
        self.t_s.last().copied().unwrap_or(0.0) - self.start_s()
    }

    /// (f_x, f_y, f_z, p, q, r) at `t_s` (CSV time), linearly interpolated; held at the
    /// first and last row outside the recording.
    pub fn sample(&self, t_s: f64) -> [f64; 6] {
        let upper = self.t_s.partition_point(|t| *t <= t_s);
        if upper == 0 {
            return self.rows[0];
        }
        if upper >= self.t_s.len() {
            return self.rows[self.rows.len() - 1];
        }
        let (t0, t1) = (self.t_s[upper - 1], self.t_s[upper]);
        let w = (t_s - t0) / (t1 - t0);
        let (a, b) = (self.rows[upper - 1], self.rows[upper]);
        let mut out = [0.0; 6];
        for i in 0..6 {
            out[i] = a[i] + w * (b[i] - a[i]);
        }
        out
    }

    /// The vehicle motion at `t_s` (CSV time): specific force and body rates; the other
    /// fields are zero.
    pub fn motion(&self, t_s: f64) -> VehicleMotion {
        let [f_x, f_y, f_z, p, q, r] = self.sample(t_s);
        VehicleMotion {
            t_s,
            specific_force_head_m_s2: [f_x, f_y, f_z],
            angular_velocity_rad_s: [p, q, r],
            ..VehicleMotion::default()
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const HEADER: &str =
        "t_s,f_x_m_s2,f_y_m_s2,f_z_m_s2,roll_rate_rad_s,pitch_rate_rad_s,yaw_rate_rad_s";

    #[test]
    fn interpolates_linearly_and_holds_the_ends() {
        let text = format!(
            "{HEADER}\n0,0,0,9.81,0,0,0\n0.1,1,2,9.81,0.1,0,0\n# c\n\n0.3,-1,2,9.81,0.1,0,0\n"
        );
        let track = MotionTrack::parse(&text).unwrap();
        assert!((track.duration_s() - 0.3).abs() < 1e-15);
        // t = 0.05: halfway 0 → 1
        assert!((track.sample(0.05)[0] - 0.5).abs() < 1e-12);
        // t = 0.25: three quarters 1 → −1 = −0.5
        assert!((track.sample(0.25)[0] + 0.5).abs() < 1e-12);
        assert_eq!(track.sample(-1.0)[0], 0.0);
        assert_eq!(track.sample(5.0)[0], -1.0);
        assert_eq!(track.motion(0.1).angular_velocity_rad_s, [0.1, 0.0, 0.0]);
    }

    #[test]
    fn columns_in_any_order_and_extra_columns_are_accepted() {
        let text = "extra,yaw_rate_rad_s,pitch_rate_rad_s,roll_rate_rad_s,f_z_m_s2,f_y_m_s2,f_x_m_s2,t_s\nx,3,2,1,9.81,0.5,0.25,0\ny,3,2,1,9.81,0.5,0.25,1\n";
        let track = MotionTrack::parse(text).unwrap();
        assert_eq!(track.sample(0.5), [0.25, 0.5, 9.81, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn errors_name_line_and_column() {
        let missing = MotionTrack::parse("t_s,f_x_m_s2\n0,0\n")
            .unwrap_err()
            .to_string();
        assert!(
            missing.contains("line 1") && missing.contains("f_y_m_s2"),
            "{missing}"
        );
        let bad = format!("{HEADER}\n0,0,0,9.81,0,0,0\n0.1,0,abc,9.81,0,0,0\n");
        let err = MotionTrack::parse(&bad).unwrap_err().to_string();
        assert!(
            err.contains("line 3") && err.contains("f_y_m_s2") && err.contains("abc"),
            "{err}"
        );
        let back = format!("{HEADER}\n0,0,0,9.81,0,0,0\n0,0,0,9.81,0,0,0\n");
        let err = MotionTrack::parse(&back).unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("t_s"), "{err}");
        let short = format!("{HEADER}\n0,0,0\n");
        let err = MotionTrack::parse(&short).unwrap_err().to_string();
        assert!(err.contains("line 2") && err.contains("3 fields"), "{err}");
        let nan = format!("{HEADER}\n0,0,0,NaN,0,0,0\n");
        assert!(MotionTrack::parse(&nan)
            .unwrap_err()
            .to_string()
            .contains("f_z_m_s2"));
        assert_eq!(
            MotionTrack::parse(&format!("{HEADER}\n0,0,0,9.81,0,0,0\n")),
            Err(MotionCsvError::TooShort { rows: 1 })
        );
        assert_eq!(MotionTrack::parse("\n# only\n"), Err(MotionCsvError::Empty));
    }

    #[test]
    fn samples_keep_their_times_skip_exact_repeats_and_refuse_going_back() {
        let row = |f_x: f64| [f_x, 0.0, 9.81, 0.0, 0.01, 0.0];
        let samples = [
            (2.0, row(0.0)),
            (2.5, row(-1.0)),
            (2.5, row(-1.0)), // the same sample twice: skipped
            (3.0, row(-3.0)),
        ];
        let made = MotionTrack::from_samples(&samples).unwrap();
        assert_eq!(made.duplicates_skipped, 1);
        let track = made.track;
        assert_eq!(track.start_s(), 2.0);
        assert_eq!(track.duration_s(), 1.0);
        // t = 2.75: halfway −1 → −3
        assert!((track.sample(2.75)[0] + 2.0).abs() < 1e-12);
        assert_eq!(track.sample(2.5), row(-1.0));
        // A different sample at the same time is refused, naming it.
        let clash = [(0.0, row(0.0)), (1.0, row(1.0)), (1.0, row(2.0))];
        assert_eq!(
            MotionTrack::from_samples(&clash),
            Err(MotionSamplesError::TimeNotIncreasing {
                index: 2,
                t_s: 1.0,
                previous_s: 1.0
            })
        );
        let back = [(0.0, row(0.0)), (1.0, row(1.0)), (0.5, row(1.0))];
        let err = MotionTrack::from_samples(&back).unwrap_err().to_string();
        assert!(err.contains("sample 2") && err.contains("0.5"), "{err}");
        let nan = [(0.0, row(0.0)), (1.0, [0.0, f64::NAN, 9.81, 0.0, 0.0, 0.0])];
        let err = MotionTrack::from_samples(&nan).unwrap_err().to_string();
        assert!(
            err.contains("f_y_m_s2") && err.contains("sample 1"),
            "{err}"
        );
        assert_eq!(
            MotionTrack::from_samples(&[(0.0, row(0.0)), (0.0, row(0.0))]),
            Err(MotionSamplesError::TooShort { samples: 1 })
        );
        // From VehicleMotion: t_s, specific force at the head and body rates.
        let motions: Vec<VehicleMotion> = (0..3)
            .map(|k| VehicleMotion {
                t_s: 10.0 + f64::from(k) * 0.001,
                specific_force_head_m_s2: [-3.0, 0.5, 9.81],
                angular_velocity_rad_s: [0.1, 0.2, f64::from(k)],
                speed_m_s: 20.0,
                ..VehicleMotion::default()
            })
            .collect();
        let track = MotionTrack::from_vehicle_motion(&motions).unwrap().track;
        assert_eq!(track.start_s(), 10.0);
        assert_eq!(track.sample(11.0), [-3.0, 0.5, 9.81, 0.1, 0.2, 2.0]);
        assert!((track.duration_s() - 0.002).abs() < 1e-12);
    }
}
