//! PNG plots of a replay (plotters, no system libraries): vehicle versus platform roll and
//! pitch (as the dissertation's Fig. 3.67/3.68), the perceived signals of every axis,
//! and the actuator strokes. Text needs a TrueType font registered at run time
//! ([`FONT_PATHS`]); without one the plots are refused with [`PlotError::NoFont`].

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;

use crate::Recording;

/// Where a sans-serif TrueType font is looked for, first found wins.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// The files [`write_plots`] writes into its directory.
pub const PLOT_FILES: [&str; 3] = ["roll_pitch.png", "perceived.png", "strokes.png"];

/// Why the plots could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No usable font file.
    #[error("no font for the plot text: none of {} could be loaded", FONT_PATHS.join(", "))]
    NoFont,
    /// Nothing recorded.
    #[error("nothing to plot: the recording is empty")]
    Empty,
    /// Drawing or writing failed.
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The PNG.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// Register the plot font once; false when none of [`FONT_PATHS`] loads.
pub fn register_font() -> bool {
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

/// One panel: a title, a y label and named series over the shared time axis.
struct Panel<'a> {
    title: &'a str,
    y_label: &'a str,
    series: Vec<(&'a str, Vec<f64>)>,
    /// Horizontal lines (a name and a value), drawn thin, one colour per name.
    limits: Vec<(&'a str, f64)>,
}

const COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];

fn draw(path: &Path, t_s: &[f64], panels: &[Panel<'_>]) -> Result<(), PlotError> {
    let fail = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let height = 300 * panels.len() as u32;
    let root = BitMapBackend::new(path, (1100, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let areas = root.split_evenly((panels.len(), 1));
    let (t0, t1) = (
        t_s.first().copied().unwrap_or(0.0),
        t_s.last().copied().unwrap_or(1.0),
    );
    for (area, panel) in areas.iter().zip(panels) {
        let (mut lo, mut hi) = panel
            .series
            .iter()
            .flat_map(|(_, v)| v.iter())
            .chain(panel.limits.iter().map(|(_, v)| v))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (-1.0, 1.0);
        }
        let margin = ((hi - lo) * 0.05).max(1e-9);
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1.max(t0 + 1e-9), (lo - margin)..(hi + margin))
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(panel.y_label)
            .draw()
            .map_err(|e| fail(&e))?;
        for (i, (name, values)) in panel.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    t_s.iter().copied().zip(values.iter().copied()),
                    colour.stroke_width(2),
                ))
                .map_err(|e| fail(&e))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        // Black for the first limit's name, then grey, orange, ...
        const LIMIT_COLOURS: [RGBColor; 3] = [
            RGBColor(0, 0, 0),
            RGBColor(150, 150, 150),
            RGBColor(255, 127, 14),
        ];
        let mut named: Vec<&str> = Vec::new();
        for (name, value) in &panel.limits {
            let index = named.iter().position(|n| n == name);
            let colour = LIMIT_COLOURS[index.unwrap_or(named.len()) % LIMIT_COLOURS.len()];
            let series = chart
                .draw_series(LineSeries::new(
                    [(t0, *value), (t1.max(t0 + 1e-9), *value)],
                    colour.stroke_width(1),
                ))
                .map_err(|e| fail(&e))?;
            // One legend entry per name (a lower and an upper limit share it).
            if index.is_none() {
                named.push(name);
                series
                    .label(*name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
            }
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

/// Every `n`-th sample so that at most about 4000 points are drawn per series.
fn thin<T: Copy>(values: &[T]) -> Vec<T> {
    let every = values.len().div_ceil(4000).max(1);
    values.iter().step_by(every).copied().collect()
}

/// Write `roll_pitch.png`, `perceived.png` and `strokes.png` (with the stroke limits,
/// when the recording has them) into `dir`; returns their paths.
pub fn write_plots(recording: &Recording, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    if recording.t_s.is_empty() {
        return Err(PlotError::Empty);
    }
    if !register_font() {
        return Err(PlotError::NoFont);
    }
    let t_s = thin(&recording.t_s);
    let deg = |v: f64| v.to_degrees();
    let vehicle = thin(&recording.vehicle_roll_pitch_rad);
    let platform = thin(&recording.platform_roll_pitch_heave);
    let perceived_vehicle = thin(&recording.vehicle);
    let perceived_platform = thin(&recording.platform);
    let strokes = thin(&recording.strokes_m);

    let [roll_pitch_file, perceived_file, strokes_file] = PLOT_FILES;
    let roll_pitch = dir.join(roll_pitch_file);
    draw(
        &roll_pitch,
        &t_s,
        &[
            Panel {
                title: "Roll: vehicle vs platform",
                y_label: "roll [deg]",
                series: vec![
                    ("vehicle", vehicle.iter().map(|v| deg(v[0])).collect()),
                    ("platform", platform.iter().map(|p| deg(p[0])).collect()),
                ],
                limits: Vec::new(),
            },
            Panel {
                title: "Pitch: vehicle vs platform",
                y_label: "pitch [deg]",
                series: vec![
                    ("vehicle", vehicle.iter().map(|v| deg(v[1])).collect()),
                    ("platform", platform.iter().map(|p| deg(p[1])).collect()),
                ],
                limits: Vec::new(),
            },
        ],
    )?;

    let pair = |f: &dyn Fn(&efds_mca::vestibular::Perceived) -> f64| {
        vec![
            ("vehicle", perceived_vehicle.iter().map(f).collect()),
            ("platform", perceived_platform.iter().map(f).collect()),
        ]
    };
    let perceived = dir.join(perceived_file);
    draw(
        &perceived,
        &t_s,
        &[
            Panel {
                title: "Perceived roll rate",
                y_label: "[deg/s]",
                series: pair(&|p| deg(p.angular_velocity_rad_s[0])),
                limits: Vec::new(),
            },
            Panel {
                title: "Perceived pitch rate",
                y_label: "[deg/s]",
                series: pair(&|p| deg(p.angular_velocity_rad_s[1])),
                limits: Vec::new(),
            },
            Panel {
                title: "Perceived vertical specific force - g",
                y_label: "[m/s2]",
                series: pair(&|p| p.specific_force_m_s2[2]),
                limits: Vec::new(),
            },
            Panel {
                title: "Perceived longitudinal specific force",
                y_label: "[m/s2]",
                series: pair(&|p| p.specific_force_m_s2[0]),
                limits: Vec::new(),
            },
            Panel {
                title: "Perceived lateral specific force",
                y_label: "[m/s2]",
                series: pair(&|p| p.specific_force_m_s2[1]),
                limits: Vec::new(),
            },
        ],
    )?;

    let strokes_path = dir.join(strokes_file);
    draw(
        &strokes_path,
        &t_s,
        &[Panel {
            title: if recording.stroke_limits_m.is_some() {
                "Actuator strokes with their limits"
            } else {
                "Actuator strokes"
            },
            y_label: "stroke [mm]",
            series: (0..3)
                .map(|i| {
                    (
                        ["actuator 1", "actuator 2", "actuator 3"][i],
                        strokes.iter().map(|s| s[i] * 1000.0).collect(),
                    )
                })
                .collect(),
            limits: recording
                .stroke_limits_m
                .map(|l| {
                    vec![
                        ("mechanical limits", l.mechanical_m[0] * 1000.0),
                        ("mechanical limits", l.mechanical_m[1] * 1000.0),
                        ("watchdog limits", l.watchdog_m[0] * 1000.0),
                        ("watchdog limits", l.watchdog_m[1] * 1000.0),
                    ]
                })
                .unwrap_or_default(),
        }],
    )?;
    Ok(vec![roll_pitch, perceived, strokes_path])
}

/// The file [`write_rig_plot`] writes.
pub const RIG_PLOT_FILE: &str = "rig.png";

/// post4: write `rig.png` into `dir`, the car body's heave, roll and pitch on the rig
/// against the wanted motion and the IK stage's filtered target; returns its path.
pub fn write_rig_plot(series: &crate::rig::RigSeries, dir: &Path) -> Result<PathBuf, PlotError> {
    if series.t_s.is_empty() {
        return Err(PlotError::Empty);
    }
    if !register_font() {
        return Err(PlotError::NoFont);
    }
    let t_s = thin(&series.t_s);
    let (wanted, target, achieved) = (
        thin(&series.wanted),
        thin(&series.target),
        thin(&series.achieved),
    );
    let panel = |title: &'static str, y_label: &'static str, k: usize, scale: f64| Panel {
        title,
        y_label,
        series: vec![
            (
                "wanted (MCA)",
                wanted.iter().map(|v| v[k] * scale).collect(),
            ),
            (
                "target (IK, filtered)",
                target.iter().map(|v| v[k] * scale).collect(),
            ),
            (
                "achieved (car body on the rig)",
                achieved.iter().map(|v| v[k] * scale).collect(),
            ),
        ],
        limits: Vec::new(),
    };
    let path = dir.join(RIG_PLOT_FILE);
    let degrees = 180.0 / std::f64::consts::PI;
    draw(
        &path,
        &t_s,
        &[
            panel("Body heave on the four-post rig", "heave [mm]", 0, 1000.0),
            panel("Body roll on the four-post rig", "roll [deg]", 1, degrees),
            panel("Body pitch on the four-post rig", "pitch [deg]", 2, degrees),
        ],
    )?;
    Ok(path)
}

/// The file [`write_steering_plot`] writes.
pub const STEERING_PLOT_FILE: &str = "steering.png";

/// Write `steering.png` into `dir`: the steering-wheel torque against the lateral specific
/// force (the on-centre gradient a driver feels, e.g. in the steady-state circle) and
/// against the steering-wheel angle (e.g. in the step steer), one point per recorded
/// sample; returns its path.
pub fn write_steering_plot(recording: &Recording, dir: &Path) -> Result<PathBuf, PlotError> {
    if recording.steering.is_empty() {
        return Err(PlotError::Empty);
    }
    if !register_font() {
        return Err(PlotError::NoFont);
    }
    let points = thin(&recording.steering);
    let path = dir.join(STEERING_PLOT_FILE);
    let fail = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.clone(),
        message: e.to_string(),
    };
    let root = BitMapBackend::new(&path, (1100, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let areas = root.split_evenly((1, 2));
    /// A panel's title, x label and x value of a point.
    type XyPanel = (&'static str, &'static str, fn(&[f64; 3]) -> f64);
    let panels: [XyPanel; 2] = [
        (
            "Steering-wheel torque vs lateral specific force",
            "f_y at the head [m/s2]",
            |p| p[0],
        ),
        (
            "Steering-wheel torque vs steering-wheel angle",
            "steering-wheel angle [deg]",
            |p| p[1].to_degrees(),
        ),
    ];
    let range = |values: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        if lo.is_finite() && hi.is_finite() {
            let margin = ((hi - lo) * 0.05).max(1e-3);
            (lo - margin)..(hi + margin)
        } else {
            -1.0..1.0
        }
    };
    let torque_range = range(&mut points.iter().map(|p| p[2]));
    for (area, (title, x_label, x_of)) in areas.iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(range(&mut points.iter().map(x_of)), torque_range.clone())
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("torque on the hands [N m], + counter-clockwise")
            .draw()
            .map_err(|e| fail(&e))?;
        chart
            .draw_series(
                points
                    .iter()
                    .map(|p| Circle::new((x_of(p), p[2]), 1, COLOURS[0].filled())),
            )
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(dir.join(STEERING_PLOT_FILE))
}
