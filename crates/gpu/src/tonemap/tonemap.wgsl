// Tone mapping on the GPU, the twin of crates/core/src/tonemap.rs (the PNG pipeline):
// byte = floor(255·sRGB(tonemap(2^exposure · L)) + 0.5), written as the 8-bit value itself
// into an Rgba8Unorm target, so the viewer shows the bytes a PNG render would hold.
//
// Symbol table:
//   hdr        the HDR target, linear radiance W/(m²·sr)
//   params.s   2^exposure;  params.op  TONEMAP_CLAMP | TONEMAP_REINHARD | TONEMAP_ACES
//   x          scaled linear value;  y  tone-mapped value in [0, 1]

struct TonemapParams {
    s: f32,
    op: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var<uniform> params: TonemapParams;

const TONEMAP_CLAMP: u32 = 0u;
const TONEMAP_REINHARD: u32 = 1u;
const TONEMAP_ACES: u32 = 2u;

// Tonemap::apply: NaN → 0, +inf → 1, result clamped to [0, 1].
fn tonemap_apply(op: u32, x_in: f32) -> f32 {
    if !(x_in == x_in) {
        return 0.0;
    }
    let x = max(x_in, 0.0);
    var y = x;
    if op == TONEMAP_REINHARD {
        y = select(x / (1.0 + x), 1.0, x > 3.0e38);
    } else if op == TONEMAP_ACES {
        y = select((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 1.0, x > 1e4);
    }
    return clamp(y, 0.0, 1.0);
}

// srgb_encode (IEC 61966-2-1).
fn srgb_encode(x: f32) -> f32 {
    if x <= 0.0031308 {
        return 12.92 * x;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

fn to_byte(op: u32, x: f32) -> f32 {
    return clamp(floor(srgb_encode(tonemap_apply(op, x * params.s)) * 255.0 + 0.5), 0.0, 255.0);
}

@vertex
fn vs_fullscreen(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u)) * 2.0 - 1.0;
    return vec4<f32>(xy, 0.5, 1.0);
}

@fragment
fn fs_tonemap(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let l = textureLoad(hdr, vec2<i32>(pos.xy), 0);
    let b = vec3<f32>(to_byte(params.op, l.x), to_byte(params.op, l.y), to_byte(params.op, l.z));
    return vec4<f32>(b / 255.0, 1.0);
}
