//! A uniform grid over one tick's bodies, so that a reader finds the bodies
//! near a point without reading the others. Each body is listed once, in
//! the cell of its centre; a cell lists its bodies in index order. The
//! world builds one grid for the robots and one for the obstacles each
//! tick and publishes them with the state ([`crate::world_state`]).
//!
//! A query returns every body whose centre may lie within `radius` of a
//! point (the bodies of every cell the disk's bounding square touches), in
//! index order: a superset, which the reader then filters exactly as it
//! would filter all of them, so that the result is the same to the bit.

use iceoryx2::prelude::ZeroCopySend;

/// The grid's geometry, on the wire in the world header.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct GridShape {
    /// The corner of cell (0, 0).
    pub origin: [f64; 2],
    /// The side of a square cell, metres.
    pub cell: f64,
    pub columns: u32,
    pub rows: u32,
}

/// Why a grid read from another process cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum GridError {
    /// The shape is not finite, not positive, or has more cells than
    /// the payload holds.
    #[error("the grid's shape is unusable")]
    Shape,
    /// A cell's range or an entry points outside the lists.
    #[error("the grid's cell {0} points outside its lists")]
    Cell(usize),
}

impl GridShape {
    pub fn cells(&self) -> usize {
        self.columns as usize * self.rows as usize
    }

    /// The shape that covers `points` (their bounding box; points that are
    /// not finite are left out of it) with square cells of at least
    /// `min_cell`, and at most `max_cells` cells.
    pub fn fit(points: impl Iterator<Item = [f64; 2]>, min_cell: f64, max_cells: usize) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points.filter(|p| p[0].is_finite() && p[1].is_finite()) {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut cell = if min_cell.is_finite() && min_cell > 0.0 {
            min_cell
        } else {
            1.0
        };
        if lo[0] > hi[0] {
            return Self {
                origin: [0.0; 2],
                cell,
                columns: 1,
                rows: 1,
            };
        }
        let span = [hi[0] - lo[0], hi[1] - lo[1]];
        let count = |cell: f64| ((span[0] / cell) as usize + 1, (span[1] / cell) as usize + 1);
        let max_cells = max_cells.max(1);
        loop {
            let (columns, rows) = count(cell);
            if columns.saturating_mul(rows) <= max_cells {
                return Self {
                    origin: lo,
                    cell,
                    columns: columns as u32,
                    rows: rows as u32,
                };
            }
            cell *= 1.5;
        }
    }

    /// Whether this shape, read from another process, can be indexed.
    pub fn check(&self, max_cells: usize) -> Result<(), GridError> {
        let usable = self.origin.iter().all(|v| v.is_finite())
            && self.cell.is_finite()
            && self.cell > 0.0
            && self.columns > 0
            && self.rows > 0
            && self.cells() <= max_cells;
        usable.then_some(()).ok_or(GridError::Shape)
    }

    /// The column or row of coordinate `v` along axis `k`, clamped to the
    /// grid: a point outside lies in a border cell.
    fn index(&self, v: f64, k: usize) -> usize {
        let last = if k == 0 { self.columns } else { self.rows } as usize - 1;
        let i = ((v - self.origin[k]) / self.cell).floor();
        if i.is_nan() || i <= 0.0 {
            0
        } else {
            (i as usize).min(last)
        }
    }

    /// The cell a point lies in.
    pub fn cell_of(&self, p: [f64; 2]) -> usize {
        self.index(p[1], 1) * self.columns as usize + self.index(p[0], 0)
    }
}

/// Lists each of `points` in the cell of its centre: `starts` gets the
/// first entry of each cell (cells + 1 values), `entries` the point
/// indices, cell by cell, in index order within a cell (a counting sort,
/// O(points + cells), no allocation).
pub fn build(shape: &GridShape, points: &[[f64; 2]], starts: &mut [u32], entries: &mut [u32]) {
    let cells = shape.cells();
    assert_eq!(starts.len(), cells + 1, "one start per cell, and the end");
    assert_eq!(entries.len(), points.len(), "one entry per point");
    starts.iter_mut().for_each(|s| *s = 0);
    for p in points {
        starts[shape.cell_of(*p) + 1] += 1;
    }
    for c in 0..cells {
        starts[c + 1] += starts[c];
    }
    // Fill each cell from its start, using `starts[c]` as the cursor, then
    // shift the starts back.
    for (i, p) in points.iter().enumerate() {
        let c = shape.cell_of(*p);
        entries[starts[c] as usize] = i as u32;
        starts[c] += 1;
    }
    for c in (1..=cells).rev() {
        starts[c] = starts[c - 1];
    }
    starts[0] = 0;
}

/// A grid over lists read from the wire; every access is checked.
#[derive(Debug, Clone, Copy)]
pub struct GridRef<'a> {
    pub shape: GridShape,
    pub starts: &'a [u32],
    pub entries: &'a [u32],
    /// How many bodies the entries index.
    pub bodies: usize,
}

impl GridRef<'_> {
    /// Appends to `out`, in index order, every body whose centre may lie
    /// within `radius` of `center`: all of them when either is not finite.
    pub fn near(&self, center: [f64; 2], radius: f64, out: &mut Vec<u32>) -> Result<(), GridError> {
        let from = out.len();
        if !(center[0].is_finite() && center[1].is_finite() && radius.is_finite()) {
            out.extend(0..self.bodies as u32);
            return Ok(());
        }
        let radius = radius.max(0.0);
        let (c0, c1) = (
            self.shape.index(center[0] - radius, 0),
            self.shape.index(center[0] + radius, 0),
        );
        let (r0, r1) = (
            self.shape.index(center[1] - radius, 1),
            self.shape.index(center[1] + radius, 1),
        );
        let columns = self.shape.columns as usize;
        for row in r0..=r1 {
            for column in c0..=c1 {
                let c = row * columns + column;
                let (Some(&s), Some(&e)) = (self.starts.get(c), self.starts.get(c + 1)) else {
                    return Err(GridError::Cell(c));
                };
                let Some(listed) = self.entries.get(s as usize..e as usize) else {
                    return Err(GridError::Cell(c));
                };
                if listed.iter().any(|&i| i as usize >= self.bodies) {
                    return Err(GridError::Cell(c));
                }
                out.extend_from_slice(listed);
            }
        }
        out[from..].sort_unstable();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grid_of(
        points: &[[f64; 2]],
        min_cell: f64,
        max_cells: usize,
    ) -> (GridShape, Vec<u32>, Vec<u32>) {
        let shape = GridShape::fit(points.iter().copied(), min_cell, max_cells);
        let mut starts = vec![0; shape.cells() + 1];
        let mut entries = vec![0; points.len()];
        build(&shape, points, &mut starts, &mut entries);
        (shape, starts, entries)
    }

    #[test]
    fn cells_list_their_points_in_index_order() {
        let points = [[0.0, 0.0], [0.9, 0.1], [0.1, 0.2], [2.5, 2.5], [0.95, 0.05]];
        let (shape, starts, entries) = grid_of(&points, 1.0, 100);
        assert_eq!((shape.columns, shape.rows, shape.cell), (3, 3, 1.0));
        assert_eq!(
            &entries[starts[0] as usize..starts[1] as usize],
            &[0, 1, 2, 4]
        );
        assert_eq!(*starts.last().unwrap() as usize, points.len());
    }

    #[test]
    fn a_fleet_spread_wide_gets_bigger_cells_not_more() {
        let points = [[0.0, 0.0], [1000.0, 1000.0]];
        let shape = GridShape::fit(points.into_iter(), 0.5, 64);
        assert!(shape.cells() <= 64, "{shape:?}");
        assert!(shape.cell > 0.5);
    }

    #[test]
    fn a_broken_grid_is_refused_not_followed() {
        let grid = GridRef {
            shape: GridShape {
                origin: [0.0; 2],
                cell: 1.0,
                columns: 2,
                rows: 1,
            },
            starts: &[0, 5, 1],
            entries: &[0],
            bodies: 1,
        };
        assert!(grid.near([0.5, 0.5], 0.1, &mut Vec::new()).is_err());
        let bad_index = GridRef {
            starts: &[0, 1, 1],
            entries: &[7],
            ..grid
        };
        assert_eq!(
            bad_index.near([0.5, 0.5], 0.1, &mut Vec::new()),
            Err(GridError::Cell(0))
        );
        assert_eq!(
            GridShape {
                cell: f64::NAN,
                ..grid.shape
            }
            .check(10),
            Err(GridError::Shape)
        );
    }

    proptest! {
        /// Every point within the radius is found, once, in index order,
        /// whatever the points, the cell and the cap on cells.
        #[test]
        fn a_query_finds_every_point_within_its_radius(
            points in prop::collection::vec((-50.0..50.0f64, -50.0..50.0f64), 0..300),
            min_cell in 0.05..5.0f64,
            max_cells in 1usize..500,
            center in (-60.0..60.0f64, -60.0..60.0f64),
            radius in 0.0..20.0f64,
        ) {
            let points: Vec<[f64; 2]> = points.into_iter().map(|(x, y)| [x, y]).collect();
            let (shape, starts, entries) = grid_of(&points, min_cell, max_cells);
            prop_assert!(shape.cells() <= max_cells);
            let grid = GridRef { shape, starts: &starts, entries: &entries, bodies: points.len() };
            let mut found = Vec::new();
            grid.near([center.0, center.1], radius, &mut found).unwrap();
            prop_assert!(found.windows(2).all(|w| w[0] < w[1]), "sorted, no repeats");
            for (i, p) in points.iter().enumerate() {
                let inside = (p[0] - center.0).hypot(p[1] - center.1) <= radius;
                if inside {
                    prop_assert!(found.contains(&(i as u32)), "point {} missed", i);
                }
            }
        }
    }
}
