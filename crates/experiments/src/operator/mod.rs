//! The perceiving operator: a model of a practised person inserting a two-lug payload with the
//! handle, who sees and feels but never reads the plant.
//!
//! # What it gets, and nothing else
//! [`Operator::step`] takes a [`Perception`] only: the payload's and the slot's poses as seen
//! (noisy, biased, delayed, refreshed at ~10 Hz: [`Eyes`]) and the wrench the operator itself
//! applies. It returns the handle wrench (base frame), bounded in magnitude
//! ([`OperatorParams::max_force_n`], [`OperatorParams::max_torque_nm`]) and in rate (a person
//! cannot change a push instantly: [`OperatorParams::reaction_s`] from zero to full). The rig's
//! truth reaches it only through [`PerceivingHand`], which owns the eyes; the operator type has
//! no access to the plant, and a test runs it against a world without any plant at all.
//!
//! Static knowledge a practised person has is given once ([`TaskKnowledge`]): where the lugs
//! are on the payload, the slot's width and depth, how deep each lug goes, whether the payload
//! must end "fully forward"; and the controller's feel ([`Feel`]): how fast the payload moves
//! per newton (and per newton-metre) of push in free space.
//!
//! # How fast it may correct: McRuer's crossover model
//! A practised person closing a visual loop adapts so that person × controlled element ≈
//! `ω_c·e^(−τ s)/s` near the crossover `ω_c` (McRuer and Krendel, AGARDograph 188, 1974).
//! The admittance law makes the payload an integrator of the push (velocity = gain × force),
//! so the operator is a proportional loop on what it sees: force = `ω_c/G`·error with `G` the
//! free-space gain of [`Feel`], and the same for the rotations. `ω_c` is
//! [`OperatorParams::crossover_rad_s`] (default 1.5 rad/s); it is refused above
//! `1/(delay + frame period)` (phase margin of at least ~33°), so a faster, oracle-like
//! correction is not expressible.
//!
//! # The phases (a person's strategy, after thesis 4.4.5.1 and Figure 71)
//! Positions are those seen, in the seen slot frame (x across, y into the slot, z along it),
//! low-passed over [`OperatorParams::smoothing_s`] as a person's estimate is.
//!
//! 1. [`Phase::Approach`]: bring the payload below the slot, `standoff_m` out of it, to one
//!    side: the lugs' tips wholly on the surface beside the slot (`aim_margin_m` past its
//!    edge), on the side the payload starts on; level it and turn it parallel to the slot.
//! 2. [`Phase::Contact`]: push into contact (`press_force_n`); the surface levels the lugs.
//! 3. [`Phase::Slide`]: keep pressing and slide across at `slide_speed_m_s`, towards the slot
//!    and beyond it. Both lugs dropping in (their middle seen `drop_m` inside) goes to 5; the
//!    payload no longer following the slide (lagging `catch_lag_m` for `dwell_s`: "not able
//!    to move sideways", 4.4.5.1) means one lug has caught the slot: 4.
//! 4. [`Phase::Engage`]: turn about the caught lug (yaw torque, and a push of the lugs' middle
//!    to the slot's centre line) until the other lug drops in too.
//! 5. [`Phase::PushIn`]: both in: push in (`insert_force_n`) while centring and levelling,
//!    until both tips are seen seated; then, where the task asks for it, [`Phase::Forward`]:
//!    push along the slot until the payload stops (Figure 71 step 6).
//! 6. [`Phase::Seated`]: keep pushing (`hold_force_n`), level and centred.
//!
//! Stuck — the slide passes the slot without a drop, or a phase makes no progress for
//! `stuck_s` — it backs off ([`Phase::BackOff`]: pull out past the standoff) and starts again
//! from the side it is now on, at most `max_retries` times ([`Phase::GaveUp`]).

mod perception;

pub use perception::{AppliedWrench, Eyes, EyesParams, Perception};

use nalgebra::{Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::rig::{Hand, HandWrench, View};
use crate::ConfigError;
use perception::in_range;

/// The operator's parameters (the `[operator]` block of an experiment's TOML). Units SI.
/// Defaults are the full-scale values; the AdeptOne experiments set their own in their TOML.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorParams {
    /// How the operator sees.
    pub eyes: EyesParams,
    /// Largest |handle force|, N. Range (0, 2000]. Default 200 (issue 13; full scale).
    pub max_force_n: f64,
    /// Largest |handle torque|, N·m. Range [0, 500]. Default 60.
    pub max_torque_nm: f64,
    /// Time to change the push from zero to `max_force_n` (and the torque likewise), s: the
    /// slew limit of a human arm. Range [0.01, 2]. Default 0.25.
    pub reaction_s: f64,
    /// McRuer crossover frequency of every visual loop, rad/s. Range (0, 1/(eyes.delay_s +
    /// 1/eyes.rate_hz)]. Default 0.8.
    pub crossover_rad_s: f64,
    /// Time constant of the operator's estimate of what it sees, s. Range [0, 2]. Default
    /// 0.15.
    pub smoothing_s: f64,
    /// Lead of the visual loops (McRuer's `T_L`): the operator acts on the error it sees
    /// minus `lead_s` × the rate it sees, so it slows the payload before the target rather
    /// than after it, s. Range [0, 2]. Default 0.25.
    pub lead_s: f64,
    /// Which rotations (about the slot's x, y, z) the operator corrects by a handle torque.
    /// Default all three (full scale); the SCARA only turns about y.
    pub rotate_axes: [bool; 3],
    /// When the operator starts, s. Range [0, 30]. Default 0.5.
    pub start_s: f64,
    /// Distance of the lug tips out of the slot during the approach, m. Range (0, 0.2].
    /// Default 0.02.
    pub standoff_m: f64,
    /// How far past the slot's edge the lug tips are aimed before the slide (the whole lug on
    /// the surface), m. Range [0, 0.1]. Default 0.005.
    pub aim_margin_m: f64,
    /// Push into contact, N. Range [0, max_force_n]. Default 100.
    pub press_force_n: f64,
    /// Push into the surface while sliding and turning (light, against the surface's
    /// friction; a lug over the slot rises into it at `k_U·K_At` × this), N. Range [0,
    /// max_force_n]. Default 80.
    pub slide_press_force_n: f64,
    /// Slide speed across the slot, m/s. Range (0, 0.2]. Default 0.025 (a lug crossing the
    /// slot's few millimetres of clearance must rise into it before the far wall).
    pub slide_speed_m_s: f64,
    /// A steady sideways push towards the slot during the slide, on top of the push that
    /// follows the aim: a person leans into the slide rather than waiting for the aim's lag
    /// to build up the push that breaks the surface's friction, N. Range [0, max_force_n].
    /// Default 0 (optional in the TOML).
    #[serde(default)]
    pub slide_push_n: f64,
    /// With a lug over the slot, the slide waits for the payload when it lags the aim by
    /// this much; lagging that much for `dwell_s` is a lug caught by the slot, m. Range
    /// (0, 0.1]. Default 0.02.
    pub catch_lag_m: f64,
    /// A lug is "over the slot" (can catch) when its centre line is within the clearance plus
    /// this of the slot's, m. Range [0, 0.05]. Default 0.004.
    pub catch_window_m: f64,
    /// Push in once both lugs are in, N. Range [0, max_force_n]. Default 100 (the steady
    /// 500 N against the slot bottom stays below the jam watchdog's 1000 N floor).
    pub insert_force_n: f64,
    /// Push along the slot at the end (Figure 71 step 6; 0 = none), N. Range [0,
    /// max_force_n]. Default 0.
    pub forward_force_n: f64,
    /// Push kept once seated, N. Range [0, max_force_n]. Default 100 (as `insert_force_n`:
    /// a lighter push lets the wrist's gravity-compensation error sag the payload out).
    pub hold_force_n: f64,
    /// Tolerance of the approach across the slot, m. Range (0, 0.05]. Default 0.015.
    pub align_tolerance_m: f64,
    /// Tolerance of the approach on the turn about the insertion axis (slot y), deg. Range
    /// (0, 10]. Default 1.
    pub align_tolerance_deg: f64,
    /// Tolerance of the approach on the other two angles (the surface levels them in
    /// contact), deg. Range (0, 10]. Default 2.
    pub level_tolerance_deg: f64,
    /// How long a condition must be seen before the operator moves on, s. Range [0, 5].
    /// Default 0.3.
    pub dwell_s: f64,
    /// Longest approach before pressing anyway, s. Range (0, 60]. Default 6.
    pub approach_max_s: f64,
    /// A lug tip seen this far inside the slot is in, m. Range (0, 0.05]. Default 0.008 (a
    /// seen pitch error of 0.5° moves a tip 0.68 m from the middle by 6 mm).
    pub drop_m: f64,
    /// A lug is seen seated within this of its seated depth, m. Range (0, 0.02]. Default
    /// 0.004.
    pub seat_tolerance_m: f64,
    /// No progress for this long is stuck, s. Range (0, 30]. Default 2.5.
    pub stuck_s: f64,
    /// Back-offs and slides back before giving up. Range [0, 10]. Default 3.
    pub max_retries: u32,
}

impl Default for OperatorParams {
    fn default() -> Self {
        Self {
            eyes: EyesParams::default(),
            max_force_n: 200.0,
            max_torque_nm: 60.0,
            reaction_s: 0.25,
            crossover_rad_s: 0.8,
            smoothing_s: 0.15,
            lead_s: 0.25,
            rotate_axes: [true; 3],
            start_s: 0.5,
            standoff_m: 0.02,
            aim_margin_m: 0.005,
            press_force_n: 100.0,
            slide_press_force_n: 80.0,
            slide_speed_m_s: 0.025,
            slide_push_n: 0.0,
            catch_lag_m: 0.02,
            catch_window_m: 0.004,
            insert_force_n: 100.0,
            forward_force_n: 0.0,
            hold_force_n: 100.0,
            align_tolerance_m: 0.015,
            align_tolerance_deg: 1.0,
            level_tolerance_deg: 2.0,
            dwell_s: 0.3,
            approach_max_s: 6.0,
            drop_m: 0.008,
            seat_tolerance_m: 0.004,
            stuck_s: 2.5,
            max_retries: 3,
        }
    }
}

impl OperatorParams {
    /// Checks every field; `prefix` is the block's TOML path (e.g. `operator`).
    pub fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        let k = |f: &str| format!("{prefix}.{f}");
        self.eyes.validate(&k("eyes"))?;
        in_range(&k("max_force_n"), self.max_force_n, 1e-6, 2000.0)?;
        in_range(&k("max_torque_nm"), self.max_torque_nm, 0.0, 500.0)?;
        in_range(&k("reaction_s"), self.reaction_s, 0.01, 2.0)?;
        let limit = 1.0 / (self.eyes.delay_s + 1.0 / self.eyes.rate_hz);
        in_range(&k("crossover_rad_s"), self.crossover_rad_s, 1e-6, limit)?;
        in_range(&k("smoothing_s"), self.smoothing_s, 0.0, 2.0)?;
        in_range(&k("lead_s"), self.lead_s, 0.0, 2.0)?;
        in_range(&k("start_s"), self.start_s, 0.0, 30.0)?;
        in_range(&k("standoff_m"), self.standoff_m, 1e-6, 0.2)?;
        in_range(&k("aim_margin_m"), self.aim_margin_m, 0.0, 0.1)?;
        for (f, v) in [
            ("press_force_n", self.press_force_n),
            ("slide_press_force_n", self.slide_press_force_n),
            ("slide_push_n", self.slide_push_n),
            ("insert_force_n", self.insert_force_n),
            ("forward_force_n", self.forward_force_n),
            ("hold_force_n", self.hold_force_n),
        ] {
            in_range(&k(f), v, 0.0, self.max_force_n)?;
        }
        in_range(&k("slide_speed_m_s"), self.slide_speed_m_s, 1e-6, 0.2)?;
        in_range(&k("catch_lag_m"), self.catch_lag_m, 1e-6, 0.1)?;
        in_range(&k("catch_window_m"), self.catch_window_m, 0.0, 0.05)?;
        in_range(&k("align_tolerance_m"), self.align_tolerance_m, 1e-6, 0.05)?;
        in_range(
            &k("align_tolerance_deg"),
            self.align_tolerance_deg,
            1e-6,
            10.0,
        )?;
        in_range(
            &k("level_tolerance_deg"),
            self.level_tolerance_deg,
            1e-6,
            10.0,
        )?;
        in_range(&k("dwell_s"), self.dwell_s, 0.0, 5.0)?;
        in_range(&k("approach_max_s"), self.approach_max_s, 1e-6, 60.0)?;
        in_range(&k("drop_m"), self.drop_m, 1e-6, 0.05)?;
        in_range(&k("seat_tolerance_m"), self.seat_tolerance_m, 1e-6, 0.02)?;
        in_range(&k("stuck_s"), self.stuck_s, 1e-6, 30.0)?;
        if self.max_retries > 10 {
            return Err(ConfigError::Invalid {
                key: k("max_retries"),
                problem: format!("{} is above 10", self.max_retries),
            });
        }
        Ok(())
    }
}

/// What a practised operator knows of the task (fixed; no state of the plant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskKnowledge {
    /// The lugs' tips (the points that enter first), payload frame, m: front, rear.
    pub lug_tips_payload: [Point3<f64>; 2],
    /// Half the lugs' width across the slot, m.
    pub lug_half_width_m: f64,
    /// Half the slot's (pocket's) width, m.
    pub slot_half_width_m: f64,
    /// Depth of each tip (slot frame y) when seated, m: front, rear.
    pub seat_depth_m: [f64; 2],
    /// Where the lugs' middle goes along the slot (slot frame z) during the approach, m;
    /// `None`: anywhere (a slot running the wing's length).
    pub along_target_m: Option<f64>,
    /// Where the operator's hand is on the payload (the handle's origin), payload frame, m.
    pub handle_payload: Point3<f64>,
}

/// The controller as the operator has learned to feel it: free-space speed per push, and
/// how far the payload gives at once under a turn of the handle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feel {
    /// Endpoint speed per newton of handle force, m/(s·N) (`k_U·K_At`).
    pub translational_m_s_per_n: f64,
    /// Angular speed per newton-metre of handle torque, rad/(s·N·m) (`k_U·K_Ar`).
    pub rotational_rad_s_per_nm: f64,
    /// Immediate turn per newton-metre of handle torque, rad/(N·m): the compliance of the
    /// wrist's servo when the push loads the arm (the AdeptOne's joint 4 holds its set point
    /// with `k_p` = 5 N·m/rad, so a 1 N·m twist turns the payload ~11° at once, against the
    /// admittance's 0.6°/s). 0: none (the full-scale arm, whose wrist servos are stiff).
    /// Range [0, 10]. The operator then turns by integrating its torque (module doc).
    pub rotational_compliance_rad_per_nm: f64,
}

/// The operator's phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Before `start_s`.
    Wait,
    /// Bringing the payload below the slot, to one side, levelled and turned.
    Approach,
    /// Pushing into contact.
    Contact,
    /// Sliding across the surface towards and past the slot.
    Slide,
    /// One lug in; turning about it.
    Engage,
    /// Both in; pushing in.
    PushIn,
    /// Pushing along the slot to its end.
    Forward,
    /// Seated; a light push.
    Seated,
    /// Pulling out to start again.
    BackOff,
    /// Gave up (no push).
    GaveUp,
}

impl Phase {
    /// Every phase, in order (index = the recorded phase number).
    pub const ALL: [Phase; 10] = [
        Phase::Wait,
        Phase::Approach,
        Phase::Contact,
        Phase::Slide,
        Phase::Engage,
        Phase::PushIn,
        Phase::Forward,
        Phase::Seated,
        Phase::BackOff,
        Phase::GaveUp,
    ];

    /// The phase's number.
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|p| *p == self).unwrap_or(0)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Wait => "wait",
            Phase::Approach => "approach",
            Phase::Contact => "contact",
            Phase::Slide => "slide",
            Phase::Engage => "engage",
            Phase::PushIn => "push_in",
            Phase::Forward => "forward",
            Phase::Seated => "seated",
            Phase::BackOff => "back_off",
            Phase::GaveUp => "gave_up",
        }
    }
}

/// The operator's estimate of the scene, slot frame (as seen, low-passed).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Estimate {
    tips: [Vector3<f64>; 2],
    /// The handle's origin, slot frame.
    handle: Vector3<f64>,
    /// Rotation vector of the payload in the slot frame, rad.
    angles: Vector3<f64>,
    /// Rate of the tips' middle, m/s.
    mid_rate: Vector3<f64>,
    /// Rate of the angles, rad/s.
    angle_rate: Vector3<f64>,
}

/// The operator (see the module doc). Deterministic: the same perceptions give the same
/// wrenches.
#[derive(Clone, Debug)]
pub struct Operator {
    p: OperatorParams,
    task: TaskKnowledge,
    kp: f64,
    kr: f64,
    est: Option<Estimate>,
    last_frame_s: f64,
    phase: Phase,
    phase_since: f64,
    /// When the current phase's exit condition started to hold.
    holding_since: Option<f64>,
    /// Best progress of the phase and when it was made (for "stuck").
    best: f64,
    best_at: f64,
    side: f64,
    slide_target: f64,
    pivot: usize,
    /// The lug that touches first (the longer one, from [`TaskKnowledge::seat_depth_m`]), or
    /// `None` when both are alike: the operator then steers the lugs' middle.
    lead: Option<usize>,
    along_hold: f64,
    retries: u32,
    feel: Feel,
    last_t: Option<f64>,
    out_force: Vector3<f64>,
    out_torque: Vector3<f64>,
    /// Base ← slot rotation of the last frame (to express the push in the base frame).
    slot_rotation: UnitQuaternion<f64>,
    /// The twist held on a compliant wrist (slot axes), N·m
    /// ([`Feel::rotational_compliance_rad_per_nm`]).
    twist: Vector3<f64>,
}

impl Operator {
    /// An operator with `params` (already validated), knowing `task` and `feel`.
    pub fn new(params: OperatorParams, task: TaskKnowledge, feel: Feel) -> Self {
        let wc = params.crossover_rad_s;
        let [d0, d1] = task.seat_depth_m;
        let lead = if d1 - d0 > params.drop_m {
            Some(1)
        } else if d0 - d1 > params.drop_m {
            Some(0)
        } else {
            None
        };
        Self {
            p: params,
            task,
            kp: wc / feel.translational_m_s_per_n.max(1e-12),
            kr: wc / feel.rotational_rad_s_per_nm.max(1e-12),
            est: None,
            last_frame_s: f64::NEG_INFINITY,
            phase: Phase::Wait,
            phase_since: 0.0,
            holding_since: None,
            best: f64::NEG_INFINITY,
            best_at: 0.0,
            side: 1.0,
            slide_target: 0.0,
            pivot: 0,
            lead,
            along_hold: 0.0,
            retries: 0,
            feel,
            last_t: None,
            out_force: Vector3::zeros(),
            out_torque: Vector3::zeros(),
            slot_rotation: UnitQuaternion::identity(),
            twist: Vector3::zeros(),
        }
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Back-offs so far.
    pub fn retries(&self) -> u32 {
        self.retries
    }

    fn enter(&mut self, phase: Phase, t: f64) {
        self.phase = phase;
        self.phase_since = t;
        self.holding_since = None;
        self.best = f64::NEG_INFINITY;
        self.best_at = t;
    }

    /// True once `cond` has held for `dwell_s`.
    fn held(&mut self, cond: bool, t: f64) -> bool {
        if !cond {
            self.holding_since = None;
            return false;
        }
        let since = *self.holding_since.get_or_insert(t);
        t - since >= self.p.dwell_s
    }

    /// Records progress `v` (larger is better); true when it has not grown by `min_gain`
    /// for `window` s.
    fn stalled(&mut self, v: f64, t: f64, min_gain: f64, window: f64) -> bool {
        if v > self.best + min_gain {
            self.best = v;
            self.best_at = t;
        }
        t - self.best_at > window
    }

    fn update_estimate(&mut self, s: &Perception) {
        if !s.fresh {
            return;
        }
        let rel = s.slot_seen.inverse() * s.payload_seen;
        self.slot_rotation = s.slot_seen.rotation;
        let tips = self.task.lug_tips_payload.map(|p| (rel * p).coords);
        let handle = (rel * self.task.handle_payload).coords;
        let angles = rel.rotation.scaled_axis();
        let dt = s.t - self.last_frame_s;
        self.last_frame_s = s.t;
        self.est = Some(match self.est {
            None => Estimate {
                tips,
                handle,
                angles,
                mid_rate: Vector3::zeros(),
                angle_rate: Vector3::zeros(),
            },
            Some(e) => {
                let a = if self.p.smoothing_s > 0.0 {
                    1.0 - (-dt / self.p.smoothing_s).exp()
                } else {
                    1.0
                };
                let mid_old = 0.5 * (e.tips[0] + e.tips[1]);
                let new_tips = [
                    e.tips[0] + (tips[0] - e.tips[0]) * a,
                    e.tips[1] + (tips[1] - e.tips[1]) * a,
                ];
                let mid_new = 0.5 * (new_tips[0] + new_tips[1]);
                let rate = (mid_new - mid_old) / dt.max(1e-6);
                let new_angles = e.angles + (angles - e.angles) * a;
                let angle_rate = (new_angles - e.angles) / dt.max(1e-6);
                Estimate {
                    tips: new_tips,
                    handle: e.handle + (handle - e.handle) * a,
                    angles: new_angles,
                    mid_rate: e.mid_rate + (rate - e.mid_rate) * a,
                    angle_rate: e.angle_rate + (angle_rate - e.angle_rate) * a,
                }
            }
        });
    }

    /// One control period: the handle wrench (base frame) from what is perceived.
    pub fn step(&mut self, s: &Perception) -> AppliedWrench {
        self.update_estimate(s);
        let t = s.t;
        let Some(e) = self.est else {
            return AppliedWrench::default();
        };
        let dt = self.last_t.map_or(0.0, |t0| (t - t0).max(0.0));
        let (f_slot, tau_slot) = self.decide(&e, t, dt);
        let tau_slot = self.on_compliant_wrist(tau_slot, dt);
        self.emit(f_slot, tau_slot, s)
    }

    /// The torque that turns the payload as `tau_rigid` would on a rigid wrist. The phases
    /// ask for a turn rate `a·tau_rigid` (`a` = [`Feel::rotational_rad_s_per_nm`]); on a wrist
    /// of compliance `c` the payload turns by `a/s + c` per unit torque, so the operator
    /// inverts that (McRuer: a person facing a gain-like element integrates): `c·τ̇ + a·τ =
    /// a·tau_rigid`, the twist held within `max_torque_nm`, let go when the phase applies
    /// none. With `c` = 0 this is `tau_rigid` itself.
    fn on_compliant_wrist(&mut self, tau_rigid: Vector3<f64>, dt: f64) -> Vector3<f64> {
        let c = self.feel.rotational_compliance_rad_per_nm;
        if c <= 0.0 {
            return tau_rigid;
        }
        if matches!(self.phase, Phase::Wait | Phase::GaveUp) {
            self.twist = Vector3::zeros();
            return self.twist;
        }
        let a = self.feel.rotational_rad_s_per_nm;
        self.twist += (tau_rigid - self.twist) * (a / c * dt).min(1.0);
        let n = self.twist.norm();
        if n > self.p.max_torque_nm {
            self.twist *= self.p.max_torque_nm / n;
        }
        self.twist
    }

    /// The wanted push in slot axes, and the phase transitions.
    fn decide(&mut self, e: &Estimate, t: f64, dt: f64) -> (Vector3<f64>, Vector3<f64>) {
        let p = self.p;
        let task = self.task;
        let mid = 0.5 * (e.tips[0] + e.tips[1]);
        // What is steered across the slot: the leading lug, or the lugs' middle.
        let guide = self.lead.map_or(mid.x, |i| e.tips[i].x);
        let depth = [e.tips[0].y, e.tips[1].y];
        // A lug is in when it is seen below the surface and within the slot's width (a lug
        // beside a narrow rail also hangs below its top).
        let within = task.slot_half_width_m + p.catch_window_m;
        let lug_in = [0, 1].map(|i| depth[i] > p.drop_m && e.tips[i].x.abs() < within);
        let both_in = lug_in[0] && lug_in[1];
        let level = self.level_torque(e);
        let x_aim = task.slot_half_width_m + task.lug_half_width_m + p.aim_margin_m;
        let mut f = Vector3::zeros();
        let mut tau = level;
        match self.phase {
            Phase::Wait => {
                tau = Vector3::zeros();
                if t >= p.start_s {
                    self.start_approach(guide, mid.z, t);
                }
            }
            Phase::Approach => {
                let target = Vector3::new(self.side * x_aim, -p.standoff_m, self.along_hold);
                let err = Vector3::new(target.x - guide, target.y - mid.y, target.z - mid.z);
                f = (err - e.mid_rate * p.lead_s) * self.kp;
                // Across and turned as aimed; the height only matters for the contact that
                // comes next, and the pitch and roll are levelled by the surface there.
                let ok = err.x.abs() < p.align_tolerance_m
                    && self.angles_within(e, p.level_tolerance_deg, p.align_tolerance_deg);
                if self.held(ok, t) || t - self.phase_since > p.approach_max_s {
                    self.enter(Phase::Contact, t);
                }
            }
            Phase::Contact => {
                f = Vector3::new(
                    (self.side * x_aim - guide) * self.kp,
                    p.press_force_n,
                    (self.along_hold - mid.z) * self.kp,
                );
                // Felt: the push no longer moves it (less than half the free speed).
                let free_speed = p.press_force_n * self.feel.translational_m_s_per_n;
                let touching =
                    depth[0].max(depth[1]) > -0.5 * p.standoff_m && e.mid_rate.y < 0.5 * free_speed;
                if both_in {
                    self.enter(Phase::PushIn, t);
                } else if self.held(touching, t) || t - self.phase_since > p.stuck_s {
                    self.slide_target = guide;
                    self.enter(Phase::Slide, t);
                }
            }
            Phase::Slide => {
                // The aim moves across at the slide speed. Once a lug is over the slot's
                // opening, the aim waits for the payload (a person does not shove a lug that
                // has caught); elsewhere it goes on, so the push grows until the surface's
                // friction gives.
                // A lug can catch only where it can dip into the slot: its centre line within
                // the clearance (plus a margin for what is seen) of the slot's centre line.
                let window = task.slot_half_width_m - task.lug_half_width_m + p.catch_window_m;
                let over = match self.lead {
                    Some(i) => (e.tips[i].x.abs() < window).then_some(i),
                    None => (0..2)
                        .filter(|&i| e.tips[i].x.abs() < window)
                        .min_by(|&a, &b| e.tips[a].x.abs().total_cmp(&e.tips[b].x.abs())),
                };
                let lag = self.side * (guide - self.slide_target);
                if over.is_none() || lag < p.catch_lag_m {
                    self.slide_target -= self.side * p.slide_speed_m_s * dt;
                }
                // Leaning into the slide, but not once a lug over the slot lags (caught).
                let lean = if over.is_some() && lag >= p.catch_lag_m {
                    0.0
                } else {
                    -self.side * p.slide_push_n
                };
                f = Vector3::new(
                    (self.slide_target - guide) * self.kp + lean,
                    p.slide_press_force_n,
                    (self.along_hold - mid.z) * self.kp,
                );
                let caught = over.is_some() && lag >= 0.9 * p.catch_lag_m;
                if both_in {
                    self.enter(Phase::PushIn, t);
                } else if self.held(caught, t) {
                    // It no longer slides with a lug over the slot: the lug has caught
                    // (4.4.5.1: "the payload is not able to move sideways, and can only
                    // rotate slightly about the lug").
                    self.pivot = over.unwrap_or(0);
                    self.enter(Phase::Engage, t);
                } else if -self.side * guide > x_aim - 0.5 * p.aim_margin_m {
                    // Past the slot on the other side without a catch: slide back from here.
                    self.retries += 1;
                    if self.retries > p.max_retries {
                        self.enter(Phase::GaveUp, t);
                    } else {
                        self.side = -self.side;
                        self.slide_target = guide;
                        self.enter(Phase::Slide, t);
                    }
                }
            }
            Phase::Engage => {
                // Turn about the caught lug until the other is over the slot too: the twist
                // rate from the other lug's offset across, and the push at the handle that
                // makes the turn one about the caught lug (v = ω × (handle − pivot)).
                let (ip, io) = (self.pivot, 1 - self.pivot);
                let pivot = e.tips[ip];
                let dz = e.tips[io].z - pivot.z;
                let ex = e.tips[io].x;
                let mut omega = Vector3::zeros();
                if p.rotate_axes[1] && dz.abs() > 1e-6 {
                    // A turn θ about y moves the other lug by θ·dz across.
                    omega.y = -self.p.crossover_rad_s * ex / dz;
                }
                let v = omega.cross(&(e.handle - pivot));
                f = v / self.feel.translational_m_s_per_n.max(1e-12);
                f.y += p.slide_press_force_n;
                tau.y = omega.y / self.feel.rotational_rad_s_per_nm.max(1e-12);
                if both_in {
                    self.enter(Phase::PushIn, t);
                } else if self.stalled(-ex.abs(), t, 5e-4, p.stuck_s) {
                    self.enter(Phase::BackOff, t);
                }
            }
            Phase::PushIn => {
                f = Vector3::new(-mid.x * self.kp, p.insert_force_n, 0.0);
                let seated = (0..2).all(|i| depth[i] > task.seat_depth_m[i] - p.seat_tolerance_m);
                if self.held(seated, t) {
                    if p.forward_force_n > 0.0 {
                        self.enter(Phase::Forward, t);
                    } else {
                        self.enter(Phase::Seated, t);
                    }
                } else if self.stalled(depth[0].min(depth[1]), t, 5e-4, p.stuck_s) {
                    self.enter(Phase::BackOff, t);
                }
            }
            Phase::Forward => {
                f = Vector3::new(0.0, p.press_force_n, p.forward_force_n);
                // Until it stops: no forward progress of 1 mm in a second.
                if self.stalled(mid.z, t, 1e-3, 1.0) {
                    self.enter(Phase::Seated, t);
                }
            }
            Phase::Seated => {
                // Still pushing in, level and centred (and forward, where the task ends
                // fully forward).
                f = Vector3::new(-mid.x * self.kp, p.hold_force_n, p.forward_force_n);
            }
            Phase::BackOff => {
                f = Vector3::new(0.0, -p.press_force_n, 0.0);
                if depth[0].max(depth[1]) < -0.5 * p.standoff_m {
                    self.retries += 1;
                    if self.retries > p.max_retries {
                        self.enter(Phase::GaveUp, t);
                    } else {
                        self.start_approach(guide, mid.z, t);
                    }
                } else if t - self.phase_since > p.stuck_s * 2.0 {
                    self.enter(Phase::GaveUp, t);
                }
            }
            Phase::GaveUp => {
                tau = Vector3::zeros();
            }
        }
        (f, tau)
    }

    /// Starts an approach from `x` across (the steered point) and `z` along (the lugs'
    /// middle), slot frame, m.
    fn start_approach(&mut self, x: f64, z: f64, t: f64) {
        self.side = if x.abs() > 1e-3 {
            x.signum()
        } else if self.retries % 2 == 0 {
            1.0
        } else {
            -1.0
        };
        self.along_hold = self.task.along_target_m.unwrap_or(z);
        self.enter(Phase::Approach, t);
    }

    /// The seen angles within `level` (about slot x and z) and `turn` (about y), deg.
    fn angles_within(&self, e: &Estimate, level: f64, turn: f64) -> bool {
        (0..3).all(|i| {
            let tol = if i == 1 { turn } else { level };
            !self.p.rotate_axes[i] || e.angles[i].abs().to_degrees() < tol
        })
    }

    /// The torque that levels and turns the payload into line with the slot (slot axes).
    fn level_torque(&self, e: &Estimate) -> Vector3<f64> {
        let mut tau = -(e.angles + e.angle_rate * self.p.lead_s) * self.kr;
        for i in 0..3 {
            if !self.p.rotate_axes[i] {
                tau[i] = 0.0;
            }
        }
        tau
    }

    /// Bounds, rate-limits and expresses the push in the base frame.
    fn emit(
        &mut self,
        f_slot: Vector3<f64>,
        tau_slot: Vector3<f64>,
        s: &Perception,
    ) -> AppliedWrench {
        let p = self.p;
        let clamp = |v: Vector3<f64>, m: f64| {
            let n = v.norm();
            if n > m && n > 0.0 {
                v * (m / n)
            } else {
                v
            }
        };
        let f_want = clamp(self.slot_rotation * f_slot, p.max_force_n);
        let tau_want = clamp(self.slot_rotation * tau_slot, p.max_torque_nm);
        let dt = self.last_t.map_or(0.0, |t0| (s.t - t0).max(0.0));
        self.last_t = Some(s.t);
        let df = p.max_force_n / p.reaction_s * dt;
        let dtau = p.max_torque_nm / p.reaction_s * dt;
        self.out_force += clamp(f_want - self.out_force, df);
        self.out_torque += clamp(tau_want - self.out_torque, dtau);
        AppliedWrench {
            force: self.out_force,
            torque: self.out_torque,
        }
    }
}

/// The operator on the rig's handle: the rig's truth goes through the eyes; the operator
/// decides on the perception alone.
pub struct PerceivingHand {
    eyes: Eyes,
    operator: Operator,
    applied: AppliedWrench,
}

impl PerceivingHand {
    /// `operator` looking through `eyes`.
    pub fn new(eyes: Eyes, operator: Operator) -> Self {
        Self {
            eyes,
            operator,
            applied: AppliedWrench::default(),
        }
    }

    /// The operator.
    pub fn operator(&self) -> &Operator {
        &self.operator
    }
}

impl Hand for PerceivingHand {
    fn act(&mut self, view: &View) -> HandWrench {
        let s = self
            .eyes
            .perceive(view.t, &view.payload_world, self.applied);
        self.applied = self.operator.step(&s);
        HandWrench::base(self.applied.force, self.applied.torque)
    }

    fn phase(&self) -> usize {
        self.operator.phase().index()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3};

    /// A toy world with no plant: the payload moves as the admittance law moves it in free
    /// space (velocity = gain × push), and a surface at y = 0 with a slot of half width
    /// `slot` stops any tip that is not within it.
    struct Toy {
        pose: Isometry3<f64>,
        tips: [Point3<f64>; 2],
        slot: f64,
        lug: f64,
        depth: f64,
    }

    impl Toy {
        fn step(&mut self, w: &AppliedWrench, feel: &Feel, dt: f64) {
            let v = w.force * feel.translational_m_s_per_n;
            let om = w.torque * feel.rotational_rad_s_per_nm;
            let rot = UnitQuaternion::from_scaled_axis(om * dt);
            let mut next = Isometry3::from_parts(
                Translation3::from(self.pose.translation.vector + v * dt),
                rot * self.pose.rotation,
            );
            // A tip inside the slot stays between its walls.
            let window = self.slot - self.lug;
            for tip in &self.tips {
                let was = self.pose * tip;
                let q = next * tip;
                if was.y > 1e-4 && q.x.abs() > window {
                    next.translation.vector.x -= q.x - q.x.clamp(-window, window);
                }
            }
            // Tips above the surface must be inside the slot; no deeper than its bottom.
            let mut push_down: f64 = 0.0;
            for tip in &self.tips {
                let q = next * tip;
                let inside = q.x.abs() + self.lug <= self.slot;
                let ceiling = if inside { self.depth } else { 0.0 };
                push_down = push_down.max(q.y - ceiling);
            }
            next.translation.vector.y -= push_down.max(0.0);
            self.pose = next;
        }
    }

    fn task() -> TaskKnowledge {
        TaskKnowledge {
            lug_tips_payload: [Point3::new(0.0, 0.0, 0.68), Point3::new(0.0, 0.0, -0.68)],
            lug_half_width_m: 0.0235,
            slot_half_width_m: 0.0254,
            seat_depth_m: [0.038; 2],
            along_target_m: None,
            handle_payload: Point3::new(-0.5, -0.27, 0.0),
        }
    }

    #[test]
    fn operator_inserts_in_a_world_without_a_plant() {
        let feel = Feel {
            translational_m_s_per_n: 3.5e-4,
            rotational_rad_s_per_nm: 3.5e-4,
            rotational_compliance_rad_per_nm: 0.0,
        };
        for (x0, yaw_deg) in [(-0.1, 2.0_f64), (0.12, -3.0), (0.0, 0.5)] {
            let mut toy = Toy {
                pose: Isometry3::from_parts(
                    Translation3::new(x0, -0.08, 0.03),
                    UnitQuaternion::from_euler_angles(0.03, yaw_deg.to_radians(), -0.02),
                ),
                tips: task().lug_tips_payload,
                slot: 0.0254,
                lug: 0.0235,
                depth: 0.038,
            };
            // Sharp eyes: the toy has no compliance, so both lugs must meet the slot's 1.9 mm
            // window together (the plant's wrist lets one lug catch first).
            let mut params = OperatorParams::default();
            params.eyes.position_noise_m = 2e-4;
            params.eyes.rotation_noise_deg = 0.005;
            params.validate("operator").unwrap();
            let mut eyes = Eyes::new(params.eyes, Isometry3::identity(), 7);
            let mut op = Operator::new(params, task(), feel);
            let mut applied = AppliedWrench::default();
            let mut phases = vec![];
            let dt = 1e-3;
            for k in 0..30_000 {
                let s = eyes.perceive(k as f64 * dt, &toy.pose, applied);
                applied = op.step(&s);
                assert!(applied.force.norm() <= params.max_force_n + 1e-9);
                assert!(applied.torque.norm() <= params.max_torque_nm + 1e-9);
                toy.step(&applied, &feel, dt);
                if phases.last() != Some(&op.phase()) {
                    phases.push(op.phase());
                }
            }
            assert_eq!(op.phase(), Phase::Seated, "x0 {x0}: {phases:?}");
            for tip in &toy.tips {
                let q = toy.pose * tip;
                assert!(q.y > 0.03 && q.x.abs() < 0.002, "x0 {x0}: tip {q:?}");
            }
            assert!(phases.contains(&Phase::Slide), "{phases:?}");
        }
    }

    #[test]
    fn the_operator_sees_only_its_perception() {
        // Two runs fed the same perceptions give the same pushes: the operator's output is a
        // function of the perception sequence (there is nothing else it could read).
        let feel = Feel {
            translational_m_s_per_n: 3.5e-4,
            rotational_rad_s_per_nm: 3.5e-4,
            rotational_compliance_rad_per_nm: 0.0,
        };
        let params = OperatorParams::default();
        let mut a = Operator::new(params, task(), feel);
        let mut b = Operator::new(params, task(), feel);
        let mut eyes = Eyes::new(params.eyes, Isometry3::identity(), 1);
        for k in 0..5000 {
            let t = k as f64 * 1e-3;
            let pose = Isometry3::translation(-0.1 + 0.01 * t, -0.08 + 0.01 * t, 0.0);
            let s = eyes.perceive(t, &pose, AppliedWrench::default());
            assert_eq!(a.step(&s), b.step(&s));
        }
        assert_ne!(a.phase(), Phase::Wait);
    }

    #[test]
    fn crossover_is_bounded_by_the_delay() {
        // Above 1/(0.2 + 0.1) s.
        let p = OperatorParams {
            crossover_rad_s: 5.0,
            ..OperatorParams::default()
        };
        let e = p.validate("operator").unwrap_err().to_string();
        assert!(e.contains("operator.crossover_rad_s"), "{e}");
    }
}
