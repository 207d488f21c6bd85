//! The engine's wgpu compute path (`shaders/deform.wgsl`): the same per-frame DeformNets,
//! LCS transform and blend on any GPU that wgpu reaches (Vulkan, Metal, DX12, GL), with the
//! weights, pairs and CSR blend lists uploaded once and only the per-part frame state
//! (folded first-layer biases, scales, target LCS) uploaded per frame. [`GpuEngine::new`]
//! returns `None` where no adapter is available, and callers fall back to the CPU engine.

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::{Engine, EngineError};
use crate::skeleton::{NUM_PARTS, Skeleton};

/// Widest hidden layer the shader supports.
pub const MAX_WIDTH: usize = 128;

/// GPU state for one [`Engine`] (its canonical mesh and weights).
pub struct GpuEngine {
    device: wgpu::Device,
    queue: wgpu::Queue,
    deform: wgpu::ComputePipeline,
    blend: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    blend_group: wgpu::BindGroup,
    params: Params,
    first_bias: wgpu::Buffer,
    frames: wgpu::Buffer,
    positions: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// The adapter's name and device type.
    pub adapter: String,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    pairs: u32,
    vertices: u32,
    width: u32,
    hidden: u32,
    stages: u32,
    scale: f32,
    beta: f32,
    _pad: f32,
}

/// The model as the shader reads it.
struct FlatModel {
    /// Per (part, stage) the first layer's point rows, the hidden layers and the output layer,
    /// one after another.
    flat: Vec<f32>,
    /// Where each (part, stage) starts in `flat`.
    offsets: Vec<u32>,
    /// The pairs: local point and weight.
    pairs: Vec<[f32; 4]>,
    /// Each pair's part.
    pair_part: Vec<u32>,
}

/// `engine`'s model laid out for the shader.
fn flat_model(engine: &Engine) -> FlatModel {
    // Weights: per (part, stage) first-layer point rows, hidden layers, output layer.
    let mut flat: Vec<f32> = Vec::new();
    let mut offsets: Vec<u32> = Vec::new();
    for (p, parts) in engine.weights.deform.iter().enumerate() {
        for (s, m) in parts.iter().enumerate() {
            offsets.push(flat.len() as u32);
            flat.extend_from_slice(&engine.first_points[p][s]);
            for l in m.layers.iter().skip(1) {
                flat.extend_from_slice(&l.weight);
                flat.extend_from_slice(&l.bias);
            }
            flat.extend_from_slice(&m.output.weight);
            flat.extend_from_slice(&m.output.bias);
        }
    }
    let pairs: Vec<[f32; 4]> = engine
        .pair_local
        .iter()
        .zip(&engine.pair_weight)
        .map(|(l, &wt)| [l.x, l.y, l.z, wt])
        .collect();
    let mut pair_part = vec![0u32; pairs.len()];
    for b in &engine.blocks {
        pair_part[b.start..b.end].fill(b.part as u32);
    }
    FlatModel {
        flat,
        offsets,
        pairs,
        pair_part,
    }
}

impl GpuEngine {
    /// Uploads `engine`'s model and mesh to the first adapter wgpu finds (`None` if none, or if
    /// the model's layout does not fit the shader).
    pub fn new(engine: &Engine) -> Option<GpuEngine> {
        let w = &engine.weights;
        let first = w.deform.first()?.first()?;
        let width = first.width();
        let stages = w.deform[0].len();
        let hidden = first.layers.len();
        let uniform = w.deform.iter().all(|s| {
            s.len() == stages
                && s.iter()
                    .all(|m| m.layers.len() == hidden && m.layers.iter().all(|l| l.d_out == width))
        });
        if !uniform || width > MAX_WIDTH {
            return None;
        }
        // Compute needs no window: the native backends only, without GL, whose EGL probe makes
        // the loader print its own complaints (XDG_RUNTIME_DIR) when there is no desktop
        // session. WGPU_BACKEND still overrides.
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        let instance = wgpu::Instance::new(desc);
        let adapter =
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
                .ok()?;
        let info = adapter.get_info();
        let (device, queue) =
            pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default())).ok()?;
        let FlatModel {
            flat,
            offsets,
            pairs,
            pair_part,
        } = flat_model(engine);
        let n = engine.canonical.mesh.positions.len();
        let storage = |data: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("phrit engine"),
                contents: if data.is_empty() { &[0; 16] } else { data },
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            })
        };
        let params = Params {
            pairs: pairs.len() as u32,
            vertices: n as u32,
            width: width as u32,
            hidden: hidden as u32,
            stages: stages as u32,
            scale: w.deform_scale,
            beta: first.beta,
            _pad: 0.0,
        };
        let params_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("phrit params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let weights_buf = storage(bytemuck::cast_slice(&flat));
        let offsets_buf = storage(bytemuck::cast_slice(&offsets));
        let first_bias = storage(&vec![0u8; 4 * NUM_PARTS * stages * width]);
        let frames = storage(&vec![0u8; 80 * NUM_PARTS]);
        let pairs_buf = storage(bytemuck::cast_slice(&pairs));
        let part_buf = storage(bytemuck::cast_slice(&pair_part));
        let contrib = storage(&vec![0u8; 16 * pairs.len().max(1)]);
        let voff = storage(bytemuck::cast_slice(&engine.vertex_offsets));
        let vpairs = storage(bytemuck::cast_slice(&engine.vertex_pairs));
        let positions = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("phrit positions"),
            size: (16 * n.max(1)) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("phrit readback"),
            size: (16 * n.max(1)) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("phrit deform.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/deform.wgsl").into()),
        });
        let pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let deform = pipeline("deform");
        let blend = pipeline("blend");
        // Both entry points share one bind group layout (auto layouts differ per pipeline, so
        // build the group from the deform pipeline, which uses every binding but 8-10, and a
        // second one for blend).
        let buffers = [
            &params_buf,
            &weights_buf,
            &offsets_buf,
            &first_bias,
            &frames,
            &pairs_buf,
            &part_buf,
            &contrib,
            &voff,
            &vpairs,
            &positions,
        ];
        let group = |pipe: &wgpu::ComputePipeline, used: &[u32]| {
            let entries: Vec<wgpu::BindGroupEntry> = used
                .iter()
                .map(|&b| wgpu::BindGroupEntry {
                    binding: b,
                    resource: buffers[b as usize].as_entire_binding(),
                })
                .collect();
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("phrit engine"),
                layout: &pipe.get_bind_group_layout(0),
                entries: &entries,
            })
        };
        let bind_deform = group(&deform, &[0, 1, 2, 3, 4, 5, 6, 7]);
        let bind_blend = group(&blend, &[0, 7, 8, 9, 10]);
        Some(GpuEngine {
            device,
            queue,
            deform,
            blend,
            bind_group: bind_deform,
            blend_group: bind_blend,
            params,
            first_bias,
            frames,
            positions,
            readback,
            adapter: format!("{} ({:?}, {:?})", info.name, info.device_type, info.backend),
        })
    }

    /// Deformed vertex positions (hand space) for `engine`'s mesh on `target` with `gamma`,
    /// computed on the GPU. `engine` must be the one this was built from.
    pub fn pose_positions(
        &self,
        engine: &Engine,
        target: &Skeleton,
        gamma: &[f32],
    ) -> Result<Vec<Vec3>, EngineError> {
        let frames = engine.part_frames(target, gamma)?;
        let fb: Vec<f32> = frames
            .iter()
            .flat_map(|f| f.first_bias.iter().flatten().copied())
            .collect();
        let fr: Vec<[f32; 4]> = frames
            .iter()
            .flat_map(|f| {
                [
                    f.scale.extend(0.0).to_array(),
                    f.rotation.x_axis.extend(0.0).to_array(),
                    f.rotation.y_axis.extend(0.0).to_array(),
                    f.rotation.z_axis.extend(0.0).to_array(),
                    f.origin.extend(1.0).to_array(),
                ]
            })
            .collect();
        self.queue
            .write_buffer(&self.first_bias, 0, bytemuck::cast_slice(&fb));
        self.queue
            .write_buffer(&self.frames, 0, bytemuck::cast_slice(&fr));
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            pass.set_pipeline(&self.deform);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.dispatch_workgroups(self.params.pairs.div_ceil(64).max(1), 1, 1);
        }
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            pass.set_pipeline(&self.blend);
            pass.set_bind_group(0, &self.blend_group, &[]);
            pass.dispatch_workgroups(self.params.vertices.div_ceil(64).max(1), 1, 1);
        }
        let bytes = 16 * self.params.vertices as u64;
        enc.copy_buffer_to_buffer(&self.positions, 0, &self.readback, 0, bytes);
        self.queue.submit([enc.finish()]);
        let slice = self.readback.slice(..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let fail = |e: String| EngineError::Input(format!("GPU: {e}"));
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| fail(e.to_string()))?;
        rx.recv()
            .map_err(|e| fail(e.to_string()))?
            .map_err(|e| fail(e.to_string()))?;
        let out = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| fail(format!("{e:?}")))?;
            let v: &[[f32; 4]] = bytemuck::cast_slice(&data);
            v.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect()
        };
        self.readback.unmap();
        Ok(out)
    }
}
