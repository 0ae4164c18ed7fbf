//! Square grids of the map: a float field and a land mask, row-major, row = y index, col = x index.

/// A float field on a `size x size` grid, row-major (`data[row * size + col]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub size: usize,
    pub data: Vec<f32>,
}

impl Field {
    pub fn zeros(size: usize) -> Self {
        Field {
            size,
            data: vec![0.0; size * size],
        }
    }

    /// The value at (row, col), or `None` outside the grid.
    pub fn get(&self, row: usize, col: usize) -> Option<f32> {
        (row < self.size && col < self.size).then(|| self.data[row * self.size + col])
    }
}

/// Which cells are water (`true`) and which land, row-major like [`Field`].
#[derive(Debug, Clone, PartialEq)]
pub struct LandMask {
    pub size: usize,
    pub water: Vec<bool>,
}

impl LandMask {
    pub fn is_water(&self, row: usize, col: usize) -> bool {
        row < self.size && col < self.size && self.water[row * self.size + col]
    }

    /// Number of water cells.
    pub fn water_cells(&self) -> usize {
        self.water.iter().filter(|&&w| w).count()
    }
}
