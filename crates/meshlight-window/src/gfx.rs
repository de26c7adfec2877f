//! The window's GPU side: the surface, the device, the mesh's buffers for the
//! viewer's current generation, and drawing one frame (the 3-D view, then
//! egui over it) or a screenshot through the offscreen path.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, anyhow};
use glam::Vec3;
use meshlight_gpu::{GpuMesh, GpuRenderer, LineVertex, Lines, Overlay, Pipelines, Wireframe, wgpu};
use meshlight_viewer::{Segment, Viewer, normal_segments};
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

// The viewer caps the lights at what the GPU pipeline can draw.
const _: () = assert!(meshlight_viewer::MAX_LIGHTS == meshlight_gpu::MAX_LIGHTS);

/// The most normals the N overlay draws (every k-th beyond that).
const MAX_NORMAL_LINES: usize = 300_000;

pub struct Gfx {
    pub window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    pub config: wgpu::SurfaceConfiguration,
    pipelines: Pipelines,
    offscreen: GpuRenderer,
    depth: Option<(PhysicalSize<u32>, wgpu::TextureView)>,
    /// The generation of the mesh the buffers below hold.
    generation: u64,
    smooth: Option<GpuMesh>,
    flat: Option<GpuMesh>,
    wire: Option<Wireframe>,
    /// The normals overlay: for flat shading or not, and its stride.
    normal_lines: Option<(bool, Lines, usize)>,
    pub egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    /// The adapter, in words.
    pub adapter: String,
}

impl Gfx {
    /// Opens the window and its device.
    pub fn new(
        event_loop: &ActiveEventLoop,
        title: &str,
        (w, h): (u32, u32),
        egui: &egui::Context,
    ) -> anyhow::Result<Gfx> {
        let window = Arc::new(
            event_loop.create_window(
                Window::default_attributes()
                    .with_title(title)
                    .with_inner_size(PhysicalSize::new(w, h)),
            )?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(event_loop.owned_display_handle()),
            ));
        let surface = instance.create_surface(window.clone())?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))?;
        let info = adapter.get_info();
        let (device, queue) =
            pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
                label: Some("meshlight view"),
                required_limits: GpuRenderer::limits_for(&adapter),
                ..Default::default()
            }))?;
        let caps = surface.get_capabilities(&adapter);
        // A linear (non-sRGB) target: the shader writes the equation's values
        // with the scene's gamma, as `render` does.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .context("the surface offers no format")?;
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoNoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&device, &config);
        let adapter_name = format!("{} on {:?}", info.name, info.backend);
        let egui_state = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            &*window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&device, format, egui_wgpu::RendererOptions::default());
        Ok(Gfx {
            egui_state,
            egui_renderer,
            window,
            surface,
            pipelines: Pipelines::new(&device, format, true),
            offscreen: GpuRenderer::with_device(device.clone(), queue.clone(), info),
            device,
            queue,
            config,
            depth: None,
            generation: 0,
            smooth: None,
            flat: None,
            wire: None,
            normal_lines: None,
            adapter: adapter_name,
        })
    }

    /// The window's size in pixels.
    pub fn size(&self) -> (f32, f32) {
        (self.config.width as f32, self.config.height as f32)
    }

    /// Follows a resize of the window.
    pub fn resize(&mut self, size: PhysicalSize<u32>) {
        self.config.width = size.width.max(1);
        self.config.height = size.height.max(1);
        self.surface.configure(&self.device, &self.config);
        self.window.request_redraw();
    }

    /// How many normals the overlay skips between two it draws.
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

    /// Draws one frame: the viewer's mesh with its overlays and the segments
    /// `on_top` in the 3-D view, then egui's output over the whole window.
    /// `false`: the surface was lost or outdated and nothing was drawn (a
    /// redraw is requested).
    pub fn draw(
        &mut self,
        viewer: &Viewer,
        on_top: &[Segment],
        egui: &egui::Context,
        out: &mut egui::FullOutput,
    ) -> anyhow::Result<bool> {
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                self.window.request_redraw();
                out.textures_delta.clear();
                return Ok(false);
            }
            _ => {
                self.window.request_redraw();
                out.textures_delta.clear();
                return Ok(false);
            }
        };
        let size = PhysicalSize::new(self.config.width, self.config.height);
        if self.depth.as_ref().is_none_or(|(s, _)| *s != size) {
            let tex = self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("depth"),
                size: wgpu::Extent3d {
                    width: size.width,
                    height: size.height,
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
        let view = frame.texture.create_view(&Default::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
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
                    &mut encoder,
                    &view,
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
                        view: &view,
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
        self.egui_state
            .handle_platform_output(&self.window, std::mem::take(&mut out.platform_output));
        let ppp = out.pixels_per_point;
        let jobs = egui.tessellate(std::mem::take(&mut out.shapes), ppp);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.width, size.height],
            pixels_per_point: ppp,
        };
        for (id, deltas) in &out.textures_delta.set {
            for delta in deltas {
                self.egui_renderer
                    .update_texture(&self.device, &self.queue, *id, delta);
            }
        }
        self.egui_renderer
            .update_buffers(&self.device, &self.queue, &mut encoder, &jobs, &screen);
        // No panel or window showing: no pass (a software rasterizer would
        // read and write the whole frame for nothing).
        if !jobs.is_empty() {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.egui_renderer
                .render(&mut pass.forget_lifetime(), &jobs, &screen);
        }
        for id in &out.textures_delta.free {
            self.egui_renderer.free_texture(id);
        }
        // Applied above; egui checks (in debug builds) that none is dropped unhandled.
        out.textures_delta.clear();
        self.queue.submit([encoder.finish()]);
        self.queue.present(frame);
        if out
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .is_some_and(|v| v.repaint_delay.is_zero())
        {
            self.window.request_redraw();
        }
        // Wait for the frame, so the time is the frame's.
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        Ok(true)
    }

    /// Saves what the 3-D view shows (with the wireframe and normals when they
    /// are on), through the offscreen path; `with_scene` writes the scene that
    /// renders it beside it (same name, .toml).
    pub fn screenshot(
        &mut self,
        viewer: &mut Viewer,
        path: &Path,
        with_scene: bool,
    ) -> anyhow::Result<()> {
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
        // PNG or JPEG by the extension (the CLI refuses an unknown one).
        let format = meshlight_pipeline::ImageFormat::for_path(path)
            .unwrap_or(meshlight_pipeline::ImageFormat::Png);
        meshlight_pipeline::write_image(&image, path, format)?;
        if with_scene {
            let scene = path.with_extension("toml");
            viewer.write_scene(&scene)?;
        }
        viewer.saved_screenshot(path);
        Ok(())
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

/// Why the window cannot draw a prepared mesh, if it cannot.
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
