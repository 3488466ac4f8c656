//! The AdeptOne insertion-mode experiments of thesis chapter 4 (issue 7):
//!
//! | experiment | module | thesis |
//! |---|---|---|
//! | `adept-horizontal-impact` | [`impact`] | 4.4.2, Figure 62, Table 10 |
//! | `adept-vertical-impact` | [`impact`] | 4.4.3, Figure 64 |
//! | `adept-chamfer-insertion` | [`compliance`] | 4.4.5.1 (open loop), Figures 65-67 |
//! | `adept-corner-settling` | [`compliance`] | 4.4.5.2 (open loop), Figures 68-70 |
//! | `adept-slot-sliding` | [`two_lug`] | 4.4.5.2 (human tests), Figures 72-75 |
//! | `adept-two-lug-insertion` | [`two_lug`] | 4.4.5.1 (human tests), Figure 71 |
//!
//! # The closed loop ([`rig::run`], on the shared contact rig [`crate::rig`])
//! The plant ([`heavylift_sim::Plant`], `adept-one`, direct drive) carries the chapter-4
//! joint friction of `PlantParams::for_model` (Table 8 on joint 1, 3.34 N·m Coulomb on
//! joint 2, Table 9 without its gravity-error asymmetry on joint 3, 0.1 N·m on joint 4;
//! true sticking), the experiment's payload (mass properties in the plant's and the
//! controller's model) and its penalty contact with the scene. It is driven through its
//! hardware interface by the full [`heavylift_control::Controller`] of
//! `ControllerConfig::adept_one` at 200 Hz (4.1) in **insertion mode**, with the settings
//! of the experiment's `[controller]` section ([`rig::controller_config`]):
//!
//! * the Table 10 law: `K_A = k_contact · 0.01 m/(s·N)` and `k_U = 1/k_contact`, so that
//!   all gains move the free payload alike and press with `F_user/k_contact` in contact;
//!   rotational user admittance 0.01 rad/(s·N·m) (thesis silent; `adept_one`'s value);
//! * small dead bands, 0.1 N / 0.01 N·m (4.4.1: "a small dead zone ... due to sensor
//!   noise"; the values are not given). `adept_one` inherits 3 N / 0.2 N·m from the
//!   full-scale defaults; with those the law's balance `k_U(F_u − w) = F_c − w` gives 38 N
//!   instead of 50 N at k = 0.2 under a 10 N push, which the thesis did not see;
//! * the feed-forward friction models of joints 1-3 (gains 0.9/0.9/0.8, none on joint 4,
//!   on the sign of the velocity only, 4.4.1);
//! * the joint-3 gravity-compensation error of 4.3.4.3 (4.285 N, from a mis-estimated
//!   payload mass, as in `adept_position`): it is what makes Table 9's asymmetric feed-
//!   forward consistent; the sensors are tared during the first `timing.settle_s`, which
//!   removes the contact estimate's bias from that mass error.
//!
//! The scripted user's wrench is set on the plant's handle (handle axes = endpoint axes,
//! converted from the base frame every control period). It acts only on the handle sensor
//! (a "simulated force", 4.4.2) unless `plant.apply_handle_wrench` (the 5 N weight of
//! 4.4.3 also loads the arm). Metrics use the plant's true contact wrench on the payload.
//!
//! # Frames
//! The endpoint is the contact sensor centre (4.2.1), its z axis down (α2 = π). The payload
//! geometry frame ([`rig::payload_in_endpoint`]) is `payload.mount_offset_m` below it with
//! the sim scenes' convention (+Y = insertion direction = down, X = endpoint x); the scenes'
//! mating frames are placed relative to the payload's start pose, itself set by
//! `placement` (endpoint position and yaw, solved by [`rig::solve_ik_yaw`]).
//!
//! # Physics step and lumped contact stiffness
//! Table 18's K_P/E (1.99e5 N/m peg, 1.57e5 N/m two-lug) and B_P/E (931, 1150 N·s/m) are
//! the measured stiffness of the whole payload–environment contact. The sim applies them
//! per sample point; each experiment lumps them by giving every point the weight `1/n`,
//! `n` the points of its main contact (`payload.lumped_points`, 0 = counted from the
//! geometry: the peg's side generatrix against a wall, 9 points; its tip face against the
//! plate, 34; the lugs' side faces, 128-136). The chamfer insertion uses `n = 1`: its main
//! contact is the peg's rim on the chamfer, a single point, and 1/34 of K_P/E would let the
//! rim sink 4 mm into the 3 mm chamfer under 25 N. The stiffest mode is then the peg's flat
//! tip on the hole bottom (34 points × 1.99e5 N/m on joint 3's 3.1 kg: ω ≈ 1500 rad/s, and
//! 2m/c = 1.9e-4 s), so that experiment uses `physics_dt_s = 5e-5`; the others use 1e-4
//! (ω·dt ≤ 0.06; the scene author's bound for the Adept is 5e-5 to 1e-4). Control period
//! 5 ms (50 or 100 plant steps per sample).
//!
//! # Budget (release, one core)
//! horizontal impact 4 × 20 s simulated ≈ 3 s; vertical 20 s ≈ 1 s; chamfer 5 s at 5e-5
//! ≈ 2 s; corner 14 s ≈ 1.4 s; slot 12 s ≈ 3 s; two-lug insertion (10 × 20 s: with and
//! without friction and 8 randomised starts) ≈ 20 s.
//!
//! # What the thesis saw and what these runs show (see each module and the notes)
//! The plant's joint friction is large against the 1 Hz PD gains of Table 17 (joint 2:
//! 3.34 N·m against K_P = 50 N·m/rad, ~9 N at the endpoint; joint 3: 10.3 N against
//! 160 N/m), and sticking is exact. In contact the joints therefore stick while `q_des`
//! integrates the admittance velocity, and move when the PD torque breaks them free: the
//! contact force of k = 1 and 0.5 can wander around 10 N / 20 N (joint 4's stick-slip
//! against the wall's friction torque), and a stuck elbow makes joint 4 (which follows its
//! `q_des`, computed assuming the elbow follows its own) turn the payload. Two things keep
//! this from deciding the results: the feed-forward's velocity dead band
//! (`ControllerConfig::ADEPT_FEEDFORWARD_DEADBAND`: without it `sgn(q̇)` of a joint's creep
//! against the contact fires the whole compensation and the vertical force climbs in 5 N
//! stick-slip stairs, 16-29 N, instead of converging), and, in the human tests, the user's
//! wrench acting on the arm as well as on the handle sensor (4.2.2).

pub mod compliance;
pub mod impact;
pub mod operated;
pub mod params;
pub mod rig;
pub mod scene;
pub mod two_lug;

pub use compliance::{CHAMFER_ENTRY as CHAMFER_INSERTION, CORNER_ENTRY as CORNER_SETTLING};
pub use impact::{HORIZONTAL_ENTRY as HORIZONTAL_IMPACT, VERTICAL_ENTRY as VERTICAL_IMPACT};
pub use two_lug::{INSERTION_ENTRY as TWO_LUG_INSERTION, SLOT_ENTRY as SLOT_SLIDING};

/// `heavylift sweep adept-two-lug-insertion`: trials of the perceiving operator over the
/// experiment's `[envelope]` ([`operated`]).
pub const TWO_LUG_SWEEP: crate::sweep::SweepEntry = crate::sweep::SweepEntry {
    name: "adept-two-lug-insertion",
    start_plane_axes: ["start across the rail, m", "start yaw, deg"],
    trial: operated::trial,
    detail: operated::trial_detail,
};

#[cfg(test)]
mod tests {
    use super::params::ControllerParams;
    use super::rig::{
        controller_config, controller_model, extreme_points, mating_rotation_down,
        model_with_payload, payload_in_endpoint, solve_ik_yaw, yaw_of, Observation,
    };
    use super::scene::{max_drawdown, oscillation_index};
    use super::*;
    use crate::experiments::common::testing::assert_err_names;
    use crate::ExperimentConfig;
    use heavylift_model::{forward_kinematics, Data};
    use nalgebra::Vector3;

    fn config(entry: &crate::ExperimentEntry) -> ExperimentConfig {
        ExperimentConfig::parse(entry.name, entry.toml).unwrap()
    }

    #[test]
    fn embedded_tomls_match_the_parameter_types_and_defaults() {
        let c = config(&HORIZONTAL_IMPACT);
        let p: impact::HorizontalParams = c.typed().unwrap();
        p.validate().unwrap();
        assert_eq!(p, impact::HorizontalParams::default());
        let c = config(&VERTICAL_IMPACT);
        let p: impact::VerticalParams = c.typed().unwrap();
        p.validate().unwrap();
        assert_eq!(p, impact::VerticalParams::default());
        let c = config(&CHAMFER_INSERTION);
        let p: compliance::ChamferParams = c.typed().unwrap();
        p.validate().unwrap();
        assert_eq!(p, compliance::ChamferParams::default());
        let c = config(&CORNER_SETTLING);
        let p: compliance::CornerParams = c.typed().unwrap();
        p.validate().unwrap();
        assert_eq!(p, compliance::CornerParams::default());
        let c = config(&SLOT_SLIDING);
        let p: two_lug::SlotParams = c.typed().unwrap();
        p.validate().unwrap();
        assert_eq!(p, two_lug::SlotParams::default());
        let c = config(&TWO_LUG_INSERTION);
        let p: two_lug::InsertionParams = c.typed().unwrap();
        p.validate().unwrap();
        assert_eq!(p, two_lug::InsertionParams::default());
        for e in [
            HORIZONTAL_IMPACT,
            VERTICAL_IMPACT,
            CHAMFER_INSERTION,
            CORNER_SETTLING,
            SLOT_SLIDING,
            TWO_LUG_INSERTION,
        ] {
            let c = config(&e);
            let t = crate::thesis::thesis_section(&c).unwrap();
            assert!(!t.figures.is_empty() && !t.values.is_empty(), "{}", e.name);
            assert_eq!(c.table["name"].as_str(), Some(e.name));
            assert_eq!(c.table["section"].as_str(), Some(e.section));
        }
    }

    #[test]
    fn validation_and_overrides_name_the_key() {
        let mut c = config(&HORIZONTAL_IMPACT);
        assert_err_names(
            c.set("controller.user_admitance_m_s_n=1"),
            "controller.user_admitance_m_s_n",
        );
        let mut p = impact::HorizontalParams::default();
        p.contact_gains.push(1.5);
        assert_err_names(p.validate(), "contact_gains[4]");
        let mut p = impact::HorizontalParams::default();
        p.controller.force_deadband_transition_n = 1.0;
        assert_err_names(p.validate(), "controller.force_deadband_transition_n");
        let mut p = two_lug::InsertionParams::default();
        p.steps[1].max_s = p.steps[1].min_s;
        assert_err_names(p.validate(), "steps[1].max_s");
        let mut p = two_lug::SlotParams::default();
        p.scene.slot.slot_width_m = 0.02;
        assert_err_names(p.validate(), "scene.slot.slot_width_m");
        // A start pose the arm cannot reach is refused with the key named.
        let mut c = config(&CORNER_SETTLING);
        c.set("placement.endpoint_start_m=[2.0, 0.0, 0.7]").unwrap();
        let e = compliance::run_corner(&c).unwrap_err().to_string();
        assert!(e.contains("placement.endpoint_start_m"), "{e}");
    }

    #[test]
    fn table_10_law_maps_to_the_controller_form() {
        let law = impact::HorizontalParams::default().controller;
        for k in [1.0, 0.5, 0.2, 0.1] {
            let c = controller_config(&law, k);
            // twist = K_A (k_U F_user + F_contact): user admittance K_A k_U = 0.01 for all.
            assert!((c.admittance.translational[0] * c.admittance.user_gain - 0.01).abs() < 1e-15);
            assert!((c.admittance.translational[2] - 0.01 * k).abs() < 1e-15);
            assert!((c.admittance.rotational[2] - 0.01 * k).abs() < 1e-15);
            assert_eq!(c.handle_deadband.force.width, 0.1);
            assert_eq!(c.contact_deadband.torque.width, 0.01);
            // Balance of the dead-banded law: k_U (F_u - w) = F_c - w.
            let f = law.steady_contact_force(10.0, k);
            assert!(((10.0 - 0.1) / k - (f - 0.1)).abs() < 1e-12);
        }
        let no_band = ControllerParams {
            force_deadband_n: 0.0,
            force_deadband_transition_n: 0.0,
            ..law
        };
        assert_eq!(no_band.steady_contact_force(10.0, 0.2), 50.0);
    }

    #[test]
    fn kinematics_helpers_agree_with_the_model() {
        let base = heavylift_model::builtin("adept-one").unwrap();
        let model = model_with_payload(&base, &impact::default_peg_mass());
        let target = Vector3::new(0.45, 0.35, 0.72);
        let q = solve_ik_yaw(&model, &[0.0, 1.5, 0.01, 0.0], &target, 0.3).unwrap();
        let mut d = Data::new(&model);
        forward_kinematics(&model, &mut d, &q).unwrap();
        assert!((d.endpoint.translation.vector - target).norm() < 1e-9);
        assert!((yaw_of(&d.endpoint.rotation) - 0.3).abs() < 1e-9);
        // At yaw 0 the payload geometry frame has the scenes' mating orientation (+Y down):
        // a payload aligned for insertion is a pure translation of the mating frame.
        let q0 = solve_ik_yaw(&model, &[0.0, 1.5, 0.01, 0.0], &target, 0.0).unwrap();
        forward_kinematics(&model, &mut d, &q0).unwrap();
        let e = super::rig::to_isometry(&d.endpoint);
        let payload = e * payload_in_endpoint(0.01);
        assert!((payload.rotation.angle_to(&mating_rotation_down(0.0))) < 1e-9);
        assert!((payload.rotation * Vector3::y() - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        // The payload's mass moved the model: the constant joint-3 hold is m_total g.
        let mut d = Data::new(&model);
        heavylift_model::gravity_torques(&model, &mut d, &q0, &model.gravity).unwrap();
        let m = 1.02 + 2.09;
        assert!(
            (d.gravity_torque[2].abs() - m * 9.81).abs() < 1e-9,
            "{}",
            d.gravity_torque[2]
        );
        // The controller's gravity error is obtained exactly (the hold is linear in mass).
        let (_, got) = controller_model(&model, &q0, 4.285).unwrap();
        assert!((got - 4.285).abs() < 1e-9, "{got}");
    }

    #[test]
    fn lumping_counts_the_face_in_contact() {
        let peg = impact::default_peg();
        let g = peg.build_peg().unwrap();
        // Side generatrix facing +X: one sample per ring, L/spacing + 1 rings (the cap's
        // rim sample coincides with the last ring's and is merged).
        let rings = (peg.peg_length_m / peg.sampling.max_spacing_m).ceil() as usize + 1;
        assert_eq!(extreme_points(&g, &Vector3::x()), rings);
        // Tip face (+Y): the centre and ceil(r/spacing) rings of ceil(16·i/n) (>= 6) points.
        let r = 0.5 * peg.peg_diameter_m;
        let n = (r / peg.sampling.max_spacing_m).ceil() as usize;
        let cap: usize = 1
            + (1..=n)
                .map(|i| ((16.0 * i as f64 / n as f64).ceil() as usize).max(6))
                .sum::<usize>();
        assert_eq!(extreme_points(&g, &Vector3::y()), cap);
    }

    #[test]
    fn metric_helpers() {
        let rise: Vec<f64> = (0..=10).map(|i| i as f64).collect();
        assert!(oscillation_index(&rise, 10.0).abs() < 1e-12);
        // One overshoot to 12 before settling at 10 adds 2 × 2/10.
        let over = [0.0, 5.0, 12.0, 10.0];
        assert!((oscillation_index(&over, 10.0) - 0.4).abs() < 1e-12);
        // A bounce (10 → 0 → 10) adds 2.
        let bounce = [0.0, 10.0, 0.0, 10.0];
        assert!((oscillation_index(&bounce, 10.0) - 2.0).abs() < 1e-12);
        assert_eq!(max_drawdown(&[0.0, 1.0, 2.0, 3.0]), 0.0);
        assert!((max_drawdown(&[0.0, 2.0, 1.5, 3.0, 2.0]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn scripted_user_moves_on_only_after_moving_and_stopping() {
        let p = two_lug::InsertionParams::default();
        let mut s = two_lug::InsertionScript::for_test(p.steps.clone(), p.stall, 0.6);
        let obs = |t: f64, y: f64, vy: f64| Observation {
            t,
            endpoint: Vector3::new(0.0, 0.0, -y),
            velocity: Vector3::new(0.0, 0.0, -vy),
            yaw: 0.0,
            yaw_rate: 0.0,
        };
        // Nothing before the start.
        assert_eq!(s.command(&obs(0.1, 0.0, 0.0)).force, Vector3::zeros());
        // Step 2 pushes down (+y in rail axes = base −z) and the payload does not move yet
        // (joint friction): the user keeps pushing however long it stays still.
        let mut t = 0.6;
        while t < 3.0 {
            let c = s.command(&obs(t, 0.0, 0.0));
            assert!(c.force.z < 0.0);
            t += 0.005;
        }
        assert_eq!(s.phase(), 2);
        // It moves 10 mm down, then stops: after the dwell the user moves on to step 3.
        let mut y = 0.0;
        while y < 0.01 {
            y += 0.05 * 0.005;
            s.command(&obs(t, y, 0.05));
            t += 0.005;
        }
        let stop = t;
        while t < stop + p.stall.dwell_s + 0.02 {
            s.command(&obs(t, y, 0.0));
            t += 0.005;
        }
        assert_eq!(s.phase(), 3);
        assert!(
            (s.starts[1] - stop - p.stall.dwell_s).abs() < 0.011,
            "{:?}",
            s.starts
        );
    }

    #[test]
    fn drop_cue_and_grip() {
        use super::two_lug::{StallParams, StepParams, Watch};
        let stall = StallParams {
            stall_speed_m_s: 0.002,
            stall_rate_rad_s: 0.002,
            dwell_s: 0.3,
            twist_gain_nm_per_rad: 1000.0,
        };
        let step = |watch, min_travel, twist_nm| StepParams {
            force_mating_n: [-1.5, 3.0, 0.0],
            twist_nm,
            hold_nm: 1.0,
            watch,
            min_travel,
            min_s: 0.4,
            max_s: 6.0,
        };
        let steps = vec![
            step(Watch::Drop, 0.003, 0.0),
            step(Watch::Drop, 0.011, 3.0),
            step(Watch::Time, 0.0, 0.0),
        ];
        let mut s = two_lug::InsertionScript::for_test(steps, stall, 0.0);
        // Rail y is base −z: a drop lowers base z. yaw in base.
        let obs = |t: f64, drop: f64, yaw: f64| Observation {
            t,
            endpoint: Vector3::new(0.0, 0.0, -drop),
            velocity: Vector3::zeros(),
            yaw,
            yaw_rate: 0.0,
        };
        // Step 3: still (not dropped) for 2 s: the user keeps pushing sideways.
        let mut t = 0.0;
        while t < 2.0 {
            s.command(&obs(t, 0.0, 0.0));
            t += 0.005;
        }
        assert_eq!(s.phase(), 2);
        // The grip resists a yaw away from the step's start yaw, up to hold_nm.
        let c = s.command(&obs(t, 0.0, 1e-4));
        assert!((c.torque.z + 0.1).abs() < 1e-12, "{}", c.torque.z);
        let c = s.command(&obs(t, 0.0, -0.01));
        assert_eq!(c.torque.z, 1.0);
        // The rear lug drops 3 mm: dwell_s later the user is at step 5.
        let drop_t = t;
        while t < drop_t + 0.25 {
            s.command(&obs(t, 0.004, 0.0));
            t += 0.005;
        }
        assert_eq!(s.phase(), 2);
        while t < drop_t + 0.35 {
            s.command(&obs(t, 0.004, 0.0));
            t += 0.005;
        }
        assert_eq!(s.phase(), 3);
        // Step 5 twists toward the aligned yaw (0 here) at up to 3 N·m, and waits for a
        // drop of 11 mm below the rest height of the first drop step, not of its own start.
        let c = s.command(&obs(t, 0.004, 0.01));
        assert_eq!(c.torque.z, -3.0);
        let t5 = t;
        while t < t5 + 1.0 {
            s.command(&obs(t, 0.008, 0.0));
            t += 0.005;
        }
        assert_eq!(
            s.phase(),
            3,
            "8 mm below rest is not yet the front lug's drop"
        );
        while t < t5 + 1.5 {
            s.command(&obs(t, 0.012, 0.0));
            t += 0.005;
        }
        assert_eq!(s.phase(), 4);
    }

    #[test]
    fn frictionless_horizontal_impact_settles_at_the_law() {
        // k = 1 on the frictionless arm: the contact force must settle at the dead-banded
        // law's balance, the peg must touch the wall, and no fault may latch.
        let mut c = config(&HORIZONTAL_IMPACT);
        for s in [
            "contact_gains=[1.0]",
            "plant.friction=false",
            "controller.feedforward=false",
            "controller.gravity_error_j3_n=0.0",
            "timing.duration_s=3.0",
            "metrics.steady_window_s=0.5",
        ] {
            c.set(s).unwrap();
        }
        let out = impact::run_horizontal(&c).unwrap();
        let m = |k: &str| out.metrics[k].as_f64().unwrap();
        assert!(
            m("law_error_pct.k1") < 0.5,
            "{}",
            m("steady_contact_force_n.k1")
        );
        // From the push (at settle_s): 3 cm at 0.1 m/s behind the 1 Hz loops.
        assert!(m("impact_time_s.k1") > 0.3 && m("impact_time_s.k1") < 1.0);
        assert!((m("impact_speed_m_s.k1") - 0.1).abs() < 0.01);
        assert!(
            out.notes.iter().all(|n| !n.contains("fault")),
            "{:?}",
            out.notes
        );
        assert!(!out.plots.is_empty() && !out.series.is_empty());
    }
}
