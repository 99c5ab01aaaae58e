//! What a run writes: the table on stdout, the JSON file, an HdrHistogram V2 interval log
//! per histogram, and a PNG percentile plot comparing the modes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

use anyhow::Context;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use hdrhistogram::serialization::V2Serializer;
use plotters::prelude::*;
use serde_json::{json, Value};

use crate::mode::ModeResult;
use crate::record::{Measure, Summary};
use crate::setup::Conditions;

/// The table's percentile columns.
const COLUMNS: [&str; 6] = ["p50", "p90", "p99", "p99.9", "p99.99", "max"];

fn cell(value: Option<f64>) -> String {
    value.map_or_else(|| "-".into(), |v| format!("{v:.1}"))
}

/// The table: one block per mode, one row per measure, µs.
pub fn table(results: &[ModeResult]) -> String {
    let mut text = String::new();
    for result in results {
        let _ = writeln!(
            text,
            "{}: {} ticks, {} deadline misses, {} timer late wake-ups, {} observer-missed samples, {} payload errors",
            result.name,
            result.ticks,
            result.deadline_misses,
            result.timer_late_wakeups,
            result.observer_missed,
            result.payload_errors
        );
        let _ = write!(text, "  {:<22} {:>8}", "measure (µs)", "count");
        for column in COLUMNS {
            let _ = write!(text, " {column:>9}");
        }
        text.push('\n');
        for measure in Measure::ALL {
            let summary = result.summary(measure);
            if summary.count == 0 {
                continue;
            }
            let _ = write!(text, "  {:<22} {:>8}", measure.name(), summary.count);
            for value in summary.values() {
                let _ = write!(text, " {:>9}", cell(value));
            }
            text.push('\n');
        }
        for note in &result.notes {
            let _ = writeln!(text, "  note: {note}");
        }
    }
    text
}

fn summary_json(summary: &Summary) -> Value {
    json!({
        "count": summary.count,
        "p50": summary.p50,
        "p90": summary.p90,
        "p99": summary.p99,
        "p999": summary.p999,
        "p9999": summary.p9999,
        "max": summary.max,
    })
}

/// The machine: CPUs, kernel, whether it is PREEMPT_RT, the load when the run started.
pub fn machine(load_average_at_start: Option<String>) -> Value {
    let read = |path: &str| std::fs::read_to_string(path).ok();
    let cpu_model = read("/proc/cpuinfo").and_then(|text| {
        text.lines()
            .find(|line| line.starts_with("model name"))
            .and_then(|line| line.split(':').nth(1))
            .map(|model| model.trim().to_string())
    });
    let kernel = read("/proc/sys/kernel/osrelease").map(|s| s.trim().to_string());
    let kernel_version = read("/proc/version").map(|s| s.trim().to_string());
    let preempt_rt = read("/sys/kernel/realtime").is_some_and(|s| s.trim() == "1");
    json!({
        "cpus": efds_runtime::placement::online_cpu_count(),
        "cpu_model": cpu_model,
        "kernel": kernel,
        "kernel_version": kernel_version,
        "preempt_rt": preempt_rt,
        "load_average_at_start": load_average_at_start,
        "load_average_at_end": read("/proc/loadavg").map(|s| s.trim().to_string()),
    })
}

/// The JSON document: the shape plus counts, notes and the comparison.
pub fn json_document(
    results: &[ModeResult],
    conditions: &Conditions,
    machine: Value,
    files: &[PathBuf],
) -> Value {
    let mut modes = serde_json::Map::new();
    for result in results {
        let hops: serde_json::Map<String, Value> = Measure::HOPS
            .iter()
            .map(|hop| (hop.name().to_string(), summary_json(&result.summary(*hop))))
            .collect();
        modes.insert(
            result.name.to_string(),
            json!({
                "end_to_end_us": summary_json(&result.summary(Measure::EndToEnd)),
                "end_to_end_received_us": summary_json(&result.summary(Measure::EndToEndReceived)),
                "hops_us": hops,
                "timer_lateness_us": summary_json(&result.summary(Measure::TimerLateness)),
                "period_jitter_us": summary_json(&result.summary(Measure::PeriodJitter)),
                "deadline_misses": result.deadline_misses,
                "timer_late_wakeups": result.timer_late_wakeups,
                "ticks": result.ticks,
                "observer_missed": result.observer_missed,
                "payload_errors": result.payload_errors,
                "notes": result.notes,
            }),
        );
    }
    json!({
        "machine": machine,
        "rate_hz": conditions.rate_hz,
        "duration_s": conditions.duration_s,
        "conditions": {
            "fifo": conditions.fifo,
            "pin": conditions.pin,
            "cpu_load_threads": conditions.cpu_load,
            "payload_check": conditions.payload_check,
            // Held by the bench itself for every mode alike.
            "cpu_dma_latency_requested_us": (conditions.cpu_dma_latency_us >= 0).then_some(conditions.cpu_dma_latency_us),
            "cpu_dma_latency_in_force_us": conditions.cpu_dma_latency_held_us,
        },
        "modes": modes,
        "added_over_timer_floor_us": added_over_floor(results),
        "goals": goals(results),
        "files": files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    })
}

/// The end-to-end measure every mode has as a full histogram over the window: for the
/// chains, deadline → datagram at the PLC (on loopback the kernel stamps it inside the
/// sender's `send`); for the timer floor, its lateness.
pub fn comparable_end_to_end(result: &ModeResult) -> Summary {
    if result.name == "timer_floor" {
        result.summary(Measure::TimerLateness)
    } else {
        result.summary(Measure::EndToEndReceived)
    }
}

/// End-to-end of each chain minus the timer floor's, at p50 and p99, µs.
pub fn added_over_floor(results: &[ModeResult]) -> BTreeMap<String, Value> {
    let floor = results
        .iter()
        .find(|r| r.name == "timer_floor")
        .map(comparable_end_to_end);
    let mut added = BTreeMap::new();
    for result in results.iter().filter(|r| r.name != "timer_floor") {
        let e2e = comparable_end_to_end(result);
        let minus = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a - b);
        added.insert(
            result.name.to_string(),
            json!({
                "p50": minus(e2e.p50, floor.and_then(|f| f.p50)),
                "p99": minus(e2e.p99, floor.and_then(|f| f.p99)),
                "basis": "end_to_end_received minus timer_floor lateness",
            }),
        );
    }
    added
}

/// The goals, each with the measured numbers and whether it was met (`null`
/// when a mode it needs did not run).
pub fn goals(results: &[ModeResult]) -> Value {
    let find = |name: &str| results.iter().find(|r| r.name == name);
    let added = added_over_floor(results);
    let added_at = |mode: &str, p: &str| added.get(mode).and_then(|v| v[p].as_f64());
    let ice_p50 = added_at("iceoryx2", "p50");
    let ice_p99 = added_at("iceoryx2", "p99");
    let ratio = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a / b.max(1e-3));
    let udp_ratio_p50 = ratio(added_at("udp_loopback", "p50"), ice_p50);
    let udp_ratio_p99 = ratio(added_at("udp_loopback", "p99"), ice_p99);
    let crossbeam_ratio_p99 = ratio(
        find("iceoryx2").and_then(|r| comparable_end_to_end(r).p99),
        find("threads_crossbeam").and_then(|r| comparable_end_to_end(r).p99),
    );
    let misses = find("iceoryx2").map(|r| r.deadline_misses);
    let floor_late = find("timer_floor").map(|r| r.timer_late_wakeups);
    json!({
        "added_p50_at_most_50_us": {"measured": ice_p50, "met": ice_p50.map(|v| v <= 50.0)},
        "added_p99_at_most_150_us": {"measured": ice_p99, "met": ice_p99.map(|v| v <= 150.0)},
        "udp_added_at_least_2x_p50": {"measured_ratio": udp_ratio_p50, "met": udp_ratio_p50.map(|v| v >= 2.0)},
        "udp_added_at_least_2x_p99": {"measured_ratio": udp_ratio_p99, "met": udp_ratio_p99.map(|v| v >= 2.0)},
        "within_1_5x_of_crossbeam_p99": {"measured_ratio": crossbeam_ratio_p99, "met": crossbeam_ratio_p99.map(|v| v <= 1.5)},
        "misses_at_most_floor_late_wakeups": {
            "iceoryx2_deadline_misses": misses,
            "floor_late_wakeups": floor_late,
            "met": misses.zip(floor_late).map(|(m, f)| m <= f),
        },
    })
}

/// Write one V2 interval log per non-empty histogram into `dir`.
pub fn write_histogram_logs(
    results: &[ModeResult],
    dir: &Path,
    duration: Duration,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for result in results {
        for measure in Measure::ALL {
            let Some(histogram) = result.measures.get(measure) else {
                continue;
            };
            if histogram.is_empty() {
                continue;
            }
            let path = dir.join(format!("{}_{}.hlog", result.name, measure.name()));
            let mut bytes = Vec::new();
            let mut serializer = V2Serializer::new();
            {
                let mut writer = IntervalLogWriterBuilder::new()
                    .add_comment(&format!(
                        "latency-bench {} {}, values in ns",
                        result.name,
                        measure.name()
                    ))
                    .with_max_value_divisor(1000.0)
                    .begin_log_with(&mut bytes, &mut serializer)
                    .context("cannot start a histogram log")?;
                let tag = Tag::new(measure.name());
                writer
                    .write_histogram(histogram, Duration::ZERO, duration, tag)
                    .map_err(|err| anyhow::anyhow!("cannot serialise a histogram: {err:?}"))?;
            }
            std::fs::write(&path, bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
            written.push(path);
        }
    }
    Ok(written)
}

/// Where a sans-serif TrueType font is looked for (as tools/replay), first found wins.
const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

fn register_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        FONT_PATHS.iter().any(|path| {
            std::fs::read(path).ok().is_some_and(|bytes| {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok()
            })
        })
    })
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(120, 120, 120),
];

/// The percentile plot: end-to-end latency of every mode against the percentile, on the
/// usual log scale of 1 / (1 − q). For the chains: deadline → datagram at the PLC (the
/// one end-to-end measure every chain has as a full histogram); for the timer floor: its
/// lateness.
pub fn write_plot(results: &[ModeResult], path: &Path, rate_hz: u32) -> anyhow::Result<()> {
    if !register_font() {
        anyhow::bail!(
            "no font for the plot text: none of {} could be loaded",
            FONT_PATHS.join(", ")
        );
    }
    // x = log10(1 / (1 − q)): 0 at p0, 1 at p90, 2 at p99, … 4 at p99.99.
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut y_max: f64 = 1.0;
    for result in results {
        let (measure, label) = if result.name == "timer_floor" {
            (Measure::TimerLateness, "timer_floor (wake-up)".to_string())
        } else {
            (
                Measure::EndToEndReceived,
                format!("{} (at the PLC)", result.name),
            )
        };
        let Some(histogram) = result.measures.get(measure) else {
            continue;
        };
        if histogram.is_empty() {
            continue;
        }
        let points: Vec<(f64, f64)> = (0..=80)
            .map(|i| {
                let x = f64::from(i) * 0.05;
                let q = 1.0 - 10f64.powf(-x);
                (x, histogram.value_at_quantile(q) as f64 / 1000.0)
            })
            .collect();
        y_max = points.iter().map(|p| p.1).fold(y_max, f64::max);
        series.push((label, points));
    }
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (1000, 620)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "EFDS end-to-end latency at {rate_hz} Hz (tick deadline → datagram at the PLC)"
                ),
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(0.0..4.0, 0.0..y_max * 1.1)?;
        chart
            .configure_mesh()
            .x_labels(5)
            .x_label_formatter(&|x: &f64| match x.round() as i32 {
                0 => "p0".into(),
                1 => "p90".into(),
                2 => "p99".into(),
                3 => "p99.9".into(),
                _ => "p99.99".into(),
            })
            .x_desc("percentile")
            .y_desc("latency, µs")
            .label_style(("sans-serif", 15))
            .draw()?;
        for (index, (name, points)) in series.iter().enumerate() {
            let colour = COLOURS[index % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    colour.stroke_width(2),
                ))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|err| anyhow::anyhow!("cannot draw {}: {err}", path.display()))
}
