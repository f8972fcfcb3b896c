//! Points bucketed in a dense grid of cells across and along the approach: a point's
//! neighbours and the groups of touching cells, with no hashing (array indices only).

/// Most cells a grid may have: larger extents get larger cells.
const MAX_CELLS: usize = 1 << 17;

/// Points bucketed by cells of sides `size` (across, across, along the approach): each
/// cell's points are a run of `order`, so a point's neighbours are in its 3 x 3 x 3
/// cells. Points outside `lo..hi` are in no cell.
pub(super) struct Grid {
    lo: [f64; 3],
    size: [f64; 3],
    dims: [usize; 3],
    /// Cell of each point (`u32::MAX`: outside the grid).
    cell: Vec<u32>,
    /// Point indices, cell by cell.
    order: Vec<u32>,
    /// Where each cell's run starts in `order` (one more entry than cells).
    start: Vec<u32>,
    /// The cells that hold points, in the order first seen.
    occupied: Vec<u32>,
}

/// The 13 of a cell's 26 neighbours that come after it in (x, y, z) order.
const FORWARD: [[isize; 3]; 13] = [
    [1, -1, -1],
    [1, -1, 0],
    [1, -1, 1],
    [1, 0, -1],
    [1, 0, 0],
    [1, 0, 1],
    [1, 1, -1],
    [1, 1, 0],
    [1, 1, 1],
    [0, 1, -1],
    [0, 1, 0],
    [0, 1, 1],
    [0, 0, 1],
];

impl Grid {
    /// Buckets `uvw` in cells of at least `size` over `lo..hi` (cells grow, all sides
    /// alike, until there are at most [`MAX_CELLS`]).
    pub(super) fn new(uvw: &[[f64; 3]], size: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> Self {
        let count = |size: [f64; 3]| -> [usize; 3] {
            [0, 1, 2].map(|k| (((hi[k] - lo[k]) / size[k]).ceil().max(1.0) as usize).min(MAX_CELLS))
        };
        let mut size = size;
        let mut dims = count(size);
        while dims.iter().product::<usize>() > MAX_CELLS {
            size = size.map(|s| s * 1.26);
            dims = count(size);
        }
        let mut grid = Self {
            lo,
            size,
            dims,
            cell: Vec::with_capacity(uvw.len()),
            order: vec![0; uvw.len()],
            start: vec![0; dims.iter().product::<usize>() + 1],
            occupied: Vec::new(),
        };
        for q in uvw {
            let c = grid.index_of(q);
            if c != u32::MAX {
                if grid.start[c as usize + 1] == 0 {
                    grid.occupied.push(c);
                }
                grid.start[c as usize + 1] += 1;
            }
            grid.cell.push(c);
        }
        for k in 1..grid.start.len() {
            grid.start[k] += grid.start[k - 1];
        }
        let total = grid.start[grid.start.len() - 1];
        // Filled from each run's end down, so `start` ends where it began.
        for (i, &c) in grid.cell.iter().enumerate().rev() {
            if c != u32::MAX {
                let end = &mut grid.start[c as usize + 1];
                *end -= 1;
                grid.order[*end as usize] = i as u32;
            }
        }
        // Each run's end moved down to its start: shift back by one cell.
        grid.start.rotate_left(1);
        if let Some(last) = grid.start.last_mut() {
            *last = total;
        }
        grid
    }

    /// The cell `q` falls in, or `u32::MAX` outside the grid.
    fn index_of(&self, q: &[f64; 3]) -> u32 {
        let mut at = [0usize; 3];
        for k in 0..3 {
            let c = (q[k] - self.lo[k]) / self.size[k];
            // Inside the grid c >= 0, where truncation is the floor.
            if !(c >= 0.0 && c < self.dims[k] as f64) {
                return u32::MAX;
            }
            at[k] = c as usize;
        }
        self.flat(at)
    }

    fn flat(&self, at: [usize; 3]) -> u32 {
        ((at[0] * self.dims[1] + at[1]) * self.dims[2] + at[2]) as u32
    }

    fn coords(&self, c: u32) -> [usize; 3] {
        let c = c as usize;
        let (d1, d2) = (self.dims[1], self.dims[2]);
        [c / (d1 * d2), (c / d2) % d1, c % d2]
    }

    /// The cell `d` away from cell coordinates `at`, if inside the grid.
    fn step(&self, at: [usize; 3], d: [isize; 3]) -> Option<u32> {
        let mut to = [0usize; 3];
        for k in 0..3 {
            let v = at[k].checked_add_signed(d[k])?;
            if v >= self.dims[k] {
                return None;
            }
            to[k] = v;
        }
        Some(self.flat(to))
    }

    /// The points of cell `c`.
    fn run(&self, c: u32) -> &[u32] {
        &self.order[self.start[c as usize] as usize..self.start[c as usize + 1] as usize]
    }

    /// Whether at least `wanted` other points lie in point `i`'s cell or, short of
    /// that, within `r` across and `h` along the approach of it in the 26 around.
    pub(super) fn has_neighbours(
        &self,
        uvw: &[[f64; 3]],
        i: usize,
        r: f64,
        h: f64,
        wanted: u32,
    ) -> bool {
        let own = self.cell[i];
        if own == u32::MAX {
            return false;
        }
        // Cells are about the reach: the others in a full one are near enough.
        let mut n = self.run(own).len() as u32 - 1;
        if n >= wanted {
            return true;
        }
        let q = uvw[i];
        let near = |j: &u32| {
            let p = uvw[*j as usize];
            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) <= r * r && (p[2] - q[2]).abs() <= h
        };
        let at = self.coords(own);
        for d in FORWARD.iter().flat_map(|d| [*d, d.map(|v| -v)]) {
            if let Some(c) = self.step(at, d) {
                n += self.run(c).iter().filter(|j| near(j)).count() as u32;
                if n >= wanted {
                    return true;
                }
            }
        }
        false
    }

    /// Which of the points in `keep` belong to a big group of touching cells (cells
    /// holding such points): at least `least_share` of them and `least` in all.
    pub(super) fn in_big_groups(&self, keep: &[bool], least: f64, least_share: f64) -> Vec<bool> {
        let cells = self.start.len() - 1;
        // Points kept per cell, then (at each group's root) per group.
        let mut weight = vec![0u32; cells];
        for (i, &c) in self.cell.iter().enumerate() {
            if keep[i] && c != u32::MAX {
                weight[c as usize] += 1;
            }
        }
        let mut parent: Vec<u32> = (0..cells as u32).collect();
        for &c in self.occupied.iter().filter(|c| weight[**c as usize] > 0) {
            let at = self.coords(c);
            for d in FORWARD {
                if let Some(o) = self.step(at, d).filter(|o| weight[*o as usize] > 0) {
                    let (a, b) = (root(&mut parent, c), root(&mut parent, o));
                    if a != b {
                        parent[a.max(b) as usize] = a.min(b);
                    }
                }
            }
        }
        let mut size = vec![0u32; cells];
        for &c in &self.occupied {
            let r = root(&mut parent, c);
            size[r as usize] += weight[c as usize];
        }
        let total: u32 = weight.iter().sum();
        let floor = (least_share * f64::from(total)).max(least);
        self.cell
            .iter()
            .zip(keep)
            .map(|(&c, &k)| {
                k && c != u32::MAX && f64::from(size[root(&mut parent, c) as usize]) >= floor
            })
            .collect()
    }
}

/// The root of `i` in a union-find forest, halving the path on the way.
fn root(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let up = parent[parent[i as usize] as usize];
        parent[i as usize] = up;
        i = up;
    }
    i
}
