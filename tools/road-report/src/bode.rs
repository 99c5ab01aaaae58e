//! The closed-loop frequency response of one hydraulic post of the four-post rig
//! (`efds_ride::hydraulic`), from swept-sine simulations: gain and phase at log-spaced
//! frequencies for a small and a manoeuvre amplitude, with and without velocity
//! feed-forward, and the Bode plot as a PNG.

use std::path::Path;

use efds_ride::hydraulic::{sine_response, PostActuatorParams};
use efds_ride::GRAVITY_M_S2;
use plotters::prelude::*;
use serde::Serialize;

use crate::plot::{register_font, PlotError, COLOURS};

/// The load the post carries: the front corner of the comfort model's car with its wheel.
pub const CORNER_LOAD_KG: f64 = 340.0;

/// One curve: a configuration of the loop at one amplitude.
#[derive(Debug, Clone, Serialize)]
pub struct BodeCurve {
    /// What it is.
    pub name: String,
    /// Wanted amplitude, m.
    pub amplitude_m: f64,
    /// Velocity feed-forward on.
    pub feedforward: bool,
    /// Frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Gain, dB.
    pub gain_db: Vec<f64>,
    /// Phase, degrees (negative: the post lags).
    pub phase_deg: Vec<f64>,
    /// The first −3 dB crossing, Hz (log-interpolated), if within the sweep.
    pub minus_3_db_hz: Option<f64>,
}

/// The sweep: `points` log-spaced frequencies from `from_hz` to `to_hz`.
pub fn sweep(
    params: PostActuatorParams,
    amplitude_m: f64,
    feedforward: bool,
    from_hz: f64,
    to_hz: f64,
    points: usize,
) -> BodeCurve {
    let params = PostActuatorParams {
        velocity_feedforward_gain: if feedforward { 1.0 } else { 0.0 },
        ..params
    };
    let load_n = CORNER_LOAD_KG * GRAVITY_M_S2;
    let (mut frequency_hz, mut gain_db, mut phase_deg): (Vec<f64>, Vec<f64>, Vec<f64>) =
        (Vec::new(), Vec::new(), Vec::new());
    let mut minus_3_db_hz = None;
    let steps = points.max(2) - 1;
    for k in 0..=steps {
        let f = from_hz * (to_hz / from_hz).powf(k as f64 / steps as f64);
        let (gain, phase) = sine_response(params, load_n, amplitude_m, f);
        let db = 20.0 * gain.log10();
        if minus_3_db_hz.is_none() {
            if let (Some(&f0), Some(&db0)) = (frequency_hz.last(), gain_db.last()) {
                if db0 >= -3.0 && db < -3.0 {
                    let s = (db0 + 3.0) / (db0 - db);
                    minus_3_db_hz = Some(f0 * (f / f0).powf(s));
                }
            }
        }
        frequency_hz.push(f);
        gain_db.push(db);
        phase_deg.push(phase.to_degrees());
    }
    BodeCurve {
        name: format!(
            "{:.0} mm{}",
            amplitude_m * 1e3,
            if feedforward { ", feed-forward" } else { "" }
        ),
        amplitude_m,
        feedforward,
        frequency_hz,
        gain_db,
        phase_deg,
        minus_3_db_hz,
    }
}

/// Gain and phase panels of `curves` into `path`.
pub fn write_bode_png(curves: &[BodeCurve], path: &Path) -> Result<(), PlotError> {
    if !register_font() {
        return Err(PlotError::NoFont);
    }
    let fail = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let (f_lo, f_hi) = curves
        .iter()
        .flat_map(|c| c.frequency_hz.iter().copied())
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), f| {
            (lo.min(f), hi.max(f))
        });
    if !(f_lo.is_finite() && f_hi > f_lo) {
        return Err(fail(&"no frequencies to plot"));
    }
    let root = BitMapBackend::new(path, (1100, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (top, bottom) = root.split_vertically(450);
    let panels = [
        (top, "gain [dB]", -30.0..6.0, true),
        (bottom, "phase [deg]", -180.0..10.0, false),
    ];
    for (area, label, range, is_gain) in panels {
        let mut chart = ChartBuilder::on(&area)
            .caption(
                if is_gain {
                    "Hydraulic post, closed position loop: wanted → achieved"
                } else {
                    "Phase (negative: the post lags)"
                },
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((f_lo..f_hi).log_scale(), range)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("f [Hz]")
            .y_desc(label)
            .draw()
            .map_err(|e| fail(&e))?;
        if is_gain {
            chart
                .draw_series(LineSeries::new(
                    [(f_lo, -3.0), (f_hi, -3.0)],
                    BLACK.mix(0.4).stroke_width(1),
                ))
                .map_err(|e| fail(&e))?
                .label("−3 dB");
        }
        for (i, curve) in curves.iter().enumerate() {
            // One colour per amplitude (curves come in pairs: plain, feed-forward).
            let colour = COLOURS[(i / 2) % COLOURS.len()];
            let values = if is_gain {
                &curve.gain_db
            } else {
                &curve.phase_deg
            };
            let style = if curve.feedforward {
                colour.stroke_width(2)
            } else {
                colour.mix(0.6).stroke_width(3)
            };
            chart
                .draw_series(LineSeries::new(
                    curve
                        .frequency_hz
                        .iter()
                        .copied()
                        .zip(values.iter().copied()),
                    style,
                ))
                .map_err(|e| fail(&e))?
                .label(curve.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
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
