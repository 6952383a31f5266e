// The shadow pass: the scene's depth as seen from a light, into one layer of the shadow map
// array. Meshes are rasterised; analytic primitives are ray-cast from the light (impostors).
// Prepended: the generated prelude, shading.wgsl, ../raster/scene.wgsl.
//
// Symbol table:
//   view             the GpuShadowView of this layer: clip_from_world (reverse Z: depth 1 at
//                    the near plane, 0 at the far plane or infinity), eye, forward/right/up
//   view.extent      tan(fov/2) (perspective) or the half-width of the box (orthographic)
//   ndc              normalised device coordinates of the fragment, y up

@group(1) @binding(0) var<uniform> view: GpuShadowView;

@vertex
fn vs_shadow_mesh(@location(0) position: vec3<f32>) -> @builtin(position) vec4<f32> {
    return view.clip_from_world * vec4<f32>(position, 1.0);
}

struct ShadowProxyOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) @interpolate(flat) prim: u32,
}

@vertex
fn vs_shadow_proxy(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> ShadowProxyOut {
    var out: ShadowProxyOut;
    out.prim = ii;
    out.pos = proxy_position(prims[ii], vi, view.clip_from_world);
    return out;
}

// The light's ray through the fragment: from the light's position (perspective), or from the
// near plane along the light's direction (orthographic); then the exact hit's depth.
@fragment
fn fs_shadow_proxy(in: ShadowProxyOut) -> @builtin(frag_depth) f32 {
    let ndc = vec2<f32>(in.pos.x / view.size * 2.0 - 1.0, 1.0 - in.pos.y / view.size * 2.0);
    var o = view.eye;
    var d = normalize(view.forward + (ndc.x * view.extent) * view.right + (ndc.y * view.extent) * view.up);
    if view.ortho != 0u {
        o = view.eye + (ndc.x * view.extent) * view.right + (ndc.y * view.extent) * view.up;
        d = view.forward;
    }
    let h = intersect_prim(prims[in.prim], o, d, 0.0, T_INF);
    if !h.ok {
        discard;
    }
    let c = view.clip_from_world * vec4<f32>(h.p, 1.0);
    return clamp(c.z / c.w, 0.0, 1.0);
}
