//! Candidate cells of the greedy planners and the argmax they share.

use crate::{Cell, PlanRequest, distance};

/// The observed mask dilated by a 3x3 square: observed cells and their 8 neighbours.
pub fn dilate3(observed: &[bool], n: usize) -> Vec<bool> {
    let mut out = vec![false; n * n];
    for r in 0..n {
        for c in 0..n {
            if observed[r * n + c] {
                for rr in r.saturating_sub(1)..(r + 2).min(n) {
                    for cc in c.saturating_sub(1)..(c + 2).min(n) {
                        out[rr * n + cc] = true;
                    }
                }
            }
        }
    }
    out
}

/// Cells a greedy planner may pick: unobserved, not next to an observation (3x3 erosion of the
/// unobserved mask), within `radius_cells` and the budget left. When none is left, the fallback is
/// every unobserved cell within the budget, and then every cell within the budget; the vessel's own
/// cell is never a candidate, nor a cell whose straight move enters or crosses land. Empty only
/// when less than one cell of budget is left (or land closes every move).
pub fn greedy_candidates(req: &PlanRequest, radius_cells: f64) -> Vec<Cell> {
    let n = req.maps.size;
    let near = dilate3(req.observed, n);
    let reach = req.budget_left;
    let land = req.has_land();
    let within = |cell: Cell, limit: f64| {
        let d = distance(req.position, cell);
        d > 0.0 && d <= limit + 1e-9 && (!land || req.navigable(cell))
    };
    let all = || (0..n).flat_map(move |r| (0..n).map(move |c| (r, c)));
    let strict: Vec<Cell> = all()
        .filter(|&(r, c)| !near[r * n + c] && within((r, c), radius_cells.min(reach)))
        .collect();
    if !strict.is_empty() {
        return strict;
    }
    let unobserved: Vec<Cell> = all()
        .filter(|&(r, c)| !req.observed[r * n + c] && within((r, c), reach))
        .collect();
    if !unobserved.is_empty() {
        return unobserved;
    }
    all().filter(|&cell| within(cell, reach)).collect()
}

/// The candidate with the highest score; ties go to the nearer cell, then the first in row order.
pub fn argmax(candidates: &[Cell], position: Cell, score: impl Fn(Cell) -> f32) -> Option<Cell> {
    let mut best: Option<(f32, f64, Cell)> = None;
    for &cell in candidates {
        let s = score(cell);
        let d = distance(position, cell);
        let better = match best {
            None => true,
            Some((bs, bd, _)) => s > bs || (s == bs && d < bd),
        };
        if better {
            best = Some((s, d, cell));
        }
    }
    best.map(|(_, _, cell)| cell)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Maps;

    /// A request on maps that are `zeros` throughout.
    fn flat<'a>(
        n: usize,
        zeros: &'a [f32],
        observed: &'a [bool],
        water: &'a [bool],
        position: Cell,
        budget_left: f64,
    ) -> PlanRequest<'a> {
        PlanRequest {
            maps: Maps {
                size: n,
                mean: zeros,
                epistemic: zeros,
                aleatoric: zeros,
            },
            position,
            observed,
            water,
            budget_left,
            step: 0,
        }
    }

    #[test]
    fn candidates_skip_observations_and_their_neighbours_then_fall_back() {
        let n = 10;
        let zeros = vec![0.0f32; n * n];
        let mut observed = vec![false; n * n];
        observed[5 * n + 5] = true;
        let water = vec![true; n * n];
        let req = flat(n, &zeros, &observed, &water, (5, 5), 2.0);
        let c = greedy_candidates(&req, 30.0);
        assert!(
            c.iter()
                .all(|&x| distance(x, (5, 5)) >= 2.0 && distance(x, (5, 5)) <= 2.0)
        );
        assert_eq!(c.len(), 4);
        let tight = PlanRequest {
            budget_left: 1.5,
            ..req
        };
        // Only neighbours are in reach, all next to the observation: fall back to unobserved ones.
        assert_eq!(greedy_candidates(&tight, 30.0).len(), 8);
        let none = PlanRequest {
            budget_left: 0.5,
            ..req
        };
        assert!(greedy_candidates(&none, 30.0).is_empty());
    }

    #[test]
    fn candidates_are_on_water_and_reached_without_crossing_land() {
        let n = 20;
        let zeros = vec![0.0f32; n * n];
        let observed = vec![false; n * n];
        // A wall of land down column 12, and the land border of row 0.
        let water: Vec<bool> = (0..n * n).map(|i| i % n != 12 && i / n != 0).collect();
        let req = flat(n, &zeros, &observed, &water, (10, 10), 30.0);
        let c = greedy_candidates(&req, 30.0);
        assert!(!c.is_empty());
        assert!(c.iter().all(|&(r, cc)| cc < 12 && r > 0), "{c:?}");
        let open = vec![true; n * n];
        let all = greedy_candidates(
            &PlanRequest {
                water: &open,
                ..req
            },
            30.0,
        );
        assert!(all.iter().any(|&(_, cc)| cc > 12));
    }
}
