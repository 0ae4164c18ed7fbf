//! Helpers shared by the workspace-level tests: the Python peers' interpreter, temp dirs.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The Python interpreter of the peer-check venv: `$ASV_PYTHON`, else `.venv/bin/python` at the
/// workspace root. Missing is a failure, never a skip: `tests/run.sh` creates it.
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("ASV_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    assert!(
        venv.exists(),
        "the Python peers are not installed: run tests/run.sh (it builds .venv from \
         tests/peers/requirements.txt) or point ASV_PYTHON at an interpreter that has them"
    );
    venv
}

/// Runs a peer script from tests/peers with arguments; fails the test with its output if it
/// does not exit 0, and returns its stdout.
pub fn run_peer(script: &str, args: &[&std::ffi::OsStr]) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/peers")
        .join(script);
    let out = Command::new(python())
        .arg(&path)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start the Python peer {}: {e}", path.display()));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "peer {script} failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    stdout
}

/// The `asv` binary built for this test run.
pub fn asv() -> Command {
    Command::new(env!("CARGO_BIN_EXE_asv"))
}
