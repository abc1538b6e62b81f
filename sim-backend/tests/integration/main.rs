//! The simulator crate's integration tests, one binary. The global allocator
//! is the shared counting allocator, for `no_alloc`; it counts only inside
//! `count_allocations`, on the calling thread.

#[global_allocator]
static GLOBAL: mimic_test_support::CountingAllocator = mimic_test_support::CountingAllocator;

mod emulator;
mod no_alloc;
