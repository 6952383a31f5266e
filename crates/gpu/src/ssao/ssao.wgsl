// Screen-space ambient occlusion (Crytek 2007; the LearnOpenGL hemisphere variant) and its
// depth-aware blur. A(x) multiplies the global ambient term only (SPEC-NOTES).
// Prepended: the generated prelude.
//
// Symbol table:
//   depth_tex     reverse-Z depth of the primary hits (near/z_view; 0 = nothing)
//   normal_tex    world-space shading normal of the primary hit, turned to the viewer
//   kernel[k]     tangent-space sample offsets in the hemisphere around +z, cosine-distributed
//                 directions, lengths growing as lerp(0.1, 1, (k/K)²), unit radius
//   ssao.radius   R, world units: occluders farther than R do not count (occlusion_distance)
//   ssao.bias     world units: a sample must lie this far behind the visible surface
//   p, n          the pixel's surface point and normal;  s  a sample point p + R·(TBN·kernel[k])
//   z_s, z_scene  view depths of the sample and of the surface seen through the sample's pixel
//   A             1 − (occluded samples)/K, weighted by the range check

@group(0) @binding(0) var<uniform> frame: GpuFrame;
@group(0) @binding(1) var<uniform> ssao: GpuSsao;
@group(0) @binding(2) var depth_tex: texture_depth_2d;
@group(0) @binding(3) var normal_tex: texture_2d<f32>;
@group(0) @binding(4) var<storage, read> kernel: array<vec4<f32>>;
@group(0) @binding(5) var ao_in: texture_2d<f32>;

// The camera ray through image point px, as raster.wgsl's camera_dir (CameraFrame::direction).
fn ssao_camera_dir(px: vec2<f32>) -> vec3<f32> {
    let u = (px.x / frame.width * 2.0 - 1.0) * frame.tan_half * frame.width / frame.height;
    let v = (1.0 - px.y / frame.height * 2.0) * frame.tan_half;
    return normalize(frame.forward + u * frame.right + v * frame.up);
}

fn view_z(d: f32) -> f32 {
    return frame.near / d;
}

@vertex
fn vs_fullscreen(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u)) * 2.0 - 1.0;
    return vec4<f32>(xy, 0.5, 1.0);
}

// A 4×4 tile of rotations about n from a fixed hash (the "noise texture"), so that the K
// kernel samples cover 16·K directions over a tile, which the blur then averages.
fn rotation(c: vec2<u32>) -> f32 {
    var h = (c.x & 3u) * 4u + (c.y & 3u);
    h = (h ^ 61u) ^ (h >> 16u);
    h = h * 9u;
    h = h ^ (h >> 4u);
    h = h * 0x27d4eb2du;
    h = h ^ (h >> 15u);
    return f32(h & 0xffffu) / 65536.0 * 6.28318530718;
}

@fragment
fn fs_ssao(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let c = vec2<i32>(pos.xy);
    let d = textureLoad(depth_tex, c, 0);
    if d <= 0.0 {
        return vec4<f32>(1.0);
    }
    let dir = ssao_camera_dir(pos.xy);
    let z = view_z(d);
    let p = frame.origin + dir * (z / dot(dir, frame.forward));
    let n = normalize(textureLoad(normal_tex, c, 0).xyz);
    let phi = rotation(vec2<u32>(c));
    var a = vec3<f32>(1.0, 0.0, 0.0);
    if abs(n.x) > 0.9 {
        a = vec3<f32>(0.0, 1.0, 0.0);
    }
    let t0 = normalize(cross(a, n));
    let b0 = cross(n, t0);
    let t = cos(phi) * t0 + sin(phi) * b0;
    let b = cross(n, t);
    var occlusion = 0.0;
    for (var k = 0u; k < ssao.samples; k++) {
        let o = kernel[k].xyz;
        let s = p + (t * o.x + b * o.y + n * o.z) * ssao.radius;
        let cs = frame.clip_from_world * vec4<f32>(s, 1.0);
        if cs.w <= 0.0 {
            continue;
        }
        let px = vec2<f32>((cs.x / cs.w + 1.0) * 0.5 * frame.width, (1.0 - cs.y / cs.w) * 0.5 * frame.height);
        if px.x < 0.0 || px.y < 0.0 || px.x >= frame.width || px.y >= frame.height {
            continue; // off screen: unknown, counted as open
        }
        let ds = textureLoad(depth_tex, vec2<i32>(px), 0);
        if ds <= 0.0 {
            continue;
        }
        let z_s = dot(s - frame.origin, frame.forward);
        let z_scene = view_z(ds);
        // Occluded when the visible surface lies in front of the sample point by more than the
        // bias; the range check fades out occluders much farther than R from p (LearnOpenGL).
        if z_scene < z_s - ssao.bias {
            occlusion += smoothstep(0.0, 1.0, ssao.radius / abs(z - z_scene));
        }
    }
    return vec4<f32>(1.0 - occlusion / f32(max(ssao.samples, 1u)));
}

// Depth-aware blur over the 4×4 noise tile: neighbours whose view depth differs from the
// centre's by more than 5 % (another surface) are left out, so AO does not bleed across edges.
@fragment
fn fs_blur(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let c = vec2<i32>(pos.xy);
    let d = textureLoad(depth_tex, c, 0);
    if d <= 0.0 {
        return vec4<f32>(1.0);
    }
    let z = view_z(d);
    let size = vec2<i32>(textureDimensions(depth_tex));
    var sum = 0.0;
    var w = 0.0;
    for (var dy = -2; dy < 2; dy++) {
        for (var dx = -2; dx < 2; dx++) {
            let q = clamp(c + vec2<i32>(dx, dy), vec2<i32>(0), size - 1);
            let dq = textureLoad(depth_tex, q, 0);
            if dq > 0.0 && abs(view_z(dq) - z) < 0.05 * z {
                sum += textureLoad(ao_in, q, 0).r;
                w += 1.0;
            }
        }
    }
    return vec4<f32>(sum / max(w, 1.0));
}
