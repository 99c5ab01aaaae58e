//! The workspace plot: the reachable roll × pitch region at each swept heave (the
//! dissertation's Fig. 3.2/3.4/3.8 show the reachable joint positions; this is the same
//! region in pose coordinates).

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, Context};
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::Workspace;

const FONT_PATHS: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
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

/// Draw one panel per heave slice to `path`. Without a font the panels are drawn
/// without text, and `Ok(false)` says so.
pub fn draw_workspace(workspace: &Workspace, path: &Path) -> anyhow::Result<bool> {
    let with_text = register_font();
    let panels = workspace.roll_pitch.len().max(1);
    let root = BitMapBackend::new(path, (420 * panels as u32, 460)).into_drawing_area();
    root.fill(&WHITE)
        .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
    let areas = root.split_evenly((1, panels));
    for (slice, area) in workspace.roll_pitch.iter().zip(&areas) {
        let half = slice.grid_half_width_deg;
        let mut builder = ChartBuilder::on(area);
        builder.margin(12);
        if with_text {
            builder
                .caption(
                    format!("{} heave {:+.3} m", workspace.mechanism, slice.heave_m),
                    ("sans-serif", 18),
                )
                .x_label_area_size(36)
                .y_label_area_size(44);
        }
        let mut chart = builder
            .build_cartesian_2d(-half..half, -half..half)
            .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
        if with_text {
            chart
                .configure_mesh()
                .x_desc("roll, deg")
                .y_desc("pitch, deg")
                .draw()
                .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
        }
        let cell = 2.0 * half / (slice.grid_points_per_axis.max(2) - 1) as f64 / 2.0;
        chart
            .draw_series(slice.reachable.iter().map(|&(r, p)| {
                Rectangle::new(
                    [(r - cell, p - cell), (r + cell, p + cell)],
                    RGBColor(70, 130, 180).filled(),
                )
            }))
            .map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
    }
    root.present()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(with_text)
}
