//! The readings a field estimator has taken, by sequence number and writer. Sequence numbers are
//! a writer's own (each sensor counts from 0): a writer's repeated sequence number with another
//! reading keeps its first reading (the repeat is counted); the very same reading again from its
//! writer is nothing new (a restarted estimator taking a sensor's kept readings that its own
//! checkpoint holds); the same reading under the same number from another writer (a restarted
//! sensor sending its last reading again) is a repeat; another writer's different reading under
//! a number ours uses is a reading of its own, so no writer can pre-empt another's readings. A
//! reading off the grid is counted and not kept; a value outside [0, 1] is kept (no model can use
//! it: the maps count it as rejected). A writer's jump ahead in its sequence is said, with the
//! numbers it skipped. Each kept reading is one [`Line`] of the node's checkpoint. Pure; the node
//! feeds it what DDS brings and writes the lines.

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
    /// Its writer sent this sequence number already with another reading: the first (its value
    /// here) is kept.
    Repeat { first: f32 },
    /// Its writer sent this very reading already (a restarted estimator taking a sensor's kept
    /// readings that its checkpoint holds): nothing new, nothing refused.
    Again,
    /// Another writer sent this very reading under this sequence number: kept once.
    Resent,
    /// Off the grid: not kept.
    OffGrid,
}

/// One kept reading as a line of the node's checkpoint (`state_file`: JSON lines, appended as
/// readings come): its writer (hex), sequence number, cell and value (its f32 bits, so that NaN
/// and every value come back bit for bit).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Line {
    #[serde(with = "hex_writer")]
    pub writer: Writer,
    pub sequence: u64,
    pub cell: Cell,
    pub bits: u32,
}

impl Line {
    pub fn new(writer: Writer, sequence: u64, sample: Sample) -> Self {
        Line {
            writer,
            sequence,
            cell: sample.cell,
            bits: sample.value.to_bits(),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The reading of a checkpoint line, or why it is not one.
    pub fn parse(line: &str) -> Result<Line, String> {
        serde_json::from_str(line).map_err(|e| e.to_string())
    }
}

/// A writer's GUID as ROS 2 tools print a gid: hex bytes.
pub fn hex(writer: &Writer) -> String {
    writer.iter().map(|b| format!("{b:02x}")).collect()
}

mod hex_writer {
    use super::Writer;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(w: &Writer, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&super::hex(w))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Writer, D::Error> {
        let text = String::deserialize(d)?;
        let bad = || serde::de::Error::custom(format!("not a writer's 16-byte hex id: {text:?}"));
        if text.len() != 32 || !text.is_ascii() {
            return Err(bad());
        }
        let mut w = [0u8; 16];
        for (i, b) in w.iter_mut().enumerate() {
            *b = u8::from_str_radix(&text[2 * i..2 * i + 2], 16).map_err(|_| bad())?;
        }
        Ok(w)
    }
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
            Entry::Occupied(first) if same(first.get()) => return Taken::Again,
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

    /// Takes a reading of the node's own checkpoint back (nothing is logged or refused for it).
    pub fn restore(&mut self, line: &Line) -> Taken {
        self.take(
            line.writer,
            line.sequence,
            Some(line.cell),
            f32::from_bits(line.bits),
        )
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
        // The very same reading again from its writer: nothing new, nothing refused.
        assert_eq!(r.take(OURS, 2, Some((1, 1)), 0.5), Taken::Again);
        assert_eq!(r.refused(), 2);
    }

    #[test]
    fn a_checkpoint_line_gives_the_reading_back_bit_for_bit() {
        for value in [0.25f32, f32::NAN, -0.0, 1.5] {
            let line = Line::new(
                [0xab; 16],
                u64::MAX,
                Sample {
                    cell: (99, 3),
                    value,
                },
            );
            let back = Line::parse(&line.to_json()).unwrap();
            assert_eq!(back, line);
            let mut r = Readings::default();
            r.restore(&back);
            assert_eq!(r.samples()[0].value.to_bits(), value.to_bits());
        }
        for bad in [
            "",
            "{\"writer\": \"ab\", \"sequence\": 1, \"cell\": [0, 0], \"bits\": 0}",
            "{\"writer\": \"abababababababababababababababab\", \"sequence\": 1, \"cell\": [0",
        ] {
            assert!(Line::parse(bad).is_err(), "{bad:?}");
        }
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
