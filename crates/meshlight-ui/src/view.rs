//! The viewer's 3-D view on the GPU, for any front end: the mesh's buffers
//! for the viewer's current generation, its overlays, drawing a frame into
//! a colour target (a window's surface, a browser canvas's texture), and a
//! screenshot through the offscreen path.

use std::sync::Arc;

use anyhow::{Context, anyhow};
use glam::Vec3;
use meshlight_gpu::{GpuMesh, GpuRenderer, LineVertex, Lines, Overlay, Pipelines, Wireframe, wgpu};
use meshlight_viewer::{Segment, Viewer, normal_segments};

// The viewer caps the lights at what the GPU pipeline can draw.
const _: () = assert!(meshlight_viewer::MAX_LIGHTS == meshlight_gpu::MAX_LIGHTS);

/// The most normals the N overlay draws (every k-th beyond that).
const MAX_NORMAL_LINES: usize = 300_000;

/// The 3-D view's GPU state on one device.
pub struct ViewGpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipelines: Pipelines,
    offscreen: GpuRenderer,
    depth: Option<((u32, u32), wgpu::TextureView)>,
    /// The generation of the mesh the buffers below hold.
    generation: u64,
    smooth: Option<GpuMesh>,
    flat: Option<GpuMesh>,
    wire: Option<Wireframe>,
    /// The normals overlay: for flat shading or not, and its stride.
    normal_lines: Option<(bool, Lines, usize)>,
}

impl ViewGpu {
    /// The view on a device opened by the front end, drawing into targets
    /// of `format` (linear, not sRGB: the shader writes the equation's
    /// values with the scene's gamma, as `render` does).
    #[must_use]
    pub fn new(
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: wgpu::AdapterInfo,
        format: wgpu::TextureFormat,
    ) -> ViewGpu {
        ViewGpu {
            pipelines: Pipelines::new(&device, format, true),
            offscreen: GpuRenderer::with_device(device.clone(), queue.clone(), info),
            device,
            queue,
            depth: None,
            generation: 0,
            smooth: None,
            flat: None,
            wire: None,
            normal_lines: None,
        }
    }

    /// The device.
    #[must_use]
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    #[must_use]
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// How many normals the overlay skips between two it draws.
    #[must_use]
    pub fn normals_stride(&self) -> usize {
        self.normal_lines.as_ref().map_or(1, |n| n.2)
    }

    /// The wireframe and normals that are on and built, over the mesh.
    fn overlay(&self, wire: bool, normals: bool, background: Vec3) -> Overlay<'_> {
        let mut overlay = Overlay::default();
        if wire && let Some(w) = &self.wire {
            overlay.wire = Some((w, wire_color(background)));
        }
        if normals && let Some((_, l, _)) = &self.normal_lines {
            overlay.lines.push(l);
        }
        overlay
    }

    /// Uploads a finished wireframe edge list, if it is for the buffers held.
    pub fn upload_wire(&mut self, viewer: &mut Viewer, generation: u64, edges: &[u32]) {
        let Some(m) = &viewer.mesh else { return };
        if m.generation != generation || self.generation != generation {
            return;
        }
        match Wireframe::upload(&self.device, &m.loaded.prepared.tri.positions, edges) {
            Ok(w) => self.wire = Some(w),
            Err(e) => {
                viewer.show.wire = false;
                viewer.message = Some(format!("wireframe: {e}"));
            }
        }
    }

    /// Brings the GPU buffers up to the viewer's mesh and mode (starting the
    /// wireframe's edge job when it is shown and missing).
    pub fn sync(&mut self, viewer: &mut Viewer) -> anyhow::Result<()> {
        let Some(m) = &viewer.mesh else {
            return Ok(());
        };
        if self.generation != m.generation {
            self.generation = m.generation;
            self.smooth = None;
            self.flat = None;
            self.wire = None;
            self.normal_lines = None;
        }
        let prepared = &m.loaded.prepared;
        if let Some(why) = undrawable(prepared) {
            return Err(anyhow!(why));
        }
        if prepared.primitive == meshlight_pipeline::Primitive::Points {
            // Points take every shading mode alike: one buffer.
            if self.smooth.is_none() {
                let cloud = meshlight_pipeline::raster_points(prepared);
                self.smooth = Some(GpuMesh::upload_points(&self.device, &cloud)?);
            }
            return Ok(());
        }
        let flat = viewer.flat();
        let slot = if flat {
            &mut self.flat
        } else {
            &mut self.smooth
        };
        if slot.is_none() {
            let mesh = meshlight_pipeline::raster_mesh(prepared);
            if !flat && mesh.normals.is_none() {
                return Err(anyhow!("this mesh has no normals; use flat shading"));
            }
            *slot = Some(GpuMesh::upload(&self.device, &mesh, flat)?);
        }
        if viewer.show.wire && self.wire.is_none() && !viewer.jobs.wire {
            viewer.jobs.wire(
                m.generation,
                Arc::new(prepared.tri.indices.clone()),
                prepared.tri.source_face.clone().map(Arc::new),
            );
        }
        if viewer.show.normals
            && self
                .normal_lines
                .as_ref()
                .is_none_or(|(f, _, _)| *f != flat)
        {
            let (model, _, radius) = meshlight_pipeline::world_frame(prepared, &viewer.scene);
            let tri = &prepared.tri;
            let (points, normals): (Vec<Vec3>, Vec<Vec3>) = match (flat, &prepared.normals) {
                (false, Some(n)) => (tri.positions.clone(), n.clone()),
                _ => match &prepared.flat {
                    Some((n, c)) => (c.clone(), n.clone()),
                    None => tri
                        .triangles()
                        .iter()
                        .map(|t| {
                            let [a, b, c] = t.map(|i| tri.positions[i as usize]);
                            ((a + b + c) / 3.0, (b - a).cross(c - a))
                        })
                        .unzip(),
                },
            };
            let (segs, stride) = normal_segments(
                &points,
                &normals,
                model,
                0.02 * radius,
                MAX_NORMAL_LINES,
                [90, 160, 255, 255],
            );
            self.normal_lines = Some((
                flat,
                Lines::upload(&self.device, &line_vertices(&segs)),
                stride,
            ));
        }
        Ok(())
    }

    /// Records one frame of the 3-D view into `target` (`size` pixels):
    /// the viewer's mesh with its overlays and the segments `on_top`, in
    /// the viewer's viewport; the background alone without a mesh.
    ///
    /// # Errors
    /// When the mesh cannot be drawn on this device.
    pub fn encode(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size: (u32, u32),
        viewer: &Viewer,
        on_top: &[Segment],
    ) -> anyhow::Result<()> {
        if self.depth.as_ref().is_none_or(|(s, _)| *s != size) {
            let tex = self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("depth"),
                size: wgpu::Extent3d {
                    width: size.0,
                    height: size.1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: meshlight_gpu::DEPTH_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            });
            self.depth = Some((size, tex.create_view(&Default::default())));
        }
        let depth = &self.depth.as_ref().context("no depth buffer")?.1;
        let splat = point_size_of(viewer);
        let mesh = if viewer.flat() && splat.is_none() {
            self.flat.as_ref()
        } else {
            self.smooth.as_ref()
        };
        let top = Lines::upload(&self.device, &line_vertices(on_top));
        match (mesh, viewer.settings()) {
            (Some(mesh), Some(s)) => {
                let mut overlay = self.overlay(viewer.show.wire, viewer.show.normals, s.background);
                overlay.on_top.push(&top);
                self.pipelines.encode_with(
                    &self.device,
                    encoder,
                    target,
                    depth,
                    mesh,
                    &s,
                    viewer.viewport,
                    &overlay,
                    splat,
                )?;
            }
            _ => {
                let b = viewer.scene.render.background.vec();
                let _ = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("clear"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color {
                                r: f64::from(b.x),
                                g: f64::from(b.y),
                                b: f64::from(b.z),
                                a: 1.0,
                            }),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
            }
        }
        Ok(())
    }

    /// What the 3-D view shows (with the wireframe and normals when they
    /// are on), drawn through the offscreen path at the scene's size: the
    /// same image `render --gpu` makes of the viewer's scene.
    ///
    /// # Errors
    /// Without a mesh, or when it cannot be drawn.
    pub fn screenshot(&mut self, viewer: &mut Viewer) -> anyhow::Result<meshlight_raster::Image> {
        self.sync(viewer)?;
        let settings = viewer.settings().context("no mesh to screenshot")?;
        let size = point_size_of(viewer);
        let flat = settings.shading == meshlight_raster::ShadingMode::Flat && size.is_none();
        let mesh = if flat {
            self.flat.as_ref()
        } else {
            self.smooth.as_ref()
        }
        .context("no mesh uploaded")?;
        let overlay = self.overlay(viewer.show.wire, viewer.show.normals, settings.background);
        let (image, _) = match size {
            Some(size) => self
                .offscreen
                .render_points(mesh, &settings, &overlay, size)?,
            None => self.offscreen.render_overlaid(mesh, &settings, &overlay)?,
        };
        Ok(image)
    }
}

/// The splat size of the viewer's mesh when it is drawn as points.
fn point_size_of(viewer: &Viewer) -> Option<meshlight_raster::PointSize> {
    let m = viewer.mesh.as_ref()?;
    let prepared = &m.loaded.prepared;
    if prepared.primitive != meshlight_pipeline::Primitive::Points {
        return None;
    }
    let settings = viewer.settings()?;
    Some(meshlight_pipeline::point_size(
        prepared,
        &viewer.scene,
        &settings,
    ))
}

/// Why a front end cannot draw a prepared mesh, if it cannot.
#[must_use]
pub fn undrawable(prepared: &meshlight_pipeline::Prepared) -> Option<&'static str> {
    if prepared.primitive == meshlight_pipeline::Primitive::Points {
        None
    } else if prepared.tri.triangle_count() == 0 {
        Some("nothing to draw: every face of the mesh is degenerate")
    } else {
        None
    }
}

fn line_vertices(segs: &[Segment]) -> Vec<LineVertex> {
    let mut v = Vec::with_capacity(segs.len() * 2);
    for s in segs {
        v.push(LineVertex {
            position: s.a.to_array(),
            color: s.color,
        });
        v.push(LineVertex {
            position: s.b.to_array(),
            color: s.color,
        });
    }
    v
}

/// A wireframe colour that shows on the background and on a lit surface.
fn wire_color(background: Vec3) -> Vec3 {
    if background.max_element() > 0.5 {
        Vec3::new(0.05, 0.05, 0.1)
    } else {
        Vec3::new(0.1, 0.1, 0.12)
    }
}
