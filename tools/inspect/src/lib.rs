//! The figures of `efds-inspect FILE.mcap --png DIR`: from a recording, the figures
//! `replay` draws (roll_pitch.png, perceived.png, strokes.png, by
//! [`efds_replay::plots::write_plots`] on a [`efds_replay::Recording`] built by
//! [`efds_replay::recording_from_samples`], the code replay itself records with) and a
//! latency histogram (latency.png, [`write_latency_plot`]).
//!
//! The latency is end to end per vehicle tick, from the recorded samples' headers:
//! `t_publish_ns − t_origin_ns` of the chain's last recorded stage (the watchdog's
//! `approved_setpoint`; without it `actuator_command`, then `platform_pose`). It stops at
//! the watchdog's publish: the PLC bridge's encoding and UDP send are not in it. The hop
//! latencies (`t_input_receive_ns − t_input_publish_ns`: from a stage's publish to the
//! next stage taking the sample) are drawn below it.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use efds_config::Config;
use efds_mca::vestibular::VestibularModel;
use efds_recording::read::{ReadError, RecordingFile};
use efds_recording::write::CONFIG_ATTACHMENT;
use efds_replay::{AlignedRecording, RecordedSamples, ReplayOptions};
use plotters::prelude::*;
use serde::de::DeserializeOwned;
use shared_types::{ActuatorCommand, ApprovedSetpoint, PlatformPose, SampleHeader, VehicleMotion};

/// The topics of the chain, vehicle first.
pub const VEHICLE_TOPIC: &str = "/vehicle_motion";
/// The MCA's output.
pub const POSE_TOPIC: &str = "/platform_pose";
/// The IK's output.
pub const COMMAND_TOPIC: &str = "/actuator_command";
/// The watchdog's output.
pub const SETPOINT_TOPIC: &str = "/approved_setpoint";

/// Why the figures cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum InspectError {
    /// The recording cannot be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A channel the figures need has no decodable sample.
    #[error("{path}: the figures need {what} on topic {topic}, and it has none{detail}")]
    Missing {
        /// The file.
        path: String,
        /// The topic(s).
        topic: String,
        /// What is needed.
        what: &'static str,
        /// More (undecodable samples).
        detail: String,
    },
    /// The samples do not align.
    #[error("{path}: {source}")]
    Align {
        /// The file.
        path: String,
        /// Why.
        source: efds_replay::ReplayError,
    },
    /// A plot cannot be drawn.
    #[error(transparent)]
    Plot(#[from] efds_replay::plots::PlotError),
    /// The output directory cannot be made.
    #[error("cannot create the output directory {path}: {source}")]
    OutputDir {
        /// The directory.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// A recording's samples on the chain's topics.
#[derive(Debug, Clone, Default)]
pub struct ChainSamples {
    /// `vehicle_motion`.
    pub vehicle: Vec<VehicleMotion>,
    /// `platform_pose`.
    pub poses: Vec<PlatformPose>,
    /// `actuator_command`.
    pub commands: Vec<ActuatorCommand>,
    /// `approved_setpoint`.
    pub setpoints: Vec<ApprovedSetpoint>,
    /// Samples that did not decode (NaN recorded as null) per topic, non-zero only.
    pub undecodable: Vec<(&'static str, usize)>,
}

/// One hop's latencies.
#[derive(Debug, Clone, PartialEq)]
pub struct Hop {
    /// From which stage to which (`vehicle → mca`).
    pub name: &'static str,
    /// `t_input_receive_ns − t_input_publish_ns` per sample, µs.
    pub latency_us: Vec<f64>,
}

/// The latencies of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Latency {
    /// The stage the end-to-end latency ends at (its publish).
    pub topic: &'static str,
    /// The vehicle tick of each end-to-end latency.
    pub ticks: Vec<u64>,
    /// `t_publish_ns − t_origin_ns` per tick, µs.
    pub end_to_end_us: Vec<f64>,
    /// Samples of `topic` left out: made on the stage's own clock (no input: the watchdog
    /// without a live command), an origin that is not its vehicle tick's, a tick already
    /// counted, or a publish before the origin.
    pub excluded: usize,
    /// The hops into each stage.
    pub hops: Vec<Hop>,
}

/// Everything `--png` draws.
#[derive(Debug, Clone)]
pub struct Figures {
    /// The recording in replay's form, aligned on the vehicle tick.
    pub aligned: AlignedRecording,
    /// Where the strokes come from.
    pub strokes_topic: &'static str,
    /// The latencies.
    pub latency: Latency,
}

/// The end-to-end latency per tick of `last_stage` (the headers of the chain's last
/// stage's samples, `topic`) and the hop latencies of `stages` (name, headers). A sample
/// counts once per tick, when it was made from an input (`t_input_publish_ns` ≠ 0), its
/// origin is that of its vehicle tick (when `vehicle` has the tick) and it was published
/// after it.
pub fn latency(
    topic: &'static str,
    last_stage: &[SampleHeader],
    vehicle: &[SampleHeader],
    stages: &[(&'static str, &[SampleHeader])],
) -> Latency {
    let origins: HashMap<u64, u64> = vehicle.iter().map(|h| (h.tick, h.t_origin_ns)).collect();
    let mut seen = HashSet::new();
    let mut out = Latency {
        topic,
        ticks: Vec::new(),
        end_to_end_us: Vec::new(),
        excluded: 0,
        hops: Vec::new(),
    };
    for h in last_stage {
        let answers_its_tick = h.t_input_publish_ns != 0
            && h.t_origin_ns != 0
            && h.t_publish_ns >= h.t_origin_ns
            && origins.get(&h.tick).is_none_or(|&o| o == h.t_origin_ns);
        if answers_its_tick && seen.insert(h.tick) {
            out.ticks.push(h.tick);
            out.end_to_end_us
                .push((h.t_publish_ns - h.t_origin_ns) as f64 * 1e-3);
        } else {
            out.excluded += 1;
        }
    }
    for (name, headers) in stages {
        let latency_us: Vec<f64> = headers
            .iter()
            .filter(|h| h.t_input_publish_ns != 0 && h.t_input_receive_ns >= h.t_input_publish_ns)
            .map(|h| (h.t_input_receive_ns - h.t_input_publish_ns) as f64 * 1e-3)
            .collect();
        if !latency_us.is_empty() {
            out.hops.push(Hop { name, latency_us });
        }
    }
    out
}

/// The figures from a recording's samples, with `config` (the recording's) and the
/// vestibular model. Strokes come from `actuator_command` (the IK of the MCA output, as
/// replay draws them), or from `approved_setpoint` when no command was recorded. `path`
/// names the recording in errors.
pub fn figures(
    path: &str,
    config: &Config,
    samples: &ChainSamples,
    vestibular: VestibularModel,
) -> Result<Figures, InspectError> {
    let detail = |topic: &str| {
        samples
            .undecodable
            .iter()
            .find(|(t, _)| *t == topic)
            .map_or_else(String::new, |(_, n)| {
                format!(" ({n} samples did not decode: NaN is recorded as null)")
            })
    };
    let missing = |topic: &str, what: &'static str| InspectError::Missing {
        path: path.to_string(),
        topic: topic.to_string(),
        what,
        detail: detail(topic),
    };
    if samples.vehicle.is_empty() {
        return Err(missing(
            VEHICLE_TOPIC,
            "the vehicle's motion (VehicleMotion)",
        ));
    }
    if samples.poses.is_empty() {
        return Err(missing(POSE_TOPIC, "the platform's pose (PlatformPose)"));
    }
    let three = |s: &[f64]| [s[0], s[1], s[2]];
    let (strokes_topic, strokes): (&'static str, Vec<(u64, [f64; 3])>) =
        if !samples.commands.is_empty() {
            (
                COMMAND_TOPIC,
                samples
                    .commands
                    .iter()
                    .map(|c| (c.header.tick, three(&c.stroke_m)))
                    .collect(),
            )
        } else if !samples.setpoints.is_empty() {
            (
                SETPOINT_TOPIC,
                samples
                    .setpoints
                    .iter()
                    // Only setpoints that answer a command carry its tick's strokes.
                    .filter(|s| s.header.t_input_publish_ns != 0)
                    .map(|s| (s.header.tick, three(&s.stroke_m)))
                    .collect(),
            )
        } else {
            return Err(missing(
                &format!("{COMMAND_TOPIC} or {SETPOINT_TOPIC}"),
                "the actuator strokes",
            ));
        };
    let options = ReplayOptions {
        vestibular,
        ..ReplayOptions::default()
    };
    let aligned = efds_replay::recording_from_samples(
        config,
        &RecordedSamples {
            vehicle: &samples.vehicle,
            platform: &samples.poses,
            strokes: &strokes,
        },
        &options,
    )
    .map_err(|source| InspectError::Align {
        path: path.to_string(),
        source,
    })?;
    let vehicle: Vec<SampleHeader> = samples.vehicle.iter().map(|s| s.header).collect();
    let poses: Vec<SampleHeader> = samples.poses.iter().map(|s| s.header).collect();
    let commands: Vec<SampleHeader> = samples.commands.iter().map(|s| s.header).collect();
    let setpoints: Vec<SampleHeader> = samples.setpoints.iter().map(|s| s.header).collect();
    let (topic, last) = if !setpoints.is_empty() {
        (SETPOINT_TOPIC, setpoints.as_slice())
    } else if !commands.is_empty() {
        (COMMAND_TOPIC, commands.as_slice())
    } else {
        (POSE_TOPIC, poses.as_slice())
    };
    let latency = latency(
        topic,
        last,
        &vehicle,
        &[
            ("vehicle -> mca", poses.as_slice()),
            ("mca -> ik", commands.as_slice()),
            ("ik -> watchdog", setpoints.as_slice()),
        ],
    );
    Ok(Figures {
        aligned,
        strokes_topic,
        latency,
    })
}

fn optional<S: DeserializeOwned>(
    file: &RecordingFile,
    topic: &'static str,
    undecodable: &mut Vec<(&'static str, usize)>,
) -> Result<Vec<S>, ReadError> {
    match file.samples::<S>(topic) {
        Ok((samples, bad)) => {
            if bad > 0 {
                undecodable.push((topic, bad));
            }
            Ok(samples)
        }
        Err(ReadError::NoMessages { .. }) => Ok(Vec::new()),
        Err(err) => Err(err),
    }
}

/// The chain's samples of a recording.
pub fn chain_samples(file: &RecordingFile) -> Result<ChainSamples, ReadError> {
    let mut undecodable = Vec::new();
    Ok(ChainSamples {
        vehicle: optional(file, VEHICLE_TOPIC, &mut undecodable)?,
        poses: optional(file, POSE_TOPIC, &mut undecodable)?,
        commands: optional(file, COMMAND_TOPIC, &mut undecodable)?,
        setpoints: optional(file, SETPOINT_TOPIC, &mut undecodable)?,
        undecodable,
    })
}

/// The recording's config (its `config.toml` attachment), and a note when the built-in
/// defaults are used instead.
pub fn recorded_config(file: &RecordingFile, path: &Path) -> (Config, Option<String>) {
    match file.attachment(CONFIG_ATTACHMENT) {
        Ok(Some(bytes)) => {
            let origin = path.join(CONFIG_ATTACHMENT);
            match std::str::from_utf8(&bytes)
                .map_err(|e| e.to_string())
                .and_then(|text| Config::from_toml_str(text, &origin).map_err(|e| e.to_string()))
            {
                Ok(config) => (config, None),
                Err(err) => (
                    Config::default(),
                    Some(format!(
                        "the recorded {CONFIG_ATTACHMENT} does not load ({err}): using the built-in defaults"
                    )),
                ),
            }
        }
        Ok(None) => (
            Config::default(),
            Some(format!(
                "no {CONFIG_ATTACHMENT} attached: using the built-in defaults"
            )),
        ),
        Err(err) => (
            Config::default(),
            Some(format!(
                "cannot read the {CONFIG_ATTACHMENT} attachment ({err}): using the built-in defaults"
            )),
        ),
    }
}

/// Write roll_pitch.png, perceived.png, strokes.png and latency.png into `dir` (created
/// if missing); returns their paths.
pub fn write_png(figures: &Figures, dir: &Path) -> Result<Vec<PathBuf>, InspectError> {
    std::fs::create_dir_all(dir).map_err(|source| InspectError::OutputDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut paths = efds_replay::plots::write_plots(&figures.aligned.recording, dir)?;
    paths.push(write_latency_plot(&figures.latency, dir)?);
    Ok(paths)
}

/// The value below which a fraction `q` of `sorted` lies.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn sorted(values: &[f64]) -> Vec<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v
}

/// Counts of `values` in `bins` equal bins over [0, `hi`); values at or above `hi` are
/// counted apart (the second value).
pub fn histogram(values: &[f64], hi: f64, bins: usize) -> (Vec<u64>, usize) {
    let mut counts = vec![0_u64; bins.max(1)];
    let mut above = 0;
    let width = hi / counts.len() as f64;
    for v in values {
        if *v >= hi || !v.is_finite() {
            above += 1;
        } else {
            let i = ((v.max(0.0) / width) as usize).min(counts.len() - 1);
            counts[i] += 1;
        }
    }
    (counts, above)
}

const BINS: usize = 100;
const COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];

/// Write `latency.png`: the histogram of the end-to-end latency per tick (to the 99.9th
/// percentile; the rest counted in the title) and, below it, those of the hops.
pub fn write_latency_plot(latency: &Latency, dir: &Path) -> Result<PathBuf, InspectError> {
    use efds_replay::plots::PlotError;
    if !efds_replay::plots::register_font() {
        return Err(PlotError::NoFont.into());
    }
    let path = dir.join("latency.png");
    draw_latency(&path, latency)?;
    Ok(path)
}

fn draw_latency(path: &Path, latency: &Latency) -> Result<(), InspectError> {
    use efds_replay::plots::PlotError;
    let fail = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let panels = if latency.hops.is_empty() { 1 } else { 2 };
    let root = BitMapBackend::new(path, (1100, 60 + 360 * panels)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (head, body) = root.split_vertically(60);
    let what = match latency.topic {
        SETPOINT_TOPIC => "the watchdog's publish of the approved setpoint",
        COMMAND_TOPIC => "the IK's publish of the actuator command (no approved_setpoint recorded)",
        _ => "the MCA's publish of the platform pose (no later stage recorded)",
    };
    head.draw(&Text::new(
        format!(
            "End-to-end latency per tick: t_publish - t_origin of {} ({what})",
            latency.topic
        ),
        (10, 8),
        ("sans-serif", 17.0),
    ))
    .map_err(|e| fail(&e))?;
    head.draw(&Text::new(
        "from the vehicle tick's deadline to that publish; it stops there: plc-udp's encoding and the UDP send are not included",
        (10, 34),
        ("sans-serif", 14.0),
    ))
    .map_err(|e| fail(&e))?;
    let areas = body.split_evenly((panels as usize, 1));

    let e2e = sorted(&latency.end_to_end_us);
    let hi = (quantile(&e2e, 0.999) * 1.05).max(1.0);
    let (counts, above) = histogram(&e2e, hi, BINS);
    let width = hi / BINS as f64;
    let caption = if e2e.is_empty() {
        format!(
            "no tick with a {} answering it ({} samples left out)",
            latency.topic, latency.excluded
        )
    } else {
        format!(
            "{} ticks: median {:.0} us, p99 {:.0} us, p99.9 {:.0} us, max {:.0} us; {} above the axis; {} samples left out",
            e2e.len(),
            quantile(&e2e, 0.5),
            quantile(&e2e, 0.99),
            quantile(&e2e, 0.999),
            e2e.last().copied().unwrap_or(0.0),
            above,
            latency.excluded
        )
    };
    let top = counts.iter().copied().max().unwrap_or(1).max(1);
    let mut chart = ChartBuilder::on(&areas[0])
        .caption(caption, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..hi, 0.0..top as f64 * 1.05)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("end-to-end latency [us]")
        .y_desc("ticks")
        .draw()
        .map_err(|e| fail(&e))?;
    chart
        .draw_series(counts.iter().enumerate().map(|(i, n)| {
            let x0 = i as f64 * width;
            Rectangle::new([(x0, 0.0), (x0 + width, *n as f64)], COLOURS[0].filled())
        }))
        .map_err(|e| fail(&e))?;

    if panels == 2 {
        let all: Vec<Vec<f64>> = latency.hops.iter().map(|h| sorted(&h.latency_us)).collect();
        let hi = all
            .iter()
            .map(|v| quantile(v, 0.999))
            .fold(0.0_f64, f64::max)
            .max(1.0)
            * 1.05;
        let width = hi / BINS as f64;
        let histograms: Vec<(Vec<u64>, usize)> =
            all.iter().map(|v| histogram(v, hi, BINS)).collect();
        let top = histograms
            .iter()
            .flat_map(|(c, _)| c.iter().copied())
            .max()
            .unwrap_or(1)
            .max(1);
        let mut chart = ChartBuilder::on(&areas[1])
            .caption(
                "Hop latencies: t_input_receive - t_input_publish (publish of one stage to the next taking it)",
                ("sans-serif", 15),
            )
            .margin(8)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..hi, 0.0..top as f64 * 1.05)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("hop latency [us]")
            .y_desc("samples")
            .draw()
            .map_err(|e| fail(&e))?;
        for (k, ((hop, (counts, above)), values)) in
            latency.hops.iter().zip(&histograms).zip(&all).enumerate()
        {
            let colour = COLOURS[k % COLOURS.len()];
            // A step outline per hop, so that the hops overlay.
            let mut points = vec![(0.0, 0.0)];
            for (i, n) in counts.iter().enumerate() {
                points.push((i as f64 * width, *n as f64));
                points.push(((i + 1) as f64 * width, *n as f64));
            }
            points.push((hi, 0.0));
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label(format!(
                    "{} (n {}, median {:.0} us, p99 {:.0} us, {} above)",
                    hop.name,
                    values.len(),
                    quantile(values, 0.5),
                    quantile(values, 0.99),
                    above
                ))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests;
