//! The config loader (`Config::from_toml_str`, what `Config::load` runs on the file's
//! text after `read_to_string`, which refuses text that is not UTF-8) under random input.
//!
//! Inputs are built from `config/default.toml` (compiled in): its parsed tree with
//! sections dropped, values scaled, set to NaN/±inf/extremes, changed in type, keys
//! deleted, unknown keys added, enum strings swapped, arrays resized, then written back
//! as TOML; its text with lines deleted, duplicated (duplicate keys and tables), swapped,
//! values replaced by edge tokens, random bytes spliced in, truncated; deep nesting; and
//! pure random bytes. An accepted config must pass its own validation again, give the
//! supervisor timeouts it can turn into a `Duration` (it would panic otherwise), socket
//! addresses, and a plc-sim that starts. Whether the IK, MCA and vehicle cores then
//! build from it is counted (`startup-refused-*` in the extra counters): they may refuse
//! a geometry or a filter the loader cannot judge on its own, with their own message.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use efds_config::{Config, ConfigError};
use efds_plc_sim::sim::{PlcSim, SimSettings};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use toml::{Table, Value};

use crate::bytes;
use crate::run::{FuzzTarget, Verdict};

/// The built-in default config, the seed of every structured input.
pub const DEFAULT_TOML: &str = include_str!("../../../config/default.toml");

/// Value tokens for text mutations: TOML edge cases, wrong types, garbage.
const VALUE_TOKENS: [&str; 32] = [
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "1e999",
    "-1e999",
    "1.7976931348623157e308",
    "5e-324",
    "-0.0",
    "0",
    "-1",
    "9223372036854775807",
    "-9223372036854775808",
    "99999999999999999999",
    "4294967296",
    "65536",
    "0x7FFFFFFF",
    "0b1",
    "1_000",
    "true",
    "\"\"",
    "\"two-track\"",
    "'fifo'",
    "\"\"\"multi\nline\"\"\"",
    "[]",
    "[1, \"a\"]",
    "{}",
    "{ x = 1 }",
    "1979-05-27T07:32:00Z",
    "\"\\u0000\"",
];

/// What a leaf of the default tree is, for mutations that keep or change its type.
#[derive(Debug, Clone)]
struct Leaf {
    path: Vec<String>,
    value: Value,
}

/// The config target.
#[derive(Debug)]
pub struct ConfigTarget {
    /// The default's sections in order, and each written alone as TOML.
    sections: Vec<(String, Value)>,
    section_text: Vec<String>,
    leaves: Vec<Leaf>,
    tables: Vec<Vec<String>>,
    strings: Vec<String>,
    keys: Vec<String>,
    lines: Vec<&'static str>,
    counters: BTreeMap<&'static str, u64>,
}

fn collect(table: &Table, prefix: &[String], target: &mut ConfigTarget) {
    target.tables.push(prefix.to_vec());
    for (key, value) in table {
        let mut path = prefix.to_vec();
        path.push(key.clone());
        if !target.keys.contains(key) {
            target.keys.push(key.clone());
        }
        match value {
            Value::Table(inner) => collect(inner, &path, target),
            leaf => {
                if let Value::String(text) = leaf {
                    if !target.strings.contains(text) {
                        target.strings.push(text.clone());
                    }
                }
                target.leaves.push(Leaf {
                    path,
                    value: leaf.clone(),
                });
            }
        }
    }
}

fn table_mut<'a>(table: &'a mut Table, path: &[String]) -> Option<&'a mut Table> {
    let mut current = table;
    for key in path {
        current = current.get_mut(key)?.as_table_mut()?;
    }
    Some(current)
}

fn value_mut<'a>(table: &'a mut Table, path: &[String]) -> Option<&'a mut Value> {
    let (last, parents) = path.split_last()?;
    table_mut(table, parents)?.get_mut(last)
}

/// A value of another type (or an odd value of the same).
fn other_type(rng: &mut ChaCha8Rng, strings: &[String]) -> Value {
    match rng.gen_range(0..7) {
        0 => Value::String(strings.choose(rng).cloned().unwrap_or_default()),
        1 => Value::Boolean(rng.gen()),
        2 => Value::Integer(rng.gen_range(-3..=3)),
        3 => Value::Float(rng.gen_range(-2.0..2.0)),
        4 => Value::Array(vec![Value::Integer(1); rng.gen_range(0..4)]),
        5 => {
            let mut inner = Table::new();
            inner.insert("x".into(), Value::Integer(1));
            Value::Table(inner)
        }
        _ => Value::String(String::new()),
    }
}

fn extreme_float(rng: &mut ChaCha8Rng) -> f64 {
    [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        -1.0,
        f64::MAX,
        f64::MIN,
        f64::MIN_POSITIVE,
        5e-324,
        1e-300,
        1e300,
    ][rng.gen_range(0..12)]
}

fn extreme_int(rng: &mut ChaCha8Rng) -> i64 {
    [
        0,
        -1,
        1,
        i64::MAX,
        i64::MIN,
        i64::from(u32::MAX),
        i64::from(u32::MAX) + 1,
        i64::from(i32::MIN),
        i64::from(u16::MAX) + 1,
        255,
        256,
    ][rng.gen_range(0..11)]
}

impl ConfigTarget {
    /// A target seeded from `config/default.toml`; fails only if that is not TOML.
    pub fn new() -> Result<Self, toml::de::Error> {
        let table: Table = toml::from_str(DEFAULT_TOML)?;
        let mut target = Self {
            sections: Vec::new(),
            section_text: Vec::new(),
            leaves: Vec::new(),
            tables: Vec::new(),
            strings: Vec::new(),
            keys: Vec::new(),
            lines: DEFAULT_TOML.lines().collect(),
            counters: BTreeMap::new(),
        };
        collect(&table, &[], &mut target);
        for (name, value) in table {
            let mut one = Table::new();
            one.insert(name.clone(), value.clone());
            target
                .section_text
                .push(toml::to_string(&one).unwrap_or_default());
            target.sections.push((name, value));
        }
        Ok(target)
    }

    fn count(&mut self, what: &'static str) {
        *self.counters.entry(what).or_default() += 1;
    }

    /// One mutation of `leaf` or of the table at `table_path` in `table` (which holds the
    /// sections they are in); returns a section to drop.
    fn mutate_tree(
        &self,
        rng: &mut ChaCha8Rng,
        leaf: &Leaf,
        table_path: &[String],
        table: &mut Table,
    ) -> Option<String> {
        match rng.gen_range(0..10) {
            // Plausible changes, most of which the loader accepts.
            0..=2 => {
                if let Some(value) = value_mut(table, &leaf.path) {
                    match value {
                        Value::Float(x) => *x *= rng.gen_range(0.5..2.0),
                        Value::Integer(n) => *n = (*n + rng.gen_range(-2..=2)).max(0),
                        Value::Boolean(b) => *b = !*b,
                        Value::String(s) => {
                            if let Some(pick) = self.strings.choose(rng) {
                                *s = pick.clone();
                            }
                        }
                        Value::Array(items) => {
                            for item in items.iter_mut() {
                                if let Value::Float(x) = item {
                                    *x += rng.gen_range(-0.05..0.05);
                                }
                            }
                        }
                        _ => {}
                    }
                }
            }
            3 => {
                if let Some(value) = value_mut(table, &leaf.path) {
                    *value = match leaf.value {
                        Value::Integer(_) => Value::Integer(extreme_int(rng)),
                        _ => Value::Float(extreme_float(rng)),
                    };
                }
            }
            4 => {
                if let Some(value) = value_mut(table, &leaf.path) {
                    *value = other_type(rng, &self.strings);
                }
            }
            5 => {
                if let Some((last, parents)) = leaf.path.split_last() {
                    if let Some(parent) = table_mut(table, parents) {
                        parent.remove(last);
                    }
                }
            }
            6 => {
                let key = match rng.gen_range(0..3) {
                    0 => format!("{}x", self.keys.choose(rng).map_or("k", String::as_str)),
                    1 => self.keys.choose(rng).cloned().unwrap_or_default(),
                    _ => format!("unknown_{}", rng.gen_range(0..1000)),
                };
                if let Some(parent) = table_mut(table, table_path) {
                    let value = other_type(rng, &self.strings);
                    parent.insert(key, value);
                }
            }
            7 => {
                if let Some(value) = value_mut(table, &leaf.path) {
                    *value = Value::String(match rng.gen_range(0..3) {
                        0 => self.strings.choose(rng).cloned().unwrap_or_default(),
                        1 => self
                            .strings
                            .choose(rng)
                            .map(|s| s.to_uppercase())
                            .unwrap_or_default(),
                        _ => (0..rng.gen_range(0..12))
                            .map(|_| char::from(rng.gen_range(0x20_u8..0x7F)))
                            .collect(),
                    });
                }
            }
            8 => {
                if let Some(Value::Array(items)) = value_mut(table, &leaf.path) {
                    match rng.gen_range(0..4) {
                        0 => {
                            items.pop();
                        }
                        1 => {
                            let copy = items.first().cloned().unwrap_or(Value::Float(0.0));
                            items.push(copy);
                        }
                        2 => items.clear(),
                        _ => {
                            if let Some(item) = items.choose_mut(rng) {
                                *item = match item {
                                    Value::Array(inner) => {
                                        inner.pop();
                                        Value::Array(inner.clone())
                                    }
                                    _ => Value::Float(extreme_float(rng)),
                                };
                            }
                        }
                    }
                } else if let Some(value) = value_mut(table, &leaf.path) {
                    *value = Value::Array(vec![value.clone()]);
                }
            }
            _ => {
                // A whole section removed or replaced by a plain value.
                if let Some(section) = leaf.path.first() {
                    if rng.gen_bool(0.5) {
                        return Some(section.clone());
                    }
                    table.insert(section.clone(), Value::Integer(3));
                }
            }
        }
        None
    }

    fn section_index(&self, name: &str) -> Option<usize> {
        self.sections
            .iter()
            .position(|(section, _)| section == name)
    }

    /// The default tree, sections dropped and mutated, as TOML. Only the sections a
    /// mutation touched are copied and written again; the others come from their text
    /// written once (writing the whole tree per input cost more than parsing it).
    fn tree_input(&self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        let subset = rng.gen_bool(0.3);
        let mut keep: Vec<bool> = self
            .sections
            .iter()
            .map(|_| !subset || rng.gen_bool(0.5))
            .collect();
        let rounds = match rng.gen_range(0..10) {
            0 => 0,
            1..=6 => 1,
            7 | 8 => 2,
            _ => rng.gen_range(3..=8),
        };
        let mut work = Table::new();
        for _ in 0..rounds {
            let (Some(leaf), Some(table_path)) = (self.leaves.choose(rng), self.tables.choose(rng))
            else {
                break;
            };
            for section in [leaf.path.first(), table_path.first()]
                .into_iter()
                .flatten()
            {
                if let Some(i) = self.section_index(section) {
                    if keep[i] && !work.contains_key(section) {
                        work.insert(section.clone(), self.sections[i].1.clone());
                    }
                }
            }
            if let Some(dropped) = self.mutate_tree(rng, leaf, table_path, &mut work) {
                if let Some(i) = self.section_index(&dropped) {
                    keep[i] = false;
                }
                work.remove(&dropped);
            }
        }
        // Plain values at the root first (TOML puts everything after a header into its
        // table), then the sections in order, then new tables.
        let mut root_values = Table::new();
        let mut new_tables = Table::new();
        for (key, value) in &work {
            let known = self.section_index(key).is_some();
            if !value.is_table() {
                root_values.insert(key.clone(), value.clone());
            } else if !known {
                new_tables.insert(key.clone(), value.clone());
            }
        }
        input.clear();
        let write = |table: &Table, input: &mut Vec<u8>| -> bool {
            match toml::to_string(table) {
                Ok(text) => {
                    input.extend_from_slice(text.as_bytes());
                    input.push(b'\n');
                    true
                }
                Err(_) => false,
            }
        };
        let mut written = write(&root_values, input);
        for (i, (name, _)) in self.sections.iter().enumerate() {
            if !keep[i] {
                continue;
            }
            match work.get(name) {
                Some(value) if value.is_table() => {
                    let mut one = Table::new();
                    one.insert(name.clone(), value.clone());
                    written &= write(&one, input);
                }
                Some(_) => {}
                None => {
                    if let Some(text) = self.section_text.get(i) {
                        input.extend_from_slice(text.as_bytes());
                        input.push(b'\n');
                    }
                }
            }
        }
        written &= write(&new_tables, input);
        if !written {
            // A tree TOML cannot write: the default's text, so that the input still counts.
            input.clear();
            input.extend_from_slice(DEFAULT_TOML.as_bytes());
            return "tree-unwritable";
        }
        if subset {
            "tree-subset"
        } else {
            "tree"
        }
    }

    fn text_input(&self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        let mut lines: Vec<String> = self.lines.iter().map(|l| (*l).to_string()).collect();
        let mut name = "text";
        for _ in 0..rng.gen_range(1..=3) {
            let len = lines.len().max(1);
            let at = rng.gen_range(0..len);
            name = match rng.gen_range(0..7) {
                0 => {
                    if at < lines.len() {
                        lines.remove(at);
                    }
                    "text-delete-line"
                }
                1 => {
                    // Only key and header lines make a duplicate worth the try.
                    let candidates: Vec<usize> = (0..lines.len())
                        .filter(|i| {
                            let l = lines[*i].trim_start();
                            !l.is_empty() && !l.starts_with('#')
                        })
                        .collect();
                    if let Some(i) = candidates.choose(rng) {
                        let copy = lines[*i].clone();
                        let to = rng.gen_range(*i..=lines.len());
                        lines.insert(to, copy);
                    }
                    "text-duplicate-line"
                }
                2 => {
                    let other = rng.gen_range(0..len);
                    if at < lines.len() && other < lines.len() {
                        lines.swap(at, other);
                    }
                    "text-swap-lines"
                }
                3 | 4 => {
                    let candidates: Vec<usize> = (0..lines.len())
                        .filter(|i| lines[*i].contains(" = ") && !lines[*i].starts_with('#'))
                        .collect();
                    if let Some(i) = candidates.choose(rng) {
                        let key = lines[*i].split(" = ").next().unwrap_or("").to_string();
                        let token = VALUE_TOKENS.choose(rng).copied().unwrap_or("0");
                        lines[*i] = format!("{key} = {token}");
                    }
                    "text-value-token"
                }
                5 => {
                    let key = self.keys.choose(rng).cloned().unwrap_or_default();
                    let token = VALUE_TOKENS.choose(rng).copied().unwrap_or("0");
                    let line = if rng.gen_bool(0.2) {
                        format!("[{key}]")
                    } else {
                        format!(
                            "{key}{} = {token}",
                            if rng.gen_bool(0.5) { "" } else { "_x" }
                        )
                    };
                    lines.insert(at.min(lines.len()), line);
                    "text-insert-key"
                }
                _ => {
                    let header = self.lines.iter().filter(|l| l.starts_with('[')).count();
                    let pick = rng.gen_range(0..header.max(1));
                    if let Some(h) = self.lines.iter().filter(|l| l.starts_with('[')).nth(pick) {
                        lines.insert(at.min(lines.len()), (*h).to_string());
                    }
                    "text-duplicate-table"
                }
            };
        }
        input.clear();
        for line in &lines {
            input.extend_from_slice(line.as_bytes());
            input.push(b'\n');
        }
        name
    }

    fn splice_input(rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        input.clear();
        input.extend_from_slice(DEFAULT_TOML.as_bytes());
        match rng.gen_range(0..3) {
            0 => {
                for _ in 0..rng.gen_range(1..=4) {
                    let at = rng.gen_range(0..=input.len());
                    let mut spliced = vec![0_u8; rng.gen_range(1..=16)];
                    rng.fill(spliced.as_mut_slice());
                    input.splice(at..at, spliced);
                }
                "splice-random-bytes"
            }
            1 => {
                let at = rng.gen_range(0..=input.len());
                input.truncate(at);
                "splice-truncate"
            }
            _ => {
                bytes::mutate(rng, input);
                "splice-byte-mutations"
            }
        }
    }

    fn nesting_input(rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        let depth = [2, 10, 100, 1_000, 10_000, 100_000][rng.gen_range(0..6)];
        input.clear();
        let (open, close, name): (&[u8], &[u8], _) = match rng.gen_range(0..3) {
            0 => (b"[", b"]", "nesting-arrays"),
            1 => (b"{ a = ", b" }", "nesting-inline-tables"),
            _ => (b"", b"", "nesting-dotted-keys"),
        };
        if name == "nesting-dotted-keys" {
            input.extend_from_slice(b"[watchdog]\n");
            for _ in 0..depth {
                input.extend_from_slice(b"a.");
            }
            input.extend_from_slice(b"a = 1\n");
            return name;
        }
        input.extend_from_slice(b"[watchdog]\nmax_tilt_deg = ");
        for _ in 0..depth {
            input.extend_from_slice(open);
        }
        input.extend_from_slice(b"1");
        for _ in 0..depth {
            input.extend_from_slice(close);
        }
        input.push(b'\n');
        name
    }

    fn random_tomlish(&self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        input.clear();
        for _ in 0..rng.gen_range(0..12) {
            let key = self.keys.choose(rng).cloned().unwrap_or_default();
            if rng.gen_bool(0.2) {
                input.extend_from_slice(format!("[{key}]\n").as_bytes());
            } else {
                let token = VALUE_TOKENS.choose(rng).copied().unwrap_or("0");
                input.extend_from_slice(format!("{key} = {token}\n").as_bytes());
            }
        }
        "random-toml-lines"
    }

    /// What an accepted config must give every process that reads it.
    fn check_accepted(&mut self, config: &Config) -> Verdict {
        if let Err(err) = config.validate() {
            return Verdict::Broken {
                invariant: "accepted-config-revalidates",
                detail: err.to_string(),
            };
        }
        let supervisor = &config.supervisor;
        for (key, secs) in [
            ("supervisor.startup_timeout_s", supervisor.startup_timeout_s),
            ("supervisor.park_timeout_s", supervisor.park_timeout_s),
            (
                "supervisor.heartbeat_timeout_s",
                supervisor.heartbeat_timeout_s,
            ),
        ] {
            if Duration::try_from_secs_f64(secs).is_err() {
                return Verdict::Broken {
                    invariant: "supervisor-timeouts-are-durations",
                    detail: format!("{key} = {secs}"),
                };
            }
        }
        let tick_s = config.tick_period_s();
        if !(tick_s.is_finite() && tick_s > 0.0) {
            return Verdict::Broken {
                invariant: "tick-period-positive",
                detail: format!("{tick_s} s"),
            };
        }
        if let Err(err) = config
            .plc
            .plc_socket_addr()
            .and_then(|_| config.plc.host_socket_addr())
        {
            return Verdict::Broken {
                invariant: "plc-addresses-parse",
                detail: err.to_string(),
            };
        }
        if let Err(err) = PlcSim::new(SimSettings::from_config(config)) {
            return Verdict::Broken {
                invariant: "plc-sim-starts",
                detail: err.to_string(),
            };
        }
        if efds_ik::Ik::new(&config.platform).is_err() {
            self.count("startup-refused-ik");
        }
        if efds_mca::Mca::new(&config.mca, tick_s).is_err() {
            self.count("startup-refused-mca");
        }
        if efds_vehicle::VehicleModel::new(&config.vehicle, tick_s).is_err() {
            self.count("startup-refused-vehicle");
        }
        Verdict::Accepted
    }
}

fn refusal_kind(err: &ConfigError) -> &'static str {
    match err {
        ConfigError::Read { .. } => "read",
        ConfigError::Parse { message, .. } => {
            if message.contains("unknown field") {
                "parse-unknown-key"
            } else if message.contains("invalid type") {
                "parse-wrong-type"
            } else if message.contains("duplicate") {
                "parse-duplicate"
            } else if message.contains("unknown variant") {
                "parse-unknown-variant"
            } else if message.contains("invalid value") || message.contains("out of range") {
                "parse-invalid-value"
            } else if message.contains("missing field") {
                "parse-missing-field"
            } else {
                "parse-syntax"
            }
        }
        ConfigError::Invalid { key, .. } => match key.split('.').next().unwrap_or("") {
            "pipeline" => "invalid-pipeline",
            "placement" => "invalid-placement",
            "supervisor" => "invalid-supervisor",
            "input" => "invalid-input",
            "vehicle" => "invalid-vehicle",
            "mca" => "invalid-mca",
            "platform" => "invalid-platform",
            "watchdog" => "invalid-watchdog",
            "plc" => "invalid-plc",
            "plc_sim" => "invalid-plc-sim",
            "road" => "invalid-road",
            _ => "invalid-other",
        },
    }
}

impl FuzzTarget for ConfigTarget {
    const NAME: &'static str = "config";
    const STREAM: u64 = 3;

    fn generate(&mut self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        match rng.gen_range(0..100) {
            0..=2 => {
                bytes::random_bytes(rng, input, 64, 512);
                "random-bytes"
            }
            3..=5 => self.random_tomlish(rng, input),
            6..=7 => {
                input.clear();
                input.extend_from_slice(DEFAULT_TOML.as_bytes());
                "default"
            }
            8 => Self::nesting_input(rng, input),
            9..=58 => self.tree_input(rng, input),
            59..=88 => self.text_input(rng, input),
            _ => Self::splice_input(rng, input),
        }
    }

    fn check(&mut self, input: &[u8]) -> Verdict {
        let Ok(text) = std::str::from_utf8(input) else {
            return Verdict::Refused("not-utf8");
        };
        match Config::from_toml_str(text, Path::new("fuzz.toml")) {
            Ok(config) => self.check_accepted(&config),
            Err(err) => Verdict::Refused(refusal_kind(&err)),
        }
    }

    fn recover(&mut self) {}

    fn extra(&self) -> BTreeMap<String, u64> {
        self.counters
            .iter()
            .map(|(k, v)| ((*k).to_string(), *v))
            .collect()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_accepted_and_a_typo_refused_by_kind() {
        let mut target = ConfigTarget::new().unwrap();
        assert!(target.leaves.len() > 100, "{} leaves", target.leaves.len());
        assert_eq!(target.check(DEFAULT_TOML.as_bytes()), Verdict::Accepted);
        assert_eq!(
            target.check(b"[watchdog]\nmax_sped_m_s = 1.0\n"),
            Verdict::Refused("parse-unknown-key")
        );
        assert_eq!(
            target.check(b"[watchdog]\nmax_tilt_deg = nan\n"),
            Verdict::Refused("invalid-watchdog")
        );
        assert_eq!(target.check(&[0xFF, 0xFE]), Verdict::Refused("not-utf8"));
    }
}
