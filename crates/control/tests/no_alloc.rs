//! Every block's real-time method allocates nothing: a counting global allocator wraps the
//! system one and the count must not change across many `update` calls (including invalid
//! inputs and limit cases). One test function only, so no other test thread allocates
//! concurrently in this binary.
#![allow(unsafe_code)] // a GlobalAlloc implementation is unsafe by definition

use std::alloc::{GlobalAlloc, Layout, System};

use heavylift_control::admittance::{Admittance, AdmittanceParams};
use heavylift_control::base_actuators::{BaseActuatorParams, BaseActuators};
use heavylift_control::contact_estimate::{ContactEstimator, ContactEstimatorParams};
use heavylift_control::deadband::WrenchDeadbandParams;
use heavylift_control::faults::{
    EncoderJumpDetector, EncoderJumpParams, FaultLatch, RangeLimits, Signal, StaleDetector,
    StaleParams,
};
use heavylift_control::friction_observer::{
    CompensationLaw, FrictionObserver, FrictionObserverInput, FrictionObserverParams, OutputShaping,
};
use heavylift_control::pid::{Pid, PidInput, PidParams};
use heavylift_control::recorder::{FrictionSample, Recorder, RecorderParams};
use heavylift_control::torque_loop::{TorqueLoop, TorqueLoopParams};
use heavylift_control::watchdog::{JamWatchdog, JamWatchdogParams};
use heavylift_control::wrench;
use nalgebra::{Rotation3, Vector3};

struct Counting;
// Counted per thread: only the test's own thread (the real-time path under test) counts, so
// the test harness's other threads cannot make the test flaky.
thread_local! {
    static ALLOCS_THREAD: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count_alloc() {
    let _ = ALLOCS_THREAD.try_with(|c| c.set(c.get() + 1));
}

fn allocs_so_far() -> usize {
    ALLOCS_THREAD.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_alloc();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_alloc();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn real_time_paths_do_not_allocate() {
    const DT: f64 = 1e-3;
    // Configure (allocation allowed here).
    let mut pid = Pid::new(PidParams {
        output_limit: Some(2000.0),
        ..PidParams::default()
    })
    .unwrap();
    let mut tl = TorqueLoop::new(TorqueLoopParams::default()).unwrap();
    let base = BaseActuators::new(BaseActuatorParams::default()).unwrap();
    let mut fo = FrictionObserver::new(FrictionObserverParams {
        law: CompensationLaw::COMPOSITE_DEFAULT,
        two_sided: true,
        shaping: OutputShaping {
            gain: 0.9,
            limit_nm: Some(100.0),
            lowpass_hz: Some(30.0),
        },
        ..FrictionObserverParams::default()
    })
    .unwrap();
    let mut rec = Recorder::new(
        RecorderParams {
            duration_s: 0.5,
            decimation: 2,
        },
        1000.0,
    )
    .unwrap();
    let mut adm = Admittance::new(AdmittanceParams::default()).unwrap();
    let db = WrenchDeadbandParams::default();
    let mut ce = ContactEstimator::new(ContactEstimatorParams {
        include_inertial: true,
        tare_samples: 20,
        ..Default::default()
    })
    .unwrap();
    let mut wd = JamWatchdog::new(JamWatchdogParams::default()).unwrap();
    let mut enc = EncoderJumpDetector::new(EncoderJumpParams::default(), 0).unwrap();
    let mut stale = StaleDetector::new(StaleParams::default(), Signal::ContactWrench).unwrap();
    let mut latch = FaultLatch::new();
    let range = RangeLimits {
        min: -3.0,
        max: 3.0,
    };
    let g = Vector3::new(0.0, 0.0, -9.81);

    let before = allocs_so_far();
    let mut checksum = 0.0;
    for i in 0..5000 {
        let t = i as f64 * DT;
        let bad = i % 97 == 0;
        let q = if bad { f64::NAN } else { 0.3 * (t * 2.0).sin() };
        let qd = 0.6 * (t * 2.0).cos();
        if i == 2500 {
            pid.set_integral_enabled(false);
            fo.set_frozen(true);
            ce.start_tare();
        }
        let p = pid.update(
            DT,
            &PidInput {
                q_des: 0.1,
                qd_des: 0.0,
                q,
                qd,
            },
        );
        let f = fo.update(
            DT,
            &FrictionObserverInput {
                qd,
                position_error: 0.1 - q,
                tau_other_nm: p.torque,
                inertia: 50.0 + t,
            },
        );
        let forces = base.forces_from_torques(q, -1.0, [p.torque, f.torque_nm]);
        let fd = forces.map(|x| x[0]).unwrap_or(0.0);
        let o = tl.update(DT, fd, 0.9 * fd);
        rec.push(FrictionSample {
            t_s: t,
            q,
            qd,
            estimate_nm: f.estimate_nm,
            tau_motor_nm: o.motor_torque_nm,
            q_aux: 0.0,
        });
        let rot = Rotation3::from_euler_angles(0.1 * t, 0.2, -0.3 * t);
        let raw = wrench(
            Vector3::new(5.0 * t, -3.0, -1500.0),
            Vector3::new(1.0, q, 2.0),
        );
        let c = ce.update(&raw, &rot, &g, &Vector3::new(0.0, 0.1, 0.0));
        let user = db.apply(&wrench(
            Vector3::new(40.0, 0.0, 100.0 * t),
            Vector3::zeros(),
        ));
        let a = adm.update(DT, &user, &db.apply(&c.contact_sensor));
        let w = wd.update(
            DT,
            &raw,
            &c.contact_sensor,
            &Vector3::new(t, 0.0, 1.0),
            &rot,
        );
        latch.record(enc.check(q));
        latch.record(range.check(Signal::JointPosition(0), q));
        latch.record(stale.check_sequence((i / 3) as u64));
        latch.record(stale.check_timestamp(t, t - 0.001));
        let l = base.lengths(q.min(1.0), -1.0);
        checksum +=
            p.torque + f.torque_nm + o.force_cmd_n + a.twist_endpoint.linear.x + l[0] + w.force_n;
    }
    let after = allocs_so_far();
    std::hint::black_box(checksum);
    assert_eq!(after - before, 0, "allocations in the real-time path");
    assert!(!rec.is_empty() && latch.is_faulted());
    // The counter does count: a snapshot (not real-time) allocates.
    let snap = std::hint::black_box(rec.snapshot());
    assert!(allocs_so_far() > after && !snap.is_empty());
}
