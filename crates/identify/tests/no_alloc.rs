//! The feed-forward path (and the friction laws it evaluates) never allocates.
//!
//! A counting global allocator (which needs `unsafe impl GlobalAlloc`) counts allocations made
//! by the current thread while the flag is set. This file holds one test only, so no other
//! test thread runs inside the counted region.
#![allow(unsafe_code)]

use heavylift_identify::FeedForward;
use heavylift_model::friction::{
    AdeptJoint1Friction, AsymmetricCoulombViscous, CoulombFriction, FrictionInput, FrictionLaw,
    LoadDependentFriction, MotorTorqueFriction, MotorTorqueFrictionPerSign,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ACTIVE.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ACTIVE.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn feedforward_and_laws_do_not_allocate() {
    let laws = [
        FrictionLaw::None,
        FrictionLaw::LoadDependent(LoadDependentFriction::joint3()),
        FrictionLaw::MotorTorque(MotorTorqueFriction::joint4()),
        FrictionLaw::MotorTorquePerSign(MotorTorqueFrictionPerSign::default()),
        FrictionLaw::AdeptJoint1(AdeptJoint1Friction::table8()),
        FrictionLaw::Coulomb(CoulombFriction::default()),
        FrictionLaw::AsymmetricCoulombViscous(AsymmetricCoulombViscous::table9()),
    ];
    let ffs: Vec<FeedForward> = laws.iter().map(|l| FeedForward::new(*l, 0.9)).collect();
    // sanity: the counter works
    ACTIVE.with(|a| a.set(true));
    let probe = vec![1u8; 16];
    ACTIVE.with(|a| a.set(false));
    assert!(COUNT.with(|c| c.get()) >= 1);
    drop(probe);
    COUNT.with(|c| c.set(0));

    let mut acc = 0.0;
    ACTIVE.with(|a| a.set(true));
    for k in 0..20_000 {
        let x = k as f64 * 1e-3 - 10.0;
        let input = FrictionInput {
            velocity: if k % 97 == 0 { f64::NAN } else { x.sin() },
            motor_torque: 800.0 * x.cos(),
            load_force: 1e4 * x,
            q2: x,
        };
        for (law, ff) in laws.iter().zip(&ffs) {
            acc += ff.torque(&input) + law.torque(&input) + law.magnitude(&input);
        }
    }
    ACTIVE.with(|a| a.set(false));
    assert_eq!(
        COUNT.with(|c| c.get()),
        0,
        "allocations in the feed-forward path"
    );
    assert!(acc.is_finite());
}
