// PHRIT Studio viewport: lit hand mesh (shaded, textured, part colours, normals, heat map) and
// unlit lines (ground grid, wireframe, overlays), drawn into the app's own colour + depth target.

struct Uniforms {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    // x: render mode (0 shaded, 1 textured, 2 parts, 3 normals, 4 heat map).
    mode: vec4<u32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var albedo: texture_2d<f32>;
@group(0) @binding(2) var albedo_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) uv: vec2<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) uv: vec2<f32>,
};

@vertex
fn vs_mesh(v: VertexIn) -> VertexOut {
    var o: VertexOut;
    o.clip = u.clip_from_world * vec4<f32>(v.position, 1.0);
    o.world = v.position;
    o.normal = v.normal;
    o.color = v.color;
    o.uv = v.uv;
    return o;
}

@fragment
fn fs_mesh(v: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(v.normal);
    if (!front) {
        n = -n;
    }
    let view = normalize(u.eye.xyz - v.world);
    // World −y is the view's up (see camera.rs): the key light comes from above.
    let key = normalize(view + vec3<f32>(0.3, -0.6, 0.2));
    let fill = normalize(vec3<f32>(-0.5, 0.2, -0.6));
    let diffuse = max(dot(n, key), 0.0) * 0.75 + max(dot(n, fill), 0.0) * 0.2 + 0.18;
    let h = normalize(key + view);
    let spec = pow(max(dot(n, h), 0.0), 40.0) * 0.12;
    var base = vec3<f32>(0.86, 0.66, 0.55);
    switch u.mode.x {
        case 1u: { base = textureSample(albedo, albedo_sampler, v.uv).rgb; }
        case 2u: { base = v.color; }
        case 3u: { return vec4<f32>(n * 0.5 + 0.5, 1.0); }
        case 4u: { base = v.color; }
        default: {}
    }
    return vec4<f32>(base * diffuse + vec3<f32>(spec), 1.0);
}

@vertex
fn vs_line(v: VertexIn) -> VertexOut {
    var o: VertexOut;
    let c = u.clip_from_world * vec4<f32>(v.position, 1.0);
    // Pull lines slightly towards the camera so a wireframe wins over its own surface.
    o.clip = vec4<f32>(c.xy, c.z - 2e-4 * c.w, c.w);
    o.world = v.position;
    o.normal = v.normal;
    o.color = v.color;
    o.uv = v.uv;
    return o;
}

@fragment
fn fs_line(v: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(v.color, 1.0);
}
