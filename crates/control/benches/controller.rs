//! One `Controller::update` on heavy-lift-light (target: < 2 µs median; the period is
//! 1000 µs): position mode with a Cartesian joystick command (resolved rate, PID, RNEA
//! gravity, CRBA inertias, three force loops, three observers, recording) and insertion mode
//! with a handle push (contact estimate, dead bands, admittance, watchdog, endpoint
//! Jacobian, feed-forward friction).
//!
//! The measurements are a plausible moving state (built once); the sequence counter and
//! time advance every call so the stale-sensor checks pass.
//!
//! The `*_supervisor_off` variants run the same update with the safety supervisor's force
//! channels, cross-check, plausibility rules and force limit switched off
//! (`supervisor.enabled = false`; the stops, timing rules and clamps always run): the
//! difference is what the supervisor costs per update (it reuses the pipeline's dynamics:
//! the momentum observer needs no second RNEA or CRBA).

use divan::{black_box, Bencher};
use heavylift_control::{Controller, ControllerConfig, Joystick, Mode, OperatorInput};
use heavylift_model::io::{Commands, Measurements};
use heavylift_model::{builtin, Wrench};
use nalgebra::Vector3;

fn main() {
    divan::main();
}

use core::f64::consts::{FRAC_PI_3, FRAC_PI_6};
const Q: [f64; 6] = [0.0, -FRAC_PI_3, 1.05, FRAC_PI_3, FRAC_PI_6, 0.3];

fn setup(
    mode: Mode,
    contact_ff: bool,
    supervisor: bool,
) -> (Controller, Measurements, Commands, OperatorInput) {
    let model = builtin("heavy-lift-light").unwrap();
    let mut m = Measurements::new(&model, 3);
    for (i, v) in Q.iter().enumerate() {
        m.q[i] = *v;
        m.qd[i] = 0.01 * (i as f64 + 1.0);
    }
    m.load_cell_force[0] = 20_000.0;
    m.load_cell_force[1] = 21_000.0;
    m.load_cell_force[2] = 3000.0;
    let cmd = Commands::new(&model);
    let mut config = ControllerConfig::heavy_lift_light();
    config.contact_feedforward.enabled = contact_ff;
    config.supervisor.enabled = supervisor;
    let mut c = Controller::configure(model, config).unwrap();
    c.activate(&m).unwrap();
    let input = match mode {
        Mode::Position => OperatorInput {
            joystick: Joystick::Cartesian([0.0, 0.02, 0.05, 0.0, 0.0, 0.01]),
            ..OperatorInput::default()
        },
        Mode::Insertion => {
            m.handle_wrench = Wrench {
                force: Vector3::new(10.0, 0.0, 80.0),
                torque: Vector3::new(0.0, 2.0, 0.0),
            };
            OperatorInput {
                mode: Mode::Insertion,
                ..OperatorInput::default()
            }
        }
    };
    (c, m, cmd, input)
}

fn bench_mode(b: Bencher, mode: Mode, contact_ff: bool, supervisor: bool) {
    let (mut c, mut m, mut cmd, input) = setup(mode, contact_ff, supervisor);
    let mut t = 0.0;
    b.bench_local(|| {
        t += 1e-3;
        m.time_s = t;
        m.seq += 1;
        let s = c.update(black_box(t), 1e-3, black_box(&m), &input, &mut cmd);
        black_box(s.mode);
    });
    assert_eq!(c.mode(), mode, "{:?}", c.status());
    assert!(c.status().fault.is_none(), "{:?}", c.status());
}

#[divan::bench(sample_count = 2000)]
fn update_position_mode(b: Bencher) {
    bench_mode(b, Mode::Position, false, true);
}

#[divan::bench(sample_count = 2000)]
fn update_position_mode_supervisor_off(b: Bencher) {
    bench_mode(b, Mode::Position, false, false);
}

#[divan::bench(sample_count = 2000)]
fn update_insertion_mode(b: Bencher) {
    bench_mode(b, Mode::Insertion, false, true);
}

#[divan::bench(sample_count = 2000)]
fn update_insertion_mode_supervisor_off(b: Bencher) {
    bench_mode(b, Mode::Insertion, false, false);
}

/// Insertion mode with the contact-load feed-forward on (one more endpoint Jacobian at the
/// measured joints and `J_Eᵀ·W`).
#[divan::bench(sample_count = 2000)]
fn update_insertion_mode_contact_feedforward(b: Bencher) {
    bench_mode(b, Mode::Insertion, true, true);
}
