//! A node's checkpoint file (the planner's mission, the simulator's readings, the follower's
//! vessel): JSON, written through a temporary file and a rename so that a reader or a crash
//! never sees half of one; a restarted node reads it back and goes on.

use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::Path;

/// Why a checkpoint could not be read or written, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot read the checkpoint {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("the checkpoint {path} is not one: {source}")]
    Parse {
        path: String,
        source: serde_json::Error,
    },
    #[error("cannot write the checkpoint {path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

/// The checkpoint in `path`, or None where there is none yet.
pub fn load<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, CheckpointError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(CheckpointError::Read {
                path: path.display().to_string(),
                source,
            });
        }
    };
    serde_json::from_slice(&bytes)
        .map(Some)
        .map_err(|source| CheckpointError::Parse {
            path: path.display().to_string(),
            source,
        })
}

/// Writes `value` to `path` (through `path.partial` and a rename).
pub fn save<T: Serialize>(path: &Path, value: &T) -> Result<(), CheckpointError> {
    let tmp = path.with_extension("partial");
    serde_json::to_vec(value)
        .map_err(std::io::Error::other)
        .and_then(|bytes| std::fs::write(&tmp, bytes))
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|source| CheckpointError::Write {
            path: path.display().to_string(),
            source,
        })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_checkpoint_round_trips_and_a_bad_one_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        assert_eq!(load::<Vec<u64>>(&path).unwrap(), None);
        save(&path, &vec![3u64, 4]).unwrap();
        assert_eq!(load::<Vec<u64>>(&path).unwrap(), Some(vec![3, 4]));
        assert!(!path.with_extension("partial").exists());
        std::fs::write(&path, "{ half").unwrap();
        let err = load::<Vec<u64>>(&path).unwrap_err().to_string();
        assert!(
            err.contains("state.json") && err.contains("is not one"),
            "{err}"
        );
        let err = save(&dir.path().join("no/such/dir/s.json"), &1u8)
            .unwrap_err()
            .to_string();
        assert!(err.contains("cannot write the checkpoint"), "{err}");
    }
}
