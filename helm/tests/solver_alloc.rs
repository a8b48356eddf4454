//! A warmed-up solver allocates nothing: the search runs entirely in reused scratch
//! space. Checked with a counting global allocator (this test binary's only test, so no
//! other thread allocates while it counts).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use backseat_helm::ivp::IvpFunction;
use backseat_helm::solver::Solver;

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// Defers to the system allocator and only counts calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn warmed_up_solver_does_not_allocate() {
    let problems: Vec<_> = (0..40u64)
        .map(|s| common::random_problem(s * 7919 + 1, 3, 8))
        .collect();
    let mut solver = Solver::new();
    let refs: Vec<Vec<&IvpFunction>> = problems.iter().map(|(_, fs)| fs.iter().collect()).collect();
    // Warm up on every problem so the scratch space reaches its largest size.
    for ((domain, _), fs) in problems.iter().zip(&refs) {
        solver.solve(domain, fs).unwrap();
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut sum = 0.0;
    for ((domain, _), fs) in problems.iter().zip(&refs) {
        sum += solver.solve(domain, fs).unwrap().value;
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "allocations during warmed-up solves");
    // The counter itself works.
    let probe = std::hint::black_box(vec![1u8; 16]);
    assert!(ALLOCATIONS.load(Ordering::Relaxed) > after);
    drop(probe);
}
