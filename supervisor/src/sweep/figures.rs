//! A sweep's figures, drawn from its JSON document alone (so merged shards draw the same).

use std::path::Path;

use plotters::prelude::*;

use crate::plot::{PlotError, legend_box, register_font};
use crate::sweep::{SweepDocument, SweepEntry, SweepRun};

/// A sweep's figures from its JSON document: `convergence.png` (a histogram of the
/// convergence times per speed) and `duty_factor.png` (each run's emergent duty factor
/// against its speed, with the paper's beta = S / (S + v t_swing) for the stride used).
/// Draw a sweep's figures into `dir`; returns the files written.
pub fn sweep_figures(dir: &Path, sweep: &SweepDocument) -> Result<Vec<std::path::PathBuf>, PlotError> {
    register_font();
    let (runs, entries) = (&sweep.runs, &sweep.speeds);
    let several_terrains = entries.iter().any(|e| e.terrain() != entries[0].terrain());
    let title = format!("{} gait, init {}, {} seeds, {} s runs", sweep.gait, sweep.init, sweep.seeds, sweep.duration_s);

    let convergence_path = dir.join("convergence.png");
    let root = BitMapBackend::new(&convergence_path, (1500, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(&format!("Convergence time from the start: {title}"), ("sans-serif", 24))?;
    let cells = root.split_evenly((entries.len().div_ceil(3).max(2), 3));
    let bin = 0.5;
    for (entry, cell) in entries.iter().zip(&cells) {
        let (velocity, terrain) = (entry.velocity(), entry.terrain());
        let at: Vec<&SweepRun> = runs.iter().filter(|r| r.velocity() == velocity && r.terrain_case() == terrain).collect();
        let straight = entry.velocity.as_deref().is_none_or(|v| v.ends_with(",0.0,0.0"));
        let walk = if straight { format!("{} m/s", entry.speed_mps.unwrap_or(0.0)) } else { format!("velocity {velocity}") };
        let caption = if several_terrains { format!("{terrain}, {walk}") } else { walk };
        let times: Vec<f64> = at.iter().filter_map(|r| r.convergence_time_s).collect();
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
    let fastest = entries.iter().filter_map(|e| e.speed_mps).fold(0.0, f64::max) * 1.1 + 1e-3;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Emergent duty factor against speed: {title}"), ("sans-serif", 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..fastest, 0.3..1.0)?;
    chart.configure_mesh().x_desc("commanded speed (m/s)").y_desc("duty factor beta").label_style(("sans-serif", 15)).draw()?;
    let (t_swing, nominal, longest) = (sweep.t_swing_s, sweep.stride_nominal_m, sweep.stride_max_m);
    let beta = |v: f64| {
        let stride = (v * t_swing).max(nominal).min(longest);
        stride / (stride + v * t_swing)
    };
    chart
        .draw_series(LineSeries::new((1..=200).map(|i| fastest * i as f64 / 200.0).map(|v| (v, beta(v))), RED.stroke_width(2)))?
        .label(format!("paper: beta = S / (S + v t_swing), S = {nominal} m lengthened up to {longest} m"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RED.stroke_width(2)));
    chart
        .draw_series(runs.iter().filter_map(|r| Some((r.speed_mps, r.duty_factor?))).map(|p| Circle::new(p, 4, BLUE.mix(0.5).filled())))?
        .label("one run (after convergence)")
        .legend(|(x, y)| Circle::new((x + 9, y), 4, BLUE.filled()));
    legend_box(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    root.present()?;
    let mut written = vec![convergence_path.clone(), duty_path.clone()];
    written.extend(success_figure(dir, entries, &title)?);
    Ok(written)
}

/// Success rate against the amplitude of rough ground, one line per speed, when the sweep
/// walked on flat ground (amplitude 0) and on rough grounds of more than one amplitude.
fn success_figure(dir: &Path, entries: &[SweepEntry], title: &str) -> Result<Option<std::path::PathBuf>, PlotError> {
    let amplitude = |entry: &SweepEntry| -> Option<f64> {
        let terrain: physics_agent::Terrain = entry.terrain().parse().ok()?;
        match terrain.features() {
            [] => Some(0.0),
            [physics_agent::terrain::Feature::Rough { amplitude, .. }] => Some(*amplitude),
            _ => None,
        }
    };
    let points: Vec<(f64, f64, f64)> =
        entries.iter().filter_map(|e| Some((e.speed_mps?, amplitude(e)? * 100.0, e.success_fraction * 100.0))).collect();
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
