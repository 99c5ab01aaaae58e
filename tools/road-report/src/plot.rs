//! The PNG of the spectra (plotters, no system libraries): the acceleration PSDs of seat,
//! head and quarter-car body over 0.2–50 Hz, and the road's spatial PSD against the ISO 8608
//! target of its class, both log-log. Text needs a TrueType font registered at run time
//! ([`FONT_PATHS`], as tools/replay does); without one the plot is refused.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use efds_ride::road::{target_psd_m3, RoadClass};
use efds_ride::spectrum::Spectrum;
use plotters::prelude::*;

use crate::RunSpectra;

/// Where a sans-serif TrueType font is looked for, first found wins.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Why the plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No usable font file.
    #[error("no font for the plot text: none of {} could be loaded", FONT_PATHS.join(", "))]
    NoFont,
    /// Drawing or writing failed.
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The PNG.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// Register the first font of [`FONT_PATHS`] once; false when none is there.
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

pub const COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];

/// The positive (frequency, psd) points of a spectrum within `lo … hi`.
fn points(spectrum: &Spectrum, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    spectrum
        .band(lo, hi)
        .filter(|(f, p)| *f > 0.0 && *p > 0.0)
        .collect()
}

fn y_range(series: &[&[(f64, f64)]]) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, p)| {
            (lo.min(*p), hi.max(*p))
        });
    if lo.is_finite() && hi.is_finite() && hi > lo {
        (lo * 0.5, hi * 2.0)
    } else {
        (1e-12, 1.0)
    }
}

/// Draw the two panels into `path`.
pub fn write_spectra_png(
    spectra: &RunSpectra,
    class: RoadClass,
    title: &str,
    path: &Path,
) -> Result<(), PlotError> {
    if !register_font() {
        return Err(PlotError::NoFont);
    }
    let fail = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let root = BitMapBackend::new(path, (1100, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (top, bottom) = root.split_vertically(450);

    let (f_lo, f_hi) = (0.2, 50.0);
    let accelerations = [
        ("seat (7-DOF body)", points(&spectra.seat, f_lo, f_hi)),
        ("head (ISO 5982)", points(&spectra.head, f_lo, f_hi)),
        ("quarter-car body", points(&spectra.quarter_car, f_lo, f_hi)),
    ];
    let refs: Vec<&[(f64, f64)]> = accelerations.iter().map(|(_, s)| s.as_slice()).collect();
    let (y_lo, y_hi) = y_range(&refs);
    let mut chart = ChartBuilder::on(&top)
        .caption(
            format!("Vertical acceleration PSD: {title}"),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((f_lo..f_hi).log_scale(), (y_lo..y_hi).log_scale())
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("f [Hz]")
        .y_desc("PSD [(m/s²)²/Hz]")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(|e| fail(&e))?;
    for (i, (name, series)) in accelerations.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(
                series.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(|e| fail(&e))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| fail(&e))?;

    let (n_lo, n_hi) = (0.01, 5.0);
    let road = points(&spectra.road, n_lo, n_hi);
    let target: Vec<(f64, f64)> = road
        .iter()
        .map(|(n, _)| (*n, target_psd_m3(class.gd_n0_m3(), *n)))
        .collect();
    let (y_lo, y_hi) = y_range(&[&road, &target]);
    let mut chart = ChartBuilder::on(&bottom)
        .caption(
            format!("Road (left track) spatial PSD vs ISO 8608 class {class:?}"),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((n_lo..n_hi).log_scale(), (y_lo..y_hi).log_scale())
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("n [cycles/m]")
        .y_desc("Gd [m³]")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(|e| fail(&e))?;
    for (i, (name, series)) in [("Welch estimate", &road), ("target", &target)]
        .into_iter()
        .enumerate()
    {
        let colour = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(
                series.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(|e| fail(&e))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}
