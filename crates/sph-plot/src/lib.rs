//! PNG plots of SPH results (work in progress).
