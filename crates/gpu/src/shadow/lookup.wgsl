// Shadow-map lookup: S_i for a shading point, with normal-offset bias and PCF (a 3×3-texel tent).
//
// Symbol table:
//   p, ng        shading point and its geometric normal (turned to the viewer)
//   l            unit vector towards the light
//   footprint    world size of one shadow texel at p (scene units)
//   ref_depth    p's depth in the light's view (reverse Z: larger is nearer the light)
//   S            the tent-weighted fraction of the 3×3 texels around p whose depth sees p

@group(1) @binding(0) var shadow_maps: texture_depth_2d_array;
@group(1) @binding(1) var shadow_sampler: sampler_comparison;
@group(1) @binding(2) var<storage, read> shadow_views: array<GpuShadowView>;

fn shadow_visibility(light: GpuLight, p: vec3<f32>, ng: vec3<f32>, l: vec3<f32>) -> f32 {
    if light.shadow_count == 0u {
        return 1.0;
    }
    var layer = light.shadow_layer;
    if light.kind == LIGHT_DIRECTIONAL && light.shadow_count > 1u {
        // Cascades, finest first: the first box that holds p (with room for the PCF taps).
        let last = light.shadow_layer + light.shadow_count - 1u;
        layer = last;
        for (var k = light.shadow_layer; k < last; k++) {
            let c = shadow_views[k].clip_from_world * vec4<f32>(p, 1.0);
            let m = 1.0 - 4.0 / shadow_views[k].size;
            if abs(c.x) <= m && abs(c.y) <= m && c.z >= 0.0 && c.z <= 1.0 {
                layer = k;
                break;
            }
        }
    } else if light.shadow_count == 6u {
        // Cube faces in the order +X, −X, +Y, −Y, +Z, −Z; the face of the major axis.
        let d = p - light.position;
        let a = abs(d);
        if a.x >= a.y && a.x >= a.z {
            layer += select(1u, 0u, d.x > 0.0);
        } else if a.y >= a.z {
            layer += select(3u, 2u, d.y > 0.0);
        } else {
            layer += select(5u, 4u, d.z > 0.0);
        }
    }
    let view = shadow_views[layer];
    var footprint = view.texel;
    if view.ortho == 0u {
        footprint *= max(dot(p - view.eye, view.forward), 0.0);
    }
    // Normal offset: move p towards the light's side of its surface by SHADOW_NORMAL_OFFSET
    // texel footprints, past the depth the map stored for the surface itself (acne), yet far
    // less than any occluder's distance (peter-panning stays under a texel).
    var nl = ng;
    if dot(ng, l) < 0.0 {
        nl = -ng;
    }
    let po = p + nl * (SHADOW_NORMAL_OFFSET * footprint);
    let c = view.clip_from_world * vec4<f32>(po, 1.0);
    if c.w <= 0.0 {
        return 1.0;
    }
    let ndc = c.xyz / c.w;
    if abs(ndc.x) > 1.0 || abs(ndc.y) > 1.0 || ndc.z > 1.0 {
        // Outside the light's view: no occluder was drawn there.
        return 1.0;
    }
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    // SHADOW_DEPTH_BIAS (relative) covers the f32 rounding of the two depth computations.
    let ref_depth = max(ndc.z, 0.0) * (1.0 + SHADOW_DEPTH_BIAS);
    // Four bilinear comparisons half a texel off the centre: a 3×3-texel tent filter, weights
    // (1, 2, 1) ⊗ (1, 2, 1) / 16, from 16 depth comparisons.
    let h = 0.5 / view.size;
    var sum = textureSampleCompareLevel(shadow_maps, shadow_sampler, uv + vec2<f32>(-h, -h), i32(layer), ref_depth);
    sum += textureSampleCompareLevel(shadow_maps, shadow_sampler, uv + vec2<f32>(h, -h), i32(layer), ref_depth);
    sum += textureSampleCompareLevel(shadow_maps, shadow_sampler, uv + vec2<f32>(-h, h), i32(layer), ref_depth);
    sum += textureSampleCompareLevel(shadow_maps, shadow_sampler, uv + vec2<f32>(h, h), i32(layer), ref_depth);
    return 0.25 * sum;
}
