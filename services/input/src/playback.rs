//! Playback of a recorded drive from CSV text.
//!
//! Format: a header line, then one line per sample. Required columns, in this order:
//! `t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio`; then optionally, in any order,
//! `clutch_ratio`, `gear`, `buttons`. Empty lines and lines starting with `#` are skipped.
//! Times (s) must be finite and strictly increasing; the steering-wheel angle (rad, positive
//! left) within ±540° (±3π rad); the pedals within 0…1; the gear an integer from −1 to 8;
//! the buttons an integer of [`shared_types::buttons`] bits. Missing optional columns are
//! clutch 0, gear 1, no buttons.
//!
//! Between two rows the continuous channels (steering, pedals) are interpolated linearly;
//! the discrete ones (gear, buttons) keep the value of the earlier row. Before the first row
//! the first row is played; from the last row's time on, the last row is held and the
//! playback is finished.

use std::f64::consts::PI;

use shared_types::buttons;

use crate::InputError;

/// The required header, for messages.
const HEADER_TEXT: &str =
    "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio[,clutch_ratio][,gear][,buttons]";

const REQUIRED_COLUMNS: [Column; 4] = [
    Column::Time,
    Column::SteeringWheel,
    Column::Throttle,
    Column::Brake,
];

const OPTIONAL_COLUMNS: [Column; 3] = [Column::Clutch, Column::Gear, Column::Buttons];

const KNOWN_BUTTONS: u32 = buttons::START
    | buttons::PARK
    | buttons::ESTOP
    | buttons::RESET
    | buttons::INDICATOR_LEFT
    | buttons::INDICATOR_RIGHT;

/// Largest steering-wheel angle accepted, rad (540°).
const MAX_STEERING_WHEEL_ANGLE_RAD: f64 = 3.0 * PI;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Column {
    Time,
    SteeringWheel,
    Throttle,
    Brake,
    Clutch,
    Gear,
    Buttons,
}

impl Column {
    fn name(self) -> &'static str {
        match self {
            Column::Time => "t_s",
            Column::SteeringWheel => "steering_wheel_angle_rad",
            Column::Throttle => "throttle_ratio",
            Column::Brake => "brake_ratio",
            Column::Clutch => "clutch_ratio",
            Column::Gear => "gear",
            Column::Buttons => "buttons",
        }
    }
}

/// One row of a recorded drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CsvRow {
    /// Time since the start of the recording, s.
    pub t_s: f64,
    /// Steering-wheel angle, rad, positive left.
    pub steering_wheel_angle_rad: f64,
    /// Throttle pedal, 0…1.
    pub throttle_ratio: f64,
    /// Brake pedal, 0…1.
    pub brake_ratio: f64,
    /// Clutch pedal, 0 (engaged) … 1.
    pub clutch_ratio: f64,
    /// Gear, −1…8.
    pub gear: i32,
    /// Buttons, bits of [`shared_types::buttons`].
    pub buttons: u32,
}

impl Default for CsvRow {
    fn default() -> Self {
        Self {
            t_s: 0.0,
            steering_wheel_angle_rad: 0.0,
            throttle_ratio: 0.0,
            brake_ratio: 0.0,
            clutch_ratio: 0.0,
            gear: 1,
            buttons: 0,
        }
    }
}

/// A parsed recording, played back by time.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvPlayback {
    /// At least one row, times strictly increasing.
    rows: Vec<CsvRow>,
}

impl CsvPlayback {
    /// Parse CSV text (the contents of the file; the shell reads it).
    pub fn from_csv_str(text: &str) -> Result<Self, InputError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(index, line)| (index + 1, line.trim()))
            .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'));
        let (header_line, header) = lines.next().ok_or(InputError::CsvNoHeader {
            expected: HEADER_TEXT,
        })?;
        let columns = parse_header(header_line, header)?;
        let mut rows: Vec<CsvRow> = Vec::new();
        for (line, text) in lines {
            let row = parse_row(line, text, &columns, rows.last())?;
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(InputError::CsvNoRows);
        }
        Ok(Self { rows })
    }

    /// The rows, times strictly increasing (at least one).
    pub fn rows(&self) -> &[CsvRow] {
        &self.rows
    }

    /// Time of the last row, s.
    pub fn end_s(&self) -> f64 {
        self.rows.last().map_or(0.0, |row| row.t_s)
    }

    /// The controls at `t_s` (s) and whether the recording has ended (t ≥ last row's time).
    pub fn sample(&self, t_s: f64) -> (CsvRow, bool) {
        let later = self.rows.partition_point(|row| row.t_s <= t_s);
        let before = later.checked_sub(1).and_then(|index| self.rows.get(index));
        match (before, self.rows.get(later)) {
            (Some(a), Some(b)) => {
                let fraction = (t_s - a.t_s) / (b.t_s - a.t_s);
                let blend = |from: f64, to: f64| from + (to - from) * fraction;
                (
                    CsvRow {
                        t_s,
                        steering_wheel_angle_rad: blend(
                            a.steering_wheel_angle_rad,
                            b.steering_wheel_angle_rad,
                        ),
                        throttle_ratio: blend(a.throttle_ratio, b.throttle_ratio),
                        brake_ratio: blend(a.brake_ratio, b.brake_ratio),
                        clutch_ratio: blend(a.clutch_ratio, b.clutch_ratio),
                        gear: a.gear,
                        buttons: a.buttons,
                    },
                    false,
                )
            }
            (Some(last), None) => (CsvRow { t_s, ..*last }, true),
            (None, Some(first)) => (CsvRow { t_s, ..*first }, false),
            (None, None) => (
                CsvRow {
                    t_s,
                    ..CsvRow::default()
                },
                true,
            ),
        }
    }
}

fn parse_header(line: usize, header: &str) -> Result<Vec<Column>, InputError> {
    let mut columns: Vec<Column> = Vec::new();
    for (index, name) in header.split(',').map(str::trim).enumerate() {
        let column_number = index + 1;
        let header_error = |expected: String| InputError::CsvHeader {
            line,
            column: column_number,
            found: name.to_string(),
            expected,
        };
        if let Some(required) = REQUIRED_COLUMNS.get(index) {
            if name != required.name() {
                return Err(header_error(format!(
                    "`{}` (the header must start with `t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio`)",
                    required.name()
                )));
            }
            columns.push(*required);
            continue;
        }
        let optional = OPTIONAL_COLUMNS
            .iter()
            .copied()
            .find(|column| column.name() == name)
            .ok_or_else(|| header_error("one of `clutch_ratio`, `gear`, `buttons`".into()))?;
        if columns.contains(&optional) {
            return Err(header_error(format!("`{}` only once", optional.name())));
        }
        columns.push(optional);
    }
    if let Some(missing) = REQUIRED_COLUMNS.get(columns.len()) {
        return Err(InputError::CsvHeader {
            line,
            column: columns.len() + 1,
            found: String::new(),
            expected: format!("`{}`", missing.name()),
        });
    }
    Ok(columns)
}

fn parse_row(
    line: usize,
    text: &str,
    columns: &[Column],
    previous: Option<&CsvRow>,
) -> Result<CsvRow, InputError> {
    let found = text.split(',').count();
    if found != columns.len() {
        return Err(InputError::CsvFieldCount {
            line,
            found,
            expected: columns.len(),
        });
    }
    let mut row = CsvRow::default();
    for (index, (column, field)) in columns
        .iter()
        .zip(text.split(',').map(str::trim))
        .enumerate()
    {
        let value_error = |expected: String| InputError::CsvValue {
            line,
            column: index + 1,
            name: column.name(),
            value: field.to_string(),
            expected,
        };
        match column {
            Column::Gear => {
                row.gear = field
                    .parse::<i32>()
                    .ok()
                    .filter(|gear| (-1..=8).contains(gear))
                    .ok_or_else(|| value_error("an integer gear from -1 to 8".into()))?;
            }
            Column::Buttons => {
                row.buttons = field
                    .parse::<u32>()
                    .ok()
                    .filter(|bits| bits & !KNOWN_BUTTONS == 0)
                    .ok_or_else(|| {
                        value_error(format!(
                            "an integer of button bits within {KNOWN_BUTTONS} (start 1, park 2, e-stop 4, reset 8, left indicator 16, right indicator 32)"
                        ))
                    })?;
            }
            Column::Time => {
                let t_s =
                    parse_number(field).ok_or_else(|| value_error("a finite time in s".into()))?;
                if let Some(previous) = previous {
                    if t_s <= previous.t_s {
                        return Err(value_error(format!(
                            "a time greater than the previous row's {} s (times must be strictly increasing)",
                            previous.t_s
                        )));
                    }
                }
                row.t_s = t_s;
            }
            Column::SteeringWheel => {
                row.steering_wheel_angle_rad = parse_number(field)
                    .filter(|angle| angle.abs() <= MAX_STEERING_WHEEL_ANGLE_RAD)
                    .ok_or_else(|| {
                        value_error(format!(
                            "a number from -{MAX_STEERING_WHEEL_ANGLE_RAD} to {MAX_STEERING_WHEEL_ANGLE_RAD} rad (±540°)"
                        ))
                    })?;
            }
            Column::Throttle | Column::Brake | Column::Clutch => {
                let ratio = parse_number(field)
                    .filter(|ratio| (0.0..=1.0).contains(ratio))
                    .ok_or_else(|| value_error("a number from 0 to 1".into()))?;
                match column {
                    Column::Throttle => row.throttle_ratio = ratio,
                    Column::Brake => row.brake_ratio = ratio,
                    _ => row.clutch_ratio = ratio,
                }
            }
        }
    }
    Ok(row)
}

fn parse_number(field: &str) -> Option<f64> {
    field.parse::<f64>().ok().filter(|value| value.is_finite())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const RECORDING: &str = "\
t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,gear,buttons
0.0,0.0,0.2,0.0,1,0
1.0,0.5,0.6,0.0,2,1
# a comment

2.0,-0.5,0.0,0.8,2,0
";

    #[test]
    fn interpolates_linearly_between_rows() {
        let playback = CsvPlayback::from_csv_str(RECORDING).unwrap();
        // t = 0.26 s, 26 % of the way from row 1 to row 2: steering 0.26·0.5 = 0.13 rad,
        // throttle 0.2 + 0.26·0.4 = 0.304; gear and buttons of the earlier row (1, 0).
        let (row, finished) = playback.sample(0.26);
        assert!(
            (row.steering_wheel_angle_rad - 0.13).abs() < 1e-12,
            "{row:?}"
        );
        assert!((row.throttle_ratio - 0.304).abs() < 1e-12, "{row:?}");
        assert_eq!(
            (row.brake_ratio, row.gear, row.buttons, finished),
            (0.0, 1, 0, false)
        );
        // t = 1.5 s: steering 0.5 − 0.5·1.0 = 0, throttle 0.3, brake 0.4; gear 2, buttons 1.
        let (row, _) = playback.sample(1.5);
        assert!(row.steering_wheel_angle_rad.abs() < 1e-12);
        assert!((row.throttle_ratio - 0.3).abs() < 1e-12);
        assert!((row.brake_ratio - 0.4).abs() < 1e-12);
        assert_eq!((row.gear, row.buttons, row.clutch_ratio), (2, 1, 0.0));
    }

    #[test]
    fn holds_the_last_row_and_finishes() {
        let playback = CsvPlayback::from_csv_str(RECORDING).unwrap();
        assert_eq!(playback.end_s(), 2.0);
        let (row, finished) = playback.sample(1.98);
        assert!(!finished && row.brake_ratio < 0.8);
        for t_s in [2.0, 2.02, 100.0] {
            let (row, finished) = playback.sample(t_s);
            assert!(finished);
            assert_eq!(
                (
                    row.steering_wheel_angle_rad,
                    row.throttle_ratio,
                    row.brake_ratio,
                    row.gear
                ),
                (-0.5, 0.0, 0.8, 2)
            );
        }
    }

    #[test]
    fn before_the_first_row_plays_the_first_row() {
        let playback = CsvPlayback::from_csv_str(
            "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n1,0.1,0.5,0\n2,0,0,0\n",
        )
        .unwrap();
        let (row, finished) = playback.sample(0.0);
        assert_eq!(
            (row.steering_wheel_angle_rad, row.throttle_ratio, finished),
            (0.1, 0.5, false)
        );
        assert_eq!((row.gear, row.clutch_ratio, row.buttons), (1, 0.0, 0));
    }

    #[test]
    fn a_recorded_drive_may_carry_the_turn_indicators() {
        // 16 left, 32 right (shared_types::buttons), with a start (1) on the first row.
        let text = "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,buttons\n0,0,0,0,17\n0.02,0,0,0,32\n";
        let playback = CsvPlayback::from_csv_str(text).unwrap();
        let buttons: Vec<u32> = playback.rows().iter().map(|row| row.buttons).collect();
        assert_eq!(
            buttons,
            [
                buttons::START | buttons::INDICATOR_LEFT,
                buttons::INDICATOR_RIGHT
            ]
        );
    }

    fn error_text(text: &str) -> String {
        CsvPlayback::from_csv_str(text).unwrap_err().to_string()
    }

    #[test]
    fn a_bad_value_is_named_by_line_column_and_value() {
        let text =
            "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n0,0,0,0\n0.02,0,1.5,0\n";
        let err = CsvPlayback::from_csv_str(text).unwrap_err();
        match &err {
            InputError::CsvValue {
                line,
                column,
                name,
                value,
                ..
            } => assert_eq!(
                (*line, *column, *name, value.as_str()),
                (3, 3, "throttle_ratio", "1.5")
            ),
            other => panic!("{other}"),
        }
        let message = err.to_string();
        assert!(
            message.contains("line 3")
                && message.contains("throttle_ratio")
                && message.contains("1.5"),
            "{message}"
        );
        let message =
            error_text("t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n0,abc,0,0\n");
        assert!(
            message.contains("line 2") && message.contains("column 2") && message.contains("abc"),
            "{message}"
        );
    }

    #[test]
    fn a_time_that_does_not_increase_is_named() {
        let text = "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n0,0,0,0\n0.02,0,0,0\n0.02,0,0,0\n";
        let err = CsvPlayback::from_csv_str(text).unwrap_err();
        match &err {
            InputError::CsvValue {
                line, column, name, ..
            } => assert_eq!((*line, *column, *name), (4, 1, "t_s")),
            other => panic!("{other}"),
        }
        let message = err.to_string();
        assert!(
            message.contains("line 4") && message.contains("t_s") && message.contains("0.02"),
            "{message}"
        );
        let message = error_text(
            "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n1,0,0,0\n0.5,0,0,0\n",
        );
        assert!(message.contains("line 3"), "{message}");
    }

    #[test]
    fn header_is_required_and_checked() {
        let message = error_text("0,0,0,0\n");
        assert!(
            message.contains("line 1") && message.contains("column 1") && message.contains("t_s"),
            "{message}"
        );
        let message =
            error_text("t_s,steering_wheel_angle_rad,brake_ratio,throttle_ratio\n0,0,0,0\n");
        assert!(
            message.contains("column 3") && message.contains("throttle_ratio"),
            "{message}"
        );
        let message =
            error_text("t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,horn\n0,0,0,0,1\n");
        assert!(
            message.contains("column 5") && message.contains("horn"),
            "{message}"
        );
        let message = error_text("t_s,steering_wheel_angle_rad,throttle_ratio\n0,0,0\n");
        assert!(
            message.contains("column 4") && message.contains("brake_ratio"),
            "{message}"
        );
        let message =
            error_text("t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,gear,gear\n");
        assert!(
            message.contains("column 6") && message.contains("once"),
            "{message}"
        );
        assert!(matches!(
            CsvPlayback::from_csv_str(""),
            Err(InputError::CsvNoHeader { .. })
        ));
        assert!(matches!(
            CsvPlayback::from_csv_str("t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n"),
            Err(InputError::CsvNoRows)
        ));
    }

    #[test]
    fn field_count_gear_and_buttons_are_checked() {
        let message =
            error_text("t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n0,0,0\n");
        assert!(
            message.contains("line 2") && message.contains("3 fields"),
            "{message}"
        );
        let message =
            error_text("t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,gear\n0,0,0,0,9\n");
        assert!(
            message.contains("column 5") && message.contains("`9`"),
            "{message}"
        );
        let message = error_text(
            "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,buttons\n0,0,0,0,64\n",
        );
        assert!(
            message.contains("column 5") && message.contains("`64`"),
            "{message}"
        );
        let message =
            error_text("t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n0,9.5,0,0\n");
        assert!(
            message.contains("column 2") && message.contains("9.5"),
            "{message}"
        );
        let message =
            error_text("t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\nNaN,0,0,0\n");
        assert!(
            message.contains("column 1") && message.contains("NaN"),
            "{message}"
        );
    }
}
