// PHRIT per-frame DeformNets on the GPU: one invocation per (vertex, part) pair runs the part's
// skip-connected stages (condition folded into the first-layer bias on the CPU, once per frame),
// then the LCS transform; a second pass blends each vertex's pairs by weight.
// Layout of `weights` per (part, stage): first-layer point rows [3 × W] (already divided by the
// length scale), then per further hidden layer: W × W weights and W biases, then the output
// layer: W × 3 weights and 3 biases. `offsets[part * stages + stage]` is where that block starts.

struct Params {
    pairs: u32,
    vertices: u32,
    width: u32,
    hidden: u32,
    stages: u32,
    scale: f32,
    beta: f32,
    _pad: f32,
};

struct PartFrame {
    // Part scale (xyz), then the target hand_from_lcs rotation columns and origin.
    scale: vec4<f32>,
    rx: vec4<f32>,
    ry: vec4<f32>,
    rz: vec4<f32>,
    origin: vec4<f32>,
};

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> weights: array<f32>;
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read> first_bias: array<f32>; // [part][stage][W]
@group(0) @binding(4) var<storage, read> frames: array<PartFrame>;
@group(0) @binding(5) var<storage, read> pairs: array<vec4<f32>>; // local xyz, weight
@group(0) @binding(6) var<storage, read> pair_part: array<u32>;
@group(0) @binding(7) var<storage, read_write> contrib: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> vertex_offsets: array<u32>;
@group(0) @binding(9) var<storage, read> vertex_pairs: array<u32>;
@group(0) @binding(10) var<storage, read_write> positions: array<vec4<f32>>;

const MAX_WIDTH: u32 = 128u;

fn softplus(x: f32) -> f32 {
    let b = params.beta;
    return max(x, 0.0) + log(1.0 + exp(-b * abs(x))) / b;
}

@compute @workgroup_size(64)
fn deform(@builtin(global_invocation_id) gid: vec3<u32>) {
    let k = gid.x;
    if (k >= params.pairs) {
        return;
    }
    let p = pair_part[k];
    let f = frames[p];
    let w = params.width;
    var x = pairs[k].xyz * f.scale.xyz;
    var h: array<f32, MAX_WIDTH>;
    var t: array<f32, MAX_WIDTH>;
    for (var s = 0u; s < params.stages; s++) {
        var o = offsets[p * params.stages + s];
        let fb = (p * params.stages + s) * w;
        for (var j = 0u; j < w; j++) {
            let pre = first_bias[fb + j] + x.x * weights[o + j] + x.y * weights[o + w + j]
                + x.z * weights[o + 2u * w + j];
            h[j] = softplus(pre);
        }
        o += 3u * w;
        for (var l = 1u; l < params.hidden; l++) {
            for (var j = 0u; j < w; j++) {
                t[j] = weights[o + w * w + j];
            }
            for (var i = 0u; i < w; i++) {
                let hi = h[i];
                let row = o + i * w;
                for (var j = 0u; j < w; j++) {
                    t[j] += hi * weights[row + j];
                }
            }
            for (var j = 0u; j < w; j++) {
                h[j] = softplus(t[j]);
            }
            o += w * w + w;
        }
        var d = vec3<f32>(weights[o + 3u * w], weights[o + 3u * w + 1u], weights[o + 3u * w + 2u]);
        for (var i = 0u; i < w; i++) {
            d += h[i] * vec3<f32>(weights[o + 3u * i], weights[o + 3u * i + 1u], weights[o + 3u * i + 2u]);
        }
        x += params.scale * d;
    }
    let world = f.rx.xyz * x.x + f.ry.xyz * x.y + f.rz.xyz * x.z + f.origin.xyz;
    contrib[k] = vec4<f32>(world * pairs[k].w, pairs[k].w);
}

@compute @workgroup_size(64)
fn blend(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = gid.x;
    if (v >= params.vertices) {
        return;
    }
    var sum = vec4<f32>(0.0);
    for (var i = vertex_offsets[v]; i < vertex_offsets[v + 1u]; i++) {
        sum += contrib[vertex_pairs[i]];
    }
    if (sum.w > 0.0) {
        positions[v] = vec4<f32>(sum.xyz / sum.w, 1.0);
    } else {
        positions[v] = vec4<f32>(sum.xyz, 1.0);
    }
}
