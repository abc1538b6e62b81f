//! placeholder until the sim helper writes it
