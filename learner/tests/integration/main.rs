//! The learner crate's integration tests, one binary (each module was its
//! own binary before). The global allocator is the shared counting
//! allocator, for `no_alloc_track`; it counts only inside
//! `count_allocations`, on the calling thread.

#[global_allocator]
static GLOBAL: mimic_test_support::CountingAllocator = mimic_test_support::CountingAllocator;

mod camera_geometry;
mod cli;
mod drop_outs;
mod few_demos;
mod no_alloc_track;
// Shared with the unit tests and the benches, hence the path.
#[path = "../support/synth.rs"]
mod synth;
mod transfer_cli;
