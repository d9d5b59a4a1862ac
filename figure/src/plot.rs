//! Figures: a heat map with contour lines (the paper's Fig. 5 style) and
//! stacked panels of lines or points (time series, scatter). Every figure of
//! the project is drawn through these two calls so that they share one look.

pub use crate::error::PlotError;
use crate::error::draw_error;
use crate::font::{self, FAMILY};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

/// The chart of a figure: f64 on both axes, drawn to a PNG.
type Chart<'a> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// What drawing on a [`Chart`] fails with.
type DrawResult<'a> =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>>;

/// A line of constant value drawn over a heat map.
#[derive(Debug, Clone)]
pub struct Contour {
    pub level: f64,
    pub label: String,
}

/// Values on a regular grid: `values[iy * xs.len() + ix]` at (xs[ix], ys[iy]).
#[derive(Debug, Clone)]
pub struct HeatMap<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub value_label: &'a str,
    pub xs: &'a [f64],
    pub ys: &'a [f64],
    pub values: &'a [f64],
    pub contours: &'a [Contour],
}

/// Viridis anchors (perceptually uniform, readable in grey and by most colour-blind readers).
const VIRIDIS: [(u8, u8, u8); 6] = [
    (68, 1, 84),
    (65, 68, 135),
    (42, 120, 142),
    (34, 168, 132),
    (122, 209, 81),
    (253, 231, 37),
];

/// The colour of h in [0, 1] on the viridis scale.
pub fn viridis(h: f64) -> RGBColor {
    let h = if h.is_finite() {
        h.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = h * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Segments of the `level` contour of a grid, by marching squares with linear
/// interpolation along the cell edges.
pub fn contour_segments(
    xs: &[f64],
    ys: &[f64],
    values: &[f64],
    level: f64,
) -> Vec<[(f64, f64); 2]> {
    let nx = xs.len();
    let at = |ix: usize, iy: usize| values[iy * nx + ix] - level;
    let mut segments = Vec::new();
    for iy in 0..ys.len().saturating_sub(1) {
        for ix in 0..nx.saturating_sub(1) {
            // Corners counter-clockwise from the lower left.
            let corners = [
                (xs[ix], ys[iy], at(ix, iy)),
                (xs[ix + 1], ys[iy], at(ix + 1, iy)),
                (xs[ix + 1], ys[iy + 1], at(ix + 1, iy + 1)),
                (xs[ix], ys[iy + 1], at(ix, iy + 1)),
            ];
            if corners.iter().any(|c| !c.2.is_finite()) {
                continue;
            }
            let mut crossings = Vec::with_capacity(4);
            for e in 0..4 {
                let (a, b) = (corners[e], corners[(e + 1) % 4]);
                if (a.2 < 0.0) != (b.2 < 0.0) {
                    let f = a.2 / (a.2 - b.2);
                    crossings.push((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
                }
            }
            match crossings.len() {
                2 => segments.push([crossings[0], crossings[1]]),
                4 => {
                    // Saddle: the cell's mean decides which corners connect.
                    let centre = corners.iter().map(|c| c.2).sum::<f64>() / 4.0;
                    if (centre < 0.0) == (corners[0].2 < 0.0) {
                        segments.push([crossings[0], crossings[1]]);
                        segments.push([crossings[2], crossings[3]]);
                    } else {
                        segments.push([crossings[0], crossings[3]]);
                        segments.push([crossings[1], crossings[2]]);
                    }
                }
                _ => {}
            }
        }
    }
    segments
}

/// Half the spacing around each grid value: the cell edges of a heat map.
fn cell_edges(v: &[f64]) -> Vec<f64> {
    let half = |i: usize| 0.5 * (v[i + 1] - v[i]);
    let mut edges = Vec::with_capacity(v.len() + 1);
    let first = if v.len() > 1 { half(0) } else { 0.5 };
    edges.push(v[0] - first);
    edges.extend((0..v.len() - 1).map(|i| v[i] + half(i)));
    let last = if v.len() > 1 { half(v.len() - 2) } else { 0.5 };
    edges.push(v[v.len() - 1] + last);
    edges
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let widened = if lo == hi {
        (lo - 1.0, hi + 1.0)
    } else {
        (lo, hi)
    };
    (lo <= hi).then_some(widened)
}

/// Draws a heat map with its colour bar and contour lines to a PNG.
pub fn heat_map(path: &Path, map: &HeatMap) -> Result<(), PlotError> {
    font::register()?;
    let empty = |what| PlotError::Empty {
        path: path.display().to_string(),
        what,
    };
    if map.xs.is_empty() || map.ys.is_empty() || map.values.len() != map.xs.len() * map.ys.len() {
        return Err(empty("grid and values do not match"));
    }
    let (v_min, v_max) =
        finite_range(map.values.iter().copied()).ok_or_else(|| empty("no finite value"))?;
    let err = draw_error(path);
    let root = BitMapBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (main, bar) = root.split_horizontally(760);
    let (x_edges, y_edges) = (cell_edges(map.xs), cell_edges(map.ys));
    let x_span = x_edges[0]..x_edges[x_edges.len() - 1];
    let y_span = y_edges[0]..y_edges[y_edges.len() - 1];
    let mut chart = ChartBuilder::on(&main)
        .caption(map.title, (FAMILY, 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(x_span, y_span)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(map.x_label)
        .y_desc(map.y_label)
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .draw()
        .map_err(|e| err(&e))?;
    let nx = map.xs.len();
    let cells = (0..map.ys.len()).flat_map(|iy| (0..nx).map(move |ix| (ix, iy)));
    chart
        .draw_series(cells.map(|(ix, iy)| {
            let v = map.values[iy * nx + ix];
            let colour = if v.is_finite() {
                viridis((v - v_min) / (v_max - v_min))
            } else {
                RGBColor(200, 200, 200)
            };
            Rectangle::new(
                [
                    (x_edges[ix], y_edges[iy]),
                    (x_edges[ix + 1], y_edges[iy + 1]),
                ],
                colour.filled(),
            )
        }))
        .map_err(|e| err(&e))?;
    draw_contours(&mut chart, map).map_err(|e| err(&e))?;
    colour_bar(&bar, map, v_min, v_max).map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The contour lines over a heat map, with their legend if any was drawn.
fn draw_contours<'a>(chart: &mut Chart<'a>, map: &HeatMap) -> DrawResult<'a> {
    let mut labelled = false;
    for contour in map.contours {
        let segments = contour_segments(map.xs, map.ys, map.values, contour.level);
        if segments.is_empty() {
            continue;
        }
        let style = ShapeStyle::from(&RED).stroke_width(3);
        chart
            .draw_series(
                segments
                    .into_iter()
                    .map(|s| PathElement::new(vec![s[0], s[1]], style)),
            )?
            .label(contour.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        labelled = true;
    }
    if labelled {
        chart
            .configure_series_labels()
            .label_font((FAMILY, 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}

/// The value scale beside a heat map, with the contour levels marked.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    map: &HeatMap,
    v_min: f64,
    v_max: f64,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut bar = ChartBuilder::on(area)
        .margin_top(48)
        .margin_bottom(60)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, v_min..v_max)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(map.value_label)
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 15))
        .draw()?;
    let steps = 100;
    bar.draw_series((0..steps).map(|i| {
        let (a, b) = (i as f64 / steps as f64, (i + 1) as f64 / steps as f64);
        let (lo, hi) = (v_min + a * (v_max - v_min), v_min + b * (v_max - v_min));
        Rectangle::new([(0.0, lo), (1.0, hi)], viridis(a).filled())
    }))?;
    for contour in map.contours {
        if (v_min..=v_max).contains(&contour.level) {
            let style = ShapeStyle::from(&RED).stroke_width(3);
            bar.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, contour.level), (1.0, contour.level)],
                style,
            )))?;
        }
    }
    Ok(())
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    Line,
    Dashed,
    Points,
}

/// One curve or point cloud of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub colour: RGBColor,
    pub style: Style,
}

/// One chart of a stacked figure.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Fixed y range; otherwise the data's finite range.
    pub y_range: Option<(f64, f64)>,
    /// Horizontal reference lines (e.g. the force threshold) with labels.
    pub reference_lines: Vec<(f64, String)>,
}

impl Panel {
    /// An empty panel with its title and axis labels.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }

    /// The same panel with a horizontal line at a force threshold, labelled in N.
    pub fn with_threshold_n(mut self, threshold_n: f64) -> Self {
        self.reference_lines
            .push((threshold_n, format!("{threshold_n:.0} N")));
        self
    }
}

/// Colours for the series of a panel, in order.
pub const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// Draws panels stacked vertically to a PNG, each `panel_height` pixels high.
pub fn panels(
    path: &Path,
    panels: &[Panel],
    width: u32,
    panel_height: u32,
) -> Result<(), PlotError> {
    font::register()?;
    let empty = |what| PlotError::Empty {
        path: path.display().to_string(),
        what,
    };
    if panels.is_empty() {
        return Err(empty("no panel"));
    }
    let err = draw_error(path);
    let height = panel_height * panels.len() as u32;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (panel, area) in panels.iter().zip(&areas) {
        let points = || panel.series.iter().flat_map(|s| s.points.iter());
        let (x0, x1) =
            finite_range(points().map(|p| p.0)).ok_or_else(|| empty("a panel has no point"))?;
        let data_y = finite_range(
            points()
                .map(|p| p.1)
                .chain(panel.reference_lines.iter().map(|r| r.0)),
        )
        .ok_or_else(|| empty("a panel has no finite value"))?;
        let (y0, y1) = panel.y_range.unwrap_or_else(|| {
            let pad = 0.05 * (data_y.1 - data_y.0);
            (data_y.0 - pad, data_y.1 + pad)
        });
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title.as_str(), (FAMILY, 19))
            .margin(10)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(&e))?;
        draw_lines(&mut chart, panel, (x0, x1), (y0, y1)).map_err(|e| err(&e))?;
        chart
            .configure_series_labels()
            .label_font((FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// A panel's reference lines and series, with their legend entries.
fn draw_lines<'a>(
    chart: &mut Chart<'a>,
    panel: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> DrawResult<'a> {
    // Values outside the chart (a diverging run) are clipped to its edge
    // rather than dropped, so the blow-up stays visible.
    let clip = |&(x, y): &(f64, f64)| y.is_finite().then_some((x, y.clamp(y0, y1)));
    for (level, label) in &panel.reference_lines {
        let style = ShapeStyle::from(&BLACK.mix(0.6)).stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, *level), (x1, *level)],
                6,
                4,
                style,
            ))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    for s in &panel.series {
        let colour = s.colour;
        let line = ShapeStyle::from(&colour).stroke_width(2);
        let clipped: Vec<(f64, f64)> = s.points.iter().filter_map(clip).collect();
        let anno = match s.style {
            Style::Line => chart.draw_series(LineSeries::new(clipped, line)),
            Style::Dashed => chart.draw_series(DashedLineSeries::new(clipped, 8, 5, line)),
            Style::Points => chart.draw_series(
                clipped
                    .into_iter()
                    .map(move |p| Circle::new(p, 3, colour.filled())),
            ),
        }?;
        anno.label(s.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], line));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contour_of_a_plane_is_a_straight_line_at_the_level() {
        let xs = [0.0, 1.0, 2.0, 3.0];
        let ys = [0.0, 1.0, 2.0];
        // v = 10 x: the level 15 crosses at x = 1.5 on every row.
        let values: Vec<f64> = ys
            .iter()
            .flat_map(|_| xs.iter().map(|x| 10.0 * x))
            .collect();
        let segments = contour_segments(&xs, &ys, &values, 15.0);
        assert_eq!(segments.len(), 2);
        for s in segments {
            for (x, _) in s {
                assert!((x - 1.5).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }

    #[test]
    fn draws_both_kinds_of_figure() {
        let dir = std::env::temp_dir().join(format!("plant-sim-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let xs = [0.25, 0.5, 0.75];
        let ys = [0.1, 0.2];
        let values = [1000.0, 2000.0, 3500.0, 1500.0, 2500.0, 4000.0];
        let contours = [Contour {
            level: 3000.0,
            label: "3000 N".into(),
        }];
        let map = HeatMap {
            title: "t",
            x_label: "x",
            y_label: "y",
            value_label: "v",
            xs: &xs,
            ys: &ys,
            values: &values,
            contours: &contours,
        };
        heat_map(&dir.join("map.png"), &map).unwrap();
        let panel = Panel {
            title: "p".into(),
            series: vec![Series {
                label: "s".into(),
                points: vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)],
                colour: PALETTE[0],
                style: Style::Line,
            }],
            reference_lines: vec![(2.0, "ref".into())],
            ..Panel::default()
        };
        panels(&dir.join("lines.png"), &[panel.clone(), panel], 600, 300).unwrap();
        for name in ["map.png", "lines.png"] {
            let bytes = std::fs::read(dir.join(name)).unwrap();
            assert_eq!(&bytes[1..4], b"PNG");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
