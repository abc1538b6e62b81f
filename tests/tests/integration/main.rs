//! The hardware-in-the-loop tests, one binary: each module starts real
//! `mimicd` (and `mimic`, `mimic-learner`) processes and drives them like a
//! client. Each module was its own binary before; linking them all against
//! iceoryx2 took most of the suite's time.
//!
//! The tests that run a 1 kHz real-time loop (`conformance`, `udp_hil`) hold
//! [`mimic_test_support::exclusive`], so that nothing else of the binary
//! competes with them for the CPU (as when they were binaries of their own);
//! every other test holds [`mimic_test_support::shared`].

mod bad_input;
mod camera_scene;
mod conformance;
mod determinism;
mod lifecycle;
mod motion;
mod recording;
mod regressions;
mod transfer_cli;
mod transfer_online;
mod transfer_online_truth;
mod udp_hil;
