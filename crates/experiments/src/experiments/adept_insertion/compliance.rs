//! The open-loop compliance experiments of 4.4.5 with the single peg and k = 0.2:
//!
//! * `adept-chamfer-insertion` (4.4.5.1, Figures 65-67): a constant downward handle force
//!   moves the peg, offset sideways from the hole axis, onto the 3 mm 45° chamfer; the
//!   chamfer's reaction moves the desired position sideways into the 0.3 mm-clearance hole
//!   and the peg slides to the bottom.
//! * `adept-corner-settling` (4.4.5.2, Figures 68-70): a 10 N horizontal handle force at 45°
//!   to a wall; the peg hits the wall, slides along it into a concave corner and stops; the
//!   contact force settles at `k_U` = 5 times the user force, opposite to it.
//!
//! Success is geometric (see [`ChamferSuccess`], [`CornerSuccess`]); forces are the plant's
//! true contact forces on the peg.

use heavylift_sim::scenes::{CornerWallParams, PegHoleParams};
use heavylift_sim::{ContactParams, Environment};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::impact::{default_peg, default_peg_mass, peg_tip};
use super::params::{
    in_range, keyed, validate_contact, ControllerParams, PayloadMass, PlacementParams,
    PlantOptions, PushParams, RunSettings, TimingParams,
};
use super::rig::{mating_rotation_down, run, RunRecord, Sample};
use super::scene::{
    chart, contact_model, error_pct, first_time, force_magnitudes_chart, holds_from, load_robot,
    mean_from, over_time, payload_rig, peg_geometry, plot, run_notes, series, top_view_chart,
};
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome};

/// The embedded TOML of `adept-chamfer-insertion`.
pub const CHAMFER_TOML: &str =
    include_str!("../../../../../experiments/adept-chamfer-insertion.toml");
/// The embedded TOML of `adept-corner-settling`.
pub const CORNER_TOML: &str = include_str!("../../../../../experiments/adept-corner-settling.toml");

/// Registry entry of `adept-chamfer-insertion`.
pub const CHAMFER_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-chamfer-insertion",
    section: "4.4.5.1",
    title: "AdeptOne: the peg pushed down onto the chamfer slides sideways into the hole (k = 0.2)",
    toml: CHAMFER_TOML,
    run: run_chamfer,
};

/// Registry entry of `adept-corner-settling`.
pub const CORNER_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-corner-settling",
    section: "4.4.5.2",
    title: "AdeptOne: 10 N at 45° into a wall; the peg slides into the corner, contact = 5 × user",
    toml: CORNER_TOML,
    run: run_corner,
};

// ---------------------------------------------------------------------------------------
// adept-chamfer-insertion
// ---------------------------------------------------------------------------------------

/// Where the hole is relative to the peg at the start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HolePlacement {
    /// Height of the peg tip above the hole's top surface at the start, m. Range (0, 0.1].
    /// Default 0.01.
    pub gap_m: f64,
    /// Horizontal offset of the hole axis from the peg axis, m. Range [0, 0.02]. Default
    /// 0.002 (inside the 3 mm chamfer: the peg's rim lands on it).
    pub offset_m: f64,
    /// Direction of that offset in the base xy plane, from base +x, deg. Range [-180, 180].
    /// Default 0.
    pub offset_heading_deg: f64,
}

/// Geometric success of the chamfer insertion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamferSuccess {
    /// The peg is inserted when its tip is within this of the hole bottom, m. Range
    /// (0, hole depth). Default 0.001.
    pub depth_tolerance_m: f64,
    /// ... and its axis within the radial clearance plus this of the hole axis, m. Range
    /// [0, 0.005]. Default 2e-4 (penalty-contact overlap).
    pub lateral_tolerance_m: f64,
}

/// Pass limits of the chamfer insertion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamferChecks {
    /// Largest accepted time from the chamfer impact to the peg at the bottom, s. Range
    /// (0, 60]. Default 1.5 (twice the thesis's ~0.75 s, Figure 67: impact just after 1 s,
    /// bottom at ~1.75 s).
    pub max_impact_to_bottom_s: f64,
}

/// Every parameter of `adept-chamfer-insertion`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamferParams {
    /// Seed of the sensor noise (inert while the noise levels are 0). Default 1.
    pub seed: u64,
    /// Robot file. Default `adept-one`.
    pub robot: String,
    /// Contact gain `k_contact`, (0, 1]. Default 0.2 (4.4.5.1).
    pub contact_gain: f64,
    /// Timing.
    pub timing: TimingParams,
    /// Controller settings.
    pub controller: ControllerParams,
    /// Plant options.
    pub plant: PlantOptions,
    /// The downward push.
    pub push: PushParams,
    /// Payload mass properties and mounting.
    pub payload: PayloadMass,
    /// Peg and hole.
    pub peg: PegHoleParams,
    /// Penalty contact.
    pub contact: ContactParams,
    /// Start pose.
    pub placement: PlacementParams,
    /// The hole relative to the peg.
    pub hole: HolePlacement,
    /// Success.
    pub success: ChamferSuccess,
    /// Pass limits.
    pub checks: ChamferChecks,
}

impl Default for ChamferParams {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "adept-one".into(),
            contact_gain: 0.2,
            timing: TimingParams::adept(5e-5, 5.0),
            controller: ControllerParams::default(),
            plant: PlantOptions::default(),
            push: PushParams {
                force_n: 5.0,
                ramp_s: 0.0,
            },
            payload: PayloadMass {
                lumped_points: 1,
                ..default_peg_mass()
            },
            peg: default_peg(),
            contact: ContactParams::adept_peg(),
            placement: PlacementParams {
                endpoint_start_m: [0.45, 0.35, 0.772],
                yaw_start_rad: 0.0,
                q_guess: vec![0.0, 1.5, 0.01, 0.0],
            },
            hole: HolePlacement {
                gap_m: 0.01,
                offset_m: 0.002,
                offset_heading_deg: 0.0,
            },
            success: ChamferSuccess {
                depth_tolerance_m: 0.001,
                lateral_tolerance_m: 2e-4,
            },
            checks: ChamferChecks {
                max_impact_to_bottom_s: 1.5,
            },
        }
    }
}

impl ChamferParams {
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
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.settings().validate()?;
        self.push.validate()?;
        self.payload.validate()?;
        keyed("peg", self.peg.validate())?;
        validate_contact(&self.contact)?;
        in_range("hole.gap_m", self.hole.gap_m, 1e-6, 0.1)?;
        in_range("hole.offset_m", self.hole.offset_m, 0.0, 0.02)?;
        in_range(
            "hole.offset_heading_deg",
            self.hole.offset_heading_deg,
            -180.0,
            180.0,
        )?;
        in_range(
            "success.depth_tolerance_m",
            self.success.depth_tolerance_m,
            1e-6,
            self.peg.hole_depth_m,
        )?;
        in_range(
            "success.lateral_tolerance_m",
            self.success.lateral_tolerance_m,
            0.0,
            0.005,
        )?;
        in_range(
            "checks.max_impact_to_bottom_s",
            self.checks.max_impact_to_bottom_s,
            1e-6,
            60.0,
        )
    }
}

/// Runs `adept-chamfer-insertion`.
pub fn run_chamfer(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: ChamferParams = config.typed()?;
    p.validate()?;
    let base = load_robot(&p.robot)?;
    let down = Vector3::new(0.0, 0.0, -1.0);
    let mut geometry = peg_geometry(&p.peg)?;
    let rig = payload_rig(&base, &p.payload, &p.placement, &mut geometry, &down)?;
    let h = p.hole.offset_heading_deg.to_radians();
    let u = Vector3::new(h.cos(), h.sin(), 0.0);
    let tip0 = rig.payload_start * Point3::new(0.0, p.peg.peg_length_m, 0.0);
    let hole_top = tip0.coords + down * p.hole.gap_m + u * p.hole.offset_m;
    let mating = Isometry3::from_parts(Translation3::from(hole_top), mating_rotation_down(0.0));
    let solid = keyed("peg", p.peg.build_hole(mating))?;
    let contact = contact_model(Environment::new().with(solid), geometry, p.contact)?;
    let mut script = p.push.script(p.timing.settle_s, down);
    let rec = run(
        rig.spec(contact, p.settings(), false),
        &mut script,
        (0.0, 1.0),
    )?;
    let m_inv = mating.inverse();
    let radial = 0.5 * p.peg.diametral_clearance_m;
    let tip_in_mating = |s: &Sample| m_inv * peg_tip(s, &p.peg);
    let inserted_at = |s: &Sample| {
        let t = tip_in_mating(s);
        let lateral = (t.x * t.x + t.z * t.z).sqrt();
        t.y >= p.peg.hole_depth_m - p.success.depth_tolerance_m
            && lateral <= radial + p.success.lateral_tolerance_m
    };
    let inserted_since = holds_from(&rec, inserted_at);
    let inserted = inserted_since.is_some();
    let start = p.timing.settle_s;
    let t_ins = inserted_since.map(|t| t - start).unwrap_or(f64::NAN);
    let impact = first_time(&rec, 0.5, |s| s.contact_force.norm());
    let last = rec.samples.last();
    let first = &rec.samples[0];
    let correction = last
        .map(|s| {
            (s.payload_world.translation.vector - first.payload_world.translation.vector).dot(&u)
        })
        .unwrap_or(f64::NAN);
    let final_tip = last.map(tip_in_mating).unwrap_or(Point3::origin());
    // Peak lateral (along u) and vertical contact force in the 0.5 s after the impact.
    let window: Vec<&Sample> = rec
        .samples
        .iter()
        .filter(|s| s.t >= impact && s.t <= impact + 0.5)
        .collect();
    let peak_lateral = window
        .iter()
        .map(|s| s.contact_force.dot(&u).abs())
        .fold(0.0, f64::max);
    let peak_vertical = window
        .iter()
        .map(|s| s.contact_force.z.abs())
        .fold(0.0, f64::max);

    let mut out = Outcome::new("adept-chamfer-insertion");
    out.flag("inserted", inserted);
    out.metric("insertion_time_s", t_ins, "s");
    out.metric("impact_time_s", impact - start, "s");
    out.metric("impact_to_bottom_s", start + t_ins - impact, "s");
    out.metric("lateral_correction_m", correction, "m");
    out.metric("initial_offset_m", p.hole.offset_m, "m");
    out.metric(
        "final_lateral_offset_m",
        (final_tip.x * final_tip.x + final_tip.z * final_tip.z).sqrt(),
        "m",
    );
    out.metric("final_depth_m", final_tip.y, "m");
    out.metric("peak_lateral_contact_force_n", peak_lateral, "N");
    out.metric("peak_vertical_contact_force_n", peak_vertical, "N");
    out.metric(
        "steady_contact_force_n",
        mean_from(&rec, p.timing.duration_s - 0.5, |s| s.contact_force.z),
        "N",
    );
    out.metric("lumped_points", rig.lumped_points as f64, "count");
    out.check_flag("inserted", true);
    out.check("impact_to_bottom_s", "<", p.checks.max_impact_to_bottom_s);
    out.notes.extend(run_notes("chamfer", &rec));
    out.notes.push(format!(
        "inserted: the peg tip within {} mm of the hole bottom and its axis within the {} mm \
         radial clearance + {} mm of the hole axis, at the end and from insertion_time_s on",
        1e3 * p.success.depth_tolerance_m,
        1e3 * radial,
        1e3 * p.success.lateral_tolerance_m
    ));
    chamfer_outputs(&mut out, &rec, &mating, &u, &p);
    crate::progress::report(1.0);
    Ok(out)
}

fn chamfer_outputs(
    out: &mut Outcome,
    rec: &RunRecord,
    mating: &Isometry3<f64>,
    u: &Vector3<f64>,
    p: &ChamferParams,
) {
    let m_inv = mating.inverse();
    let tip = |s: &Sample| m_inv * peg_tip(s, &p.peg);
    // Figure 66: the path of the peg tip's centre, lateral (along the offset) vs height, with
    // the peg's outline at the start and at the end.
    let path: Vec<(f64, f64)> = rec
        .samples
        .iter()
        .map(|s| {
            let c = peg_tip(s, &p.peg);
            ((c.coords - mating.translation.vector).dot(u), c.z)
        })
        .collect();
    let outline = |s: &Sample| {
        let rp = 0.5 * p.peg.peg_diameter_m;
        let tip = peg_tip(s, &p.peg);
        let root = s.payload_world * Point3::origin();
        let x = (tip.coords - mating.translation.vector).dot(u);
        vec![
            (x - rp, root.z),
            (x - rp, tip.z),
            (x + rp, tip.z),
            (x + rp, root.z),
        ]
    };
    let r = p.peg.hole_radius_m();
    let c = p.peg.chamfer_m;
    let z0 = mating.translation.vector.z;
    let hole_outline = vec![
        (-r - c - 0.005, z0),
        (-r - c, z0),
        (-r, z0 - c),
        (-r, z0 - p.peg.hole_depth_m),
        (r, z0 - p.peg.hole_depth_m),
        (r, z0 - c),
        (r + c, z0),
        (r + c + 0.005, z0),
    ];
    let fig66 = Chart {
        title: "Fig66: peg tip path, side view (lateral along the initial offset vs height)".into(),
        x_label: "lateral position from the hole axis (m)".into(),
        y_label: "height, base z (m)".into(),
        series: vec![
            PlotSeries::points("peg tip centre (200 Hz samples)", path),
            PlotSeries::line("hole with 45° chamfer (section)", hole_outline),
            PlotSeries::line(
                "peg at the start",
                rec.samples.first().map(outline).unwrap_or_default(),
            ),
            PlotSeries::line(
                "peg at the end",
                rec.samples.last().map(outline).unwrap_or_default(),
            ),
        ],
        equal_aspect: true,
        ..Default::default()
    };
    let fig67 = chart(
        "Fig67: user and contact forces during the chamfer insertion",
        "time (s)",
        "force (N)",
        vec![
            PlotSeries::line(
                "user force (down)",
                over_time(rec, |s| -s.user_base.force.z),
            ),
            PlotSeries::line(
                "contact force, vertical (up)",
                over_time(rec, |s| s.contact_force.z),
            ),
            PlotSeries::line(
                "contact force, lateral (toward the hole axis)",
                over_time(rec, |s| -s.contact_force.dot(u)),
            ),
        ],
        vec![],
    );
    let depth = chart(
        "Peg tip depth below the hole surface and lateral offset from the hole axis",
        "time (s)",
        "m",
        vec![
            PlotSeries::line("tip depth", over_time(rec, |s| tip(s).y)),
            PlotSeries::line(
                "lateral offset",
                over_time(rec, |s| {
                    let t = tip(s);
                    (t.x * t.x + t.z * t.z).sqrt()
                }),
            ),
        ],
        vec![("hole bottom".into(), p.peg.hole_depth_m)],
    );
    out.plots.push(plot(
        "fig66_peg_path.svg",
        "Figure 66: the peg moves sideways at the chamfer and slides down the hole",
        &fig66,
    ));
    out.plots.push(plot(
        "fig67_forces.svg",
        "Figure 67: user and contact forces",
        &fig67,
    ));
    out.plots.push(plot(
        "chamfer_depth.svg",
        "Tip depth and lateral offset in the hole frame",
        &depth,
    ));
    out.series.push(series(
        "chamfer_insertion",
        rec,
        &["tip_depth_m", "tip_lateral_offset_m"],
        |_, s| {
            let t = tip(s);
            vec![t.y, (t.x * t.x + t.z * t.z).sqrt()]
        },
    ));
}

// ---------------------------------------------------------------------------------------
// adept-corner-settling
// ---------------------------------------------------------------------------------------

/// The corner and the push.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CornerPlacement {
    /// Heading of wall A's inward normal (the direction into wall A) in the base xy plane,
    /// from base +x, deg. Range [-180, 180]. Default 0.
    pub heading_deg: f64,
    /// Angle of the push from wall A's normal toward the corner, deg. Range [0, 89].
    /// Default 45 (4.4.5.2: "approximately a 45° angle to the rigid surface").
    pub push_angle_deg: f64,
    /// Gap between the peg's side and wall A at the start, m. Range (0, 0.2]. Default 0.03.
    pub gap_a_m: f64,
    /// Distance between the peg's side and wall B (the corner) at the start, measured along
    /// wall A, m. Range (0, 0.38]. Default 0.15.
    pub distance_b_m: f64,
    /// The two walls (sim `CornerWallParams`).
    pub walls: CornerWallParams,
}

/// Geometric success of the corner settling.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CornerSuccess {
    /// The peg is in the corner when its side is within this of both wall faces (and touches
    /// both), m. Range (0, 0.01]. Default 5e-4.
    pub face_tolerance_m: f64,
    /// The steady ratio is the mean over the last `steady_window_s`, s. Range (0, duration).
    /// Default 1.
    pub steady_window_s: f64,
}

/// Pass limits of the corner settling.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CornerChecks {
    /// Largest accepted |ratio − 1/k| / (1/k), %. Range (0, 100]. Default 5.
    pub ratio_tolerance_pct: f64,
    /// Largest accepted angle between the contact force and the reversed user force, deg.
    /// Range (0, 90]. Default 5.
    pub max_force_angle_deg: f64,
}

/// Every parameter of `adept-corner-settling`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CornerParams {
    /// Seed of the sensor noise (inert while the noise levels are 0). Default 1.
    pub seed: u64,
    /// Robot file. Default `adept-one`.
    pub robot: String,
    /// Contact gain `k_contact`, (0, 1]. Default 0.2 (4.4.5.2: "approximately 5 times").
    pub contact_gain: f64,
    /// Timing.
    pub timing: TimingParams,
    /// Controller settings.
    pub controller: ControllerParams,
    /// Plant options.
    pub plant: PlantOptions,
    /// The horizontal push.
    pub push: PushParams,
    /// Payload mass properties and mounting.
    pub payload: PayloadMass,
    /// Peg geometry (the hole fields are unused).
    pub peg: PegHoleParams,
    /// Penalty contact.
    pub contact: ContactParams,
    /// Start pose.
    pub placement: PlacementParams,
    /// Corner and push direction.
    pub corner: CornerPlacement,
    /// Success.
    pub success: CornerSuccess,
    /// Pass limits.
    pub checks: CornerChecks,
}

impl Default for CornerParams {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "adept-one".into(),
            contact_gain: 0.2,
            timing: TimingParams::adept(1e-4, 14.0),
            controller: ControllerParams::default(),
            plant: PlantOptions::default(),
            push: PushParams {
                force_n: 10.0,
                ramp_s: 0.0,
            },
            payload: default_peg_mass(),
            peg: default_peg(),
            contact: ContactParams::adept_peg(),
            placement: PlacementParams {
                endpoint_start_m: [0.30, 0.30, 0.72],
                yaw_start_rad: 0.0,
                q_guess: vec![0.0, 1.5, 0.05, 0.0],
            },
            corner: CornerPlacement {
                heading_deg: 0.0,
                push_angle_deg: 45.0,
                gap_a_m: 0.03,
                distance_b_m: 0.15,
                walls: CornerWallParams::default(),
            },
            success: CornerSuccess {
                face_tolerance_m: 5e-4,
                steady_window_s: 1.0,
            },
            checks: CornerChecks {
                ratio_tolerance_pct: 5.0,
                max_force_angle_deg: 5.0,
            },
        }
    }
}

impl CornerParams {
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
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.settings().validate()?;
        self.push.validate()?;
        self.payload.validate()?;
        keyed("peg", self.peg.validate())?;
        validate_contact(&self.contact)?;
        let c = &self.corner;
        in_range("corner.heading_deg", c.heading_deg, -180.0, 180.0)?;
        in_range("corner.push_angle_deg", c.push_angle_deg, 0.0, 89.0)?;
        in_range("corner.gap_a_m", c.gap_a_m, 1e-6, 0.2)?;
        in_range(
            "corner.distance_b_m",
            c.distance_b_m,
            1e-6,
            c.walls.length_a_m - 0.02,
        )?;
        keyed("corner.walls", c.walls.validate())?;
        in_range(
            "success.face_tolerance_m",
            self.success.face_tolerance_m,
            1e-9,
            0.01,
        )?;
        in_range(
            "success.steady_window_s",
            self.success.steady_window_s,
            1e-3,
            self.timing.duration_s - self.timing.settle_s,
        )?;
        in_range(
            "checks.ratio_tolerance_pct",
            self.checks.ratio_tolerance_pct,
            1e-9,
            100.0,
        )?;
        in_range(
            "checks.max_force_angle_deg",
            self.checks.max_force_angle_deg,
            1e-9,
            90.0,
        )
    }
}

/// Runs `adept-corner-settling`.
pub fn run_corner(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: CornerParams = config.typed()?;
    p.validate()?;
    let base = load_robot(&p.robot)?;
    let c = &p.corner;
    let h = c.heading_deg.to_radians();
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), h);
    // Corner frame axes in the base: x into wall A, y along wall A toward wall B.
    let nx = rot * Vector3::x();
    let ny = rot * Vector3::y();
    let a = c.push_angle_deg.to_radians();
    let dir = nx * a.cos() + ny * a.sin();
    let mut geometry = peg_geometry(&p.peg)?;
    let rig = payload_rig(&base, &p.payload, &p.placement, &mut geometry, &nx)?;
    let r = 0.5 * p.peg.peg_diameter_m;
    let mid = rig.payload_start * Point3::new(0.0, 0.5 * p.peg.peg_length_m, 0.0);
    let corner_point = mid.coords + nx * (r + c.gap_a_m) + ny * (r + c.distance_b_m);
    let pose = Isometry3::from_parts(Translation3::from(corner_point), rot);
    let env = keyed("corner.walls", c.walls.build(pose))?;
    let contact = contact_model(env, geometry, p.contact)?;
    let mut script = p.push.script(p.timing.settle_s, dir);
    let rec = run(
        rig.spec(contact, p.settings(), false),
        &mut script,
        (0.0, 1.0),
    )?;
    // Peg axis relative to the corner, in corner axes (both negative in free space).
    let rel = |s: &Sample| {
        let ax = s.payload_world.translation.vector - corner_point;
        (ax.dot(&nx), ax.dot(&ny))
    };
    let end = p.timing.duration_s;
    let win = p.success.steady_window_s;
    let steady_f = mean_from(&rec, end - win, |s| s.contact_force.norm());
    let f_user = p.push.force_n;
    let ratio = steady_f / f_user;
    let mean_dir = {
        let v: Vector3<f64> = rec
            .from_time(end - win)
            .map(|s| s.contact_force)
            .fold(Vector3::zeros(), |acc, f| acc + f);
        v
    };
    let angle = (-mean_dir).angle(&dir).to_degrees();
    let last = rec.samples.last();
    let reached = last
        .map(|s| {
            let (x, y) = rel(s);
            let tol = p.success.face_tolerance_m;
            s.contacts_per_solid[0] > 0
                && s.contacts_per_solid[1] > 0
                && (x + r).abs() <= tol
                && (y + r).abs() <= tol
        })
        .unwrap_or(false);
    let wall_hit = first_time(&rec, 0.0, |s| s.contacts_per_solid[0] as f64) - p.timing.settle_s;
    let corner_hit = first_time(&rec, 0.0, |s| s.contacts_per_solid[1] as f64) - p.timing.settle_s;
    let expected = 1.0 / p.contact_gain;
    let law = p.controller.steady_contact_force(f_user, p.contact_gain) / f_user;
    let mut out = Outcome::new("adept-corner-settling");
    out.flag("reached_corner", reached);
    out.metric("steady_force_ratio", ratio, "1");
    out.metric("expected_force_ratio", expected, "1");
    out.metric("law_force_ratio", law, "1");
    out.metric("force_ratio_error_pct", error_pct(ratio, expected), "%");
    out.metric("steady_contact_force_n", steady_f, "N");
    out.metric("force_angle_deg", angle, "deg");
    out.metric("wall_contact_time_s", wall_hit, "s");
    out.metric("corner_contact_time_s", corner_hit, "s");
    let slide = rec
        .samples
        .iter()
        .find(|s| s.contacts_per_solid[0] > 0)
        .zip(last)
        .map(|(a, b)| rel(b).1 - rel(a).1)
        .unwrap_or(f64::NAN);
    out.metric("slide_along_wall_m", slide, "m");
    out.metric("lumped_points", rig.lumped_points as f64, "count");
    out.check_flag("reached_corner", true);
    out.check("force_ratio_error_pct", "<", p.checks.ratio_tolerance_pct);
    out.check("force_angle_deg", "<", p.checks.max_force_angle_deg);
    out.notes.extend(run_notes("corner", &rec));
    out.notes.push(format!(
        "steady_force_ratio = mean |contact force| over the last {win} s / |user force|; the \
         law's balance with the {} N dead band gives {law:.4}",
        p.controller.force_deadband_n
    ));
    corner_outputs(&mut out, &rec, &corner_point, &nx, &ny, &p);
    crate::progress::report(1.0);
    Ok(out)
}

fn corner_outputs(
    out: &mut Outcome,
    rec: &RunRecord,
    corner: &Vector3<f64>,
    nx: &Vector3<f64>,
    ny: &Vector3<f64>,
    p: &CornerParams,
) {
    let xy = |v: &Vector3<f64>| (v.x, v.y);
    let la = p.corner.walls.length_a_m;
    let lb = p.corner.walls.length_b_m;
    let wall_a = vec![xy(corner), xy(&(corner - ny * la))];
    let wall_b = vec![xy(corner), xy(&(corner - nx * lb))];
    let top = top_view_chart(
        "Fig69: corner settling, top view",
        rec,
        p.timing.control_period_s,
        vec![
            PlotSeries::line("wall A face", wall_a),
            PlotSeries::line("wall B face (corner)", wall_b),
        ],
    );
    let forces = force_magnitudes_chart(
        "Fig70: force magnitudes, corner settling",
        rec,
        p.push.force_n,
        p.contact_gain,
    );
    out.plots.push(plot(
        "fig69_top_view.svg",
        "Figure 69: the peg slides along wall A into the corner",
        &top,
    ));
    out.plots.push(plot(
        "fig70_forces.svg",
        "Figure 70: the contact force settles at 5 × the user force",
        &forces,
    ));
    let c = *corner;
    let (nx, ny) = (*nx, *ny);
    out.series.push(series(
        "corner_settling",
        rec,
        &[
            "peg_axis_from_wall_a_m",
            "peg_axis_from_wall_b_m",
            "contacts_wall_a",
            "contacts_wall_b",
        ],
        move |_, s| {
            let ax = s.payload_world.translation.vector - c;
            vec![
                ax.dot(&nx),
                ax.dot(&ny),
                s.contacts_per_solid[0] as f64,
                s.contacts_per_solid[1] as f64,
            ]
        },
    ));
}
