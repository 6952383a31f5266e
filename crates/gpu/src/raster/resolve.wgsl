// Multisample resolve: the box filter over a pixel's samples (the mean), in f32.
//
// Symbol table:
//   ms_color   the multisampled HDR target, linear radiance W/(m²·sr)
//   c          integer pixel coordinates;  n  the sample count

@group(0) @binding(0) var ms_color: texture_multisampled_2d<f32>;

@vertex
fn vs_fullscreen(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u)) * 2.0 - 1.0;
    return vec4<f32>(xy, 0.5, 1.0);
}

@fragment
fn fs_resolve(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let c = vec2<i32>(pos.xy);
    let n = textureNumSamples(ms_color);
    var sum = vec4<f32>(0.0);
    for (var i = 0u; i < n; i++) {
        sum += textureLoad(ms_color, c, i32(i));
    }
    return sum / f32(n);
}
