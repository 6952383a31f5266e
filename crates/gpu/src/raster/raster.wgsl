// The raster engine's forward pass: analytic primitives as ray-cast impostors, meshes as
// triangles, each fragment shaded as crates/cpu/src/trace.rs shades a hit (Tracer::shade).
//
// Symbol table (besides shading.wgsl's):
//   frame.origin       eye position (scene units);  forward, right, up: the camera frame
//   frame.tan_half     tan(fov/2);  width, height: the image in pixels
//   frame.near         near-plane distance; depth = near / z_view (reverse Z, infinite far)
//   dir                unit ray from the eye through the fragment's image point
//   p                  the surface point (world space);  t  the ray parameter (distance)
//   ng, ns             geometric and shading normals of the front face (before turning)
//   clip_from_world    the projection whose pixel centres are the CPU camera's (camera.rs)

@group(0) @binding(0) var<uniform> frame: GpuFrame;
@group(0) @binding(1) var<storage, read> materials: array<GpuMaterial>;
@group(0) @binding(2) var<storage, read> lights: array<GpuLight>;
@group(0) @binding(3) var<storage, read> prims: array<GpuPrimitive>;

const T_INF: f32 = 3.4e38; // f32 "+inf"; WGSL has no infinity literal

// The CPU camera's ray (CameraFrame::direction) through image point `px` (pixel units, centres
// at i + 0.5), in the same order of operations.
fn camera_dir(px: vec2<f32>) -> vec3<f32> {
    let u = (px.x / frame.width * 2.0 - 1.0) * frame.tan_half * frame.width / frame.height;
    let v = (1.0 - px.y / frame.height * 2.0) * frame.tan_half;
    return normalize(frame.forward + u * frame.right + v * frame.up);
}

// Reverse-Z depth of a world point: near / z_view (1 at the near plane, → 0 at infinity).
fn depth_of(p: vec3<f32>) -> f32 {
    return frame.near / dot(p - frame.origin, frame.forward);
}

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

// Tracer::shade without shadows, mirrors or AO: emission, global ambient, Σ light terms.
// `dir` is the unit ray from the eye; ng, ns are the front-face normals.
fn shade(p: vec3<f32>, ng_in: vec3<f32>, ns_in: vec3<f32>, material: u32, dir: vec3<f32>) -> vec3<f32> {
    let m = materials[material];
    let v = -dir;
    let front = dot(ng_in, v) > 0.0;
    var n = ns_in;
    var out = vec3<f32>(0.0);
    if front {
        out = m.emission;
    } else {
        n = -ns_in;
    }
    if any(frame.e_a != vec3<f32>(0.0)) && any(m.ambient != vec3<f32>(0.0)) {
        out += ambient_term(m, frame.convention, frame.e_a, frame.c_a, 1.0);
    }
    for (var i = 0u; i < frame.n_lights; i++) {
        let light = lights[i];
        let ls = light_sample(light, p);
        if !ls.ok {
            continue;
        }
        let lit = dot(n, ls.l) > 0.0 && ls.e > 0.0;
        var s = 0.0;
        if lit {
            s = 1.0;
        }
        let t = light_terms(m, frame.convention, n, v, ls.l, ls.e, light.color, s);
        out += t.ambient + t.diffuse + t.specular;
    }
    return out;
}

// ---- analytic primitives: spheres, planes, quads -------------------------------------------

struct ProxyOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) @interpolate(flat) prim: u32,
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

// Proxy geometry whose fragments cover every pixel the primitive can show: a sphere's bounding
// cube (drawn two-sided, so it also covers the screen with the eye inside it), a quad's own two
// triangles, and a screen-filling triangle for an infinite plane. Unused vertices collapse to a
// degenerate triangle. The fragment shader then ray-casts the exact primitive.
@vertex
fn vs_proxy(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> ProxyOut {
    let pr = prims[ii];
    var out: ProxyOut;
    out.prim = ii;
    out.pos = vec4<f32>(0.0, 0.0, 0.0, 1.0);
    if pr.kind == PRIM_SPHERE {
        let k = CUBE[vi];
        let corner = vec3<f32>(f32(k & 1u), f32((k >> 1u) & 1u), f32((k >> 2u) & 1u)) * 2.0 - 1.0;
        // 1.01: the cube's faces lie clear of the sphere's silhouette despite rounding.
        let w = pr.a + corner * (pr.b.x * 1.01);
        out.pos = frame.clip_from_world * vec4<f32>(w, 1.0);
    } else if pr.kind == PRIM_QUAD {
        if vi < 6u {
            let st = QUAD_ST[vi];
            let w = pr.a + st.x * pr.b + st.y * pr.c;
            out.pos = frame.clip_from_world * vec4<f32>(w, 1.0);
        }
    } else if vi < 3u {
        // Screen-filling triangle; depth is written by the fragment shader.
        let xy = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u)) * 2.0 - 1.0;
        out.pos = vec4<f32>(xy, 0.5, 1.0);
    }
    return out;
}

struct ShadedOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

fn shade_prim(prim: u32, px: vec2<f32>) -> ShadedOut {
    let pr = prims[prim];
    let dir = camera_dir(px);
    let h = intersect_prim(pr, frame.origin, dir, 0.0, T_INF);
    if !h.ok {
        discard;
    }
    var out: ShadedOut;
    out.color = vec4<f32>(shade(h.p, h.ng, h.ng, pr.material, dir), 1.0);
    out.depth = depth_of(h.p);
    return out;
}

@fragment
fn fs_proxy(in: ProxyOut) -> ShadedOut {
    return shade_prim(in.prim, in.pos.xy);
}

// With multisampling: reading sample_index makes the shader run once per sample, and
// `position` is then the sample's own location, so silhouettes are antialiased exactly.
@fragment
fn fs_proxy_ms(in: ProxyOut, @builtin(sample_index) si: u32) -> ShadedOut {
    return shade_prim(in.prim, in.pos.xy);
}

// ---- meshes ----------------------------------------------------------------------------------

struct MeshOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) @interpolate(perspective, centroid) p: vec3<f32>,
    @location(1) @interpolate(perspective, centroid) n: vec3<f32>,
    @location(2) @interpolate(flat) ng: vec3<f32>,
    @location(3) @interpolate(flat) material: u32,
}

@vertex
fn vs_mesh(@location(0) position: vec3<f32>, @location(1) material: u32, @location(2) normal: vec3<f32>, @location(3) ng: vec3<f32>) -> MeshOut {
    var out: MeshOut;
    out.pos = frame.clip_from_world * vec4<f32>(position, 1.0);
    out.p = position;
    out.n = normal;
    out.ng = ng;
    out.material = material;
    return out;
}

// The perspective-correct interpolation of the vertex attributes at the pixel centre uses the
// barycentrics of the camera ray's hit: the normal world.rs interpolates, turned to ng's side.
@fragment
fn fs_mesh(in: MeshOut) -> @location(0) vec4<f32> {
    let dir = camera_dir(in.pos.xy);
    var ns = in.ng;
    let len = length(in.n);
    if len > 0.0 {
        ns = in.n / len;
        if dot(ns, in.ng) < 0.0 {
            ns = -ns;
        }
    }
    return vec4<f32>(shade(in.p, in.ng, ns, in.material, dir), 1.0);
}
