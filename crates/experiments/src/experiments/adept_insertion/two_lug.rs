//! The human-in-the-loop tests of 4.4.5 with the two-lug payload, k = 0.2, the user played
//! by a script:
//!
//! * `adept-slot-sliding` (the slot sliding test, Figures 72-75): both lugs in a straight
//!   slot of the mock-up's cross-section (pocket width 25.4 mm, depth 19.05 mm), the user
//!   pushes at 30° to the slot; the wall's reaction turns the motion along the slot, the
//!   payload slides to a stop at the slot's end, where the contact force approaches five
//!   times the user force.
//! * `adept-two-lug-insertion` (4.4.5.1, Figure 71): the six-step insertion an experienced
//!   user performed into the two-pocket rail, as a scripted sequence of handle forces and a
//!   torque ([`InsertionScript`]). Each step ends, as for the user, when the payload stops
//!   moving the way it is pushed ("can no longer be moved") after having moved: speed below
//!   a threshold for a dwell time, or the step's longest duration.
//!
//! # Why a straight slot for the sliding test
//! The rail of the insertion (the sim's `TwoLugRailParams`) has two pockets whose Z
//! tolerances (10.64 mm front, 34.59 mm rear, Table 5) limit the sliding to 10.6 mm; the
//! thesis's sliding test moves the payload "down the slot" from its entrance. The sliding
//! test therefore uses a straight slot (sim `SlottedWingParams`) with the pockets' width and
//! depth, closed by an end stop.
//!
//! # Why the rear lug is longer in the insertion
//! A SCARA cannot pitch its payload: it stays level. With both lugs of one length, the rear
//! lug can only sink into its pocket when the front lug sinks too, so step 3 of Figure 71
//! ("pushed sideways until the rear lug engages with its hole", the front lug still to the
//! side of its own) is impossible on the sim's rail. The mock-up is therefore built with the
//! rear lug `rear_lug_extra_m` (6 mm) longer than the front one: pressed down, the rear lug
//! touches the rail first, drops 6 mm into its pocket when pushed over it and is then held
//! there ("can only rotate slightly about the lug in the hole") while the front lug rests on
//! the rail. Appendix F's drawings are lost; this is a reconstruction that makes the text's
//! sequence possible, not a thesis dimension.
//!
//! # The scripted user
//! Steps 2-6 (step 1, bringing the payload near, is the start pose) are constant handle
//! forces in the rail's axes, each held until the payload stops moving the way it is pushed
//! or — steps 3 and 5 ([`Watch::Drop`]) — until the user feels a lug drop into its hole.
//! Besides those cues the script uses the yaw it sees: in step 5 it twists toward alignment
//! with the rail, proportionally to the misalignment (`stall.twist_gain_nm_per_rad`,
//! saturated at the step's `twist_nm`); in the other steps the grip holds the yaw the
//! payload had when the step began (up to `hold_nm`), as a hand on a handle resists being
//! turned. The user's wrench loads the arm as well as the handle sensor
//! (`plant.apply_handle_wrench`, as in 4.2.2: the Adept is "far more susceptible to ... the
//! disturbance from the user pushing on the force handle"); on the sensor only, joint 4's
//! 5 N·m/rad loop cannot turn the payload against the lugs' friction on the rail and the
//! twist of step 5 stalls. `compare_frictionless` reruns the same script on the plant
//! without joint friction (no feed-forward, no gravity error), to separate what the joints'
//! stick-slip does from what the script and the geometry do.
//!
//! # Why the joints' stick-slip matters here
//! With friction, a pushed joint stays put until its PD error has wound up past its
//! static friction (joint 2: 3.34 N·m / 50 N·m/rad = 0.067 rad, 25 mm at the payload) and
//! then catches up at once; joint 4 (5 N·m/rad) meanwhile lags behind the lugs' friction,
//! so without a holding grip the payload yaws by several degrees in step 3 and the rear lug
//! can be swept across its 1.36 mm-clearance hole faster than the stuck joint 3 lets it
//! drop. The drop cue, the firm twist and the grip are what a user does about it.

use heavylift_sim::scenes::{SlottedWingParams, TwoLugRailParams};
use heavylift_sim::{ContactParams, ConvexShape, Environment, Solid};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::params::{
    in_range, invalid, keyed, validate_contact, ControllerParams, PayloadMass, PlacementParams,
    PlantOptions, RunSettings, TimingParams,
};
use super::rig::{run, Observation, RunRecord, Sample};
use super::scene::{
    chart, contact_model, error_pct, force_magnitudes_chart, holds_from, load_robot, max_drawdown,
    mean_from, over_time, plot, run_notes, series, side_contact_rig, top_view_chart,
};
use crate::plot::PlotSeries;
use crate::registry::{ExperimentEntry, RunError};
use crate::rig::{wrap_angle, Hand, HandWrench, View};
use crate::{ConfigError, ExperimentConfig, Outcome};

/// The embedded TOML of `adept-slot-sliding`.
pub const SLOT_TOML: &str = include_str!("../../../../../experiments/adept-slot-sliding.toml");
/// The embedded TOML of `adept-two-lug-insertion`.
pub const INSERTION_TOML: &str =
    include_str!("../../../../../experiments/adept-two-lug-insertion.toml");

/// Registry entry of `adept-slot-sliding`.
pub const SLOT_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-slot-sliding",
    section: "4.4.5.2",
    title: "AdeptOne: the two-lug payload pushed at 30° to its slot slides along it (k = 0.2)",
    toml: SLOT_TOML,
    run: run_slot,
};

/// Registry entry of `adept-two-lug-insertion`.
pub const INSERTION_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-two-lug-insertion",
    section: "4.4.5.1",
    title: "AdeptOne: the six-step two-lug insertion of Figure 71 by a scripted user (k = 0.2)",
    toml: INSERTION_TOML,
    run: run_insertion,
};

/// The human tests' plant: the user's wrench loads the arm as well as the handle sensor.
fn default_plant() -> PlantOptions {
    PlantOptions {
        apply_handle_wrench: true,
        ..PlantOptions::default()
    }
}

/// The two-lug payload of Table 16 (payload 2, the robot file's mass properties) mounted with
/// its body axis `mount_offset_m` below the contact sensor.
fn default_mass() -> PayloadMass {
    PayloadMass {
        mass_kg: 2.83,
        com_below_sensor_m: 0.035,
        axial_inertia_kg_m2: 0.16036,
        lateral_inertia_kg_m2: 0.1,
        mount_offset_m: 0.035,
        lumped_points: 0,
    }
}

fn default_two_lug() -> TwoLugRailParams {
    TwoLugRailParams {
        include_body: false,
        ..TwoLugRailParams::default()
    }
}

fn default_placement() -> PlacementParams {
    PlacementParams {
        endpoint_start_m: [0.45, 0.30, 0.74],
        yaw_start_rad: 0.0,
        q_guess: vec![0.0, 1.5, 0.01, 0.0],
    }
}

fn lug_geometry(p: &TwoLugRailParams) -> Result<heavylift_sim::PayloadGeometry, RunError> {
    Ok(keyed("two_lug", p.build_payload())?)
}

/// The mock-up with its rear lug `rear_extra` longer than the front one (lugs along +Y,
/// front lug at +Z; primitive 0 front, 1 rear; body not sampled). See the module doc.
fn lug_geometry_stepped(
    p: &TwoLugRailParams,
    rear_extra: f64,
) -> Result<heavylift_sim::PayloadGeometry, RunError> {
    use heavylift_sim::payload::BoxFaces;
    keyed("two_lug", p.validate())?;
    let mut g = heavylift_sim::PayloadGeometry::new();
    for (label, z, h) in [
        ("front-lug", 0.5 * p.lug_spacing_m, p.lug_height_m),
        (
            "rear-lug",
            -0.5 * p.lug_spacing_m,
            p.lug_height_m + rear_extra,
        ),
    ] {
        keyed(
            "two_lug",
            g.add_box(
                label,
                Vector3::new(0.5 * p.lug_width_m, 0.5 * h, 0.5 * p.lug_length_m),
                Isometry3::translation(0.0, p.body_radius_m + 0.5 * h, z),
                BoxFaces::ALL_BUT_NEG_Y,
                &p.lug_sampling,
            ),
        )?;
    }
    Ok(g)
}

/// Lug tip centres (front, rear) in the payload frame, the rear lug `rear_extra` longer.
pub(crate) fn lug_tips(p: &TwoLugRailParams, rear_extra: f64) -> [Point3<f64>; 2] {
    let y = p.lug_top_y();
    let z = 0.5 * p.lug_spacing_m;
    [Point3::new(0.0, y, z), Point3::new(0.0, y + rear_extra, -z)]
}

// ---------------------------------------------------------------------------------------
// adept-slot-sliding
// ---------------------------------------------------------------------------------------

/// The straight slot and the push.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlotScene {
    /// The slotted bar (sim `SlottedWingParams`: `chord_m` its width, `length_m` its
    /// length, the slot `slot_width_m` wide and `slot_depth_m` deep, no chamfer).
    pub slot: SlottedWingParams,
    /// Depth of the lug tips below the slot's top surface at the start, m. Range
    /// (0, slot depth). Default 0.01 (in the slot, clear of its bottom).
    pub lug_depth_m: f64,
    /// Distance from the rear lug's back face to the slot's open end at the start, m. Range
    /// [0, 0.2]. Default 0.01 ("positioned at the entrance of the slot").
    pub entrance_margin_m: f64,
    /// Free travel until the front lug meets the end stop, m. Range (0, 0.5]. Default 0.12.
    pub travel_m: f64,
    /// Angle of the user's push from the slot axis, deg. Range [0, 89]. Default 30
    /// (Figure 73: "approximately a 30° angle to the slot").
    pub push_angle_deg: f64,
    /// User force magnitude, N. Range (0, 50]. Default 5 (thesis silent).
    pub force_n: f64,
}

/// Metric settings and pass limits of the slot sliding.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlotChecks {
    /// Progress along the slot is monotonic when, until the front lug first touches the end
    /// stop, it never falls back by more than this, m. Range [0, 0.01]. Default 5e-4.
    pub monotonic_tolerance_m: f64,
    /// The steady ratio is the mean over the last `steady_window_s`, s. Default 1.
    pub steady_window_s: f64,
    /// Largest accepted |ratio − 1/k| / (1/k) at the end stop, %. Range (0, 100]. Default 5.
    pub ratio_tolerance_pct: f64,
    /// The front lug reaches the stop when within this of it, m. Range (0, 0.01]. Default
    /// 1e-3.
    pub stop_tolerance_m: f64,
}

/// Every parameter of `adept-slot-sliding`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlotParams {
    /// Seed of the sensor noise (inert while the noise levels are 0). Default 1.
    pub seed: u64,
    /// Robot file. Default `adept-one`.
    pub robot: String,
    /// Contact gain `k_contact`, (0, 1]. Default 0.2 (4.4.5.2).
    pub contact_gain: f64,
    /// Timing.
    pub timing: TimingParams,
    /// Controller settings.
    pub controller: ControllerParams,
    /// Plant options.
    pub plant: PlantOptions,
    /// Payload mass properties and mounting.
    pub payload: PayloadMass,
    /// The two-lug mock-up (its payload geometry; the rail fields are unused here).
    pub two_lug: TwoLugRailParams,
    /// Penalty contact.
    pub contact: ContactParams,
    /// Start pose of the arm.
    pub placement: PlacementParams,
    /// Slot and push.
    pub scene: SlotScene,
    /// Metric settings and limits.
    pub checks: SlotChecks,
}

impl Default for SlotParams {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "adept-one".into(),
            contact_gain: 0.2,
            timing: TimingParams::adept(1e-4, 12.0),
            controller: ControllerParams::default(),
            plant: default_plant(),
            payload: default_mass(),
            two_lug: default_two_lug(),
            contact: ContactParams::adept_two_lug(),
            placement: PlacementParams {
                endpoint_start_m: [0.45, 0.15, 0.74],
                ..default_placement()
            },
            scene: SlotScene {
                slot: SlottedWingParams {
                    chord_m: 0.0762,
                    length_m: 1.2,
                    thickness_m: 0.0381,
                    slot_width_m: 0.0254,
                    slot_depth_m: 0.01905,
                    rear_chamfer_m: 0.0,
                    rear_chamfer_center_z_m: 0.0,
                    rear_chamfer_length_m: 0.01,
                },
                lug_depth_m: 0.01,
                entrance_margin_m: 0.01,
                travel_m: 0.12,
                push_angle_deg: 30.0,
                force_n: 5.0,
            },
            checks: SlotChecks {
                monotonic_tolerance_m: 5e-4,
                steady_window_s: 1.0,
                ratio_tolerance_pct: 5.0,
                stop_tolerance_m: 1e-3,
            },
        }
    }
}

impl SlotParams {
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
        self.payload.validate()?;
        keyed("two_lug", self.two_lug.validate())?;
        validate_contact(&self.contact)?;
        let s = &self.scene;
        keyed("scene.slot", s.slot.validate())?;
        if s.slot.slot_width_m <= self.two_lug.lug_width_m {
            return Err(invalid(
                "scene.slot.slot_width_m",
                "must exceed the lug width two_lug.lug_width_m",
            ));
        }
        in_range(
            "scene.lug_depth_m",
            s.lug_depth_m,
            1e-6,
            s.slot.slot_depth_m - 1e-6,
        )?;
        in_range("scene.entrance_margin_m", s.entrance_margin_m, 0.0, 0.2)?;
        in_range("scene.travel_m", s.travel_m, 1e-6, 0.5)?;
        let needed = self.two_lug.lug_spacing_m
            + self.two_lug.lug_length_m
            + s.entrance_margin_m
            + s.travel_m;
        if needed > s.slot.length_m {
            return Err(invalid(
                "scene.slot.length_m",
                format!("must be at least {needed} m (payload, margin and travel)"),
            ));
        }
        in_range("scene.push_angle_deg", s.push_angle_deg, 0.0, 89.0)?;
        in_range("scene.force_n", s.force_n, 1e-6, 50.0)?;
        let c = &self.checks;
        in_range(
            "checks.monotonic_tolerance_m",
            c.monotonic_tolerance_m,
            0.0,
            0.01,
        )?;
        in_range(
            "checks.steady_window_s",
            c.steady_window_s,
            1e-3,
            self.timing.duration_s - self.timing.settle_s,
        )?;
        in_range(
            "checks.ratio_tolerance_pct",
            c.ratio_tolerance_pct,
            1e-9,
            100.0,
        )?;
        in_range("checks.stop_tolerance_m", c.stop_tolerance_m, 1e-9, 0.01)
    }
}

/// A constant push in the base frame after `start_s`.
struct Push {
    start_s: f64,
    force: Vector3<f64>,
}

impl Hand for Push {
    fn act(&mut self, view: &View) -> HandWrench {
        let force = if view.t >= self.start_s {
            self.force
        } else {
            Vector3::zeros()
        };
        HandWrench::base(force, Vector3::zeros())
    }
}

/// Runs `adept-slot-sliding`.
pub fn run_slot(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: SlotParams = config.typed()?;
    p.validate()?;
    let base = load_robot(&p.robot)?;
    let s = &p.scene;
    let mut geometry = lug_geometry(&p.two_lug)?;
    // Main contact: the lugs' side faces against the slot wall (payload X).
    let rig = side_contact_rig(&base, &p.payload, &p.placement, &mut geometry)?;
    // Payload pose in the slot's mating frame: centred across, lug tips `lug_depth` down,
    // rear lug `entrance_margin` inside the open end at z = −length/2.
    let half = 0.5 * p.two_lug.lug_spacing_m;
    let hl = 0.5 * p.two_lug.lug_length_m;
    let z0 = -0.5 * s.slot.length_m + s.entrance_margin_m + hl + half;
    let payload_in_mating = Isometry3::translation(0.0, s.lug_depth_m - p.two_lug.lug_top_y(), z0);
    let mating = rig.payload_start * payload_in_mating.inverse();
    let stop_z = z0 + half + hl + s.travel_m;
    let bar = keyed("scene.slot", s.slot.build(mating))?;
    let stop = Solid::new(
        "slot-end-stop",
        ConvexShape::cuboid(
            0.5 * s.slot.slot_width_m + 0.002,
            0.5 * s.slot.slot_depth_m + 0.005,
            0.01,
        ),
        Isometry3::translation(0.0, 0.5 * s.slot.slot_depth_m - 0.005, stop_z + 0.01),
        mating,
    );
    let contact = contact_model(Environment::new().with(bar).with(stop), geometry, p.contact)?;
    let along = mating.rotation * Vector3::z();
    let across = mating.rotation * Vector3::x();
    let a = s.push_angle_deg.to_radians();
    let f_user = (along * a.cos() + across * a.sin()) * s.force_n;
    let mut script = Push {
        start_s: p.timing.settle_s,
        force: f_user,
    };
    let rec = run(
        rig.spec(contact, p.settings(), false),
        &mut script,
        (0.0, 1.0),
    )?;
    let m_inv = mating.inverse();
    let pos = |x: &Sample| (m_inv * x.payload_world).translation.vector;
    let z: Vec<f64> = rec.samples.iter().map(|x| pos(x).z - z0).collect();
    let slide = z.last().copied().unwrap_or(f64::NAN);
    // Progress down the slot: up to the first touch of the end stop (afterwards the position
    // only reflects how hard the lug presses into the stop).
    let n_slide = rec
        .samples
        .iter()
        .position(|x| x.contacts_per_solid[1] > 0)
        .unwrap_or(z.len());
    let drawdown = max_drawdown(&z[..n_slide]);
    let drawdown_all = max_drawdown(&z);
    let monotonic = drawdown <= p.checks.monotonic_tolerance_m;
    let end = p.timing.duration_s;
    let win = p.checks.steady_window_s;
    let steady = mean_from(&rec, end - win, |x| x.contact_force.norm());
    let ratio = steady / s.force_n;
    let expected = 1.0 / p.contact_gain;
    let reached = (s.travel_m - slide).abs() <= p.checks.stop_tolerance_m
        && rec
            .samples
            .last()
            .map(|x| x.contacts_per_solid[1] > 0)
            .unwrap_or(false);
    let stop_time = rec
        .samples
        .iter()
        .find(|x| x.contacts_per_solid[1] > 0)
        .map(|x| x.t - p.timing.settle_s)
        .unwrap_or(f64::NAN);
    // Mean sliding speed and the force ratio while sliding (before the stop).
    let sliding: Vec<&Sample> = rec
        .samples
        .iter()
        .filter(|x| {
            x.t > p.timing.settle_s && x.contacts_per_solid[1] == 0 && x.contacts_per_solid[0] > 0
        })
        .collect();
    let sliding_ratio = if sliding.is_empty() {
        f64::NAN
    } else {
        sliding.iter().map(|x| x.contact_force.norm()).sum::<f64>()
            / sliding.len() as f64
            / s.force_n
    };
    let mut out = Outcome::new("adept-slot-sliding");
    out.metric("slide_distance_m", slide, "m");
    out.metric("free_travel_m", s.travel_m, "m");
    out.flag("reached_end", reached);
    out.metric("end_contact_time_s", stop_time, "s");
    out.metric("mean_slide_speed_m_s", slide / stop_time.max(1e-9), "m/s");
    out.metric("steady_force_ratio", ratio, "1");
    out.metric("expected_force_ratio", expected, "1");
    out.metric("force_ratio_error_pct", error_pct(ratio, expected), "%");
    out.metric("sliding_force_ratio", sliding_ratio, "1");
    out.flag("progress_monotonic", monotonic);
    out.metric("max_setback_m", drawdown, "m");
    out.metric("max_setback_incl_stop_m", drawdown_all, "m");
    out.metric(
        "final_yaw_error_rad",
        rec.samples
            .last()
            .map(|x| (m_inv * x.payload_world).rotation.scaled_axis().norm())
            .unwrap_or(f64::NAN),
        "rad",
    );
    out.metric("lumped_points", rig.lumped_points as f64, "count");
    out.check_flag("progress_monotonic", true);
    out.check_flag("reached_end", true);
    out.check("force_ratio_error_pct", "<", p.checks.ratio_tolerance_pct);
    out.notes.extend(run_notes("slot", &rec));
    out.notes.push(format!(
        "steady_force_ratio: mean |contact force| over the last {win} s (payload at the end \
         stop) / user force; sliding_force_ratio: the same while sliding (the wall reaction \
         to the 30° push's cross component plus friction, below 1/k)"
    ));
    slot_outputs(&mut out, &rec, &mating, z0, &p);
    crate::progress::report(1.0);
    Ok(out)
}

fn slot_outputs(
    out: &mut Outcome,
    rec: &RunRecord,
    mating: &Isometry3<f64>,
    z0: f64,
    p: &SlotParams,
) {
    let m_inv = mating.inverse();
    let xy = |v: &Vector3<f64>| (v.x, v.y);
    let w = 0.5 * p.scene.slot.slot_width_m;
    let half = 0.5 * p.two_lug.lug_spacing_m;
    // Slot walls and end stop (top view), through the payload's path.
    let e0 = rec.samples.first().map(|s| s.endpoint).unwrap_or_default();
    let ax = mating.rotation * Vector3::z();
    let cr = mating.rotation * Vector3::x();
    let centre0 = mating.translation.vector + ax * z0;
    let off = e0 - centre0;
    let line = |c: f64, z1: f64, z2: f64| {
        vec![
            xy(&(centre0 + off + cr * c + ax * z1)),
            xy(&(centre0 + off + cr * c + ax * z2)),
        ]
    };
    let stop = half + 0.5 * p.two_lug.lug_length_m + p.scene.travel_m - half;
    let top = top_view_chart(
        "Fig73: slot sliding, top view (endpoint; slot walls drawn through it)",
        rec,
        p.timing.control_period_s,
        vec![
            PlotSeries::line("slot wall (+x side)", line(w, -0.05, stop)),
            PlotSeries::line("slot wall (−x side)", line(-w, -0.05, stop)),
        ],
    );
    let forces = force_magnitudes_chart(
        "Fig74: user and contact force magnitudes, slot sliding",
        rec,
        p.scene.force_n,
        p.contact_gain,
    );
    let progress = chart(
        "Fig75: position of the payload along the slot",
        "time (s)",
        "distance along the slot (m)",
        vec![PlotSeries::line(
            "payload",
            over_time(rec, |s| (m_inv * s.payload_world).translation.vector.z - z0),
        )],
        vec![("end stop".into(), p.scene.travel_m)],
    );
    out.plots.push(plot(
        "fig73_top_view.svg",
        "Figure 73: top view of the slot sliding",
        &top,
    ));
    out.plots.push(plot(
        "fig74_forces.svg",
        "Figure 74: user and contact force magnitudes",
        &forces,
    ));
    out.plots.push(plot(
        "fig75_progress.svg",
        "Figure 75: steady progress along the slot",
        &progress,
    ));
    let m = m_inv;
    out.series.push(series(
        "slot_sliding",
        rec,
        &[
            "payload_along_slot_m",
            "payload_across_slot_m",
            "contacts_slot",
            "contacts_end_stop",
        ],
        move |_, s| {
            let v = (m * s.payload_world).translation.vector;
            vec![
                v.z - z0,
                v.x,
                s.contacts_per_solid[0] as f64,
                s.contacts_per_solid[1] as f64,
            ]
        },
    ));
}

// ---------------------------------------------------------------------------------------
// adept-two-lug-insertion
// ---------------------------------------------------------------------------------------

/// Start pose of the payload relative to the rail (mating frame: x across, y down, z
/// forward).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertionStart {
    /// Rear lug's offset across the rail from its pocket's centre, m. Range [-0.03, 0.03].
    /// Default 0.004 (beside its pocket: the lug overhangs the lip and rests on the rail).
    pub rear_lug_offset_m: f64,
    /// Front lug's offset across the rail, m. Range [-0.03, 0.03]. Default 0.012: the payload
    /// is yawed by asin((0.012 − 0.004)/0.68) = 0.67°, so after step 3 the front lug is
    /// "slightly to the side of its hole".
    pub front_lug_offset_m: f64,
    /// Height of the lug tips above the rail's top surface, m. Range (0, 0.1]. Default 0.01
    /// ("within a few centimeters").
    pub height_m: f64,
    /// Offset along the rail from the fully-forward position (negative = back), m. Range
    /// [−rear Z tolerance, 0]. Default −0.02: the rear lug is over its (34.6 mm) pocket, the
    /// front lug behind the fully-forward position.
    pub along_m: f64,
}

/// One step of the scripted user: the handle wrench held during the step and when the step
/// ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepParams {
    /// Handle force during the step, mating axes (x across toward +x, y down, z forward), N.
    /// Each in [-50, 50].
    pub force_mating_n: [f64; 3],
    /// Magnitude of the handle torque about the vertical, N·m. It turns the payload toward
    /// alignment with the rail (the user knows where the holes are): its sign follows the
    /// observed yaw error. Range [0, 5].
    pub twist_nm: f64,
    /// When `twist_nm` is 0: the largest torque of the user's grip holding the yaw the
    /// payload had when the step began (the orientation he does not mean to change; a
    /// hand on a handle resists being turned), N·m, with the same gain
    /// `stall.twist_gain_nm_per_rad`. Range [0, 5]. Default 0 (a pure force).
    #[serde(default)]
    pub hold_nm: f64,
    /// The step ends when the payload's speed along the step's watched direction stays below
    /// `stall_speed` for `dwell_s` (after `min_s`), or at `max_s`.
    pub watch: Watch,
    /// The step cannot end on a stall before the payload has moved this far the way it is
    /// pushed since the step began (m; rad for `twist`; for `drop` the descent that ends
    /// the step): the user tells a payload held by
    /// joint friction ("does not move yet") from one held by the environment ("can no
    /// longer be moved") by having seen it move. Range [0, 0.1].
    pub min_travel: f64,
    /// Shortest step, s. Range [0, 30].
    pub min_s: f64,
    /// Longest step, s. Range (min_s, 60].
    pub max_s: f64,
}

/// What the scripted user watches to end a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Watch {
    /// The payload's speed along the step's force (m/s, against `stall_speed_m_s`).
    Force,
    /// The payload's yaw rate (rad/s, against `stall_rate_rad_s`).
    Twist,
    /// The payload's descent below the height at which the first `drop` step began (the
    /// payload resting on the rail): the step ends `dwell_s` after it is `min_travel` (m)
    /// below it — the user feels a lug fall into its hole (Figure 71, steps 3 and 5: "the
    /// rear lug engages", "the front lug engages"; the payload then "can no longer be
    /// moved" that way, so the cue is the same one, felt earlier and without ambiguity: a
    /// payload turning about the engaged rear lug still moves sideways). Measured from that
    /// one height, a lug that fell in during an earlier step ends its step at once.
    Drop,
    /// Nothing: the step lasts `max_s` (the final hold).
    Time,
}

/// The script's stall detection.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StallParams {
    /// Speed below which the payload "does not move", m/s. Range (0, 0.05]. Default 0.002.
    pub stall_speed_m_s: f64,
    /// Yaw rate below which it "does not turn", rad/s. Range (0, 0.1]. Default 0.002.
    pub stall_rate_rad_s: f64,
    /// How long the user waits before moving on, s (a human's reaction time). Range
    /// [0, 5]. Default 0.3.
    pub dwell_s: f64,
    /// How hard the user twists per radian of yaw error he sees, N·m/rad (the twist is
    /// this times the yaw error, saturated at the step's `twist_nm`, or `hold_nm` while the
    /// grip holds the yaw). Range (0, 1e4]. Default 1000: the full 3 N·m twist until the
    /// front lug is within ~1 mm (3 mrad) of its hole.
    pub twist_gain_nm_per_rad: f64,
}

/// The scripted user of Figure 71: steps 2-6 (step 1, bringing the payload near, is the
/// start pose), each a constant handle force held until the payload stops moving the way it
/// is pushed or a lug drops into its hole, with a twist toward alignment (step 5) or a grip
/// holding the yaw (the others), then a final hold (see the module doc).
#[derive(Clone, Debug)]
pub struct InsertionScript {
    steps: Vec<StepParams>,
    stall: StallParams,
    /// Base ← mating rotation.
    mating: UnitQuaternion<f64>,
    /// Endpoint yaw (base) at which the payload is aligned with the rail, rad.
    aligned_yaw: f64,
    start_s: f64,
    step: usize,
    step_start: f64,
    step_origin: (Vector3<f64>, f64),
    /// Endpoint position when the first `drop` step began (the payload at rest on the rail).
    rest: Option<Vector3<f64>>,
    still_since: Option<f64>,
    /// Start time of each step (NaN until reached).
    pub starts: Vec<f64>,
}

impl InsertionScript {
    fn new(
        steps: Vec<StepParams>,
        stall: StallParams,
        mating: UnitQuaternion<f64>,
        aligned_yaw: f64,
        start_s: f64,
    ) -> Self {
        let n = steps.len();
        Self {
            steps,
            stall,
            mating,
            aligned_yaw,
            start_s,
            step: 0,
            step_start: start_s,
            step_origin: (Vector3::zeros(), 0.0),
            rest: None,
            still_since: None,
            starts: vec![f64::NAN; n],
        }
    }
}

#[cfg(test)]
impl InsertionScript {
    /// A script in base-aligned rail axes (rail y = base −z) for the unit tests.
    pub(crate) fn for_test(steps: Vec<StepParams>, stall: StallParams, start_s: f64) -> Self {
        let mating =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
        Self::new(steps, stall, mating, 0.0, start_s)
    }
}

impl InsertionScript {
    /// The handle wrench (base frame) for this control period.
    pub fn command(&mut self, obs: &Observation) -> HandWrench {
        if obs.t < self.start_s || self.step >= self.steps.len() {
            return HandWrench::base(Vector3::zeros(), Vector3::zeros());
        }
        if self.starts[self.step].is_nan() {
            self.starts[self.step] = obs.t;
            self.step_start = obs.t;
            self.step_origin = (obs.endpoint, obs.yaw);
        }
        let s = self.steps[self.step];
        let f_base = self.mating * Vector3::from(s.force_mating_n);
        // Mating +y is base −z: a positive twist turns the front (mating +z) toward −x, a
        // rotation about mating −y, i.e. about base +z.
        // The twist turns the payload toward alignment with the rail: about base +z when the
        // observed endpoint yaw is below the aligned one.
        // Without a twist the grip holds the yaw of the step's start (up to `hold_nm`).
        let (target, limit) = if s.twist_nm > 0.0 {
            (self.aligned_yaw, s.twist_nm)
        } else {
            (self.step_origin.1, s.hold_nm)
        };
        let yaw_error = wrap_angle(target - obs.yaw);
        let torque = Vector3::new(
            0.0,
            0.0,
            (self.stall.twist_gain_nm_per_rad * yaw_error).clamp(-limit, limit),
        );
        let elapsed = obs.t - self.step_start;
        let (moving, travelled) = match s.watch {
            Watch::Force => {
                let n = f_base.norm();
                if n == 0.0 {
                    (true, 0.0)
                } else {
                    let d = f_base / n;
                    (
                        obs.velocity.dot(&d).abs() > self.stall.stall_speed_m_s,
                        (obs.endpoint - self.step_origin.0).dot(&d),
                    )
                }
            }
            Watch::Twist => (
                obs.yaw_rate.abs() > self.stall.stall_rate_rad_s,
                (obs.yaw - self.step_origin.1).abs(),
            ),
            // "Still" once dropped far enough; `min_travel` below keeps it waiting until then.
            Watch::Drop => {
                let rest = *self.rest.get_or_insert(self.step_origin.0);
                (
                    false,
                    (obs.endpoint - rest).dot(&(self.mating * Vector3::y())),
                )
            }
            Watch::Time => (true, 0.0),
        };
        let moving = moving || travelled < s.min_travel;
        if moving || elapsed < s.min_s {
            self.still_since = None;
        } else if self.still_since.is_none() {
            self.still_since = Some(obs.t);
        }
        let stalled = self
            .still_since
            .map(|t0| obs.t - t0 >= self.stall.dwell_s)
            .unwrap_or(false);
        if (stalled || elapsed >= s.max_s) && self.step + 1 < self.steps.len() {
            self.step += 1;
            self.still_since = None;
            self.starts[self.step] = obs.t;
            self.step_start = obs.t;
            self.step_origin = (obs.endpoint, obs.yaw);
        }
        HandWrench::base(f_base, torque)
    }

    /// The step of Figure 71 the script is at (2-6).
    pub fn phase(&self) -> usize {
        self.step + 2
    }
}

/// The script on the rig's handle: it sees the plant's true endpoint motion.
struct ScriptHand<'a> {
    script: &'a mut InsertionScript,
    model: &'a heavylift_model::Model,
    data: heavylift_model::Data,
}

impl Hand for ScriptHand<'_> {
    fn act(&mut self, view: &View) -> HandWrench {
        let obs = Observation::of(self.model, &mut self.data, view);
        self.script.command(&obs)
    }
    fn phase(&self) -> usize {
        self.script.phase()
    }
}

/// Geometric success of the insertion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertionSuccess {
    /// A lug is down when its tip is within this of its pocket's bottom, m. Range
    /// (0, pocket depth). Default 0.001.
    pub depth_tolerance_m: f64,
    /// ... and its centre line within the half X clearance plus this of the pocket centre,
    /// m. Range [0, 0.005]. Default 3e-4 (penalty-contact overlap).
    pub lateral_tolerance_m: f64,
    /// The payload is fully forward when within this of the pockets' front walls, m. Range
    /// (0, 0.02]. Default 0.002.
    pub forward_tolerance_m: f64,
    /// A lug has engaged its pocket (`*_lug_engaged_time_s`) once its tip is this far below
    /// the rail surface within the clearance, m. Range (0, pocket depth). Default 0.003
    /// (past the 2 mm rear chamfer).
    pub engage_depth_m: f64,
}

/// Pass limits of the insertion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertionChecks {
    /// Longest accepted insertion time, s. Range (0, 60]. Default 15 (the experienced user
    /// with visual feedback, which the scripted user has: 10 s on average, 6 s best; 20-30 s
    /// without).
    pub max_insertion_time_s: f64,
}

/// Randomised starts (success by geometry over several trials, as insertion benchmarks
/// report it; PEERS), reported for information: metrics `trials.*`, no checks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertionTrials {
    /// Number of trials with friction (0: none), each lasting until 1 s past
    /// `checks.max_insertion_time_s` (at most `timing.duration_s`). Range [0, 100]. Default 8.
    pub count: usize,
    /// Uniform jitter of `start.rear_lug_offset_m`, ± m. Range [0, 0.01]. Default 0.002
    /// (the rear lug 2-6 mm beside its pocket's centre: from on the chamfer to on the rail).
    pub rear_offset_jitter_m: f64,
    /// Uniform jitter of `start.front_lug_offset_m`, ± m. Range [0, 0.02]. Default 0.006
    /// (yaw 0.17°-1.2°).
    pub front_offset_jitter_m: f64,
    /// Uniform jitter of `start.along_m`, ± m (kept within the rear pocket). Range
    /// [0, 0.01]. Default 0.005.
    pub along_jitter_m: f64,
    /// Uniform jitter of `start.height_m`, ± m (kept above 1 mm). Range [0, 0.01]. Default
    /// 0.005.
    pub height_jitter_m: f64,
}

impl InsertionTrials {
    fn validate(&self) -> Result<(), ConfigError> {
        if self.count > 100 {
            return Err(invalid("trials.count", "must be at most 100"));
        }
        in_range(
            "trials.rear_offset_jitter_m",
            self.rear_offset_jitter_m,
            0.0,
            0.01,
        )?;
        in_range(
            "trials.front_offset_jitter_m",
            self.front_offset_jitter_m,
            0.0,
            0.02,
        )?;
        in_range("trials.along_jitter_m", self.along_jitter_m, 0.0, 0.01)?;
        in_range("trials.height_jitter_m", self.height_jitter_m, 0.0, 0.01)
    }

    /// The start of trial `k` (seeded by `seed`): `base` jittered, `along` clamped to
    /// `[−rear_z_tolerance, 0]` and the height to at least 1 mm.
    pub fn start(
        &self,
        base: &InsertionStart,
        seed: u64,
        k: usize,
        rear_z_tol: f64,
    ) -> InsertionStart {
        let mut rng = SplitMix(seed ^ 0x7A0_1D65_0000_0000 ^ (k as u64).wrapping_mul(0x9E37));
        InsertionStart {
            rear_lug_offset_m: base.rear_lug_offset_m + self.rear_offset_jitter_m * rng.symmetric(),
            front_lug_offset_m: base.front_lug_offset_m
                + self.front_offset_jitter_m * rng.symmetric(),
            height_m: (base.height_m + self.height_jitter_m * rng.symmetric()).max(1e-3),
            along_m: (base.along_m + self.along_jitter_m * rng.symmetric()).clamp(-rear_z_tol, 0.0),
        }
    }
}

/// SplitMix64: a seeded, portable uniform generator for the trial starts (a few numbers per
/// run; the `rand` crates are not needed for that).
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [−1, 1).
    fn symmetric(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// The grip's holding torque of the default steps, N·m (`StepParams::hold_nm`).
const HOLD_NM: f64 = 1.0;

/// Every parameter of `adept-two-lug-insertion`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertionParams {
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
    /// Payload mass properties and mounting.
    pub payload: PayloadMass,
    /// The mock-up and its rail (the sim's `TwoLugRailParams`; `include_body` unused).
    pub two_lug: TwoLugRailParams,
    /// How much longer the rear lug is than the front one, m. Range [0, pocket depth).
    /// Default 0.006 (see the module doc: on the SCARA the payload stays level, so the rear
    /// lug can enter its hole first only if it reaches lower).
    pub rear_lug_extra_m: f64,
    /// Penalty contact.
    pub contact: ContactParams,
    /// Start pose of the arm.
    pub placement: PlacementParams,
    /// Start of the payload relative to the rail.
    pub start: InsertionStart,
    /// Stall detection of the scripted user.
    pub stall: StallParams,
    /// Steps 2-6 of Figure 71 and the final hold.
    pub steps: Vec<StepParams>,
    /// Also run the script on the plant without joint friction (metrics suffixed
    /// `.frictionless`, no checks). Default true.
    pub compare_frictionless: bool,
    /// Success.
    pub success: InsertionSuccess,
    /// Pass limits.
    pub checks: InsertionChecks,
    /// Randomised starts of the scripted user, reported for information.
    pub trials: InsertionTrials,
    /// heavylift's insertion mode for the operator's runs and the sweep trials.
    pub operated_controller: super::operated::AdeptOperatedController,
    /// The perceiving operator (AdeptOne scale; [`crate::operator`]).
    pub operator: crate::operator::OperatorParams,
    /// What a sweep trial draws (`heavylift sweep adept-two-lug-insertion`).
    pub envelope: crate::experiments::insertion::operated::EnvelopeParams,
}

/// The perceiving operator at the AdeptOne's scale (the `[operator]` defaults of the TOML).
pub fn adept_operator() -> crate::operator::OperatorParams {
    crate::operator::OperatorParams {
        max_force_n: 20.0,
        max_torque_nm: 2.0,
        rotate_axes: [false, true, false],
        start_s: 0.7,
        standoff_m: 0.005,
        aim_margin_m: 0.002,
        press_force_n: 3.0,
        slide_press_force_n: 1.0,
        slide_speed_m_s: 0.005,
        slide_push_n: 0.6,
        catch_lag_m: 0.003,
        catch_window_m: 0.002,
        insert_force_n: 3.0,
        forward_force_n: 2.0,
        hold_force_n: 3.0,
        align_tolerance_m: 0.004,
        align_tolerance_deg: 1.0,
        level_tolerance_deg: 2.0,
        approach_max_s: 4.0,
        drop_m: 0.003,
        seat_tolerance_m: 0.002,
        stuck_s: 2.0,
        ..crate::operator::OperatorParams::default()
    }
}

/// The sweep envelope at the AdeptOne's scale: the full-scale starts halved (the
/// mock-up is half scale, Appendix F), the yaw only, forces a tenth.
pub fn adept_envelope() -> crate::experiments::insertion::operated::EnvelopeParams {
    crate::experiments::insertion::operated::EnvelopeParams {
        offset_m: [0.05, 0.015, 0.05],
        misalignment_deg: [0.0, 5.0, 0.0],
        min_clearance_m: 0.005,
        force_noise_n: [0.0, 0.2],
        torque_noise_nm: [0.0, 0.02],
        force_drift_n: 0.5,
        torque_drift_nm: 0.05,
        payload_com_error_m: 0.01,
        max_duration_s: 20.0,
        ..Default::default()
    }
}

fn step(
    force: [f64; 3],
    twist: f64,
    watch: Watch,
    min_travel: f64,
    min_s: f64,
    max_s: f64,
) -> StepParams {
    StepParams {
        force_mating_n: force,
        twist_nm: twist,
        hold_nm: HOLD_NM,
        watch,
        min_travel,
        min_s,
        max_s,
    }
}

impl Default for InsertionParams {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "adept-one".into(),
            contact_gain: 0.2,
            timing: TimingParams::adept(1e-4, 20.0),
            controller: ControllerParams::default(),
            plant: default_plant(),
            payload: default_mass(),
            two_lug: default_two_lug(),
            rear_lug_extra_m: 0.006,
            contact: ContactParams::adept_two_lug(),
            placement: default_placement(),
            start: InsertionStart {
                rear_lug_offset_m: 0.004,
                front_lug_offset_m: 0.012,
                height_m: 0.01,
                along_m: -0.02,
            },
            stall: StallParams {
                stall_speed_m_s: 0.002,
                stall_rate_rad_s: 0.002,
                dwell_s: 0.3,
                twist_gain_nm_per_rad: 1000.0,
            },
            steps: vec![
                step([0.0, 3.0, 0.0], 0.0, Watch::Force, 0.005, 0.4, 6.0),
                step([-1.5, 3.0, 0.0], 0.0, Watch::Drop, 0.003, 0.4, 6.0),
                step([0.0, 3.0, 2.0], 0.0, Watch::Force, 0.005, 0.4, 6.0),
                step([0.0, 3.0, 0.3], 3.0, Watch::Drop, 0.011, 0.4, 8.0),
                step([0.0, 3.0, 2.0], 0.0, Watch::Force, 0.0, 0.4, 6.0),
                step([0.0, 3.0, 1.0], 0.0, Watch::Time, 0.0, 0.0, 30.0),
            ],
            compare_frictionless: true,
            success: InsertionSuccess {
                depth_tolerance_m: 0.001,
                lateral_tolerance_m: 3e-4,
                forward_tolerance_m: 0.002,
                engage_depth_m: 0.003,
            },
            checks: InsertionChecks {
                max_insertion_time_s: 15.0,
            },
            trials: InsertionTrials {
                count: 8,
                rear_offset_jitter_m: 0.002,
                front_offset_jitter_m: 0.006,
                along_jitter_m: 0.005,
                height_jitter_m: 0.005,
            },
            operated_controller: super::operated::AdeptOperatedController {
                user_torque_gain: None,
            },
            operator: adept_operator(),
            envelope: adept_envelope(),
        }
    }
}

impl InsertionParams {
    /// The settings of the run.
    pub(crate) fn settings(&self) -> RunSettings {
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
        self.payload.validate()?;
        keyed("two_lug", self.two_lug.validate())?;
        in_range(
            "rear_lug_extra_m",
            self.rear_lug_extra_m,
            0.0,
            self.two_lug.pocket_depth_m - 1e-6,
        )?;
        validate_contact(&self.contact)?;
        let s = &self.start;
        in_range("start.rear_lug_offset_m", s.rear_lug_offset_m, -0.03, 0.03)?;
        in_range(
            "start.front_lug_offset_m",
            s.front_lug_offset_m,
            -0.03,
            0.03,
        )?;
        in_range("start.height_m", s.height_m, 1e-6, 0.1)?;
        in_range(
            "start.along_m",
            s.along_m,
            -self.two_lug.rear_z_tolerance_m,
            0.0,
        )?;
        let st = &self.stall;
        in_range("stall.stall_speed_m_s", st.stall_speed_m_s, 1e-9, 0.05)?;
        in_range("stall.stall_rate_rad_s", st.stall_rate_rad_s, 1e-9, 0.1)?;
        in_range("stall.dwell_s", st.dwell_s, 0.0, 5.0)?;
        in_range(
            "stall.twist_gain_nm_per_rad",
            st.twist_gain_nm_per_rad,
            1e-9,
            1e4,
        )?;
        if self.steps.is_empty() || self.steps.len() > 16 {
            return Err(invalid("steps", "needs 1..=16 steps"));
        }
        for (i, k) in self.steps.iter().enumerate() {
            for (j, f) in k.force_mating_n.iter().enumerate() {
                in_range(&format!("steps[{i}].force_mating_n[{j}]"), *f, -50.0, 50.0)?;
            }
            in_range(&format!("steps[{i}].twist_nm"), k.twist_nm, 0.0, 5.0)?;
            in_range(&format!("steps[{i}].hold_nm"), k.hold_nm, 0.0, 5.0)?;
            in_range(&format!("steps[{i}].min_travel"), k.min_travel, 0.0, 0.1)?;
            in_range(&format!("steps[{i}].min_s"), k.min_s, 0.0, 30.0)?;
            if !(k.max_s.is_finite() && k.max_s > k.min_s && k.max_s <= 60.0) {
                return Err(invalid(
                    &format!("steps[{i}].max_s"),
                    format!("{} is outside (min_s, 60]", k.max_s),
                ));
            }
        }
        let sc = &self.success;
        in_range(
            "success.depth_tolerance_m",
            sc.depth_tolerance_m,
            1e-6,
            self.two_lug.pocket_depth_m,
        )?;
        in_range(
            "success.lateral_tolerance_m",
            sc.lateral_tolerance_m,
            0.0,
            0.005,
        )?;
        in_range(
            "success.forward_tolerance_m",
            sc.forward_tolerance_m,
            1e-6,
            0.02,
        )?;
        in_range(
            "checks.max_insertion_time_s",
            self.checks.max_insertion_time_s,
            1e-6,
            60.0,
        )?;
        self.trials.validate()?;
        super::operated::validate(self)
    }
}

/// Per-lug state in the rail's mating frame at one sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LugState {
    /// Tip depth below the rail surface, m.
    pub(crate) depth: f64,
    /// Across offset from the pocket centre line, m.
    pub(crate) across: f64,
}

/// One insertion run and what its metrics need.
pub(crate) struct InsertionRun {
    pub(crate) rec: RunRecord,
    pub(crate) starts: Vec<f64>,
    pub(crate) mating: Isometry3<f64>,
    pub(crate) tips: [Point3<f64>; 2],
    pub(crate) yaw0: f64,
    pub(crate) lumped: usize,
}

/// The scene of one AdeptOne two-lug insertion: the rig (robot, start pose, contact with
/// the rail), the rail's mating frame, the lug tips and the yaw at which the payload is
/// aligned with the rail.
pub struct InsertionScene {
    /// The rig of the run.
    pub spec: super::rig::RigSpec,
    /// World ← rail mating frame (+y down into the pockets, z along the rail).
    pub mating: Isometry3<f64>,
    /// Lug tip centres (front, rear), payload frame.
    pub tips: [Point3<f64>; 2],
    /// The endpoint yaw at which the payload is aligned with the rail, rad.
    pub aligned_yaw: f64,
    /// The start's yaw against the rail, rad.
    pub yaw0: f64,
    /// Sample points lumped into the contact stiffness.
    pub lumped: usize,
    /// The robot with the payload.
    pub model: heavylift_model::Model,
}

/// The payload's start pose in the rail's mating frame for `s`, and its yaw about the
/// (downward) mating y, rad: the lug offsets across give the yaw, the rear (longer) lug is
/// `height` above the surface, `along` from fully forward.
pub(crate) fn start_in_mating(p: &InsertionParams, s: &InsertionStart) -> (Isometry3<f64>, f64) {
    let spacing = p.two_lug.lug_spacing_m;
    let yaw0 = ((s.front_lug_offset_m - s.rear_lug_offset_m) / spacing).asin();
    let x0 = 0.5 * (s.front_lug_offset_m + s.rear_lug_offset_m);
    let payload_in_mating = Isometry3::from_parts(
        Translation3::new(
            x0,
            -p.two_lug.lug_top_y() - p.rear_lug_extra_m - s.height_m,
            s.along_m,
        ),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw0),
    );
    (payload_in_mating, yaw0)
}

/// Builds the scene of `p` with the plant options and controller settings given (the
/// experiment runs it with friction and without; the operator station steps it live).
pub fn insertion_scene(
    p: &InsertionParams,
    base: &heavylift_model::Model,
    plant: PlantOptions,
    controller: ControllerParams,
) -> Result<InsertionScene, RunError> {
    let (payload_in_mating, yaw0) = start_in_mating(p, &p.start);
    let settings = RunSettings {
        plant,
        controller,
        ..p.settings()
    };
    insertion_scene_at(p, base, settings, p.contact, payload_in_mating, yaw0)
}

/// The scene with the payload starting at `payload_in_mating` (the rail is placed relative
/// to the arm's start pose, [`PlacementParams`]), turned by `yaw0` (rad) from the rail's
/// line, with the contact `contact_params` (the operator's randomised trials).
pub(crate) fn insertion_scene_at(
    p: &InsertionParams,
    base: &heavylift_model::Model,
    settings: RunSettings,
    contact_params: ContactParams,
    payload_in_mating: Isometry3<f64>,
    yaw0: f64,
) -> Result<InsertionScene, RunError> {
    let extra = p.rear_lug_extra_m;
    let mut geometry = lug_geometry_stepped(&p.two_lug, extra)?;
    let rig = side_contact_rig(base, &p.payload, &p.placement, &mut geometry)?;
    let mating = rig.payload_start * payload_in_mating.inverse();
    let rail = keyed("two_lug", p.two_lug.build_rail(mating))?;
    let contact = contact_model(Environment::new().with(rail), geometry, contact_params)?;
    // The payload is aligned with the rail at the start yaw turned back by yaw0: the mating
    // y axis is base −z, so the payload's rotation by yaw0 about it is −yaw0 about base z.
    let aligned_yaw = p.placement.yaw_start_rad + yaw0;
    Ok(InsertionScene {
        spec: rig.spec(contact, settings, false),
        mating,
        tips: lug_tips(&p.two_lug, extra),
        aligned_yaw,
        yaw0,
        lumped: rig.lumped_points,
        model: rig.model,
    })
}

fn insert_once(
    p: &InsertionParams,
    base: &heavylift_model::Model,
    plant: PlantOptions,
    controller: ControllerParams,
    progress: (f64, f64),
) -> Result<InsertionRun, RunError> {
    let scene = insertion_scene(p, base, plant, controller)?;
    let mut script = InsertionScript::new(
        p.steps.clone(),
        p.stall,
        scene.mating.rotation,
        scene.aligned_yaw,
        p.timing.settle_s,
    );
    let mut hand = ScriptHand {
        data: heavylift_model::Data::new(&scene.model),
        model: &scene.model,
        script: &mut script,
    };
    let rec = run(scene.spec, &mut hand, progress)?;
    Ok(InsertionRun {
        rec,
        starts: script.starts,
        mating: scene.mating,
        tips: scene.tips,
        yaw0: scene.yaw0,
        lumped: scene.lumped,
    })
}

/// The lug states of a sample in the rail frame.
pub(crate) fn lug_states(r: &InsertionRun, x: &Sample) -> [LugState; 2] {
    let pm = r.mating.inverse() * x.payload_world;
    r.tips.map(|t| {
        let v = pm * t;
        LugState {
            depth: v.y,
            across: v.x,
        }
    })
}

/// Records the metrics of one insertion run under `suffix` (`""` or `".frictionless"`).
/// Whether the run ended inserted (by geometry), and the insertion time (from the user's
/// first push to the start of the final inserted stretch; NaN if not inserted).
pub(crate) fn insertion_outcome(r: &InsertionRun, p: &InsertionParams) -> (bool, f64) {
    let m_inv = r.mating.inverse();
    let inserted_since = holds_from(&r.rec, |x| {
        inserted_at(p, &m_inv, &r.tips, &x.payload_world)
    });
    let t_ins = inserted_since
        .map(|t| t - p.timing.settle_s)
        .unwrap_or(f64::NAN);
    (inserted_since.is_some(), t_ins)
}

/// The experiment's insertion test at one instant: both lugs in their pockets (centre line
/// within the half clearance plus `success.lateral_tolerance_m`, tip below the rail surface
/// by at least half the pocket depth), the (longer) rear lug at its pocket's bottom (within
/// `success.depth_tolerance_m`) and the payload fully forward (within
/// `success.forward_tolerance_m`). `mating_inv` is the rail frame's inverse, `tips` the lug
/// tips in the payload frame, `payload_world` the payload pose.
pub fn inserted_at(
    p: &InsertionParams,
    mating_inv: &Isometry3<f64>,
    tips: &[Point3<f64>; 2],
    payload_world: &Isometry3<f64>,
) -> bool {
    let sc = p.success;
    let half_clear = 0.5 * p.two_lug.x_clearance_m;
    let pm = mating_inv * payload_world;
    let l = tips.map(|t| {
        let v = pm * t;
        LugState {
            depth: v.y,
            across: v.x,
        }
    });
    let lug_in = |l: &LugState| {
        l.depth >= 0.5 * p.two_lug.pocket_depth_m
            && l.across.abs() <= half_clear + sc.lateral_tolerance_m
    };
    let down = l[1].depth >= p.two_lug.pocket_depth_m - sc.depth_tolerance_m;
    lug_in(&l[0]) && lug_in(&l[1]) && down && pm.translation.vector.z >= -sc.forward_tolerance_m
}

/// The largest contact force of a run, N.
pub(crate) fn peak_contact_force(r: &InsertionRun) -> f64 {
    r.rec
        .samples
        .iter()
        .map(|x| x.contact_force.norm())
        .fold(0.0, f64::max)
}

fn insertion_metrics(out: &mut Outcome, suffix: &str, r: &InsertionRun, p: &InsertionParams) {
    let rec = &r.rec;
    let m_inv = r.mating.inverse();
    let sc = p.success;
    let half_clear = 0.5 * p.two_lug.x_clearance_m;
    let forward = |x: &Sample| (m_inv * x.payload_world).translation.vector.z;
    let (inserted, t_ins) = insertion_outcome(r, p);
    // A lug has engaged its pocket once its centre line is within the clearance and its tip
    // more than `engage_depth_m` below the rail surface.
    let first_in = |k: usize| {
        rec.samples
            .iter()
            .find(|x| {
                let l = lug_states(r, x)[k];
                l.depth >= sc.engage_depth_m
                    && l.across.abs() <= half_clear + sc.lateral_tolerance_m
            })
            .map(|x| x.t - p.timing.settle_s)
            .unwrap_or(f64::NAN)
    };
    out.flag(format!("inserted{suffix}"), inserted);
    out.metric(format!("insertion_time_s{suffix}"), t_ins, "s");
    out.metric(format!("rear_lug_engaged_time_s{suffix}"), first_in(1), "s");
    out.metric(
        format!("front_lug_engaged_time_s{suffix}"),
        first_in(0),
        "s",
    );
    for (i, t) in r.starts.iter().enumerate() {
        out.metric(
            format!("step_start_s.step{}{suffix}", i + 2),
            t - p.timing.settle_s,
            "s",
        );
    }
    if let Some(x) = rec.samples.last() {
        let l = lug_states(r, x);
        out.metric(format!("final_depth_m.front{suffix}"), l[0].depth, "m");
        out.metric(format!("final_depth_m.rear{suffix}"), l[1].depth, "m");
        out.metric(format!("final_across_m.front{suffix}"), l[0].across, "m");
        out.metric(format!("final_across_m.rear{suffix}"), l[1].across, "m");
        out.metric(format!("final_forward_m{suffix}"), forward(x), "m");
    }
    out.metric(
        format!("max_contact_force_n{suffix}"),
        peak_contact_force(r),
        "N",
    );
}

/// Runs `adept-two-lug-insertion`.
pub fn run_insertion(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: InsertionParams = config.typed()?;
    p.validate()?;
    let base = load_robot(&p.robot)?;
    let share = if p.compare_frictionless { 0.5 } else { 1.0 };
    let r = insert_once(&p, &base, p.plant, p.controller, (0.0, share))?;
    let mut out = Outcome::new("adept-two-lug-insertion");
    insertion_metrics(&mut out, "", &r, &p);
    out.metric("initial_yaw_rad", r.yaw0, "rad");
    out.metric("lumped_points", r.lumped as f64, "count");
    out.check_flag("inserted", true);
    out.check("insertion_time_s", "<", p.checks.max_insertion_time_s);
    out.notes.extend(run_notes("insertion", &r.rec));
    if p.compare_frictionless {
        let plant = PlantOptions {
            friction: false,
            ..p.plant
        };
        let controller = ControllerParams {
            feedforward: false,
            gravity_error_j3_n: 0.0,
            ..p.controller
        };
        let f = insert_once(&p, &base, plant, controller, (0.5, 0.5))?;
        insertion_metrics(&mut out, ".frictionless", &f, &p);
        out.notes.push(
            "`.frictionless` metrics: the same script on the plant without joint friction (no \
             feed-forward, no gravity error): separates what the joints' stick-slip does from \
             what the script and the geometry do"
                .into(),
        );
    }
    insertion_trials(&mut out, &p, &base)?;
    let sc = p.success;
    out.notes.push(format!(
        "inserted: both lugs in their pockets (centre lines within the {} mm half clearance + \
         {} mm, tips below half the pocket depth), the rear lug within {} mm of its pocket's \
         bottom and the payload within {} mm of fully forward; insertion_time_s from the \
         user's first push to the start of the final inserted stretch",
        0.5e3 * p.two_lug.x_clearance_m,
        1e3 * sc.lateral_tolerance_m,
        1e3 * sc.depth_tolerance_m,
        1e3 * sc.forward_tolerance_m
    ));
    insertion_outputs(&mut out, &r, &p);
    crate::progress::report(1.0);
    Ok(out)
}

/// The `trials.*` metrics: the script from randomised starts on the plant with friction.
fn insertion_trials(
    out: &mut Outcome,
    p: &InsertionParams,
    base: &heavylift_model::Model,
) -> Result<(), RunError> {
    let t = p.trials;
    if t.count == 0 {
        return Ok(());
    }
    let mut times = Vec::new();
    let mut peaks = Vec::new();
    for k in 0..t.count {
        let start = t.start(&p.start, p.seed, k, p.two_lug.rear_z_tolerance_m);
        // A trial lasts until 1 s past the time check: later insertions fail the check
        // anyway, and the second shows the payload stays in.
        let timing = TimingParams {
            duration_s: p
                .timing
                .duration_s
                .min(p.timing.settle_s + p.checks.max_insertion_time_s + 1.0),
            ..p.timing
        };
        let q = InsertionParams {
            start,
            timing,
            ..p.clone()
        };
        let r = insert_once(&q, base, q.plant, q.controller, (1.0, 0.0))?;
        let (inserted, t_ins) = insertion_outcome(&r, &q);
        let peak = peak_contact_force(&r);
        out.flag(format!("trials.{k}.inserted"), inserted);
        out.metric(format!("trials.{k}.insertion_time_s"), t_ins, "s");
        out.metric(format!("trials.{k}.peak_contact_force_n"), peak, "N");
        out.metric(
            format!("trials.{k}.rear_lug_offset_m"),
            start.rear_lug_offset_m,
            "m",
        );
        out.metric(
            format!("trials.{k}.front_lug_offset_m"),
            start.front_lug_offset_m,
            "m",
        );
        out.metric(format!("trials.{k}.along_m"), start.along_m, "m");
        out.metric(format!("trials.{k}.height_m"), start.height_m, "m");
        if inserted {
            times.push(t_ins);
        }
        peaks.push(peak);
    }
    let n = t.count as f64;
    out.metric("trials.count", n, "count");
    out.metric("trials.success_rate", times.len() as f64 / n, "1");
    out.metric(
        "trials.insertion_time_s_mean",
        crate::metrics::mean(&times),
        "s",
    );
    out.metric(
        "trials.insertion_time_s_max",
        crate::metrics::max(&times),
        "s",
    );
    out.metric(
        "trials.peak_contact_force_n_max",
        crate::metrics::max(&peaks),
        "N",
    );
    out.notes.push(format!(
        "trials.*: {} randomised starts (rear lug offset ±{} mm, front ±{} mm, along ±{} mm, \
         height ±{} mm around [start]) with friction, reported for information",
        t.count,
        1e3 * t.rear_offset_jitter_m,
        1e3 * t.front_offset_jitter_m,
        1e3 * t.along_jitter_m,
        1e3 * t.height_jitter_m
    ));
    Ok(())
}

fn insertion_outputs(out: &mut Outcome, r: &InsertionRun, p: &InsertionParams) {
    let rec = &r.rec;
    let m_inv = r.mating.inverse();
    let lugs = |x: &Sample| lug_states(r, x);
    let depth = chart(
        "Fig71: lug tip depths below the rail surface",
        "time (s)",
        "depth (m)",
        vec![
            PlotSeries::line("front lug", over_time(rec, |s| lugs(s)[0].depth)),
            PlotSeries::line("rear lug", over_time(rec, |s| lugs(s)[1].depth)),
            PlotSeries::line(
                "user step (÷1000)",
                over_time(rec, |s| s.phase as f64 / 1000.0),
            ),
        ],
        vec![("pocket bottom".into(), p.two_lug.pocket_depth_m)],
    );
    let across = chart(
        "Fig71: lug offsets across the rail from the pocket centre lines",
        "time (s)",
        "offset (m)",
        vec![
            PlotSeries::line("front lug", over_time(rec, |s| lugs(s)[0].across)),
            PlotSeries::line("rear lug", over_time(rec, |s| lugs(s)[1].across)),
            PlotSeries::line(
                "payload along the rail",
                over_time(rec, |s| (m_inv * s.payload_world).translation.vector.z),
            ),
        ],
        vec![
            ("+ half clearance".into(), 0.5 * p.two_lug.x_clearance_m),
            ("− half clearance".into(), -0.5 * p.two_lug.x_clearance_m),
        ],
    );
    let forces = chart(
        "Fig71: user and contact forces",
        "time (s)",
        "force (N), torque (N·m)",
        vec![
            PlotSeries::line("|user force|", over_time(rec, |s| s.user_base.force.norm())),
            PlotSeries::line("user twist", over_time(rec, |s| s.user_base.torque.z)),
            PlotSeries::line(
                "|contact force|",
                over_time(rec, |s| s.contact_force.norm()),
            ),
        ],
        vec![],
    );
    out.plots.push(plot(
        "fig71_depths.svg",
        "Figure 71: the rear lug drops in at step 3, the front lug at step 5",
        &depth,
    ));
    out.plots.push(plot(
        "fig71_offsets.svg",
        "Figure 71: lateral alignment and forward travel",
        &across,
    ));
    out.plots.push(plot(
        "fig71_forces.svg",
        "Figure 71: the scripted user's wrench and the contact force",
        &forces,
    ));
    out.series.push(insertion_series(r, "two_lug_insertion"));
}

/// The recorded series of an insertion run (the rig's columns and the lugs' state in the
/// rail frame).
pub(crate) fn insertion_series(r: &InsertionRun, name: &str) -> crate::Series {
    let rec = &r.rec;
    let m = r.mating.inverse();
    let rows: Vec<Vec<f64>> = rec
        .samples
        .iter()
        .map(|s| {
            let l = lug_states(r, s);
            let pm = m * s.payload_world;
            vec![
                l[0].depth,
                l[1].depth,
                l[0].across,
                l[1].across,
                pm.translation.vector.z,
                pm.rotation.scaled_axis().y,
                s.contacts_per_primitive[0] as f64,
                s.contacts_per_primitive[1] as f64,
            ]
        })
        .collect();
    series(
        name,
        rec,
        &[
            "front_lug_depth_m",
            "rear_lug_depth_m",
            "front_lug_across_m",
            "rear_lug_across_m",
            "payload_forward_m",
            "payload_yaw_about_rail_y_rad",
            "contacts_front_lug",
            "contacts_rear_lug",
        ],
        |i, _| rows.get(i).cloned().unwrap_or_default(),
    )
}
