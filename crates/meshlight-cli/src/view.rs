//! `meshlight view`: a winit window drawing the mesh through the GPU pipeline.
//!
//! Mouse: left drag orbits (turntable; T toggles trackball), right or middle
//! drag pans, the wheel zooms towards the point under the cursor, a double
//! click centres on it. Keys: R reset, 1-6 standard views, F cycles
//! flat/Gouraud/Phong, B toggles Phong/Blinn-Phong, O toggles orthographic,
//! S or F12 saves a screenshot, Esc quits.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use glam::Vec3;
use meshlight_gpu::{GpuMesh, GpuRenderer, Pipelines, wgpu};
use meshlight_scene::{ProjectionKind, Scene, ShadingKind, SpecularKind};
use meshlight_shading::{Camera, Projection};
use meshlight_view::{Orbit, OrbitMode, pick, pixel_ray};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use crate::render::{self, Prepared};

/// What `view` was asked to do.
pub struct ViewArgs {
    pub title: String,
    pub scene: Scene,
    /// Save a screenshot after this many frames, then exit.
    pub screenshot_after: Option<(u32, PathBuf)>,
}

/// What happened in the window, for `--timings`.
#[derive(Default)]
pub struct ViewReport {
    pub frames: u32,
    pub mean_frame_ms: f64,
    pub adapter: String,
}

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    pipelines: Pipelines,
    offscreen: GpuRenderer,
    depth: Option<(PhysicalSize<u32>, wgpu::TextureView)>,
    smooth: Option<GpuMesh>,
    flat: Option<GpuMesh>,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

struct App {
    prepared: Prepared,
    args: ViewArgs,
    gfx: Option<Gfx>,
    orbit: Orbit,
    home: Orbit,
    projection_kind: ProjectionKind,
    ortho_height: f32,
    cursor: (f32, f32),
    buttons: [bool; 3],
    last_click: Option<(Instant, (f32, f32))>,
    frames: u32,
    frame_ms_total: f64,
    shots: u32,
    error: Option<anyhow::Error>,
    report: ViewReport,
    egui: egui::Context,
    show_panel: bool,
    show_help: bool,
    last_frame_ms: f64,
    status: String,
}

impl App {
    fn size(&self) -> (f32, f32) {
        match &self.gfx {
            Some(g) => (g.config.width as f32, g.config.height as f32),
            None => (
                self.args.scene.render.width as f32,
                self.args.scene.render.height as f32,
            ),
        }
    }

    fn projection(&self) -> Projection {
        match self.projection_kind {
            ProjectionKind::Perspective => Projection::Perspective {
                fov_y_degrees: self.args.scene.camera.fov_y,
            },
            ProjectionKind::Orthographic => Projection::Orthographic {
                height: self.ortho_height,
            },
        }
    }

    fn camera(&self) -> Camera {
        let (_, center, radius) = render::world_frame(&self.prepared, &self.args.scene);
        self.orbit.camera(self.projection(), center, radius)
    }

    /// The scene as it is now (the window's size, mode and projection).
    fn scene_now(&self) -> Scene {
        let mut s = self.args.scene.clone();
        let (w, h) = self.size();
        s.render.width = w as u32;
        s.render.height = h as u32;
        s.render.samples = 1;
        s.camera.projection = self.projection_kind;
        s
    }

    fn settings(&self) -> meshlight_raster::RenderSettings {
        render::settings_for(&self.prepared, &self.scene_now(), self.camera())
    }

    /// The world point under the cursor, if the mesh is there.
    fn point_under_cursor(&self) -> Option<Vec3> {
        let (w, h) = self.size();
        let ray = pixel_ray(&self.camera(), self.cursor.0, self.cursor.1, w, h);
        let (model, _, _) = render::world_frame(&self.prepared, &self.args.scene);
        pick(
            &ray,
            &self.prepared.tri.positions,
            &self.prepared.tri.indices,
            model,
        )
        .map(|h| h.point)
    }

    fn mesh_for_mode(&mut self) -> anyhow::Result<()> {
        let flat = self.args.scene.render.shading == ShadingKind::Flat;
        let mesh = render::raster_mesh(&self.prepared);
        let Some(g) = &mut self.gfx else {
            return Ok(());
        };
        let slot = if flat { &mut g.flat } else { &mut g.smooth };
        if slot.is_none() {
            if !flat && mesh.normals.is_none() {
                return Err(anyhow!("this mesh has no normals; use flat shading"));
            }
            *slot = Some(GpuMesh::upload(&g.device, &mesh, flat)?);
        }
        Ok(())
    }

    fn init(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        let (w, h) = (self.args.scene.render.width, self.args.scene.render.height);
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
            smooth: None,
            flat: None,
        });
        self.mesh_for_mode()?;
        Ok(())
    }

    fn redraw(&mut self) -> anyhow::Result<()> {
        self.mesh_for_mode()?;
        let settings = self.settings();
        let flat = settings.shading == meshlight_raster::ShadingMode::Flat;
        let Some(mut gfx) = self.gfx.take() else {
            return Ok(());
        };
        let result = self.draw(&mut gfx, &settings, flat);
        self.gfx = Some(gfx);
        result?;
        if let Some((after, path)) = &self.args.screenshot_after {
            if self.frames >= *after {
                let path = path.clone();
                self.screenshot(&path)?;
            } else if let Some(g) = &self.gfx {
                g.window.request_redraw();
            }
        }
        Ok(())
    }

    fn draw(
        &mut self,
        g: &mut Gfx,
        settings: &meshlight_raster::RenderSettings,
        flat: bool,
    ) -> anyhow::Result<()> {
        let t = Instant::now();
        let frame = match g.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                g.surface.configure(&g.device, &g.config);
                g.window.request_redraw();
                return Ok(());
            }
            _ => {
                g.window.request_redraw();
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
        let mesh = if flat {
            g.flat.as_ref()
        } else {
            g.smooth.as_ref()
        }
        .context("no mesh uploaded")?;
        let mut encoder = g
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let depth = &g.depth.as_ref().context("no depth buffer")?.1;
        g.pipelines.encode(
            &g.device,
            &mut encoder,
            &view,
            depth,
            mesh,
            settings,
            size.width as f32 / size.height as f32,
        )?;
        // The panel, drawn over the mesh.
        let raw = g.egui_state.take_egui_input(&g.window);
        let mut ui_state = UiState {
            scene: std::mem::take(&mut self.args.scene),
            projection: self.projection_kind,
            orbit_mode: self.orbit.mode,
            save: false,
        };
        let info = PanelInfo {
            vertices: self.prepared.tri.positions.len(),
            triangles: self.prepared.tri.triangle_count(),
            dropped: self.prepared.report.tessellation.dropped_faces(),
            frame_ms: self.last_frame_ms,
            adapter: self.report.adapter.clone(),
            status: self.status.clone(),
        };
        let (show_panel, show_help) = (self.show_panel, self.show_help);
        let mut out = self.egui.run_ui(raw, |ui| {
            panel(ui, &mut ui_state, &info, show_panel, show_help);
        });
        self.args.scene = ui_state.scene;
        self.projection_kind = ui_state.projection;
        self.orbit.mode = ui_state.orbit_mode;
        g.egui_state
            .handle_platform_output(&g.window, out.platform_output);
        let jobs = self.egui.tessellate(out.shapes, out.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.width, size.height],
            pixels_per_point: out.pixels_per_point,
        };
        for (id, deltas) in &out.textures_delta.set {
            for delta in deltas {
                g.egui_renderer
                    .update_texture(&g.device, &g.queue, *id, delta);
            }
        }
        g.egui_renderer
            .update_buffers(&g.device, &g.queue, &mut encoder, &jobs, &screen);
        {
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
        if ui_state.save {
            self.save_scene();
        }
        // Wait for the frame, so the time is the frame's.
        let _ = g.device.poll(wgpu::PollType::wait_indefinitely());
        let ms = t.elapsed().as_secs_f64() * 1000.0;
        self.last_frame_ms = ms;
        self.frames += 1;
        self.frame_ms_total += ms;
        g.window.set_title(&format!(
            "{} - {:.1} ms ({:.0} fps) - {} triangles",
            self.args.title,
            ms,
            1000.0 / ms.max(1e-3),
            self.prepared.tri.triangle_count()
        ));
        Ok(())
    }

    /// Writes the scene as the window shows it to `meshlight-scene.toml`.
    fn save_scene(&mut self) {
        let mut s = self.scene_now();
        let (az, el) = self.orbit.angles();
        s.camera.azimuth = az;
        s.camera.elevation = el;
        s.camera.distance = Some(self.orbit.distance);
        s.camera.target = Some(self.orbit.target.to_array());
        s.lights = Some(s.light_sections());
        let path = PathBuf::from("meshlight-scene.toml");
        let tmp = PathBuf::from(".meshlight-scene.toml.tmp");
        let r = std::fs::write(&tmp, s.to_toml()).and_then(|()| std::fs::rename(&tmp, &path));
        self.status = match r {
            Ok(()) => format!("saved {}", path.display()),
            Err(e) => format!("could not save {}: {e}", path.display()),
        };
    }

    /// Saves what the window shows: the same scene through the offscreen path.
    fn screenshot(&mut self, path: &std::path::Path) -> anyhow::Result<()> {
        let settings = self.settings();
        let flat = settings.shading == meshlight_raster::ShadingMode::Flat;
        let g = self.gfx.as_ref().context("no window")?;
        let mesh = if flat {
            g.flat.as_ref()
        } else {
            g.smooth.as_ref()
        }
        .context("no mesh uploaded")?;
        let image = g.offscreen.render(mesh, &settings)?;
        render::write_png(&image, path)?;
        self.shots += 1;
        Ok(())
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
                    let r = &mut self.args.scene.render;
                    r.shading = match r.shading {
                        ShadingKind::Flat => ShadingKind::Gouraud,
                        ShadingKind::Gouraud => ShadingKind::Phong,
                        ShadingKind::Phong => ShadingKind::Flat,
                    };
                }
                "b" | "B" => {
                    let r = &mut self.args.scene.render;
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
                "s" | "S" => self.save_numbered()?,
                "h" | "H" => self.show_help = !self.show_help,
                "l" | "L" => self.show_panel = !self.show_panel,
                _ => return Ok(()),
            },
            _ => return Ok(()),
        }
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
        Ok(())
    }

    fn save_numbered(&mut self) -> anyhow::Result<()> {
        let path = PathBuf::from(format!("meshlight-screenshot-{:03}.png", self.shots));
        self.screenshot(&path)
    }

    fn handle(&mut self, event_loop: &ActiveEventLoop, event: WindowEvent) -> anyhow::Result<()> {
        if let Some(g) = &mut self.gfx {
            let r = g.egui_state.on_window_event(&g.window, &event);
            if r.repaint {
                g.window.request_redraw();
            }
            let pointer_or_key = matches!(
                event,
                WindowEvent::MouseInput { .. }
                    | WindowEvent::MouseWheel { .. }
                    | WindowEvent::KeyboardInput { .. }
            );
            if r.consumed && pointer_or_key {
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
                if self
                    .args
                    .screenshot_after
                    .as_ref()
                    .is_some_and(|(n, _)| self.frames >= *n)
                {
                    event_loop.exit();
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = (position.x as f32, position.y as f32);
                let (dx, dy) = (p.0 - self.cursor.0, p.1 - self.cursor.1);
                self.cursor = p;
                let (_, h) = self.size();
                if self.buttons[0] {
                    self.orbit.drag(dx, dy);
                } else if self.buttons[1] || self.buttons[2] {
                    self.orbit.pan(dx, dy, self.projection(), h);
                } else {
                    return Ok(());
                }
                if let Some(g) = &self.gfx {
                    g.window.request_redraw();
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let i = match button {
                    MouseButton::Left => 0,
                    MouseButton::Right => 1,
                    MouseButton::Middle => 2,
                    _ => return Ok(()),
                };
                self.buttons[i] = state == ElementState::Pressed;
                if i == 0 && state == ElementState::Pressed {
                    let now = Instant::now();
                    let double = self.last_click.is_some_and(|(t, p)| {
                        now - t < Duration::from_millis(400)
                            && (p.0 - self.cursor.0).abs() + (p.1 - self.cursor.1).abs() < 6.0
                    });
                    self.last_click = Some((now, self.cursor));
                    if double && let Some(point) = self.point_under_cursor() {
                        self.orbit.center_on(point);
                        if let Some(g) = &self.gfx {
                            g.window.request_redraw();
                        }
                    }
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                let factor = 0.85f32.powf(steps);
                let point = self.point_under_cursor().unwrap_or(self.orbit.target);
                if let Projection::Orthographic { height } =
                    self.orbit.zoom_towards(factor, point, self.projection())
                {
                    self.ortho_height = height;
                }
                if let Some(g) = &self.gfx {
                    g.window.request_redraw();
                }
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                self.key(event_loop, &event.logical_key)?;
            }
            _ => {}
        }
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        if let Err(e) = self.init(event_loop) {
            self.error = Some(e);
            event_loop.exit();
            return;
        }
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if let Err(e) = self.handle(event_loop, event) {
            self.error = Some(e);
            event_loop.exit();
        }
    }
}

/// Opens the window and runs until it is closed (or the screenshot is saved).
///
/// # Errors
/// When there is no display or GPU adapter, or drawing fails.
pub fn run(prepared: Prepared, args: ViewArgs) -> anyhow::Result<ViewReport> {
    let event_loop = EventLoop::new().context("opening the display (is DISPLAY set?)")?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let (_, center, radius) = render::world_frame(&prepared, &args.scene);
    let aspect = args.scene.render.width as f32 / args.scene.render.height as f32;
    let start = render::camera(
        &args.scene,
        center,
        radius,
        aspect,
        args.scene.camera.azimuth,
    );
    let mut orbit = Orbit::from_angles(
        start.target,
        (start.eye - start.target).length(),
        args.scene.camera.azimuth,
        args.scene.camera.elevation,
    );
    orbit.mode = OrbitMode::Turntable;
    let ortho_height = args.scene.camera.ortho_height.unwrap_or(2.0 * radius);
    let mut args = args;
    args.scene.lights = Some(args.scene.light_sections());
    let mut app = App {
        projection_kind: args.scene.camera.projection,
        prepared,
        args,
        gfx: None,
        orbit,
        home: orbit,
        ortho_height,
        cursor: (0.0, 0.0),
        buttons: [false; 3],
        last_click: None,
        frames: 0,
        frame_ms_total: 0.0,
        shots: 0,
        error: None,
        report: ViewReport::default(),
        egui: {
            let ctx = egui::Context::default();
            // No animations: frames are deterministic (and tests repeatable).
            ctx.all_styles_mut(|s| s.animation_time = 0.0);
            ctx
        },
        show_panel: true,
        show_help: false,
        last_frame_ms: 0.0,
        status: String::new(),
    };
    event_loop.run_app(&mut app)?;
    if let Some(e) = app.error {
        return Err(e);
    }
    app.report.frames = app.frames;
    app.report.mean_frame_ms = app.frame_ms_total / f64::from(app.frames.max(1));
    Ok(app.report)
}

/// What the panel edits.
struct UiState {
    scene: Scene,
    projection: ProjectionKind,
    orbit_mode: OrbitMode,
    save: bool,
}

/// What the panel shows.
struct PanelInfo {
    vertices: usize,
    triangles: usize,
    dropped: usize,
    frame_ms: f64,
    adapter: String,
    status: String,
}

const HELP: &str = "Left drag: orbit (T: turntable / trackball)\n\
Right or middle drag: pan\n\
Wheel: zoom towards the cursor\n\
Double click: centre on the point\n\
R: reset    1-6: front, back, left, right, top, bottom\n\
F: flat / Gouraud / Phong    B: Phong / Blinn-Phong\n\
O: orthographic    L: panel    H: this help\n\
S or F12: screenshot    Esc: quit";

fn rgb(ui: &mut egui::Ui, label: &str, c: &mut meshlight_scene::Rgb) {
    ui.horizontal(|ui| {
        ui.color_edit_button_rgb(&mut c.0);
        ui.label(label);
    });
}

fn vec3(ui: &mut egui::Ui, label: &str, v: &mut [f32; 3]) {
    ui.horizontal(|ui| {
        ui.label(label);
        for x in v.iter_mut() {
            ui.add(egui::DragValue::new(x).speed(0.05));
        }
    });
}

/// The side panel and the help window.
fn panel(ui: &mut egui::Ui, st: &mut UiState, info: &PanelInfo, show: bool, help: bool) {
    if help {
        egui::Window::new("Help").show(ui.ctx(), |ui| {
            ui.label(HELP);
        });
    }
    if !show {
        return;
    }
    egui::Panel::left("panel").show(ui, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Mesh");
            ui.label(format!(
                "{} vertices, {} triangles",
                info.vertices, info.triangles
            ));
            ui.label(format!("{} degenerate faces dropped", info.dropped));
            ui.label(format!(
                "frame {:.1} ms ({:.0} fps)",
                info.frame_ms,
                1000.0 / info.frame_ms.max(1e-3)
            ));
            ui.label(&info.adapter);
            ui.separator();
            ui.heading("Shading");
            let r = &mut st.scene.render;
            ui.horizontal(|ui| {
                ui.radio_value(&mut r.shading, ShadingKind::Flat, "flat");
                ui.radio_value(&mut r.shading, ShadingKind::Gouraud, "Gouraud");
                ui.radio_value(&mut r.shading, ShadingKind::Phong, "Phong");
            });
            ui.horizontal(|ui| {
                ui.radio_value(&mut r.specular_model, SpecularKind::Phong, "Phong");
                ui.radio_value(
                    &mut r.specular_model,
                    SpecularKind::BlinnPhong,
                    "Blinn-Phong",
                );
            });
            ui.checkbox(&mut r.two_sided, "two-sided lighting");
            ui.checkbox(&mut r.cull, "cull back faces");
            rgb(ui, "background", &mut r.background);
            ui.horizontal(|ui| {
                ui.radio_value(
                    &mut st.projection,
                    ProjectionKind::Perspective,
                    "perspective",
                );
                ui.radio_value(
                    &mut st.projection,
                    ProjectionKind::Orthographic,
                    "orthographic",
                );
            });
            ui.horizontal(|ui| {
                ui.radio_value(&mut st.orbit_mode, OrbitMode::Turntable, "turntable");
                ui.radio_value(&mut st.orbit_mode, OrbitMode::Trackball, "trackball");
            });
            ui.separator();
            ui.heading("Material");
            let m = &mut st.scene.material;
            rgb(ui, "ambient ρa", &mut m.ambient);
            rgb(ui, "diffuse ρd", &mut m.diffuse);
            rgb(ui, "specular ρsp", &mut m.specular);
            ui.add(egui::Slider::new(&mut m.shininess, 0.0..=256.0).text("exponent f"));
            ui.checkbox(&mut m.vertex_colors, "vertex colours");
            ui.separator();
            ui.heading("Lights");
            let lights = st.scene.lights.get_or_insert_with(Vec::new);
            let mut remove = None;
            for (i, l) in lights.iter_mut().enumerate() {
                ui.push_id(i, |ui| {
                    ui.horizontal(|ui| {
                        ui.label(format!("light {}", i + 1));
                        egui::ComboBox::from_id_salt("kind")
                            .selected_text(format!("{:?}", l.kind).to_lowercase())
                            .show_ui(ui, |ui| {
                                use meshlight_scene::LightType;
                                ui.selectable_value(&mut l.kind, LightType::Point, "point");
                                ui.selectable_value(
                                    &mut l.kind,
                                    LightType::Directional,
                                    "directional",
                                );
                                ui.selectable_value(&mut l.kind, LightType::Spot, "spot");
                            });
                        if ui.button("remove").clicked() {
                            remove = Some(i);
                        }
                    });
                    use meshlight_scene::{LightType, SpaceKind};
                    if l.kind != LightType::Directional {
                        vec3(ui, "position", &mut l.position);
                    }
                    if l.kind != LightType::Point {
                        vec3(ui, "direction", &mut l.direction);
                    }
                    rgb(ui, "intensity Is", &mut l.intensity);
                    rgb(ui, "ambient Ia", &mut l.ambient);
                    if l.kind == LightType::Spot {
                        ui.add(egui::Slider::new(&mut l.cutoff, 0.0..=90.0).text("cutoff"));
                        ui.add(egui::Slider::new(&mut l.exponent, 0.0..=128.0).text("exponent e"));
                    }
                    if l.kind != LightType::Directional {
                        vec3(ui, "attenuation", &mut l.attenuation);
                    }
                    ui.horizontal(|ui| {
                        ui.radio_value(&mut l.space, SpaceKind::World, "world");
                        ui.radio_value(&mut l.space, SpaceKind::Camera, "camera");
                    });
                });
                ui.separator();
            }
            if let Some(i) = remove {
                lights.remove(i);
            }
            if lights.len() < meshlight_gpu::MAX_LIGHTS && ui.button("add light").clicked() {
                lights.push(meshlight_scene::LightSection::default());
            }
            ui.separator();
            if ui.button("save scene (meshlight-scene.toml)").clicked() {
                st.save = true;
            }
            if !info.status.is_empty() {
                ui.label(&info.status);
            }
        });
    });
}
