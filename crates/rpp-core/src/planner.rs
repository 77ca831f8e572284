//! The planner loop (being written).
