//! Lines over the mesh, in the mesh's render pass (so they are depth-tested
//! against it): the wireframe, and coloured segments for normals, light
//! gizmos and the lighting inspector (`overlay.wgsl`).

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use crate::{DEPTH_FORMAT, GpuError};

/// One end of an overlay segment: a world-space point and its colour.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    /// World-space position.
    pub position: [f32; 3],
    /// RGBA, 8 bits per channel (alpha is ignored: lines are opaque).
    pub color: [u8; 4],
}

/// The uniform block (`OverlayGlobals` in overlay.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct OverlayGlobals {
    mvp: [[f32; 4]; 4],
    color: [f32; 4],
    params: [f32; 4],
}

/// A mesh's edges in GPU buffers: its positions (model space) and the edge
/// list, two indices per edge.
pub struct Wireframe {
    positions: wgpu::Buffer,
    edges: wgpu::Buffer,
    count: u32,
}

impl Wireframe {
    /// Uploads positions and an edge list (pairs of indices into them).
    ///
    /// # Errors
    /// [`GpuError::Unsupported`] when the buffers exceed the device's limits.
    pub fn upload(
        device: &wgpu::Device,
        positions: &[Vec3],
        edges: &[u32],
    ) -> Result<Wireframe, GpuError> {
        let max = device.limits().max_buffer_size;
        let bytes = (positions.len() * 12).max(edges.len() * 4) as u64;
        if bytes > max {
            return Err(GpuError::Unsupported(format!(
                "a wireframe of {bytes} bytes (the device allows {max})"
            )));
        }
        let make = |contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("wireframe"),
                contents,
                usage,
            })
        };
        let pos: &[u8] = if positions.is_empty() {
            &[0; 12]
        } else {
            bytemuck::cast_slice(positions)
        };
        let idx: &[u8] = if edges.is_empty() {
            &[0; 8]
        } else {
            bytemuck::cast_slice(edges)
        };
        Ok(Wireframe {
            positions: make(pos, wgpu::BufferUsages::VERTEX),
            edges: make(idx, wgpu::BufferUsages::INDEX),
            count: u32::try_from(edges.len() & !1)
                .map_err(|_| GpuError::Unsupported("more than 2^32 edge indices".into()))?,
        })
    }
}

/// Coloured segments in a GPU buffer (a line list: two vertices each).
pub struct Lines {
    vertices: wgpu::Buffer,
    count: u32,
}

impl Lines {
    /// Uploads a line list: vertices 0-1, 2-3 and so on are the segments.
    #[must_use]
    pub fn upload(device: &wgpu::Device, vertices: &[LineVertex]) -> Lines {
        let zero = [LineVertex::zeroed(); 2];
        let data = if vertices.is_empty() {
            &zero[..]
        } else {
            vertices
        };
        Lines {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("lines"),
                contents: bytemuck::cast_slice(data),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            count: u32::try_from(vertices.len() & !1).unwrap_or(!1),
        }
    }

    /// How many segments.
    #[must_use]
    pub fn segments(&self) -> u32 {
        self.count / 2
    }
}

/// What to draw over the mesh in one frame.
#[derive(Default)]
pub struct Overlay<'a> {
    /// The wireframe, in the mesh's model space, and its colour (linear RGB).
    pub wire: Option<(&'a Wireframe, Vec3)>,
    /// Segments hidden where the mesh is in front of them (normals).
    pub lines: Vec<&'a Lines>,
    /// Segments drawn over everything (gizmos, the inspector's vectors).
    pub on_top: Vec<&'a Lines>,
}

/// The overlay pipelines for one colour format.
pub(crate) struct OverlayPipelines {
    layout: wgpu::BindGroupLayout,
    wire: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    on_top: wgpu::RenderPipeline,
}

impl OverlayPipelines {
    pub(crate) fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> OverlayPipelines {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("overlay.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("overlay.wgsl").into()),
        });
        let layout = crate::uniform_layout(device, "overlay", wgpu::ShaderStages::VERTEX);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("overlay"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let wire_attrs = wgpu::vertex_attr_array![0 => Float32x3];
        let line_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Unorm8x4];
        let make = |vs: &str, stride: u64, attrs: &[wgpu::VertexAttribute], test: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("overlay"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: stride,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: attrs,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::LineList,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(false),
                    depth_compare: Some(if test {
                        wgpu::CompareFunction::LessEqual
                    } else {
                        wgpu::CompareFunction::Always
                    }),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_line"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        OverlayPipelines {
            wire: make("vs_wire", 12, &wire_attrs, true),
            lines: make(
                "vs_lines",
                std::mem::size_of::<LineVertex>() as u64,
                &line_attrs,
                true,
            ),
            on_top: make(
                "vs_lines",
                std::mem::size_of::<LineVertex>() as u64,
                &line_attrs,
                false,
            ),
            layout,
        }
    }

    fn bind(
        &self,
        device: &wgpu::Device,
        mvp: Mat4,
        color: Vec3,
        pull: f32,
        clamp: bool,
    ) -> wgpu::BindGroup {
        let g = OverlayGlobals {
            mvp: mvp.to_cols_array_2d(),
            color: [color.x, color.y, color.z, 1.0],
            params: [pull, f32::from(u8::from(clamp)), 0.0, 0.0],
        };
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("overlay globals"),
            contents: bytemuck::bytes_of(&g),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("overlay"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        })
    }

    /// Records the overlay into the mesh's pass. `view_proj` carries world
    /// space to clip space, `model` the mesh's space to the world.
    pub(crate) fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        overlay: &Overlay<'_>,
        view_proj: Mat4,
        model: Mat4,
    ) {
        if let Some((wire, color)) = overlay.wire
            && wire.count > 0
        {
            let bind = self.bind(device, view_proj * model, color, 4e-4, false);
            pass.set_pipeline(&self.wire);
            pass.set_bind_group(0, &bind, &[]);
            pass.set_vertex_buffer(0, wire.positions.slice(..));
            pass.set_index_buffer(wire.edges.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..wire.count, 0, 0..1);
        }
        let tested = self.bind(device, view_proj, Vec3::ONE, 2e-4, false);
        let top = self.bind(device, view_proj, Vec3::ONE, 0.0, true);
        for (lines, pipeline, bind) in overlay
            .lines
            .iter()
            .map(|l| (l, &self.lines, &tested))
            .chain(overlay.on_top.iter().map(|l| (l, &self.on_top, &top)))
        {
            if lines.count == 0 {
                continue;
            }
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind, &[]);
            pass.set_vertex_buffer(0, lines.vertices.slice(..));
            pass.draw(0..lines.count, 0..1);
        }
    }
}
