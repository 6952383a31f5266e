//! Pre-splitting of badly boxed triangles before the BVH build, after Karras & Aila 2013
//! ("Fast Parallel Construction of High-Quality Bounding Volume Hierarchies", section 5):
//! a long or diagonal triangle (Sponza's floor, walls and columns) has a box far larger than
//! itself, which every ray passing near it must enter. Such triangles are cut along the
//! planes of a global power-of-two grid over the scene (the planes the SAH build is most
//! likely to split at: first the scene's mid-planes, then the quarter planes, ...) into
//! pieces with tight boxes; each piece becomes its own build reference to the same triangle.
//! The traversal then tests the triangle in every leaf that holds one of its pieces, with the
//! same watertight test on the same vertices, so the hits are the triangle's own.
//!
//! Which triangles: those whose box's half area exceeds the triangle's ideal (the sum of its
//! projected areas, what infinitely many cuts would leave) by more than [`EXCESS`] times the
//! median triangle box's. Karras & Aila cut every triangle by priority; on meshes of evenly
//! sized triangles (the bunny, the 1M-triangle sphere) that only added references and cost
//! 5-9 % of their ray speed, while the triangles of Sponza that matter are far above the
//! median (measured on Sponza, the BVH alone: at 4 medians its primary rays gained 7 % but
//! its shadow rays lost 6 %; at 32, +6 % and -1 %). Those share at most [`BUDGET`] extra
//! references per triangle of the mesh (0.1: Sponza's primary rays gained as much as with
//! 0.3, for a third of the extra build time and memory), in proportion to Karras & Aila's
//! priority
//! `(2^-level * (A_box - A_ideal))^(1/3)`, `level` the coarsest grid level whose plane
//! crosses the box.
//!
//! Boxes are conservative: cuts are computed in f64 and rounded outwards to f32 (f64's own
//! rounding, 1e-16 relative, is far inside the traversal's box padding), on the cut axis a
//! piece ends exactly at the plane (an f32), and every piece box is clamped to the
//! triangle's own box. So the pieces' boxes together cover the triangle. Where a ray meets a
//! triangle in several of its leaves, the closest hit is still one answer: ties go to the
//! lower prim id, not to a leaf position ([`super::bvh`]).

use rayon::prelude::*;

/// Extra references allowed, as a fraction of the triangle count.
pub(super) const BUDGET: f64 = 0.1;

/// A triangle is cut where its box's excess half area is above this many median box areas.
pub(super) const EXCESS: f64 = 32.0;

/// Finest grid level searched for a plane (2^-24 of the scene: below f32's resolution).
const MAX_LEVEL: u32 = 24;

/// Most pieces one triangle is cut into.
const MAX_PIECES: u32 = 64;

/// A piece's box: `(lo, hi)`.
pub(super) type PieceBox = ([f32; 3], [f32; 3]);

/// The global grid: a cube of side `ext` at `origin` (the scene's box, widened to a cube).
#[derive(Clone, Copy)]
pub(super) struct Grid {
    origin: [f64; 3],
    ext: f64,
}

impl Grid {
    pub(super) fn new(lo: [f32; 3], hi: [f32; 3]) -> Grid {
        let ext = (0..3).map(|a| f64::from(hi[a]) - f64::from(lo[a])).fold(0.0, f64::max);
        Grid { origin: lo.map(f64::from), ext }
    }

    /// The coarsest grid plane strictly inside the box `(lo, hi)` on any axis: `(axis, plane,
    /// level)`; of equally coarse planes, the one on the box's longest axis.
    fn plane(&self, lo: [f32; 3], hi: [f32; 3]) -> Option<(usize, f32, u32)> {
        if !(self.ext > 0.0 && self.ext.is_finite()) {
            return None;
        }
        let mut best: Option<(usize, f32, u32)> = None;
        for a in 0..3 {
            let (l, h) = (f64::from(lo[a]), f64::from(hi[a]));
            if !(h > l) {
                continue;
            }
            let (ul, uh) = ((l - self.origin[a]) / self.ext, (h - self.origin[a]) / self.ext);
            for level in 1..=MAX_LEVEL {
                if best.is_some_and(|b| level > b.2) {
                    break;
                }
                let cells = f64::from(1u32 << level);
                let k = (ul * cells).floor() + 1.0;
                if k / cells >= uh {
                    continue;
                }
                let c = (self.origin[a] + k / cells * self.ext) as f32;
                if !(c > lo[a] && c < hi[a]) {
                    continue;
                }
                let longer = |b: &(usize, f32, u32)| hi[a] - lo[a] > hi[b.0] - lo[b.0];
                if best.is_none_or(|b| level < b.2 || longer(&b)) {
                    best = Some((a, c, level));
                }
                break;
            }
        }
        best
    }
}

fn half_area(lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let e: [f64; 3] = std::array::from_fn(|a| (hi[a] - lo[a]).max(0.0));
    e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
}

fn bounds(poly: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    poly.iter().fold(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]), |(lo, hi), p| {
        (std::array::from_fn(|a| lo[a].min(p[a])), std::array::from_fn(|a| hi[a].max(p[a])))
    })
}

/// The split priority of the triangle `t` (box `lo, hi`): 0 where no grid plane crosses it.
/// The triangle `t`'s box half area and its excess over the ideal.
fn excess(t: &[[f32; 3]; 3], (lo, hi): PieceBox) -> (f64, f64) {
    let [a, b, c] = t.map(|p| p.map(f64::from));
    let e1: [f64; 3] = std::array::from_fn(|i| b[i] - a[i]);
    let e2: [f64; 3] = std::array::from_fn(|i| c[i] - a[i]);
    let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
    // Half the L1 norm of the cross product: the sum of the three projected areas.
    let ideal = 0.5 * (n[0].abs() + n[1].abs() + n[2].abs());
    let area = half_area(lo.map(f64::from), hi.map(f64::from));
    (area, area - ideal)
}

/// The cuts each of the `n` triangles gets (`bx(i)`: triangle `i`'s box, `tri(i)`: its
/// vertices): 0 for all but the badly boxed ones (see the module notes), which share
/// `BUDGET * n` cuts by priority. The median box area is taken over every `n / 4096`-th
/// triangle (exact for smaller meshes), and a triangle whose box alone is below the limit is
/// passed over without its excess: a 1M-triangle mesh costs milliseconds. Deterministic: it
/// does not depend on the thread count.
pub(super) fn plan(
    grid: &Grid,
    n: usize,
    bx: impl Fn(usize) -> PieceBox + Sync,
    tri: impl Fn(usize) -> [[f32; 3]; 3] + Sync,
) -> Vec<u32> {
    let mut splits = vec![0u32; n];
    if n == 0 {
        return splits;
    }
    let area = |i: usize| {
        let (lo, hi) = bx(i);
        half_area(lo.map(f64::from), hi.map(f64::from))
    };
    let stride = (n / 4096).max(1);
    let mut sample: Vec<f64> = (0..n).step_by(stride).map(area).collect();
    let mid = sample.len() / 2;
    let median = *sample.select_nth_unstable_by(mid, f64::total_cmp).1;
    let limit = EXCESS * median;
    let (eligible, prio): (Vec<usize>, Vec<f64>) = (0..n)
        .into_par_iter()
        .filter_map(|i| {
            // The excess is below the box's own area.
            if !(area(i) > limit) {
                return None;
            }
            let (lo, hi) = bx(i);
            let e = excess(&tri(i), (lo, hi)).1;
            if !(e > limit) {
                return None;
            }
            let Some((_, _, level)) = grid.plane(lo, hi) else { return Some((i, 0.0)) };
            Some((i, (e / (grid.ext * grid.ext) * (-f64::from(level)).exp2()).cbrt()))
        })
        .unzip();
    for (&i, s) in eligible.iter().zip(allot(&prio, (BUDGET * n as f64).floor() as u64)) {
        splits[i] = s;
    }
    splits
}

/// The cuts each priority `p` gets: `floor(beta * p)` (at most `MAX_PIECES - 1`), `beta` the
/// largest (by bisection) whose total stays within `budget`.
fn allot(prio: &[f64], budget: u64) -> Vec<u32> {
    // `floor(beta * p)` capped: the product is never negative nor NaN (`beta > 0`, `p >= 0`
    // finite), so the truncating conversion of the capped product is that floor (without a
    // libm call per priority, which `floor` is without SSE4.1).
    let cuts = |beta: f64, p: f64| (beta * p).min(f64::from(MAX_PIECES - 1)) as u32;
    // Integer totals: exact whatever the order of the parallel sum. Some 60 totals are taken,
    // most over a few thousand priorities: split for threads only in large pieces.
    let count = |beta: f64| prio.par_iter().with_min_len(1 << 14).map(|&p| u64::from(cuts(beta, p))).sum::<u64>();
    let total: f64 = prio.iter().sum();
    if !(total > 0.0) || budget == 0 {
        return vec![0; prio.len()];
    }
    // beta = budget / total spends at most the budget (floor); grow it while that holds.
    let mut lo = budget as f64 / total;
    let mut hi = lo;
    while count(hi) <= budget && count(hi) < (prio.len() as u64) * u64::from(MAX_PIECES - 1) {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if count(mid) <= budget {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    prio.par_iter().map(|&p| cuts(lo, p)).collect()
}

/// Rounds an f64 box outwards to f32 and clamps it to `clamp`.
fn to_f32(lo: [f64; 3], hi: [f64; 3], clamp: &PieceBox) -> PieceBox {
    let down = |x: f64| {
        let f = x as f32;
        if f64::from(f) > x {
            f.next_down()
        } else {
            f
        }
    };
    let up = |x: f64| {
        let f = x as f32;
        if f64::from(f) < x {
            f.next_up()
        } else {
            f
        }
    };
    (std::array::from_fn(|a| down(lo[a]).max(clamp.0[a])), std::array::from_fn(|a| up(hi[a]).min(clamp.1[a])))
}

/// Cuts the triangle `t` (box `tbox`) with `splits` cuts into at most `splits + 1` pieces;
/// appends their boxes to `out`.
pub(super) fn cut(grid: &Grid, t: &[[f32; 3]; 3], tbox: PieceBox, splits: u32, out: &mut Vec<PieceBox>) {
    let poly: Vec<[f64; 3]> = t.iter().map(|p| p.map(f64::from)).collect();
    cut_poly(grid, &poly, tbox, splits, out);
}

fn cut_poly(grid: &Grid, poly: &[[f64; 3]], bx: PieceBox, splits: u32, out: &mut Vec<PieceBox>) {
    let Some((axis, c, _)) = (splits > 0).then(|| grid.plane(bx.0, bx.1)).flatten() else {
        out.push(bx);
        return;
    };
    let mut halves = [Vec::with_capacity(poly.len() + 1), Vec::with_capacity(poly.len() + 1)];
    sides_of(poly, axis, c, |side, p| halves[side].push(p));
    let mut sides = Vec::with_capacity(2);
    for (side, poly) in halves.into_iter().enumerate() {
        if poly.is_empty() {
            continue;
        }
        let (lo, hi) = bounds(&poly);
        let b = side_box(lo, hi, &bx, axis, c, side);
        sides.push((poly, b, half_area(b.0.map(f64::from), b.1.map(f64::from))));
    }
    if sides.len() < 2 {
        out.push(bx);
        return;
    }
    let rest = splits - 1;
    let total = sides[0].2 + sides[1].2;
    let l = if total > 0.0 { ((f64::from(rest) * sides[0].2 / total).round() as u32).min(rest) } else { rest / 2 };
    cut_poly(grid, &sides[0].0, sides[0].1, l, out);
    cut_poly(grid, &sides[1].0, sides[1].1, rest - l, out);
}

/// The boxes of the two sides of the plane `x[axis] = c` of the part of the triangle `t` in
/// the box `bx` (a reference to `t`, whose box holds that part): each side's box is the box of
/// `t`'s own points on that side (its vertices there and its edges' crossings of the plane, in
/// f64, rounded outwards) clamped to `bx` and, on `axis`, ending at the plane; `None` for a
/// side the triangle does not reach within `bx`. Together they cover what `bx` covers of `t`:
/// a point of `t` in `bx` on one side is a point of `t` on that side, so in that side's box.
/// The spatial splits of the build ([`super::bvh`]) cut references with it.
pub(super) fn split_at_plane(t: &[[f64; 3]; 3], bx: &PieceBox, axis: usize, c: f32) -> [Option<PieceBox>; 2] {
    let mut side = [([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]); 2];
    sides_of(t, axis, c, |k, p| {
        let b = &mut side[k];
        for (a, &x) in p.iter().enumerate() {
            b.0[a] = b.0[a].min(x);
            b.1[a] = b.1[a].max(x);
        }
    });
    std::array::from_fn(|k| {
        let (lo, hi) = side[k];
        if lo[0] > hi[0] {
            return None;
        }
        let b = side_box(lo, hi, bx, axis, c, k);
        (0..3).all(|a| b.0[a] <= b.1[a]).then_some(b)
    })
}

/// The points of the polygon `poly` on each side of the plane `x[axis] = c`, in its order:
/// `f(0, p)` for its vertices at or below the plane, `f(1, p)` for those at or above, and both
/// for its edges' crossings of the plane (computed in f64, exactly on the plane on `axis`).
fn sides_of(poly: &[[f64; 3]], axis: usize, c: f32, mut f: impl FnMut(usize, [f64; 3])) {
    let cf = f64::from(c);
    for (i, p) in poly.iter().enumerate() {
        let q = &poly[(i + 1) % poly.len()];
        if p[axis] <= cf {
            f(0, *p);
        }
        if p[axis] >= cf {
            f(1, *p);
        }
        if (p[axis] < cf && q[axis] > cf) || (p[axis] > cf && q[axis] < cf) {
            let s = (cf - p[axis]) / (q[axis] - p[axis]);
            let mut x: [f64; 3] = std::array::from_fn(|a| p[a] + (q[a] - p[a]) * s);
            x[axis] = cf;
            f(0, x);
            f(1, x);
        }
    }
}

/// The box `lo, hi` of one side's points (`side` 0: below the plane `x[axis] = c`, 1: above)
/// rounded outwards to f32 and clamped to `bx`; on the cut axis it ends exactly at the plane.
fn side_box(lo: [f64; 3], hi: [f64; 3], bx: &PieceBox, axis: usize, c: f32, side: usize) -> PieceBox {
    let mut b = to_f32(lo, hi, bx);
    if side == 0 {
        b.1[axis] = b.1[axis].min(c);
    } else {
        b.0[axis] = b.0[axis].max(c);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_plane_is_the_coarsest_plane_inside_the_box() {
        let g = Grid::new([0.0; 3], [8.0, 4.0, 2.0]);
        // The scene's mid-plane x = 4 first, on the longest axis of equally coarse planes.
        assert_eq!(g.plane([3.0, 1.0, 0.5], [5.0, 1.5, 0.7]), Some((0, 4.0, 1)));
        // y = 2 and z = 2 are equally coarse (level 2): the longer extent (z) wins.
        assert_eq!(g.plane([0.1, 1.5, 1.0], [0.2, 2.5, 3.0]), Some((2, 2.0, 2)));
        // The 1/16 plane inside (0.4, 0.6) on x (0.5 = 8/16); nothing inside a flat extent, and a
        // plane on the box face does not count.
        assert_eq!(g.plane([0.4, 1.0, 1.0], [0.6, 1.0, 1.0]), Some((0, 0.5, 4)));
        assert_eq!(g.plane([4.0, 1.0, 1.0], [4.0, 1.0, 1.0]), None);
        assert_eq!(g.plane([2.0, 0.0, 0.0], [4.0, 0.0, 0.0]), Some((0, 3.0, 3)));
    }

    /// SplitMix64.
    fn rng(state: &mut u64) -> f32 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }

    fn tri_box(t: &[[f32; 3]; 3]) -> PieceBox {
        (
            std::array::from_fn(|a| t[0][a].min(t[1][a]).min(t[2][a])),
            std::array::from_fn(|a| t[0][a].max(t[1][a]).max(t[2][a])),
        )
    }

    #[test]
    fn pieces_lie_in_the_triangle_box_and_cover_the_triangle() {
        let g = Grid::new([-10.0; 3], [10.0; 3]);
        let mut st = 5u64;
        for case in 0..300 {
            let t: [[f32; 3]; 3] = std::array::from_fn(|_| std::array::from_fn(|_| 20.0 * rng(&mut st) - 10.0));
            let tb = tri_box(&t);
            let splits = 1 + case % 20;
            let mut pieces = Vec::new();
            cut(&g, &t, tb, splits, &mut pieces);
            assert!(!pieces.is_empty() && pieces.len() <= splits as usize + 1);
            for (lo, hi) in &pieces {
                assert!((0..3).all(|a| lo[a] >= tb.0[a] && hi[a] <= tb.1[a] && lo[a] <= hi[a]), "{case}");
            }
            // Points of the triangle (its vertices, edges and inside) each lie in a piece.
            let tf = t.map(|p| p.map(f64::from));
            for i in 0..=12u32 {
                for j in 0..=12 - i {
                    let (wa, wb) = (f64::from(i) / 12.0, f64::from(j) / 12.0);
                    let p: [f64; 3] =
                        std::array::from_fn(|k| wa * tf[0][k] + wb * tf[1][k] + (1.0 - wa - wb) * tf[2][k]);
                    let inside = pieces.iter().any(|(lo, hi)| {
                        (0..3).all(|k| p[k] >= f64::from(lo[k]) - 1e-12 && p[k] <= f64::from(hi[k]) + 1e-12)
                    });
                    assert!(inside, "case {case}: {p:?} in no piece of {pieces:?}");
                }
            }
        }
    }

    #[test]
    fn split_at_plane_sides_cover_the_triangle_s_part_in_the_box() {
        let mut st = 11u64;
        let (mut both, mut one) = (0, 0);
        for case in 0..2000 {
            let t: [[f32; 3]; 3] = std::array::from_fn(|_| std::array::from_fn(|_| 20.0 * rng(&mut st) - 10.0));
            let tb = tri_box(&t);
            // A box inside the triangle's (a reference to a piece of it), a plane across it.
            let bx: PieceBox = {
                let (a, b) = (rng(&mut st), rng(&mut st));
                let lerp = |k: usize, f: f32| tb.0[k] + (tb.1[k] - tb.0[k]) * f;
                (std::array::from_fn(|k| lerp(k, 0.4 * a)), std::array::from_fn(|k| lerp(k, 1.0 - 0.4 * b)))
            };
            let axis = case % 3;
            let c = bx.0[axis] + (bx.1[axis] - bx.0[axis]) * rng(&mut st);
            let tf = t.map(|p| p.map(f64::from));
            let sides = split_at_plane(&tf, &bx, axis, c);
            for (k, s) in sides.iter().enumerate() {
                let Some((lo, hi)) = s else { continue };
                assert!((0..3).all(|a| lo[a] >= bx.0[a] && hi[a] <= bx.1[a] && lo[a] <= hi[a]), "{case}");
                assert!(if k == 0 { hi[axis] <= c } else { lo[axis] >= c }, "{case}");
            }
            match sides {
                [Some(_), Some(_)] => both += 1,
                [None, None] => {}
                _ => one += 1,
            }
            // Every point of the triangle in the box lies in the box of its side.
            for i in 0..=16u32 {
                for j in 0..=16 - i {
                    let (wa, wb) = (f64::from(i) / 16.0, f64::from(j) / 16.0);
                    let p: [f64; 3] =
                        std::array::from_fn(|k| wa * tf[0][k] + wb * tf[1][k] + (1.0 - wa - wb) * tf[2][k]);
                    let inside = |(lo, hi): &PieceBox| {
                        (0..3).all(|k| p[k] >= f64::from(lo[k]) - 1e-12 && p[k] <= f64::from(hi[k]) + 1e-12)
                    };
                    if !inside(&bx) {
                        continue;
                    }
                    for (k, s) in sides.iter().enumerate() {
                        let on_side = if k == 0 { p[axis] <= f64::from(c) } else { p[axis] >= f64::from(c) };
                        if on_side {
                            assert!(s.as_ref().is_some_and(inside), "case {case}: {p:?} not in side {k} {s:?}");
                        }
                    }
                }
            }
        }
        assert!(both > 500 && one > 50, "both {both} one {one}");
    }

    #[test]
    fn a_diagonal_sliver_s_pieces_enclose_a_fraction_of_its_box() {
        let g = Grid::new([-10.0; 3], [10.0; 3]);
        let t = [[-9.0, -9.0, -9.0], [9.0, 9.0, 9.0], [9.0, 8.5, 9.0]];
        let tb = tri_box(&t);
        let area = |(lo, hi): &PieceBox| half_area(lo.map(f64::from), hi.map(f64::from));
        let mut pieces = Vec::new();
        cut(&g, &t, tb, 15, &mut pieces);
        assert_eq!(pieces.len(), 16);
        let sum: f64 = pieces.iter().map(area).sum();
        assert!(sum < 0.2 * area(&tb), "{sum} vs {}", area(&tb));
    }

    #[test]
    fn plan_cuts_only_the_badly_boxed_within_budget_and_leaves_even_meshes_alone() {
        let g = Grid::new([0.0; 3], [100.0; 3]);
        // An even grid of small triangles: nothing to cut.
        let mut tris = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                let (x, y) = (i as f32, j as f32);
                tris.push([[x, y, 0.0], [x + 1.0, y, 0.0], [x, y + 1.0, 0.0]]);
            }
        }
        let plan_of = |tris: &Vec<[[f32; 3]; 3]>| plan(&g, tris.len(), |i| tri_box(&tris[i]), |i| tris[i]);
        assert!(plan_of(&tris).iter().all(|&s| s == 0));
        // Ten long diagonal slivers among them: only those are cut, within the budget.
        let even = tris.len();
        for k in 0..10 {
            let o = k as f32;
            tris.push([[o, 0.0, 0.0], [90.0, 90.0 - o, 50.0], [90.5, 90.0, 50.0]]);
        }
        let p = plan_of(&tris);
        assert!(p[..even].iter().all(|&s| s == 0));
        assert!(p[even..].iter().all(|&s| s > 0), "{:?}", &p[even..]);
        let total: u64 = p.iter().map(|&s| u64::from(s)).sum();
        assert!(total <= (BUDGET * tris.len() as f64) as u64, "{total}");
        assert!(p.iter().all(|&s| s < MAX_PIECES));
    }

    #[test]
    fn allot_spends_at_most_the_budget_and_nearly_all_of_it() {
        let prio: Vec<f64> = (0..1000).map(|i| f64::from(i % 17) * 0.37 + 0.01).collect();
        for budget in [0u64, 1, 10, 500, 5000] {
            let a = allot(&prio, budget);
            let total: u64 = a.iter().map(|&s| u64::from(s)).sum();
            assert!(total <= budget, "{budget}: {total}");
            assert!(total + 1000 >= budget.min(1000 * u64::from(MAX_PIECES - 1)), "{budget}: {total}");
        }
    }
}
