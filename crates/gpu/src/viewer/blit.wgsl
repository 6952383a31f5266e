// The viewer's image: the tone-mapped bytes of the raster view copied into the window's
// framebuffer inside egui's render pass (egui_wgpu paint callback), one texel per pixel with
// textureLoad — no sampler, no filtering, no blending (a software rasteriser's cheapest draw).
//
// Symbol table:
//   img          Rgba8Unorm, the bytes of tonemap.wgsl (sRGB-encoded)
//   b.origin     top-left corner of the image in framebuffer pixels
//   b.scale      image texels per framebuffer pixel (1 at full size; < 1 while moving)
//   b.size       image size in texels
//   SRGB_TARGET  the framebuffer encodes sRGB itself: write the decoded (linear) value

struct Blit {
    origin: vec2<f32>,
    scale: vec2<f32>,
    size: vec2<f32>,
    _pad: vec2<f32>,
}

@group(0) @binding(0) var img: texture_2d<f32>;
@group(0) @binding(1) var<uniform> b: Blit;

override SRGB_TARGET: bool = false;

@vertex
fn vs_fullscreen(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u)) * 2.0 - 1.0;
    return vec4<f32>(xy, 0.0, 1.0);
}

fn srgb_decode(y: vec3<f32>) -> vec3<f32> {
    return select(pow((y + 0.055) / 1.055, vec3<f32>(2.4)), y / 12.92, y <= vec3<f32>(0.04045));
}

@fragment
fn fs_blit(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let t = clamp((pos.xy - b.origin) * b.scale, vec2<f32>(0.0), b.size - 1.0);
    let c = textureLoad(img, vec2<i32>(t), 0).rgb;
    if SRGB_TARGET {
        return vec4<f32>(srgb_decode(c), 1.0);
    }
    return vec4<f32>(c, 1.0);
}
