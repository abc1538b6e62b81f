//! The daemon crate's integration tests, one binary (each module was its own
//! binary before; linking 26 binaries against iceoryx2 took most of the
//! suite's time).
//!
//! The binary's global allocator is the shared counting allocator: the tests
//! that prove a path allocates nothing count on their own thread only. Tests
//! that keep time (the UDP driver and the arm clock, against an emulator's
//! clock) hold [`mimic_test_support::exclusive`]; the others hold
//! [`mimic_test_support::shared`].

#[global_allocator]
static GLOBAL: mimic_test_support::CountingAllocator = mimic_test_support::CountingAllocator;

mod arm_clock;
mod controller_invariants;
mod ipc_roundtrip;
mod mimicd;
mod no_alloc_loop;
mod relay;
mod udp_backend;
mod udp_status;
