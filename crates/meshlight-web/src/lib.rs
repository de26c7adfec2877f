//! The viewer in a browser: `meshlight-viewer`'s state with meshlight-ui's
//! panel and 3-D view, on a canvas through eframe's web runner (WebGPU
//! where the browser offers an adapter, else WebGL2: one .wasm for both).
//! Built by `scripts/build-web` into a static site (`target/web/`).
//!
//! The page opens the lecture cube with a one-line hint; a PLY file
//! dropped on the page, picked with Open, or named by `?url=...` replaces
//! it. Jobs (parsing, normals) run between frames: wasm32 has no threads
//! (see `meshlight_viewer::jobs::spawn`). Empty on any other target.
#![cfg(target_arch = "wasm32")]

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

use meshlight_gpu::wgpu;
use meshlight_scene::Scene;
use meshlight_ui::{FrameInfo, ViewGpu};
use meshlight_viewer::{Actions, Button, Effect, Key, Source, Viewer};
use wasm_bindgen::prelude::*;

/// The lecture's cube, shown when the page opens without a file.
const CUBE: &[u8] = include_bytes!("../../../testdata/ply/lecture_cube.ply");

/// The colour target the 3-D view is drawn into before egui shows it:
/// linear 8-bit (the shader applies the scene's gamma, as on the desktop).
const VIEW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Files that arrived (dropped, picked or fetched), waiting for the next
/// frame: a name and the bytes, or the error's text.
type Inbox = Rc<RefCell<Vec<(String, Result<Vec<u8>, String>)>>>;

/// What the page's script asks of the viewer and sees of it
/// (`window.meshlight`, see docs/web.md), shared with the app between frames.
#[derive(Default)]
struct Hook {
    /// The egui context, to wake the app.
    ctx: Option<egui::Context>,
    /// Scenes given by `setScene`, for the next frame.
    scenes: Vec<String>,
    /// "webgpu" or "webgl2".
    backend: &'static str,
    /// Loads finished (a mesh shown, or an error), and the error of the last.
    loads: u32,
    error: Option<String>,
    /// Lit frames drawn since the last load finished.
    frames: u32,
    /// The mesh shown: its name, vertices and triangles.
    mesh: Option<(String, usize, usize)>,
    /// The 3-D view's rectangle in CSS pixels: x, y, width, height.
    view: [f32; 4],
    /// The status line and the scene as TOML, as of the last frame.
    status: String,
    scene: String,
    /// Files fetched for `open`, handed to the app's inbox.
    inbox: Option<Inbox>,
    /// `capture` calls waiting for the next frame: the size, and the
    /// promise's resolve and reject.
    captures: Vec<((u32, u32), js_sys::Function, js_sys::Function)>,
}

thread_local! {
    static HOOK: RefCell<Hook> = RefCell::default();
}

/// `window.meshlight.backend()`: "webgpu" or "webgl2" ("" before the
/// device is up).
#[wasm_bindgen(js_name = meshlightBackend)]
#[must_use]
pub fn hook_backend() -> String {
    HOOK.with(|h| h.borrow().backend.to_owned())
}

/// The viewer's state for `window.meshlight`: `{loads, frames, error,
/// status, mesh, vertices, triangles}` (see docs/web.md).
#[wasm_bindgen(js_name = meshlightState)]
#[must_use]
pub fn hook_state() -> js_sys::Object {
    let o = js_sys::Object::new();
    HOOK.with(|h| {
        let h = h.borrow();
        let set = |k: &str, v: JsValue| {
            let _ = js_sys::Reflect::set(&o, &k.into(), &v);
        };
        set("loads", h.loads.into());
        set("frames", h.frames.into());
        set(
            "error",
            h.error.clone().map_or(JsValue::NULL, JsValue::from),
        );
        set("status", h.status.clone().into());
        let view = js_sys::Array::new();
        for v in h.view {
            view.push(&f64::from(v).into());
        }
        set("view", view.into());
        if let Some((name, v, t)) = &h.mesh {
            set("mesh", name.clone().into());
            set("vertices", (*v as f64).into());
            set("triangles", (*t as f64).into());
        }
    });
    o
}

/// `window.meshlight.open(url)`'s first half: fetches `url` and opens it
/// (the page's script waits for `loads` to move on).
#[wasm_bindgen(js_name = meshlightOpen)]
pub fn hook_open(url: String) {
    HOOK.with(|h| {
        let h = h.borrow();
        if let (Some(inbox), Some(ctx)) = (&h.inbox, &h.ctx) {
            fetch_into(url, inbox.clone(), ctx.clone());
        }
    });
}

/// `window.meshlight.scene()`: the scene as TOML, which `meshlight render
/// --scene` reads.
#[wasm_bindgen(js_name = meshlightScene)]
#[must_use]
pub fn hook_scene() -> String {
    HOOK.with(|h| h.borrow().scene.clone())
}

/// `window.meshlight.setScene(toml)`: taken at the next frame (an error
/// shows as `error`).
#[wasm_bindgen(js_name = meshlightSetScene)]
pub fn hook_set_scene(toml: String) {
    HOOK.with(|h| {
        let mut h = h.borrow_mut();
        h.scenes.push(toml);
        if let Some(ctx) = &h.ctx {
            ctx.request_repaint();
        }
    });
}

/// `window.meshlight.capture(width, height)`: a promise of a PNG data URL
/// of the 3-D view alone, drawn at that size (the panel and the gizmos
/// left out), as `meshlight render --scene` of `scene()` at that size draws
/// it.
#[wasm_bindgen(js_name = meshlightCapture)]
pub fn hook_capture(width: u32, height: u32) -> js_sys::Promise {
    js_sys::Promise::new(&mut |resolve, reject| {
        HOOK.with(|h| {
            let mut h = h.borrow_mut();
            h.captures.push((
                (width.clamp(1, 8192), height.clamp(1, 8192)),
                resolve,
                reject,
            ));
            if let Some(ctx) = &h.ctx {
                ctx.request_repaint();
            }
        });
    })
}

/// Starts the viewer on the page's canvas `meshlight_canvas`.
///
/// # Errors
/// When the page has no such canvas or no graphics at all.
#[wasm_bindgen(start)]
pub fn start() -> Result<(), JsValue> {
    eframe::WebLogger::init(log::LevelFilter::Warn).ok();
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or("no document")?;
    let canvas: web_sys::HtmlCanvasElement = document
        .get_element_by_id("meshlight_canvas")
        .ok_or("no canvas with id meshlight_canvas")?
        .dyn_into()?;
    wasm_bindgen_futures::spawn_local(async move {
        let runner = eframe::WebRunner::new();
        let started = runner
            .start(
                canvas,
                eframe::WebOptions::default(),
                Box::new(|cc| Ok(Box::new(App::new(cc)?) as Box<dyn eframe::App>)),
            )
            .await;
        if let Err(e) = started {
            show_fatal(&format!("meshlight could not start: {e:?}"));
        }
    });
    Ok(())
}

/// Puts a message in the page itself (when there is no canvas to draw on).
fn show_fatal(text: &str) {
    if let Some(el) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("meshlight_status"))
    {
        el.set_text_content(Some(text));
    }
}

/// A read-back image, or the error's text.
type ReadBack = Result<meshlight_raster::Image, String>;

/// What to do with a read-back image, by the read's number.
type Reader = (u64, Box<dyn FnOnce(ReadBack)>);

/// The 3-D view's texture, at the size of the view.
struct Target {
    size: (u32, u32),
    view: wgpu::TextureView,
    id: egui::TextureId,
}

struct App {
    viewer: Viewer,
    gpu: ViewGpu,
    renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    target: Option<Target>,
    adapter: String,
    inbox: Inbox,
    clock: web_time::Instant,
    last_frame_ms: f64,
    /// The pointer's buttons as the viewer last heard them.
    buttons: [bool; 3],
    /// Read-backs in flight, by number, with what to do with each image;
    /// the GPU's callbacks send the images back through the channel.
    reads: Vec<Reader>,
    next_read: u64,
    read_tx: std::sync::mpsc::Sender<(u64, ReadBack)>,
    read_rx: std::sync::mpsc::Receiver<(u64, ReadBack)>,
    ctx: egui::Context,
    /// The device is WebGL2's.
    webgl: bool,
}

impl App {
    fn new(
        cc: &eframe::CreationContext<'_>,
    ) -> Result<App, Box<dyn std::error::Error + Send + Sync>> {
        let rs = cc
            .wgpu_render_state
            .as_ref()
            .ok_or("no WebGPU or WebGL2 device")?;
        let info = rs.adapter.get_info();
        let info_backend = info.backend;
        // WebGPU keeps the adapter's name from the page.
        let adapter = if info.name.is_empty() {
            backend_name(info.backend).to_owned()
        } else {
            format!("{} on {}", info.name, backend_name(info.backend))
        };
        // The desktop's colours, whatever the system's theme.
        cc.egui_ctx.set_theme(egui::Theme::Dark);
        let gpu = ViewGpu::new(rs.device.clone(), rs.queue.clone(), info, VIEW_FORMAT);
        let mut viewer = Viewer::new(&Scene::default(), "meshlight".into(), false, true);
        let inbox: Inbox = Rc::default();
        let (read_tx, read_rx) = std::sync::mpsc::channel();
        HOOK.with(|h| {
            let mut h = h.borrow_mut();
            h.ctx = Some(cc.egui_ctx.clone());
            h.inbox = Some(inbox.clone());
            h.backend = if info_backend == wgpu::Backend::BrowserWebGpu {
                "webgpu"
            } else {
                "webgl2"
            };
        });
        match page_url() {
            Some(url) => {
                viewer.status = format!("fetching {url}");
                fetch_into(url, inbox.clone(), cc.egui_ctx.clone());
            }
            None => {
                viewer.open(Source::Static("example:cube".into(), CUBE));
                viewer.status = "Drop a PLY file on the page, or press Open (H: help)".to_owned();
            }
        }
        Ok(App {
            viewer,
            gpu,
            renderer: rs.renderer.clone(),
            target: None,
            adapter,
            inbox,
            clock: web_time::Instant::now(),
            last_frame_ms: 0.0,
            buttons: [false; 3],
            reads: Vec::new(),
            next_read: 0,
            read_tx,
            read_rx,
            ctx: cc.egui_ctx.clone(),
            webgl: info_backend == wgpu::Backend::Gl,
        })
    }

    /// Opens what arrived since the last frame.
    fn take_inbox(&mut self) {
        let arrived: Vec<_> = self.inbox.borrow_mut().drain(..).collect();
        for (name, bytes) in arrived {
            match bytes {
                Ok(b) => self.viewer.open(Source::Bytes(name, Arc::new(b))),
                Err(e) => {
                    let e = format!("{name}: {e}");
                    self.viewer.message = Some(e.clone());
                    HOOK.with(|h| {
                        let mut h = h.borrow_mut();
                        h.loads += 1;
                        h.error = Some(e);
                    });
                }
            }
        }
    }

    /// The 3-D view's texture at `size`, made or remade.
    fn target(&mut self, size: (u32, u32)) -> &Target {
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            let texture = view_texture(
                self.gpu.device(),
                "3-D view",
                size,
                wgpu::TextureUsages::TEXTURE_BINDING,
            );
            let view = texture.create_view(&Default::default());
            let mut renderer = self.renderer.write();
            let id = match self.target.take() {
                Some(old) => {
                    renderer.update_egui_texture_from_wgpu_texture(
                        self.gpu.device(),
                        &view,
                        wgpu::FilterMode::Nearest,
                        old.id,
                    );
                    old.id
                }
                None => renderer.register_native_texture(
                    self.gpu.device(),
                    &view,
                    wgpu::FilterMode::Nearest,
                ),
            };
            self.target = Some(Target { size, view, id });
        }
        self.target.as_ref().expect("made above")
    }

    /// Draws the 3-D view at `size` (without the gizmos) into a texture of
    /// its own and reads it back without blocking the page: `done` gets the
    /// image, or the error's text, once the GPU has finished.
    fn read_view(&mut self, size: (u32, u32), done: impl FnOnce(ReadBack) + 'static) {
        if self.webgl {
            // Reading a texture back takes the WebGL2 tab down here
            // (chromium 156 on SwiftShader): refused until that is solved.
            done(Err(
                "reading the view back is not available on WebGL2 yet".to_owned()
            ));
            return;
        }
        let device = self.gpu.device().clone();
        let texture = view_texture(&device, "capture", size, wgpu::TextureUsages::COPY_SRC);
        let view = texture.create_view(&Default::default());
        let kept = self.viewer.viewport;
        self.viewer
            .set_viewport([0.0, 0.0, size.0 as f32, size.1 as f32]);
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let drawn = self
            .gpu
            .encode(&mut encoder, &view, size, &self.viewer, &[]);
        self.viewer.set_viewport(kept);
        if let Err(e) = drawn {
            done(Err(format!("{e:#}")));
            return;
        }
        let row = (size.0 * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("capture"),
            size: u64::from(row) * u64::from(size.1),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(size.1),
                },
            },
            wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            },
        );
        self.gpu.queue().submit([encoder.finish()]);
        let mapped = buffer.clone();
        let id = self.next_read;
        self.next_read += 1;
        self.reads.push((id, Box::new(done)));
        let (tx, ctx) = (self.read_tx.clone(), self.ctx.clone());
        buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let image = r.map_err(|e| e.to_string()).and_then(|()| {
                let data = mapped
                    .slice(..)
                    .get_mapped_range()
                    .map_err(|e| e.to_string())?;
                let mut rgba = Vec::with_capacity((size.0 * size.1 * 4) as usize);
                for y in 0..size.1 as usize {
                    let start = y * row as usize;
                    rgba.extend_from_slice(&data[start..start + 4 * size.0 as usize]);
                }
                drop(data);
                mapped.unmap();
                // Opaque, as the CLI writes it.
                for px in rgba.chunks_exact_mut(4) {
                    px[3] = 255;
                }
                Ok(meshlight_raster::Image {
                    width: size.0,
                    height: size.1,
                    rgba,
                })
            });
            drop(texture);
            let _ = tx.send((id, image));
            ctx.request_repaint();
        });
    }

    /// Hands finished read-backs to their callers.
    fn finish_reads(&mut self) {
        if !self.reads.is_empty() {
            // Lets a backend that maps on polling (WebGL2) call back.
            let _ = self.gpu.device().poll(wgpu::PollType::Poll);
        }
        while let Ok((id, image)) = self.read_rx.try_recv() {
            if let Some(k) = self.reads.iter().position(|r| r.0 == id) {
                let (_, done) = self.reads.swap_remove(k);
                done(image);
            }
        }
    }

    /// Saves the 3-D view as a PNG and the scene as TOML: two downloads.
    fn save(&mut self, size: (u32, u32)) {
        let scene = self.viewer.scene_text();
        download("meshlight.toml", "application/toml", scene.as_bytes());
        self.read_view(size, |image| {
            match image.and_then(|i| meshlight_pipeline::encode_png(&i).map_err(|e| e.to_string()))
            {
                Ok(png) => download("meshlight.png", "image/png", &png),
                Err(e) => log::warn!("save image: {e}"),
            }
        });
        self.viewer.status = "saved meshlight.png and meshlight.toml (your downloads)".to_owned();
    }

    /// The pointer, the wheel and the keys over the 3-D view, in the
    /// view's own pixels (its top-left corner is the viewer's origin).
    fn input(
        &mut self,
        ctx: &egui::Context,
        response: &egui::Response,
        rect: egui::Rect,
        ppp: f32,
    ) {
        let now = self.clock.elapsed().as_secs_f64() * 1000.0;
        let mut effects = Vec::new();
        if let Some(p) = ctx.pointer_latest_pos() {
            let (x, y) = ((p.x - rect.min.x) * ppp, (p.y - rect.min.y) * ppp);
            effects.push(self.viewer.cursor_moved(x, y));
        }
        let down = ctx.input(|i| {
            [
                i.pointer.button_down(egui::PointerButton::Primary),
                i.pointer.button_down(egui::PointerButton::Secondary),
                i.pointer.button_down(egui::PointerButton::Middle),
            ]
        });
        for (k, button) in [Button::Left, Button::Right, Button::Middle]
            .into_iter()
            .enumerate()
        {
            // A press counts over the view; a release wherever it happens.
            let pressed = down[k] && !self.buttons[k] && response.hovered();
            let released = !down[k] && self.buttons[k];
            if pressed || released {
                self.buttons[k] = pressed;
                effects.push(self.viewer.button(button, pressed, now));
            }
        }
        if response.hovered() {
            let scroll = ctx.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                effects.push(self.viewer.wheel(scroll / 40.0));
            }
        }
        if !ctx.egui_wants_keyboard_input() {
            let keys: Vec<Key> = ctx.input(|i| {
                i.events
                    .iter()
                    .filter_map(|e| match e {
                        egui::Event::Text(t) => Some(Key::Char(t.clone())),
                        egui::Event::Key {
                            key: egui::Key::F12,
                            pressed: true,
                            ..
                        } => Some(Key::F12),
                        _ => None,
                    })
                    .collect()
            });
            for k in keys {
                effects.push(self.viewer.key(&k));
            }
        }
        if effects.iter().any(|e| matches!(e, Effect::Screenshot(_))) {
            let size = (
                self.viewer.viewport[2] as u32,
                self.viewer.viewport[3] as u32,
            );
            self.save((size.0.max(1), size.1.max(1)));
        }
        if effects.iter().any(|e| *e != Effect::None) {
            ctx.request_repaint();
        }
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let t = web_time::Instant::now();
        let ctx = ui.ctx().clone();
        // Files dropped on the page are read asynchronously, then opened.
        for file in ctx.input(|i| i.raw.dropped_files.clone()) {
            read_dropped(file, self.inbox.clone(), ctx.clone());
        }
        self.take_inbox();
        self.finish_reads();
        for text in HOOK.with(|h| std::mem::take(&mut h.borrow_mut().scenes)) {
            if let Err(e) = self.viewer.set_scene_text(&text, "the page's scene") {
                self.viewer.message = Some(e);
            }
        }
        let was_loading = self.viewer.jobs.loading.is_some();
        let polled = self.viewer.poll_jobs();
        if was_loading && self.viewer.jobs.loading.is_none() {
            HOOK.with(|h| {
                let mut h = h.borrow_mut();
                h.loads += 1;
                h.frames = 0;
                h.error = self.viewer.message.clone();
            });
        }
        if let Some((generation, edges)) = &polled.wire {
            self.gpu.upload_wire(&mut self.viewer, *generation, edges);
        }
        let now = self.clock.elapsed().as_secs_f64() * 1000.0;
        let inspected = self
            .viewer
            .settings()
            .filter(|_| self.viewer.inspector_shown(now))
            .and_then(|s| self.viewer.inspection(&s));
        let mut act = Actions::default();
        let info = FrameInfo {
            adapter: &self.adapter,
            frame_ms: self.last_frame_ms,
            normals_stride: self.gpu.normals_stride(),
            notice: None,
            inspection: inspected.as_ref().map(|i| &i.0),
        };
        if ui.button("Open").clicked() {
            pick_file(self.inbox.clone(), ctx.clone());
        }
        let rect = meshlight_ui::show(ui, &mut self.viewer, &info, &mut act);
        let ppp = ctx.pixels_per_point();
        let size = (
            ((rect.width() * ppp).round() as u32).max(1),
            ((rect.height() * ppp).round() as u32).max(1),
        );
        self.viewer
            .set_viewport([0.0, 0.0, size.0 as f32, size.1 as f32]);
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        self.input(&ctx, &response, rect, ppp);
        let v = &mut self.viewer;
        let drawable = v
            .mesh
            .as_ref()
            .and_then(|m| meshlight_ui::undrawable(&m.loaded.prepared));
        if let Some(why) = drawable {
            if v.message.is_none() {
                v.message = Some(why.to_owned());
            }
        } else if let Err(e) = self.gpu.sync(v) {
            v.message = Some(format!("{e:#}"));
        }
        let mut on_top = Vec::new();
        if let Some(s) = &self.viewer.settings()
            && self.viewer.show.gizmos
        {
            on_top.extend(self.viewer.gizmos(s).1);
        }
        if let Some((_, segs)) = inspected {
            on_top.extend(segs);
        }
        let id = self.target(size).id;
        let target = self.target.as_ref().expect("made above");
        let mut encoder = self
            .gpu
            .device()
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let drawn = self
            .gpu
            .encode(&mut encoder, &target.view, size, &self.viewer, &on_top);
        self.gpu.queue().submit([encoder.finish()]);
        let drawn_ok = drawn.is_ok();
        if let Err(e) = drawn {
            self.viewer.message = Some(format!("{e:#}"));
        }
        ui.painter().image(
            id,
            rect,
            egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
            egui::Color32::WHITE,
        );
        match self.viewer.act(&act) {
            Effect::None => {}
            Effect::Screenshot(_) => {
                self.save(size);
                ctx.request_repaint();
            }
            _ => ctx.request_repaint(),
        }
        for (at, resolve, reject) in HOOK.with(|h| std::mem::take(&mut h.borrow_mut().captures)) {
            self.read_view(at, move |image| {
                match image
                    .and_then(|i| meshlight_pipeline::encode_png(&i).map_err(|e| e.to_string()))
                {
                    Ok(png) => {
                        let url = format!("data:image/png;base64,{}", base64(&png));
                        let _ = resolve.call1(&JsValue::NULL, &url.into());
                    }
                    Err(e) => {
                        let _ = reject.call1(&JsValue::NULL, &e.into());
                    }
                }
            });
            ctx.request_repaint();
        }
        if self.viewer.jobs.pending() || polled.changed {
            ctx.request_repaint();
        }
        self.last_frame_ms = t.elapsed().as_secs_f64() * 1000.0;
        HOOK.with(|h| {
            let mut h = h.borrow_mut();
            let v = &self.viewer;
            h.mesh = v.mesh.as_ref().map(|m| {
                let tri = &m.loaded.prepared.tri;
                (
                    m.loaded.name.clone(),
                    tri.positions.len(),
                    tri.triangle_count(),
                )
            });
            if drawn_ok && h.mesh.is_some() {
                h.frames += 1;
            }
            h.status.clone_from(&v.status);
            h.view = [rect.min.x, rect.min.y, rect.width(), rect.height()];
            h.scene = v.scene_text();
            if h.error.is_none() {
                h.error.clone_from(&v.message);
            }
        });
    }
}

/// A `size` texture of [`VIEW_FORMAT`] to draw the 3-D view into, also
/// usable as `usage`.
fn view_texture(
    device: &wgpu::Device,
    label: &str,
    size: (u32, u32),
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size.0,
            height: size.1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: VIEW_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
        view_formats: &[],
    })
}

/// "WebGPU" or "WebGL2", from wgpu's backend.
fn backend_name(b: wgpu::Backend) -> &'static str {
    match b {
        wgpu::Backend::BrowserWebGpu => "WebGPU",
        wgpu::Backend::Gl => "WebGL2",
        _ => "another backend",
    }
}

/// The page's `?url=...`, if it has one.
fn page_url() -> Option<String> {
    let search = web_sys::window()?.location().search().ok()?;
    web_sys::UrlSearchParams::new_with_str(&search)
        .ok()?
        .get("url")
}

/// Reads a dropped file's bytes into the inbox.
fn read_dropped(file: egui::DroppedFileHandle, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let name = file.path().display().to_string();
        let bytes = file.bytes_async().await;
        inbox.borrow_mut().push((name, bytes));
        ctx.request_repaint();
    });
}

/// Fetches `url` into the inbox; a network or CORS error becomes the
/// error's text.
fn fetch_into(url: String, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let bytes = fetch(&url).await;
        inbox.borrow_mut().push((url, bytes));
        ctx.request_repaint();
    });
}

async fn fetch(url: &str) -> Result<Vec<u8>, String> {
    use wasm_bindgen_futures::JsFuture;
    let why = |e: JsValue| {
        e.as_string()
            .or_else(|| {
                e.dyn_ref::<js_sys::Error>()
                    .map(|e| String::from(e.message()))
            })
            .unwrap_or_else(|| format!("{e:?}"))
    };
    let window = web_sys::window().ok_or("no window")?;
    let response = JsFuture::from(window.fetch_with_str(url))
        .await
        .map_err(|e| format!("could not fetch it (a network or CORS error): {}", why(e)))?;
    let response: web_sys::Response = response.dyn_into().map_err(why)?;
    if !response.ok() {
        return Err(format!(
            "the server answered {} {}",
            response.status(),
            response.status_text()
        ));
    }
    let buffer = JsFuture::from(response.array_buffer().map_err(why)?)
        .await
        .map_err(why)?;
    Ok(js_sys::Uint8Array::new(&buffer).to_vec())
}

/// Opens the browser's file picker; the chosen file goes to the inbox.
fn pick_file(inbox: Inbox, ctx: egui::Context) {
    let Some(document) = web_sys::window().and_then(|w| w.document()) else {
        return;
    };
    let Ok(input) = document.create_element("input") else {
        return;
    };
    let Ok(input) = input.dyn_into::<web_sys::HtmlInputElement>() else {
        return;
    };
    input.set_type("file");
    input.set_accept(".ply");
    let chosen = input.clone();
    let on_change = Closure::<dyn FnMut()>::new(move || {
        let Some(file) = chosen.files().and_then(|f| f.get(0)) else {
            return;
        };
        let (inbox, ctx) = (inbox.clone(), ctx.clone());
        wasm_bindgen_futures::spawn_local(async move {
            let name = file.name();
            let bytes = wasm_bindgen_futures::JsFuture::from(file.array_buffer())
                .await
                .map(|b| js_sys::Uint8Array::new(&b).to_vec())
                .map_err(|e| format!("could not read it: {e:?}"));
            inbox.borrow_mut().push((name, bytes));
            ctx.request_repaint();
        });
    });
    input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
    on_change.forget();
    input.click();
}

/// Offers `bytes` to the user as a download named `name`.
fn download(name: &str, mime: &str, bytes: &[u8]) {
    let Some(document) = web_sys::window().and_then(|w| w.document()) else {
        return;
    };
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(mime);
    let Ok(blob) = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options) else {
        return;
    };
    let Ok(url) = web_sys::Url::create_object_url_with_blob(&blob) else {
        return;
    };
    if let Ok(a) = document
        .create_element("a")
        .map(JsCast::unchecked_into::<web_sys::HtmlAnchorElement>)
    {
        a.set_href(&url);
        a.set_download(name);
        a.click();
    }
    let _ = web_sys::Url::revoke_object_url(&url);
}

/// Standard base64, for a data URL.
fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(char::from(ABC[((n >> (18 - 6 * k)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}
