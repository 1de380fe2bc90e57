//! SVG charts drawn with `plotters`: lines with 95% bands, bars with
//! interval whiskers, and lines on a logarithmic axis. Every chart is a
//! self-contained `<svg>` string (text is SVG `<text>`, rendered by the
//! viewer), used by the report and by `GET /api/experiments/{id}/plot.svg`.

use plotters::coord::ranged1d::AsRangedCoord;
use plotters::prelude::*;

/// The Okabe-Ito palette (distinguishable with colour-vision deficiency),
/// black first for "global".
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0xF0, 0xE4, 0x42),
    RGBColor(0x00, 0x00, 0x00),
];

/// The colour of series `k`.
pub fn colour(k: usize) -> RGBColor {
    PALETTE[k % (PALETTE.len() - 1)]
}

/// One line, optionally with a band `(x, lo, hi)`.
pub struct Line {
    pub name: String,
    pub colour: RGBColor,
    pub width: u32,
    pub points: Vec<(f64, f64)>,
    pub band: Vec<(f64, f64, f64)>,
}

impl Line {
    pub fn new(name: impl Into<String>, colour: RGBColor, points: Vec<(f64, f64)>) -> Line {
        Line {
            name: name.into(),
            colour,
            width: 2,
            points,
            band: Vec::new(),
        }
    }

    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Line {
        self.band = band;
        self
    }

    pub fn with_width(mut self, width: u32) -> Line {
        self.width = width;
        self
    }
}

/// What a chart is about.
pub struct Axes<'a> {
    pub title: &'a str,
    pub x: &'a str,
    pub y: &'a str,
}

const SIZE: (u32, u32) = (720, 400);

/// A chart that could not be drawn (the backend's message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("plot: {0}")]
pub struct PlotError(pub String);

fn err(e: impl std::fmt::Display) -> PlotError {
    PlotError(e.to_string())
}

type Chart<'a, 'b, X, Y> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<<X as AsRangedCoord>::CoordDescType, <Y as AsRangedCoord>::CoordDescType>,
>;

/// A white chart with the title and room for the axis labels.
fn frame<'a, 'b, X: AsRangedCoord, Y: AsRangedCoord>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    axes: &Axes,
    x: X,
    y: Y,
) -> Result<Chart<'a, 'b, X, Y>, PlotError> {
    root.fill(&WHITE).map_err(err)?;
    ChartBuilder::on(root)
        .caption(axes.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(err)
}

fn range(values: impl Iterator<Item = f64>, zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if zero {
        lo = lo.min(0.0);
    }
    if hi - lo < 1e-12 {
        hi = lo + 1.0;
    }
    let pad = 0.04 * (hi - lo);
    (if zero && lo >= 0.0 { lo } else { lo - pad }, hi + pad)
}

/// Lines (with their bands) against a linear x axis.
pub fn lines(axes: &Axes, lines: &[Line]) -> Result<String, PlotError> {
    let xs = lines.iter().flat_map(|l| l.points.iter().map(|p| p.0));
    let (x0, x1) = range(xs, false);
    let ys = lines.iter().flat_map(|l| {
        l.points
            .iter()
            .map(|p| p.1)
            .chain(l.band.iter().flat_map(|b| [b.1, b.2]))
    });
    let (y0, y1) = range(ys, true);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let mut chart = frame(&root, axes, x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(axes.x)
            .y_desc(axes.y)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for l in lines.iter().filter(|l| !l.band.is_empty()) {
            let mut outline: Vec<(f64, f64)> = l.band.iter().map(|b| (b.0, b.2)).collect();
            outline.extend(l.band.iter().rev().map(|b| (b.0, b.1)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    l.colour.mix(0.18).filled(),
                )))
                .map_err(err)?;
        }
        for l in lines {
            let style = l.colour.stroke_width(l.width);
            let c = l.colour;
            chart
                .draw_series(LineSeries::new(l.points.iter().copied(), style))
                .map_err(err)?
                .label(l.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
                });
        }
        if lines.len() > 1 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .draw()
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// One bar: a mean with its interval.
pub struct Bar {
    pub name: String,
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
}

/// Bars with interval whiskers.
pub fn bars(axes: &Axes, bars: &[Bar]) -> Result<String, PlotError> {
    let n = bars.len().max(1);
    let (_, y1) = range(bars.iter().flat_map(|b| [b.mean, b.hi]), true);
    let y0 = bars
        .iter()
        .flat_map(|b| [b.mean, b.lo])
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::min);
    let names: Vec<String> = bars.iter().map(|b| b.name.clone()).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let mut chart = frame(&root, axes, -0.5f64..(n as f64 - 0.5), y0..y1)?;
        let label = |x: &f64| {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 {
                names.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .x_desc(axes.x)
            .y_desc(axes.y)
            .x_labels(n)
            .x_label_formatter(&label)
            .disable_x_mesh()
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for (k, b) in bars.iter().enumerate() {
            let x = k as f64;
            let c = colour(k);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.3, 0.0), (x + 0.3, b.mean)],
                    c.mix(0.75).filled(),
                )))
                .map_err(err)?;
            if b.lo.is_finite() && b.hi.is_finite() {
                let whisker = BLACK.stroke_width(2);
                chart
                    .draw_series([
                        PathElement::new(vec![(x, b.lo), (x, b.hi)], whisker),
                        PathElement::new(vec![(x - 0.08, b.lo), (x + 0.08, b.lo)], whisker),
                        PathElement::new(vec![(x - 0.08, b.hi), (x + 0.08, b.hi)], whisker),
                    ])
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Lines against a linear x axis and a logarithmic y axis (positive
/// values only; others are left out).
pub fn log_lines(axes: &Axes, lines: &[Line]) -> Result<String, PlotError> {
    let xs = lines.iter().flat_map(|l| l.points.iter().map(|p| p.0));
    let (x0, x1) = range(xs, false);
    let ys: Vec<f64> = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .filter(|y| *y > 0.0 && y.is_finite())
        .collect();
    let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ys.iter().copied().fold(0.0f64, f64::max);
    let (y0, y1) = if lo.is_finite() && hi > 0.0 {
        (lo / 1.5, hi * 1.5)
    } else {
        (0.01, 1.0)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let mut chart = frame(&root, axes, x0..x1, (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc(axes.x)
            .y_desc(axes.y)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for l in lines {
            let c = l.colour;
            let pts: Vec<(f64, f64)> = l.points.iter().copied().filter(|p| p.1 > 0.0).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(l.width)))
                .map_err(err)?
                .label(l.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
                });
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, c.filled())))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_is_an_svg_with_its_labels() {
        let svg = lines(
            &Axes {
                title: "Uncertainty",
                x: "t (s)",
                y: "mean chi",
            },
            &[
                Line::new("S1", colour(0), vec![(0.0, 1.0), (1.0, 0.5)])
                    .with_band(vec![(0.0, 0.9, 1.0), (1.0, 0.4, 0.6)]),
                Line::new("S2", colour(1), vec![(0.0, 1.0), (1.0, 0.7)]),
            ],
        )
        .unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
        for text in ["Uncertainty", "t (s)", "mean chi", "S1", "S2"] {
            assert!(svg.contains(text), "{text} missing");
        }
        assert!(svg.contains("<polygon") || svg.contains("<path"));
        let b = bars(
            &Axes {
                title: "Time",
                x: "variant",
                y: "s",
            },
            &[Bar {
                name: "lawnmower".into(),
                mean: 700.0,
                lo: 600.0,
                hi: 800.0,
            }],
        )
        .unwrap();
        assert!(b.contains("lawnmower") && b.contains("<rect"));
        let l = log_lines(
            &Axes {
                title: "Decision time",
                x: "m",
                y: "ms",
            },
            &[Line::new(
                "exact j=2",
                colour(0),
                vec![(2.0, 0.01), (8.0, 0.2)],
            )],
        )
        .unwrap();
        assert!(l.contains("exact j=2"));
    }
}
