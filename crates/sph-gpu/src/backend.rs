//! The device backend a scene selects with `device = "gpu"`.
