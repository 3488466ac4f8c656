//! Recorded series and plots of the insertion experiments (Figures 27-43).

use nalgebra::Vector3;
use plotters::prelude::*;

use super::geometry::attitude_deg;
use super::setup::{in_mating, RunRecord, Sample};
use crate::plot::{render, Chart, PlotSeries};
use crate::{Plot, Series};

/// Columns of every insertion series.
const COLUMNS: [&str; 58] = [
    "t_s",
    "user_force_x_payload_n",
    "user_force_y_payload_n",
    "user_force_z_payload_n",
    "contact_force_x_payload_n",
    "contact_force_y_payload_n",
    "contact_force_z_payload_n",
    "contact_torque_x_payload_nm",
    "contact_torque_y_payload_nm",
    "contact_torque_z_payload_nm",
    "endpoint_x_base_m",
    "endpoint_y_base_m",
    "endpoint_z_base_m",
    "desired_endpoint_x_base_m",
    "desired_endpoint_y_base_m",
    "desired_endpoint_z_base_m",
    "front_lug_top_x_mating_m",
    "front_lug_top_y_mating_m",
    "front_lug_top_z_mating_m",
    "rear_lug_top_x_mating_m",
    "rear_lug_top_y_mating_m",
    "rear_lug_top_z_mating_m",
    "payload_x_mating_m",
    "payload_y_mating_m",
    "payload_z_mating_m",
    "pitch_mating_deg",
    "yaw_mating_deg",
    "roll_mating_deg",
    "contacts_front_lug",
    "contacts_rear_lug",
    "contacts_body",
    "max_penetration_m",
    "watchdog_latched",
    "insertion_mode",
    "endpoint_x_mating_m",
    "endpoint_z_mating_m",
    "q1_rad",
    "q2_rad",
    "q3_m",
    "q4_rad",
    "q5_rad",
    "q6_rad",
    "q1_des_rad",
    "q2_des_rad",
    "q3_des_m",
    "q4_des_rad",
    "q5_des_rad",
    "q6_des_rad",
    "desired_vx_endpoint_m_s",
    "desired_vy_endpoint_m_s",
    "desired_vz_endpoint_m_s",
    "desired_wx_endpoint_rad_s",
    "desired_wy_endpoint_rad_s",
    "desired_wz_endpoint_rad_s",
    "hand_phase",
    "user_torque_x_payload_nm",
    "user_torque_y_payload_nm",
    "user_torque_z_payload_nm",
];

/// Lug top centres in the payload frame (front, rear).
pub fn lug_tops(rec: &RunRecord) -> (Vector3<f64>, Vector3<f64>) {
    let p = &rec.geometry.payload;
    let y = p.lug_top_y();
    (
        Vector3::new(0.0, y, 0.5 * p.lug_spacing_m),
        Vector3::new(0.0, y, -0.5 * p.lug_spacing_m),
    )
}

/// The endpoint position in the mating frame.
pub fn endpoint_in_mating(rec: &RunRecord, s: &Sample) -> Vector3<f64> {
    rec.geometry
        .mating_world
        .inverse_transform_point(&nalgebra::Point3::from(s.endpoint))
        .coords
}

/// The desired endpoint position in the mating frame.
pub fn desired_in_mating(rec: &RunRecord, s: &Sample) -> Vector3<f64> {
    rec.geometry
        .mating_world
        .inverse_transform_point(&nalgebra::Point3::from(s.desired))
        .coords
}

/// The run's recorded series (every `every`-th control sample).
pub fn series_of(rec: &RunRecord, name: &str, every: usize) -> Series {
    let mut s = Series::new(name, &COLUMNS);
    let (front, rear) = lug_tops(rec);
    for x in rec.samples.iter().step_by(every.max(1)) {
        let f = in_mating(x, &front);
        let r = in_mating(x, &rear);
        let o = x.payload_in_task.translation.vector;
        let a = attitude_deg(x);
        let e = endpoint_in_mating(rec, x);
        let mut row = vec![
            x.t,
            x.user_handle.force.x,
            x.user_handle.force.y,
            x.user_handle.force.z,
            x.contact_force_endpoint.x,
            x.contact_force_endpoint.y,
            x.contact_force_endpoint.z,
            x.contact_torque_endpoint.x,
            x.contact_torque_endpoint.y,
            x.contact_torque_endpoint.z,
            x.endpoint.x,
            x.endpoint.y,
            x.endpoint.z,
            x.desired.x,
            x.desired.y,
            x.desired.z,
            f.x,
            f.y,
            f.z,
            r.x,
            r.y,
            r.z,
            o.x,
            o.y,
            o.z,
            a[0],
            a[1],
            a[2],
            x.contacts_per_primitive[0] as f64,
            x.contacts_per_primitive[1] as f64,
            x.contacts_per_primitive[2] as f64,
            x.max_depth_m,
            if x.watchdog { 1.0 } else { 0.0 },
            if x.insertion_mode { 1.0 } else { 0.0 },
            e.x,
            e.z,
        ];
        row.extend_from_slice(&x.q);
        row.extend_from_slice(&x.q_des);
        row.extend_from_slice(&x.desired_twist);
        row.push(x.phase as f64);
        row.push(x.user_handle.torque.x);
        row.push(x.user_handle.torque.y);
        row.push(x.user_handle.torque.z);
        s.push(&row);
    }
    s
}

/// Points `(t, f(sample))`, decimated to at most ~2000 points.
pub fn trace(rec: &RunRecord, f: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    let every = (rec.samples.len() / 2000).max(1);
    rec.samples
        .iter()
        .step_by(every)
        .map(|s| (s.t, f(s)))
        .collect()
}

/// Points `(fx(sample), fy(sample))`, decimated.
pub fn path(rec: &RunRecord, f: impl Fn(&Sample) -> (f64, f64)) -> Vec<(f64, f64)> {
    let every = (rec.samples.len() / 2000).max(1);
    rec.samples.iter().step_by(every).map(f).collect()
}

fn plot(file: &str, caption: &str, chart: &Chart) -> Plot {
    Plot {
        file: file.into(),
        caption: caption.into(),
        svg: render(chart),
    }
}

/// Figures 27-29.
pub fn force_impact_plots(
    main: &RunRecord,
    compare: &[(f64, RunRecord)],
    target: f64,
    push_s: f64,
) -> Vec<Plot> {
    let k_u = if main
        .samples
        .last()
        .map(|s| s.user_handle.force.y.abs() > 0.0)
        .unwrap_or(false)
    {
        target
            / main
                .samples
                .last()
                .map(|s| s.user_handle.force.y)
                .unwrap_or(1.0)
    } else {
        1.0
    };
    let forces = Chart {
        title: "Force impact: contact and input forces along payload Y (cf. Figure 28)".into(),
        x_label: "time (s)".into(),
        y_label: "force (N)".into(),
        series: vec![
            PlotSeries::line(
                "contact force (wing on payload, −Y)",
                trace(main, |s| -s.contact_force_endpoint.y),
            ),
            PlotSeries::line("user force", trace(main, |s| s.user_handle.force.y)),
            PlotSeries::line(
                &format!("k_U × user force (k_U = {k_u:.1})"),
                trace(main, |s| k_u * s.user_handle.force.y),
            ),
        ],
        hlines: vec![(format!("k_U·F = {target:.0} N"), target)],
        vlines: vec![("push".into(), push_s)],
        ..Default::default()
    };
    let z0 = main.geometry.endpoint0.z;
    let endpoint = Chart {
        title: "Force impact: desired and actual endpoint height (cf. Figure 27)".into(),
        x_label: "time (s)".into(),
        y_label: "endpoint z − z(0), base frame (m)".into(),
        series: vec![
            PlotSeries::line("actual", trace(main, |s| s.endpoint.z - z0)),
            PlotSeries::line("desired", trace(main, |s| s.desired.z - z0)),
        ],
        vlines: vec![("push".into(), push_s)],
        ..Default::default()
    };
    let cmp = Chart {
        title: "Contact force for several uncompensated joint 4-6 frictions (cf. Figure 29)".into(),
        x_label: "time (s)".into(),
        y_label: "contact force along payload −Y (N)".into(),
        series: compare
            .iter()
            .map(|(f, r)| {
                PlotSeries::line(
                    &format!("{:.0} % uncompensated", 100.0 * f),
                    trace(r, |s| -s.contact_force_endpoint.y),
                )
            })
            .collect(),
        hlines: vec![(format!("{target:.0} N"), target)],
        ..Default::default()
    };
    let tilt = Chart {
        title: "Payload pitch against the wing during the impact".into(),
        x_label: "time (s)".into(),
        y_label: "pitch (deg)".into(),
        series: compare
            .iter()
            .map(|(f, r)| {
                PlotSeries::line(
                    &format!("{:.0} % uncompensated", 100.0 * f),
                    trace(r, |s| attitude_deg(s)[0]),
                )
            })
            .collect(),
        ..Default::default()
    };
    vec![
        plot(
            "contact_force.svg",
            "Contact and input forces, payload Y (Figure 28)",
            &forces,
        ),
        plot(
            "endpoint_height.svg",
            "Desired and actual endpoint height (Figure 27)",
            &endpoint,
        ),
        plot(
            "friction_comparison.svg",
            "Contact force vs uncompensated friction (Figure 29)",
            &cmp,
        ),
        plot(
            "pitch.svg",
            "Payload pitch during the rise and impact",
            &tilt,
        ),
    ]
}

/// A chart of two components against time: the contact force and the user force.
pub fn force_chart(
    rec: &RunRecord,
    title: &str,
    axis: usize,
    axis_name: &str,
    k_u: f64,
    vlines: &[(String, f64)],
) -> Chart {
    Chart {
        title: title.into(),
        x_label: "time (s)".into(),
        y_label: format!("force along payload {axis_name} (N)"),
        series: vec![
            PlotSeries::line(
                "contact force (on payload)",
                trace(rec, |s| s.contact_force_endpoint[axis]),
            ),
            PlotSeries::line("user force", trace(rec, |s| s.user_handle.force[axis])),
            PlotSeries::line(
                &format!("−k_U × user force (k_U = {k_u:.1})"),
                trace(rec, |s| -k_u * s.user_handle.force[axis]),
            ),
        ],
        vlines: vlines.to_vec(),
        ..Default::default()
    }
}

/// Chart of a contact torque component against time.
pub fn torque_chart(rec: &RunRecord, title: &str, axis: usize, vlines: &[(String, f64)]) -> Chart {
    Chart {
        title: title.into(),
        x_label: "time (s)".into(),
        y_label: "contact torque about the endpoint (N·m)".into(),
        series: vec![PlotSeries::line(
            "contact torque",
            trace(rec, |s| s.contact_torque_endpoint[axis]),
        )],
        vlines: vlines.to_vec(),
        ..Default::default()
    }
}

/// Desired and actual endpoint coordinates (mating frame) against time: the three
/// coordinates of the 3-D traces of Figure 35.
pub fn endpoint_chart(rec: &RunRecord, title: &str) -> Chart {
    let e0 = endpoint_in_mating(rec, &rec.samples[0]);
    let mut series = Vec::new();
    for (i, name) in ["x (across)", "y (up)", "z (along)"].iter().enumerate() {
        series.push(PlotSeries::line(
            &format!("actual {name}"),
            trace(rec, |s| endpoint_in_mating(rec, s)[i] - e0[i]),
        ));
        series.push(PlotSeries::line(
            &format!("desired {name}"),
            trace(rec, |s| desired_in_mating(rec, s)[i] - e0[i]),
        ));
    }
    Chart {
        title: title.into(),
        x_label: "time (s)".into(),
        y_label: "endpoint − start, wing axes (m)".into(),
        series,
        ..Default::default()
    }
}

/// One arrow of a quiver plot: start, vector, which family.
pub struct Arrow {
    /// Start (x, y).
    pub at: (f64, f64),
    /// Vector (dx, dy) in plot units.
    pub v: (f64, f64),
    /// Family index (0 contact, 1 input).
    pub family: usize,
}

/// A top view with trajectories and force arrows (Figure 38), drawn with plotters directly
/// (the shared chart type has no arrows). Never panics: an error gives an SVG stating it.
pub fn quiver_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[(String, Vec<(f64, f64)>)],
    arrows: &[Arrow],
    families: &[&str],
) -> String {
    let mut svg = String::new();
    let result = (|| -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::with_string(&mut svg, (840, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut xs: Vec<f64> = lines.iter().flat_map(|l| l.1.iter().map(|p| p.0)).collect();
        let mut ys: Vec<f64> = lines.iter().flat_map(|l| l.1.iter().map(|p| p.1)).collect();
        for a in arrows {
            xs.extend([a.at.0, a.at.0 + a.v.0]);
            ys.extend([a.at.1, a.at.1 + a.v.1]);
        }
        let fin = |v: &[f64]| {
            let lo = v
                .iter()
                .copied()
                .filter(|x| x.is_finite())
                .fold(f64::INFINITY, f64::min);
            let hi = v
                .iter()
                .copied()
                .filter(|x| x.is_finite())
                .fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() && hi > lo {
                (lo, hi)
            } else {
                (-1.0, 1.0)
            }
        };
        let (x0, x1) = fin(&xs);
        let (y0, y1) = fin(&ys);
        // equal aspect
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let half = 0.55 * (x1 - x0).max((y1 - y0) * 1.4);
        let hy = half / 1.4;
        let mut c = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d((cx - half)..(cx + half), (cy - hy)..(cy + hy))?;
        c.configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let colors = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(255, 127, 14),
        ];
        for (i, (label, pts)) in lines.iter().enumerate() {
            let col = colors[i % colors.len()];
            c.draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2))
                });
        }
        let arrow_colors = [RGBColor(148, 103, 189), RGBColor(140, 86, 75)];
        for (fi, name) in families.iter().enumerate() {
            let col = arrow_colors[fi % arrow_colors.len()];
            let segs: Vec<PathElement<(f64, f64)>> = arrows
                .iter()
                .filter(|a| a.family == fi)
                .flat_map(|a| {
                    let tip = (a.at.0 + a.v.0, a.at.1 + a.v.1);
                    // arrow head: two short strokes at ±25° back from the tip
                    let len = (a.v.0 * a.v.0 + a.v.1 * a.v.1).sqrt();
                    let mut v = vec![PathElement::new(vec![a.at, tip], col.stroke_width(2))];
                    if len > 0.0 {
                        let (ux, uy) = (a.v.0 / len, a.v.1 / len);
                        let h = 0.2 * len;
                        for ang in [0.44f64, -0.44] {
                            let (s, co) = ang.sin_cos();
                            let bx = -(ux * co - uy * s) * h;
                            let by = -(ux * s + uy * co) * h;
                            v.push(PathElement::new(
                                vec![tip, (tip.0 + bx, tip.1 + by)],
                                col.stroke_width(2),
                            ));
                        }
                    }
                    v
                })
                .collect();
            c.draw_series(segs)?.label(*name).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2))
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

/// Builds a [`Plot`] from a chart.
pub fn chart_plot(file: &str, caption: &str, chart: &Chart) -> Plot {
    plot(file, caption, chart)
}
