//! The viewport's backdrop primitive: the photo view's picture as one textured rectangle drawn
//! first in the viewport's pass, without depth (`shaders/backdrop.wgsl`). The pipeline,
//! uniform buffer and sampler are built once with the viewport; the picture is uploaded once
//! per picture; each frame only writes its rectangle and opacity. [`super::viewport`] owns it.

use bytemuck::{Pod, Zeroable};
use eframe::egui_wgpu::wgpu;
use wgpu::util::DeviceExt;

/// The backdrop shader's uniforms. Keep in sync with `shaders/backdrop.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct BackdropUniforms {
    /// The picture's rectangle in NDC: x0, y0 (bottom-left), x1, y1 (top-right).
    rect: [f32; 4],
    /// The background colour (linear RGB) and, in w, the picture's opacity.
    background: [f32; 4],
}

/// Where and how to draw the uploaded picture behind the mesh this frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BackdropDraw {
    /// Half extents of the picture's centred rectangle in normalised device coordinates
    /// ([`crate::camera::orbit::letterbox`]).
    pub half: glam::Vec2,
    /// Its opacity over the background (0..1).
    pub opacity: f32,
}

/// The backdrop's GPU resources.
pub(super) struct BackdropPass {
    pipeline: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    sampler: wgpu::Sampler,
    /// The uploaded picture's bind group (`None` until [`BackdropPass::set_image`]).
    bind_group: Option<wgpu::BindGroup>,
}

impl BackdropPass {
    /// The pipeline (for the viewport's `layout`, targets and sample count), its uniform
    /// buffer and its sampler.
    pub(super) fn new(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        depth_format: wgpu::TextureFormat,
        color_format: wgpu::TextureFormat,
        samples: u32,
    ) -> BackdropPass {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("phrit backdrop.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/backdrop.wgsl").into()),
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("vs_backdrop"),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_backdrop"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            // Behind everything: no depth written, none tested.
            depth_stencil: Some(wgpu::DepthStencilState {
                format: depth_format,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: samples,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_backdrop"),
                compilation_options: Default::default(),
                targets: &[Some(color_format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("phrit backdrop uniforms"),
            size: std::mem::size_of::<BackdropUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("phrit backdrop"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        BackdropPass {
            pipeline,
            uniforms,
            sampler,
            bind_group: None,
        }
    }

    /// Uploads `image` (bind group `layout`, the viewport's), or drops the picture.
    pub(super) fn set_image(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layout: &wgpu::BindGroupLayout,
        image: Option<&image::RgbImage>,
    ) {
        self.bind_group = image.map(|img| {
            let rgba = image::DynamicImage::ImageRgb8(img.clone()).to_rgba8();
            texture_bind_group(device, queue, layout, &self.uniforms, &self.sampler, &rgba)
        });
    }

    /// Writes this frame's rectangle, opacity and `background`; the bind group to draw with,
    /// or `None` without a picture.
    pub(super) fn prepare(
        &self,
        queue: &wgpu::Queue,
        draw: BackdropDraw,
        background: [f64; 3],
    ) -> Option<&wgpu::BindGroup> {
        let group = self.bind_group.as_ref()?;
        let [r, g, b] = background.map(|c| c as f32);
        let u = BackdropUniforms {
            rect: [-draw.half.x, -draw.half.y, draw.half.x, draw.half.y],
            background: [r, g, b, draw.opacity.clamp(0.0, 1.0)],
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        Some(group)
    }

    /// Draws the picture (`group`, from [`Self::prepare`]) into `pass`.
    pub(super) fn draw(&self, pass: &mut wgpu::RenderPass<'_>, group: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..6, 0..1);
    }
}

/// A bind group of `layout`: `uniforms`, `image` as an sRGB texture, and `sampler`.
pub(super) fn texture_bind_group(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    sampler: &wgpu::Sampler,
    image: &image::RgbaImage,
) -> wgpu::BindGroup {
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some("phrit albedo"),
            size: wgpu::Extent3d {
                width: image.width().max(1),
                height: image.height().max(1),
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        image.as_raw(),
    );
    let view = texture.create_view(&Default::default());
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("phrit viewport"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}
