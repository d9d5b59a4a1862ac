//! The percentile-distribution figure: latency against percentile, both on
//! log scales (the HdrHistogram convention: x = 1 / (1 − percentile)), one
//! line per stage, drawn with the project's bundled font.

use figure::PlotError;
use figure::error::draw_error;
use figure::font::{self, FAMILY};
use plotters::prelude::*;
use std::path::Path;

/// One line of the figure: a label and (percentile in [0, 1), value µs) pairs.
pub struct Line<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
}

const COLOURS: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

/// Writes the figure as a PNG.
pub fn percentile_plot(path: &Path, title: &str, lines: &[Line]) -> Result<(), PlotError> {
    font::register()?;
    let err = draw_error(path);
    let x_of = |q: f64| (1.0 / (1.0 - q)).log10();
    let values = lines.iter().flat_map(|l| l.points.iter().map(|p| p.1));
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !(lo.is_finite() && hi > 0.0) {
        return Err(PlotError::Empty {
            path: path.display().to_string(),
            what: "no latency recorded",
        });
    }
    let (y_lo, y_hi) = ((lo.max(0.1) / 1.5), hi * 1.5);
    let x_hi = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| x_of(p.0)))
        .fold(1.0f64, f64::max)
        .ceil()
        .clamp(2.0, 6.0);
    let root = BitMapBackend::new(path, (1200, 750)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_hi, (y_lo..y_hi).log_scale())
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("percentile")
        .y_desc("latency [µs]")
        .x_labels(x_hi as usize + 1)
        .x_label_formatter(&|x| {
            let q = 1.0 - 10f64.powf(-x);
            let digits = (x.round() as usize).saturating_sub(2);
            format!("{:.*} %", digits, q * 100.0)
        })
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .draw()
        .map_err(|e| err(&e))?;
    for (i, line) in lines.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(
                line.points.iter().map(|(q, v)| (x_of(*q), v.max(y_lo))),
                colour.stroke_width(2),
            ))
            .map_err(|e| err(&e))?
            .label(line.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FAMILY, 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
