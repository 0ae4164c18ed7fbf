//! The readings a field estimator has taken, by sequence number: a repeated sequence number
//! keeps the first reading (the repeat is counted), a reading off the grid is counted and not
//! kept, a value that is not finite is kept (no model can use it: the maps count it as
//! rejected). Pure; the node feeds it what DDS brings.

use crate::{Cell, Sample};
use std::collections::BTreeMap;
use std::collections::btree_map::Entry;

/// What became of one reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Taken {
    /// A new reading, kept.
    New,
    /// A new reading whose value is not finite: kept, and counted as rejected by the maps.
    NotFinite,
    /// Its sequence number was taken already: the first reading (its value here) is kept.
    Repeat { first: f32 },
    /// Off the grid: not kept.
    OffGrid,
}

/// Every reading taken, in sequence order, and what was refused.
#[derive(Debug, Clone, Default)]
pub struct Readings {
    by_sequence: BTreeMap<u64, Sample>,
    off_grid: u64,
    repeats: u64,
}

impl Readings {
    /// Takes the reading `sequence` of `value` at `cell` (None: off the grid).
    pub fn take(&mut self, sequence: u64, cell: Option<Cell>, value: f32) -> Taken {
        let Some(cell) = cell else {
            self.off_grid += 1;
            return Taken::OffGrid;
        };
        match self.by_sequence.entry(sequence) {
            Entry::Vacant(slot) => {
                slot.insert(Sample { cell, value });
                if value.is_finite() {
                    Taken::New
                } else {
                    Taken::NotFinite
                }
            }
            Entry::Occupied(first) => {
                self.repeats += 1;
                Taken::Repeat {
                    first: first.get().value,
                }
            }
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

    #[test]
    fn repeats_keep_the_first_and_off_grid_readings_are_counted_not_kept() {
        let mut r = Readings::default();
        assert_eq!(r.take(2, Some((1, 1)), 0.5), Taken::New);
        assert_eq!(r.take(1, Some((0, 1)), 0.25), Taken::New);
        assert_eq!(r.take(2, Some((3, 3)), 0.9), Taken::Repeat { first: 0.5 });
        assert_eq!(r.take(3, None, 0.1), Taken::OffGrid);
        assert_eq!(r.take(4, Some((2, 2)), f32::NAN), Taken::NotFinite);
        let s = r.samples();
        assert_eq!(
            s.iter().map(|s| s.cell).collect::<Vec<_>>(),
            vec![(0, 1), (1, 1), (2, 2)],
            "in sequence order"
        );
        assert_eq!(s[1].value, 0.5, "the first reading of sequence 2");
        assert_eq!(r.refused(), 2);
    }
}
