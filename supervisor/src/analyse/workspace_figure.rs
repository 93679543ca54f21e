//! The figure of a leg's reach: its sagittal workspace cross-section with the largest and
//! the planned stride rectangles (`hexapod kinematics workspace --png`).

use std::path::Path;

use leg_agent::workspace::{SagittalSection, StrideRectangle};
use plotters::prelude::*;
use schemas::LegId;

use crate::plot::{PlotResult, draw_rectangle, register_font};

/// The sagittal workspace cross-section of one leg, with the largest and the planned stride
/// rectangles.
pub fn workspace_figure(
    path: &Path,
    leg: LegId,
    section: &SagittalSection,
    largest: Option<&StrideRectangle>,
    planned: &StrideRectangle,
    planned_fits: bool,
) -> PlotResult {
    register_font();
    let root = BitMapBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let (x_range, z_range) = (section.xs[0]..section.xs[section.xs.len() - 1], section.zs[0]..section.zs[section.zs.len() - 1]);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Leg {leg}: reachable set in the plane y = {:.3} m", section.plane_y), ("sans-serif", 24))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x_range, z_range)?;
    chart.configure_mesh().x_desc("body x (m)").y_desc("body z (m)").label_style(("sans-serif", 16)).draw()?;

    let half = section.resolution / 2.0;
    let reachable_colour = RGBColor(170, 200, 235).filled();
    chart
        .draw_series(section.zs.iter().enumerate().flat_map(|(iz, &z)| {
            section
                .xs
                .iter()
                .enumerate()
                .filter(move |&(ix, _)| section.reachable[iz][ix])
                .map(move |(_, &x)| Rectangle::new([(x - half, z - half), (x + half, z + half)], reachable_colour))
        }))?
        .label("reachable")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], reachable_colour));

    if let Some(largest) = largest {
        draw_rectangle(&mut chart, largest, BLUE, format!("largest: stride {:.3} m", largest.stride()))?;
    }
    let verdict = if planned_fits { "fits" } else { "does NOT fit" };
    draw_rectangle(&mut chart, planned, RED, format!("planned: {:.3} x {:.3} m, {verdict}", planned.stride(), planned.lift()))?;
    chart.configure_series_labels().label_font(("sans-serif", 16)).background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}
