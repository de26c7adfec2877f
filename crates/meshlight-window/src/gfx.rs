//! The window's GPU side: the surface and the device, and drawing one frame
//! (the 3-D view of `meshlight_ui::ViewGpu`, then egui over it) or a
//! screenshot.

use std::path::Path;
use std::sync::Arc;

use anyhow::Context;
use meshlight_gpu::{GpuRenderer, wgpu};
use meshlight_ui::ViewGpu;
use meshlight_viewer::{Segment, Viewer};
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

pub struct Gfx {
    pub window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    pub config: wgpu::SurfaceConfiguration,
    /// The 3-D view's buffers and pipelines.
    pub view: ViewGpu,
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
            view: ViewGpu::new(device.clone(), queue.clone(), info, format),
            device,
            queue,
            config,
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
        let view = frame.texture.create_view(&Default::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        self.view.encode(
            &mut encoder,
            &view,
            (size.width, size.height),
            viewer,
            on_top,
        )?;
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
        let image = self.view.screenshot(viewer)?;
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
