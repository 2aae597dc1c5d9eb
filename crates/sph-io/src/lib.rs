//! Output for SPH runs (work in progress).
