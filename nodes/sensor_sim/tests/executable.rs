//! The `sensor_sim` executable loads, validates and dumps its parameter file, and names a bad
//! environment before it joins DDS.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

fn node() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sensor_sim"))
}

#[test]
fn prints_the_resolved_parameters_of_the_shipped_file() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/scenario.yaml");
    let out = node()
        .args(["--ros-args", "--params-file"])
        .arg(&file)
        .arg("--print-params")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dumped = String::from_utf8_lossy(&out.stdout);
    assert!(
        dumped.starts_with("sensor_sim:\n  ros__parameters:"),
        "{dumped}"
    );
    assert!(dumped.contains("diffusivity_m2_per_s: 7.5"), "{dumped}");
    let shipped: sensor_sim::SensorSimParams = asv_runtime::params::load_file(&file).unwrap();
    assert_eq!(shipped, sensor_sim::SensorSimParams::default());
}

#[test]
fn a_bad_file_or_argument_fails_with_a_reason() {
    let dir = std::env::temp_dir().join(format!("sensor_sim_exe_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.yaml");
    std::fs::write(
        &bad,
        "sensor_sim:\n  ros__parameters:\n    sensor: {noise: 1}\n",
    )
    .unwrap();
    let out = node().arg("--params-file").arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("sensor.noise") && err.contains("bad.yaml"),
        "{err}"
    );
    let out = node().arg("--frobnicate").output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--frobnicate"));
    // A bad environment is named before any network is touched.
    let out = node()
        .env("ROS_DOMAIN_ID", "seven")
        .arg("--params-file")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/scenario.yaml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("ROS_DOMAIN_ID `seven`"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
