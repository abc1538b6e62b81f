//! Perception (placeholder until the perception work lands).
