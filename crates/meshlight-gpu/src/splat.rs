//! 3D Gaussian splats on the GPU (`splat.wgsl`): the scene uploaded once
//! ([`GpuSplats::upload`]: each splat's mean, opacity and 3-D covariance as
//! floats, its SH coefficients as half floats), drawn as instanced quads in
//! an order sorted on the CPU ([`meshlight_splat::depth_order`]) and
//! uploaded apart ([`GpuSplats::set_order`]), so a viewer can sort off the
//! frame path and draw the last order meanwhile. The target must be
//! blendable and keep alpha (`Rgba16Float`): the quads blend front to back
//! into transparent black, and the background goes behind what alpha is
//! left when the image is resolved (or composited).

use bytemuck::{Pod, Zeroable};
use glam::{Vec3, Vec4};
use meshlight_splat::{Gaussians, Projection2};
use rayon::prelude::*;
use wgpu::util::DeviceExt;

use crate::GpuError;

/// The format splats are blended into.
pub const SPLAT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// A splat scene on the GPU, with the order it is drawn in.
pub struct GpuSplats {
    splats: wgpu::Buffer,
    sh: wgpu::Buffer,
    order: wgpu::Buffer,
    /// How many of `order` are drawn.
    drawn: u32,
    count: u32,
    degree: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct ViewUniform {
    rows: [[f32; 4]; 3],
    offset: [f32; 4],
    focal_center: [f32; 4],
    tan_size: [f32; 4],
    eye: [f32; 4],
    sh: [u32; 4],
}

/// Half floats a splat's SH take, rounded up to whole u32s.
fn sh_words(g: &Gaussians) -> usize {
    (3 * g.coefficients()).div_ceil(2)
}

/// Whether a device can draw splats: its vertex shaders read storage
/// buffers (WebGL2 and some GLES devices cannot; draw them with
/// `meshlight_splat::render` and [`write_splat_image`] there).
#[must_use]
pub fn splats_supported(device: &wgpu::Device) -> bool {
    let l = device.limits();
    l.max_storage_buffers_per_shader_stage >= 3 && l.max_storage_buffer_binding_size > 0
}

/// Writes a CPU splat image (drawn over black: colour and transmittance)
/// into a [`SPLAT_FORMAT`] texture of its size, as the GPU pass would have
/// left it (alpha is 1 - transmittance), for [`SplatComposite`].
pub fn write_splat_image(
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    image: &meshlight_splat::SplatImage,
) {
    let texels: Vec<u16> = image
        .rgb
        .iter()
        .zip(&image.transmittance)
        .flat_map(|(c, t)| [c.x, c.y, c.z, 1.0 - t].map(|v| half::f16::from_f32(v).to_bits()))
        .collect();
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        bytemuck::cast_slice(&texels),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(8 * image.width),
            rows_per_image: Some(image.height),
        },
        wgpu::Extent3d {
            width: image.width,
            height: image.height,
            depth_or_array_layers: 1,
        },
    );
}

impl GpuSplats {
    /// Uploads a scene; nothing is drawn until [`GpuSplats::set_order`].
    ///
    /// # Errors
    /// [`GpuError::Unsupported`] when a buffer is larger than the device
    /// allows.
    pub fn upload(device: &wgpu::Device, g: &Gaussians) -> Result<GpuSplats, GpuError> {
        let n = g.len();
        let words = sh_words(g);
        let limit = device.limits().max_storage_buffer_binding_size;
        let need = (n as u64 * 48).max(n as u64 * words as u64 * 4);
        if need > limit {
            return Err(GpuError::Unsupported(format!(
                "{n} splats take a {need}-byte buffer; the device binds at most {limit}"
            )));
        }
        let mut base = vec![[0f32; 12]; n.max(1)];
        base.par_iter_mut()
            .zip(0..n)
            .with_min_len(1 << 12)
            .for_each(|(row, i)| {
                let m = g.means[i];
                let s = meshlight_splat::covariance(g.scales[i], g.rotations[i]);
                let (c0, c1, c2) = (s.x_axis, s.y_axis, s.z_axis);
                *row = [
                    m.x,
                    m.y,
                    m.z,
                    g.opacities[i],
                    c0.x,
                    c1.x,
                    c2.x,
                    c1.y,
                    c2.y,
                    c2.z,
                    0.0,
                    0.0,
                ];
            });
        let k = g.coefficients();
        let mut sh = vec![0u32; (n * words).max(1)];
        sh.par_chunks_mut(words.max(1))
            .zip(0..n)
            .with_min_len(1 << 10)
            .for_each(|(out, i)| {
                let half = |m: usize| {
                    let (c, j) = (m / k, m % k);
                    u32::from(half::f16::from_f32(g.sh[c * k + j][i]).to_bits())
                };
                for (w, o) in out.iter_mut().enumerate() {
                    let lo = half(2 * w);
                    let hi = if 2 * w + 1 < 3 * k {
                        half(2 * w + 1)
                    } else {
                        0
                    };
                    *o = lo | (hi << 16);
                }
            });
        let storage = |label: &str, bytes: &[u8], copy: bool| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: if copy {
                    wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST
                } else {
                    wgpu::BufferUsages::STORAGE
                },
            })
        };
        let splats = storage("splats", bytemuck::cast_slice(&base), false);
        drop(base);
        let sh = storage("splat sh", bytemuck::cast_slice(&sh), false);
        let order = storage("splat order", &vec![0u8; 4 * n.max(1)], true);
        Ok(GpuSplats {
            splats,
            sh,
            order,
            drawn: 0,
            count: n as u32,
            degree: g.sh_degree,
        })
    }

    /// The order to draw in: splat indices, nearest first (those left out
    /// are not drawn).
    ///
    /// # Panics
    /// When `order` is longer than the scene.
    pub fn set_order(&mut self, queue: &wgpu::Queue, order: &[u32]) {
        assert!(
            order.len() <= self.count as usize,
            "more splats than the scene"
        );
        if !order.is_empty() {
            queue.write_buffer(&self.order, 0, bytemuck::cast_slice(order));
        }
        self.drawn = order.len() as u32;
    }

    /// How many splats the scene has.
    #[must_use]
    pub fn len(&self) -> u32 {
        self.count
    }

    /// Whether it has none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Bytes on the GPU.
    #[must_use]
    pub fn bytes(&self) -> u64 {
        self.splats.size() + self.sh.size() + self.order.size()
    }
}

/// The splat pipeline for one target format.
pub struct SplatPipeline {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
}

impl SplatPipeline {
    /// The pipeline drawing into `format` (blendable, with alpha).
    #[must_use]
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> SplatPipeline {
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX,
            ty,
            count: None,
        };
        let storage = wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("splats"),
            entries: &[
                entry(
                    0,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                entry(1, storage),
                entry(2, storage),
                entry(3, storage),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("splats"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("splat.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("splat.wgsl").into()),
        });
        // Front to back, "under": colour += src (1 - dst alpha), and alpha alike.
        let under = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("splats"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_splat"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_splat"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: Some(wgpu::BlendState {
                        color: under,
                        alpha: under,
                    }),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleStrip,
                ..Default::default()
            },
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        SplatPipeline { layout, pipeline }
    }

    /// Records the splats' pass into `target` (cleared to transparent
    /// black), as `proj` sees them on a target of `size` pixels.
    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size: (u32, u32),
        splats: &GpuSplats,
        proj: &Projection2,
    ) {
        let r = proj.rotation.transpose();
        let row = |v: Vec3| Vec4::from((v, 0.0)).to_array();
        let k = meshlight_splat::sh::coefficients(splats.degree) as u32;
        let uniform = ViewUniform {
            rows: [row(r.x_axis), row(r.y_axis), row(r.z_axis)],
            offset: Vec4::from((proj.offset, proj.near)).to_array(),
            focal_center: [proj.focal.x, proj.focal.y, proj.center.x, proj.center.y],
            tan_size: [
                proj.tan_half_fov.x,
                proj.tan_half_fov.y,
                size.0 as f32,
                size.1 as f32,
            ],
            eye: Vec4::from((proj.eye, if proj.orthographic { 1.0 } else { 0.0 })).to_array(),
            sh: [splats.degree, k, (3 * k).div_ceil(2), 0],
        };
        let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("splat view"),
            contents: bytemuck::bytes_of(&uniform),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("splats"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: ubuf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: splats.splats.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: splats.sh.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: splats.order.as_entire_binding(),
                },
            ],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("splats"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if splats.drawn > 0 {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.draw(0..4, 0..splats.drawn);
        }
    }
}

/// Puts a splat target ([`SPLAT_FORMAT`], blended into transparent black)
/// over a background into a view's rectangle of another target (a
/// window's surface): colour + (1 - alpha) background, no gamma (as the
/// CPU splat renderer's image).
pub struct SplatComposite {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
}

const COMPOSITE: &str = r"
@group(0) @binding(0) var splats: texture_2d<f32>;
// The view's origin in the target (x, y), and the background (rgb).
@group(0) @binding(1) var<uniform> params: array<vec4<f32>, 2>;

@vertex
fn vs_full(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_composite(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let at = vec2<i32>(floor(p.xy - params[0].xy));
    let s = textureLoad(splats, at, 0);
    return vec4<f32>(s.rgb + (1.0 - s.a) * params[1].rgb, 1.0);
}
";

impl SplatComposite {
    /// The composite pass drawing into `format`.
    #[must_use]
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> SplatComposite {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("splat composite"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("splat composite"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("splat composite"),
            source: wgpu::ShaderSource::Wgsl(COMPOSITE.into()),
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("splat composite"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_full"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_composite"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        SplatComposite { layout, pipeline }
    }

    /// Clears `target` to `background` and puts `splats` (the view's size)
    /// over it in `viewport` (x, y, width, height, pixels).
    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        splats: &wgpu::TextureView,
        viewport: [f32; 4],
        background: Vec3,
    ) {
        let params = [
            [viewport[0], viewport[1], 0.0, 0.0],
            Vec4::from((background, 1.0)).to_array(),
        ];
        let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("splat composite"),
            contents: bytemuck::cast_slice(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("splat composite"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(splats),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: ubuf.as_entire_binding(),
                },
            ],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("splat composite"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(crate::clear_color(background)),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_viewport(viewport[0], viewport[1], viewport[2], viewport[3], 0.0, 1.0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.draw(0..3, 0..1);
    }
}
