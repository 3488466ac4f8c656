//! The insertion experiments of thesis section 3.3: `force-impact` (3.3.1),
//! `endpoint-spiral` (3.3.2), `aligned-insertion` (3.3.3) and `misaligned-insertion`
//! (3.3.4), on the full-scale manipulator with the 156 kg light payload and its simplified
//! two-lug geometry (3.1, Fig. 16, Table 1).
//!
//! # The closed loop
//! One run is the shared contact rig ([`crate::rig`], built by [`setup::rig_spec`]): the plant ([`heavylift_sim::Plant`]: Table 23/24 joint friction with true sticking, the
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
//! # Which side of the slot
//! The thesis pushes "along the negative payload X axis" towards the slot but never fixes
//! the sign of payload X against the roll axis (2.1.1). Here it matters: the roll axis
//! (joint 6) lies a6 = 0.508 m on the payload's −X side at the endpoint's height, Table 11's
//! joint 6 is soft (K_P = 1470 N·m/rad: 83 % of the ~4700 N/m vertical compliance at the
//! lugs), and the wing friction at the lug tops (0.53 m above the roll axis) adds its moment
//! to the contact load's when the payload slides towards −X: joint 6 yields ~9° and the
//! tilted lugs no longer fit the slot. Sliding towards +X the two moments partly cancel.
//! The insertions therefore start on the −X side and push towards +X; the `variants`
//! section also runs the mirror image (`inserted.mirrored`, reported, never checked).
//!
//! # Contact
//! The thesis's surface contact is *one* spring-damper of 2.7e6 N/m and 5e3 N·s/m (3.3); the
//! plant's contact applies the parameters per sample point, and a lug's top face carries 12
//! samples, so every lug sample has weight 1/12 (`contact_weights.lug_point_weight`): a lug
//! pressed flat is the thesis's spring-damper, not twelve of them (12× stiffer, and 12× the
//! damper's impact spike, which latched the jam watchdog's force limit when the lugs sprang
//! into the slot). The slot experiments sample the lugs at 12.7 mm (35 top-face samples,
//! weight 1/35; [`slot::SLOT_LUG_SPACING_M`]): at 25.4 mm the slot's sharp far edge could
//! sink between a lug's three top samples across and hold a crossing lug back in a way the
//! geometry does not allow.
//!
//! # Dead band
//! None (`controller.force_deadband_n = 0`): the 3.3 simulations have noise-free sensors
//! (3.1 assumption 2) and the thesis uses a dead band only on the laboratory robot (4.4.1).
//! The controller's 3 N magnitude band would shift the 3.3.1 equilibrium to 488 N and take
//! 3·F/|F| off the in-plane spiral push of 3.3.2 (12 % at its start under the 25 N up-push).
//!
//! # Physics step
//! `timing.physics_dt_s = 2.5e-4` (4 plant steps per 1 kHz control period). Both lugs
//! pressed flat are ~5.4e6 N/m and 1e4 N·s/m (a corner on a slot wall is softer) on the
//! ~300 kg the lugs see: ω ≈ 130 rad/s, so semi-implicit Euler's stability limit
//! min(2/ω, 2m/c) ≈ 15 ms is far above the step and ω·dt ≈ 0.03. The step is set by the unweighted
//! contact (`lug_point_weight = 1`, 12× stiffer, ω·dt ≈ 0.12) and checked by convergence:
//! with 5e-4, 2.5e-4 and 1.25e-4 s every event time agrees to 1 ms and every force metric
//! to 0.5 % (impact peaks included), the spiral's areas to 0.1 %. Cost: ~0.3 s of wall
//! time per 10 s simulated.
//!
//! # Success
//! By geometry only ([`geometry`]): a lug is inserted when its top corners and its section
//! at the wing surface lie between the slot walls (within `success.wall_tolerance_m` plus
//! the sample's contact penetration: a pressed penalty contact sinks by that much) and its
//! top corners are within `success.depth_tolerance_m` of the slot bottom, within the wing's
//! length. The payload is inserted once both lugs have been inserted together for
//! `success.hold_s`; the insertion time is when that began. `inserted_at_end` reports the
//! end of the run: an open-loop push kept against the slot wall keeps rolling the payload
//! through the rotational admittance (the wall force acts 0.53 m above the contact sensor),
//! which 3.3.3 notes cannot be corrected with open-loop inputs.
//!
//! # The open-loop pushes over randomised starts (round 2): the options, and why the thesis's defaults stay
//! Round 2 jittered the open-loop start (±3 cm across, ±1 cm up, ±5 cm along; misaligned also
//! ±1° pitch/yaw; the `variants.trials` of that round, replaced by `heavylift sweep` and the
//! perceiving operator, see "Robust insertion" below). Measured success rates (N = 8; N = 32 in brackets)
//! and the effect on the flat-wing experiments, with the thesis's defaults and each option
//! alone:
//!
//! | option | aligned | misaligned | force-impact (err %, settle s, final roll) | spiral frictionless area m² |
//! |---|---|---|---|---|
//! | defaults (thesis) | 8/8 (30/32) | 3/8 (12/32) | 1.18 %, 10.6 s, −6.2° | 1.9715e-3 |
//! | (a) contact feed-forward, joints 4-6, g = 1 | 8/8 (32/32), mirrored inserts | **0/8 (0/32)** | 0.51 %, 2.9 s, −0.1° | 2.052e-3 |
//! | (b) roll admittance K_Ar,z = 3.5e-5 | 8/8 | 0/8 | 0.76 %, 10.7 s, −7.0° | 1.9705e-3 |
//! | (c) rear chamfer 3.18 mm (Table 1, actual) | 8/8 | 3/8 | (flat wing: no effect) | (no effect) |
//! | (d) operator roll PD, 20 N·m/deg, 5 N·m·s/deg, ±100 N·m | 8/8 | 0/8 | (not used) | (not used) |
//!
//! None raises the misaligned rate; (a), (b) and (d) lose even the nominal misaligned start.
//! What the traces show: with the wrist carrying the contact load (a) the payload no longer
//! rolls (≤ 2°) and its yaw stays at the start's −2.6°, and the rear lug slides across the
//! slot rising only ~1 mm. A 46 mm lug is wholly over the 50.8 mm slot for ~5 mm of travel
//! (~0.1 s at the ~50 mm/s of the push across); the admittance law alone lifts it ~3 mm in
//! that window. With the thesis's soft joint 6 (Table 11, no integral) the lug is pushed up by
//! the servo's preloaded deflection and snaps into the slot, and that is how the nominal
//! misaligned start (and the thesis's, with the same gains) catches its rear corner. The
//! roll softness is therefore both what fails 17 of the 20 failures (N = 32: the lug's edge
//! slides under the far wing) and what makes the successes; damping it by (a), (b) or (d)
//! removes both. Lower K_Ar,z (b) or a higher one (1.4e-4: 0/8) are both worse.
//!
//! The choice: the defaults stay the thesis's (open-loop user, soft wrist, no feed-forward),
//! which keeps every nominal thesis result; the misaligned success rate over random starts
//! is reported, not raised. (a) is the recommended option for contact *holding* tasks: it
//! makes force-impact settle 3.7× faster and level, adds 4 % to the spiral's frictionless
//! area (the check's margin goes from 0.4 % to 4.5 %) and inserts the aligned payload from
//! both sides of the slot (`inserted.mirrored`), at the cost of the misaligned corner
//! catch: `--set controller.contact_feedforward.enabled=true`. (d) was a scripted roll loop
//! (removed with the open-loop trials).
//!
//! # Robust insertion: the perceiving operator
//! The open-loop pushes stay the thesis's replication (unchanged checks). A person at the
//! handle does not push open loop: [`operated`] runs the same scene with the perceiving
//! operator ([`crate::operator`]: it sees the payload and the slot noisy, 0.2 s late, at
//! 10 Hz, and feels its own push, ≤ 200 N, ≤ 60 N·m) and heavylift's insertion mode for
//! that operator (`[operated_controller]`): the wrist carries the contact load (option (a)
//! above: with a person closing the loop on the lugs' position, the soft roll that made the
//! open-loop corner catch is only a disturbance) and the handle torque has its own gain
//! `k_U,r = 15` (60 N·m turns the payload 3.6°/s instead of 1.2°/s; the contact admittance
//! `K_Ar` and its stability bound are unchanged). The metrics `operator.*` are the nominal
//! start on both sides; `heavylift sweep aligned-insertion | misaligned-insertion` draws
//! trials from the `[envelope]` (issue 13's defaults: ±10 cm across and along, ±3 cm up,
//! ±5° about every axis, either side, joint friction ×0.7-1.3, contact μ 0.2-0.45, sensor
//! noise and post-tare drift, ±10 % / ±2 cm payload model error, operator delay
//! 0.15-0.35 s).
//!
//! What each change does with the operator in the loop (misaligned-insertion, `heavylift
//! sweep --trials 40 --seed 11`, the same 40 drawn trials each; release):
//!
//! | insertion mode | success | failures | p95 time | peak force max |
//! |---|---|---|---|---|
//! | thesis law (no contact feed-forward, `k_U,r = k_U = 5`) | 28/40 | 9 entered not seated, 1 fell out, 1 one lug, 1 missed the slot | 14.5 s | 1363 N |
//! | contact feed-forward only (`k_U,r = 5`) | 39/40 | 1 entered not seated | 13.7 s | 963 N |
//! | `k_U,r = 15` only (no feed-forward) | 40/40 | — | 12.7 s | 1437 N |
//! | both (the default of `[operated_controller]`) | 40/40 | — | 12.7 s | 1036 N |
//!
//! Either change alone removes most failures of the thesis's law: the feed-forward keeps the
//! wrist from rolling under the slot's friction (the "entered, not seated" failures: the
//! payload rolled in the slot and wedged), the torque gain lets the operator turn the caught
//! payload about its lug before the stuck timer backs it off. Together they succeed as often
//! as the torque gain alone with a 28 % lower peak force (the feed-forward's share), and are
//! kept. Not measured this round: the
//! compliance centre placed at the lugs, an integral in insertion mode, a non-diagonal
//! (Schimmels-Peshkin) admittance. Over N = 200 (seed 11): misaligned 199/200 (Wilson 95 %
//! 97.2-99.9 %; the failure: entered, not seated; p95 13.6 s, peak force 1209 N against the
//! 2500 N limit), aligned 199/200 (one fell out; p95 12.6 s), both start sides; see the
//! README's "Randomised sweeps".

pub mod force_impact;
pub mod geometry;
pub mod operated;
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

/// `heavylift sweep aligned-insertion`: trials of the perceiving operator over the
/// experiment's `[envelope]` ([`operated`]).
pub const ALIGNED_SWEEP: crate::sweep::SweepEntry = crate::sweep::SweepEntry {
    name: "aligned-insertion",
    start_plane_axes: ["start offset across the slot, m", "start offset up, m"],
    trial: operated::trial,
    detail: operated::trial_detail,
};

/// `heavylift sweep misaligned-insertion`.
pub const MISALIGNED_SWEEP: crate::sweep::SweepEntry = crate::sweep::SweepEntry {
    name: "misaligned-insertion",
    start_plane_axes: ["start offset across the slot, m", "start offset up, m"],
    trial: operated::trial,
    detail: operated::trial_detail,
};
