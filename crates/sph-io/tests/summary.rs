//! `summary.json` round trip and errors.

use sph_io::{IoError, RunStatus, Summary};

fn sample() -> Summary {
    let mut s = Summary {
        scene: "dam_break".into(),
        scheme: "wcsph".into(),
        kernel: "wendland_c2".into(),
        boundary: "dbc".into(),
        device: "cpu".into(),
        dimension: 2,
        dp: 0.005,
        h: 0.0065,
        fluid_particles: 1200,
        boundary_particles: 400,
        steps: 12_345,
        force_evaluations: 24_690,
        t_end: 1.0,
        t_reached: 1.0,
        wall_seconds: 12.5,
        particle_steps_per_second: 1.58e6,
        force_evaluations_per_second: 1975.2,
        mass_error: -1.0e-12,
        status: RunStatus::Completed,
        error: None,
        extra: Default::default(),
    };
    s.set_extra("column_width", 0.05715);
    s.set_extra("gravity", 9.81);
    s.set_extra("label", "n2");
    s
}

#[test]
fn round_trip_with_flattened_extra() {
    let dir = tempfile::tempdir().unwrap();
    let s = sample();
    let path = s.write(dir.path()).unwrap();
    assert_eq!(path, dir.path().join("summary.json"));
    let back = Summary::read(dir.path()).unwrap();
    assert_eq!(back, s);
    assert_eq!(back.extra_f64("gravity"), Some(9.81));
    assert_eq!(back.extra_f64("label"), None);

    // The JSON is a flat object with the documented keys; `error` is omitted when None.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(v["scene"], "dam_break");
    assert_eq!(v["status"], "completed");
    assert_eq!(v["column_width"], 0.05715);
    assert_eq!(v["steps"], 12_345);
    assert!(v.get("error").is_none());
    assert!(v.get("extra").is_none());
    assert!(!dir.path().join(".summary.json.tmp").exists());
}

#[test]
fn failed_run_with_nan_values() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = sample();
    s.status = RunStatus::Failed;
    s.error = Some("particle 7: density is not finite (NaN)".into());
    s.mass_error = f64::NAN;
    s.write(dir.path()).unwrap();
    let text = std::fs::read_to_string(dir.path().join("summary.json")).unwrap();
    assert!(text.contains("\"mass_error\": null"), "{text}");
    assert!(text.contains("\"status\": \"failed\""), "{text}");
    let back = Summary::read(dir.path()).unwrap();
    assert!(back.mass_error.is_nan());
    assert_eq!(back.error, s.error);
    assert_eq!(back.status, RunStatus::Failed);
}

#[test]
fn errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let err = Summary::read(dir.path()).unwrap_err();
    assert!(matches!(err, IoError::Io { .. }));
    assert!(err.to_string().contains("summary.json"), "{err}");

    std::fs::write(dir.path().join("summary.json"), "{\n  \"scene\": 3\n}").unwrap();
    let err = Summary::read(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("summary.json") && err.contains("line 2"),
        "{err}"
    );
}
