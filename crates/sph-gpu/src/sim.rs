//! GPU simulation.
