//! `adept-horizontal-impact` (4.4.2, Figure 62) and `adept-vertical-impact` (4.4.3,
//! Figure 64): the single peg driven into a rigid object by a constant handle force under
//! the Table 10 laws.
//!
//! * Horizontal: a simulated 10 N force on the handle (sensor only, as the thesis's
//!   "simulated constant 10N force") for each contact gain of Table 10 (1, 0.5, 0.2, 0.1;
//!   user admittance 0.01 m/s/N, so the free-space approach speed is 0.1 m/s for all four).
//!   The object is a wall on a yielding mount that breaks away below 100 N (the workpiece
//!   the thesis's "rigid body" was mounted to tipped under the 100 N of k = 0.1); the lower
//!   gains never load it near its breakaway.
//! * Vertical: a 5 N weight hung on the handle (read by the handle sensor *and* acting on
//!   the arm, `plant.apply_handle_wrench`), k = 0.2, onto a rigid plate. Joint 3 alone
//!   carries the force: the contact force approaches the law's balance with the time
//!   constant `1/(K_P3·K_A)` = 1/(160 N/m · 0.002 m/(s·N)) = 3.1 s
//!   (`force_time_constant_s`) once joint 3 slides, after joint-3 stiction has been wound
//!   through — 4.4.3's "much slower rate" than horizontally — so the run lasts 20 s. With
//!   the feed-forward firing on `sgn(q̇)` of joint 3's creep against the plate (no velocity
//!   dead band) the force instead climbs in 5.2 N stick-slip stairs and never settles (16-29
//!   N over 40 s); `ControllerConfig::ADEPT_FEEDFORWARD_DEADBAND` explains the dead band.
//!
//! Times (`impact_time_s`) are counted from the push (`timing.settle_s`). Metrics use the
//! plant's true contact force of the object on the peg, projected on the
//! push direction (reversed, so pressing is positive), sampled at the 200 Hz control rate
//! like the thesis's JR3 data; `bounces_physics` and `impact_peak_force_n` use every
//! physics step.

use heavylift_sim::scenes::{FlatWingParams, PegHoleParams, TippingWallParams};
use heavylift_sim::{ContactParams, Environment, SamplingParams};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

pub use super::params::PushParams;
use super::params::{
    in_range, invalid, keyed, positive, validate_contact, validate_run_blocks, ControllerParams,
    PayloadMass, PlacementParams, PlantOptions, RunSettings, TimingParams,
};
use super::rig::{failed, mating_rotation_down, run, RunRecord, Sample};
use super::scene::{
    chart, contact_model, error_pct, first_time, load_robot, mean_from, oscillation_index,
    payload_rig, peg_geometry, plot, run_notes, series,
};
use crate::metrics;
use crate::plot::PlotSeries;
use crate::registry::{ExperimentEntry, RunError};
use crate::{ExperimentConfig, Outcome};

/// The embedded TOML of `adept-horizontal-impact`.
pub const HORIZONTAL_TOML: &str =
    include_str!("../../../../../experiments/adept-horizontal-impact.toml");
/// The embedded TOML of `adept-vertical-impact`.
pub const VERTICAL_TOML: &str =
    include_str!("../../../../../experiments/adept-vertical-impact.toml");

/// Registry entry of `adept-horizontal-impact`.
pub const HORIZONTAL_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-horizontal-impact",
    section: "4.4.2",
    title: "AdeptOne: 10 N horizontal push of the peg into a rigid object, contact gains 1-0.1",
    toml: HORIZONTAL_TOML,
    run: run_horizontal,
};

/// Registry entry of `adept-vertical-impact`.
pub const VERTICAL_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-vertical-impact",
    section: "4.4.3",
    title: "AdeptOne: a 5 N weight on the handle lowers the peg onto a rigid plate (k = 0.2)",
    toml: VERTICAL_TOML,
    run: run_vertical,
};

/// How the metrics are read from a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpactMetrics {
    /// The steady force is the mean over the last `steady_window_s` of a run, s. Range
    /// (0, duration − settle). Default 1.
    pub steady_window_s: f64,
    /// Contact is made when the pressing force exceeds this, N. Range (0, 100]. Default 0.5.
    pub contact_on_n: f64,
    /// ... and lost when it falls below this, N. Range [0, contact_on_n). Default 0.05.
    pub contact_off_n: f64,
    /// Settling band around the steady force, % of it. Range (0, 100]. Default 5.
    pub settle_band_pct: f64,
}

impl ImpactMetrics {
    fn validate(&self, t: &TimingParams) -> Result<(), crate::ConfigError> {
        in_range(
            "metrics.steady_window_s",
            self.steady_window_s,
            1e-3,
            t.duration_s - t.settle_s,
        )?;
        in_range("metrics.contact_on_n", self.contact_on_n, 1e-6, 100.0)?;
        if !(self.contact_off_n.is_finite()
            && self.contact_off_n >= 0.0
            && self.contact_off_n < self.contact_on_n)
        {
            return Err(invalid(
                "metrics.contact_off_n",
                "must be in [0, contact_on_n)",
            ));
        }
        in_range("metrics.settle_band_pct", self.settle_band_pct, 1e-6, 100.0)
    }
}

/// The horizontal object: a wall on a yielding mount, `gap_m` in front of the peg.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallObject {
    /// Gap between the peg's side and the wall face at the start, m. Range (0, 0.2].
    /// Default 0.03 ("several centimeters away").
    pub gap_m: f64,
    /// Heading of the push and of the wall normal in the base xy plane, from base +x, deg.
    /// Range [-180, 180]. Default 0.
    pub heading_deg: f64,
    /// The wall and its mount (sim `TippingWallParams`; the mount axis is the push
    /// direction).
    pub wall: TippingWallParams,
}

/// The vertical object: a plate `gap_m` below the peg tip.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateObject {
    /// Gap between the peg tip and the plate at the start, m. Range (0, 0.1]. Default 0.02.
    pub gap_m: f64,
    /// The plate (sim `FlatWingParams`: chord and length across, thickness down).
    pub plate: FlatWingParams,
}

/// Pass limits of the impact experiments.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpactChecks {
    /// Largest accepted |steady − F/k| / (F/k) against the thesis's value, %. Range (0, 100].
    /// Default 5.
    pub thesis_tolerance_pct: f64,
    /// The mount "tipped" when it moved more than this, m. Range (0, 0.01]. Default 1e-4.
    pub tip_travel_m: f64,
}

impl ImpactChecks {
    fn validate(&self) -> Result<(), crate::ConfigError> {
        in_range(
            "checks.thesis_tolerance_pct",
            self.thesis_tolerance_pct,
            1e-9,
            100.0,
        )?;
        in_range("checks.tip_travel_m", self.tip_travel_m, 1e-9, 0.01)
    }
}

/// The peg payload of Table 16 (payload 1).
pub fn default_peg_mass() -> PayloadMass {
    PayloadMass {
        mass_kg: 2.09,
        com_below_sensor_m: 0.03,
        axial_inertia_kg_m2: 0.08936,
        lateral_inertia_kg_m2: 0.047,
        mount_offset_m: 0.01,
        lumped_points: 0,
    }
}

/// The default peg and hole (sim defaults: Ø 25.4 mm, 40 mm long, 0.3 mm clearance, 3 mm
/// chamfer).
pub fn default_peg() -> PegHoleParams {
    PegHoleParams {
        sampling: SamplingParams {
            max_spacing_m: 0.005,
            circle_points: 16,
        },
        ..PegHoleParams::default()
    }
}

/// The peg tip centre (payload frame `(0, peg length, 0)`) of a sample, base frame.
pub fn peg_tip(s: &Sample, peg: &PegHoleParams) -> Point3<f64> {
    s.payload_world * Point3::new(0.0, peg.peg_length_m, 0.0)
}

fn default_placement() -> PlacementParams {
    PlacementParams {
        endpoint_start_m: [0.45, 0.35, 0.72],
        yaw_start_rad: 0.0,
        q_guess: vec![0.0, 1.5, 0.01, 0.0],
    }
}

/// Every parameter of `adept-horizontal-impact`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HorizontalParams {
    /// Seed of the sensor noise (inert while the noise levels are 0). Default 1.
    pub seed: u64,
    /// Robot file. Default `adept-one`.
    pub robot: String,
    /// Contact gains `k_contact` of Table 10, each in (0, 1]. Metrics are suffixed `.kN`
    /// (`k1`, `k0.5`, ...). Default [1, 0.5, 0.2, 0.1].
    pub contact_gains: Vec<f64>,
    /// Timing of each run.
    pub timing: TimingParams,
    /// The law (user admittance, dead bands, feed-forward).
    pub controller: ControllerParams,
    /// Plant options.
    pub plant: PlantOptions,
    /// The push.
    pub push: PushParams,
    /// Payload mass properties and mounting.
    pub payload: PayloadMass,
    /// Peg geometry (the hole fields are unused here).
    pub peg: PegHoleParams,
    /// Penalty contact.
    pub contact: ContactParams,
    /// Start pose.
    pub placement: PlacementParams,
    /// The object.
    pub object: WallObject,
    /// Metric settings.
    pub metrics: ImpactMetrics,
    /// Pass limits.
    pub checks: ImpactChecks,
}

impl Default for HorizontalParams {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "adept-one".into(),
            contact_gains: vec![1.0, 0.5, 0.2, 0.1],
            timing: TimingParams::adept(1e-4, 20.0),
            controller: ControllerParams::default(),
            plant: PlantOptions::default(),
            push: PushParams {
                force_n: 10.0,
                ramp_s: 0.0,
            },
            payload: default_peg_mass(),
            peg: default_peg(),
            contact: ContactParams::adept_peg(),
            placement: default_placement(),
            object: WallObject {
                gap_m: 0.03,
                heading_deg: 0.0,
                wall: TippingWallParams {
                    mount: heavylift_sim::SlidingMountParams {
                        mass_kg: 20.0,
                        breakaway_force_n: 90.0,
                        sliding_force_n: 75.5,
                        ..Default::default()
                    },
                    ..TippingWallParams::default()
                },
            },
            metrics: ImpactMetrics {
                steady_window_s: 1.0,
                contact_on_n: 0.5,
                contact_off_n: 0.05,
                settle_band_pct: 5.0,
            },
            checks: ImpactChecks {
                thesis_tolerance_pct: 5.0,
                tip_travel_m: 1e-3,
            },
        }
    }
}

impl HorizontalParams {
    /// The settings of the run with contact gain `k`.
    fn settings(&self, k: f64) -> RunSettings {
        RunSettings::new(self.seed, k, self.timing, self.controller, self.plant)
    }

    /// The push direction, base frame (`object.heading_deg` in the xy plane).
    fn direction(&self) -> Vector3<f64> {
        let h = self.object.heading_deg.to_radians();
        Vector3::new(h.cos(), h.sin(), 0.0)
    }

    /// Checks every field that does not need the robot.
    pub fn validate(&self) -> Result<(), crate::ConfigError> {
        if self.contact_gains.is_empty() || self.contact_gains.len() > 8 {
            return Err(invalid("contact_gains", "needs 1..=8 gains"));
        }
        for (i, k) in self.contact_gains.iter().enumerate() {
            in_range(&format!("contact_gains[{i}]"), *k, 1e-3, 1.0)?;
        }
        validate_run_blocks(&self.timing, &self.controller, &self.plant)?;
        self.push.validate()?;
        self.payload.validate()?;
        keyed("peg", self.peg.validate())?;
        validate_contact(&self.contact)?;
        in_range("object.gap_m", self.object.gap_m, 1e-6, 0.2)?;
        in_range("object.heading_deg", self.object.heading_deg, -180.0, 180.0)?;
        keyed("object.wall", self.object.wall.validate())?;
        self.metrics.validate(&self.timing)?;
        self.checks.validate()
    }
}

/// Label of a contact gain in metric names: `k1`, `k0.5`, `k0.2`, `k0.1`.
pub fn gain_label(k: f64) -> String {
    format!("k{k}")
}

/// Per-run results of an impact.
struct ImpactResult {
    rec: RunRecord,
    /// Pressing force along the push (200 Hz).
    force: Vec<f64>,
    /// Endpoint and reference position along the push from the start, m.
    along: Vec<(f64, f64)>,
    /// The object's face along the push from the start endpoint, m.
    face_m: f64,
    lumped: usize,
}

impl ImpactResult {
    /// The result of the run `rec` pushing along `dir` onto the object face `face_m` ahead
    /// of the start endpoint, with `lumped` points making the contact stiffness.
    fn new(rec: RunRecord, dir: &Vector3<f64>, face_m: f64, lumped: usize) -> Self {
        let force = pressing(&rec, dir);
        let along = positions_along(&rec, dir);
        Self {
            rec,
            force,
            along,
            face_m,
            lumped,
        }
    }
}

/// The metrics of one impact run, recorded under `suffix` (e.g. `.k0.2` or ``).
#[allow(clippy::too_many_arguments)]
fn impact_metrics(
    out: &mut Outcome,
    suffix: &str,
    r: &ImpactResult,
    dir: &Vector3<f64>,
    m: &ImpactMetrics,
    timing: &TimingParams,
    law: &ControllerParams,
    f_user: f64,
    k: f64,
) -> (f64, f64) {
    let rec = &r.rec;
    let t: Vec<f64> = rec.samples.iter().map(|s| s.t).collect();
    let end = timing.duration_s;
    let steady = mean_from(rec, end - m.steady_window_s, |s| -s.contact_force.dot(dir));
    let expected_law = law.steady_contact_force(f_user, k);
    let expected_thesis = f_user / k;
    let impact = first_time(rec, m.contact_on_n, |s| -s.contact_force.dot(dir));
    let bounces = metrics::count_contact_losses(&r.force, m.contact_on_n, m.contact_off_n);
    let phys: Vec<f64> = rec.physics.iter().map(|(_, f)| -f.dot(dir)).collect();
    let bounces_phys = metrics::count_contact_losses(&phys, m.contact_on_n, m.contact_off_n);
    let peak = metrics::max(&r.force);
    let peak_phys = metrics::max(&phys);
    let overshoot = (100.0 * (peak - steady) / steady).max(0.0);
    let band = m.settle_band_pct / 100.0 * steady;
    let settle = metrics::settling_time(&t, &r.force, steady, band) - impact;
    let osc = oscillation_index(&r.force, steady);
    // Approach speed just before the first contact, and travel after it.
    let i_imp = rec.samples.iter().position(|s| s.t >= impact);
    let speed = i_imp
        .and_then(|i| i.checked_sub(1))
        .and_then(|i| {
            let a = rec.samples.get(i.checked_sub(1)?)?;
            let b = rec.samples.get(i)?;
            Some((b.endpoint - a.endpoint).dot(dir) / (b.t - a.t))
        })
        .unwrap_or(f64::NAN);
    let travel = i_imp
        .and_then(|i| {
            let a = rec.samples.get(i)?;
            let b = rec.samples.last()?;
            Some((b.endpoint - a.endpoint).dot(dir))
        })
        .unwrap_or(f64::NAN);
    let mount = rec
        .samples
        .iter()
        .map(|s| s.mount_displacement_m.abs())
        .fold(0.0, f64::max);
    let ref_inside = rec
        .samples
        .last()
        .map(|s| (s.desired - rec.samples[0].endpoint).dot(dir) - r.face_m)
        .unwrap_or(f64::NAN);
    out.metric(format!("steady_contact_force_n{suffix}"), steady, "N");
    out.metric(
        format!("expected_contact_force_n{suffix}"),
        expected_thesis,
        "N",
    );
    out.metric(format!("law_contact_force_n{suffix}"), expected_law, "N");
    out.metric(
        format!("steady_error_pct{suffix}"),
        error_pct(steady, expected_thesis),
        "%",
    );
    out.metric(
        format!("law_error_pct{suffix}"),
        error_pct(steady, expected_law),
        "%",
    );
    out.metric(format!("bounces{suffix}"), bounces as f64, "count");
    out.metric(
        format!("bounces_physics{suffix}"),
        bounces_phys as f64,
        "count",
    );
    out.metric(format!("overshoot_pct{suffix}"), overshoot, "%");
    out.metric(format!("oscillation_index{suffix}"), osc, "1");
    out.metric(format!("peak_contact_force_n{suffix}"), peak, "N");
    out.metric(format!("impact_peak_force_n{suffix}"), peak_phys, "N");
    out.metric(
        format!("impact_time_s{suffix}"),
        impact - timing.settle_s,
        "s",
    );
    out.metric(format!("impact_speed_m_s{suffix}"), speed, "m/s");
    out.metric(format!("settling_time_s{suffix}"), settle, "s");
    out.metric(format!("post_contact_travel_m{suffix}"), travel, "m");
    out.metric(format!("mount_travel_m{suffix}"), mount, "m");
    out.metric(
        format!("reference_inside_object_m{suffix}"),
        ref_inside,
        "m",
    );
    out.metric(format!("lumped_points{suffix}"), r.lumped as f64, "count");
    (steady, mount)
}

/// The pressing force along `dir` at each control sample.
fn pressing(rec: &RunRecord, dir: &Vector3<f64>) -> Vec<f64> {
    rec.samples
        .iter()
        .map(|s| -s.contact_force.dot(dir))
        .collect()
}

fn positions_along(rec: &RunRecord, dir: &Vector3<f64>) -> Vec<(f64, f64)> {
    let p0 = rec
        .samples
        .first()
        .map(|s| s.endpoint)
        .unwrap_or_else(Vector3::zeros);
    rec.samples
        .iter()
        .map(|s| ((s.endpoint - p0).dot(dir), (s.desired - p0).dot(dir)))
        .collect()
}

fn run_horizontal_one(
    p: &HorizontalParams,
    base: &heavylift_model::Model,
    k: f64,
    progress: (f64, f64),
) -> Result<(ImpactResult, Vector3<f64>), RunError> {
    let h = p.object.heading_deg.to_radians();
    let dir = p.direction();
    let mut geometry = peg_geometry(&p.peg)?;
    let rig = payload_rig(base, &p.payload, &p.placement, &mut geometry, &dir)?;
    // The wall face: the peg's side plus the gap along the push, centred on the peg's
    // mid-height.
    let mid = rig.payload_start * Point3::new(0.0, 0.5 * p.peg.peg_length_m, 0.0);
    let face = mid.coords + dir * (0.5 * p.peg.peg_diameter_m + p.object.gap_m);
    let wall_pose = Isometry3::from_parts(
        Translation3::from(face),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), h),
    );
    let solid = keyed("object.wall", p.object.wall.build(wall_pose))?;
    let contact = contact_model(Environment::new().with(solid), geometry, p.contact)?;
    let face_m = (face - rig.endpoint_start.translation.vector).dot(&dir);
    let mut script = p.push.script(p.timing.settle_s, dir);
    let rec = run(
        rig.spec(contact, p.settings(k), true),
        &mut script,
        progress,
    )?;
    Ok((ImpactResult::new(rec, &dir, face_m, rig.lumped_points), dir))
}

fn impact_plots(
    fig: &str,
    label: &str,
    r: &ImpactResult,
    f_user: f64,
    steady_expected: f64,
) -> Vec<crate::Plot> {
    let t: Vec<f64> = r.rec.samples.iter().map(|s| s.t).collect();
    let user: Vec<(f64, f64)> = r
        .rec
        .samples
        .iter()
        .map(|s| (s.t, s.user_base.force.norm()))
        .collect();
    let contact: Vec<(f64, f64)> = t.iter().copied().zip(r.force.iter().copied()).collect();
    let forces = chart(
        &format!("{fig}: user and contact force along the push ({label})"),
        "time (s)",
        "force (N)",
        vec![
            PlotSeries::line("user force on the handle", user),
            PlotSeries::line("contact force (object on the peg)", contact),
        ],
        vec![(
            format!("F_user/k = {steady_expected:.1} N"),
            steady_expected,
        )],
    );
    let actual: Vec<(f64, f64)> = t.iter().copied().zip(r.along.iter().map(|a| a.0)).collect();
    let reference: Vec<(f64, f64)> = t.iter().copied().zip(r.along.iter().map(|a| a.1)).collect();
    let positions = chart(
        &format!("{fig}: actual and reference endpoint along the push ({label})"),
        "time (s)",
        "position along the push from the start (m)",
        vec![
            PlotSeries::line("actual endpoint", actual),
            PlotSeries::line("reference (FK of q_des)", reference),
        ],
        vec![("object face (peg side)".into(), r.face_m)],
    );
    let _ = f_user;
    let file_label = label.replace(['=', ' '], "");
    vec![
        plot(
            &format!(
                "{}_forces_{file_label}.svg",
                fig.to_lowercase().replace(' ', "")
            ),
            &format!("{fig} (forces, {label}): the contact force settles at F/k"),
            &forces,
        ),
        plot(
            &format!(
                "{}_positions_{file_label}.svg",
                fig.to_lowercase().replace(' ', "")
            ),
            &format!("{fig} (positions, {label}): the reference ends inside the object"),
            &positions,
        ),
    ]
}

/// Runs `adept-horizontal-impact`.
pub fn run_horizontal(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: HorizontalParams = config.typed()?;
    p.validate()?;
    let base = load_robot(&p.robot)?;
    let mut out = Outcome::new("adept-horizontal-impact");
    let n = p.contact_gains.len() as f64;
    let mut results = Vec::new();
    for (i, &k) in p.contact_gains.iter().enumerate() {
        let (r, dir) = run_horizontal_one(&p, &base, k, (i as f64 / n, 1.0 / n))?;
        let label = gain_label(k);
        let suffix = format!(".{label}");
        let (steady, mount) = impact_metrics(
            &mut out,
            &suffix,
            &r,
            &dir,
            &p.metrics,
            &p.timing,
            &p.controller,
            p.push.force_n,
            k,
        );
        out.flag(format!("tipped{suffix}"), mount > p.checks.tip_travel_m);
        out.notes.extend(run_notes(&label, &r.rec));
        let _ = steady;
        results.push((k, r));
    }
    for (k, r) in &results {
        let label = gain_label(*k);
        out.check(
            &format!("steady_error_pct.{label}"),
            "<",
            p.checks.thesis_tolerance_pct,
        );
        out.plots.extend(impact_plots(
            "Fig62",
            &format!("k={k}"),
            r,
            p.push.force_n,
            p.push.force_n / k,
        ));
        let (f, along) = (&r.force, &r.along);
        out.series.push(series(
            &format!("horizontal_impact_{label}"),
            &r.rec,
            &[
                "pressing_force_along_push_n",
                "endpoint_along_push_m",
                "reference_along_push_m",
                "mount_displacement_m",
            ],
            |i, s| {
                vec![
                    f.get(i).copied().unwrap_or(f64::NAN),
                    along.get(i).map(|a| a.0).unwrap_or(f64::NAN),
                    along.get(i).map(|a| a.1).unwrap_or(f64::NAN),
                    s.mount_displacement_m,
                ]
            },
        ));
    }
    // The thesis's observation: k = 1 oscillates and bounces, k = 0.2 does not.
    let get = |m: &str| {
        out.metrics
            .get(m)
            .and_then(|v| v.as_f64())
            .unwrap_or(f64::NAN)
    };
    if p.contact_gains.contains(&1.0) && p.contact_gains.contains(&0.2) {
        let (b1, b2) = (get("bounces.k1"), get("bounces.k0.2"));
        let (o1, o2) = (get("oscillation_index.k1"), get("oscillation_index.k0.2"));
        let pass = b1 > b2 || o1 > o2;
        out.check_custom(
            "k1 oscillates or bounces more than k0.2 (oscillation_index.k1 - oscillation_index.k0.2 > 0 or bounces.k1 > bounces.k0.2)",
            o1 - o2,
            ">",
            0.0,
            pass,
        );
    }
    if p.contact_gains.contains(&0.1) {
        out.check_flag("tipped.k0.1", true);
    }
    for k in p.contact_gains.iter().filter(|k| **k >= 0.2) {
        out.check_flag(&format!("tipped.{}", gain_label(*k)), false);
    }
    out.notes.push(format!(
        "object: a wall on a mount that breaks away at {} N and slides at {} N (thesis: the \
         100 N of k = 0.1 tipped the workpiece; value chosen below 100 N), travel ±{} mm",
        p.object.wall.mount.breakaway_force_n,
        p.object.wall.mount.sliding_force_n,
        1e3 * p.object.wall.mount.max_travel_m
    ));
    out.notes.push(format!(
        "steady force: mean of the true contact force along the push over the last {} s; the \
         law's own balance with the {} N dead band is F_c = (F_u - w)/k + w (law_contact_force_n)",
        p.metrics.steady_window_s, p.controller.force_deadband_n
    ));
    crate::progress::report(1.0);
    Ok(out)
}

/// Every parameter of `adept-vertical-impact`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalParams {
    /// Seed of the sensor noise (inert while the noise levels are 0). Default 1.
    pub seed: u64,
    /// Robot file. Default `adept-one`.
    pub robot: String,
    /// Contact gain `k_contact`, (0, 1]. Default 0.2 (Figure 64, "k_user = 5").
    pub contact_gain: f64,
    /// Timing.
    pub timing: TimingParams,
    /// The law.
    pub controller: ControllerParams,
    /// Plant options (the weight acts on the arm: `apply_handle_wrench = true`).
    pub plant: PlantOptions,
    /// The weight on the handle (force pointing down).
    pub push: PushParams,
    /// Payload mass properties and mounting.
    pub payload: PayloadMass,
    /// Peg geometry (the hole fields are unused).
    pub peg: PegHoleParams,
    /// Penalty contact.
    pub contact: ContactParams,
    /// Start pose.
    pub placement: PlacementParams,
    /// The plate.
    pub object: PlateObject,
    /// Metric settings.
    pub metrics: ImpactMetrics,
    /// Pass limits.
    pub checks: VerticalChecks,
}

/// Pass limits of the vertical impact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalChecks {
    /// Largest accepted |steady − F/k| / (F/k) against the thesis's value, %. Range (0, 100].
    /// Default 5.
    pub thesis_tolerance_pct: f64,
}

impl Default for VerticalParams {
    fn default() -> Self {
        let h = HorizontalParams::default();
        Self {
            seed: 1,
            robot: "adept-one".into(),
            contact_gain: 0.2,
            timing: TimingParams {
                duration_s: 20.0,
                ..h.timing
            },
            controller: h.controller,
            plant: PlantOptions {
                apply_handle_wrench: true,
                ..h.plant
            },
            push: PushParams {
                force_n: 5.0,
                ramp_s: 0.0,
            },
            payload: h.payload,
            peg: h.peg,
            contact: h.contact,
            placement: PlacementParams {
                endpoint_start_m: [0.45, 0.35, 0.772],
                ..h.placement
            },
            object: PlateObject {
                gap_m: 0.02,
                plate: FlatWingParams {
                    chord_m: 0.2,
                    length_m: 0.2,
                    thickness_m: 0.02,
                },
            },
            metrics: h.metrics,
            checks: VerticalChecks {
                thesis_tolerance_pct: 5.0,
            },
        }
    }
}

impl VerticalParams {
    /// The settings of the run.
    fn settings(&self) -> RunSettings {
        RunSettings::new(
            self.seed,
            self.contact_gain,
            self.timing,
            self.controller,
            self.plant,
        )
    }

    /// Checks every field that does not need the robot.
    pub fn validate(&self) -> Result<(), crate::ConfigError> {
        self.settings().validate()?;
        self.push.validate()?;
        self.payload.validate()?;
        keyed("peg", self.peg.validate())?;
        validate_contact(&self.contact)?;
        in_range("object.gap_m", self.object.gap_m, 1e-6, 0.1)?;
        keyed("object.plate", self.object.plate.validate())?;
        positive("object.plate.thickness_m", self.object.plate.thickness_m)?;
        self.metrics.validate(&self.timing)?;
        in_range(
            "checks.thesis_tolerance_pct",
            self.checks.thesis_tolerance_pct,
            1e-9,
            100.0,
        )
    }
}

/// Runs `adept-vertical-impact`.
pub fn run_vertical(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: VerticalParams = config.typed()?;
    p.validate()?;
    let base = load_robot(&p.robot)?;
    let dir = Vector3::new(0.0, 0.0, -1.0);
    let mut geometry = peg_geometry(&p.peg)?;
    let rig = payload_rig(&base, &p.payload, &p.placement, &mut geometry, &dir)?;
    let tip = rig.payload_start * Point3::new(0.0, p.peg.peg_length_m, 0.0);
    let surface = tip.coords + dir * p.object.gap_m;
    let plate_pose = Isometry3::from_parts(Translation3::from(surface), mating_rotation_down(0.0));
    let solid = keyed("object.plate", p.object.plate.build(plate_pose))?;
    let contact = contact_model(Environment::new().with(solid), geometry, p.contact)?;
    let face_m = (surface - rig.endpoint_start.translation.vector).dot(&dir);
    let mut script = p.push.script(p.timing.settle_s, dir);
    let rec = run(
        rig.spec(contact, p.settings(), true),
        &mut script,
        (0.0, 1.0),
    )
    .map_err(|e| match e {
        RunError::Failed(m) => failed("vertical impact", m),
        e => e,
    })?;
    let r = ImpactResult::new(rec, &dir, face_m, rig.lumped_points);
    let mut out = Outcome::new("adept-vertical-impact");
    impact_metrics(
        &mut out,
        "",
        &r,
        &dir,
        &p.metrics,
        &p.timing,
        &p.controller,
        p.push.force_n,
        p.contact_gain,
    );
    // Joint 3 alone carries the vertical force: in contact q3_des moves at K_A·(F* − F) and
    // F follows K_P3·q3_des, so F approaches F* with the time constant 1/(K_P3·K_A) once the
    // joint slides (4.4.3's "much slower rate"; horizontally the joint-1/2 loops are stiffer).
    let cfg = super::rig::controller_config(&p.controller, p.contact_gain);
    let k_a = cfg.admittance.translational[2];
    let tau = cfg
        .joints
        .get(2)
        .map(|j| 1.0 / (j.pid.kp * k_a))
        .unwrap_or(f64::NAN);
    out.metric("force_time_constant_s", tau, "s");
    out.check("steady_error_pct", "<", p.checks.thesis_tolerance_pct);
    out.notes.extend(run_notes("vertical", &r.rec));
    out.notes.push(
        "the 5 N weight acts on the handle sensor and physically on the arm \
         (plant.apply_handle_wrench); the steady contact force is set by the law's balance of \
         the two sensor readings either way"
            .into(),
    );
    let f = p.push.force_n / p.contact_gain;
    out.plots.extend(impact_plots(
        "Fig64",
        &format!("k={}", p.contact_gain),
        &r,
        p.push.force_n,
        f,
    ));
    out.series.push(series(
        "vertical_impact",
        &r.rec,
        &[
            "pressing_force_down_n",
            "endpoint_down_m",
            "reference_down_m",
        ],
        |i, _| {
            vec![
                r.force.get(i).copied().unwrap_or(f64::NAN),
                r.along.get(i).map(|a| a.0).unwrap_or(f64::NAN),
                r.along.get(i).map(|a| a.1).unwrap_or(f64::NAN),
            ]
        },
    ));
    crate::progress::report(1.0);
    Ok(out)
}
