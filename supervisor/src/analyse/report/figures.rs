//! The report's figures, one function per PNG: what the paper shows in its Figs 15-18 and
//! what it does not (the gait diagram, stability, phase locking, foot paths), from a
//! recording's [`Series`].

use std::path::Path;

use leg_agent::workspace::planned_rectangle;
use plotters::coord::Shift;
use plotters::prelude::*;
use schemas::{LegId, LegPhase, RobotDescription};

use crate::analyse::report::series::Series;
use crate::analyse::report::windows::Window;
use crate::plot::{PlotError, PlotResult, draw_rectangle, legend_box, register_font};

/// Width and height of every figure (px): readable at 100 % with 16-24 px text.
const SIZE: (u32, u32) = (1600, 900);
const TITLE: u32 = 26;
const LABEL: u32 = 17;

/// Legs top to bottom in the usual order.
const LEG_ORDER: [LegId; 6] = [LegId::L1, LegId::L2, LegId::L3, LegId::R1, LegId::R2, LegId::R3];
const LEG_COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
const JOINT_COLOURS: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(255, 127, 14), RGBColor(44, 160, 44)];
const JOINT_NAMES: [&str; 3] = ["body-coxa (yaw)", "coxa-femur (pitch)", "femur-tibia (pitch)"];
const DOWN: RGBColor = RGBColor(230, 60, 60);
/// The gait diagram's right margin, where its legend stands (px; its longest label fits).
const GAIT_LEGEND_WIDTH: u32 = 340;
/// Where a leg stepped steadily again after a fault.
const STEADY: RGBColor = RGBColor(20, 160, 60);
/// Lines of series with steps (velocities, margins) are drawn 1 px wide: plotters joins wider
/// strokes with mitres, which spike far out of the chart at sharp turns.
const STEP_LINE: u32 = 1;

fn phase_colour(phase: LegPhase) -> Option<RGBColor> {
    match phase {
        LegPhase::Stance => Some(RGBColor(40, 40, 40)),
        LegPhase::LiftOff => Some(RGBColor(120, 170, 230)),
        LegPhase::Swing => None,
        LegPhase::TouchDown => Some(RGBColor(170, 120, 220)),
        LegPhase::Search => Some(RGBColor(240, 160, 30)),
        LegPhase::Unknown => None,
    }
}

fn canvas(path: &Path) -> Result<DrawingArea<BitMapBackend<'_>, Shift>, PlotError> {
    register_font();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    Ok(root)
}

/// What the gait diagram marks beside the phases: the convergence time, where each leg
/// stepped steadily again after a fault (absolute times), and a fall.
#[derive(Debug, Clone, Copy)]
pub struct GaitMarks<'a> {
    pub convergence: Option<f64>,
    pub steady_again: &'a [(LegId, f64)],
    pub fell_at: Option<f64>,
}

/// Stance/swing bars per leg over the whole run (stance dark, the buffers B1/B2 light, swing
/// blank), faults shaded red, `marks` drawn, the legend beside.
pub fn gait_diagram(path: &Path, series: &Series, marks: GaitMarks<'_>, title: &str) -> PlotResult {
    let root = canvas(path)?;
    let end = series.duration().max(1e-3);
    let legend = gait_chart(&root, series, (0.0, end), marks, &format!("Gait diagram: {title}"), TITLE)?;
    legend_beside(&root, legend.0, &legend.1)?;
    root.present()?;
    Ok(())
}

/// Height of one window's panel in [`gait_windows`] (px).
const WINDOW_PANEL_HEIGHT: u32 = 330;

/// The gait diagram at full resolution in each of `windows`, one panel under the other, the
/// legend beside the first.
pub fn gait_windows(path: &Path, series: &Series, windows: &[Window], marks: GaitMarks<'_>, title: &str) -> PlotResult {
    register_font();
    let height = 60 + WINDOW_PANEL_HEIGHT * windows.len() as u32;
    let root = BitMapBackend::new(path, (SIZE.0, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(&format!("Gait diagram, windows at full resolution: {title}"), ("sans-serif", TITLE))?;
    let panels = root.split_evenly((windows.len(), 1));
    for (i, (panel, window)) in panels.iter().zip(windows).enumerate() {
        let caption = format!("{}: {:.1} to {:.1} s", window.name, window.from, window.to);
        let legend = gait_chart(panel, series, (window.from, window.to), marks, &caption, 20)?;
        if i == 0 {
            legend_beside(panel, legend.0, &legend.1)?;
        }
    }
    root.present()?;
    Ok(())
}

/// Where a legend goes (px) and its entries.
type LegendAt = ((i32, i32), Vec<(String, Mark)>);

/// One gait chart of `span` (s) on `area`, with its legend's place and entries (the legend
/// stands in a right margin of its own, so the time axis ends where the span does).
fn gait_chart(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    series: &Series,
    (from, to): (f64, f64),
    marks: GaitMarks<'_>,
    caption: &str,
    caption_size: u32,
) -> Result<LegendAt, PlotError> {
    // Row r (L1 first) is centred on y = 5 - r.
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", caption_size))
        .margin(20)
        .margin_right(GAIT_LEGEND_WIDTH)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(from..to, -0.5..5.5)?;
    // Whole seconds on an overview, tenths on a window.
    let decimals = if to - from > 60.0 { 0 } else { 1 };
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .x_label_formatter(&|x: &f64| format!("{x:.decimals$}"))
        .y_labels(6)
        .y_label_formatter(&|y: &f64| {
            let row = 5.0 - y.round();
            if (0.0..6.0).contains(&row) { LEG_ORDER[row as usize].to_string() } else { String::new() }
        })
        .disable_y_mesh()
        .light_line_style(WHITE)
        .label_style(("sans-serif", LABEL))
        .draw()?;
    let within = |a: f64, b: f64| (a.max(from), b.min(to));
    for (row, leg) in LEG_ORDER.iter().enumerate() {
        let centre = 5.0 - row as f64;
        let (bottom, top) = (centre - 0.35, centre + 0.35);
        for run in series.phase_runs_within(*leg, from, to) {
            if let Some(colour) = phase_colour(run.phase) {
                chart.draw_series(std::iter::once(Rectangle::new([(run.from, bottom), (run.to, top)], colour.filled())))?;
            }
        }
        for &(down, back) in series.leg_down[leg.index()].iter().filter(|(down, back)| *back > from && *down < to) {
            let (down, back) = within(down, back);
            chart.draw_series(std::iter::once(Rectangle::new([(down, bottom - 0.1), (back, top + 0.1)], DOWN.mix(0.45).filled())))?;
        }
    }
    for &(down, back) in series.body_down.iter().filter(|(down, back)| *back > from && *down < to) {
        let (down, back) = within(down, back);
        chart.draw_series(std::iter::once(Rectangle::new([(down, -0.5), (back, 5.5)], DOWN.mix(0.15).filled())))?;
    }
    let row_of = |leg: LegId| 5.0 - LEG_ORDER.iter().position(|&l| l == leg).unwrap_or(0) as f64;
    let mut legend = Vec::new();
    if !marks.steady_again.is_empty() {
        let shown = marks.steady_again.iter().filter(|(_, t)| (from..=to).contains(t));
        chart.draw_series(shown.map(|&(leg, t)| Cross::new((t, row_of(leg)), 9, STEADY.stroke_width(4))))?;
        legend.push(("steady again after a fault".to_string(), Mark::Cross(STEADY.stroke_width(3))));
    }
    // One entry per kind of bar.
    let bar = |phase| Mark::Bar(phase_colour(phase).expect("drawn phases have a colour").filled());
    legend.extend([
        ("stance".to_string(), bar(LegPhase::Stance)),
        ("lift-off buffer B1".to_string(), bar(LegPhase::LiftOff)),
        ("touch-down buffer B2".to_string(), bar(LegPhase::TouchDown)),
        ("search (no ground at AEP)".to_string(), bar(LegPhase::Search)),
        ("agent down (killed, hung, restarting)".to_string(), Mark::Bar(DOWN.mix(0.45).filled())),
    ]);
    if let Some(t) = marks.convergence {
        if (from..=to).contains(&t) {
            chart.draw_series(DashedLineSeries::new([(t, -0.5), (t, 5.5)], 8, 5, BLUE.stroke_width(3)))?;
        }
        legend.push((format!("converged at {t:.2} s"), Mark::Line(BLUE.stroke_width(3))));
    }
    if let Some(t) = marks.fell_at {
        if (from..=to).contains(&t) {
            chart.draw_series(LineSeries::new([(t, -0.5), (t, 5.5)], BLACK.stroke_width(4)))?;
        }
        legend.push((format!("FELL at {t:.2} s"), Mark::Line(BLACK.stroke_width(4))));
    }
    let (data_x, data_y) = chart.plotting_area().get_pixel_range();
    // The legend's place on `area`'s own coordinates.
    let (area_x, area_y) = area.get_base_pixel();
    Ok(((data_x.end + 15 - area_x, data_y.start - area_y), legend))
}

/// What stands beside a legend entry's label.
#[derive(Debug, Clone, Copy)]
enum Mark {
    Bar(ShapeStyle),
    Cross(ShapeStyle),
    Line(ShapeStyle),
}

/// A framed legend drawn on the canvas itself, its top-left corner at `at` (px): beside the
/// data rather than over it (plotters' series labels are drawn inside the plotting area).
fn legend_beside(root: &DrawingArea<BitMapBackend<'_>, Shift>, at: (i32, i32), entries: &[(String, Mark)]) -> PlotResult {
    const ROW: i32 = 24;
    let (x, top) = (at.0, at.1);
    let bottom = top + ROW * entries.len() as i32 + 12;
    root.draw(&Rectangle::new([(x, top), (x + GAIT_LEGEND_WIDTH as i32 - 35, bottom)], BLACK.stroke_width(1)))?;
    for (i, (label, mark)) in entries.iter().enumerate() {
        let (mark_x, y) = (x + 10, top + 18 + ROW * i as i32);
        match *mark {
            Mark::Bar(style) => root.draw(&Rectangle::new([(mark_x, y - 6), (mark_x + 16, y + 6)], style))?,
            Mark::Cross(style) => root.draw(&Cross::new((mark_x + 8, y), 6, style))?,
            Mark::Line(style) => root.draw(&PathElement::new([(mark_x, y), (mark_x + 16, y)], style))?,
        }
        root.draw(&Text::new(label.as_str(), (mark_x + 26, y - 8), ("sans-serif", 15)))?;
    }
    Ok(())
}

/// Joint angles (top) and velocities (bottom) of the front, middle and rear leg of the left
/// side: the paper's Figs 15-17.
pub fn joints(path: &Path, series: &Series, title: &str) -> PlotResult {
    let root = canvas(path)?;
    let root = root.titled(&format!("Joints of the left legs: {title}"), ("sans-serif", TITLE))?;
    let cells = root.split_evenly((2, 3));
    let end = series.duration().max(1e-3);
    for (column, leg) in [LegId::L1, LegId::L2, LegId::L3].into_iter().enumerate() {
        for (row, (what, unit, data)) in
            [("angle", "deg", &series.joint_angle), ("velocity", "deg/s", &series.joint_velocity)].into_iter().enumerate()
        {
            let values = &data[leg.index()];
            let (lo, hi) = bounds(values.iter().flatten().map(|v| v.to_degrees()));
            let mut chart = ChartBuilder::on(&cells[row * 3 + column])
                .caption(format!("{leg} ({}) joint {what}", leg_segment(leg)), ("sans-serif", 19))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..end, lo..hi)?;
            chart
                .configure_mesh()
                .light_line_style(RGBColor(238, 238, 238))
                .x_desc("time (s)")
                .y_desc(format!("{what} ({unit})"))
                .label_style(("sans-serif", 14))
                .draw()?;
            for (joint, colour) in JOINT_COLOURS.iter().enumerate() {
                let points = series.time.iter().zip(values).map(|(&t, v)| (t, v[joint].to_degrees()));
                chart
                    .draw_series(LineSeries::new(points, colour.stroke_width(2)))?
                    .label(JOINT_NAMES[joint])
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2)));
            }
            if row == 0 && column == 0 {
                legend_box(&mut chart, SeriesLabelPosition::MiddleMiddle, 15)?;
            }
        }
    }
    root.present()?;
    Ok(())
}

fn leg_segment(leg: LegId) -> &'static str {
    match leg.segment() {
        schemas::Segment::Front => "front",
        schemas::Segment::Middle => "middle",
        schemas::Segment::Rear => "rear",
    }
}

/// Body forward velocity against the command (the paper's Fig 18) and body height.
pub fn body_motion(path: &Path, series: &Series, standing_height: f64, title: &str) -> PlotResult {
    let root = canvas(path)?;
    let root = root.titled(&format!("Body motion: {title}"), ("sans-serif", TITLE))?;
    let (upper, lower) = root.split_vertically(SIZE.1 * 55 / 100);
    let end = series.duration().max(1e-3);

    let commanded = series.commanded_speed.iter().flatten().copied();
    let (lo, hi) = bounds(series.forward_speed.iter().copied().chain(commanded));
    let mut chart = ChartBuilder::on(&upper).margin(15).x_label_area_size(40).y_label_area_size(90).build_cartesian_2d(0.0..end, lo..hi)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .x_desc("time (s)")
        .y_desc("forward velocity (m/s)")
        .label_style(("sans-serif", LABEL))
        .draw()?;
    chart
        .draw_series(LineSeries::new(series.time.iter().copied().zip(series.forward_speed.iter().copied()), BLUE.stroke_width(STEP_LINE)))?
        .label("body velocity along its heading (physics)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLUE.stroke_width(2)));
    let command: Vec<(f64, f64)> = series.time.iter().zip(&series.commanded_speed).filter_map(|(&t, c)| c.map(|c| (t, c))).collect();
    chart
        .draw_series(LineSeries::new(command, RED.stroke_width(STEP_LINE)))?
        .label("commanded by the body agent (after its governor)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED.stroke_width(3)));
    legend_box(&mut chart, SeriesLabelPosition::LowerRight, 15)?;

    let (lo, hi) = bounds(series.height.iter().copied().chain([standing_height]));
    let mut chart = ChartBuilder::on(&lower).margin(15).x_label_area_size(45).y_label_area_size(90).build_cartesian_2d(0.0..end, lo..hi)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .y_label_formatter(&|z: &f64| format!("{z:.4}"))
        .x_desc("time (s)")
        .y_desc("body height (m)")
        .label_style(("sans-serif", LABEL))
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            series.time.iter().copied().zip(series.height.iter().copied()),
            RGBColor(0, 140, 0).stroke_width(STEP_LINE),
        ))?
        .label("body origin above the ground")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RGBColor(0, 140, 0).stroke_width(2)));
    chart
        .draw_series(DashedLineSeries::new([(0.0, standing_height), (end, standing_height)], 8, 5, BLACK.stroke_width(1)))?
        .label(format!("standing height {standing_height:.3} m"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK.stroke_width(1)));
    legend_box(&mut chart, SeriesLabelPosition::LowerRight, 15)?;
    root.present()?;
    Ok(())
}

/// Both stability figures over time: the margin of the centre of mass in the polygon of the
/// legs in stance by their published phase (planned) and of the loaded feet (measured), and
/// of the centre of pressure in the loaded feet's polygon. Ticks without a polygon of three
/// feet are marked below the axis, not drawn as a distance.
pub fn stability(path: &Path, series: &Series, title: &str) -> PlotResult {
    let root = canvas(path)?;
    let end = series.duration().max(1e-3);
    type Pick = fn(&crate::analyse::metrics::TickStability) -> Option<f64>;
    let figures: [(&str, RGBColor, Pick); 3] = [
        ("planned: centre of mass in the stance legs' polygon (published phases)", BLUE, |s| s.planned),
        ("measured: centre of mass in the loaded feet's polygon", RGBColor(0, 150, 0), |s| s.measured),
        ("measured: centre of pressure in the loaded feet's polygon", RGBColor(230, 130, 0), |s| s.centre_of_pressure),
    ];
    let all = series.stability.iter().flat_map(|s| [s.planned, s.measured, s.centre_of_pressure]).flatten().map(|m| m * 100.0);
    let (lo, hi) = bounds(all.chain([0.0]));
    let floor = lo - (hi - lo) * 0.12;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Static stability margin: {title}"), ("sans-serif", TITLE))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..end, floor..hi)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .x_desc("time (s)")
        .y_desc("margin (cm, > 0 inside the polygon)")
        .label_style(("sans-serif", LABEL))
        .draw()?;
    chart.draw_series(std::iter::once(PathElement::new([(0.0, 0.0), (end, 0.0)], BLACK.stroke_width(1))))?;
    for (index, (label, colour, pick)) in figures.into_iter().enumerate() {
        // Break the line where there is no polygon.
        let mut segment: Vec<(f64, f64)> = Vec::new();
        let mut segments = Vec::new();
        let mut missing = Vec::new();
        for (&t, s) in series.time.iter().zip(&series.stability) {
            match pick(s) {
                Some(m) => segment.push((t, m * 100.0)),
                None => {
                    missing.push(t);
                    if !segment.is_empty() {
                        segments.push(std::mem::take(&mut segment));
                    }
                }
            }
        }
        segments.push(segment);
        for (k, points) in segments.into_iter().enumerate() {
            let drawn = chart.draw_series(LineSeries::new(points, colour.stroke_width(STEP_LINE)))?;
            if k == 0 {
                drawn.label(label).legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2)));
            }
        }
        let row = floor + (hi - lo) * 0.03 * (index as f64 + 1.0);
        chart.draw_series(missing.iter().map(|&t| Circle::new((t, row), 2, colour.filled())))?;
    }
    chart
        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
        .label("dots at the bottom: ticks with fewer than three feet (no polygon)")
        .legend(|(x, y)| Circle::new((x + 8, y), 3, BLACK.filled()));
    legend_box(&mut chart, SeriesLabelPosition::LowerRight, 15)?;
    root.present()?;
    Ok(())
}

/// Each leg's lift-offs as phases of L1's step cycle over time: from scattered phases at
/// the random start to the locked pattern, with the convergence time marked.
pub fn relative_phases(
    path: &Path,
    phases: &[(LegId, Vec<(f64, f64)>)],
    end: f64,
    convergence: Option<f64>,
    down: &[(String, (f64, f64))],
    title: &str,
) -> PlotResult {
    let root = canvas(path)?;
    let end = end.max(1e-3);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Relative leg phases (lift-off in L1's cycle): {title}"), ("sans-serif", TITLE))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..end, 0.0..1.0)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .x_desc("time (s)")
        .y_desc("phase in L1's cycle (0..1)")
        .label_style(("sans-serif", LABEL))
        .draw()?;
    for (_, (from, to)) in down {
        chart.draw_series(std::iter::once(Rectangle::new([(*from, 0.0), (*to, 1.0)], DOWN.mix(0.3).filled())))?;
    }
    // Locked legs share a phase: each leg's marker is smaller than the one before, so
    // coinciding markers show as rings.
    for (leg, points) in phases {
        let order = LEG_ORDER.iter().position(|l| l == leg).unwrap_or(0);
        let (colour, radius) = (LEG_COLOURS[order], 13 - order as i32 * 2);
        chart.draw_series(LineSeries::new(points.iter().copied(), colour.mix(0.5).stroke_width(1)))?;
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, radius, colour.filled())))?
            .label(leg.to_string())
            .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.filled()));
    }
    if let Some(t) = convergence {
        chart
            .draw_series(DashedLineSeries::new([(t, 0.0), (t, 1.0)], 8, 5, BLACK.stroke_width(3)))?
            .label(format!("converged at {t:.2} s"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK.stroke_width(3)));
    }
    legend_box(&mut chart, SeriesLabelPosition::UpperRight, 15)?;
    root.present()?;
    Ok(())
}

/// Each leg's foot path in the body frame, side view (x forward, z up), coloured by phase,
/// over the planned stride rectangle, with the nominal PEP and AEP and the swing apex.
pub fn foot_trajectories(path: &Path, series: &Series, robot: &RobotDescription, title: &str) -> PlotResult {
    let root = canvas(path)?;
    let root = root.titled(&format!("Foot paths in the body frame (side view): {title}"), ("sans-serif", TITLE))?;
    let cells = root.split_evenly((2, 3));
    let half = robot.gait.stride / 2.0;
    for (cell, leg) in cells.iter().zip(LEG_ORDER) {
        let rectangle = planned_rectangle(robot, leg);
        let feet = &series.foot[leg.index()];
        let (x_lo, x_hi) = bounds(feet.iter().map(|f| f[0]).chain([rectangle.x_min, rectangle.x_max]));
        let (z_lo, z_hi) = bounds(feet.iter().map(|f| f[2]).chain([rectangle.z_min, rectangle.z_max]));
        let mut chart = ChartBuilder::on(cell)
            .caption(format!("{leg}"), ("sans-serif", 19))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x_lo..x_hi, z_lo..z_hi)?;
        chart
            .configure_mesh()
            .light_line_style(RGBColor(238, 238, 238))
            .x_desc("body x (m)")
            .y_desc("body z (m)")
            .label_style(("sans-serif", 13))
            .draw()?;
        draw_rectangle(&mut chart, &rectangle, RED, "planned rectangle (S_max + rule-1 shift)".into())?;
        let [nominal_x, _, ground] = robot.nominal_foot(leg);
        for (x, name) in [(nominal_x - half, "PEP"), (nominal_x + half, "AEP")] {
            chart.draw_series(DashedLineSeries::new([(x, z_lo), (x, z_hi)], 6, 4, BLACK.stroke_width(1)))?;
            chart.draw_series(std::iter::once(Text::new(name, (x, z_hi), ("sans-serif", 13))))?;
        }
        let apex = ground + robot.gait.lift;
        chart.draw_series(DashedLineSeries::new([(x_lo, apex), (x_hi, apex)], 6, 4, RGBColor(120, 120, 120).stroke_width(1)))?;
        for phase in [LegPhase::Stance, LegPhase::LiftOff, LegPhase::Swing, LegPhase::TouchDown, LegPhase::Search] {
            let colour = phase_colour(phase).unwrap_or(RGBColor(44, 160, 44));
            let points: Vec<(f64, f64)> =
                feet.iter().zip(&series.phase[leg.index()]).filter(|(_, p)| **p == phase).map(|(f, _)| (f[0], f[2])).collect();
            if points.is_empty() {
                continue;
            }
            chart
                .draw_series(points.into_iter().map(|p| Circle::new(p, 1, colour.filled())))?
                .label(phase.as_str())
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, colour.filled()));
        }
        if leg == LegId::L1 {
            legend_box(&mut chart, SeriesLabelPosition::UpperLeft, 15)?;
        }
    }
    root.present()?;
    Ok(())
}

/// A range around the values with 5 % room, never empty.
fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let room = ((hi - lo) * 0.05).max(1e-6);
    (lo - room, hi + room)
}
