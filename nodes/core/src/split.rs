//! Dataset partitions by seed range: a scenario's seed says which partition it belongs to, so the
//! held-out test scenarios can never leak into training.

use serde::{Deserialize, Serialize};

/// Seeds per partition: indices `0..PARTITION_SIZE` of each split map to disjoint seed ranges.
pub const PARTITION_SIZE: u64 = 1 << 32;

/// A dataset partition.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Seeds [0, 2^32): training.
    Train,
    /// Seeds [2^32, 2^33): validation (early stopping, calibration).
    Val,
    /// Seeds [2^33, 3 * 2^32): held-out evaluation.
    Test,
}

impl Split {
    /// First seed of the partition.
    pub const fn base(self) -> u64 {
        match self {
            Split::Train => 0,
            Split::Val => PARTITION_SIZE,
            Split::Test => 2 * PARTITION_SIZE,
        }
    }

    /// Seed of the `index`-th scenario of the partition, or `None` past its end.
    pub fn seed(self, index: u64) -> Option<u64> {
        (index < PARTITION_SIZE).then(|| self.base() + index)
    }

    /// The partition a seed belongs to (`None` above the test range).
    pub fn of_seed(seed: u64) -> Option<Split> {
        [Split::Train, Split::Val, Split::Test]
            .into_iter()
            .find(|s| (s.base()..s.base() + PARTITION_SIZE).contains(&seed))
    }

    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

impl std::str::FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "train" => Ok(Split::Train),
            "val" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            other => Err(format!(
                "unknown split `{other}` (expected train, val or test)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partitions_are_disjoint_and_invertible() {
        for s in [Split::Train, Split::Val, Split::Test] {
            for i in [0, 1, 12345, PARTITION_SIZE - 1] {
                assert_eq!(Split::of_seed(s.seed(i).unwrap()), Some(s));
            }
            assert_eq!(s.seed(PARTITION_SIZE), None);
        }
        assert_eq!(Split::of_seed(3 * PARTITION_SIZE), None);
    }
}
