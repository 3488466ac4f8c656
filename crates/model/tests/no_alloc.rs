//! The model algorithms allocate nothing after `Data::new` (a counting global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use heavylift_model::{
    builtin, crba, forward_dynamics, gravity_torques, jacobians, rnea, singularity_measure, Data,
};
use nalgebra::Vector3;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only counting calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn algorithms_do_not_allocate() {
    for name in ["heavy-lift-light", "adept-one"] {
        let model = builtin(name).unwrap();
        let mut data = Data::new(&model);
        let n = model.dof();
        let q: Vec<f64> = model
            .joints
            .iter()
            .map(|j| 0.5 * (j.lower + j.upper) + 0.1)
            .collect();
        let qd = vec![0.1; n];
        let qdd = vec![0.2; n];
        let tau = vec![1.0; n];
        let g = Vector3::new(0.0, 0.0, -9.81);
        let before = ALLOCS.load(Ordering::SeqCst);
        for _ in 0..10 {
            jacobians(&model, &mut data, &q).unwrap();
            let _ = singularity_measure(&model, &mut data);
            rnea(&model, &mut data, &q, &qd, &qdd, &g).unwrap();
            gravity_torques(&model, &mut data, &q, &g).unwrap();
            crba(&model, &mut data, &q).unwrap();
            forward_dynamics(&model, &mut data, &q, &qd, &tau, &g).unwrap();
        }
        let after = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{name}: {} allocations in the algorithms",
            after - before
        );
    }
}
