//! The insertion experiments of thesis section 3.3: `force-impact` (3.3.1),
//! `endpoint-spiral` (3.3.2), `aligned-insertion` (3.3.3) and `misaligned-insertion`
//! (3.3.4), on the full-scale manipulator with the 156 kg light payload and its simplified
//! two-lug geometry (3.1, Fig. 16, Table 1).
//!
//! # The closed loop
//! The plant ([`heavylift_sim::Plant`]: Table 23/24 joint friction with true sticking, the
//! heavy-lift base actuators, roller screws and 10 ms actuator lag, penalty contact of the
//! sampled two-lug payload with the wing, ideal sensors) is driven at 1 kHz by the full
//! [`heavylift_control::Controller`] in **insertion mode**: the two-sensor admittance law
//! (2.15-2.18, K_At = K_Ar = 7.0e-5, k_U = 5), the contact estimate with the payload weight
//! removed at the current orientation, a tare at the start, the smooth dead band, integral
//! action off, the load-cell force loops on joints 1-3, observers frozen and the jam
//! watchdog. The scripted user force is set on the plant's handle and read by its handle
//! sensor; it is not applied physically to the arm (3.3: the user input is a force in the
//! endpoint frame; the plant's `apply_handle_wrench` is off).
//!
//! # The 20 % of joint 4-6 friction left uncompensated
//! Done as the thesis did ("unless otherwise specified, the friction in joints 4-6 is
//! reduced by 80 %", 3.3): `friction.method = "plant-scaled"` scales the plant's joint 4-6
//! Table 24 laws by `friction.uncompensated_fraction` (0.2) and turns the controller's
//! feed-forward off. `friction.method = "feedforward"` instead keeps the full plant friction
//! and gives the controller the plant's own laws with gain `1 − fraction` — a feed-forward
//! on `sgn(q̇)` cannot hold static friction, so it is the harsher variant. Joints 1-3 keep
//! their full Table 23 friction, compensated by the force loops (3.3: "friction
//! compensation is identical in joints 1-3"). `friction.enabled = false` is the frictionless
//! manipulator.
//!
//! # Where the wing is
//! The reference insertion pose `pose.q_ref` = (0, −60°, 1.124 m, 60°, 30°, 180°) is a
//! mid-range arm (base pitch and extension mid-range), end pitch equal to minus the base
//! pitch (the payload is then exactly level: payload +Y straight up), end yaw 30° as at
//! point A of the representative task (singularity measure 0.73 against the threshold
//! 0.02), roll 180° (lugs up). Point F of 3.2.1 is "within 5 centimeters of the insertion
//! point" with the payload level under the wing; this is such a pose. The wing's mating
//! frame is the payload frame at `q_ref` raised to the lug tops (slot centred on and aligned
//! with the lugs, wing surface touching them), so `q_ref` raised by the slot depth is the
//! fully inserted pose. Each experiment starts from the reference payload pose moved by
//! `pose.offset_m` (payload axes) and turned by `pose.misalignment_deg`, solved for the
//! joints by inverse kinematics.
//!
//! # Physics step
//! `timing.physics_dt_s = 2.5e-4` (4 plant steps per 1 kHz control period). The contact is
//! 2.7e6 N/m and 5e3 N·s/m per sample point (3.3); a lug face pressed flat on the wing has
//! 12 points, both lugs 24 (the runs reach ~30): k ≈ 6.5e7 N/m, c ≈ 1.2e5 N·s/m on the
//! ~300 kg the lugs see. Semi-implicit Euler is stable below min(2/ω, 2m/c) ≈ 4 ms and
//! accurate (ω·dt ≤ 0.2) below ~0.4 ms; the joint-6 roll mode against the lugs' tangential
//! springs is of the same order. 5e-4 s is stable but at the edge of accuracy; 2.5e-4 s
//! keeps ω·dt ≈ 0.12 and costs ~4 µs per step of contact plus the multibody step, well
//! inside the 30 s budget per experiment.
//!
//! # Success
//! By geometry only ([`geometry`]): a lug is inserted when its top corners and its section
//! at the wing surface lie between the slot walls and its top corners are within
//! `success.depth_tolerance_m` of the slot bottom; the insertion time is the start of the
//! final stretch during which both lugs are inserted.

pub mod force_impact;
pub mod geometry;
pub mod params;
pub mod plots;
pub mod setup;
pub mod slot;
pub mod spiral;

/// The reference insertion configuration (see the module documentation).
pub fn default_q_ref() -> Vec<f64> {
    use std::f64::consts::{FRAC_PI_3, FRAC_PI_6, PI};
    vec![0.0, -FRAC_PI_3, 1.124, FRAC_PI_3, FRAC_PI_6, PI]
}

/// The two-lug payload with the Table 1 lug widths written as the experiment files state
/// them (50.8 − 3.61 = 47.19 mm, 50.8 − 4.74 = 46.06 mm), otherwise
/// [`heavylift_sim::scenes::LightPayloadParams::default`].
pub fn default_payload() -> heavylift_sim::scenes::LightPayloadParams {
    heavylift_sim::scenes::LightPayloadParams {
        front_lug_width_m: 0.04719,
        rear_lug_width_m: 0.04606,
        ..Default::default()
    }
}

pub use force_impact::ENTRY as FORCE_IMPACT;
pub use slot::{ALIGNED_ENTRY as ALIGNED_INSERTION, MISALIGNED_ENTRY as MISALIGNED_INSERTION};
pub use spiral::ENTRY as ENDPOINT_SPIRAL;
