//! The latency benchmark's figure: per-hop CDFs of every system, transport and wait.

use std::path::Path;

use plotters::prelude::*;

use crate::plot::{PlotResult, legend_box, register_font};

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
    // One colour per curve label in every panel, also where a panel lacks some curves.
    let mut labels: Vec<&str> = Vec::new();
    for (label, _) in panels.iter().flat_map(|(_, curves)| curves) {
        if !labels.contains(&label.as_str()) {
            labels.push(label);
        }
    }
    let colour_of = |label: &str| colours[labels.iter().position(|l| *l == label).unwrap_or(0) % colours.len()];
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
        chart.configure_mesh().x_desc("latency (us, log scale)").y_desc("fraction of messages").label_style(("sans-serif", 13)).draw()?;
        for (label, points) in curves {
            let colour = colour_of(label);
            chart
                .draw_series(LineSeries::new(points.iter().map(|&(v, q)| (v.max(0.1), q)), colour.stroke_width(2)))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
        }
        legend_box(&mut chart, SeriesLabelPosition::LowerRight, 12)?;
    }
    root.present()?;
    Ok(())
}
