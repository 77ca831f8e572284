//! Posture candidates (being written).
