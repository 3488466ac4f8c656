//! The fuzz engine of `examples/fuzz` (also run, shorter, by `tests/fuzz.rs`).
//!
//! Drives [`Controller::update`] with adversarial frames — measurements (NaN, ±∞, huge,
//! out-of-range, jumps, repeated or backward sequence counters and timestamps), operator
//! inputs (random modes, joysticks with NaN/huge entries, tare, acknowledge,
//! confirm, e-stops of both categories, protective stops), periods (0, negative, NaN,
//! 1e300, 1e-300, random) and, rarely, a command buffer of the wrong length or a
//! deactivate/activate — open loop (synthetic measurements) and against the plant
//! (`heavylift-sim`, its readings corrupted the same way), and counts what must never
//! happen (all must stay 0):
//! * `panics`: `update` panicked (caught with `catch_unwind`);
//! * `nonfinite_commands`: a motor-torque command NaN or infinite;
//! * `over_rating`: a motor-torque command beyond the actuator's rating (robot file
//!   `actuator_rating` through the roller screw for the heavy-lift linear actuators, the
//!   effort limit for the direct drives);
//! * `nonfinite_q_des`: a non-finite `q_des` while no fault is latched;
//! * `speed_violations`: a `q_des` step larger than the joint's speed limit × the largest
//!   accepted period from both the previous `q_des` and the measured `q` (a re-seed moves
//!   `q_des` onto the measurement, which is not a step of the law);
//! * `cleared_without_ack`: a latched fault, watchdog event or supervisor event gone in a
//!   frame without an acknowledge rising edge (or an activation).
//!
//! It also mutates the embedded robot files (byte flips, deletions, duplicated lines,
//! numbers replaced by NaN/∞/1e308/−0) and loads them (`toml_panics`: the loader or
//! `Controller::configure` panicked on one).
//!
//! The generator is ChaCha8 (`rand_chacha`), seeded: a run is reproducible from its seed.

use std::panic::{catch_unwind, AssertUnwindSafe};

use heavylift_control::supervisor::EStop;
use heavylift_control::{
    ActuationConfig, Controller, ControllerConfig, Joystick, Mode, OperatorInput,
};
use heavylift_model::io::{Commands, Hardware, Measurements, Wrench};
use heavylift_model::{builtin, Model, BUILTIN_ROBOTS};
use heavylift_sim::{Plant, PlantParams};
use nalgebra::{DVector, Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// What a run counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// Frames driven.
    pub frames: u64,
    /// … of them against the plant.
    pub plant_frames: u64,
    /// `update` panicked.
    pub panics: u64,
    /// A non-finite motor command.
    pub nonfinite_commands: u64,
    /// A motor command beyond the actuator's rating.
    pub over_rating: u64,
    /// A non-finite `q_des` while unfaulted.
    pub nonfinite_q_des: u64,
    /// A `q_des` step beyond the speed limits.
    pub speed_violations: u64,
    /// A latched fault or event cleared without an acknowledge.
    pub cleared_without_ack: u64,
    /// Robot files mutated and loaded.
    pub toml_mutations: u64,
    /// … of which the loader or `configure` panicked.
    pub toml_panics: u64,
    /// Frames with a latched fault or event (information: the fuzz reaches them).
    pub faulted_frames: u64,
    /// Plant resets after the plant itself diverged (information).
    pub plant_resets: u64,
}

impl Counts {
    /// The counts that must be 0.
    pub fn failures(&self) -> u64 {
        self.panics
            + self.nonfinite_commands
            + self.over_rating
            + self.nonfinite_q_des
            + self.speed_violations
            + self.cleared_without_ack
            + self.toml_panics
    }
}

/// Run settings.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Frames to drive.
    pub frames: u64,
    /// Seed.
    pub seed: u64,
    /// Built-in robot name.
    pub robot: String,
    /// Share of the frames driven against the plant, [0, 1].
    pub plant_share: f64,
    /// Robot-file mutations.
    pub toml_mutations: u64,
}

/// A value a hostile sensor or caller might produce.
fn nasty(rng: &mut ChaCha8Rng, typical: f64) -> f64 {
    match rng.gen_range(0..12) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => 1e300 * if rng.gen() { 1.0 } else { -1.0 },
        4 => 1e-300,
        5 => -0.0,
        6 => f64::MAX,
        7 => rng.gen_range(-1e6..1e6),
        8 => typical * rng.gen_range(-100.0..100.0),
        _ => typical * rng.gen_range(-2.0..2.0),
    }
}

/// Corrupts some fields of `m` (each with a small probability).
fn corrupt(rng: &mut ChaCha8Rng, m: &mut Measurements, n: usize, rate: f64) {
    let hit = |rng: &mut ChaCha8Rng| rng.gen_bool(rate);
    for j in 0..n {
        if hit(rng) {
            m.q[j] = nasty(rng, 1.0);
        }
        if hit(rng) {
            m.q[j] += rng.gen_range(-0.05..0.05); // a jump
        }
        if hit(rng) {
            m.qd[j] = nasty(rng, 0.5);
        }
    }
    for k in 0..m.load_cell_force.len() {
        if hit(rng) {
            m.load_cell_force[k] = nasty(rng, 2e4);
        }
    }
    for w in [&mut m.contact_wrench, &mut m.handle_wrench] {
        if hit(rng) {
            let i = rng.gen_range(0..3);
            w.force[i] = nasty(rng, 1e3);
        }
        if hit(rng) {
            let i = rng.gen_range(0..3);
            w.torque[i] = nasty(rng, 1e2);
        }
        if hit(rng) {
            *w = Wrench::zero();
        }
    }
    if hit(rng) {
        let i = rng.gen_range(0..3);
        m.base_specific_force[i] = nasty(rng, 10.0);
    }
    if hit(rng) {
        let i = rng.gen_range(0..3);
        m.base_angular_velocity[i] = nasty(rng, 0.1);
    }
    if hit(rng) {
        m.seq = if rng.gen() {
            m.seq.wrapping_sub(1)
        } else {
            rng.gen()
        };
    }
    if hit(rng) {
        m.time_s = nasty(rng, 10.0);
    }
}

fn random_input(rng: &mut ChaCha8Rng, prev: &OperatorInput, n: usize) -> OperatorInput {
    let mut i = *prev;
    if rng.gen_bool(0.01) {
        i.mode = if rng.gen() {
            Mode::Position
        } else {
            Mode::Insertion
        };
    }
    if rng.gen_bool(0.05) {
        i.joystick = match rng.gen_range(0..4) {
            0 => Joystick::None,
            1 => {
                let mut v = [0.0; 6];
                for x in v.iter_mut() {
                    *x = if rng.gen_bool(0.05) {
                        nasty(rng, 0.1)
                    } else {
                        rng.gen_range(-0.5..0.5)
                    };
                }
                Joystick::Cartesian(v)
            }
            _ => {
                let mut v = [0.0; 6];
                for x in v.iter_mut().take(n) {
                    *x = if rng.gen_bool(0.05) {
                        nasty(rng, 0.1)
                    } else {
                        rng.gen_range(-1.0..1.0)
                    };
                }
                Joystick::Joint(v)
            }
        };
    }
    if rng.gen_bool(0.02) {
        i.tare = !i.tare;
    }
    if rng.gen_bool(0.02) {
        i.acknowledge = !i.acknowledge;
    }
    if rng.gen_bool(0.01) {
        i.confirm_encoders = !i.confirm_encoders;
    }
    if rng.gen_bool(0.002) {
        i.emergency_stop = match rng.gen_range(0..3) {
            0 => Some(EStop::Category0),
            1 => Some(EStop::Category1),
            _ => None,
        };
    }
    if rng.gen_bool(0.002) {
        i.protective_stop = !i.protective_stop;
    }
    i
}

fn random_period(rng: &mut ChaCha8Rng, nominal: f64) -> f64 {
    if rng.gen_bool(0.99) {
        return nominal;
    }
    match rng.gen_range(0..8) {
        0 => 0.0,
        1 => -nominal,
        2 => f64::NAN,
        3 => f64::INFINITY,
        4 => 1e300,
        5 => 1e-300,
        _ => rng.gen_range(0.0..10.0 * nominal),
    }
}

/// Motor-torque rating of each actuator, N·m at the motor.
fn motor_ratings(model: &Model, config: &ControllerConfig) -> Vec<f64> {
    model
        .joints
        .iter()
        .enumerate()
        .map(|(k, j)| match &config.actuation {
            ActuationConfig::HeavyLift { screw, .. } if k < 3 => {
                let rating = j.actuator_rating.unwrap_or(f64::INFINITY);
                screw.motor_torque_from_force(rating)
            }
            _ => j
                .effort_limit
                .min(j.actuator_rating.unwrap_or(f64::INFINITY)),
        })
        .collect()
}

/// The plant at `q`, held.
fn plant_at(model: &Model, q: &[f64]) -> Option<Plant> {
    let mut p = PlantParams::for_model(model);
    p.physics_dt_s = 5e-4;
    p.apply_handle_wrench = true;
    let mut plant = Plant::new(model.clone(), p, None, Isometry3::identity()).ok()?;
    plant.set_state(q, &vec![0.0; q.len()]).ok()?;
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    plant.step().ok()?;
    Some(plant)
}

/// A start configuration inside the limits (mid-range, joint 5 of the heavy-lift away
/// from its wrist singularity).
fn start_q(model: &Model) -> Vec<f64> {
    let mut q: Vec<f64> = model
        .joints
        .iter()
        .map(|j| 0.5 * (j.lower + j.upper))
        .collect();
    if model.dof() == 6 {
        use std::f64::consts::{FRAC_PI_3, FRAC_PI_6};
        q.copy_from_slice(&[0.0, -FRAC_PI_3, 1.05, FRAC_PI_3, FRAC_PI_6, 0.0]);
    } else if model.dof() == 4 {
        q.copy_from_slice(&[0.3, 1.0, 0.05, 0.2]);
    }
    q
}

fn latched(c: &Controller) -> bool {
    let s = c.status();
    s.fault.is_some() || s.watchdog.is_some() || s.safety.event.is_some()
}

/// Runs the fuzz.
pub fn run(s: &Settings) -> Result<Counts, String> {
    let model = builtin(&s.robot).map_err(|e| e.to_string())?;
    let config = ControllerConfig::for_robot(&s.robot)
        .ok_or_else(|| format!("no built-in configuration for `{}`", s.robot))?;
    let n = model.dof();
    let nominal = 1.0 / config.rate_hz;
    let max_dt = nominal * config.supervisor.timing.max_period_factor;
    let speed: Vec<f64> = config
        .joints
        .iter()
        .zip(&model.joints)
        .map(|(c, m)| c.speed_limit.min(m.velocity_limit))
        .collect();
    let ratings = motor_ratings(&model, &config);
    let cells = config.actuation.load_cells();
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut counts = Counts::default();
    let mut c = Controller::configure(model.clone(), config).map_err(|e| e.to_string())?;
    let q0 = start_q(&model);
    let mut m = Measurements::new(&model, cells);
    m.q.copy_from_slice(&q0);
    let mut cmd = Commands::new(&model);
    let mut bad_cmd = Commands {
        motor_torque: DVector::zeros(n + 1),
        brake: false,
    };
    c.activate(&m).map_err(|e| e.to_string())?;
    let mut input = OperatorInput::default();
    let mut prev_ack = false;
    let mut q_des_prev = c.q_des().to_vec();
    let mut was_latched = false;
    let mut plant = plant_at(&model, &q0);
    let mut seq = 0u64;
    let mut t = 0.0;
    let mut plant_left = 0u64;
    let mut use_plant = false;
    // Each block of frames has a hostility: the rate at which fields are corrupted and
    // stop inputs toggled. A clean block (plant-consistent readings, stops released,
    // periodic acknowledges) lets the controller recover, so the fuzz also reaches the
    // unfaulted law and the supervisor's transitions out of its states.
    let mut hostility = 0.0;
    let mut restarted = false;
    for frame in 0..s.frames {
        // Alternate blocks of open-loop and plant frames.
        if plant_left == 0 {
            use_plant = plant.is_some() && rng.gen_bool(s.plant_share.clamp(0.0, 1.0));
            plant_left = rng.gen_range(200..2000);
            hostility = [0.0, 0.0, 1e-4, 1e-3, 1e-2][rng.gen_range(0..5)];
            if use_plant {
                // A fresh, held plant at the start configuration and the controller
                // re-activated on it (an activation is the one legitimate reset).
                plant = plant_at(&model, &q0);
                if let Some(p) = plant.as_mut() {
                    p.read(&mut m);
                    if c.activate(&m).is_ok() {
                        restarted = true;
                    }
                }
            }
        }
        plant_left -= 1;
        let mut activated = std::mem::take(&mut restarted);
        let plant_frame = use_plant && plant.is_some();
        if plant_frame {
            counts.plant_frames += 1;
            if let Some(p) = plant.as_mut() {
                p.set_handle_wrench(Wrench {
                    force: Vector3::new(
                        rng.gen_range(-50.0..50.0),
                        rng.gen_range(-50.0..50.0),
                        rng.gen_range(-50.0..50.0),
                    ),
                    torque: Vector3::zeros(),
                });
                p.read(&mut m);
            }
            t = m.time_s;
            corrupt(&mut rng, &mut m, n, hostility);
        } else {
            // Synthetic: a plausible reading drifting around, then corrupted.
            seq += 1;
            t += nominal;
            m.seq = seq;
            m.time_s = t;
            for j in 0..n {
                let jl = &model.joints[j];
                let q = if m.q[j].is_finite() { m.q[j] } else { q0[j] };
                m.q[j] = (q + rng.gen_range(-1e-3..1e-3)).clamp(jl.lower, jl.upper);
                m.qd[j] = rng.gen_range(-0.2..0.2);
            }
            corrupt(&mut rng, &mut m, n, hostility);
        }
        input = random_input(&mut rng, &input, n);
        if hostility == 0.0 {
            input.emergency_stop = None;
            input.protective_stop = false;
            input.acknowledge = frame % 64 < 2;
        }
        let period = if hostility > 0.0 {
            random_period(&mut rng, nominal)
        } else {
            nominal
        };
        let wrong_buffer = hostility > 0.0 && rng.gen_bool(0.0005);
        if rng.gen_bool(0.0002) {
            c.deactivate();
            if c.activate(&m).is_ok() {
                activated = true;
            }
        }
        let ack_edge = input.acknowledge && !prev_ack;
        prev_ack = input.acknowledge;
        let out = if wrong_buffer { &mut bad_cmd } else { &mut cmd };
        let r = catch_unwind(AssertUnwindSafe(|| {
            c.update(t, period, &m, &input, out);
        }));
        counts.frames += 1;
        if r.is_err() {
            counts.panics += 1;
            continue;
        }
        if !c.is_active() && c.activate(&m).is_ok() {
            activated = true;
        }
        let st = *c.status();
        let now_latched = latched(&c);

        if now_latched {
            counts.faulted_frames += 1;
        }
        if was_latched && !now_latched && !ack_edge && !activated {
            counts.cleared_without_ack += 1;
        }
        was_latched = now_latched;
        if !wrong_buffer {
            for (k, v) in cmd.motor_torque.iter().enumerate() {
                if !v.is_finite() {
                    counts.nonfinite_commands += 1;
                } else if v.abs() > ratings[k] * (1.0 + 1e-9) {
                    counts.over_rating += 1;
                }
            }
        }
        let q_des = c.q_des();
        if st.fault.is_none() && q_des.iter().any(|v| !v.is_finite()) {
            counts.nonfinite_q_des += 1;
        }
        if !activated {
            for j in 0..n {
                let lim = speed[j] * max_dt * (1.0 + 1e-9) + 1e-12;
                let from_prev = (q_des[j] - q_des_prev[j]).abs();
                let from_meas = (q_des[j] - m.q[j]).abs();
                let ok = from_prev <= lim || from_meas <= lim || !q_des[j].is_finite();
                if !ok {
                    counts.speed_violations += 1;
                }
            }
        }
        q_des_prev.copy_from_slice(q_des);
        if plant_frame {
            if let Some(p) = plant.as_mut() {
                p.write(&cmd);
                if p.advance(nominal).is_err() {
                    counts.plant_resets += 1;
                    plant = plant_at(&model, &q0);
                    use_plant = false;
                }
            }
        }
        let _ = frame;
    }
    fuzz_robot_files(&mut rng, s.toml_mutations, &mut counts);
    Ok(counts)
}

/// Mutates the embedded robot files and loads them (and configures a controller on them).
fn fuzz_robot_files(rng: &mut ChaCha8Rng, mutations: u64, counts: &mut Counts) {
    const NUMBERS: &[&str] = &[
        "nan", "inf", "-inf", "1e308", "-1e308", "-0.0", "0", "1e-320", "-1",
    ];
    for _ in 0..mutations {
        let (name, text) = BUILTIN_ROBOTS[rng.gen_range(0..BUILTIN_ROBOTS.len())];
        let mut bytes = text.as_bytes().to_vec();
        for _ in 0..rng.gen_range(1..6) {
            if bytes.is_empty() {
                break;
            }
            let i = rng.gen_range(0..bytes.len());
            match rng.gen_range(0..5) {
                0 => bytes[i] = rng.gen(),
                1 => {
                    let j = (i + rng.gen_range(1..40)).min(bytes.len());
                    bytes.drain(i..j);
                }
                2 => {
                    let line_start = bytes[..i]
                        .iter()
                        .rposition(|b| *b == b'\n')
                        .map_or(0, |p| p + 1);
                    let line_end = bytes[i..]
                        .iter()
                        .position(|b| *b == b'\n')
                        .map_or(bytes.len(), |p| i + p + 1);
                    let line: Vec<u8> = bytes[line_start..line_end].to_vec();
                    bytes.splice(line_end..line_end, line);
                }
                _ => {
                    // Replace the number at i (if any) by a hostile one.
                    let is_num = |b: u8| b.is_ascii_digit() || b == b'.' || b == b'-' || b == b'e';
                    if is_num(bytes[i]) {
                        let mut a = i;
                        while a > 0 && is_num(bytes[a - 1]) {
                            a -= 1;
                        }
                        let mut b = i;
                        while b < bytes.len() && is_num(bytes[b]) {
                            b += 1;
                        }
                        let v = NUMBERS[rng.gen_range(0..NUMBERS.len())];
                        bytes.splice(a..b, v.bytes());
                    }
                }
            }
        }
        let mutated = String::from_utf8_lossy(&bytes).into_owned();
        counts.toml_mutations += 1;
        let r = catch_unwind(|| {
            if let Ok(model) = heavylift_model::parse(&mutated, "fuzz") {
                if let Some(cfg) = ControllerConfig::for_robot(name) {
                    if let Ok(mut c) = Controller::configure(model.clone(), cfg) {
                        let cells = c.config().actuation.load_cells();
                        let mut m = Measurements::new(&model, cells);
                        let mut cmd = Commands::new(&model);
                        if c.activate(&m).is_ok() {
                            for k in 1..=5 {
                                m.seq = k;
                                m.time_s = k as f64 * 1e-3;
                                c.update(m.time_s, 1e-3, &m, &OperatorInput::default(), &mut cmd);
                            }
                        }
                    }
                }
            }
        });
        if r.is_err() {
            counts.toml_panics += 1;
        }
    }
}
