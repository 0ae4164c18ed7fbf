//! The node processes of a launch (what `ros2 launch` does for a launch file): each node's
//! executable started with its parameter file, namespace and log, watched, started again if asked,
//! and stopped with SIGINT (then SIGKILL) when the launch ends. Every node learns the launcher's
//! pid ([`crate::LAUNCHER_PID_ENV`]) and stops by itself if the launcher is gone.

use crate::dds::DdsError;
use nix::sys::signal::{self, Signal};
use nix::unistd::Pid;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Why the node processes could not be started or kept running.
#[derive(Debug, thiserror::Error)]
pub enum SuperviseError {
    #[error(
        "node executable {} not found (build the node set with `cargo build --release --workspace --bins`, or pass --bin-dir)",
        .0.display()
    )]
    NotBuilt(PathBuf),
    #[error("{what}: {source}")]
    Io {
        what: String,
        source: std::io::Error,
    },
    #[error("node {node} exited ({status}); the end of its log:\n{log_tail}")]
    Exited {
        node: &'static str,
        status: String,
        log_tail: String,
    },
    #[error(transparent)]
    Dds(#[from] DdsError),
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> SuperviseError {
    let what = what.into();
    move |source| SuperviseError::Io { what, source }
}

/// `dir/name`, or an error saying how to build it.
pub fn node_binary(dir: &Path, name: &str) -> Result<PathBuf, SuperviseError> {
    let path = dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        Err(SuperviseError::NotBuilt(path))
    }
}

/// The node processes; dropping it stops them (SIGINT, then SIGKILL after 3 s).
pub struct Processes {
    children: Vec<(&'static str, Child)>,
    bin_dir: PathBuf,
    params: PathBuf,
    logs: PathBuf,
    namespace: String,
    /// Nodes started again after they exited, with the exit status.
    pub respawned: Vec<(&'static str, String)>,
}

impl Processes {
    /// Starts `nodes` from `bin_dir` with their parameter files from `params` (`<node>.yaml`) and
    /// logs in `logs` (`<node>.log`), under `namespace`.
    pub fn start(
        bin_dir: &Path,
        nodes: &[&'static str],
        params: &Path,
        logs: &Path,
        namespace: &str,
    ) -> Result<Self, SuperviseError> {
        std::fs::create_dir_all(logs).map_err(io(format!("cannot create {}", logs.display())))?;
        let mut set = Processes {
            children: Vec::new(),
            bin_dir: bin_dir.to_path_buf(),
            params: params.to_path_buf(),
            logs: logs.to_path_buf(),
            namespace: namespace.to_owned(),
            respawned: Vec::new(),
        };
        for &node in nodes {
            let child = set.spawn(node)?;
            set.children.push((node, child));
        }
        Ok(set)
    }

    /// An error naming a node that has exited, with the end of its log; with `respawn`, the node
    /// is started again instead.
    pub fn check(&mut self, respawn: bool) -> Result<(), SuperviseError> {
        for i in 0..self.children.len() {
            let node = self.children[i].0;
            let Some(status) = self.children[i]
                .1
                .try_wait()
                .map_err(io("cannot poll a node process"))?
            else {
                continue;
            };
            if respawn {
                tracing::warn!("node {node} exited ({status}): starting it again");
                self.children[i].1 = self.spawn(node)?;
                self.respawned.push((node, status.to_string()));
                continue;
            }
            let log =
                std::fs::read_to_string(self.logs.join(format!("{node}.log"))).unwrap_or_default();
            let tail: Vec<&str> = log.lines().rev().take(8).collect();
            return Err(SuperviseError::Exited {
                node,
                status: status.to_string(),
                log_tail: tail.into_iter().rev().collect::<Vec<_>>().join("\n"),
            });
        }
        Ok(())
    }

    /// SIGINT to every node, SIGKILL to those still running after `grace`.
    pub fn stop(&mut self, grace: Duration) {
        for (_, child) in &self.children {
            // SIGINT, as ros2 launch does; the nodes shut down cleanly on it.
            if let Ok(pid) = i32::try_from(child.id()) {
                let _ = signal::kill(Pid::from_raw(pid), Signal::SIGINT);
            }
        }
        let until = Instant::now() + grace;
        for (_, child) in &mut self.children {
            while Instant::now() < until {
                if matches!(child.try_wait(), Ok(Some(_))) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
        self.children.clear();
    }

    /// Each running node's resident memory \[MiB\] (None where /proc does not say).
    pub fn resident_mib(&self) -> Vec<(&'static str, Option<f64>)> {
        self.children
            .iter()
            .map(|(node, child)| (*node, resident_mib(child.id())))
            .collect()
    }

    fn spawn(&self, node: &str) -> Result<Child, SuperviseError> {
        let exe = node_binary(&self.bin_dir, node)?;
        let log_path = self.logs.join(format!("{node}.log"));
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .map_err(io(format!("cannot open {}", log_path.display())))?;
        let err = log.try_clone().map_err(io("cannot share a log file"))?;
        let range = crate::client::discovery_range()?.name();
        Command::new(&exe)
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", range)
            .env(crate::LAUNCHER_PID_ENV, std::process::id().to_string())
            .arg("--params-file")
            .arg(self.params.join(format!("{node}.yaml")))
            .args(["--ros-args", "-r", &format!("__ns:={}", self.namespace)])
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(err)
            .spawn()
            .map_err(io(format!("cannot start {}", exe.display())))
    }
}

/// The resident memory of process `pid` \[MiB\], from `/proc/<pid>/status` (Linux).
pub fn resident_mib(pid: u32) -> Option<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()?;
    Some(kib / 1024.0)
}

impl Drop for Processes {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(3));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resident_memory_is_read_from_proc() {
        let own = resident_mib(std::process::id()).expect("this process's VmRSS");
        assert!(own > 0.5 && own < 100_000.0, "{own} MiB");
        assert_eq!(resident_mib(u32::MAX), None);
    }
}
