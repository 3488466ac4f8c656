//! SVG plots for experiment outputs (plotters, SVG backend), with axes in SI units, the
//! thesis's limits drawn as dashed grey reference lines, and the legend below the plot, never
//! over the data. Text is 13-18 px; ticks have four significant digits; one colour per run
//! label across an experiment's plots ([`with_palette`]); a chart's line series take solid,
//! dashed, dotted and long-dashed strokes in turn, so overlapping traces stay visible; long
//! series are reduced to their visible extremes ([`decimate`]).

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

const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
];

/// Dash patterns (dash, gap in px; `None` solid) given to a chart's line series in turn, so
/// traces that lie on top of each other (a true and an estimated signal) stay visible.
const DASHES: [Option<(u32, u32)>; 4] = [None, Some((9, 5)), Some((2, 4)), Some((16, 5))];

/// Width and height of a rendered plot's drawing, px (the legend adds rows below).
pub const SIZE: (u32, u32) = (900, 560);

/// Text sizes given to plotters: title, axis names, ticks and legend. Its SVG backend writes
/// 0.806 of them as `font-size`, so the smallest text is 12.9 px at the report's 1:1 scale.
const TITLE_PX: u32 = 22;
const AXIS_PX: u32 = 18;
const TICK_PX: u32 = 16;
const LEGEND_PX: u32 = 16;

/// Most points a line keeps: longer series are reduced to the first, lowest, highest and
/// last point of each of `MAX_LINE_POINTS / 4` buckets, which keeps every peak the eye would
/// see and the SVG small.
pub const MAX_LINE_POINTS: usize = 2400;

thread_local! {
    static PALETTE: std::cell::RefCell<Option<Vec<String>>> = const { std::cell::RefCell::new(None) };
}

/// Run `f` with one colour per series label across every chart it renders: the same run
/// ("compensated", "k = 0.5") has the same colour in all of an experiment's plots. The
/// runners (`run_experiment`, `heavylift report`) wrap each experiment in it. Without it a
/// chart colours its series in order.
pub fn with_palette<R>(f: impl FnOnce() -> R) -> R {
    PALETTE.with(|p| *p.borrow_mut() = Some(Vec::new()));
    let r = f();
    PALETTE.with(|p| *p.borrow_mut() = None);
    r
}

/// The colour of series `i` labelled `label`.
fn color_for(label: &str, i: usize) -> RGBColor {
    PALETTE.with(|p| match p.borrow_mut().as_mut() {
        Some(labels) => {
            let k = match labels.iter().position(|l| l == label) {
                Some(k) => k,
                None => {
                    labels.push(label.to_string());
                    labels.len() - 1
                }
            };
            COLORS[k % COLORS.len()]
        }
        None => COLORS[i % COLORS.len()],
    })
}

/// `points` (finite only) reduced to at most [`MAX_LINE_POINTS`] with every bucket's
/// extremes kept, in order.
pub fn decimate(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    if pts.len() <= MAX_LINE_POINTS {
        return pts;
    }
    let buckets = MAX_LINE_POINTS / 4;
    let mut out = Vec::with_capacity(MAX_LINE_POINTS);
    for b in 0..buckets {
        let lo = b * pts.len() / buckets;
        let hi = ((b + 1) * pts.len() / buckets).max(lo + 1);
        let chunk = &pts[lo..hi];
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = i;
            }
            if p.1 > chunk[imax].1 {
                imax = i;
            }
        }
        let mut idx = vec![0, imin, imax, chunk.len() - 1];
        idx.sort_unstable();
        idx.dedup();
        out.extend(idx.into_iter().map(|i| chunk[i]));
    }
    out
}

/// A tick label: four significant digits, no `-0`, no `1200.0`.
fn tick(v: &f64) -> String {
    let s = crate::display::sig(*v, 4);
    if s == "—" {
        String::new()
    } else {
        s
    }
}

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

/// One legend entry: its label, colour and how it is drawn.
struct LegendEntry {
    label: String,
    color: RGBColor,
    dash: Option<(u32, u32)>,
    points: bool,
    width: u32,
}

/// Render a chart to SVG text, 900 px wide: the plot, and its legend below it (outside the
/// data, so no trace is hidden). Returns an SVG describing the error when rendering fails,
/// never panics.
pub fn render(chart: &Chart) -> String {
    let grey = RGBColor(90, 90, 90);
    // The legend, in the order drawn.
    let mut legend: Vec<LegendEntry> = Vec::new();
    let mut line_k = 0;
    let mut styled: Vec<(RGBColor, Option<(u32, u32)>)> = Vec::new();
    for (i, s) in chart.series.iter().enumerate() {
        let color = color_for(&s.label, i);
        let dash = match s.style {
            Style::Line => {
                let d = DASHES[line_k % DASHES.len()];
                line_k += 1;
                d
            }
            Style::Points => None,
        };
        styled.push((color, dash));
        legend.push(LegendEntry {
            label: s.label.clone(),
            color,
            dash,
            points: s.style == Style::Points,
            width: 2,
        });
    }
    for (label, _) in chart.hlines.iter().chain(chart.vlines.iter()) {
        legend.push(LegendEntry {
            label: label.clone(),
            color: grey,
            dash: Some((6, 4)),
            points: false,
            width: 1,
        });
    }
    let columns = 2usize;
    let rows = legend.len().div_ceil(columns);
    let legend_h = if legend.is_empty() {
        0
    } else {
        12 + 26 * rows as u32
    };
    let (w, h) = (SIZE.0, SIZE.1 + legend_h);
    let mut svg = String::new();
    let result = (|| -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let (plot_area, legend_area) = root.split_vertically(SIZE.1);
        let (x0, x1, y0, y1) = bounds(chart);
        let mut c = ChartBuilder::on(&plot_area)
            .caption(&chart.title, ("sans-serif", TITLE_PX))
            .margin(14)
            .x_label_area_size(52)
            .y_label_area_size(88)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        c.configure_mesh()
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            .axis_desc_style(("sans-serif", AXIS_PX))
            .label_style(("sans-serif", TICK_PX))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (s, (color, dash)) in chart.series.iter().zip(&styled) {
            let color = *color;
            match s.style {
                Style::Line => {
                    let pts = decimate(&s.points);
                    match dash {
                        None => {
                            c.draw_series(LineSeries::new(pts, color.stroke_width(2)))?;
                        }
                        Some((d, g)) => {
                            c.draw_series(DashedLineSeries::new(
                                pts,
                                *d,
                                *g,
                                color.stroke_width(2),
                            ))?;
                        }
                    }
                }
                Style::Points => {
                    let pts: Vec<(f64, f64)> = s
                        .points
                        .iter()
                        .copied()
                        .filter(|p| p.0.is_finite() && p.1.is_finite())
                        .collect();
                    c.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))?;
                }
            }
        }
        for (_, y) in &chart.hlines {
            c.draw_series(DashedLineSeries::new(
                vec![(x0, *y), (x1, *y)],
                6,
                4,
                grey.stroke_width(1),
            ))?;
        }
        for (_, x) in &chart.vlines {
            c.draw_series(DashedLineSeries::new(
                vec![(*x, y0), (*x, y1)],
                6,
                4,
                grey.stroke_width(1),
            ))?;
        }
        // The legend, below the plot, in two columns.
        let col_w = (w as i32 - 40) / columns as i32;
        for (k, e) in legend.iter().enumerate() {
            let (r, col) = ((k / columns) as i32, (k % columns) as i32);
            let x = 28 + col * col_w;
            let y = 10 + r * 26 + 10;
            let style = e.color.stroke_width(e.width);
            if e.points {
                legend_area.draw(&Circle::new((x + 16, y), 4, e.color.filled()))?;
            } else {
                match e.dash {
                    None => {
                        legend_area.draw(&PathElement::new(vec![(x, y), (x + 34, y)], style))?
                    }
                    Some((d, g)) => {
                        legend_area.draw(&plotters::element::DashedPathElement::new(
                            vec![(x, y), (x + 34, y)],
                            d,
                            g,
                            style,
                        ))?
                    }
                }
            }
            legend_area.draw(&Text::new(
                e.label.clone(),
                (x + 44, y - (LEGEND_PX as i32) / 2 - 1),
                ("sans-serif", LEGEND_PX).into_font().color(&BLACK),
            ))?;
        }
        root.present()?;
        Ok(())
    })();
    match result {
        Ok(()) => svg,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"60\"><text x=\"10\" y=\"30\">plot failed: {}</text></svg>",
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

#[cfg(test)]
mod style_tests {
    use super::*;

    #[test]
    fn the_same_label_has_the_same_colour_in_every_chart_of_a_run() {
        let a = Chart {
            series: vec![
                PlotSeries::line("none", vec![(0.0, 0.0), (1.0, 1.0)]),
                PlotSeries::line("composite", vec![(0.0, 0.0), (1.0, 2.0)]),
            ],
            ..Default::default()
        };
        let b = Chart {
            series: vec![PlotSeries::line("composite", vec![(0.0, 0.0), (1.0, 2.0)])],
            ..Default::default()
        };
        let (sa, sb) = with_palette(|| (render(&a), render(&b)));
        // "composite" is the second colour (214, 39, 40 = #D62728) in both.
        assert!(sa.contains("#D62728") && sb.contains("#D62728"), "{sb}");
        assert!(
            !sb.contains("#1F77B4"),
            "chart b should not use the first colour"
        );
    }

    #[test]
    fn decimation_keeps_the_extremes_and_bounds_the_size() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| {
                (
                    i as f64,
                    if i == 54_321 {
                        10.0
                    } else {
                        (i as f64 * 0.01).sin()
                    },
                )
            })
            .collect();
        let d = decimate(&pts);
        assert!(d.len() <= MAX_LINE_POINTS);
        assert!(d.iter().any(|p| p.1 == 10.0), "the spike is kept");
        assert_eq!(d.first(), pts.first());
        assert_eq!(d.last(), pts.last());
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0), "in order");
    }

    #[test]
    fn ticks_have_no_trailing_zeros_or_negative_zero() {
        assert_eq!(tick(&-0.0), "0");
        assert_eq!(tick(&1200.0), "1200");
        assert_eq!(tick(&0.30000000000000004), "0.3");
    }

    #[test]
    fn text_is_at_least_12_px_and_the_legend_is_below_the_plot() {
        let chart = Chart {
            title: "t".into(),
            series: vec![PlotSeries::line("a label", vec![(0.0, 0.0), (1.0, 1.0)])],
            ..Default::default()
        };
        let svg = render(&chart);
        for part in svg.split("font-size=\"").skip(1) {
            let px: f64 = part.split('"').next().unwrap().parse().unwrap();
            assert!(px >= 12.0, "font size {px}");
        }
        // The legend text sits below the plot area's height: the `y` of its `<text` element.
        let i = svg.find("a label").expect("legend text");
        let element = &svg[svg[..i].rfind("<text").expect("a text element")..i];
        let y: f64 = element
            .split(" y=\"")
            .nth(1)
            .and_then(|rest| rest.split('"').next())
            .expect("the text element has y")
            .parse()
            .unwrap();
        assert!(y > SIZE.1 as f64, "legend at y = {y}: {element}");
    }
}
