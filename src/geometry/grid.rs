//! A uniform grid of points for nearest-point queries that start from a guess: a point known
//! to be near the query bounds the search to the few cells its ball touches. A fit's model
//! vertices move a fraction of a millimetre a step, so last step's nearest scan point is such
//! a guess, and the bounded search is several times cheaper than a fresh k-d tree descent.

use glam::{Vec3, Vec3A};

/// Edge of a cell (m) unless the points' box needs larger cells to stay within [`MAX_CELLS`].
const CELL: f32 = 0.003;
/// Most cells a grid allocates.
const MAX_CELLS: usize = 1 << 22;

/// Points bucketed by cell (a counting sort), each cell's points stored together.
#[derive(Clone, Debug)]
pub struct PointGrid {
    min: Vec3A,
    cell: f32,
    dims: [usize; 3],
    /// `starts[c]..starts[c + 1]` are cell `c`'s entries in `points` and `index`.
    starts: Vec<u32>,
    points: Vec<Vec3A>,
    index: Vec<u32>,
}

impl PointGrid {
    /// The grid over `points` (finite, as a validated cloud's are); `None` for no points.
    pub fn new(points: &[Vec3]) -> Option<PointGrid> {
        let first = Vec3A::from(*points.first()?);
        let (min, max) = points.iter().fold((first, first), |(lo, hi), &p| {
            (lo.min(p.into()), hi.max(p.into()))
        });
        let extent = (max - min).max(Vec3A::splat(1e-6));
        let volume = extent.x as f64 * extent.y as f64 * extent.z as f64;
        let cell = CELL.max((volume / MAX_CELLS as f64).cbrt() as f32 * 1.01);
        let dims = extent.to_array().map(|e| ((e / cell) as usize + 1).max(1));
        let mut grid = PointGrid {
            min,
            cell,
            dims,
            starts: vec![0; dims[0] * dims[1] * dims[2] + 1],
            points: Vec::with_capacity(points.len()),
            index: Vec::with_capacity(points.len()),
        };
        let cells: Vec<usize> = points.iter().map(|&p| grid.cell_of(p.into())).collect();
        for &c in &cells {
            grid.starts[c + 1] += 1;
        }
        for c in 0..grid.starts.len() - 1 {
            grid.starts[c + 1] += grid.starts[c];
        }
        let mut next = grid.starts.clone();
        grid.points.resize(points.len(), Vec3A::ZERO);
        grid.index.resize(points.len(), 0);
        for (i, (&p, &c)) in points.iter().zip(&cells).enumerate() {
            let k = next[c] as usize;
            next[c] += 1;
            grid.points[k] = p.into();
            grid.index[k] = i as u32;
        }
        Some(grid)
    }

    /// Edge of a cell (m).
    pub fn cell_size(&self) -> f32 {
        self.cell
    }

    /// The cell coordinate of `x` on `axis`, clamped into the grid.
    fn coord(&self, x: f32, axis: usize) -> usize {
        let f = ((x - self.min[axis]) / self.cell).floor();
        if f.is_nan() || f < 0.0 {
            0
        } else {
            (f as usize).min(self.dims[axis] - 1)
        }
    }

    fn cell_of(&self, p: Vec3A) -> usize {
        let [x, y, z] = [0, 1, 2].map(|a| self.coord(p[a], a));
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// The point nearest `p` among those within `bound` (m) of it, as (index, squared
    /// distance), or `None` when none lies that close. Exact: every cell the ball touches is
    /// searched, so the cost grows with `bound³ / cell³`.
    pub fn nearest_within(&self, p: Vec3, bound: f32) -> Option<(usize, f32)> {
        let q = Vec3A::from(p);
        let (lo, hi) = (q - Vec3A::splat(bound), q + Vec3A::splat(bound));
        let [x0, y0, z0] = [0, 1, 2].map(|a| self.coord(lo[a], a));
        let [x1, y1, z1] = [0, 1, 2].map(|a| self.coord(hi[a], a));
        let mut best = (u32::MAX, bound * bound);
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let (from, to) = (self.starts[row + x0], self.starts[row + x1 + 1]);
                for k in from as usize..to as usize {
                    let d = self.points[k].distance_squared(q);
                    if d <= best.1 {
                        best = (self.index[k], d);
                    }
                }
            }
        }
        (best.0 != u32::MAX).then_some((best.0 as usize, best.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_queries_match_brute_force() {
        // Points on a wavy sheet 10 cm across, queried on and off it.
        let points: Vec<Vec3> = (0..4000)
            .map(|i| {
                let (u, v) = ((i % 64) as f32 / 640.0, (i / 64) as f32 / 640.0);
                Vec3::new(u, v, 0.005 * (u * 80.0).sin())
            })
            .collect();
        let grid = PointGrid::new(&points).expect("points");
        for k in 0..300 {
            let f = k as f32;
            let p = Vec3::new(
                0.05 + 0.06 * (f * 0.37).sin(),
                0.05 + 0.06 * (f * 0.71).cos(),
                0.01 * (f * 0.13).sin(),
            );
            let brute = points
                .iter()
                .enumerate()
                .map(|(i, q)| (i, q.distance_squared(p)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("points");
            for bound in [0.001, 0.004, 0.02] {
                match grid.nearest_within(p, bound) {
                    Some((i, d)) => {
                        assert!((d - brute.1).abs() < 1e-12, "{p}: {d} vs {}", brute.1);
                        assert!(points[i].distance_squared(p) == d);
                    }
                    None => assert!(brute.1 > bound * bound, "{p}: missed {}", brute.1),
                }
            }
        }
        assert!(PointGrid::new(&[]).is_none());
        // A query far outside the box finds nothing within a small bound.
        assert!(grid.nearest_within(Vec3::splat(5.0), 0.01).is_none());
        assert!(grid.nearest_within(Vec3::NAN, 0.01).is_none());
    }
}
