// A(x) of the primary hit from the blurred SSAO texture (1 where SSAO is off).
//
// Symbol table:
//   ao_tex   blurred SSAO, one value per pixel, A ∈ [0, 1]
//   px       the fragment's position in pixels

@group(2) @binding(0) var ao_tex: texture_2d<f32>;

fn primary_ao(px: vec2<f32>) -> f32 {
    if (frame.flags & FLAG_SSAO) == 0u {
        return 1.0;
    }
    return textureLoad(ao_tex, vec2<i32>(px), 0).r;
}
