//! Discrete SPH operators (work in progress).
