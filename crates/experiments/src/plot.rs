//! SVG plots for experiment outputs (plotters, SVG backend), with axes in SI units, legends
//! and the thesis's limits drawn as dashed reference lines.

use plotters::prelude::*;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A polyline.
    Line,
    /// Small circles.
    Points,
}

/// One plotted series.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSeries {
    /// Legend label.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
}

impl PlotSeries {
    /// A line series.
    pub fn line(label: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Line,
        }
    }
    /// A point (scatter) series.
    pub fn points(label: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Points,
        }
    }
}

/// A 2-D chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// X axis label with unit.
    pub x_label: String,
    /// Y axis label with unit.
    pub y_label: String,
    /// Series.
    pub series: Vec<PlotSeries>,
    /// Horizontal reference lines (label, y), e.g. the 2.5 cm tracking goal.
    pub hlines: Vec<(String, f64)>,
    /// Vertical reference lines (label, x), e.g. the 15 s insertion goal.
    pub vlines: Vec<(String, f64)>,
    /// Keep x and y at the same scale (top views of trajectories).
    pub equal_aspect: bool,
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

fn bounds(chart: &Chart) -> (f64, f64, f64, f64) {
    let mut xs: Vec<f64> = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .filter(|v| v.is_finite())
        .collect();
    let mut ys: Vec<f64> = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .collect();
    xs.extend(chart.vlines.iter().map(|v| v.1));
    ys.extend(chart.hlines.iter().map(|v| v.1));
    let lo_hi = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi - lo < 1e-12 {
            (lo - 0.5 * lo.abs().max(1e-3), hi + 0.5 * hi.abs().max(1e-3))
        } else {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        }
    };
    let (x0, x1) = lo_hi(&xs);
    let (y0, y1) = lo_hi(&ys);
    if chart.equal_aspect {
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let half = 0.5 * (x1 - x0).max((y1 - y0) * 1.4);
        let hy = half / 1.4;
        return (cx - half, cx + half, cy - hy, cy + hy);
    }
    (x0, x1, y0, y1)
}

/// Render a chart to SVG text (840 × 600 px). Returns an SVG describing the error when
/// rendering fails, never panics.
pub fn render(chart: &Chart) -> String {
    let mut svg = String::new();
    let result = (|| -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::with_string(&mut svg, (840, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let (x0, x1, y0, y1) = bounds(chart);
        let mut c = ChartBuilder::on(&root)
            .caption(&chart.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        c.configure_mesh()
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (i, s) in chart.series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            match s.style {
                Style::Line => {
                    c.draw_series(LineSeries::new(pts, color.stroke_width(2)))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                        });
                }
                Style::Points => {
                    c.draw_series(pts.into_iter().map(|p| Circle::new(p, 2, color.filled())))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, color.filled()));
                }
            }
        }
        let grey = RGBColor(90, 90, 90);
        for (label, y) in &chart.hlines {
            let y = *y;
            c.draw_series(DashedLineSeries::new(
                vec![(x0, y), (x1, y)],
                6,
                4,
                grey.stroke_width(1),
            ))?
            .label(label.as_str())
            .legend(move |(x, yy)| {
                PathElement::new(vec![(x, yy), (x + 18, yy)], grey.stroke_width(1))
            });
        }
        for (label, x) in &chart.vlines {
            let x = *x;
            c.draw_series(DashedLineSeries::new(
                vec![(x, y0), (x, y1)],
                6,
                4,
                grey.stroke_width(1),
            ))?
            .label(label.as_str())
            .legend(move |(xx, y)| {
                PathElement::new(vec![(xx, y), (xx + 18, y)], grey.stroke_width(1))
            });
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        root.present()?;
        Ok(())
    })();
    match result {
        Ok(()) => svg,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"840\" height=\"60\"><text x=\"10\" y=\"30\">plot failed: {}</text></svg>",
            e.to_string().replace('<', "&lt;")
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_svg_with_labels() {
        let chart = Chart {
            title: "Tracking error".into(),
            x_label: "time (s)".into(),
            y_label: "error (m)".into(),
            series: vec![PlotSeries::line(
                "compensated",
                vec![(0.0, 0.0), (1.0, 0.01), (2.0, 0.005)],
            )],
            hlines: vec![("2.5 cm goal".into(), 0.025)],
            ..Default::default()
        };
        let svg = render(&chart);
        assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(200)]);
        assert!(
            svg.contains("compensated") && svg.contains("2.5 cm goal") && svg.contains("time (s)")
        );
    }
}
