//! `meshlight view`: a winit window drawing the mesh through the GPU
//! pipeline, with an egui side panel beside the 3-D view.
//!
//! The mesh loads on a background thread (a progress bar shows meanwhile);
//! normals recompute in the background when the crease or weighting changes,
//! and the buffers are swapped when they are ready. See [`panel::HELP`] for
//! the mouse and keys.

mod jobs;
mod panel;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use glam::{Mat3, Vec3};
use meshlight_gpu::{GpuMesh, GpuRenderer, LineVertex, Lines, Overlay, Pipelines, Wireframe, wgpu};
use meshlight_scene::{
    LightSection, LightType, ProjectionKind, Scene, ShadingKind, SpaceKind, SpecularKind,
};
use meshlight_shading::{Camera, Material, Projection};
use meshlight_view::{
    Inspection, Orbit, OrbitMode, Segment, drag_in_view_plane, inspect, light_gizmo, light_handle,
    normal_segments, pick, pixel_ray, project_to_pixel, spot_aim_handle,
};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

pub use jobs::Source;
use jobs::{Done, Jobs, Loaded};
use panel::{Actions, PanelInfo, UiState};

use meshlight_pipeline as render;

/// What `view` was asked to do.
pub struct ViewArgs {
    pub title: String,
    /// The mesh to open (none: an empty window, waiting for a dropped file).
    pub source: Option<Source>,
    pub scene: Scene,
    /// Save a screenshot after this many frames of the loaded mesh, then exit.
    pub screenshot_after: Option<(u32, PathBuf)>,
    /// Show the side panel at the start.
    pub panel: bool,
    pub strict: bool,
}

/// What happened in the window, for `--timings`.
#[derive(Default)]
pub struct ViewReport {
    pub frames: u32,
    pub mean_frame_ms: f64,
    pub adapter: String,
    pub load_ms: f64,
    pub normals_ms: f64,
}

/// The most normals the N overlay draws (every k-th beyond that).
const MAX_NORMAL_LINES: usize = 300_000;

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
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
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

impl Gfx {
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
}

/// The mesh on show.
struct Current {
    loaded: Loaded,
    generation: u64,
}

/// A light handle under the mouse.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Handle {
    /// A point or spot light's position, or where a directional light comes from.
    Position,
    /// A spot light's aim.
    Aim,
}

/// A surface point picked for the inspector: a triangle and barycentrics.
#[derive(Clone, Copy)]
struct Picked {
    triangle: usize,
    bary: Vec3,
    /// The clicked pixel's centre in the 3-D view.
    pixel: (f32, f32),
}

struct App {
    args: ViewArgs,
    scene: Scene,
    mesh: Option<Current>,
    generations: u64,
    gfx: Option<Gfx>,
    jobs: Jobs,
    orbit: Orbit,
    home: Orbit,
    projection_kind: ProjectionKind,
    ortho_height: f32,
    /// The 3-D view's rectangle in the window, pixels: x, y, width, height.
    viewport: [f32; 4],
    cursor: (f32, f32),
    buttons: [bool; 3],
    moved: f32,
    last_click: Option<(Instant, (f32, f32))>,
    dragging: Option<(usize, Handle)>,
    picked: Option<Picked>,
    show_wire: bool,
    show_normals: bool,
    show_gizmos: bool,
    frames: u32,
    frame_ms_total: f64,
    shots: u32,
    fatal: Option<anyhow::Error>,
    message: Option<String>,
    report: ViewReport,
    egui: egui::Context,
    show_panel: bool,
    show_help: bool,
    last_frame_ms: f64,
    status: String,
    scene_path: String,
    mesh_path: String,
}

fn lerp3(v: [Vec3; 3], b: Vec3) -> Vec3 {
    v[0] * b.x + v[1] * b.y + v[2] * b.z
}

fn rgba(c: Vec3) -> [u8; 4] {
    let c = c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0;
    [c.x as u8, c.y as u8, c.z as u8, 255]
}

impl App {
    fn window_size(&self) -> (f32, f32) {
        match &self.gfx {
            Some(g) => (g.config.width as f32, g.config.height as f32),
            None => (
                self.scene.render.width as f32,
                self.scene.render.height as f32,
            ),
        }
    }

    fn projection(&self) -> Projection {
        match self.projection_kind {
            ProjectionKind::Perspective => Projection::Perspective {
                fov_y_degrees: self.scene.camera.fov_y,
            },
            ProjectionKind::Orthographic => Projection::Orthographic {
                height: self.ortho_height,
            },
        }
    }

    /// The mesh's model transform, centre and radius in the world.
    fn frame(&self) -> Option<(glam::Mat4, Vec3, f32)> {
        self.mesh
            .as_ref()
            .map(|m| render::world_frame(&m.loaded.prepared, &self.scene))
    }

    fn camera(&self) -> Camera {
        let (_, center, radius) = self
            .frame()
            .unwrap_or((glam::Mat4::IDENTITY, Vec3::ZERO, 1.0));
        self.orbit.camera(self.projection(), center, radius)
    }

    /// The scene as it is now: the 3-D view's size, the camera, mode and lights.
    fn scene_now(&self) -> Scene {
        let mut s = self.scene.clone();
        s.render.width = (self.viewport[2] as u32).max(1);
        s.render.height = (self.viewport[3] as u32).max(1);
        s.render.samples = 1;
        s.camera.projection = self.projection_kind;
        if self.projection_kind == ProjectionKind::Orthographic {
            s.camera.ortho_height = Some(self.ortho_height);
        }
        let (az, el) = self.orbit.angles();
        s.camera.azimuth = az;
        s.camera.elevation = el;
        s.camera.eye = Some(self.orbit.eye().to_array());
        s.camera.up = self.orbit.up().to_array();
        s.camera.distance = None;
        s.camera.target = Some(self.orbit.target.to_array());
        s.lights = Some(s.light_sections());
        s
    }

    fn settings(&self) -> Option<meshlight_raster::RenderSettings> {
        let m = self.mesh.as_ref()?;
        let mut s = render::settings_for(&m.loaded.prepared, &self.scene, self.camera());
        s.width = (self.viewport[2] as u32).max(1);
        s.height = (self.viewport[3] as u32).max(1);
        s.samples = 1;
        // A closed surface facing outwards, seen from outside its bounding
        // sphere: no back face can show, so skip them (half the triangles).
        let (_, center, radius) = self.frame()?;
        if m.loaded.closure.back_faces_hidden() && (s.camera.eye - center).length() > radius * 1.001
        {
            s.cull = true;
        }
        Some(s)
    }

    /// The cursor in the 3-D view's pixels.
    fn view_cursor(&self) -> (f32, f32) {
        (
            self.cursor.0 - self.viewport[0],
            self.cursor.1 - self.viewport[1],
        )
    }

    fn in_view(&self) -> bool {
        let (x, y) = self.view_cursor();
        x >= 0.0 && y >= 0.0 && x < self.viewport[2] && y < self.viewport[3]
    }

    /// The triangle under the cursor, if the mesh is there.
    fn hit_under_cursor(&self) -> Option<meshlight_view::Hit> {
        self.hit_at(self.view_cursor())
    }

    /// The triangle at a point of the 3-D view (pixels), if the mesh is there.
    fn hit_at(&self, (x, y): (f32, f32)) -> Option<meshlight_view::Hit> {
        let m = self.mesh.as_ref()?;
        let ray = pixel_ray(&self.camera(), x, y, self.viewport[2], self.viewport[3]);
        let (model, _, _) = self.frame()?;
        pick(
            &ray,
            &m.loaded.prepared.tri.positions,
            &m.loaded.prepared.tri.indices,
            model,
        )
    }

    fn redraw_later(&self) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }

    /// The orbit a scene's camera asks for, around the current mesh.
    fn orbit_from_scene(&mut self) {
        let (_, center, radius) = self
            .frame()
            .unwrap_or((glam::Mat4::IDENTITY, Vec3::ZERO, 1.0));
        let (w, h) = (self.viewport[2].max(1.0), self.viewport[3].max(1.0));
        let s = &self.scene;
        let start = render::camera(s, center, radius, w / h, s.camera.azimuth);
        let mode = self.orbit.mode;
        let d = start.eye - start.target;
        let mut orbit = Orbit::from_angles(
            start.target,
            d.length(),
            d.x.atan2(d.z).to_degrees(),
            (d.y / d.length().max(1e-20))
                .clamp(-1.0, 1.0)
                .asin()
                .to_degrees(),
        );
        orbit.mode = mode;
        self.orbit = orbit;
        self.home = orbit;
        self.projection_kind = s.camera.projection;
        self.ortho_height = s.camera.ortho_height.unwrap_or(2.0 * radius);
    }

    fn init(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        let (w, h) = (self.scene.render.width, self.scene.render.height);
        let window = Arc::new(
            event_loop.create_window(
                Window::default_attributes()
                    .with_title(self.args.title.clone())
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
        self.report.adapter = format!("{} on {:?}", info.name, info.backend);
        let egui_state = egui_winit::State::new(
            self.egui.clone(),
            egui::ViewportId::ROOT,
            &*window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&device, format, egui_wgpu::RendererOptions::default());
        self.viewport = [0.0, 0.0, config.width as f32, config.height as f32];
        self.gfx = Some(Gfx {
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
        });
        Ok(())
    }

    /// Applies finished background jobs. Returns whether anything changed.
    fn poll_jobs(&mut self) -> bool {
        let mut changed = false;
        while let Some(done) = self.jobs.poll() {
            changed = true;
            match done {
                Done::Loaded(r) => match *r {
                    Ok(loaded) => {
                        self.report.load_ms = loaded.load_ms;
                        self.report.normals_ms = loaded.normals_ms;
                        let title = format!("meshlight - {}", loaded.name);
                        self.args.title = title;
                        self.generations += 1;
                        self.mesh = Some(Current {
                            loaded,
                            generation: self.generations,
                        });
                        self.picked = None;
                        self.orbit_from_scene();
                        self.message = None;
                    }
                    Err(e) => self.message = Some(format!("{e:#}")),
                },
                Done::Normals(generation, normals, r, setup) => {
                    let Some(m) = &mut self.mesh else { continue };
                    if m.generation != generation {
                        continue;
                    }
                    match *r {
                        Ok((prepared, ms)) => {
                            self.generations += 1;
                            m.generation = self.generations;
                            m.loaded.prepared = prepared;
                            m.loaded.normals = normals;
                            m.loaded.normals_ms = ms;
                            m.loaded.crease = setup;
                            self.picked = None;
                        }
                        Err(e) => {
                            // Keep the old normals, and stop asking for these.
                            m.loaded.normals = normals;
                            self.message = Some(format!("recomputing normals: {e:#}"));
                        }
                    }
                }
                Done::Wire(generation, edges) => {
                    let (Some(m), Some(g)) = (&self.mesh, &mut self.gfx) else {
                        continue;
                    };
                    if m.generation == generation && g.generation == generation {
                        match Wireframe::upload(&g.device, &m.loaded.prepared.tri.positions, &edges)
                        {
                            Ok(w) => g.wire = Some(w),
                            Err(e) => {
                                self.show_wire = false;
                                self.message = Some(format!("wireframe: {e}"));
                            }
                        }
                    }
                }
            }
        }
        // Normals settings that changed while a recompute ran (or just now).
        if let Some(m) = &self.mesh
            && !self.jobs.normals
            && m.loaded.normals != self.scene.normals
        {
            self.jobs.normals(
                m.generation,
                m.loaded.poly.clone(),
                &self.scene,
                m.loaded.crease.clone(),
                m.loaded.prepared.sphere,
            );
            changed = true;
        }
        changed
    }

    /// Brings the GPU buffers up to the current mesh and mode.
    fn sync_gpu(&mut self) -> anyhow::Result<()> {
        let (Some(m), Some(g)) = (&self.mesh, &mut self.gfx) else {
            return Ok(());
        };
        if g.generation != m.generation {
            g.generation = m.generation;
            g.smooth = None;
            g.flat = None;
            g.wire = None;
            g.normal_lines = None;
        }
        let prepared = &m.loaded.prepared;
        let flat = self.scene.render.shading == ShadingKind::Flat;
        let slot = if flat { &mut g.flat } else { &mut g.smooth };
        if slot.is_none() {
            let mesh = render::raster_mesh(prepared);
            if !flat && mesh.normals.is_none() {
                return Err(anyhow!("this mesh has no normals; use flat shading"));
            }
            *slot = Some(GpuMesh::upload(&g.device, &mesh, flat)?);
        }
        if self.show_wire && g.wire.is_none() && !self.jobs.wire {
            self.jobs.wire(
                m.generation,
                Arc::new(prepared.tri.indices.clone()),
                prepared.tri.source_face.clone().map(Arc::new),
            );
        }
        if self.show_normals && g.normal_lines.as_ref().is_none_or(|(f, _, _)| *f != flat) {
            let (model, _, radius) = render::world_frame(prepared, &self.scene);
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
            g.normal_lines = Some((
                flat,
                Lines::upload(&g.device, &line_vertices(&segs)),
                stride,
            ));
        }
        Ok(())
    }

    /// Each light's handles in the world, and the gizmo segments.
    fn gizmos(
        &self,
        settings: &meshlight_raster::RenderSettings,
    ) -> (Vec<(usize, Handle, Vec3)>, Vec<Segment>) {
        let mut handles = Vec::new();
        let mut segs = Vec::new();
        let Some((_, center, radius)) = self.frame() else {
            return (handles, segs);
        };
        for (i, l) in settings.lights.iter().enumerate() {
            let bright = l.intensity / l.intensity.max_element().max(1e-6);
            let mut color = rgba(bright * 0.6 + Vec3::splat(0.4));
            if self.dragging.is_some_and(|(k, _)| k == i) {
                color = [255, 255, 0, 255];
            }
            segs.extend(light_gizmo(l, center, radius, color));
            handles.push((i, Handle::Position, light_handle(l, center, radius)));
            if let Some(aim) = spot_aim_handle(l, radius) {
                handles.push((i, Handle::Aim, aim));
            }
        }
        (handles, segs)
    }

    /// The inspector's numbers at the picked point, and its vectors.
    fn inspection(
        &self,
        settings: &meshlight_raster::RenderSettings,
    ) -> Option<(Inspection, Vec<Segment>)> {
        let p = self.picked?;
        let m = self.mesh.as_ref()?;
        let prepared = &m.loaded.prepared;
        let tri = prepared.tri.triangles().get(p.triangle)?;
        let idx = tri.map(|i| i as usize);
        let pos = idx.map(|i| prepared.tri.positions[i]);
        let model = settings.model;
        let normal_matrix = Mat3::from_mat4(model).inverse().transpose();
        let face = normal_matrix * (pos[1] - pos[0]).cross(pos[2] - pos[0]);
        let flat = settings.shading == meshlight_raster::ShadingMode::Flat;
        let (point, normal) = if flat {
            let (n, c) = match &prepared.flat {
                Some((n, c)) => (n[p.triangle], c[p.triangle]),
                None => (
                    (pos[1] - pos[0]).cross(pos[2] - pos[0]),
                    (pos[0] + pos[1] + pos[2]) / 3.0,
                ),
            };
            (model.transform_point3(c), normal_matrix * n)
        } else {
            let n = prepared.normals.as_ref()?;
            (
                model.transform_point3(lerp3(pos, p.bary)),
                normal_matrix * lerp3(idx.map(|i| n[i]), p.bary),
            )
        };
        let mut material: Material = settings.material;
        if settings.vertex_colors
            && let Some(cols) = &prepared.tri.attributes.colors
        {
            let c = idx.map(|i| {
                let [r, g, b, _] = cols[i];
                Vec3::new(f32::from(r), f32::from(g), f32::from(b)) / 255.0
            });
            let color = if flat {
                (c[0] + c[1] + c[2]) / 3.0
            } else {
                lerp3(c, p.bary)
            };
            material = material.with_color(color);
        }
        let i = inspect(
            point,
            normal,
            face,
            &settings.camera,
            &settings.lights,
            &material,
            settings.specular,
            settings.two_sided,
        );
        let (_, _, radius) = self.frame()?;
        let len = 0.35 * radius;
        let mut segs = vec![
            Segment {
                a: point,
                b: point + i.m * len,
                color: [255, 255, 255, 255],
            },
            Segment {
                a: point,
                b: point + i.v * len,
                color: [255, 220, 0, 255],
            },
        ];
        for l in &i.lights {
            if let Some(s) = l.s {
                segs.push(Segment {
                    a: point,
                    b: point + s * len,
                    color: [255, 120, 40, 255],
                });
                let other = match settings.specular {
                    meshlight_shading::SpecularModel::Phong => l.r,
                    meshlight_shading::SpecularModel::BlinnPhong => l.h,
                };
                segs.push(Segment {
                    a: point,
                    b: point + other * len * 0.8,
                    color: [230, 80, 255, 255],
                });
            }
        }
        Some((i, segs))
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

impl App {
    fn redraw(&mut self) -> anyhow::Result<()> {
        self.poll_jobs();
        self.draw()?;
        let ready = self.mesh.is_some() && !self.jobs.pending();
        if let Some((after, path)) = &self.args.screenshot_after {
            if ready && self.frames >= *after {
                let path = path.clone();
                self.screenshot(&path, false)?;
            } else {
                self.redraw_later();
            }
        }
        Ok(())
    }

    #[allow(clippy::too_many_lines)]
    fn draw(&mut self) -> anyhow::Result<()> {
        let t = Instant::now();
        // The panel first: it decides the 3-D view's rectangle and may change the scene.
        let raw = {
            let g = self.gfx.as_mut().context("no window")?;
            g.egui_state.take_egui_input(&g.window)
        };
        let pre = self.settings();
        let inspected = pre.as_ref().and_then(|s| self.inspection(s));
        let mut st = UiState {
            scene: self.scene.clone(),
            projection: self.projection_kind,
            orbit_mode: self.orbit.mode,
            wire: self.show_wire,
            normals: self.show_normals,
            gizmos: self.show_gizmos,
            scene_path: std::mem::take(&mut self.scene_path),
            mesh_path: std::mem::take(&mut self.mesh_path),
        };
        let mut act = Actions::default();
        let ctx = self.egui.clone();
        let mut central = None;
        let mut out = {
            let loading = self
                .jobs
                .loading
                .as_ref()
                .map(|(name, p)| (name.as_str(), p.now()));
            let m = self.mesh.as_ref().map(|m| &m.loaded);
            let info = PanelInfo {
                name: m.map_or("(no mesh: drop a PLY file here)", |m| m.name.as_str()),
                vertices: m.map_or(0, |m| m.prepared.tri.positions.len()),
                triangles: m.map_or(0, |m| m.prepared.tri.triangle_count()),
                dropped: m.map_or(0, |m| m.prepared.report.tessellation.dropped_faces()),
                warnings: m.map_or(&[][..], |m| m.warnings.as_slice()),
                load_ms: m.map_or(0.0, |m| m.load_ms),
                normals_ms: m.map_or(0.0, |m| m.normals_ms),
                has_file_normals: m.is_some_and(|m| m.poly.attributes.normals.is_some()),
                closed: m.is_some_and(|m| m.closure.back_faces_hidden()),
                frame_ms: self.last_frame_ms,
                adapter: &self.report.adapter,
                status: &self.status,
                error: self.message.as_deref(),
                loading: loading.map(|(n, (f, s))| (n, f, s)),
                normals_busy: self.jobs.normals,
                wire_busy: self.jobs.wire,
                normals_stride: self
                    .gfx
                    .as_ref()
                    .and_then(|g| g.normal_lines.as_ref())
                    .map_or(1, |n| n.2),
                inspection: inspected.as_ref().map(|i| &i.0),
                specular: self.scene.render.specular_model.into(),
                dragging_light: self.dragging.map(|d| d.0),
            };
            let (show_panel, show_help) = (self.show_panel, self.show_help);
            ctx.run_ui(raw, |ui| {
                if show_panel {
                    panel::panel(ui, &mut st, &info, &mut act);
                }
                panel::windows(ui.ctx(), &info, show_help, &mut act);
                central = Some(ui.available_rect_before_wrap());
            })
        };
        self.scene = st.scene;
        self.projection_kind = st.projection;
        self.orbit.mode = st.orbit_mode;
        self.show_wire = st.wire;
        self.show_normals = st.normals;
        self.show_gizmos = st.gizmos;
        self.scene_path = st.scene_path;
        self.mesh_path = st.mesh_path;
        let ppp = out.pixels_per_point;
        let (ww, wh) = self.window_size();
        if let Some(r) = central {
            let x0 = (r.min.x * ppp).round().clamp(0.0, ww - 1.0);
            let y0 = (r.min.y * ppp).round().clamp(0.0, wh - 1.0);
            let x1 = (r.max.x * ppp).round().clamp(x0 + 1.0, ww);
            let y1 = (r.max.y * ppp).round().clamp(y0 + 1.0, wh);
            self.viewport = [x0, y0, x1 - x0, y1 - y0];
        }
        if let Err(e) = self.sync_gpu() {
            self.message = Some(format!("{e:#}"));
            self.scene.render.shading = ShadingKind::Flat;
            self.sync_gpu()?;
        }
        let settings = self.settings();
        let mut on_top = Vec::new();
        if let Some(s) = &settings
            && self.show_gizmos
        {
            on_top.extend(self.gizmos(s).1);
        }
        // The inspector's vectors, as the panel showed them this frame.
        if let Some((_, segs)) = inspected {
            on_top.extend(segs);
        }
        let g = self.gfx.as_mut().context("no window")?;
        let frame = match g.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                g.surface.configure(&g.device, &g.config);
                g.window.request_redraw();
                out.textures_delta.clear();
                return Ok(());
            }
            _ => {
                g.window.request_redraw();
                out.textures_delta.clear();
                return Ok(());
            }
        };
        let size = PhysicalSize::new(g.config.width, g.config.height);
        if g.depth.as_ref().is_none_or(|(s, _)| *s != size) {
            let tex = g.device.create_texture(&wgpu::TextureDescriptor {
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
            g.depth = Some((size, tex.create_view(&Default::default())));
        }
        let view = frame.texture.create_view(&Default::default());
        let mut encoder = g
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let depth = &g.depth.as_ref().context("no depth buffer")?.1;
        let flat = self.scene.render.shading == ShadingKind::Flat;
        let mesh = if flat {
            g.flat.as_ref()
        } else {
            g.smooth.as_ref()
        };
        let top = Lines::upload(&g.device, &line_vertices(&on_top));
        match (mesh, &settings) {
            (Some(mesh), Some(s)) => {
                let mut overlay = g.overlay(self.show_wire, self.show_normals, s.background);
                overlay.on_top.push(&top);
                g.pipelines.encode(
                    &g.device,
                    &mut encoder,
                    &view,
                    depth,
                    mesh,
                    s,
                    self.viewport,
                    &overlay,
                )?;
            }
            _ => {
                let b = self.scene.render.background.vec();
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
        g.egui_state
            .handle_platform_output(&g.window, std::mem::take(&mut out.platform_output));
        let jobs = self.egui.tessellate(std::mem::take(&mut out.shapes), ppp);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.width, size.height],
            pixels_per_point: ppp,
        };
        for (id, deltas) in &out.textures_delta.set {
            for delta in deltas {
                g.egui_renderer
                    .update_texture(&g.device, &g.queue, *id, delta);
            }
        }
        g.egui_renderer
            .update_buffers(&g.device, &g.queue, &mut encoder, &jobs, &screen);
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
            g.egui_renderer
                .render(&mut pass.forget_lifetime(), &jobs, &screen);
        }
        for id in &out.textures_delta.free {
            g.egui_renderer.free_texture(id);
        }
        // Applied above; egui checks (in debug builds) that none is dropped unhandled.
        out.textures_delta.clear();
        g.queue.submit([encoder.finish()]);
        g.queue.present(frame);
        if out
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .is_some_and(|v| v.repaint_delay.is_zero())
        {
            g.window.request_redraw();
        }
        // Wait for the frame, so the time is the frame's.
        let _ = g.device.poll(wgpu::PollType::wait_indefinitely());
        let ms = t.elapsed().as_secs_f64() * 1000.0;
        self.last_frame_ms = ms;
        if self.mesh.is_some() {
            // The first frame of a mesh includes its upload: not a frame time.
            if self.frames > 0 {
                self.frame_ms_total += ms;
            }
            self.frames += 1;
        }
        let (tris, verts) = self.mesh.as_ref().map_or((0, 0), |m| {
            let t = &m.loaded.prepared.tri;
            (t.triangle_count(), t.positions.len())
        });
        g.window.set_title(&format!(
            "{} - {:.1} ms ({:.0} fps) - {} triangles, {} vertices",
            self.args.title,
            ms,
            1000.0 / ms.max(1e-3),
            tris,
            verts
        ));
        self.act(&act);
        Ok(())
    }

    /// Carries out what the panel asked for.
    fn act(&mut self, act: &Actions) {
        if act.dismiss_error {
            self.message = None;
        }
        if act.clear_inspector {
            self.picked = None;
        }
        if act.add_spot {
            self.add_spot();
        }
        if act.save_scene {
            let path = PathBuf::from(&self.scene_path);
            self.status = match self.write_scene(&path) {
                Ok(()) => format!("saved {}", path.display()),
                Err(e) => format!("could not save {}: {e:#}", path.display()),
            };
        }
        if act.load_scene {
            let path = PathBuf::from(&self.scene_path);
            self.load_scene(&path);
        }
        if act.open_mesh {
            let path = PathBuf::from(&self.mesh_path);
            self.jobs
                .load(Source::File(path), &self.scene, self.args.strict);
        }
        if act.screenshot
            && let Err(e) = self.save_numbered()
        {
            self.message = Some(format!("screenshot: {e:#}"));
        }
        let any = act.dismiss_error
            || act.clear_inspector
            || act.add_spot
            || act.save_scene
            || act.load_scene
            || act.open_mesh
            || act.screenshot;
        if any {
            self.redraw_later();
        }
    }

    /// A warm spot light in the upper left of the view, aimed at the orbit's
    /// target (world space).
    fn add_spot(&mut self) {
        let lights = self.scene.lights.get_or_insert_with(Vec::new);
        if lights.len() >= meshlight_gpu::MAX_LIGHTS {
            self.status = format!("at most {} lights", meshlight_gpu::MAX_LIGHTS);
            return;
        }
        // Up and to the left, three quarters of the way to the target: in
        // view (past the near plane), with its handle.
        let d = self.orbit.distance;
        let pos =
            self.orbit.eye() + self.orbit.rotation * Vec3::new(-0.18 * d, 0.18 * d, -0.75 * d);
        let dir = (self.orbit.target - pos).normalize_or(Vec3::NEG_Z);
        lights.push(LightSection {
            kind: LightType::Spot,
            position: pos.to_array(),
            direction: dir.to_array(),
            intensity: meshlight_scene::Rgb([1.0, 0.8, 0.55]),
            ambient: meshlight_scene::Rgb::grey(0.0),
            cutoff: 25.0,
            exponent: 4.0,
            space: SpaceKind::World,
            ..LightSection::default()
        });
        self.status = format!("added spot light {}", lights.len());
    }

    /// Writes the scene as the window shows it, through a temporary file.
    fn write_scene(&self, path: &Path) -> anyhow::Result<()> {
        let name = path
            .file_name()
            .context("the scene path has no file name")?
            .to_string_lossy();
        let tmp = path.with_file_name(format!(".{name}.tmp"));
        let mut text = self.scene_now().to_toml();
        text.push_str(&self.inspector_comments());
        std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
    }

    /// The lighting inspector's numbers as TOML comments (a scene file
    /// ignores them), so a saved view records the equation at the clicked point.
    fn inspector_comments(&self) -> String {
        use std::fmt::Write;
        let (Some(p), Some(s)) = (self.picked, self.settings()) else {
            return String::new();
        };
        let Some((i, _)) = self.inspection(&s) else {
            return String::new();
        };
        let v = |v: Vec3| format!("[{}, {}, {}]", v.x, v.y, v.z);
        let mut out = String::from(
            "\n# The lighting inspector at the clicked point (comments: not part of the scene).\n",
        );
        let _ = writeln!(out, "# pixel = [{}, {}]", p.pixel.0, p.pixel.1);
        let _ = writeln!(out, "# point = {}", v(i.point));
        let _ = writeln!(out, "# m = {}", v(i.m));
        let _ = writeln!(out, "# v = {}", v(i.v));
        for (k, l) in i.lights.iter().enumerate() {
            let _ = writeln!(
                out,
                "# light {}: s = {}, s.m = {}, specular cosine = {}, ambient = {}, diffuse = {}, specular = {}",
                k + 1,
                l.s.map_or("none".into(), v),
                l.s_dot_m,
                l.specular_cos,
                v(l.terms.ambient),
                v(l.terms.diffuse),
                v(l.terms.specular)
            );
        }
        let _ = writeln!(out, "# sum = {}", v(i.sum));
        let _ = writeln!(out, "# clamped = {}", v(i.clamped));
        out
    }

    fn load_scene(&mut self, path: &Path) {
        let read = std::fs::read_to_string(path)
            .with_context(|| format!("reading {}", path.display()))
            .and_then(|t| Scene::from_toml(&t).map_err(|e| anyhow!("{}: {e}", path.display())));
        match read {
            Ok(mut s) => {
                s.render.width = self.scene.render.width;
                s.render.height = self.scene.render.height;
                s.lights = Some(s.light_sections());
                self.scene = s;
                self.orbit_from_scene();
                self.picked = None;
                self.status = format!("loaded {}", path.display());
                self.message = None;
            }
            Err(e) => self.message = Some(format!("{e:#}")),
        }
    }

    /// Saves what the 3-D view shows (with the wireframe and normals when they
    /// are on), through the offscreen path; `with_scene` writes the scene that
    /// renders it beside it (same name, .toml).
    fn screenshot(&mut self, path: &Path, with_scene: bool) -> anyhow::Result<()> {
        self.sync_gpu()?;
        let settings = self.settings().context("no mesh to screenshot")?;
        let flat = settings.shading == meshlight_raster::ShadingMode::Flat;
        let g = self.gfx.as_ref().context("no window")?;
        let mesh = if flat {
            g.flat.as_ref()
        } else {
            g.smooth.as_ref()
        }
        .context("no mesh uploaded")?;
        let overlay = g.overlay(self.show_wire, self.show_normals, settings.background);
        let (image, _) = g.offscreen.render_overlaid(mesh, &settings, &overlay)?;
        render::write_png(&image, path)?;
        if with_scene {
            self.write_scene(&path.with_extension("toml"))?;
        }
        self.shots += 1;
        self.status = format!("saved {}", path.display());
        Ok(())
    }

    fn save_numbered(&mut self) -> anyhow::Result<()> {
        let path = PathBuf::from(format!("meshlight-screenshot-{:03}.png", self.shots));
        self.screenshot(&path, true)
    }

    fn reset_to(&mut self, azimuth: f32, elevation: f32) {
        let mut o = self.home;
        o.rotation = Orbit::from_angles(o.target, o.distance, azimuth, elevation).rotation;
        o.mode = self.orbit.mode;
        self.orbit = o;
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, key: &Key) -> anyhow::Result<()> {
        match key {
            Key::Named(NamedKey::Escape) => event_loop.exit(),
            Key::Named(NamedKey::F12) => self.save_numbered()?,
            Key::Character(c) => match c.as_str() {
                "r" | "R" => {
                    let mode = self.orbit.mode;
                    self.orbit = self.home;
                    self.orbit.mode = mode;
                }
                "1" => self.reset_to(0.0, 0.0),
                "2" => self.reset_to(180.0, 0.0),
                "3" => self.reset_to(-90.0, 0.0),
                "4" => self.reset_to(90.0, 0.0),
                "5" => self.reset_to(0.0, 89.9),
                "6" => self.reset_to(0.0, -89.9),
                "f" | "F" => {
                    let r = &mut self.scene.render;
                    r.shading = match r.shading {
                        ShadingKind::Flat => ShadingKind::Gouraud,
                        ShadingKind::Gouraud => ShadingKind::Phong,
                        ShadingKind::Phong => ShadingKind::Flat,
                    };
                }
                "b" | "B" => {
                    let r = &mut self.scene.render;
                    r.specular_model = match r.specular_model {
                        SpecularKind::Phong => SpecularKind::BlinnPhong,
                        SpecularKind::BlinnPhong => SpecularKind::Phong,
                    };
                }
                "o" | "O" => {
                    self.projection_kind = match self.projection_kind {
                        ProjectionKind::Perspective => ProjectionKind::Orthographic,
                        ProjectionKind::Orthographic => ProjectionKind::Perspective,
                    };
                }
                "t" | "T" => {
                    self.orbit.mode = match self.orbit.mode {
                        OrbitMode::Turntable => OrbitMode::Trackball,
                        OrbitMode::Trackball => OrbitMode::Turntable,
                    };
                }
                "w" | "W" => self.show_wire = !self.show_wire,
                "n" | "N" => self.show_normals = !self.show_normals,
                "g" | "G" => self.show_gizmos = !self.show_gizmos,
                "a" | "A" => self.add_spot(),
                "s" | "S" => self.save_numbered()?,
                "h" | "H" => self.show_help = !self.show_help,
                "l" | "L" => self.show_panel = !self.show_panel,
                _ => return Ok(()),
            },
            _ => return Ok(()),
        }
        self.redraw_later();
        Ok(())
    }

    /// The light handle within a few pixels of the cursor, if any.
    fn handle_under_cursor(&self) -> Option<(usize, Handle)> {
        if !self.show_gizmos {
            return None;
        }
        let s = self.settings()?;
        let (handles, _) = self.gizmos(&s);
        let (cx, cy) = self.view_cursor();
        let (w, h) = (self.viewport[2], self.viewport[3]);
        let view = s.camera.view();
        handles
            .into_iter()
            .filter(|(_, _, p)| view.transform_point3(*p).z < 0.0)
            .map(|(i, k, p)| {
                let (x, y) = project_to_pixel(&s.camera, p, w, h);
                (i, k, (x - cx).hypot(y - cy))
            })
            .filter(|(_, _, d)| *d <= 10.0)
            .min_by(|a, b| a.2.total_cmp(&b.2))
            .map(|(i, k, _)| (i, k))
    }

    /// Moves light `i`'s handle to the cursor, in the view plane.
    fn drag_light(&mut self, i: usize, handle: Handle) {
        let Some(s) = self.settings() else { return };
        let Some((_, center, radius)) = self.frame() else {
            return;
        };
        let Some(l) = s.lights.get(i) else { return };
        let anchor = match handle {
            Handle::Position => light_handle(l, center, radius),
            Handle::Aim => match spot_aim_handle(l, radius) {
                Some(a) => a,
                None => return,
            },
        };
        let (x, y) = self.view_cursor();
        let p = drag_in_view_plane(&s.camera, anchor, x, y, self.viewport[2], self.viewport[3]);
        let view = s.camera.view();
        let Some(sec) = self.scene.lights.as_mut().and_then(|v| v.get_mut(i)) else {
            return;
        };
        let camera = sec.space == SpaceKind::Camera;
        let point = |w: Vec3| if camera { view.transform_point3(w) } else { w };
        let dir = |d: Vec3| {
            if camera { view.transform_vector3(d) } else { d }
        };
        match (sec.kind, handle) {
            (LightType::Directional, _) => {
                if let Some(d) = (center - p).try_normalize() {
                    sec.direction = dir(d).to_array();
                }
            }
            (_, Handle::Position) => sec.position = point(p).to_array(),
            (LightType::Spot, Handle::Aim) => {
                let from = light_handle(l, center, radius);
                if let Some(d) = (p - from).try_normalize() {
                    sec.direction = dir(d).to_array();
                }
            }
            (LightType::Point, Handle::Aim) => {}
        }
    }

    #[allow(clippy::too_many_lines)]
    fn handle(&mut self, event_loop: &ActiveEventLoop, event: WindowEvent) -> anyhow::Result<()> {
        if let Some(g) = &mut self.gfx {
            let r = g.egui_state.on_window_event(&g.window, &event);
            // egui asks to repaint on every RedrawRequested too: heeding
            // that would redraw forever, and an idle window must sleep.
            if r.repaint && !matches!(event, WindowEvent::RedrawRequested) {
                g.window.request_redraw();
            }
            let press_or_key = matches!(
                event,
                WindowEvent::MouseInput {
                    state: ElementState::Pressed,
                    ..
                } | WindowEvent::MouseWheel { .. }
                    | WindowEvent::KeyboardInput { .. }
            );
            if r.consumed && press_or_key {
                return Ok(());
            }
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(g) = &mut self.gfx {
                    g.config.width = size.width.max(1);
                    g.config.height = size.height.max(1);
                    g.surface.configure(&g.device, &g.config);
                    g.window.request_redraw();
                }
            }
            WindowEvent::RedrawRequested => {
                self.redraw()?;
                if self.args.screenshot_after.as_ref().is_some_and(|(n, _)| {
                    self.frames >= *n && self.mesh.is_some() && !self.jobs.pending()
                }) {
                    event_loop.exit();
                }
            }
            WindowEvent::DroppedFile(path) => {
                let toml = path
                    .extension()
                    .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
                if toml {
                    self.load_scene(&path);
                } else {
                    self.mesh_path = path.display().to_string();
                    self.jobs
                        .load(Source::File(path), &self.scene, self.args.strict);
                }
                self.redraw_later();
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = (position.x as f32, position.y as f32);
                let (dx, dy) = (p.0 - self.cursor.0, p.1 - self.cursor.1);
                self.cursor = p;
                if self.buttons.iter().any(|&b| b) {
                    self.moved += dx.abs() + dy.abs();
                }
                if let Some((i, h)) = self.dragging {
                    self.drag_light(i, h);
                } else if self.buttons[0] {
                    self.orbit.drag(dx, dy);
                } else if self.buttons[1] || self.buttons[2] {
                    let h = self.viewport[3];
                    self.orbit.pan(dx, dy, self.projection(), h);
                } else {
                    return Ok(());
                }
                self.redraw_later();
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let i = match button {
                    MouseButton::Left => 0,
                    MouseButton::Right => 1,
                    MouseButton::Middle => 2,
                    _ => return Ok(()),
                };
                let pressed = state == ElementState::Pressed;
                if pressed && !self.in_view() {
                    return Ok(());
                }
                let was = self.buttons[i];
                self.buttons[i] = pressed;
                if pressed {
                    self.moved = 0.0;
                    if i == 0 {
                        self.dragging = self.handle_under_cursor();
                    }
                } else if i == 0 && was {
                    let dragged_light = self.dragging.take().is_some();
                    if !dragged_light && self.moved < 4.0 {
                        self.click();
                    }
                }
                self.redraw_later();
            }
            WindowEvent::MouseWheel { delta, .. } => {
                if !self.in_view() {
                    return Ok(());
                }
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                let factor = 0.85f32.powf(steps);
                let point = self
                    .hit_under_cursor()
                    .map_or(self.orbit.target, |h| h.point);
                if let Projection::Orthographic { height } =
                    self.orbit.zoom_towards(factor, point, self.projection())
                {
                    self.ortho_height = height;
                }
                self.redraw_later();
            }
            // A held key does not repeat its action (a screenshot, a toggle).
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed && !event.repeat =>
            {
                self.key(event_loop, &event.logical_key)?;
            }
            _ => {}
        }
        Ok(())
    }

    /// A left click without a drag: inspect the point (the background clears
    /// the inspector); a second click soon after centres the view on it.
    fn click(&mut self) {
        let now = Instant::now();
        let double = self.last_click.is_some_and(|(t, p)| {
            now - t < Duration::from_millis(400)
                && (p.0 - self.cursor.0).abs() + (p.1 - self.cursor.1).abs() < 6.0
        });
        self.last_click = Some((now, self.cursor));
        // The inspector looks at the centre of the pixel under the cursor:
        // the value it computes is that pixel's.
        let (cx, cy) = self.view_cursor();
        let pixel = (cx.floor() + 0.5, cy.floor() + 0.5);
        let hit = self.hit_at(pixel);
        if double {
            if let Some(h) = hit {
                self.orbit.center_on(h.point);
            }
        } else {
            self.picked = hit.map(|h| Picked {
                triangle: h.triangle,
                bary: h.bary,
                pixel,
            });
        }
    }
}

/// A wireframe colour that shows on the background and on a lit surface.
fn wire_color(background: Vec3) -> Vec3 {
    if background.max_element() > 0.5 {
        Vec3::new(0.05, 0.05, 0.1)
    } else {
        Vec3::new(0.1, 0.1, 0.12)
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        if let Err(e) = self.init(event_loop) {
            self.fatal = Some(e);
            event_loop.exit();
            return;
        }
        self.redraw_later();
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if let Err(e) = self.handle(event_loop, event) {
            if self.args.screenshot_after.is_some() {
                // A test or a script: fail, do not wait for a person.
                self.fatal = Some(e);
                event_loop.exit();
            } else {
                self.message = Some(format!("{e:#}"));
                self.redraw_later();
            }
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.poll_jobs() {
            self.redraw_later();
        }
        if self.args.screenshot_after.is_some() && self.message.is_some() && !self.jobs.pending() {
            // A script: an error (a load that failed) ends it.
            event_loop.exit();
            return;
        }
        if self.jobs.pending() {
            // Keep the progress bar and spinners moving, and look for results.
            event_loop.set_control_flow(ControlFlow::WaitUntil(
                Instant::now() + Duration::from_millis(50),
            ));
            if self.jobs.loading.is_some() {
                self.redraw_later();
            }
        } else {
            event_loop.set_control_flow(ControlFlow::Wait);
        }
    }
}

/// Opens the window and runs until it is closed (or the screenshot is saved).
///
/// # Errors
/// When there is no display or GPU adapter, or (with `--screenshot-after`)
/// when loading or drawing fails.
pub fn run(args: ViewArgs) -> anyhow::Result<ViewReport> {
    let event_loop = EventLoop::new().context("opening the display (is DISPLAY set?)")?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let mut scene = args.scene.clone();
    scene.lights = Some(scene.light_sections());
    let show_panel = args.panel;
    let mut app = App {
        projection_kind: scene.camera.projection,
        scene,
        args,
        mesh: None,
        generations: 0,
        gfx: None,
        jobs: Jobs::new(),
        orbit: Orbit::from_angles(Vec3::ZERO, 3.0, 30.0, 20.0),
        home: Orbit::from_angles(Vec3::ZERO, 3.0, 30.0, 20.0),
        ortho_height: 2.0,
        viewport: [0.0, 0.0, 1.0, 1.0],
        cursor: (0.0, 0.0),
        buttons: [false; 3],
        moved: 0.0,
        last_click: None,
        dragging: None,
        picked: None,
        show_wire: false,
        show_normals: false,
        show_gizmos: true,
        frames: 0,
        frame_ms_total: 0.0,
        shots: 0,
        fatal: None,
        message: None,
        report: ViewReport::default(),
        egui: {
            let ctx = egui::Context::default();
            // No animations: frames are deterministic (and tests repeatable).
            ctx.all_styles_mut(|s| s.animation_time = 0.0);
            ctx
        },
        show_panel,
        show_help: false,
        last_frame_ms: 0.0,
        status: String::new(),
        scene_path: "meshlight-scene.toml".into(),
        mesh_path: String::new(),
    };
    if let Some(src) = app.args.source.clone() {
        if let Source::File(p) = &src {
            app.mesh_path = p.display().to_string();
        }
        app.jobs.load(src, &app.scene, app.args.strict);
    }
    event_loop.run_app(&mut app)?;
    if let Some(e) = app.fatal {
        return Err(e);
    }
    if app.args.screenshot_after.is_some()
        && let Some(m) = app.message
    {
        // The window showed an error (a load that failed): the script fails too.
        return Err(anyhow!(m));
    }
    app.report.frames = app.frames;
    app.report.mean_frame_ms = app.frame_ms_total / f64::from(app.frames.saturating_sub(1).max(1));
    Ok(app.report)
}
