//! PNG figures with plotters. Text uses a bundled font (DejaVu Sans) through ab_glyph, so
//! nothing depends on the fonts installed on the machine.

use std::path::Path;
use std::sync::Once;

use leg_agent::workspace::{SagittalSection, StrideRectangle};

use crate::sweep::{terrain_of, velocity_of};
use plotters::prelude::*;
use schemas::LegId;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

pub type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// A chart's legend: a framed, lightly opaque box at `position`, labels at `font_size`.
pub(crate) fn legend_box<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> PlotResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", font_size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

pub(crate) fn register_font() {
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

pub(crate) fn draw_rectangle<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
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
        chart.configure_mesh().x_desc("latency (us, log scale)").y_desc("fraction of messages").label_style(("sans-serif", 13)).draw()?;
        for ((label, points), colour) in curves.iter().zip(colours.iter().cycle()) {
            let colour = *colour;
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

/// A sweep's figures from its JSON document: `convergence.png` (a histogram of the
/// convergence times per speed) and `duty_factor.png` (each run's emergent duty factor
/// against its speed, with the paper's beta = S / (S + v t_swing) for the stride used).
/// Draw a sweep's figures into `dir`; returns the files written.
pub fn sweep_figures(dir: &Path, sweep: &serde_json::Value) -> Result<Vec<std::path::PathBuf>, Box<dyn std::error::Error>> {
    register_font();
    let runs = sweep["runs"].as_array().cloned().unwrap_or_default();
    let entries = sweep["speeds"].as_array().cloned().unwrap_or_default();
    let several_terrains = entries.iter().any(|e| terrain_of(e) != terrain_of(&entries[0]));
    let title = format!(
        "{} gait, init {}, {} seeds, {} s runs",
        sweep["gait"].as_str().unwrap_or("?"),
        sweep["init"].as_str().unwrap_or("?"),
        sweep["seeds"],
        sweep["duration_s"]
    );

    let convergence_path = dir.join("convergence.png");
    let root = BitMapBackend::new(&convergence_path, (1500, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(&format!("Convergence time from the start: {title}"), ("sans-serif", 24))?;
    let cells = root.split_evenly((entries.len().div_ceil(3).max(2), 3));
    let bin = 0.5;
    for (entry, cell) in entries.iter().zip(&cells) {
        let (velocity, terrain) = (velocity_of(entry), terrain_of(entry));
        let at: Vec<&serde_json::Value> = runs.iter().filter(|r| velocity_of(r) == velocity && terrain_of(r) == terrain).collect();
        let straight = entry["velocity"].as_str().is_none_or(|v| v.ends_with(",0.0,0.0"));
        let walk = if straight { format!("{} m/s", entry["speed_mps"].as_f64().unwrap_or(0.0)) } else { format!("velocity {velocity}") };
        let caption = if several_terrains { format!("{terrain}, {walk}") } else { walk };
        let times: Vec<f64> = at.iter().filter_map(|r| r["convergence_time_s"].as_f64()).collect();
        let never = at.len() - times.len();
        let top = times.iter().copied().fold(4.0, f64::max) + bin;
        let bins = (top / bin).ceil() as usize;
        let mut counts = vec![0u32; bins];
        for t in &times {
            counts[((t / bin) as usize).min(bins - 1)] += 1;
        }
        let highest = counts.iter().copied().max().unwrap_or(0).max(1);
        let mut chart = ChartBuilder::on(cell)
            .caption(format!("{caption}: {} of {} converged", times.len(), at.len()), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..bins as f64 * bin, 0u32..highest + 1)?;
        chart.configure_mesh().x_desc("convergence time (s)").y_desc("runs").label_style(("sans-serif", 13)).draw()?;
        chart.draw_series(
            counts
                .iter()
                .enumerate()
                .map(|(i, &n)| Rectangle::new([(i as f64 * bin, 0), ((i + 1) as f64 * bin, n)], BLUE.mix(0.6).filled())),
        )?;
        if never > 0 {
            chart.draw_series(std::iter::once(Text::new(
                format!("{never} did not converge"),
                (0.2, highest),
                ("sans-serif", 14).into_font().color(&RED),
            )))?;
        }
    }
    root.present()?;

    let duty_path = dir.join("duty_factor.png");
    let root = BitMapBackend::new(&duty_path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let fastest = entries.iter().filter_map(|e| e["speed_mps"].as_f64()).fold(0.0, f64::max) * 1.1 + 1e-3;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Emergent duty factor against speed: {title}"), ("sans-serif", 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..fastest, 0.3..1.0)?;
    chart.configure_mesh().x_desc("commanded speed (m/s)").y_desc("duty factor beta").label_style(("sans-serif", 15)).draw()?;
    let (t_swing, nominal, longest) = (
        sweep["t_swing_s"].as_f64().unwrap_or(1.0),
        sweep["stride_nominal_m"].as_f64().unwrap_or(0.1),
        sweep["stride_max_m"].as_f64().unwrap_or(0.2),
    );
    let beta = |v: f64| {
        let stride = (v * t_swing).max(nominal).min(longest);
        stride / (stride + v * t_swing)
    };
    chart
        .draw_series(LineSeries::new((1..=200).map(|i| fastest * i as f64 / 200.0).map(|v| (v, beta(v))), RED.stroke_width(2)))?
        .label(format!("paper: beta = S / (S + v t_swing), S = {nominal} m lengthened up to {longest} m"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RED.stroke_width(2)));
    chart
        .draw_series(
            runs.iter()
                .filter_map(|r| Some((r["speed_mps"].as_f64()?, r["duty_factor"].as_f64()?)))
                .map(|p| Circle::new(p, 4, BLUE.mix(0.5).filled())),
        )?
        .label("one run (after convergence)")
        .legend(|(x, y)| Circle::new((x + 9, y), 4, BLUE.filled()));
    legend_box(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    root.present()?;
    let mut written = vec![convergence_path.clone(), duty_path.clone()];
    written.extend(success_figure(dir, &entries, &title)?);
    Ok(written)
}

/// Success rate against the amplitude of rough ground, one line per speed, when the sweep
/// walked on flat ground (amplitude 0) and on rough grounds of more than one amplitude.
fn success_figure(
    dir: &Path,
    entries: &[serde_json::Value],
    title: &str,
) -> Result<Option<std::path::PathBuf>, Box<dyn std::error::Error>> {
    let amplitude = |entry: &serde_json::Value| -> Option<f64> {
        let terrain: physics_agent::Terrain = terrain_of(entry).parse().ok()?;
        match terrain.features() {
            [] => Some(0.0),
            [physics_agent::terrain::Feature::Rough { amplitude, .. }] => Some(*amplitude),
            _ => None,
        }
    };
    let points: Vec<(f64, f64, f64)> = entries
        .iter()
        .filter_map(|e| Some((e["speed_mps"].as_f64()?, amplitude(e)? * 100.0, e["success_fraction"].as_f64()? * 100.0)))
        .collect();
    let mut amplitudes: Vec<f64> = points.iter().map(|p| p.1).collect();
    amplitudes.sort_by(f64::total_cmp);
    amplitudes.dedup();
    if amplitudes.len() < 2 {
        return Ok(None);
    }
    let path = dir.join("success.png");
    let root = BitMapBackend::new(&path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let widest = amplitudes.last().copied().unwrap_or(1.0) + 0.5;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Success on rough ground: {title}"), ("sans-serif", 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.2..widest, 0.0..105.0)?;
    chart
        .configure_mesh()
        .x_desc("rough ground amplitude (cm)")
        .y_desc("runs that walked >= 90 % without body contact, upright (%)")
        .label_style(("sans-serif", 15))
        .draw()?;
    let mut speeds: Vec<f64> = points.iter().map(|p| p.0).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    for (i, speed) in speeds.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let mut line: Vec<(f64, f64)> = points.iter().filter(|p| p.0 == *speed).map(|p| (p.1, p.2)).collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))?
            .label(format!("{speed} m/s"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
        chart.draw_series(line.into_iter().map(|p| Circle::new(p, 5, colour.filled())))?;
    }
    legend_box(&mut chart, SeriesLabelPosition::LowerLeft, 14)?;
    root.present()?;
    Ok(Some(path.clone()))
}
