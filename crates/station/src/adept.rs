//! The AdeptOne two-lug insertion (`adept-two-lug-insertion`, thesis 4.4.5.1) as a station
//! scenario: the experiment's scene ([`two_lug::insertion_scene`]) and contact rig
//! ([`rig::rig_spec`], [`heavylift_experiments::rig::Rig`]) without its scripted user, and
//! its insertion test ([`two_lug::inserted_at`]) as the success criterion.

use heavylift_experiments::experiments::adept_insertion::{rig, scene, two_lug};
use heavylift_experiments::ExperimentConfig;
use nalgebra::{Isometry3, Point3};

use crate::scenario::{
    adept_scene, info_of_solid, pose16, shapes_of_payload, PosedShape, Rig, ScenarioSpec,
    ShapeInfo, Start,
};
use crate::task::{elapsed, ScenarioStatus, Task, TaskSample};
use crate::StationError;

/// How long the experiment's insertion test must hold for the station to call it a
/// success, s. The experiment asks that the run *ends* inserted (its last step holds for up
/// to 30 s); a live session has no end, so the station asks for this hold instead.
const HOLD_S: f64 = 0.5;

/// Builds the scenario.
pub(crate) fn build(spec: &ScenarioSpec, config: ExperimentConfig) -> Result<Rig, StationError> {
    let mut p: two_lug::InsertionParams = config.typed()?;
    p.validate()?;
    if spec.start == Start::Random {
        p.start = p
            .trials
            .start(&p.start, p.seed, 0, p.two_lug.rear_z_tolerance_m);
    }
    let base = scene::load_robot(&p.robot)?;
    let sc = two_lug::insertion_scene(&p, &base, p.plant, p.controller)?;
    let model = sc.model.clone();
    let t = p.timing;
    let mut info = adept_scene(
        spec,
        &model,
        p.seed,
        (t.control_period_s, t.physics_dt_s),
        format!(
            "the experiment's insertion test: both lugs in their pockets (centre lines within \
             the half clearance + {:.1} mm), the rear lug at its pocket's bottom (within {:.1} mm) \
             and the payload fully forward (within {:.1} mm), held for {HOLD_S} s; time counts \
             from your first push",
            1e3 * p.success.lateral_tolerance_m,
            1e3 * p.success.depth_tolerance_m,
            1e3 * p.success.forward_tolerance_m,
        ),
    );
    info.environment = sc
        .spec
        .contact
        .environment()
        .solids
        .iter()
        .map(info_of_solid)
        .collect();
    info.payload = shapes_of_payload(sc.spec.contact.payload());
    // The target: the payload fully inserted (mating frame: lug tips at the pocket bottom).
    let down = Isometry3::translation(0.0, p.two_lug.pocket_depth_m - sc.tips[1].y, 0.0);
    info.targets = vec![PosedShape {
        label: "inserted".into(),
        shape: ShapeInfo::Box {
            half_extents_m: [
                0.5 * p.two_lug.lug_width_m,
                0.5 * p.two_lug.lug_height_m,
                0.5 * p.two_lug.lug_spacing_m + 0.5 * p.two_lug.lug_length_m,
            ],
        },
        pose: pose16(
            &(sc.mating
                * down
                * Isometry3::translation(
                    0.0,
                    p.two_lug.body_radius_m + 0.5 * p.two_lug.lug_height_m,
                    0.0,
                )),
        ),
    }];
    let hold = ((HOLD_S / t.control_period_s).round() as usize).max(1);
    let task = Task::Adept(Box::new(AdeptTask {
        mating_inv: sc.mating.inverse(),
        tips: sc.tips,
        pocket_depth_m: p.two_lug.pocket_depth_m,
        params: p.clone(),
        hold,
        run: 0,
        status: ScenarioStatus {
            phase: "slide the lugs along the rail into their pockets (insertion mode)".into(),
            ..ScenarioStatus::default()
        },
    }));
    let spec = rig::rig_spec(sc.spec)?;
    let (tare, start_mode) = (spec.tare, spec.mode);
    Ok(Rig {
        rig: heavylift_experiments::rig::Rig::new(spec)?,
        model,
        start_mode,
        tare,
        task,
        scene: info,
        config,
    })
}

/// Success tracking of the AdeptOne two-lug insertion.
pub(crate) struct AdeptTask {
    mating_inv: Isometry3<f64>,
    tips: [Point3<f64>; 2],
    pocket_depth_m: f64,
    params: two_lug::InsertionParams,
    hold: usize,
    run: usize,
    status: ScenarioStatus,
}

impl AdeptTask {
    pub(crate) fn status(&self) -> &ScenarioStatus {
        &self.status
    }

    pub(crate) fn update(&mut self, s: &TaskSample) {
        let st = &mut self.status;
        st.elapsed_s = elapsed(s);
        let now = two_lug::inserted_at(
            &self.params,
            &self.mating_inv,
            &self.tips,
            &s.s.payload_world,
        );
        st.inserted = now;
        // The experiment's peak: the magnitude of the true contact force.
        let force = s.s.contact_force.norm();
        st.contact_force_n = force;
        st.peak_contact_force_n = st.peak_contact_force_n.max(force);
        st.tracking_error_m = (s.s.desired - s.s.endpoint).norm();
        st.max_tracking_error_m = st.max_tracking_error_m.max(st.tracking_error_m);
        self.run = if now { self.run + 1 } else { 0 };
        if !st.success && self.run >= self.hold {
            st.success = true;
            let start = s.t - (self.hold - 1) as f64 * s.dt;
            st.time_to_success_s = s.first_input_t.map(|t0| start - t0);
        }
        let pm = self.mating_inv * s.s.payload_world;
        let depth = self.tips.map(|t| (pm * t).y);
        let mm = |d: f64| format!("{:.1} mm", 1e3 * d.max(0.0));
        st.phase = if st.success {
            "inserted".into()
        } else if now {
            "both lugs in their pockets: hold".into()
        } else if depth.iter().any(|d| *d > 0.0) {
            format!(
                "lugs entering: front {} / rear {} deep (pockets {:.0} mm)",
                mm(depth[0]),
                mm(depth[1]),
                1e3 * self.pocket_depth_m
            )
        } else if s.s.contacts_per_primitive.iter().any(|c| *c > 0) {
            "on the rail: slide along it and feel for the pockets".into()
        } else {
            "free: lower the lugs onto the rail".into()
        };
        st.score = format!(
            "{} · peak contact force {:.1} N · front {} / rear {} deep",
            match st.time_to_success_s {
                Some(t) if st.success =>
                    format!("inserted in {t:.1} s (thesis: 10 s average, 6 s best)"),
                _ if st.success => "inserted".into(),
                _ => "not inserted".into(),
            },
            st.peak_contact_force_n,
            mm(depth[0]),
            mm(depth[1]),
        );
    }
}
