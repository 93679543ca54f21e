//! PNG figures with plotters. Text uses a bundled font (DejaVu Sans) through ab_glyph, so
//! nothing depends on the fonts installed on the machine.

use std::path::Path;
use std::sync::Once;

use leg_agent::workspace::{SagittalSection, StrideRectangle};
use plotters::prelude::*;
use schemas::LegId;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

type PlotResult = Result<(), Box<dyn std::error::Error>>;

fn register_font() {
    static REGISTER: Once = Once::new();
    REGISTER.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the bundled DejaVu Sans font is valid"));
    });
}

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
    let (x_range, z_range) = (
        section.xs[0]..section.xs[section.xs.len() - 1],
        section.zs[0]..section.zs[section.zs.len() - 1],
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Leg {leg}: reachable set in the plane y = {:.3} m", section.plane_y),
            ("sans-serif", 24),
        )
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x_range, z_range)?;
    chart
        .configure_mesh()
        .x_desc("body x (m)")
        .y_desc("body z (m)")
        .label_style(("sans-serif", 16))
        .draw()?;

    let half = section.resolution / 2.0;
    let reachable_colour = RGBColor(170, 200, 235).filled();
    chart.draw_series(section.zs.iter().enumerate().flat_map(|(iz, &z)| {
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
    draw_rectangle(
        &mut chart,
        planned,
        RED,
        format!("planned: {:.3} x {:.3} m, {verdict}", planned.stride(), planned.lift()),
    )?;
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn draw_rectangle<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
    rectangle: &StrideRectangle,
    colour: RGBColor,
    label: String,
) -> PlotResult
where
    DB::ErrorType: 'static,
{
    let corners = vec![
        (rectangle.x_min, rectangle.z_min),
        (rectangle.x_max, rectangle.z_min),
        (rectangle.x_max, rectangle.z_max),
        (rectangle.x_min, rectangle.z_max),
        (rectangle.x_min, rectangle.z_min),
    ];
    chart
        .draw_series(LineSeries::new(corners, colour.stroke_width(3)))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], colour.stroke_width(3)));
    Ok(())
}

/// One curve of a CDF panel: its label and (value, fraction at or below) points.
pub type CdfCurve = (String, Vec<(f64, f64)>);

/// Latency CDFs, one panel per hop, one curve per system/transport/wait, log-x in
/// microseconds.
pub fn latency_cdf_figure(path: &Path, title: &str, panels: &[(&str, Vec<CdfCurve>)]) -> PlotResult {
    register_font();
    let root = BitMapBackend::new(path, (1500, 1000)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 26))?;
    let cells = root.split_evenly((2, 3));
    let colours = [BLACK, BLUE, RGBColor(0, 150, 200), RED, RGBColor(230, 130, 0), GREEN, MAGENTA, CYAN, RGBColor(120, 120, 120)];
    for ((hop, curves), cell) in panels.iter().zip(&cells) {
        let values = curves.iter().flat_map(|(_, points)| points.iter().map(|p| p.0)).filter(|v| *v > 0.0);
        let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if !lo.is_finite() {
            continue;
        }
        let range = (lo * 0.8).max(0.1)..(hi * 1.25);
        let mut chart = ChartBuilder::on(cell)
            .caption(format!("{hop} hop"), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(range.log_scale(), 0.0..1.0)?;
        chart
            .configure_mesh()
            .x_desc("latency (us, log scale)")
            .y_desc("fraction of messages")
            .label_style(("sans-serif", 13))
            .draw()?;
        for ((label, points), colour) in curves.iter().zip(colours.iter().cycle()) {
            let colour = *colour;
            chart
                .draw_series(LineSeries::new(points.iter().map(|&(v, q)| (v.max(0.1), q)), colour.stroke_width(2)))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 12))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
