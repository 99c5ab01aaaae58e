//! What can go wrong when the input core is built. `step` itself never fails.

use efds_config::ConfigError;

/// An input core that could not be built: bad parameters or a CSV
/// file that does not parse. CSV errors name the line (1-based, as an editor shows it), the
/// column (1-based, and its name) and the value.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The `[input]` section is not valid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The vehicle's steering ratio is out of range.
    #[error("steering ratio {0} is not allowed: expected a finite number from 1 to 50")]
    SteeringRatio(f64),
    /// `input.source = "csv"` but the shell passed no file contents.
    #[error("input.source = \"csv\" needs the contents of input.csv_path, none were given")]
    MissingCsvText,
    /// The CSV text has no header line.
    #[error("CSV has no header line: expected `{expected}`")]
    CsvNoHeader {
        /// The expected header.
        expected: &'static str,
    },
    /// A header column is missing, unknown, repeated or out of place.
    #[error(
        "CSV line {line}, column {column}: header `{found}` is not allowed: expected {expected}"
    )]
    CsvHeader {
        /// Line of the header.
        line: usize,
        /// Column, 1-based.
        column: usize,
        /// The name found (empty when the column is missing).
        found: String,
        /// What is allowed there.
        expected: String,
    },
    /// A data line has more or fewer fields than the header.
    #[error("CSV line {line}: {found} fields, expected {expected} (one per header column)")]
    CsvFieldCount {
        /// The line.
        line: usize,
        /// Fields found.
        found: usize,
        /// Columns in the header.
        expected: usize,
    },
    /// A value does not parse or is out of range.
    #[error("CSV line {line}, column {column} (`{name}`): value `{value}` is not allowed: expected {expected}")]
    CsvValue {
        /// The line.
        line: usize,
        /// Column, 1-based.
        column: usize,
        /// Column name.
        name: &'static str,
        /// The text found.
        value: String,
        /// What is allowed.
        expected: String,
    },
    /// The CSV has a header but no data line.
    #[error("CSV has a header but no data lines")]
    CsvNoRows,
}
