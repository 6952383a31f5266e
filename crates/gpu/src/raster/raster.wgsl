// The raster engine's forward pass: analytic primitives as ray-cast impostors, meshes as
// triangles, each fragment shaded as crates/cpu/src/trace.rs shades a hit (Tracer::shade).
// Prepended: the generated prelude, shading.wgsl, scene.wgsl, ../shadow/lookup.wgsl,
// ../ssao/lookup.wgsl.
//
// Symbol table (besides shading.wgsl's and scene.wgsl's):
//   frame.origin       eye position (scene units);  forward, right, up: the camera frame
//   frame.tan_half     tan(fov/2);  width, height: the image in pixels
//   frame.near         near-plane distance; depth = near / z_view (reverse Z, infinite far)
//   dir                unit ray from the eye (or a mirror) towards the surface
//   ng, ns             geometric and shading normals of the front face (before turning)
//   throughput         product of the mirror reflectances along the path so far

// Pipeline-overridable constants: Raster::new specialises the forward pipelines to the scene.
// Software rasterisers (lavapipe) run both sides of every branch under a lane mask, so code a
// scene cannot reach (shadow lookups without shadowed lights, mirror rays without mirrors, the
// other convention, SSAO reads without SSAO) would otherwise cost every fragment its full price.
override SHADOWS_ON: bool = true;
override SSAO_ON: bool = true;
override MIRRORS_ON: bool = true;
// The auxiliary layers (Raster::for_layers only).
override AUX_ON: bool = true;
// CONV_PHYSICAL or CONV_LECTURE; CONV_ANY (any other value) reads frame.convention.
override CONVENTION: u32 = 0xffffffffu;

fn convention() -> u32 {
    if CONVENTION == CONV_PHYSICAL || CONVENTION == CONV_LECTURE {
        return CONVENTION;
    }
    return frame.convention;
}

// Planar mirrors' reflected-camera images, one layer per mirror (raster/mirror.rs).
@group(3) @binding(0) var reflections: texture_2d_array<f32>;

fn reflected_view() -> bool {
    return (frame.flags & FLAG_REFLECTED) != 0u;
}

// The ray parameter from which a reflected camera's ray is on the camera's side of its mirror
// (frame.clip: n·p + w > 0 is kept); 0 for the camera itself; −1 where the ray never gets there.
fn clip_t_min(o: vec3<f32>, d: vec3<f32>) -> f32 {
    if !reflected_view() {
        return 0.0;
    }
    let s0 = dot(frame.clip.xyz, o) + frame.clip.w;
    let sd = dot(frame.clip.xyz, d);
    if s0 > 0.0 {
        return 0.0;
    }
    if !(sd > 0.0) {
        return -1.0;
    }
    // Just past the plane, so that the mirror itself is not hit (1e-5 relative, as World::offset).
    return -s0 / sd * (1.0 + 1e-5);
}

// A(x) of a primary hit: the SSAO target, or 1 without SSAO (and in reflected views).
fn first_ao(px: vec2<f32>) -> f32 {
    if reflected_view() {
        return 1.0;
    }
    if SSAO_ON {
        return primary_ao(px);
    }
    return 1.0;
}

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

// World::offset: a ray origin moved off the surface at p (normal ng) to the side `d` leaves
// to, by 1e-5 of the coordinate magnitude (+ 1e-2 of the scene's size).
fn offset_origin(p: vec3<f32>, ng: vec3<f32>, d: vec3<f32>) -> vec3<f32> {
    let ap = abs(p);
    let e = 1e-5 * (max(ap.x, max(ap.y, ap.z)) + 1e-2 * frame.scale);
    if dot(ng, d) >= 0.0 {
        return p + ng * e;
    }
    return p - ng * e;
}

// S_i of a light facing the surface: its shadow maps' visibility, or 1 without shadows.
fn visibility(light: GpuLight, p: vec3<f32>, ng: vec3<f32>, l: vec3<f32>) -> f32 {
    if SHADOWS_ON && light.shadows != 0u && (frame.flags & FLAG_SHADOWS) != 0u {
        return shadow_visibility(light, p, ng, l);
    }
    return 1.0;
}

// The local part of Tracer::shade: emission, global ambient (× A), Σ light terms with
// S_i from the shadow maps. `ng`, `n` are already turned to the viewer; `front` says whether
// the viewer sees the front face (emission leaves it only).
// `terms`: which of FLAG_EMISSION, FLAG_AMBIENT, FLAG_DIFFUSE, FLAG_SPECULAR are added.
fn shade_local(p: vec3<f32>, ng: vec3<f32>, n: vec3<f32>, front: bool, m: GpuMaterial, v: vec3<f32>, a: f32, terms: u32) -> vec3<f32> {
    var out = vec3<f32>(0.0);
    if front && (terms & FLAG_EMISSION) != 0u {
        out = m.emission;
    }
    let conv = convention();
    if (terms & FLAG_AMBIENT) != 0u && any(frame.e_a != vec3<f32>(0.0)) && any(m.ambient != vec3<f32>(0.0)) {
        out += ambient_term(m, conv, frame.e_a, frame.c_a, a);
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
            s = visibility(light, p, ng, ls.l);
        }
        let t = light_terms(m, conv, n, v, ls.l, ls.e, light.color, s);
        if (terms & FLAG_AMBIENT) != 0u {
            out += t.ambient;
        }
        if (terms & FLAG_DIFFUSE) != 0u {
            out += t.diffuse;
        }
        if (terms & FLAG_SPECULAR) != 0u {
            out += t.specular;
        }
    }
    return out;
}

// An auxiliary layer at the first hit (crates/cpu/src/layers.rs): albedo, the shading normal
// facing the viewer, the distance from the camera, the blocked fraction of the lights facing
// the surface, or A(x).
fn aux_value(aux: u32, p: vec3<f32>, ng_in: vec3<f32>, ns_in: vec3<f32>, material: u32, dir: vec3<f32>, a: f32) -> vec3<f32> {
    let m = materials[material];
    let front = dot(ng_in, -dir) > 0.0;
    let ng = select(-ng_in, ng_in, front);
    let n = select(-ns_in, ns_in, front);
    if aux == AUX_ALBEDO {
        return m.diffuse;
    }
    if aux == AUX_NORMAL {
        return n;
    }
    if aux == AUX_DEPTH {
        return vec3<f32>(distance(p, frame.origin));
    }
    if aux == AUX_AO {
        return vec3<f32>(a);
    }
    var lit = 0.0;
    var blocked = 0.0;
    for (var i = 0u; i < frame.n_lights; i++) {
        let light = lights[i];
        let ls = light_sample(light, p);
        if !ls.ok || !(dot(n, ls.l) > 0.0 && ls.e > 0.0) {
            continue;
        }
        lit += 1.0;
        blocked += 1.0 - visibility(light, p, ng, ls.l);
    }
    return vec3<f32>(select(0.0, blocked / lit, lit > 0.0));
}

// Tracer::shade and its mirror recursion, as a loop (WGSL has no recursion): mirror rays are
// cast against the analytic primitives (meshes do not appear in mirrors; docs/gpu.md), or a
// planar mirror's reflected view is read. `a` is A(x) of the first hit (SSAO); hits seen in
// mirrors take A = 1. The term flags choose the first hit's terms (the layers of
// crates/cpu/src/layers.rs); FLAG_MIRROR adds everything seen in mirrors, every term.
// `refl`: the primitive's reflection layer (NO_REFLECTION for none), read at pixel `px`.
fn shade(p_in: vec3<f32>, ng_in: vec3<f32>, ns_in: vec3<f32>, material: u32, dir_in: vec3<f32>, a: f32, refl: u32, px: vec2<f32>) -> vec3<f32> {
    let aux = (frame.flags & AUX_MASK) >> AUX_SHIFT;
    if AUX_ON && aux != 0u {
        return aux_value(aux, p_in, ng_in, ns_in, material, dir_in, a);
    }
    var p = p_in;
    var ng = ng_in;
    var ns = ns_in;
    var mat = material;
    var dir = dir_in;
    var throughput = vec3<f32>(1.0);
    var out = vec3<f32>(0.0);
    for (var depth = 0u; ; depth++) {
        let m = materials[mat];
        let v = -dir;
        let front = dot(ng, v) > 0.0;
        if !front {
            ng = -ng;
            ns = -ns;
        }
        out += throughput * shade_local(p, ng, ns, front, m, v, select(1.0, a, depth == 0u), select(FLAGS_TERMS, frame.flags, depth == 0u));
        if !MIRRORS_ON || (frame.flags & FLAG_MIRROR) == 0u || all(m.mirror == vec3<f32>(0.0)) || depth >= frame.max_depth {
            break;
        }
        throughput *= m.mirror;
        if depth == 0u && refl != NO_REFLECTION && !reflected_view() {
            // A planar mirror: what its reflected camera saw through this pixel.
            out += throughput * textureLoad(reflections, vec2<i32>(px), i32(refl), 0).rgb;
            break;
        }
        let r = reflect(v, ns);
        let o = offset_origin(p, ng, r);
        let k = closest_prim(o, r, 0.0, T_INF);
        if k == 0xffffffffu {
            out += throughput * frame.background;
            break;
        }
        let h = intersect_prim(prims[k], o, r, 0.0, T_INF);
        p = h.p;
        ng = h.ng;
        ns = h.ng;
        mat = prims[k].material;
        dir = r;
    }
    return out;
}

// ---- analytic primitives: spheres, planes, quads -------------------------------------------

struct ProxyOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) @interpolate(flat) prim: u32,
}

@vertex
fn vs_proxy(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> ProxyOut {
    var out: ProxyOut;
    out.prim = ii;
    out.pos = proxy_position(prims[ii], vi, frame.clip_from_world);
    return out;
}

struct ShadedOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

fn shade_prim(prim: u32, px: vec2<f32>) -> ShadedOut {
    let pr = prims[prim];
    let dir = camera_dir(px);
    let t_min = clip_t_min(frame.origin, dir);
    if t_min < 0.0 {
        discard;
    }
    let h = intersect_prim(pr, frame.origin, dir, t_min, T_INF);
    if !h.ok {
        discard;
    }
    var out: ShadedOut;
    out.color = vec4<f32>(shade(h.p, h.ng, h.ng, pr.material, dir, first_ao(px), pr.reflection, px), 1.0);
    out.depth = depth_of(h.p);
    return out;
}

@fragment
fn fs_proxy(in: ProxyOut) -> ShadedOut {
    return shade_prim(in.prim, in.pos.xy);
}

// The standard sample locations of 4× multisampling (Vulkan, D3D), in pixel units.
const MS4: array<vec2<f32>, 4> = array<vec2<f32>, 4>(
    vec2<f32>(0.375, 0.125), vec2<f32>(0.875, 0.375), vec2<f32>(0.125, 0.625), vec2<f32>(0.625, 0.875),
);

struct ShadedMsOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
    @builtin(sample_mask) mask: u32,
}

// With 4× multisampling: coverage is decided exactly per sample (the ray through each sample
// location is cast against the primitive), the shading is done once per pixel, at the pixel
// centre, or at the first covered sample where the centre misses (silhouettes).
@fragment
fn fs_proxy_ms(in: ProxyOut) -> ShadedMsOut {
    let pr = prims[in.prim];
    let corner = floor(in.pos.xy);
    var mask = 0u;
    var first = vec2<f32>(0.0);
    for (var i = 0u; i < 4u; i++) {
        let px = corner + MS4[i];
        if intersect_prim(pr, frame.origin, camera_dir(px), 0.0, T_INF).ok {
            if mask == 0u {
                first = px;
            }
            mask |= 1u << i;
        }
    }
    if mask == 0u {
        discard;
    }
    var px = in.pos.xy;
    var dir = camera_dir(px);
    var h = intersect_prim(pr, frame.origin, dir, 0.0, T_INF);
    if !h.ok {
        px = first;
        dir = camera_dir(px);
        h = intersect_prim(pr, frame.origin, dir, 0.0, T_INF);
    }
    var out: ShadedMsOut;
    out.color = vec4<f32>(shade(h.p, h.ng, h.ng, pr.material, dir, first_ao(in.pos.xy), pr.reflection, in.pos.xy), 1.0);
    out.depth = depth_of(h.p);
    out.mask = mask;
    return out;
}

// Other sample counts: reading sample_index makes the shader run once per sample, and
// `position` is then the sample's own location.
@fragment
fn fs_proxy_per_sample(in: ProxyOut, @builtin(sample_index) si: u32) -> ShadedOut {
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
fn mesh_normal(in: MeshOut) -> vec3<f32> {
    var ns = in.ng;
    let len = length(in.n);
    if len > 0.0 {
        ns = in.n / len;
        if dot(ns, in.ng) < 0.0 {
            ns = -ns;
        }
    }
    return ns;
}

@fragment
fn fs_mesh(in: MeshOut) -> @location(0) vec4<f32> {
    if reflected_view() && dot(frame.clip.xyz, in.p) + frame.clip.w <= 0.0 {
        discard; // behind the mirror
    }
    let dir = camera_dir(in.pos.xy);
    return vec4<f32>(shade(in.p, in.ng, mesh_normal(in), in.material, dir, first_ao(in.pos.xy), NO_REFLECTION, in.pos.xy), 1.0);
}

// ---- G-buffer for SSAO: depth and the shading normal turned to the viewer, one sample --------

struct GbufferOut {
    @location(0) normal: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_proxy_gbuffer(in: ProxyOut) -> GbufferOut {
    let pr = prims[in.prim];
    let dir = camera_dir(in.pos.xy);
    let h = intersect_prim(pr, frame.origin, dir, 0.0, T_INF);
    if !h.ok {
        discard;
    }
    var out: GbufferOut;
    out.normal = vec4<f32>(select(-h.ng, h.ng, dot(h.ng, dir) < 0.0), 0.0);
    out.depth = depth_of(h.p);
    return out;
}

@fragment
fn fs_mesh_gbuffer(in: MeshOut) -> @location(0) vec4<f32> {
    let dir = camera_dir(in.pos.xy);
    let ns = mesh_normal(in);
    return vec4<f32>(select(-ns, ns, dot(in.ng, dir) < 0.0), 0.0);
}
