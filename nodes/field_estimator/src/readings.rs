//! The readings a field estimator has taken, by sequence number and writer. Sequence numbers are
//! a writer's own (each sensor counts from 0): a writer's repeated sequence number keeps its first
//! reading (the repeat is counted); the same reading under the same number from another writer
//! (a restarted sensor sending its last reading again) is a repeat too; another writer's
//! different reading under a number ours uses is a reading of its own, so no writer can pre-empt
//! another's readings. A reading off the grid is counted and not kept; a value outside [0, 1]
//! is kept (no model can use it: the maps count it as rejected). A writer's jump ahead in its
//! sequence is said, with the numbers it skipped. Pure; the node feeds it what DDS brings.

use crate::{Cell, Sample};
use std::collections::BTreeMap;
use std::collections::btree_map::Entry;

/// Who wrote a reading: its DDS writer's GUID.
pub type Writer = [u8; 16];

/// What became of one reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Taken {
    /// A new reading, kept; `skipped` sequence numbers of its writer have not been seen before it
    /// (0 for a writer's first reading and for one in order).
    New { skipped: u64 },
    /// A new reading whose value no model can use (not finite, or outside [0, 1]): kept, and
    /// counted as rejected by the maps.
    Unusable { skipped: u64 },
    /// Its writer sent this sequence number already: the first reading (its value here) is kept.
    Repeat { first: f32 },
    /// Another writer sent this very reading under this sequence number: kept once.
    Resent,
    /// Off the grid: not kept.
    OffGrid,
}

/// Every reading taken, in sequence order, and what was refused.
#[derive(Debug, Clone, Default)]
pub struct Readings {
    /// By (sequence, writer): one writer's readings come in its sequence order, as before there
    /// were several.
    by_sequence: BTreeMap<(u64, Writer), Sample>,
    /// Each writer's highest sequence number.
    last: BTreeMap<Writer, u64>,
    off_grid: u64,
    repeats: u64,
}

impl Readings {
    /// Takes `writer`'s reading `sequence` of `value` at `cell` (None: off the grid).
    pub fn take(&mut self, writer: Writer, sequence: u64, cell: Option<Cell>, value: f32) -> Taken {
        let Some(cell) = cell else {
            self.off_grid += 1;
            return Taken::OffGrid;
        };
        let sample = Sample { cell, value };
        let same = |s: &Sample| s.cell == cell && s.value.to_bits() == value.to_bits();
        if self
            .by_sequence
            .range((sequence, [0; 16])..=(sequence, [u8::MAX; 16]))
            .any(|(&(_, w), s)| w != writer && same(s))
        {
            self.repeats += 1;
            return Taken::Resent;
        }
        match self.by_sequence.entry((sequence, writer)) {
            Entry::Vacant(slot) => {
                slot.insert(sample);
            }
            Entry::Occupied(first) => {
                self.repeats += 1;
                return Taken::Repeat {
                    first: first.get().value,
                };
            }
        }
        let skipped = match self.last.entry(writer) {
            Entry::Vacant(slot) => {
                slot.insert(sequence);
                0
            }
            Entry::Occupied(mut last) => {
                let gap = sequence.saturating_sub(last.get().saturating_add(1));
                if sequence > *last.get() {
                    last.insert(sequence);
                }
                gap
            }
        };
        if sample.usable() {
            Taken::New { skipped }
        } else {
            Taken::Unusable { skipped }
        }
    }

    /// The readings kept, in sequence order.
    pub fn samples(&self) -> Vec<Sample> {
        self.by_sequence.values().copied().collect()
    }

    /// Readings refused before any model saw them: off the grid, or a repeated sequence number.
    pub fn refused(&self) -> u64 {
        self.off_grid + self.repeats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OURS: Writer = [1; 16];
    const THEIRS: Writer = [2; 16];

    #[test]
    fn repeats_keep_the_first_and_off_grid_readings_are_counted_not_kept() {
        let mut r = Readings::default();
        assert_eq!(
            r.take(OURS, 2, Some((1, 1)), 0.5),
            Taken::New { skipped: 0 }
        );
        assert_eq!(
            r.take(OURS, 1, Some((0, 1)), 0.25),
            Taken::New { skipped: 0 }
        );
        assert_eq!(
            r.take(OURS, 2, Some((3, 3)), 0.9),
            Taken::Repeat { first: 0.5 }
        );
        assert_eq!(r.take(OURS, 3, None, 0.1), Taken::OffGrid);
        assert_eq!(
            r.take(OURS, 4, Some((2, 2)), f32::NAN),
            Taken::Unusable { skipped: 1 },
            "3 was off the grid: never kept"
        );
        for (sequence, bad) in [(5, 1.5), (6, -0.25), (7, f32::INFINITY)] {
            assert_eq!(
                r.take(OURS, sequence, Some((2, 3)), bad),
                Taken::Unusable { skipped: 0 },
                "{bad}"
            );
        }
        let s = r.samples();
        assert_eq!(
            s.iter().map(|s| s.cell).collect::<Vec<_>>(),
            vec![(0, 1), (1, 1), (2, 2), (2, 3), (2, 3), (2, 3)],
            "in sequence order"
        );
        assert_eq!(s[1].value, 0.5, "the first reading of sequence 2");
        assert_eq!(r.refused(), 2);
    }

    #[test]
    fn no_writer_pre_empts_another_and_a_resent_reading_is_kept_once() {
        let mut r = Readings::default();
        // A stranger writes the sequence numbers our sensor will use next, and far ahead.
        assert_eq!(
            r.take(THEIRS, 1, Some((5, 5)), 0.9),
            Taken::New { skipped: 0 }
        );
        assert_eq!(
            r.take(THEIRS, u64::MAX, Some((5, 6)), 0.9),
            Taken::New {
                skipped: u64::MAX - 2
            }
        );
        assert_eq!(
            r.take(OURS, 0, Some((0, 0)), 0.0),
            Taken::New { skipped: 0 }
        );
        assert_eq!(
            r.take(OURS, 1, Some((0, 1)), 0.25),
            Taken::New { skipped: 0 },
            "ours, though sequence 1 was a stranger's first"
        );
        // A restarted sensor (another writer) sends our reading 1 again: kept once.
        assert_eq!(r.take([3; 16], 1, Some((0, 1)), 0.25), Taken::Resent);
        // The same number and cell with another value from another writer is its own reading.
        assert_eq!(
            r.take([3; 16], 1, Some((0, 1)), 0.5),
            Taken::New { skipped: 0 }
        );
        let s = r.samples();
        assert_eq!(s.len(), 5);
        assert_eq!(r.refused(), 1);
        // Our readings, in our order, are all there.
        let ours: Vec<_> = r
            .by_sequence
            .iter()
            .filter(|((_, w), _)| *w == OURS)
            .map(|((q, _), s)| (*q, s.cell))
            .collect();
        assert_eq!(ours, vec![(0, (0, 0)), (1, (0, 1))]);
    }
}
