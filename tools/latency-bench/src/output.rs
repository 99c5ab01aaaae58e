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
                "pingpong_us": {
                    "ping_hop": summary_json(&result.summary(Measure::PingHop)),
                    "pong_hop": summary_json(&result.summary(Measure::PongHop)),
                },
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
        if e2e.count == 0 {
            // The ping-pong has no end to end.
            continue;
        }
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
    let mut goals = json!({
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
    });
    if let (Value::Object(goals), Value::Object(more)) = (&mut goals, transport_goals(results)) {
        goals.extend(more);
    }
    goals
}

/// A ratio `a / b`, when both are known.
fn ratio_of(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    a.zip(b).map(|(a, b)| a / b.max(1e-3))
}

/// The transport goals (issue 12), as ratios within this run: each iceoryx2 hop's p50 and
/// p99 at most 1.2x the crossbeam hop's and below the UDP hop's; each hop's p50 within
/// 2 us of the bare ping-pong hop; the added end to end at most 1.2x crossbeam's and
/// below UDP's at p50 and p99; deadline misses at most the floor's late wake-ups + 10 %.
pub fn transport_goals(results: &[ModeResult]) -> Value {
    let find = |name: &str| results.iter().find(|r| r.name == name);
    let hop = |mode: &str, measure: Measure| find(mode).map(|r| r.summary(measure));
    let all_met = |values: &[Option<bool>]| -> Option<bool> {
        values
            .iter()
            .copied()
            .collect::<Option<Vec<bool>>>()
            .map(|v| v.iter().all(|m| *m))
    };
    let mut per_hop = serde_json::Map::new();
    let (mut vs_crossbeam, mut vs_udp, mut vs_pingpong) = (Vec::new(), Vec::new(), Vec::new());
    let ping = hop("iceoryx2_pingpong", Measure::PingHop).and_then(|s| s.p50);
    for measure in Measure::HOPS {
        let ice = hop("iceoryx2", measure);
        let crossbeam = hop("threads_crossbeam", measure);
        let udp = hop("udp_loopback", measure);
        let at = |s: Option<Summary>, p99: bool| s.and_then(|s| if p99 { s.p99 } else { s.p50 });
        let r50 = ratio_of(at(ice, false), at(crossbeam, false));
        let r99 = ratio_of(at(ice, true), at(crossbeam, true));
        let crossbeam_met = all_met(&[r50.map(|r| r <= 1.2), r99.map(|r| r <= 1.2)]);
        let udp_met = all_met(&[
            at(ice, false).zip(at(udp, false)).map(|(i, u)| i < u),
            at(ice, true).zip(at(udp, true)).map(|(i, u)| i < u),
        ]);
        let above_pingpong = at(ice, false).zip(ping).map(|(i, p)| i - p);
        let pingpong_met = above_pingpong.map(|d| d <= 2.0);
        vs_crossbeam.push(crossbeam_met);
        vs_udp.push(udp_met);
        vs_pingpong.push(pingpong_met);
        per_hop.insert(
            measure.name().to_string(),
            json!({
                "iceoryx2_p50_us": at(ice, false), "iceoryx2_p99_us": at(ice, true),
                "crossbeam_p50_us": at(crossbeam, false), "crossbeam_p99_us": at(crossbeam, true),
                "udp_p50_us": at(udp, false), "udp_p99_us": at(udp, true),
                "ratio_to_crossbeam_p50": r50, "ratio_to_crossbeam_p99": r99,
                "p50_above_pingpong_us": above_pingpong,
            }),
        );
    }
    let added = added_over_floor(results);
    let added_at = |mode: &str, p: &str| added.get(mode).and_then(|v| v[p].as_f64());
    let added_ratio = |p: &str| ratio_of(added_at("iceoryx2", p), added_at("threads_crossbeam", p));
    let below_udp = |p: &str| {
        added_at("iceoryx2", p)
            .zip(added_at("udp_loopback", p))
            .map(|(i, u)| i < u)
    };
    let misses = find("iceoryx2").map(|r| r.deadline_misses);
    let floor_late = find("timer_floor").map(|r| r.timer_late_wakeups);
    json!({
        "hops": per_hop,
        "pingpong_hop_p50_us": ping,
        "hops_within_1_2x_crossbeam": {"met": all_met(&vs_crossbeam)},
        "hops_below_udp": {"met": all_met(&vs_udp)},
        "hops_within_2_us_of_pingpong": {"met": all_met(&vs_pingpong)},
        "added_within_1_2x_crossbeam": {
            "ratio_p50": added_ratio("p50"), "ratio_p99": added_ratio("p99"),
            "met": all_met(&[added_ratio("p50").map(|r| r <= 1.2), added_ratio("p99").map(|r| r <= 1.2)]),
        },
        "added_below_udp": {"met": all_met(&[below_udp("p50"), below_udp("p99")])},
        "misses_within_floor_plus_10_percent": {
            "iceoryx2_deadline_misses": misses,
            "floor_late_wakeups": floor_late,
            "met": misses.zip(floor_late).map(|(m, f)| m as f64 <= f as f64 * 1.1),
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

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A mode whose every hop took `hop_us` and whose datagrams reached the PLC after
    /// `e2e_us` (one value each, so every percentile is that value).
    fn mode(name: &'static str, hop_us: f64, e2e_us: f64) -> ModeResult {
        let mut result = ModeResult::new(name).unwrap();
        for hop in Measure::HOPS {
            result.measures.record(hop, (hop_us * 1000.0) as u64);
        }
        result
            .measures
            .record(Measure::EndToEndReceived, (e2e_us * 1000.0) as u64);
        result
            .measures
            .record(Measure::TimerLateness, (e2e_us * 1000.0) as u64);
        result
    }

    fn transport(ice_hop_us: f64, ice_e2e_us: f64, misses: u64) -> Value {
        let mut ice = mode("iceoryx2", ice_hop_us, ice_e2e_us);
        ice.deadline_misses = misses;
        let mut pingpong = ModeResult::new("iceoryx2_pingpong").unwrap();
        pingpong.measures.record(Measure::PingHop, 4_000);
        let mut floor = mode("timer_floor", 0.0, 20.0);
        floor.timer_late_wakeups = 10;
        transport_goals(&[
            ice,
            mode("threads_crossbeam", 5.0, 70.0),
            mode("udp_loopback", 10.0, 120.0),
            pingpong,
            floor,
        ])
    }

    #[test]
    fn transport_goals_are_ratios_against_the_baselines_of_the_same_run() {
        // Hops 5.9 us against crossbeam's 5 (1.18x), UDP's 10 and the ping-pong's 4
        // (+1.9 us); added end to end 78 - 20 = 58 us against crossbeam's 50 (1.16x) and
        // UDP's 100. (Not on a boundary: the histograms keep 3 significant digits.)
        let met = transport(5.9, 78.0, 11);
        assert_eq!(met["hops_within_1_2x_crossbeam"]["met"], true, "{met}");
        assert_eq!(met["hops_below_udp"]["met"], true, "{met}");
        assert_eq!(met["hops_within_2_us_of_pingpong"]["met"], true, "{met}");
        assert_eq!(met["added_within_1_2x_crossbeam"]["met"], true, "{met}");
        assert_eq!(met["added_below_udp"]["met"], true, "{met}");
        // 11 misses against 10 late wake-ups: within + 10 %.
        assert_eq!(
            met["misses_within_floor_plus_10_percent"]["met"], true,
            "{met}"
        );
        let ratio = met["hops"]["mca_ik"]["ratio_to_crossbeam_p50"]
            .as_f64()
            .unwrap();
        assert!((ratio - 1.18).abs() < 0.01, "{ratio}");

        // Hops of 6.5 us: 1.3x crossbeam and 2.5 us above the ping-pong; 130 us end to
        // end: 110 added, above UDP's 100; 12 misses.
        let missed = transport(6.5, 130.0, 12);
        assert_eq!(
            missed["hops_within_1_2x_crossbeam"]["met"], false,
            "{missed}"
        );
        assert_eq!(missed["hops_below_udp"]["met"], true, "{missed}");
        assert_eq!(
            missed["hops_within_2_us_of_pingpong"]["met"], false,
            "{missed}"
        );
        assert_eq!(
            missed["added_within_1_2x_crossbeam"]["met"], false,
            "{missed}"
        );
        assert_eq!(missed["added_below_udp"]["met"], false, "{missed}");
        assert_eq!(
            missed["misses_within_floor_plus_10_percent"]["met"], false,
            "{missed}"
        );
    }

    #[test]
    fn a_goal_whose_mode_did_not_run_is_null_not_met() {
        let goals = transport_goals(&[mode("iceoryx2", 6.0, 80.0)]);
        assert!(
            goals["hops_within_1_2x_crossbeam"]["met"].is_null(),
            "{goals}"
        );
        assert!(
            goals["hops_within_2_us_of_pingpong"]["met"].is_null(),
            "{goals}"
        );
        assert!(
            goals["misses_within_floor_plus_10_percent"]["met"].is_null(),
            "{goals}"
        );
    }
}
