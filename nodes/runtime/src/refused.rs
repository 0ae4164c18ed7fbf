//! What a process refused of its DDS input, per topic: samples its readers could not decode and
//! messages that decoded but cannot be used (a map that does not fit the run's grid). Each
//! subscription counts its own ([`Sub`](crate::Sub) logs every refusal with its running count);
//! [`so_far`] gives the process's totals, which every node says as it shuts down and `asv
//! launch` writes into its summary.
//!
//! A topic read by two readers in one process (the launch's monitor and its recorder) counts a
//! sample both refused once: the larger of the readers' counts. A reader counts what it takes:
//! a sample its history no longer holds when the node next reads (a KEEP_LAST depth; rustdds's
//! cache keeps at least 64 a topic), or one that comes after the node's last read, is neither
//! used nor counted.

use asv_core::refused::RefusedInputs;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

/// One reader's counts.
#[derive(Debug, Default)]
pub struct Counts {
    undecodable: AtomicU64,
    unusable: AtomicU64,
}

impl Counts {
    /// A reader of `topic`, registered for the process's totals.
    pub fn register(topic: &str) -> Arc<Counts> {
        let counts = Arc::new(Counts::default());
        READERS
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push((topic.to_owned(), counts.clone()));
        counts
    }

    /// Counts an undecodable sample; how many this reader has had.
    pub fn undecodable(&self) -> u64 {
        self.undecodable.fetch_add(1, Ordering::Relaxed) + 1
    }

    /// Counts a message that decoded but cannot be used; how many this reader has had.
    pub fn unusable(&self) -> u64 {
        self.unusable.fetch_add(1, Ordering::Relaxed) + 1
    }
}

/// Every reader of the process, with its topic.
static READERS: Mutex<Vec<(String, Arc<Counts>)>> = Mutex::new(Vec::new());

/// The process's refusals so far, per topic (topics with none left out).
pub fn so_far() -> BTreeMap<String, RefusedInputs> {
    let readers = READERS.lock().unwrap_or_else(PoisonError::into_inner);
    let mut out: BTreeMap<String, RefusedInputs> = BTreeMap::new();
    for (topic, c) in readers.iter() {
        let (u, m) = (
            c.undecodable.load(Ordering::Relaxed),
            c.unusable.load(Ordering::Relaxed),
        );
        if u + m == 0 {
            continue;
        }
        let r = out.entry(topic.clone()).or_default();
        r.undecodable = r.undecodable.max(u);
        r.unusable = r.unusable.max(m);
    }
    out
}

/// Logs the process's refusals so far: one line per topic (`topic=... undecodable=n
/// unusable=n`), or that there were none.
pub fn log_so_far() {
    let all = so_far();
    if all.is_empty() {
        tracing::info!("no input refused over this run");
    }
    for (topic, r) in all {
        tracing::warn!(
            topic = %topic,
            undecodable = r.undecodable,
            unusable = r.unusable,
            "inputs refused over this run"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_reader_counts_and_a_topic_gives_its_largest_count() {
        // Topic names of this test only: the registry is the process's.
        let a = Counts::register("/refused_test/map");
        let b = Counts::register("/refused_test/map");
        let c = Counts::register("/refused_test/odom");
        let quiet = Counts::register("/refused_test/quiet");
        assert_eq!(a.undecodable(), 1);
        assert_eq!(a.undecodable(), 2);
        assert_eq!(b.undecodable(), 1);
        assert_eq!(b.unusable(), 1);
        assert_eq!(c.unusable(), 1);
        assert_eq!(c.unusable(), 2);
        let all = so_far();
        assert_eq!(
            all["/refused_test/map"],
            RefusedInputs {
                undecodable: 2,
                unusable: 1
            }
        );
        assert_eq!(
            all["/refused_test/odom"],
            RefusedInputs {
                undecodable: 0,
                unusable: 2
            }
        );
        assert!(!all.contains_key("/refused_test/quiet"));
        drop(quiet);
    }
}
