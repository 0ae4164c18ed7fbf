//! The path the vessel has travelled, from its odometry (whichever vessel it is): a point each
//! time it has moved at least `spacing_m` from the last one kept, and its latest position.

/// The travelled path so far.
#[derive(Debug, Clone)]
pub struct Travelled {
    kept: Vec<(f64, f64)>,
    latest: Option<(f64, f64)>,
    spacing_m: f64,
}

impl Travelled {
    /// An empty path that keeps a point every `spacing_m` metres.
    pub fn new(spacing_m: f64) -> Self {
        Travelled {
            kept: Vec::new(),
            latest: None,
            spacing_m,
        }
    }

    /// The vessel is at (x, y) [m, map frame]; a position that is not finite is ignored.
    pub fn odometry(&mut self, x: f64, y: f64) {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let far = self
            .kept
            .last()
            .is_none_or(|&(kx, ky)| (x - kx).hypot(y - ky) >= self.spacing_m);
        if far {
            self.kept.push((x, y));
        }
        self.latest = Some((x, y));
    }

    /// The points of the path, the first position first and the latest last.
    pub fn points(&self) -> Vec<(f64, f64)> {
        let mut points = self.kept.clone();
        if let Some(l) = self.latest.filter(|l| points.last() != Some(l)) {
            points.push(l);
        }
        points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_every_spacing_and_the_latest() {
        let mut t = Travelled::new(10.0);
        assert!(t.points().is_empty());
        for i in 0..=25 {
            t.odometry(f64::from(i), 0.0);
        }
        t.odometry(f64::NAN, 3.0);
        assert_eq!(
            t.points(),
            vec![(0.0, 0.0), (10.0, 0.0), (20.0, 0.0), (25.0, 0.0)]
        );
        // Standing still adds nothing.
        t.odometry(25.0, 0.0);
        assert_eq!(t.points().len(), 4);
    }
}
