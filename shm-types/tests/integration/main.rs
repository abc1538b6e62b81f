//! The wire contract's property tests, one binary.

mod udp_props;
mod validation_props;
