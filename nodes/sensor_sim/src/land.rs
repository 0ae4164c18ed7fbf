//! Land masks: open water, a land border, or a harbour with piers and an island.

use crate::field::LandMask;
use crate::params::{LandMaskKind, ScenarioParams};

/// Builds the land mask the parameters ask for.
pub fn land_mask(params: &ScenarioParams) -> LandMask {
    let n = params.grid_cells as usize;
    let mut water = vec![true; n * n];
    match params.land_mask {
        LandMaskKind::Open => {}
        LandMaskKind::Border => {
            let b = params.land_border_cells as usize;
            for r in 0..n {
                for c in 0..n {
                    if r < b || c < b || r >= n - b || c >= n - b {
                        water[r * n + c] = false;
                    }
                }
            }
        }
        LandMaskKind::Port => {
            // Shapes in fractions of the map so the harbour scales with grid_cells.
            let f = |x: f64| (x * n as f64).round() as usize;
            let island_row = 0.70 * n as f64;
            let island_col = 0.45 * n as f64;
            let (island_a, island_b) = (0.08 * n as f64, 0.14 * n as f64);
            for r in 0..n {
                for c in 0..n {
                    let coast = r < f(0.12);
                    let west_pier = (f(0.28)..f(0.32)).contains(&c) && r < f(0.35);
                    let east_pier = (f(0.66)..f(0.70)).contains(&c) && r < f(0.28);
                    let dr = (r as f64 + 0.5 - island_row) / island_a;
                    let dc = (c as f64 + 0.5 - island_col) / island_b;
                    let island = dr * dr + dc * dc <= 1.0;
                    if coast || west_pier || east_pier || island {
                        water[r * n + c] = false;
                    }
                }
            }
        }
    }
    LandMask { size: n, water }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_have_the_expected_land() {
        let mut p = ScenarioParams::default();
        assert_eq!(land_mask(&p).water_cells(), 100 * 100);
        p.land_mask = LandMaskKind::Border;
        let m = land_mask(&p);
        assert_eq!(m.water_cells(), 84 * 84);
        assert!(!m.is_water(7, 50) && m.is_water(8, 50) && !m.is_water(50, 92));
        p.land_mask = LandMaskKind::Port;
        let m = land_mask(&p);
        assert!(!m.is_water(0, 0) && !m.is_water(70, 45) && m.is_water(50, 50));
        let land = 100 * 100 - m.water_cells();
        assert!((1500..4000).contains(&land), "{land}");
    }
}
