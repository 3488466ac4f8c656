//! `disturbance-study` (thesis 5.1: "studies of the effects of disturbances such as ship
//! motions, modeling errors, and sensor errors on the performance of the manipulator,
//! particularly on the ability of the adaptive estimators to form a feed-forward model of
//! friction, would be useful"): the recorded run of `friction-extraction` repeated over a
//! grid of sea state, payload model error, sensor noise and bias, and encoder resolution,
//! reporting the representative task's tracking error and the extracted models' range
//! errors (Table 4's measure) at every grid point.
//!
//! # The grid
//! Four axes, each a list of levels in the TOML; level 0 of every axis is the undisturbed
//! baseline (`friction-extraction` itself, with a hold before the task):
//! * **sea state** 0-6 (`levels.sea_state`): the ship's roll, pitch and heave from
//!   [`sea_state_motion`] — the `ship-motion` experiment's sea-state-5 deck scaled linearly
//!   with the sea state's significant wave height, at that sea state's modal period;
//! * **payload model error** (`levels.payload_error`): multiples `k` of `[payload_error]` —
//!   the plant's payload `1 + k·mass_increase` heavier with its centre of mass moved by
//!   `k·com_offset_m` while the controller keeps the nominal payload (5.1's "the position of
//!   the payload will vary by several centimeters");
//! * **sensor errors** (`levels.sensor_error`): multiples of `[sensors]` (noise and biases of
//!   both force sensors and the accelerometer, [`SensorErrors::scaled`]);
//! * **encoder resolution** (`levels.encoder_counts`): counts per revolution of every joint's
//!   encoder (0: ideal; the prismatic joint 3 gets the same number in metres per count).
//!
//! `grid = "one-at-a-time"` (the default: the report's budget) runs the baseline and each
//! non-zero level of each axis with the other axes at level 0; `grid = "full"` runs every
//! combination (`--set grid=full --set levels.sea_state=[0,2,4,6]` makes a finer study).
//! The points are run by a plain loop; they are independent, so the insertion helper's sweep
//! machinery can take them over when it lands.

use heavylift_model::Inertia;
use heavylift_sim::ship::{SeaStateParams, ShipMotionKind};
use heavylift_sim::ShipMotionParams;
use nalgebra::Vector3;
use plotters::prelude::*;
use serde::Deserialize;

use super::super::friction_extraction::JOINTS;
use super::super::representative_task as rt;
use super::{evaluate_task, extraction_setup, in_range, invalid, SensorErrors, TaskConditions};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../../experiments/disturbance-study.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "disturbance-study",
    section: "5.1",
    title: "Disturbance study: sea state, payload model error, sensor noise and bias, encoder resolution against tracking and friction extraction",
    toml: TOML,
    run,
};

/// Which grid points run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Grid {
    /// The baseline and each axis's non-zero levels alone.
    OneAtATime,
    /// Every combination of the levels.
    Full,
}

/// The levels of the four axes.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Levels {
    /// Sea states, 0-6 (0: calm).
    pub sea_state: Vec<u8>,
    /// Multiples of `[payload_error]`, ≥ 0.
    pub payload_error: Vec<f64>,
    /// Multiples of `[sensors]`, ≥ 0.
    pub sensor_error: Vec<f64>,
    /// Encoder counts per revolution (0: ideal).
    pub encoder_counts: Vec<u32>,
}

/// One unit of payload model error.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadErrorCfg {
    /// Relative mass increase of the plant's payload. Range [0, 1].
    pub mass_increase: f64,
    /// Centre-of-mass offset of the plant's payload, link-6 frame, m. |·| ≤ 0.2 each.
    pub com_offset_m: [f64; 3],
}

/// The ship beyond the sea state's amplitudes and period.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShipCfg {
    /// Seed of the frequencies and phases.
    pub seed: u64,
    /// Sinusoids per degree of freedom, 1..=32.
    pub components: usize,
    /// Band edges as multiples of the peak frequency.
    pub band_low_ratio: f64,
    /// Upper band edge.
    pub band_high_ratio: f64,
    /// Ramp-in, s.
    pub ramp_time_s: f64,
}

/// Every parameter (see the TOML for units, ranges and defaults).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Seed handed to the recorded run (sensor noise).
    pub seed: u64,
    /// `key=value` overrides of `friction-extraction`'s configuration.
    pub extraction_overrides: Vec<String>,
    /// Hold before the task, s.
    pub preroll_s: f64,
    /// Physics step of the plant, s (a whole divisor of the control period).
    pub physics_dt_s: f64,
    /// Which points run.
    pub grid: Grid,
    /// The axes' levels.
    pub levels: Levels,
    /// One unit of payload error.
    pub payload_error: PayloadErrorCfg,
    /// One unit of sensor error.
    pub sensors: SensorErrors,
    /// The ship.
    pub ship: ShipCfg,
}

impl Params {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("preroll_s", self.preroll_s, 0.0, 60.0)?;
        in_range("physics_dt_s", self.physics_dt_s, 1e-5, 1e-3)?;
        let l = &self.levels;
        for (key, n) in [
            ("levels.sea_state", l.sea_state.len()),
            ("levels.payload_error", l.payload_error.len()),
            ("levels.sensor_error", l.sensor_error.len()),
            ("levels.encoder_counts", l.encoder_counts.len()),
        ] {
            if n == 0 {
                return Err(invalid(key, "needs at least one level"));
            }
        }
        for (i, s) in l.sea_state.iter().enumerate() {
            if *s > 6 {
                return Err(invalid(
                    &format!("levels.sea_state[{i}]"),
                    format!("{s} is outside 0-6"),
                ));
            }
        }
        for (i, v) in l.payload_error.iter().enumerate() {
            in_range(&format!("levels.payload_error[{i}]"), *v, 0.0, 3.0)?;
        }
        for (i, v) in l.sensor_error.iter().enumerate() {
            in_range(&format!("levels.sensor_error[{i}]"), *v, 0.0, 10.0)?;
        }
        for (i, v) in l.encoder_counts.iter().enumerate() {
            if *v != 0 && *v < 64 {
                return Err(invalid(
                    &format!("levels.encoder_counts[{i}]"),
                    format!("{v} is neither 0 (ideal) nor >= 64"),
                ));
            }
        }
        in_range(
            "payload_error.mass_increase",
            self.payload_error.mass_increase,
            0.0,
            1.0,
        )?;
        for (i, v) in self.payload_error.com_offset_m.iter().enumerate() {
            in_range(&format!("payload_error.com_offset_m[{i}]"), *v, -0.2, 0.2)?;
        }
        self.sensors.validate("sensors")?;
        let s = &self.ship;
        if !(1..=32).contains(&s.components) {
            return Err(invalid("ship.components", "must be in 1..=32"));
        }
        in_range("ship.band_low_ratio", s.band_low_ratio, 1e-3, 10.0)?;
        in_range(
            "ship.band_high_ratio",
            s.band_high_ratio,
            s.band_low_ratio + 1e-6,
            20.0,
        )?;
        in_range(
            "ship.ramp_time_s",
            s.ramp_time_s,
            0.0,
            self.preroll_s.max(0.0) + 1e-9,
        )?;
        Ok(())
    }

    /// The grid points to run, baseline first.
    pub fn points(&self) -> Vec<Point> {
        let l = &self.levels;
        let base = Point {
            sea_state: l.sea_state[0],
            payload_error: l.payload_error[0],
            sensor_error: l.sensor_error[0],
            encoder_counts: l.encoder_counts[0],
        };
        let mut out = vec![base];
        match self.grid {
            Grid::OneAtATime => {
                out.extend(l.sea_state.iter().skip(1).map(|&s| Point {
                    sea_state: s,
                    ..base
                }));
                out.extend(l.payload_error.iter().skip(1).map(|&v| Point {
                    payload_error: v,
                    ..base
                }));
                out.extend(l.sensor_error.iter().skip(1).map(|&v| Point {
                    sensor_error: v,
                    ..base
                }));
                out.extend(l.encoder_counts.iter().skip(1).map(|&v| Point {
                    encoder_counts: v,
                    ..base
                }));
            }
            Grid::Full => {
                out.clear();
                for &s in &l.sea_state {
                    for &pe in &l.payload_error {
                        for &se in &l.sensor_error {
                            for &ec in &l.encoder_counts {
                                out.push(Point {
                                    sea_state: s,
                                    payload_error: pe,
                                    sensor_error: se,
                                    encoder_counts: ec,
                                });
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

/// One grid point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Sea state 0-6.
    pub sea_state: u8,
    /// Multiple of the payload error unit.
    pub payload_error: f64,
    /// Multiple of the sensor error unit.
    pub sensor_error: f64,
    /// Encoder counts per revolution (0: ideal).
    pub encoder_counts: u32,
}

impl Point {
    /// A short label, also the metric suffix (`ss3`, `payload1`, ...; `baseline` when
    /// undisturbed; combined with `+` in a full grid).
    pub fn label(&self) -> String {
        let mut parts = Vec::new();
        if self.sea_state > 0 {
            parts.push(format!("ss{}", self.sea_state));
        }
        if self.payload_error > 0.0 {
            parts.push(format!("payload{}", self.payload_error));
        }
        if self.sensor_error > 0.0 {
            parts.push(format!("sensors{}", self.sensor_error));
        }
        if self.encoder_counts > 0 {
            parts.push(format!("enc{}", self.encoder_counts));
        }
        if parts.is_empty() {
            "baseline".into()
        } else {
            parts.join("+")
        }
    }
}

/// The sea-state table (significant wave height, m; most probable modal period, s) used to
/// scale the `ship-motion` experiment's sea-state-5 deck: the World Meteorological
/// Organization sea-state code's height bands (their midpoints; sea state 1 the band's top
/// half) and the open-ocean North Atlantic modal periods of the sea-state table used by NATO
/// STANAG 4194 (Lee & Bales; the source `ship-motion.toml` names, quoted from memory, not
/// verified here). Sea state 0 is calm (no motion). Ship response is taken linear in the
/// wave height at the table's period (a linear response amplitude operator; the change of
/// the ship's response with period is not modelled).
pub const SEA_STATES: [(f64, f64); 7] = [
    (0.0, 7.5),
    (0.075, 7.5),
    (0.3, 7.5),
    (0.875, 7.5),
    (1.875, 8.8),
    (3.25, 9.7),
    (5.0, 12.4),
];

/// The `ship-motion` experiment's sea-state-5 deck: significant single amplitudes of roll
/// (rad), pitch (rad) and heave (m) at the sea state's 3.25 m significant wave height.
pub const SEA_STATE_5: (f64, f64, f64) = (0.0873, 0.0524, 1.0);

/// The base motion of sea state `ss` (0-6): `None` for calm, else the sea-state-5 deck of
/// `ship-motion` scaled by the significant wave height ([`SEA_STATES`]).
pub fn sea_state_motion(ss: u8, ship: &ShipCfg) -> Option<ShipMotionParams> {
    let (hs, tp) = SEA_STATES[(ss as usize).min(6)];
    if hs <= 0.0 {
        return None;
    }
    let k = hs / SEA_STATES[5].0;
    Some(ShipMotionParams {
        kind: ShipMotionKind::SeaState,
        sea_state: SeaStateParams {
            seed: ship.seed,
            components: ship.components,
            peak_period_s: tp,
            band_low_ratio: ship.band_low_ratio,
            band_high_ratio: ship.band_high_ratio,
            roll_significant_rad: k * SEA_STATE_5.0,
            pitch_significant_rad: k * SEA_STATE_5.1,
            heave_significant_m: k * SEA_STATE_5.2,
            ..SeaStateParams::default()
        },
        ramp_time_s: ship.ramp_time_s,
        ..ShipMotionParams::default()
    })
}

/// The figures of one grid point.
#[derive(Clone, Debug, PartialEq)]
struct PointResult {
    point: Point,
    max_tracking_m: f64,
    mean_tracking_m: f64,
    /// Per joint 4-6: (min, max) range error, %.
    range: Vec<(f64, f64)>,
    worst_abs: f64,
}

/// Grouped bars: per grid point, the three joints' worst |range error| and the tracking error.
fn bars_svg(results: &[PointResult]) -> String {
    let mut svg = String::new();
    let r = (|| -> Result<(), Box<dyn std::error::Error>> {
        let w = (180 + 110 * results.len()).max(700) as u32;
        let root = SVGBackend::with_string(&mut svg, (w, 720)).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, bottom) = root.split_vertically(380);
        let n = results.len();
        let labels: Vec<String> = results.iter().map(|r| r.point.label()).collect();
        let lab = |x: &SegmentValue<usize>| match x {
            SegmentValue::CenterOf(i) => labels.get(*i).cloned().unwrap_or_default(),
            _ => String::new(),
        };
        let ymax = results
            .iter()
            .flat_map(|r| r.range.iter().map(|(a, b)| a.abs().max(b.abs())))
            .filter(|v| v.is_finite())
            .fold(20.0_f64, f64::max)
            * 1.1;
        let mut c = ChartBuilder::on(&top)
            .caption(
                "Friction extraction: worst |range error| of joints 4-6 (Table 4's measure)",
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((0..n).into_segmented(), 0.0..ymax)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_label_formatter(&lab)
            .y_desc("|range error| (%)")
            .draw()?;
        let colours = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
        ];
        for (k, col) in colours.into_iter().enumerate() {
            let jname = format!("joint {}", JOINTS[k] + 1);
            c.draw_series(results.iter().enumerate().filter_map(|(i, r)| {
                let (a, b) = *r.range.get(k)?;
                let v = a.abs().max(b.abs());
                if !v.is_finite() {
                    return None;
                }
                let mut bar = Rectangle::new(
                    [
                        (SegmentValue::Exact(i), 0.0),
                        (SegmentValue::Exact(i + 1), v),
                    ],
                    col.filled(),
                );
                let left = 12 + 28 * k as i32;
                bar.set_margin(0, 0, left as u32, (96 - left - 28).max(0) as u32);
                Some(bar)
            }))?
            .label(jname)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], col.filled()));
        }
        c.draw_series(std::iter::once(PathElement::new(
            vec![
                (SegmentValue::Exact(0), 20.0),
                (SegmentValue::Exact(n), 20.0),
            ],
            BLACK.stroke_width(1),
        )))?
        .label("20 % (3.2.2: at least 80 % compensated)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 12, y)], BLACK));
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
        let tmax = results
            .iter()
            .map(|r| r.max_tracking_m * 1000.0)
            .filter(|v| v.is_finite())
            .fold(25.0_f64, f64::max)
            * 1.1;
        let mut t = ChartBuilder::on(&bottom)
            .caption(
                "Representative task: max and mean tracking error",
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((0..n).into_segmented(), 0.0..tmax)?;
        t.configure_mesh()
            .disable_x_mesh()
            .x_label_formatter(&lab)
            .y_desc("tracking error (mm)")
            .draw()?;
        for (k, (col, name)) in [
            (RGBColor(148, 103, 189), "max"),
            (RGBColor(255, 127, 14), "mean"),
        ]
        .into_iter()
        .enumerate()
        {
            t.draw_series(results.iter().enumerate().filter_map(|(i, r)| {
                let v = 1000.0
                    * if k == 0 {
                        r.max_tracking_m
                    } else {
                        r.mean_tracking_m
                    };
                if !v.is_finite() {
                    return None;
                }
                let mut bar = Rectangle::new(
                    [
                        (SegmentValue::Exact(i), 0.0),
                        (SegmentValue::Exact(i + 1), v),
                    ],
                    col.filled(),
                );
                let left = 20 + 36 * k as i32;
                bar.set_margin(0, 0, left as u32, (96 - left - 36).max(0) as u32);
                Some(bar)
            }))?
            .label(name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], col.filled()));
        }
        t.draw_series(std::iter::once(PathElement::new(
            vec![
                (SegmentValue::Exact(0), 25.0),
                (SegmentValue::Exact(n), 25.0),
            ],
            BLACK.stroke_width(1),
        )))?
        .label("2.5 cm goal (3.2.1)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 12, y)], BLACK));
        t.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
        root.present()?;
        Ok(())
    })();
    match r {
        Ok(()) => svg,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"900\" height=\"60\"><text x=\"10\" y=\"30\">plot failed: {}</text></svg>",
            e.to_string().replace('<', "&lt;")
        ),
    }
}

/// Runs the experiment.
pub fn run(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = cfg.typed()?;
    p.validate()?;
    let (fe_params, mut task, gripper) =
        extraction_setup(p.seed, &p.extraction_overrides, "extraction_overrides")?;
    task.timing.physics_dt_s = p.physics_dt_s;
    let task_duration_s = {
        let t: rt::Params = ExperimentConfig::parse(rt::ENTRY.name, rt::TOML)?.typed()?;
        t.duration_s
    };
    let nominal = heavylift_model::load(&task.robot).map_err(|e| invalid("robot", e))?;
    let points = p.points();
    let mut results = Vec::with_capacity(points.len());
    for (i, pt) in points.iter().enumerate() {
        let k = pt.payload_error;
        let plant_model = nominal.with_payload(Inertia {
            mass: nominal.payload.mass * (1.0 + k * p.payload_error.mass_increase),
            com: nominal.payload.com + Vector3::from(p.payload_error.com_offset_m) * k,
            inertia_com: nominal.payload.inertia_com * (1.0 + k * p.payload_error.mass_increase),
        });
        let mut sensors = p.sensors.scaled(pt.sensor_error);
        sensors.encoder_resolution = if pt.encoder_counts > 0 {
            2.0 * std::f64::consts::PI / pt.encoder_counts as f64
        } else {
            0.0
        };
        let eval = evaluate_task(
            &fe_params,
            &task,
            task_duration_s,
            TaskConditions {
                plant_model: &plant_model,
                controller_model: &nominal,
                gripper,
                ship: sea_state_motion(pt.sea_state, &p.ship),
                sensors,
                preroll_s: p.preroll_s,
                on_measure: None,
                progress: (i as f64 / points.len() as f64, 1.0 / points.len() as f64),
            },
        )?;
        results.push(PointResult {
            point: *pt,
            max_tracking_m: eval.tracking.max_m,
            mean_tracking_m: eval.tracking.mean_m,
            range: eval
                .joints
                .iter()
                .map(|j| (j.range_error_pct_min, j.range_error_pct_max))
                .collect(),
            worst_abs: eval.worst_abs_range_error_pct(),
        });
    }
    crate::progress::report(1.0);

    let mut out = Outcome::new(ENTRY.name);
    let mut series = Series::new(
        "grid",
        &[
            "sea_state",
            "payload_error",
            "sensor_error",
            "encoder_counts",
            "max_tracking_error_m",
            "mean_tracking_error_m",
            "range_error_pct_min_j4",
            "range_error_pct_max_j4",
            "range_error_pct_min_j5",
            "range_error_pct_max_j5",
            "range_error_pct_min_j6",
            "range_error_pct_max_j6",
        ],
    );
    for r in &results {
        let l = r.point.label();
        out.metric(format!("max_tracking_error_m.{l}"), r.max_tracking_m, "m");
        out.metric(format!("mean_tracking_error_m.{l}"), r.mean_tracking_m, "m");
        out.metric(format!("worst_abs_range_error_pct.{l}"), r.worst_abs, "%");
        let mut row = vec![
            r.point.sea_state as f64,
            r.point.payload_error,
            r.point.sensor_error,
            r.point.encoder_counts as f64,
            r.max_tracking_m,
            r.mean_tracking_m,
        ];
        for (k, (a, b)) in r.range.iter().enumerate() {
            let j = JOINTS[k] + 1;
            out.metric(format!("range_error_pct_min.j{j}.{l}"), *a, "%");
            out.metric(format!("range_error_pct_max.j{j}.{l}"), *b, "%");
            row.push(*a);
            row.push(*b);
        }
        series.push(&row);
    }
    out.metric("grid_points", results.len() as f64, "count");
    out.series.push(series);
    // The baseline is friction-extraction's own run (with the hold): its acceptance holds.
    let fe_min = fe_params.checks.min_range_error_pct;
    for k in JOINTS {
        out.check(
            &format!("range_error_pct_min.j{}.baseline", k + 1),
            ">=",
            fe_min,
        );
    }
    out.check("max_tracking_error_m.baseline", "<", 0.025);
    out.plots.push(Plot {
        file: "disturbance_grid.svg".into(),
        caption: "Every grid point: the extracted friction models' worst |range error| per joint (top) and the representative task's tracking error (bottom)".into(),
        svg: bars_svg(&results),
    });
    let worst = results
        .iter()
        .skip(1)
        .max_by(|a, b| a.worst_abs.total_cmp(&b.worst_abs));
    if let Some(w) = worst {
        out.notes.push(format!(
            "Largest extraction error: {} ({:.1} % worst |range error|; baseline {:.1} %).",
            w.point.label(),
            w.worst_abs,
            results[0].worst_abs
        ));
    }
    out.notes.push(
        "Sea states scale ship-motion's sea-state-5 deck with the significant wave height (a linear ship response; crates/experiments/src/experiments/field/disturbance_study.rs).".into(),
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::common::testing::assert_err_names;

    fn params() -> Params {
        ExperimentConfig::parse(ENTRY.name, TOML)
            .unwrap()
            .typed()
            .unwrap()
    }

    #[test]
    fn embedded_toml_validates_and_names_bad_keys() {
        params().validate().unwrap();
        for (set, key) in [
            ("levels.sea_state=[0,7]", "levels.sea_state[1]"),
            ("levels.encoder_counts=[0,10]", "levels.encoder_counts[1]"),
            (
                "payload_error.mass_increase=2",
                "payload_error.mass_increase",
            ),
        ] {
            let mut c = ExperimentConfig::parse(ENTRY.name, TOML).unwrap();
            c.set(set).unwrap();
            let q: Params = c.typed().unwrap();
            assert_err_names(q.validate(), key);
        }
    }

    #[test]
    fn one_at_a_time_and_full_grids() {
        let mut p = params();
        p.levels = Levels {
            sea_state: vec![0, 3, 6],
            payload_error: vec![0.0, 1.0],
            sensor_error: vec![0.0, 1.0, 2.0],
            encoder_counts: vec![0, 4096],
        };
        let one = p.points();
        assert_eq!(one.len(), 1 + 2 + 1 + 2 + 1);
        assert_eq!(one[0].label(), "baseline");
        assert_eq!(one[1].label(), "ss3");
        // Each non-baseline point differs from the baseline in exactly one axis.
        for pt in &one[1..] {
            let d = [
                pt.sea_state != 0,
                pt.payload_error != 0.0,
                pt.sensor_error != 0.0,
                pt.encoder_counts != 0,
            ];
            assert_eq!(d.iter().filter(|x| **x).count(), 1, "{pt:?}");
        }
        p.grid = Grid::Full;
        let full = p.points();
        assert_eq!(full.len(), 3 * 2 * 3 * 2);
        assert_eq!(
            full.last().unwrap().label(),
            "ss6+payload1+sensors2+enc4096"
        );
    }

    #[test]
    fn sea_state_scales_the_ship_motion_deck() {
        let ship = params().ship;
        assert!(sea_state_motion(0, &ship).is_none());
        let s5 = sea_state_motion(5, &ship).unwrap().sea_state;
        assert_eq!(s5.roll_significant_rad, SEA_STATE_5.0);
        assert_eq!(s5.heave_significant_m, SEA_STATE_5.2);
        assert_eq!(s5.peak_period_s, 9.7);
        let s6 = sea_state_motion(6, &ship).unwrap().sea_state;
        assert!((s6.pitch_significant_rad / SEA_STATE_5.1 - 5.0 / 3.25).abs() < 1e-12);
        // Heights and periods never decrease with the sea state.
        for w in SEA_STATES.windows(2) {
            assert!(w[1].0 > w[0].0 && w[1].1 >= w[0].1);
        }
        sea_state_motion(6, &ship).unwrap().validate().unwrap();
    }
}
