//! Eye-dome lighting on the GPU (`edl.wgsl`): the points are drawn into an
//! offscreen colour and depth target of this module's, then one full-screen
//! pass shades the caller's target from them, writes the points' depths into
//! the caller's depth buffer (for the overlays after it) and applies the
//! output gamma. The offsets, the depth conversion and the scale are
//! meshlight-raster's, so both renderers shade alike.

use bytemuck::{Pod, Zeroable};
use meshlight_raster::{EDL_SCALE, RenderSettings, edl};
use wgpu::util::DeviceExt;

use crate::DEPTH_FORMAT;

/// The uniform block (`EdlGlobals` in edl.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct EdlGlobals {
    offsets: [[i32; 4]; 4],
    terms: [f32; 4],
    params: [f32; 4],
    viewport: [f32; 4],
}

/// The offscreen target the points are drawn into, kept between frames.
struct Targets {
    size: (u32, u32),
    color: wgpu::TextureView,
    depth: wgpu::TextureView,
}

/// The pass, its pipeline per output format, and the last frame's targets.
pub(crate) struct EdlPipelines {
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    /// Nearest, clamped: the depth read at texel centres.
    sampler: wgpu::Sampler,
    /// The format the points are drawn in: linear float.
    pub(crate) format: wgpu::TextureFormat,
    /// The caller's colour target's format.
    target: wgpu::TextureFormat,
    pipeline: std::sync::Mutex<Option<wgpu::RenderPipeline>>,
    targets: std::sync::Mutex<Option<Targets>>,
}

/// The views the points pass draws into.
pub(crate) struct Frame {
    pub(crate) color: wgpu::TextureView,
    pub(crate) depth: wgpu::TextureView,
}

impl EdlPipelines {
    /// The pass for points drawn in `format` (a linear float format) into
    /// targets of format `target`.
    pub(crate) fn new(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        target: wgpu::TextureFormat,
    ) -> EdlPipelines {
        let texture = |binding, sample_type| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type,
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("edl"),
            entries: &[
                crate::uniform_entry(0, wgpu::ShaderStages::FRAGMENT),
                texture(1, wgpu::TextureSampleType::Float { filterable: false }),
                texture(2, wgpu::TextureSampleType::Float { filterable: false }),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::NonFiltering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("edl"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("edl.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("edl.wgsl").into()),
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("edl"),
            ..Default::default()
        });
        EdlPipelines {
            layout,
            pipeline_layout,
            module,
            sampler,
            format,
            target,
            pipeline: std::sync::Mutex::default(),
            targets: std::sync::Mutex::default(),
        }
    }

    /// The offscreen views for a target of `size` pixels, made when the size
    /// changes.
    pub(crate) fn frame(&self, device: &wgpu::Device, size: (u32, u32)) -> Frame {
        let mut t = self
            .targets
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if t.as_ref().is_none_or(|t| t.size != size) {
            let make = |format| {
                device
                    .create_texture(&wgpu::TextureDescriptor {
                        label: Some("edl"),
                        size: wgpu::Extent3d {
                            width: size.0.max(1),
                            height: size.1.max(1),
                            depth_or_array_layers: 1,
                        },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                            | wgpu::TextureUsages::TEXTURE_BINDING,
                        view_formats: &[],
                    })
                    .create_view(&Default::default())
            };
            *t = Some(Targets {
                size,
                color: make(self.format),
                depth: make(DEPTH_FORMAT),
            });
        }
        let t = t.as_ref().expect("just made");
        Frame {
            color: t.color.clone(),
            depth: t.depth.clone(),
        }
    }

    /// Frees the offscreen target (a one-off render).
    pub(crate) fn release(&self) {
        *self
            .targets
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = None;
    }

    fn pipeline(&self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        let mut cache = self
            .pipeline
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(p) = cache.as_ref() {
            return p.clone();
        }
        let p = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("edl"),
            layout: Some(&self.pipeline_layout),
            vertex: wgpu::VertexState {
                module: &self.module,
                entry_point: Some("vs_edl"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &self.module,
                entry_point: Some("fs_edl"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: self.target,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        *cache = Some(p.clone());
        p
    }

    /// Draws the shaded points of `frame` into `pass` (a pass on the
    /// caller's target with a depth attachment), in `viewport`; `gamma`:
    /// the inverse gamma to apply, if the shader applies it.
    pub(crate) fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        frame: &Frame,
        s: &RenderSettings,
        viewport: [f32; 4],
        gamma: Option<f32>,
    ) {
        let Some(e) = s.edl else {
            return;
        };
        let aspect = viewport[2] / viewport[3].max(1.0);
        let samples = viewport[3] / s.height.max(1) as f32;
        let o = edl::offsets(e.radius * samples);
        let globals = EdlGlobals {
            offsets: std::array::from_fn(|i| {
                [o[2 * i][0], o[2 * i][1], o[2 * i + 1][0], o[2 * i + 1][1]]
            }),
            terms: edl::depth_terms(&s.camera.projection_matrix(aspect)),
            params: [
                EDL_SCALE * e.strength,
                gamma.unwrap_or(1.0),
                f32::from(u8::from(gamma.is_some())),
                0.0,
            ],
            viewport,
        };
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("edl"),
            contents: bytemuck::bytes_of(&globals),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("edl"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&frame.color),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&frame.depth),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        pass.set_pipeline(&self.pipeline(device));
        pass.set_bind_group(0, &bind, &[]);
        pass.draw(0..3, 0..1);
    }
}
