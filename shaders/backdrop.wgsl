// PHRIT Studio viewport: the photo view's picture behind the hand, one textured rectangle in
// normalised device coordinates drawn first, without depth, faded towards the background by
// its opacity. Keep in sync with `BackdropUniforms` in src/app/backdrop_pass.rs.

struct Backdrop {
    // The picture's rectangle in NDC: x0, y0 (bottom-left), x1, y1 (top-right).
    rect: vec4<f32>,
    // The viewport's background colour (linear RGB) and, in w, the picture's opacity.
    background: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Backdrop;
@group(0) @binding(1) var picture: texture_2d<f32>;
@group(0) @binding(2) var picture_sampler: sampler;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    // Texture coordinates: (0, 0) the picture's top-left corner, (1, 1) its bottom-right.
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_backdrop(@builtin(vertex_index) i: u32) -> VertexOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(0.0, 1.0),
        vec2<f32>(0.0, 1.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0),
    );
    let c = corners[i];
    var o: VertexOut;
    // u runs left to right with x; v runs top to bottom, against NDC's y.
    o.clip = vec4<f32>(mix(u.rect.x, u.rect.z, c.x), mix(u.rect.w, u.rect.y, c.y), 1.0, 1.0);
    o.uv = c;
    return o;
}

@fragment
fn fs_backdrop(v: VertexOut) -> @location(0) vec4<f32> {
    let c = textureSample(picture, picture_sampler, v.uv).rgb;
    return vec4<f32>(mix(u.background.rgb, c, u.background.w), 1.0);
}
