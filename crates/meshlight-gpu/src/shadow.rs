//! Shadow maps on the GPU: the CPU rasterizer's maps (`meshlight_raster`'s
//! `shadow` module) drawn into the layers of one depth texture array, and
//! looked up in `shading.wgsl` (`shadow_visibility`) with a comparison
//! sampler, texel for texel as the CPU does.
//!
//! Every map's frame (its matrices, texel size and source) comes from
//! [`ShadowFrame::for_light`], so both renderers look from the same place;
//! the depth pass is a vertex-only pipeline that draws the casters (the
//! first [`Shadows::casters`] triangles, their back faces skipped when
//! [`Shadows::closed`]).

use bytemuck::{Pod, Zeroable};
use glam::Mat4;
use meshlight_raster::{RenderSettings, ShadowFrame, ShadowSource, ShadowTexel, Shadows};
use wgpu::util::DeviceExt;

use crate::{DEPTH_FORMAT, GpuError, GpuMesh, MAX_LIGHTS};

/// The most map faces one frame takes: a cube for every light.
pub(crate) const MAX_FACES: usize = 6 * MAX_LIGHTS;

/// One light's map as `shadow_visibility` reads it (`ShadowLight` in
/// shading.wgsl; 48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct ShadowLight {
    /// x: its first layer; y: 1 for a cube; z: the filter radius; w: 1 when
    /// the bias is fixed.
    info: [u32; 4],
    /// x: the texel's world size (fixed), or its size at distance 1; y: 1
    /// when it grows with distance; z: the fixed bias in texels; w: the
    /// map's side in texels.
    params: [f32; 4],
    /// xyz: the unit source vector (w = 0) or the light's position (w = 1).
    source: [f32; 4],
}

/// The uniform block of group 1 (`ShadowGlobals` in shading.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct ShadowGlobals {
    lights: [ShadowLight; MAX_LIGHTS],
    /// World to light clip space, per layer.
    faces: [[[f32; 4]; 4]; MAX_FACES],
}

/// The depth texture array the maps are drawn into, kept between frames of
/// the same size and layer count (a window draws one every frame).
struct MapTexture {
    size: u32,
    layers: u32,
    array: wgpu::TextureView,
    layer_views: Vec<wgpu::TextureView>,
}

/// What the shadow passes need, built once per set of pipelines.
pub(crate) struct ShadowPipelines {
    /// Group 1 of every mesh pipeline: the maps, the comparison sampler and
    /// [`ShadowGlobals`].
    pub(crate) layout: wgpu::BindGroupLayout,
    depth_layout: wgpu::BindGroupLayout,
    depth_pipeline_layout: wgpu::PipelineLayout,
    depth_shader: wgpu::ShaderModule,
    sampler: wgpu::Sampler,
    /// Depth pipelines by (vertex stride, cull).
    depth_pipelines: std::sync::Mutex<std::collections::HashMap<(u64, bool), wgpu::RenderPipeline>>,
    maps: std::sync::Mutex<Option<MapTexture>>,
    /// Group 1 for a frame without shadows (a one-texel map, no lights).
    empty: wgpu::BindGroup,
}

/// A frame's shadows, ready for the mesh pass.
pub(crate) struct FrameShadows {
    /// Group 1 for the mesh pass.
    pub(crate) bind: wgpu::BindGroup,
    /// Per light: whether it has a map.
    pub(crate) shadowed: Vec<bool>,
}

fn map_texture(device: &wgpu::Device, size: u32, layers: u32) -> MapTexture {
    // OpenGL fixes a texture's kind when it is made, from its shape: one
    // layer makes a plain 2-D texture, a square one of 6k layers a cube map
    // (wgpu's rule), and the shader's array of maps then reads either as
    // zeros (everything in shadow). An unused layer more keeps it an array.
    let gl = device.adapter_info().backend == wgpu::Backend::Gl;
    let allocated = if gl && (layers == 1 || layers.is_multiple_of(6)) {
        layers + 1
    } else {
        layers
    };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("shadow maps"),
        size: wgpu::Extent3d {
            width: size,
            height: size,
            depth_or_array_layers: allocated,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: DEPTH_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let array = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("shadow maps"),
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        array_layer_count: Some(allocated),
        ..Default::default()
    });
    let layer_views = (0..layers)
        .map(|k| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("shadow map face"),
                dimension: Some(wgpu::TextureViewDimension::D2),
                base_array_layer: k,
                array_layer_count: Some(1),
                ..Default::default()
            })
        })
        .collect();
    MapTexture {
        size,
        layers,
        array,
        layer_views,
    }
}

impl ShadowPipelines {
    pub(crate) fn new(device: &wgpu::Device) -> ShadowPipelines {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadows"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
                crate::uniform_entry(2, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let depth_layout = crate::uniform_layout(device, "shadow face", wgpu::ShaderStages::VERTEX);
        let depth_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("shadow depth"),
                bind_group_layouts: &[Some(&depth_layout)],
                immediate_size: 0,
            });
        let depth_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shadow.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shadow.wgsl").into()),
        });
        // Nearest texel, compared as the CPU does: lit when the point's
        // depth is at most the map's. Out-of-map taps are handled in the
        // shader (they count as lit).
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow compare"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let none = map_texture(device, 1, 1);
        let empty = bind_group(
            device,
            &layout,
            &none.array,
            &sampler,
            &ShadowGlobals::zeroed(),
        );
        ShadowPipelines {
            layout,
            depth_layout,
            depth_pipeline_layout,
            depth_shader,
            sampler,
            depth_pipelines: std::sync::Mutex::default(),
            maps: std::sync::Mutex::default(),
            empty,
        }
    }

    /// Group 1 for a frame without shadows.
    pub(crate) fn empty(&self) -> &wgpu::BindGroup {
        &self.empty
    }

    /// Lets the maps' texture go (an offscreen frame keeps nothing).
    pub(crate) fn release(&self) {
        *self
            .maps
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = None;
    }

    fn depth_pipeline(
        &self,
        device: &wgpu::Device,
        stride: u64,
        cull: bool,
    ) -> wgpu::RenderPipeline {
        let mut cache = self
            .depth_pipelines
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        cache
            .entry((stride, cull))
            .or_insert_with(|| {
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("shadow depth"),
                    layout: Some(&self.depth_pipeline_layout),
                    vertex: wgpu::VertexState {
                        module: &self.depth_shader,
                        entry_point: Some("vs_depth"),
                        compilation_options: Default::default(),
                        buffers: &[Some(wgpu::VertexBufferLayout {
                            array_stride: stride,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
                        })],
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        front_face: wgpu::FrontFace::Ccw,
                        cull_mode: cull.then_some(wgpu::Face::Back),
                        ..Default::default()
                    },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: DEPTH_FORMAT,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(wgpu::CompareFunction::Less),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: Default::default(),
                    fragment: None,
                    multiview_mask: None,
                    cache: None,
                })
            })
            .clone()
    }

    /// Draws every shadowed light's map of `mesh` into `encoder` (before the
    /// mesh pass) and returns group 1 for it; `None` when no light casts
    /// shadows.
    ///
    /// # Errors
    /// [`GpuError::Unsupported`] when the maps do not fit the device.
    pub(crate) fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        mesh: &GpuMesh,
        s: &RenderSettings,
    ) -> Result<Option<FrameShadows>, GpuError> {
        let Some(sh) = s.shadows.as_ref() else {
            return Ok(None);
        };
        let frames: Vec<Option<ShadowFrame>> = s
            .lights
            .iter()
            .enumerate()
            .map(|(k, l)| {
                if sh.casting.get(k).copied().unwrap_or(false) {
                    ShadowFrame::for_light(l, sh)
                } else {
                    None
                }
            })
            .collect();
        let layers: usize = frames.iter().flatten().map(|f| f.faces.len()).sum();
        if layers == 0 {
            return Ok(None);
        }
        let size = sh.map_size.max(1);
        let limits = device.limits();
        if size > limits.max_texture_dimension_2d || layers as u32 > limits.max_texture_array_layers
        {
            return Err(GpuError::Unsupported(format!(
                "{layers} shadow maps of {size}x{size} (the device allows {} layers of {} per side)",
                limits.max_texture_array_layers, limits.max_texture_dimension_2d
            )));
        }
        let mut globals = ShadowGlobals::zeroed();
        let mut layer = 0usize;
        let mut faces: Vec<Mat4> = Vec::with_capacity(layers);
        for (k, f) in frames.iter().enumerate() {
            let Some(f) = f else { continue };
            globals.lights[k] = light_entry(f, sh, layer as u32, size);
            for &vp in &f.faces {
                globals.faces[layer] = vp.to_cols_array_2d();
                faces.push(vp);
                layer += 1;
            }
        }
        let mut maps = self
            .maps
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if !maps
            .as_ref()
            .is_some_and(|m| m.size == size && m.layers == layers as u32)
        {
            *maps = Some(map_texture(device, size, layers as u32));
        }
        let Some(maps) = maps.as_ref() else {
            return Ok(None);
        };
        let pipeline = self.depth_pipeline(device, mesh.stride(), sh.closed);
        let casters = (sh.casters.saturating_mul(3) as u64).min(u64::from(mesh.index_count)) as u32;
        for (vp, view) in faces.iter().zip(&maps.layer_views) {
            let matrix = (*vp * s.model).to_cols_array_2d();
            let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("shadow face"),
                contents: bytemuck::bytes_of(&matrix),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("shadow face"),
                layout: &self.depth_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                }],
            });
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow depth"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if casters > 0 {
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..casters, 0, 0..1);
            }
        }
        let bind = bind_group(device, &self.layout, &maps.array, &self.sampler, &globals);
        Ok(Some(FrameShadows {
            bind,
            shadowed: frames.iter().map(Option::is_some).collect(),
        }))
    }
}

fn light_entry(f: &ShadowFrame, sh: &Shadows, first_layer: u32, size: u32) -> ShadowLight {
    let (texel, grows) = match f.texel {
        ShadowTexel::Fixed(t) => (t, 0.0),
        ShadowTexel::Distance { k, .. } => (k, 1.0),
    };
    let source = match f.source {
        ShadowSource::Direction(d) => [d.x, d.y, d.z, 0.0],
        ShadowSource::Position(p) => [p.x, p.y, p.z, 1.0],
    };
    ShadowLight {
        info: [
            first_layer,
            u32::from(f.cube),
            sh.softness.min(64),
            u32::from(sh.bias.is_some()),
        ],
        params: [texel, grows, sh.bias.unwrap_or(0.0), size as f32],
        source,
    }
}

fn bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    maps: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
    globals: &ShadowGlobals,
) -> wgpu::BindGroup {
    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("shadow globals"),
        contents: bytemuck::bytes_of(globals),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("shadows"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(maps),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: uniform.as_entire_binding(),
            },
        ],
    })
}
