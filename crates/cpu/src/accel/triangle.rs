//! Watertight ray/triangle intersection.
//!
//! Implements Woop, Benthin & Wald, "Watertight Ray/Triangle Intersection",
//! JCGT 2(1), 2013. The ray is made the +z axis of a sheared coordinate
//! system (permute so the dominant direction axis is z, then shear x/y), so
//! the 2D edge functions of a triangle depend only on its *vertices* and the
//! ray. Two triangles sharing an edge therefore evaluate bit-identical (just
//! negated) edge functions for it, and a ray can never fall between them. An
//! edge function that comes out exactly 0 in `f32` is recomputed in `f64`,
//! where the product of two `f32` values is exact, so its sign is the true
//! sign; the same fallback also rescues `f32` overflow (coordinates past
//! ~1e12 relative to the ray origin) and underflow (tiny scenes).
//!
//! Triangles are stored as their three vertices, verbatim: precomputing
//! edges (`v1 - v0`) would round differently in neighbouring triangles and
//! break watertightness.

/// Triangle vertices exactly as given (see module docs for why not edges).
pub(crate) type TriVerts = [[f32; 3]; 3];

/// Coordinate axis. An enum (rather than `usize`) so indexing a `[f32; 3]`
/// with it needs no bounds check: the compiler knows the value is < 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum Axis {
    X = 0,
    Y = 1,
    Z = 2,
}

impl Axis {
    #[inline(always)]
    fn next(self) -> Self {
        match self {
            Axis::X => Axis::Y,
            Axis::Y => Axis::Z,
            Axis::Z => Axis::X,
        }
    }
}

/// Per-ray constants of the sheared ray space.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RaySpace {
    /// The origin along `kx, ky, kz` (`org[kx], org[ky], org[kz]`), as the test reads it.
    pub o: [f32; 3],
    pub kx: Axis,
    pub ky: Axis,
    pub kz: Axis,
    /// Shear `dir[kx] / dir[kz]`, `dir[ky] / dir[kz]`, and `1 / dir[kz]`.
    pub sx: f32,
    pub sy: f32,
    pub sz: f32,
}

impl RaySpace {
    /// `None` for a zero or non-finite direction or a non-finite origin:
    /// such a ray can hit nothing meaningfully, and rejecting it here keeps
    /// NaN out of every later computation.
    #[cfg(test)]
    pub fn new(org: [f32; 3], dir: [f32; 3]) -> Option<Self> {
        let d = glam::Vec3A::from_array(dir);
        Self::with_inv(glam::Vec3A::from_array(org), d, glam::Vec3A::ONE / d)
    }

    /// [`RaySpace::new`] given `inv = 1 / dir` (lane-wise, as the box test also needs it).
    #[inline(always)]
    pub fn with_inv(org: glam::Vec3A, dir: glam::Vec3A, inv: glam::Vec3A) -> Option<Self> {
        if !(org.is_finite() && dir.is_finite()) {
            return None;
        }
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            Axis::X
        } else if a.y >= a.z {
            Axis::Y
        } else {
            Axis::Z
        };
        let dz = dir[kz as usize];
        if dz == 0.0 {
            return None;
        }
        let mut kx = kz.next();
        let mut ky = kx.next();
        // Keep the winding of the projected triangle (paper, Fig. 6). Not
        // needed without backface culling, but free and keeps `u, v, w`
        // signs meaningful.
        if dz < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        // One vector division for both shears: the same IEEE quotients as two scalar ones.
        let s = dir / glam::Vec3A::splat(dz);
        let o = [org[kx as usize], org[ky as usize], org[kz as usize]];
        Some(Self { o, kx, ky, kz, sx: s[kx as usize], sy: s[ky as usize], sz: inv[kz as usize] })
    }
}

/// A triangle hit: ray parameter and the barycentric weights of `v1`, `v2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Hit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
}

/// Closest-point test of one triangle; hit only for `t_min < t < t_max`.
///
/// Edges and vertices count as inside (the test is inclusive), which is what
/// makes a shared edge belong to both triangles rather than to neither.
/// Degenerate triangles (zero projected area) have `det == 0` or edge
/// functions of mixed sign and are never hit.
#[inline(always)]
pub(crate) fn intersect(rs: &RaySpace, tri: &TriVerts, t_min: f32, t_max: f32) -> Option<Hit> {
    let (kx, ky, kz) = (rs.kx as usize, rs.ky as usize, rs.kz as usize);
    let [ox, oy, oz] = rs.o;
    let [a, b, c] = tri;

    // Vertices relative to the origin, then sheared. Each vertex goes
    // through exactly the same operations in every triangle that uses it.
    let az = a[kz] - oz;
    let bz = b[kz] - oz;
    let cz = c[kz] - oz;
    let ax = (a[kx] - ox) - rs.sx * az;
    let ay = (a[ky] - oy) - rs.sy * az;
    let bx = (b[kx] - ox) - rs.sx * bz;
    let by = (b[ky] - oy) - rs.sy * bz;
    let cx = (c[kx] - ox) - rs.sx * cz;
    let cy = (c[ky] - oy) - rs.sy * cz;

    // Scaled barycentrics (2D edge functions). `u` is the weight of `a`.
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;

    // Rounding is monotonic, so a *nonzero finite* f32 edge function has the
    // exact sign; mixed signs are therefore a certain miss even before the
    // f64 fallback (a NaN compares false and never causes a rejection).
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    // Any exact zero (ray through an edge/vertex in f32, or underflow) or
    // any overflow (det is non-finite iff some edge function is) goes to
    // f64, where the sign is exact.
    if u == 0.0 || v == 0.0 || w == 0.0 || !det.is_finite() {
        return intersect_f64([ax, ay, bx, by, cx, cy], [az, bz, cz], rs.sz, t_min, t_max);
    }
    // det != 0 here: u, v, w are nonzero with one sign.
    let inv_det = 1.0 / det;
    let t = (u * az + v * bz + w * cz) * rs.sz * inv_det;
    if t > t_min && t < t_max {
        Some(Hit { t, u: v * inv_det, v: w * inv_det })
    } else if t.is_finite() {
        None
    } else {
        // Depth overflowed in f32 (huge coordinates): redo it in f64.
        intersect_f64([ax, ay, bx, by, cx, cy], [az, bz, cz], rs.sz, t_min, t_max)
    }
}

/// The paper's double-precision fallback, taken all the way through depth so
/// that underflowed or overflowed `f32` values never reach the result.
#[cold]
#[inline(never)]
fn intersect_f64(xy: [f32; 6], z: [f32; 3], sz: f32, t_min: f32, t_max: f32) -> Option<Hit> {
    let [ax, ay, bx, by, cx, cy] = xy.map(f64::from);
    let [az, bz, cz] = z.map(f64::from);
    // Products of two f32 are exact in f64; one rounding on the difference
    // keeps the sign exact, so these agree in sign with any neighbour that
    // computed the same edge in f32.
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let inv_det = 1.0 / det;
    let t = ((u * az + v * bz + w * cz) * f64::from(sz) * inv_det) as f32;
    if t > t_min && t < t_max {
        Some(Hit { t, u: (v * inv_det) as f32, v: (w * inv_det) as f32 })
    } else {
        None
    }
}

/// True for triangles that can never be hit and are left out of the BVH:
/// a non-finite coordinate, or zero area. Area is tested with an `f64`
/// cross product: the edge differences of `f32` inputs are (for sane
/// exponent ranges) exact in `f64`, and equal exact products round equally,
/// so exactly collinear or repeated vertices give exactly 0.
pub(crate) fn is_degenerate(tri: &TriVerts) -> bool {
    if !tri.iter().flatten().all(|c| c.is_finite()) {
        return true;
    }
    let [a, b, c] = tri.map(|p| p.map(f64::from));
    let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
    n == [0.0; 3]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rs(o: [f32; 3], d: [f32; 3]) -> RaySpace {
        RaySpace::new(o, d).expect("valid ray")
    }

    const UNIT: TriVerts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    #[test]
    fn hit_inside_reports_t_and_barycentrics_within_1e_6() {
        let h = intersect(&rs([0.25, 0.5, 2.0], [0.0, 0.0, -1.0]), &UNIT, 0.0, f32::INFINITY).expect("hit");
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!((h.u - 0.25).abs() < 1e-6, "u = weight of v1 = x");
        assert!((h.v - 0.5).abs() < 1e-6, "v = weight of v2 = y");
    }

    #[test]
    fn both_windings_hit_and_t_interval_is_open() {
        let flipped = [UNIT[0], UNIT[2], UNIT[1]];
        for tri in [UNIT, flipped] {
            for d in [[0.0, 0.0, -1.0], [0.1, -0.2, -3.0]] {
                let r = rs([0.2, 0.2, 1.0], d);
                let h = intersect(&r, &tri, 0.0, f32::INFINITY).expect("hit");
                assert!(intersect(&r, &tri, h.t, f32::INFINITY).is_none(), "t_min is exclusive");
                assert!(intersect(&r, &tri, 0.0, h.t).is_none(), "t_max is exclusive");
            }
        }
    }

    #[test]
    fn exact_edges_and_vertices_are_inside() {
        // Points exactly on the edges and at the vertices, axis-aligned ray:
        // every edge function is exactly 0 somewhere, exercising the f64 path.
        for p in [[0.5, 0.0], [0.0, 0.5], [0.5, 0.5], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]] {
            let r = rs([p[0], p[1], 1.0], [0.0, 0.0, -1.0]);
            assert!(intersect(&r, &UNIT, 0.0, f32::INFINITY).is_some(), "{p:?}");
        }
        let r = rs([0.5001, 0.5001, 1.0], [0.0, 0.0, -1.0]);
        assert!(intersect(&r, &UNIT, 0.0, f32::INFINITY).is_none());
    }

    #[test]
    fn degenerate_triangles_never_hit_and_are_detected() {
        let degenerate: [TriVerts; 5] = [
            [[1.0, 2.0, 3.0]; 3],
            [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [2.0, 2.0, 2.0]],
            [[0.0, f32::NAN, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        ];
        for tri in &degenerate {
            assert!(is_degenerate(tri), "{tri:?}");
        }
        assert!(!is_degenerate(&UNIT));
        // Rays straight through the degenerate point / repeated vertex, from
        // many angles. (Collinear-but-distinct vertices can round to a sliver
        // once projected; they are excluded by `is_degenerate` at build time,
        // which the BVH tests check.)
        let mut s = 0x1234_5678_u32;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32 - 0.5
        };
        for tri in &degenerate[..2] {
            for _ in 0..2000 {
                let target = tri[0];
                let d = [rnd(), rnd(), rnd()];
                let o = [target[0] - d[0], target[1] - d[1], target[2] - d[2]];
                if let Some(r) = RaySpace::new(o, d) {
                    assert!(intersect(&r, tri, f32::MIN, f32::MAX).is_none());
                }
            }
        }
    }

    #[test]
    fn invalid_rays_are_rejected() {
        assert!(RaySpace::new([0.0; 3], [0.0; 3]).is_none());
        assert!(RaySpace::new([f32::NAN, 0.0, 0.0], [0.0, 0.0, 1.0]).is_none());
        assert!(RaySpace::new([0.0; 3], [f32::INFINITY, 0.0, 0.0]).is_none());
    }

    #[test]
    fn huge_and_tiny_coordinates_hit_within_1e_5_relative() {
        // Power-of-two scales keep the geometry exact; 2^100 overflows and
        // 2^-100 underflows the f32 edge-function products.
        for e in [-100, -40, 0, 40, 100] {
            let s = 2f32.powi(e);
            let tri = UNIT.map(|p| p.map(|c| c * s));
            let r = rs([0.25 * s, 0.25 * s, s], [0.0, 0.1 * s, -s]);
            let h = intersect(&r, &tri, 0.0, f32::INFINITY).unwrap_or_else(|| panic!("2^{e}"));
            assert!((h.t - 1.0).abs() < 1e-5, "2^{e}: t = {}", h.t);
            assert!((h.u - 0.25).abs() < 1e-5 && (h.v - 0.35).abs() < 1e-5);
        }
    }
}
