//! Each process's resident memory over a launch: sampled every second from /proc, written to
//! `resources.csv` and drawn in `resources.png`, summed up in the summary (`memory`).

use crate::plot::{LinePanel, write_lines_png};
use asv_mission::summary::MemoryUse;
use asv_runtime::supervise::{Processes, resident_mib};
use std::path::Path;
use std::time::{Duration, Instant};

/// The launcher's own name in the samples (its recorder, monitor and live view).
const LAUNCHER: &str = "asv_launch";
const EVERY: Duration = Duration::from_secs(1);

/// The samples so far: (seconds since the start, process, MiB).
pub struct MemoryLog {
    started: Instant,
    next: Instant,
    samples: Vec<(f64, String, f64)>,
}

impl MemoryLog {
    pub fn new(started: Instant) -> Self {
        MemoryLog {
            started,
            next: started,
            samples: Vec::new(),
        }
    }

    /// Samples every node and the launcher, at most once a second.
    pub fn sample(&mut self, procs: &Processes, now: Instant) {
        if now < self.next {
            return;
        }
        self.next = now + EVERY;
        let t = now.duration_since(self.started).as_secs_f64();
        let own = resident_mib(std::process::id()).map(|m| (LAUNCHER, Some(m)));
        for (process, mib) in procs.resident_mib().into_iter().chain(own) {
            if let Some(mib) = mib {
                self.samples.push((t, process.to_owned(), mib));
            }
        }
    }

    pub fn summary(&self) -> Vec<MemoryUse> {
        MemoryUse::of(&self.samples)
    }

    /// `resources.csv` and `resources.png` in `dir`; a file that cannot be written (a full disk)
    /// is said, and the launch goes on.
    pub fn write(&self, dir: &Path) {
        let mut csv = String::from("t_s,process,resident_mib\n");
        for (t, p, m) in &self.samples {
            csv.push_str(&format!("{t:.1},{p},{m:.2}\n"));
        }
        if let Err(e) = std::fs::write(dir.join("resources.csv"), csv) {
            tracing::error!("cannot write {}: {e}", dir.join("resources.csv").display());
        }
        let series = self
            .summary()
            .iter()
            .map(|m| {
                let points = self
                    .samples
                    .iter()
                    .filter(|s| s.1 == m.process)
                    .map(|s| (s.0, s.2, 0.0))
                    .collect();
                (m.process.clone(), points)
            })
            .collect();
        let panel = LinePanel {
            title: "Resident memory of each process".into(),
            x_desc: "wall time since the start [s]".into(),
            y_desc: "resident memory [MiB]".into(),
            y_max: None,
            series,
        };
        if let Err(e) = write_lines_png(&[panel], &dir.join("resources.png")) {
            tracing::error!("{e:#}");
        }
    }
}
