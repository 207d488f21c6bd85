//! The 3D viewport renderer, apart from the UI: GPU resources built once (pipelines, bind
//! groups), an offscreen 4× MSAA colour + depth target resolved into a texture that egui shows
//! as an image, and per-frame buffer uploads. The same target gives "save render as PNG".
//! Behind the mesh it draws the photo view's picture (`app::backdrop_pass`).

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use eframe::egui_wgpu::{self, wgpu};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

pub use super::backdrop_pass::BackdropDraw;
use super::backdrop_pass::{BackdropPass, texture_bind_group};

/// Samples per pixel of the offscreen target.
const MSAA: u32 = 4;
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// One vertex of the mesh or line buffers.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Vertex {
    /// World position.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// Per-vertex colour (part colours, heat map, line colour), linear RGB.
    pub color: [f32; 3],
    /// Texture coordinates.
    pub uv: [f32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Uniforms {
    clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    mode: [u32; 4],
}

/// What to draw this frame.
pub struct Scene<'a> {
    /// Mesh vertices.
    pub vertices: &'a [Vertex],
    /// Mesh triangles.
    pub triangles: &'a [[u32; 3]],
    /// Line-list vertices (pairs): grid, wireframe, overlays with depth.
    pub lines: &'a [Vertex],
    /// `clip_from_world`.
    pub clip_from_world: Mat4,
    /// Camera position.
    pub eye: Vec3,
    /// Render mode (see `shaders/mesh.wgsl`).
    pub mode: u32,
    /// Background colour (linear RGB).
    pub background: [f64; 3],
    /// The picture behind the mesh (the one last given to [`Viewport::set_backdrop`]), if any.
    pub backdrop: Option<BackdropDraw>,
}

struct Target {
    size: [u32; 2],
    msaa: wgpu::TextureView,
    depth: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
}

/// GPU state of the viewport.
pub struct Viewport {
    device: wgpu::Device,
    queue: wgpu::Queue,
    renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    mesh_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    sampler: wgpu::Sampler,
    bind_group: wgpu::BindGroup,
    target: Option<Target>,
    /// The photo view's picture behind the mesh.
    backdrop: BackdropPass,
    /// The egui texture showing the resolved image.
    pub texture_id: Option<egui::TextureId>,
    texture_size: [u32; 2],
}

use eframe::egui;

impl Viewport {
    /// Builds pipelines and buffers on the app's wgpu device.
    pub fn new(rs: &egui_wgpu::RenderState) -> Viewport {
        let device = rs.device.clone();
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("phrit mesh.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/mesh.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("phrit viewport"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("phrit viewport"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32x2];
        let buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &attributes,
        })];
        let pipeline = |vs: &str, fs: &str, topology: wgpu::PrimitiveTopology| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(vs),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: MSAA,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(COLOR_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let backdrop =
            BackdropPass::new(&device, &pipeline_layout, DEPTH_FORMAT, COLOR_FORMAT, MSAA);
        let mesh_pipeline = pipeline("vs_mesh", "fs_mesh", wgpu::PrimitiveTopology::TriangleList);
        let line_pipeline = pipeline("vs_line", "fs_line", wgpu::PrimitiveTopology::LineList);
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("phrit uniforms"),
            size: std::mem::size_of::<Uniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("phrit albedo"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let white = image::RgbaImage::from_pixel(2, 2, image::Rgba([255, 255, 255, 255]));
        let bind_group =
            texture_bind_group(&device, &rs.queue, &layout, &uniforms, &sampler, &white);
        Viewport {
            device,
            queue: rs.queue.clone(),
            renderer: rs.renderer.clone(),
            mesh_pipeline,
            line_pipeline,
            layout,
            uniforms,
            sampler,
            bind_group,
            target: None,
            backdrop,
            texture_id: None,
            texture_size: [0, 0],
        }
    }

    /// Replaces the albedo texture used by the textured render mode.
    pub fn set_texture(&mut self, image: &image::RgbaImage) {
        self.bind_group = texture_bind_group(
            &self.device,
            &self.queue,
            &self.layout,
            &self.uniforms,
            &self.sampler,
            image,
        );
    }

    /// Uploads the picture drawn behind the mesh when a frame's [`Scene::backdrop`] asks for
    /// it (once per picture); `None` drops it.
    pub fn set_backdrop(&mut self, image: Option<&image::RgbImage>) {
        self.backdrop
            .set_image(&self.device, &self.queue, &self.layout, image);
    }

    fn ensure_target(&mut self, size: [u32; 2]) {
        let size = [size[0].clamp(1, 8192), size[1].clamp(1, 8192)];
        if self.target.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let tex = |format, samples, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("phrit viewport target"),
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let msaa = tex(COLOR_FORMAT, MSAA, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let depth = tex(DEPTH_FORMAT, MSAA, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let resolve = tex(
            COLOR_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
        );
        let resolve_view = resolve.create_view(&Default::default());
        let mut r = self.renderer.write();
        match self.texture_id {
            Some(id) => r.update_egui_texture_from_wgpu_texture(
                &self.device,
                &resolve_view,
                wgpu::FilterMode::Linear,
                id,
            ),
            None => {
                self.texture_id = Some(r.register_native_texture(
                    &self.device,
                    &resolve_view,
                    wgpu::FilterMode::Linear,
                ))
            }
        }
        self.texture_size = size;
        self.target = Some(Target {
            size,
            msaa: msaa.create_view(&Default::default()),
            depth: depth.create_view(&Default::default()),
            resolve,
            resolve_view,
        });
    }

    /// Renders `scene` at `size` pixels into the offscreen target.
    pub fn render(&mut self, size: [u32; 2], scene: &Scene) {
        self.ensure_target(size);
        let Some(target) = &self.target else { return };
        let u = Uniforms {
            clip_from_world: scene.clip_from_world.to_cols_array_2d(),
            eye: scene.eye.extend(1.0).to_array(),
            mode: [scene.mode, 0, 0, 0],
        };
        self.queue
            .write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        let backdrop = scene
            .backdrop
            .and_then(|d| self.backdrop.prepare(&self.queue, d, scene.background));
        let buffer = |data: &[u8], usage| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("phrit viewport data"),
                    contents: data,
                    usage,
                })
        };
        let mesh = (!scene.triangles.is_empty() && !scene.vertices.is_empty()).then(|| {
            (
                buffer(
                    bytemuck::cast_slice(scene.vertices),
                    wgpu::BufferUsages::VERTEX,
                ),
                buffer(
                    bytemuck::cast_slice(scene.triangles),
                    wgpu::BufferUsages::INDEX,
                ),
            )
        });
        let lines = (!scene.lines.is_empty()).then(|| {
            buffer(
                bytemuck::cast_slice(scene.lines),
                wgpu::BufferUsages::VERTEX,
            )
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("phrit viewport"),
            });
        {
            let [r, g, b] = scene.background;
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("phrit viewport"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.msaa,
                    depth_slice: None,
                    resolve_target: Some(&target.resolve_view),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                        store: wgpu::StoreOp::Discard,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &target.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if let Some(group) = backdrop {
                self.backdrop.draw(&mut pass, group);
            }
            pass.set_bind_group(0, &self.bind_group, &[]);
            if let Some((vb, ib)) = &mesh {
                pass.set_pipeline(&self.mesh_pipeline);
                pass.set_vertex_buffer(0, vb.slice(..));
                pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..(scene.triangles.len() * 3) as u32, 0, 0..1);
            }
            if let Some(lb) = &lines {
                pass.set_pipeline(&self.line_pipeline);
                pass.set_vertex_buffer(0, lb.slice(..));
                pass.draw(0..scene.lines.len() as u32, 0..1);
            }
        }
        self.queue.submit([enc.finish()]);
    }

    /// The size of the last rendered image.
    pub fn size(&self) -> [u32; 2] {
        self.texture_size
    }

    /// Reads the last rendered image back (RGBA8, sRGB).
    pub fn read_image(&self) -> Option<image::RgbaImage> {
        let target = self.target.as_ref()?;
        let [w, h] = target.size;
        let row = (w * 4).div_ceil(256) * 256;
        let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("phrit readback"),
            size: (row * h) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &target.resolve,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buf,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([enc.finish()]);
        let slice = buf.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device.poll(wgpu::PollType::wait_indefinitely()).ok()?;
        rx.recv().ok()?.ok()?;
        let data = slice.get_mapped_range().ok()?;
        let mut img = image::RgbaImage::new(w, h);
        for y in 0..h {
            let src = &data[(y * row) as usize..(y * row + w * 4) as usize];
            img.as_mut()[(y * w * 4) as usize..((y + 1) * w * 4) as usize].copy_from_slice(src);
        }
        Some(img)
    }
}
