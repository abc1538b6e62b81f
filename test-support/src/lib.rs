//! Helpers the test suites of several crates share.
//!
//! [`exclusive`] and [`shared`] let the tests of one binary that keep time
//! (a real-time loop, an emulated arm's clock, a HIL link) run alone while
//! the others run in parallel, as they did when each file was its own binary.
//!
//! [`CountingAllocator`] is the global allocator of a test binary that proves
//! a piece of code allocates nothing: it counts the allocations of one thread
//! while [`count_allocations`] runs on it, so that other tests of the same
//! binary, the harness and other threads neither disturb the count nor need
//! an allocator of their own.
//!
//! ```
//! use mimic_test_support::{CountingAllocator, count_allocations};
//!
//! #[global_allocator]
//! static GLOBAL: CountingAllocator = CountingAllocator;
//!
//! fn main() {
//!     let (sum, allocations) = count_allocations(|| (1..=4).sum::<u32>());
//!     assert_eq!((sum, allocations), (10, 0));
//!     let (_, allocations) = count_allocations(|| drop(std::hint::black_box(vec![1u8; 16])));
//!     assert_eq!(allocations, 1);
//! }
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};

static TIMING: RwLock<()> = RwLock::new(());

/// Held by a test that keeps time: no other test of the binary runs while
/// it is held. A test that failed while holding it does not stop the rest.
pub fn exclusive() -> RwLockWriteGuard<'static, ()> {
    TIMING.write().unwrap_or_else(PoisonError::into_inner)
}

/// Held by every other test: any number run together, never beside an
/// [`exclusive`] one.
pub fn shared() -> RwLockReadGuard<'static, ()> {
    TIMING.read().unwrap_or_else(PoisonError::into_inner)
}

/// The name libtest gives the test function `test_fn` of the module whose
/// `module_path!()` is `module_path` (the crate's own name dropped), for
/// re-running one test of this binary in a child process with `--exact`.
pub fn test_name(module_path: &str, test_fn: &str) -> String {
    match module_path.split_once("::") {
        Some((_, module)) => format!("{module}::{test_fn}"),
        None => test_fn.to_owned(),
    }
}

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// The system allocator, counting `alloc`, `alloc_zeroed` and `realloc` on a
/// thread inside [`count_allocations`]. Install it with `#[global_allocator]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

/// Backtraces still to print for counted allocations ([`trace_next_allocations`]).
static TRACE_LEFT: AtomicU32 = AtomicU32::new(0);

fn note() {
    // `try_with`: the allocator may be called while thread-locals are torn down.
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
            if TRACE_LEFT.load(Ordering::Relaxed) > 0 {
                TRACE_LEFT.fetch_sub(1, Ordering::Relaxed);
                // Not counted: the backtrace allocates.
                on.set(false);
                eprintln!("ALLOC at\n{}", std::backtrace::Backtrace::force_capture());
                on.set(true);
            }
        }
    });
}

/// A diagnostic: prints to stderr the backtrace of each of the next `n`
/// counted allocations, on any thread, so that a failing "allocates nothing"
/// test shows where the heap was touched.
pub fn trace_next_allocations(n: u32) {
    TRACE_LEFT.store(n, Ordering::Relaxed);
}

// SAFETY: every call forwards to the system allocator with the caller's
// arguments; the counting touches only const-initialised thread-locals, which
// never allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Runs `f` and returns its result with the number of allocations it made on
/// this thread (0 unless the binary's global allocator is a
/// [`CountingAllocator`]). Calls may nest; each counts its own.
pub fn count_allocations<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = ALLOCATIONS.with(Cell::get);
    let was = COUNTING.with(|c| c.replace(true));
    let r = f();
    COUNTING.with(|c| c.set(was));
    (r, ALLOCATIONS.with(Cell::get) - before)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_names_drop_the_crate_and_keep_the_module() {
        assert_eq!(
            test_name("integration::lifecycle", "child_process_entry"),
            "lifecycle::child_process_entry"
        );
        assert_eq!(test_name("integration::a::b", "f"), "a::b::f");
        assert_eq!(
            test_name("lifecycle", "child_process_entry"),
            "child_process_entry"
        );
    }

    #[test]
    fn a_panic_under_the_lock_does_not_stop_the_other_tests() {
        let _ = std::thread::spawn(|| {
            let _held = exclusive();
            panic!("a failing timing test");
        })
        .join();
        assert!(TIMING.is_poisoned());
        drop(shared());
        drop(exclusive());
    }
}
