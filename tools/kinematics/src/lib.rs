//! The kinematics tool's library: geometry files, pose parsing, the IK/FK reports, the
//! workspace sweep and the double-lane-change stroke comparison (`kinematics` binary).

use std::path::Path;

use anyhow::{bail, Context};
use efds_config::PlatformParams;
use efds_ik::{pose_from_array, Ik, IkSolution, POSE_COMPONENTS};
use serde::Serialize;
use serde_json::{json, Value};
use shared_types::{Pose6, PoseRate6};

pub mod plot;

/// A TOML file with a `[platform]` table; other tables are ignored (the main config is
/// such a file), `[platform]` itself is strict.
#[derive(Debug, serde::Deserialize)]
struct GeometryFile {
    platform: PlatformParams,
}

/// The validated `[platform]` table of `path`.
pub fn load_geometry(path: &Path) -> anyhow::Result<PlatformParams> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read geometry file {}", path.display()))?;
    let file: GeometryFile = toml::from_str(&text).with_context(|| {
        format!(
            "geometry file {} is not a TOML file with a valid [platform] table",
            path.display()
        )
    })?;
    file.platform
        .validate()
        .with_context(|| format!("geometry file {}", path.display()))?;
    Ok(file.platform)
}

/// The kinematics of a geometry, with the error naming the file.
pub fn build_ik(params: &PlatformParams, path: &Path) -> anyhow::Result<Ik> {
    Ik::new(params).with_context(|| format!("bad geometry in {}", path.display()))
}

const POSE_KEYS: &str = "surge_m, sway_m, heave_m, roll_deg, pitch_deg, yaw_deg";

/// `heave_m=0.05,roll_deg=3,pitch_deg=-2[,yaw_deg=..][,surge_m=..][,sway_m=..]`,
/// relative to neutral; missing keys are 0.
pub fn parse_pose(text: &str) -> anyhow::Result<Pose6> {
    let mut v = [0.0; 6];
    let mut seen = [false; 6];
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let Some((key, value)) = item.split_once('=') else {
            bail!("--pose item {item:?} is not key=value (keys: {POSE_KEYS})");
        };
        let (key, value) = (key.trim(), value.trim());
        let index = match key {
            "surge_m" => 0,
            "sway_m" => 1,
            "heave_m" => 2,
            "roll_deg" => 3,
            "pitch_deg" => 4,
            "yaw_deg" => 5,
            _ => bail!("--pose key {key:?} is unknown (allowed: {POSE_KEYS})"),
        };
        let number: f64 = value
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .with_context(|| format!("--pose {key}={value:?} is not a finite number"))?;
        if seen[index] {
            bail!("--pose key {key:?} is given twice");
        }
        seen[index] = true;
        v[index] = if index >= 3 {
            number.to_radians()
        } else {
            number
        };
    }
    Ok(pose_from_array(&v))
}

/// `a,b,c` in metres.
pub fn parse_strokes(text: &str) -> anyhow::Result<Vec<f64>> {
    text.split(',')
        .map(|item| {
            item.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .with_context(|| {
                    format!("--strokes-m item {item:?} is not a finite number (metres)")
                })
        })
        .collect()
}

/// The pose as JSON (metres, and degrees with radians).
pub fn pose_json(pose: &Pose6) -> Value {
    json!({
        "surge_m": pose.surge_m,
        "sway_m": pose.sway_m,
        "heave_m": pose.heave_m,
        "roll_deg": pose.roll_rad.to_degrees(),
        "pitch_deg": pose.pitch_rad.to_degrees(),
        "yaw_deg": pose.yaw_rad.to_degrees(),
        "roll_rad": pose.roll_rad,
        "pitch_rad": pose.pitch_rad,
        "yaw_rad": pose.yaw_rad,
    })
}

fn solution_json(solution: &IkSolution, dofs: &[usize]) -> Value {
    let n = solution.actuator_count;
    // Parasitic: the components the mechanism forces, i.e. not its degrees of freedom.
    let forced = |k: usize, value: f64| if dofs.contains(&k) { 0.0 } else { value };
    json!({
        "legs_m": &solution.leg_length_m[..n],
        "strokes_m": solution.strokes_m(),
        "stroke_velocities_m_s": &solution.stroke_velocity_m_s[..n],
        "parasitic": {
            "x_m": forced(0, solution.pose.surge_m),
            "y_m": forced(1, solution.pose.sway_m),
            "yaw_rad": forced(5, solution.pose.yaw_rad),
        },
        "pose": pose_json(&solution.pose),
        "reachable": solution.is_reachable(),
        "violations": solution.violations.iter().map(ToString::to_string).collect::<Vec<_>>(),
        "condition_number": solution.condition_number,
    })
}

/// `kinematics ik`: the solution, or for a pose without one `reachable: false` with the
/// reason in `violations`.
pub fn ik_report(ik: &mut Ik, pose: &Pose6) -> Value {
    match ik.solve(pose, &PoseRate6::default()) {
        Ok(solution) => solution_json(&solution, ik.dofs()),
        Err(error) => json!({
            "legs_m": [],
            "strokes_m": [],
            "parasitic": null,
            "reachable": false,
            "violations": [error.to_string()],
            "condition_number": null,
        }),
    }
}

/// `kinematics fk`.
pub fn fk_report(ik: &mut Ik, strokes_m: &[f64]) -> anyhow::Result<Value> {
    let fk = ik.forward(strokes_m).context("forward kinematics failed")?;
    let mut report = json!({
        "pose": pose_json(&fk.pose),
        "reachable": fk.reachable,
        "condition_number": fk.condition_number,
        "iterations": fk.iterations,
    });
    if ik.mechanism() == efds_config::platform::Mechanism::Post4 {
        // The part of the post strokes no rigid pose of the car makes.
        report["warp_m"] = json!(fk.warp_m);
    }
    Ok(report)
}

/// A reachable interval, in the unit of its name (m or deg).
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Range {
    /// The most negative reachable value.
    pub min: f64,
    /// The most positive reachable value.
    pub max: f64,
}

/// One heave's roll × pitch slice.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RollPitchSlice {
    /// The heave, m.
    pub heave_m: f64,
    /// Roll range at zero pitch, deg.
    pub roll_deg: Range,
    /// Pitch range at zero roll, deg.
    pub pitch_deg: Range,
    /// The largest a such that every grid point with |roll|, |pitch| ≤ a is reachable, deg.
    pub square_deg: f64,
    /// Grid half-width, deg, and points per axis.
    pub grid_half_width_deg: f64,
    /// Points per axis.
    pub grid_points_per_axis: usize,
    /// Reachable grid points.
    pub reachable_points: usize,
    /// The reachable grid points (roll deg, pitch deg), for the plot.
    #[serde(skip)]
    pub reachable: Vec<(f64, f64)>,
}

/// `kinematics workspace`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Workspace {
    /// The mechanism.
    pub mechanism: &'static str,
    /// Each degree of freedom alone (the others at 0): keys surge_m, sway_m, heave_m,
    /// roll_deg, pitch_deg, yaw_deg.
    pub dof: serde_json::Map<String, Value>,
    /// Roll × pitch at a few heaves.
    pub roll_pitch: Vec<RollPitchSlice>,
}

/// Search limits per pose component: 1 m and 60°.
const SEARCH_LIMIT: [f64; 6] = [
    1.0,
    1.0,
    1.0,
    1.047_197_551_196_597_6,
    1.047_197_551_196_597_6,
    1.047_197_551_196_597_6,
];

fn reachable(ik: &mut Ik, v: &[f64; 6]) -> bool {
    ik.solve(&pose_from_array(v), &PoseRate6::default())
        .is_ok_and(|s| s.is_reachable())
}

/// The reachable end along component `k` from `base` in direction `sign`, by stepping
/// (1/200 of the search limit) and bisecting the first change to 1e-10 of the limit.
fn reach(ik: &mut Ik, base: &[f64; 6], k: usize, sign: f64) -> f64 {
    let limit = SEARCH_LIMIT[k];
    let step = limit / 200.0;
    let at = |t: f64| {
        let mut v = *base;
        v[k] += sign * t;
        v
    };
    if !reachable(ik, base) {
        return 0.0;
    }
    let mut good = 0.0;
    let mut bad = None;
    let mut t = step;
    while t <= limit + 1e-12 {
        // Walk outward so that the warm start follows.
        if reachable(ik, &at(t)) {
            good = t;
        } else {
            bad = Some(t);
            break;
        }
        t += step;
    }
    let Some(mut bad) = bad else {
        return sign * good;
    };
    while bad - good > 1e-10 * limit {
        let mid = 0.5 * (good + bad);
        // Re-approach from the good side for the warm start.
        let _ = reachable(ik, &at(good));
        if reachable(ik, &at(mid)) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    sign * good
}

fn unit_value(k: usize, value: f64) -> f64 {
    if k >= 3 {
        value.to_degrees()
    } else {
        value
    }
}

fn dof_key(k: usize) -> String {
    POSE_COMPONENTS[k].replace("_rad", "_deg")
}

/// Sweep the pose space of `ik`'s mechanism.
pub fn workspace(ik: &mut Ik) -> Workspace {
    let mut dof = serde_json::Map::new();
    let mut ranges = [Range { min: 0.0, max: 0.0 }; 6];
    for &k in ik.dofs() {
        let zero = [0.0; 6];
        let max = reach(ik, &zero, k, 1.0);
        let min = reach(ik, &zero, k, -1.0);
        ranges[k] = Range { min, max };
        dof.insert(
            dof_key(k),
            json!({ "min": unit_value(k, min), "max": unit_value(k, max) }),
        );
    }
    let heave = ranges[2];
    let mut roll_pitch = Vec::new();
    for heave_m in [0.5 * heave.min, 0.0, 0.5 * heave.max] {
        let base = [0.0, 0.0, heave_m, 0.0, 0.0, 0.0];
        let roll = Range {
            min: reach(ik, &base, 3, -1.0).to_degrees(),
            max: reach(ik, &base, 3, 1.0).to_degrees(),
        };
        let pitch = Range {
            min: reach(ik, &base, 4, -1.0).to_degrees(),
            max: reach(ik, &base, 4, 1.0).to_degrees(),
        };
        let widest = [
            roll.min,
            roll.max,
            pitch.min,
            pitch.max,
            ranges[3].max.to_degrees(),
            ranges[4].max.to_degrees(),
        ]
        .iter()
        .fold(1.0_f64, |a, b| a.max(b.abs()));
        let half = (1.25 * widest).ceil();
        let points = 101;
        let step = 2.0 * half / (points - 1) as f64;
        let mut grid = vec![false; points * points];
        let mut reachable_list = Vec::new();
        for i in 0..points {
            let roll_deg = -half + i as f64 * step;
            for j in 0..points {
                let pitch_deg = -half + j as f64 * step;
                let v = [
                    0.0,
                    0.0,
                    heave_m,
                    roll_deg.to_radians(),
                    pitch_deg.to_radians(),
                    0.0,
                ];
                let ok = reachable(ik, &v);
                grid[i * points + j] = ok;
                if ok {
                    reachable_list.push((roll_deg, pitch_deg));
                }
            }
        }
        // Largest centred square of reachable points.
        let centre = (points - 1) / 2;
        let mut square = 0;
        'grow: for r in 0..=centre {
            for i in centre - r..=centre + r {
                for j in centre - r..=centre + r {
                    if !grid[i * points + j] {
                        break 'grow;
                    }
                }
            }
            square = r;
        }
        roll_pitch.push(RollPitchSlice {
            heave_m,
            roll_deg: roll,
            pitch_deg: pitch,
            square_deg: square as f64 * step,
            grid_half_width_deg: half,
            grid_points_per_axis: points,
            reachable_points: reachable_list.len(),
            reachable: reachable_list,
        });
    }
    Workspace {
        mechanism: ik.mechanism().as_str(),
        dof,
        roll_pitch,
    }
}

/// Strokes and stroke velocities the mechanism needs for the platform poses of a replay
/// of `config` (the MCA's heave, roll, pitch every tick; rates by central differences).
pub fn double_lane_change(
    ik: &mut Ik,
    config: &efds_config::Config,
    duration_s: f64,
) -> anyhow::Result<Value> {
    let mut trace = Vec::new();
    efds_replay::run_replay(config, None, duration_s, &mut trace).context("replay failed")?;
    let text = String::from_utf8(trace).context("replay trace is not UTF-8")?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .context("empty replay trace")?
        .split(',')
        .collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("replay trace has no column {name}"))
    };
    let (c_t, c_roll, c_pitch, c_heave) = (
        column("t_s")?,
        column("platform_roll_rad")?,
        column("platform_pitch_rad")?,
        column("platform_heave_m")?,
    );
    let mut rows: Vec<[f64; 4]> = Vec::new();
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        let get = |c: usize| -> anyhow::Result<f64> {
            fields
                .get(c)
                .and_then(|f| f.parse().ok())
                .with_context(|| format!("bad replay trace line {line:?}"))
        };
        rows.push([get(c_t)?, get(c_heave)?, get(c_roll)?, get(c_pitch)?]);
    }
    if rows.len() < 3 {
        bail!("replay trace has {} rows; need at least 3", rows.len());
    }
    let n = ik.actuator_count();
    let neutral: Vec<f64> = ik.neutral_strokes_m().to_vec();
    let mut stroke_min = vec![f64::INFINITY; n];
    let mut stroke_max = vec![f64::NEG_INFINITY; n];
    let mut velocity_max = vec![0.0_f64; n];
    let mut unreachable = 0u64;
    let mut failed = 0u64;
    let mut max_excursion = [0.0_f64; 3];
    for t in 1..rows.len() - 1 {
        let dt = rows[t + 1][0] - rows[t - 1][0];
        let rate = |k: usize| (rows[t + 1][k] - rows[t - 1][k]) / dt;
        let pose = Pose6 {
            heave_m: rows[t][1],
            roll_rad: rows[t][2],
            pitch_rad: rows[t][3],
            ..Pose6::default()
        };
        for k in 0..3 {
            max_excursion[k] = max_excursion[k].max(rows[t][k + 1].abs());
        }
        let pose_rate = PoseRate6 {
            heave_m_s: rate(1),
            roll_rad_s: rate(2),
            pitch_rad_s: rate(3),
            ..PoseRate6::default()
        };
        match ik.solve(&pose, &pose_rate) {
            Ok(s) => {
                if !s.is_reachable() {
                    unreachable += 1;
                }
                for i in 0..n {
                    stroke_min[i] = stroke_min[i].min(s.stroke_m[i]);
                    stroke_max[i] = stroke_max[i].max(s.stroke_m[i]);
                    velocity_max[i] = velocity_max[i].max(s.stroke_velocity_m_s[i].abs());
                }
            }
            Err(_) => failed += 1,
        }
    }
    let excursion: Vec<f64> = (0..n)
        .map(|i| (stroke_max[i] - neutral[i]).max(neutral[i] - stroke_min[i]))
        .collect();
    Ok(json!({
        "mechanism": ik.mechanism().as_str(),
        "duration_s": duration_s,
        "ticks": rows.len() - 2,
        "platform_max_abs": {
            "heave_m": max_excursion[0],
            "roll_deg": max_excursion[1].to_degrees(),
            "pitch_deg": max_excursion[2].to_degrees(),
        },
        "neutral_strokes_m": neutral,
        "stroke_min_m": stroke_min,
        "stroke_max_m": stroke_max,
        "max_stroke_excursion_m": excursion,
        "max_abs_stroke_velocity_m_s": velocity_max,
        "unreachable_ticks": unreachable,
        "unsolved_ticks": failed,
    }))
}
