// The scene's analytic primitives, shared by the forward pass (raster.wgsl) and the shadow
// pass (../shadow/shadow.wgsl): their bindings, exact ray intersections and proxy geometry.
//
// Symbol table:
//   o, d         ray origin and unit direction;  t  ray parameter (distance), in (t_min, t_max)
//   pr           a GpuPrimitive: sphere (a = centre, b.x = radius), plane (a = point, b = unit
//                normal), quad (a = corner, b = edge1, c = edge2); sign = −1 when flipped
//   p, ng        hit point and front-face geometric normal (unit, times sign)

@group(0) @binding(0) var<uniform> frame: GpuFrame;
@group(0) @binding(1) var<storage, read> materials: array<GpuMaterial>;
@group(0) @binding(2) var<storage, read> lights: array<GpuLight>;
@group(0) @binding(3) var<storage, read> prims: array<GpuPrimitive>;

const T_INF: f32 = 3.4e38; // f32 "+inf"; WGSL has no infinity literal

struct Hit {
    t: f32,
    p: vec3<f32>,
    ng: vec3<f32>,
    ok: bool,
}

// Ray–sphere in Haines et al.'s precise form (Ray Tracing Gems 2019), as world.rs.
fn intersect_sphere(c: vec3<f32>, r: f32, o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max: f32) -> f32 {
    let f = o - c;
    let b = -dot(f, d);
    let perp = f + b * d;
    let disc = r * r - dot(perp, perp);
    if disc < 0.0 {
        return -1.0;
    }
    let sq = sqrt(disc);
    var q = b - sq;
    if b >= 0.0 {
        q = b + sq;
    }
    let cc = dot(f, f) - r * r;
    var t0 = cc / q;
    var t1 = q;
    if q == 0.0 {
        t0 = 0.0;
    }
    if t0 > t1 {
        let tmp = t0;
        t0 = t1;
        t1 = tmp;
    }
    if t0 > t_min && t0 < t_max {
        return t0;
    }
    if t1 > t_min && t1 < t_max {
        return t1;
    }
    return -1.0;
}

// Closest hit of the ray with one analytic primitive, t in (t_min, t_max).
fn intersect_prim(pr: GpuPrimitive, o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max: f32) -> Hit {
    var h = Hit(-1.0, vec3<f32>(0.0), vec3<f32>(0.0), false);
    if pr.kind == PRIM_SPHERE {
        let t = intersect_sphere(pr.a, pr.b.x, o, d, t_min, t_max);
        if t > t_min {
            let p = o + d * t;
            return Hit(t, p, normalize((p - pr.a) / pr.b.x) * pr.sign, true);
        }
    } else if pr.kind == PRIM_PLANE {
        let denom = dot(d, pr.b);
        if denom != 0.0 {
            let t = dot(pr.a - o, pr.b) / denom;
            if t > t_min && t < t_max {
                return Hit(t, o + d * t, pr.b * pr.sign, true);
            }
        }
    } else {
        // Quad: corner a, edges b, c; n = (b × c)/|b × c|².
        let nc = cross(pr.b, pr.c);
        let n = nc / dot(nc, nc);
        let denom = dot(d, n);
        if denom != 0.0 {
            let t = dot(pr.a - o, n) / denom;
            if t > t_min && t < t_max {
                let p = o + d * t;
                let w = p - pr.a;
                let s = dot(cross(w, pr.c), n);
                let u = dot(cross(pr.b, w), n);
                if s >= 0.0 && s <= 1.0 && u >= 0.0 && u <= 1.0 {
                    return Hit(t, p, normalize(nc) * pr.sign, true);
                }
            }
        }
    }
    return h;
}

// Closest hit among all analytic primitives (meshes are not in this buffer).
fn intersect_prims(o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max: f32) -> Hit {
    var best = Hit(-1.0, vec3<f32>(0.0), vec3<f32>(0.0), false);
    var t_best = t_max;
    for (var i = 0u; i < frame.n_prims; i++) {
        let h = intersect_prim(prims[i], o, d, t_min, t_best);
        if h.ok {
            best = h;
            t_best = h.t;
        }
    }
    return best;
}

// Index of the primitive intersect_prims hit (the same loop; kept apart to keep Hit small).
fn closest_prim(o: vec3<f32>, d: vec3<f32>, t_min: f32, t_max: f32) -> u32 {
    var t_best = t_max;
    var k = 0xffffffffu;
    for (var i = 0u; i < frame.n_prims; i++) {
        let h = intersect_prim(prims[i], o, d, t_min, t_best);
        if h.ok {
            t_best = h.t;
            k = i;
        }
    }
    return k;
}

// The 8 corners of the unit cube [−1, 1]³ as 12 triangles (36 vertices).
const CUBE: array<u32, 36> = array<u32, 36>(
    0u, 1u, 3u, 0u, 3u, 2u, 4u, 6u, 7u, 4u, 7u, 5u,
    0u, 4u, 5u, 0u, 5u, 1u, 2u, 3u, 7u, 2u, 7u, 6u,
    0u, 2u, 6u, 0u, 6u, 4u, 1u, 5u, 7u, 1u, 7u, 3u,
);
// A quad's two triangles in (s, t).
const QUAD_ST: array<vec2<f32>, 6> = array<vec2<f32>, 6>(
    vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0),
    vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 1.0), vec2<f32>(0.0, 1.0),
);

// Proxy geometry whose fragments cover every pixel a primitive can show: a sphere's bounding
// cube (drawn two-sided, so it also covers the screen with the eye inside it), a quad's own
// two triangles, and a screen-filling triangle for an infinite plane. Unused vertices collapse
// to a degenerate triangle. The fragment shader then ray-casts the exact primitive.
fn proxy_position(pr: GpuPrimitive, vi: u32, clip_from_world: mat4x4<f32>) -> vec4<f32> {
    if pr.kind == PRIM_SPHERE {
        let k = CUBE[vi];
        let corner = vec3<f32>(f32(k & 1u), f32((k >> 1u) & 1u), f32((k >> 2u) & 1u)) * 2.0 - 1.0;
        // 1.01: the cube's faces lie clear of the sphere's silhouette despite rounding.
        let w = pr.a + corner * (pr.b.x * 1.01);
        return clip_from_world * vec4<f32>(w, 1.0);
    } else if pr.kind == PRIM_QUAD {
        if vi < 6u {
            let st = QUAD_ST[vi];
            return clip_from_world * vec4<f32>(pr.a + st.x * pr.b + st.y * pr.c, 1.0);
        }
    } else if vi < 3u {
        // Screen-filling triangle; depth is written by the fragment shader.
        let xy = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u)) * 2.0 - 1.0;
        return vec4<f32>(xy, 0.5, 1.0);
    }
    return vec4<f32>(0.0, 0.0, 0.0, 1.0);
}
