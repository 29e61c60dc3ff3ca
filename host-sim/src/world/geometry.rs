//! Continuous 2-D geometry: vectors, segments, polygons, a uniform grid of segments for
//! fast ray casts and proximity queries, and the swept-circle collision test that keeps
//! the robot outside every solid.
//!
//! Coordinates are world units, `x` to the east and `y` to the north (y up). Angles are
//! degrees, counter-clockwise from east.

use std::ops::{Add, Mul, Neg, Sub};

/// A 2-D vector / point in world units.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct V2 {
    /// East coordinate.
    pub x: f64,
    /// North coordinate.
    pub y: f64,
}

impl V2 {
    /// A vector from its coordinates.
    pub const fn new(x: f64, y: f64) -> V2 {
        V2 { x, y }
    }
    /// Dot product.
    #[inline]
    pub fn dot(self, o: V2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// 2-D cross product (z component of the 3-D cross product).
    #[inline]
    pub fn cross(self, o: V2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Squared length.
    #[inline]
    pub fn len2(self) -> f64 {
        self.dot(self)
    }
    /// Length.
    #[inline]
    pub fn len(self) -> f64 {
        self.len2().sqrt()
    }
    /// Whether both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for V2 {
    type Output = V2;
    #[inline]
    fn add(self, o: V2) -> V2 {
        V2::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for V2 {
    type Output = V2;
    #[inline]
    fn sub(self, o: V2) -> V2 {
        V2::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f64> for V2 {
    type Output = V2;
    #[inline]
    fn mul(self, k: f64) -> V2 {
        V2::new(self.x * k, self.y * k)
    }
}
impl Neg for V2 {
    type Output = V2;
    #[inline]
    fn neg(self) -> V2 {
        V2::new(-self.x, -self.y)
    }
}

/// The unit vector at `deg` degrees counter-clockwise from east. Multiples of 45° are
/// exact (`cos 90° = 0`, not `6e-17`), so axis-aligned beams hit walls at exact distances.
pub fn unit_deg(deg: f64) -> V2 {
    let d = deg.rem_euclid(360.0);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    // exact values for multiples of 45°
    if d.fract() == 0.0 && (d as i64) % 45 == 0 {
        return match (d as i64) / 45 {
            0 => V2::new(1.0, 0.0),
            1 => V2::new(s, s),
            2 => V2::new(0.0, 1.0),
            3 => V2::new(-s, s),
            4 => V2::new(-1.0, 0.0),
            5 => V2::new(-s, -s),
            6 => V2::new(0.0, -1.0),
            _ => V2::new(s, -s),
        };
    }
    let r = d.to_radians();
    V2::new(r.cos(), r.sin())
}

/// A line segment from `a` to `b`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Seg {
    /// First end.
    pub a: V2,
    /// Second end.
    pub b: V2,
}

impl Seg {
    /// A segment between two points.
    pub const fn new(a: V2, b: V2) -> Seg {
        Seg { a, b }
    }
    /// Its length.
    pub fn len(&self) -> f64 {
        (self.b - self.a).len()
    }
    /// The point of the segment nearest to `p`.
    pub fn closest_point(&self, p: V2) -> V2 {
        closest_on_seg(self.a, self.b - self.a, p)
    }
    /// Squared distance from `p` to the segment.
    pub fn dist2(&self, p: V2) -> f64 {
        (self.closest_point(p) - p).len2()
    }
    /// Whether two segments intersect (touching counts).
    pub fn intersects(&self, o: &Seg) -> bool {
        let d1 = orient(o.a, o.b, self.a);
        let d2 = orient(o.a, o.b, self.b);
        let d3 = orient(self.a, self.b, o.a);
        let d4 = orient(self.a, self.b, o.b);
        if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
            && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
        {
            return true;
        }
        (d1 == 0.0 && on_seg(o.a, o.b, self.a))
            || (d2 == 0.0 && on_seg(o.a, o.b, self.b))
            || (d3 == 0.0 && on_seg(self.a, self.b, o.a))
            || (d4 == 0.0 && on_seg(self.a, self.b, o.b))
    }
}

fn orient(a: V2, b: V2, c: V2) -> f64 {
    (b - a).cross(c - a)
}

fn on_seg(a: V2, b: V2, p: V2) -> bool {
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

#[inline]
fn closest_on_seg(a: V2, d: V2, p: V2) -> V2 {
    let l2 = d.len2();
    if l2 <= 0.0 {
        return a;
    }
    let s = ((p - a).dot(d) / l2).clamp(0.0, 1.0);
    a + d * s
}

/// Whether `p` lies strictly inside the polygon `pts` (even-odd rule; points exactly on
/// an edge may go either way).
pub fn point_in_polygon(p: V2, pts: &[V2]) -> bool {
    let n = pts.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (pts[i], pts[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Signed area of a polygon (positive when counter-clockwise).
pub fn polygon_area(pts: &[V2]) -> f64 {
    let n = pts.len();
    let mut s = 0.0;
    for i in 0..n {
        s += pts[i].cross(pts[(i + 1) % n]);
    }
    s * 0.5
}

/// Whether any two non-adjacent edges of the closed polygon intersect. Returns the
/// indices of the first offending edge pair (lowest `i`, then lowest `j`).
///
/// Polygons of more than 64 vertices are checked on a uniform grid of about `n / 4`
/// cells ([`SegGrid`]): only edges that share a cell are tested against each other, so
/// the check is near-linear for polygons whose edges are short next to the polygon
/// (quadratic only when most edges pass through one cell); the answer is the
/// brute-force one, pair for pair.
pub fn polygon_self_intersection(pts: &[V2]) -> Option<(usize, usize)> {
    let n = pts.len();
    if n <= 64 {
        return polygon_self_intersection_brute(pts);
    }
    let segs: Vec<Seg> = (0..n).map(|i| Seg::new(pts[i], pts[(i + 1) % n])).collect();
    let mut min = pts[0];
    let mut max = pts[0];
    for p in pts {
        min = V2::new(min.x.min(p.x), min.y.min(p.y));
        max = V2::new(max.x.max(p.x), max.y.max(p.y));
    }
    let (w, h) = ((max.x - min.x).max(1e-9), (max.y - min.y).max(1e-9));
    let cell = (4.0 * w * h / n as f64).sqrt().max(w.max(h) / n as f64);
    let grid = SegGrid::build(&segs, Aabb { min, max }, cell);
    let mut best: Option<(usize, usize)> = None;
    for c in 0..grid.nx * grid.ny {
        let (s, e) = (grid.cell_start[c] as usize, grid.cell_start[c + 1] as usize);
        let items = &grid.items[s..e];
        for (k, &a) in items.iter().enumerate() {
            for &b in &items[k + 1..] {
                let (i, j) = (a.min(b) as usize, a.max(b) as usize);
                if j == i + 1 || (i == 0 && j == n - 1) || best.is_some_and(|bp| (i, j) >= bp) {
                    continue;
                }
                if segs[i].intersects(&segs[j]) {
                    best = Some((i, j));
                }
            }
        }
    }
    best
}

/// [`polygon_self_intersection`] by testing every pair of edges (`n²/2` tests).
pub fn polygon_self_intersection_brute(pts: &[V2]) -> Option<(usize, usize)> {
    let n = pts.len();
    if n < 4 {
        return None;
    }
    let edge = |i: usize| Seg::new(pts[i], pts[(i + 1) % n]);
    for i in 0..n {
        for j in (i + 2)..n {
            if i == 0 && j == n - 1 {
                continue; // adjacent through the closing edge
            }
            if edge(i).intersects(&edge(j)) {
                return Some((i, j));
            }
        }
    }
    None
}

/// One segment as stored in a [`SegGrid`]: origin, direction (b − a) and bounding box.
#[derive(Clone, Copy, Debug)]
struct GSeg {
    a: V2,
    d: V2,
    min: V2,
    max: V2,
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower-left corner.
    pub min: V2,
    /// Upper-right corner.
    pub max: V2,
}

/// A set of segments bucketed into a uniform grid (compressed rows), for ray casts and
/// proximity queries that touch only a few segments. Built once per world.
#[derive(Clone, Debug)]
pub struct SegGrid {
    segs: Vec<GSeg>,
    origin: V2,
    cell: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// `nx − 1`, `ny − 1` as floats (the last cell's index, for [`SegGrid::cell_of`]).
    last: V2,
    /// The grid's far corner, `origin + (nx, ny)·cell`.
    gmax: V2,
    /// `cell_start[c]..cell_start[c+1]` indexes `items` for cell `c = iy * nx + ix`.
    cell_start: Vec<u32>,
    items: Vec<u32>,
}

impl SegGrid {
    /// Bucket `segs` into a grid covering `bounds` with square cells of side `cell`
    /// (enlarged if needed to keep the grid at most ~1M cells).
    pub fn build(segs: &[Seg], bounds: Aabb, cell: f64) -> SegGrid {
        let w = (bounds.max.x - bounds.min.x).max(1.0);
        let h = (bounds.max.y - bounds.min.y).max(1.0);
        let mut cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            8.0
        };
        if (w / cell) * (h / cell) > 1.0e6 {
            cell = (w * h / 1.0e6).sqrt();
        }
        let nx = ((w / cell).ceil() as usize).max(1);
        let ny = ((h / cell).ceil() as usize).max(1);
        let gsegs: Vec<GSeg> = segs
            .iter()
            .map(|s| GSeg {
                a: s.a,
                d: s.b - s.a,
                min: V2::new(s.a.x.min(s.b.x), s.a.y.min(s.b.y)),
                max: V2::new(s.a.x.max(s.b.x), s.a.y.max(s.b.y)),
            })
            .collect();
        let mut grid = SegGrid {
            segs: gsegs,
            origin: bounds.min,
            cell,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            last: V2::new((nx - 1) as f64, (ny - 1) as f64),
            gmax: bounds.min + V2::new(nx as f64, ny as f64) * cell,
            cell_start: Vec::new(),
            items: Vec::new(),
        };
        // count, then fill (CSR)
        let ncell = nx * ny;
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); ncell];
        for (i, s) in grid.segs.iter().enumerate() {
            let (x0, y0) = grid.cell_of(s.min);
            let (x1, y1) = grid.cell_of(s.max);
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    // keep only cells the segment really crosses (box test of the cell
                    // against the segment, conservative by a hair)
                    let cmin = V2::new(
                        grid.origin.x + ix as f64 * cell,
                        grid.origin.y + iy as f64 * cell,
                    );
                    let cmax = cmin + V2::new(cell, cell);
                    if seg_touches_box(s.a, s.d, cmin, cmax) {
                        buckets[iy * nx + ix].push(i as u32);
                    }
                }
            }
        }
        let mut start = Vec::with_capacity(ncell + 1);
        let mut items = Vec::new();
        for b in &buckets {
            start.push(items.len() as u32);
            items.extend_from_slice(b);
        }
        start.push(items.len() as u32);
        grid.cell_start = start;
        grid.items = items;
        grid
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.segs.len()
    }

    /// Whether there are no segments.
    pub fn is_empty(&self) -> bool {
        self.segs.is_empty()
    }

    /// The `i`-th segment.
    pub fn seg(&self, i: usize) -> Option<Seg> {
        self.segs.get(i).map(|s| Seg::new(s.a, s.a + s.d))
    }

    #[inline]
    fn cell_of(&self, p: V2) -> (usize, usize) {
        let fx = (p.x - self.origin.x) * self.inv_cell;
        let fy = (p.y - self.origin.y) * self.inv_cell;
        (
            cell_index(fx, self.last.x, self.nx),
            cell_index(fy, self.last.y, self.ny),
        )
    }

    #[inline]
    fn cell_items(&self, ix: usize, iy: usize) -> &[u32] {
        let c = iy * self.nx + ix;
        let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
        &self.items[s..e]
    }

    /// Call `f` with every segment whose cell overlaps the box (a segment may be
    /// visited more than once). `f` returns `false` to stop early.
    #[inline]
    fn for_each_near(&self, min: V2, max: V2, mut f: impl FnMut(&GSeg) -> bool) {
        let (x0, y0) = self.cell_of(min);
        let (x1, y1) = self.cell_of(max);
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                for &i in self.cell_items(ix, iy) {
                    let s = &self.segs[i as usize];
                    if s.max.x < min.x || s.min.x > max.x || s.max.y < min.y || s.min.y > max.y {
                        continue;
                    }
                    if !f(s) {
                        return;
                    }
                }
            }
        }
    }

    /// Distance along the ray `p + t·u` (`u` a unit vector) to the first segment hit,
    /// or `tmax` if none is hit within `tmax`. Walks the grid cells the ray crosses
    /// (Amanatides–Woo) and stops at the first cell that contains a confirmed hit.
    pub fn raycast(&self, p: V2, u: V2, tmax: f64) -> f64 {
        self.raycast_inv(p, u, inverse_dir(u), tmax)
    }

    /// [`SegGrid::raycast`] with `inv = inverse_dir(u)` precomputed.
    #[inline]
    pub fn raycast_inv(&self, p: V2, u: V2, inv: V2, tmax: f64) -> f64 {
        let mut best = tmax;
        if self.segs.is_empty() {
            return best;
        }
        let gmax = self.gmax;
        if !(p.x >= self.origin.x && p.y >= self.origin.y && p.x <= gmax.x && p.y <= gmax.y) {
            return self.raycast_brute(p, u, tmax); // outside the grid: no cell walk
        }
        let (mut ix, mut iy) = self.cell_of(p);
        let step_x: isize = if u.x > 0.0 { 1 } else { -1 };
        let step_y: isize = if u.y > 0.0 { 1 } else { -1 };
        let next_bx = self.origin.x + (ix as f64 + if u.x > 0.0 { 1.0 } else { 0.0 }) * self.cell;
        let next_by = self.origin.y + (iy as f64 + if u.y > 0.0 { 1.0 } else { 0.0 }) * self.cell;
        let (mut t_max_x, t_dx) = if u.x != 0.0 {
            (((next_bx - p.x) * inv.x).max(0.0), self.cell * inv.x.abs())
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        let (mut t_max_y, t_dy) = if u.y != 0.0 {
            (((next_by - p.y) * inv.y).max(0.0), self.cell * inv.y.abs())
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        loop {
            for &i in self.cell_items(ix, iy) {
                let s = &self.segs[i as usize];
                if let Some(t) = ray_seg_closer(p, u, s.a, s.d, best)
                    && t < best
                {
                    best = t;
                }
            }
            let t_exit = t_max_x.min(t_max_y);
            if best <= t_exit || t_exit >= tmax {
                break;
            }
            if t_max_x < t_max_y {
                let nx = ix as isize + step_x;
                if nx < 0 || nx >= self.nx as isize {
                    break;
                }
                ix = nx as usize;
                t_max_x += t_dx;
            } else {
                let ny = iy as isize + step_y;
                if ny < 0 || ny >= self.ny as isize {
                    break;
                }
                iy = ny as usize;
                t_max_y += t_dy;
            }
        }
        best
    }

    /// Brute-force version of [`SegGrid::raycast`] (every segment), for tests.
    pub fn raycast_brute(&self, p: V2, u: V2, tmax: f64) -> f64 {
        let mut best = tmax;
        for s in &self.segs {
            if let Some(t) = ray_seg_closer(p, u, s.a, s.d, best)
                && t < best
            {
                best = t;
            }
        }
        best
    }

    /// Whether any segment comes strictly closer than `r` to `p`.
    pub fn any_closer_than(&self, p: V2, r: f64) -> bool {
        let r2 = r * r;
        let mut hit = false;
        self.for_each_near(p - V2::new(r, r), p + V2::new(r, r), |s| {
            if (closest_on_seg(s.a, s.d, p) - p).len2() < r2 {
                hit = true;
                return false;
            }
            true
        });
        hit
    }

    /// Smallest distance from `p` to any segment, looking only within `r` (returns
    /// `f64::INFINITY` when nothing is within `r`).
    pub fn nearest_within(&self, p: V2, r: f64) -> f64 {
        let mut best2 = r * r;
        let mut found = false;
        self.for_each_near(p - V2::new(r, r), p + V2::new(r, r), |s| {
            let d2 = (closest_on_seg(s.a, s.d, p) - p).len2();
            if d2 <= best2 {
                best2 = d2;
                found = true;
            }
            true
        });
        if found { best2.sqrt() } else { f64::INFINITY }
    }

    /// Call `f(v)` for every segment within distance `r` of `p`, where `v` is the vector
    /// from `p` to the segment's nearest point (possibly repeated for a segment stored
    /// in several cells).
    pub fn contacts(&self, p: V2, r: f64, mut f: impl FnMut(V2)) {
        let r2 = r * r;
        self.for_each_near(p - V2::new(r, r), p + V2::new(r, r), |s| {
            let v = closest_on_seg(s.a, s.d, p) - p;
            if v.len2() <= r2 {
                f(v);
            }
            true
        });
    }

    /// Fraction `t ∈ [0, 1]` of the move `m` a circle of radius `r` centred at `p` can
    /// make before touching any segment (1 when the whole move is free). The circle is
    /// assumed to start clear (`distance ≥ r`); if it already touches a segment and the
    /// move goes further in, the result is 0.
    pub fn sweep_circle(&self, p: V2, m: V2, r: f64) -> f64 {
        self.sweep_circle_checked(p, m, r).0
    }

    /// [`SegGrid::sweep_circle`], and also whether the end point `p + m` is clear
    /// (no segment strictly closer than `r`), in one pass.
    pub fn sweep_circle_checked(&self, p: V2, m: V2, r: f64) -> (f64, bool) {
        let q = p + m;
        let min = V2::new(p.x.min(q.x) - r, p.y.min(q.y) - r);
        let max = V2::new(p.x.max(q.x) + r, p.y.max(q.y) + r);
        let r2 = r * r;
        let mut best = 1.0f64;
        let mut end_clear = true;
        self.for_each_near(min, max, |s| {
            let t = sweep_seg(p, m, r, s.a, s.d);
            if t < best {
                best = t;
            }
            if end_clear && (closest_on_seg(s.a, s.d, q) - q).len2() < r2 {
                end_clear = false;
            }
            true
        });
        (best, end_clear)
    }
}

/// The cell index of grid coordinate `f` along an axis of `n` cells whose last index is
/// `last = n − 1` (as a float): `floor(f)` clamped to `0..n`, negatives and NaN to 0 —
/// truncation is floor for the positive values converted. Only values below `last` are
/// converted (to `u32`, exact there: the grid has at most ~1M cells).
#[inline]
fn cell_index(f: f64, last: f64, n: usize) -> usize {
    if f > 0.0 {
        if f < last { f as u32 as usize } else { n - 1 }
    } else {
        0
    }
}

/// Component-wise inverse of a direction (`1/0 = ∞`), for [`SegGrid::raycast_inv`].
pub fn inverse_dir(u: V2) -> V2 {
    let inv = |c: f64| if c != 0.0 { 1.0 / c } else { f64::INFINITY };
    V2::new(inv(u.x), inv(u.y))
}

/// Ray `p + t·u` against segment `a + s·d`, `s ∈ [0, 1]`: the `t ≥ 0` of the crossing
/// if it is closer than `best` (one division, only for a closer hit).
#[inline]
fn ray_seg_closer(p: V2, u: V2, a: V2, d: V2, best: f64) -> Option<f64> {
    let denom = u.cross(d);
    let ap = a - p;
    let tn = ap.cross(d);
    let sn = ap.cross(u);
    // t = tn / denom, s = sn / denom; test the signs instead of dividing
    let ok = if denom > 0.0 {
        tn >= 0.0 && sn >= 0.0 && sn <= denom && tn < best * denom
    } else if denom < 0.0 {
        tn <= 0.0 && sn <= 0.0 && sn >= denom && tn > best * denom
    } else {
        false // parallel (a grazing collinear ray is stopped by the neighbours)
    };
    if ok { Some(tn / denom) } else { None }
}

/// Whether segment `a + s·d` touches the box (used only to bucket segments).
fn seg_touches_box(a: V2, d: V2, min: V2, max: V2) -> bool {
    // Liang–Barsky clip of the segment against a slightly enlarged box.
    let eps = 1e-9 * (1.0 + max.x.abs() + max.y.abs());
    let (min, max) = (min - V2::new(eps, eps), max + V2::new(eps, eps));
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (pd, q) in [
        (-d.x, a.x - min.x),
        (d.x, max.x - a.x),
        (-d.y, a.y - min.y),
        (d.y, max.y - a.y),
    ] {
        if pd == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / pd;
            if pd < 0.0 {
                if r > t1 {
                    return false;
                }
                if r > t0 {
                    t0 = r;
                }
            } else {
                if r < t0 {
                    return false;
                }
                if r < t1 {
                    t1 = r;
                }
            }
        }
    }
    t0 <= t1
}

/// First `t ∈ [0, 1]` at which the circle (centre `p + t·m`, radius `r`) touches the
/// segment `a + s·d`; 1 when it does not within the move.
#[inline]
fn sweep_seg(p: V2, m: V2, r: f64, a: V2, d: V2) -> f64 {
    let mut best = 1.0f64;
    let l2 = d.len2();
    // against the segment's interior (its line offset by r, on p's side)
    if l2 > 0.0 {
        let inv_l = 1.0 / l2.sqrt();
        let mut n = V2::new(-d.y * inv_l, d.x * inv_l);
        let mut sd = (p - a).dot(n);
        if sd < 0.0 {
            n = -n;
            sd = -sd;
        }
        let vn = m.dot(n);
        if vn < 0.0 {
            let t = ((sd - r) / -vn).max(0.0);
            if t < best {
                let c = p + m * t;
                let s = (c - a).dot(d) / l2;
                if (0.0..=1.0).contains(&s) {
                    best = t;
                }
            }
        }
    }
    // against the two end points (circle of radius r around each)
    for e in [a, a + d] {
        let w = p - e;
        let aa = m.len2();
        if aa == 0.0 {
            continue;
        }
        let b = w.dot(m);
        let c = w.len2() - r * r;
        if b >= 0.0 {
            continue; // moving away from (or tangent to) this end point
        }
        if c <= 0.0 {
            best = 0.0; // already touching and moving in
            continue;
        }
        let disc = b * b - aa * c;
        if disc < 0.0 {
            continue;
        }
        let t = (-b - disc.sqrt()) / aa;
        if (0.0..best).contains(&t) {
            best = t;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_deg_exact_at_multiples_of_45() {
        assert_eq!(unit_deg(90.0), V2::new(0.0, 1.0));
        assert_eq!(unit_deg(-90.0), V2::new(0.0, -1.0));
        assert_eq!(unit_deg(540.0), V2::new(-1.0, 0.0));
        let u = unit_deg(30.0);
        assert!((u.x - 3f64.sqrt() / 2.0).abs() < 1e-12);
    }

    #[test]
    fn sweep_stops_at_line_contact() {
        // wall x = 10, circle r = 2 at x = 5 moving +x by 4: touches when centre x = 8
        let d = V2::new(0.0, 20.0);
        let t = sweep_seg(
            V2::new(5.0, 0.0),
            V2::new(4.0, 0.0),
            2.0,
            V2::new(10.0, -10.0),
            d,
        );
        assert!((t - 0.75).abs() < 1e-12, "t = {t}");
    }

    #[test]
    fn sweep_hits_endpoint() {
        // segment end at (10, 0) pointing away (+x); circle r=1 at origin moving +x 20
        let t = sweep_seg(
            V2::new(0.0, 0.0),
            V2::new(20.0, 0.0),
            1.0,
            V2::new(10.0, 0.0),
            V2::new(5.0, 0.0),
        );
        assert!((t - 9.0 / 20.0).abs() < 1e-12, "t = {t}");
    }

    #[test]
    fn grid_raycast_agrees_with_brute_force() {
        let segs: Vec<Seg> = (0..40)
            .map(|i| {
                let f = i as f64;
                Seg::new(
                    V2::new((f * 37.0) % 97.0, (f * 53.0) % 89.0),
                    V2::new((f * 71.0) % 97.0, (f * 29.0) % 89.0),
                )
            })
            .collect();
        let g = SegGrid::build(
            &segs,
            Aabb {
                min: V2::new(0.0, 0.0),
                max: V2::new(100.0, 100.0),
            },
            7.0,
        );
        for k in 0..720 {
            let u = unit_deg(k as f64 * 0.5 + 0.123);
            let p = V2::new(13.0 + (k % 7) as f64 * 10.0, 11.0 + (k % 5) as f64 * 15.0);
            let a = g.raycast(p, u, 200.0);
            let b = g.raycast_brute(p, u, 200.0);
            assert_eq!(a.to_bits(), b.to_bits(), "ray {k} from {p:?} dir {u:?}");
        }
    }

    #[test]
    fn grid_self_intersection_agrees_with_brute_force() {
        // pseudo-random polygons: most cross themselves somewhere, some do not
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut crossing = 0;
        for case in 0..200 {
            let n = 65 + case % 300;
            let pts: Vec<V2> = if case % 2 == 0 {
                // a star-shaped (simple) polygon, jittered radius; a few get a spike
                (0..n)
                    .map(|k| {
                        let a = k as f64 / n as f64 * std::f64::consts::TAU;
                        let r =
                            50.0 + 10.0 * rnd() + if case % 6 == 0 && k == 7 { -90.0 } else { 0.0 };
                        V2::new(100.0 + r * a.cos(), 100.0 + r * a.sin())
                    })
                    .collect()
            } else {
                (0..n)
                    .map(|_| V2::new(200.0 * rnd(), 200.0 * rnd()))
                    .collect()
            };
            let want = polygon_self_intersection_brute(&pts);
            crossing += usize::from(want.is_some());
            assert_eq!(polygon_self_intersection(&pts), want, "case {case}");
        }
        assert!(crossing > 50 && crossing < 200, "{crossing} of 200 cross");
    }

    #[test]
    fn polygon_helpers() {
        let sq = [
            V2::new(0.0, 0.0),
            V2::new(2.0, 0.0),
            V2::new(2.0, 2.0),
            V2::new(0.0, 2.0),
        ];
        assert!(point_in_polygon(V2::new(1.0, 1.0), &sq));
        assert!(!point_in_polygon(V2::new(3.0, 1.0), &sq));
        assert_eq!(polygon_area(&sq), 4.0);
        assert_eq!(polygon_self_intersection(&sq), None);
        let bow = [
            V2::new(0.0, 0.0),
            V2::new(2.0, 2.0),
            V2::new(2.0, 0.0),
            V2::new(0.0, 2.0),
        ];
        assert!(polygon_self_intersection(&bow).is_some());
    }
}
