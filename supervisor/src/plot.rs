//! PNG figures with plotters. Text uses a bundled font (DejaVu Sans) through ab_glyph, so
//! nothing depends on the fonts installed on the machine.

use std::sync::Once;

use leg_agent::workspace::StrideRectangle;
use plotters::prelude::*;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The error of the bitmap backend every figure is drawn on (plotters does not name it).
type BitMapError = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

/// Why a figure could not be drawn: plotters' error, from the drawing area or from its
/// bitmap backend (which also reports the io error of writing the PNG).
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct PlotError(#[from] DrawingAreaErrorKind<BitMapError>);

pub type PlotResult = Result<(), PlotError>;

/// A chart's legend: a framed, lightly opaque box at `position`, labels at `font_size`.
pub(crate) fn legend_box<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> PlotResult
where
    PlotError: From<DrawingAreaErrorKind<DB::ErrorType>>,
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

pub(crate) fn draw_rectangle<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
    rectangle: &StrideRectangle,
    colour: RGBColor,
    label: String,
) -> PlotResult
where
    PlotError: From<DrawingAreaErrorKind<DB::ErrorType>>,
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
