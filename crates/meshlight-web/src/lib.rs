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
use std::sync::atomic::Ordering::Relaxed;

use meshlight_gpu::wgpu;
use meshlight_scene::Scene;
use meshlight_ui::{FrameInfo, ViewGpu};
use meshlight_viewer::{Actions, Button, Effect, Key, Progress, Source, Viewer};
use wasm_bindgen::prelude::*;

/// The lecture's cube, shown when the page opens without a file.
const CUBE: &[u8] = include_bytes!("../../../testdata/ply/lecture_cube.ply");

/// The colour target the 3-D view is drawn into before egui shows it:
/// linear 8-bit (the shader applies the scene's gamma, as on the desktop).
const VIEW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// What the file readers (a dropped or picked file, a fetch) tell the app
/// at its next frame.
enum Arrival {
    /// A read began: its name and progress (shown until the load takes over).
    Started(String, Arc<Progress>),
    /// A read ended: the name and the bytes, or the error's text.
    Done(String, Result<Vec<u8>, String>),
    /// Files dropped or picked together ended: the model's name and bytes,
    /// and the others (its MTL, textures, `.bin`).
    DoneWith(String, Vec<u8>, meshlight_viewer::SideSet),
    /// A scene fetched by the panel's scene box: its URL and text, or the error.
    Scene(String, Result<String, String>),
}

/// The arrivals waiting for the next frame.
type Inbox = Rc<RefCell<Vec<Arrival>>>;

/// Bytes a file is read by at a time (`Blob.slice`), between which the page
/// draws and the progress bar moves.
const SLICE: u64 = 8 << 20;

/// Files over this many bytes are refused before reading: a page's
/// WebAssembly memory ends at 4 GiB, and it must hold the file and the mesh
/// made of it.
const MAX_FILE: u64 = 2 << 30;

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
    /// Lit frames drawn since the last load finished, and frames drawn in all.
    frames: u32,
    drawn: u64,
    /// The last frame's own time (the app's work in it), ms.
    frame_ms: f64,
    /// A load in flight: what it is doing and the share done.
    loading: Option<(&'static str, f32)>,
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

/// The viewer's state for `window.meshlight`: `{loads, frames, drawn,
/// frame_ms, loading, error, status, view, mesh, vertices, triangles}`
/// (see docs/web.md).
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
        set("drawn", (h.drawn as f64).into());
        set("frame_ms", h.frame_ms.into());
        if let Some((stage, fraction)) = h.loading {
            let l = js_sys::Object::new();
            let _ = js_sys::Reflect::set(&l, &"stage".into(), &stage.into());
            let _ = js_sys::Reflect::set(&l, &"fraction".into(), &f64::from(fraction).into());
            set("loading", l.into());
        }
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
                web_options(),
                Box::new(|cc| Ok(Box::new(App::new(cc)?) as Box<dyn eframe::App>)),
            )
            .await;
        if let Err(e) = started {
            show_fatal(&format!("meshlight could not start: {e:?}"));
        }
    });
    Ok(())
}

/// eframe's options, with a device that may hold the adapter's biggest
/// buffers (WebGPU's defaults stop at 256 MiB, far below what a desktop
/// GPU allows): a big mesh fits where the GPU can take it, and is refused
/// with the sizes where it cannot.
fn web_options() -> eframe::WebOptions {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = Arc::new(|adapter| {
        let gl = adapter.get_info().backend == wgpu::Backend::Gl;
        let base = if gl {
            wgpu::Limits::downlevel_webgl2_defaults()
        } else {
            wgpu::Limits::default()
        };
        let offered = adapter.limits();
        wgpu::DeviceDescriptor {
            label: Some("meshlight"),
            required_limits: wgpu::Limits {
                max_texture_dimension_2d: 8192.min(offered.max_texture_dimension_2d),
                max_buffer_size: if gl {
                    base.max_buffer_size
                } else {
                    offered.max_buffer_size
                },
                max_storage_buffer_binding_size: if gl {
                    base.max_storage_buffer_binding_size
                } else {
                    offered.max_storage_buffer_binding_size
                },
                ..base
            },
            ..Default::default()
        }
    });
    let mut options = eframe::WebOptions::default();
    options.wgpu_options.wgpu_setup = egui_wgpu::WgpuSetup::CreateNew(setup);
    options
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
        for arrival in arrived {
            match arrival {
                Arrival::Started(name, progress) => {
                    self.viewer.message = None;
                    self.viewer.jobs.arriving(name, progress);
                }
                Arrival::Done(name, Ok(b)) => self.viewer.open(Source::Bytes(name, Arc::new(b))),
                Arrival::DoneWith(name, b, sides) => {
                    self.viewer
                        .open(Source::BytesWith(name, Arc::new(b), sides));
                }
                Arrival::Scene(url, text) => {
                    let set = text
                        .map_err(|e| format!("{url}: {e}"))
                        .and_then(|t| self.viewer.set_scene_text(&t, &url));
                    self.viewer.message = set.err();
                    if self.viewer.message.is_none() {
                        self.viewer.status = format!("loaded the scene {url}");
                    }
                }
                Arrival::Done(name, Err(e)) => {
                    // The reading's progress goes; the frame's count of
                    // finished loads sees the error.
                    self.viewer.jobs.loading = None;
                    self.viewer.message = Some(format!("{name}: {e}"));
                    HOOK.with(|h| {
                        let mut h = h.borrow_mut();
                        h.loads += 1;
                        h.frames = 0;
                        h.error.clone_from(&self.viewer.message);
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
            // Reading a texture back took the WebGL2 tab down here
            // (chromium 156 on SwiftShader): the CPU rasterizer, the
            // reference the GPU is tested against, draws it instead.
            done(self.cpu_view(size));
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

    /// The 3-D view at `size` drawn by the CPU rasterizer, as `meshlight
    /// render --scene` draws the page's scene (without the wireframe and
    /// normals overlays, which only the GPU draws).
    fn cpu_view(&mut self, size: (u32, u32)) -> ReadBack {
        let kept = self.viewer.viewport;
        self.viewer
            .set_viewport([0.0, 0.0, size.0 as f32, size.1 as f32]);
        let settings = self.viewer.settings();
        self.viewer.set_viewport(kept);
        let (Some(settings), Some(m)) = (settings, self.viewer.mesh.as_ref()) else {
            return Err("no mesh to draw".to_owned());
        };
        meshlight_pipeline::render_with(&m.loaded.prepared, &self.viewer.scene, &settings)
            .map(|(image, _)| image)
            .map_err(|e| e.to_string())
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

    /// The panel's buttons that mean something else in a page: the mesh and
    /// scene boxes take URLs (fetched), and saving the scene downloads it.
    fn web_actions(&mut self, act: &mut Actions, ctx: &egui::Context) {
        if std::mem::take(&mut act.open_mesh) {
            let url = self.viewer.mesh_path.trim().to_owned();
            if !url.is_empty() {
                fetch_into(url, self.inbox.clone(), ctx.clone());
            }
        }
        if std::mem::take(&mut act.save_scene) {
            let scene = self.viewer.scene_text();
            download("meshlight.toml", "application/toml", scene.as_bytes());
            self.viewer.status = "saved meshlight.toml (your downloads)".to_owned();
        }
        if std::mem::take(&mut act.load_scene) {
            let url = self.viewer.scene_path.trim().to_owned();
            let (inbox, ctx) = (self.inbox.clone(), ctx.clone());
            wasm_bindgen_futures::spawn_local(async move {
                let text = fetch(&url, &Progress::default(), &ctx)
                    .await
                    .and_then(|b| b.ok_or_else(|| "cancelled".to_owned()))
                    .and_then(|b| String::from_utf8(b).map_err(|_| "not UTF-8 text".to_owned()));
                inbox.borrow_mut().push(Arrival::Scene(url, text));
                ctx.request_repaint();
            });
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
            // A pinch (or ctrl and the wheel): the distance divides by the
            // zoom, as that many wheel steps of 0.85 each.
            let zoom = ctx.input(egui::InputState::zoom_delta);
            if (zoom - 1.0).abs() > 1e-4 {
                effects.push(self.viewer.wheel(zoom.ln() / -(0.85f32.ln())));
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
        // Files dropped on the page are read asynchronously, then opened;
        // several dropped together are a model and the files it names.
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        if !dropped.is_empty() {
            let files: Vec<web_sys::File> = dropped
                .iter()
                .filter_map(|f| f.web_file().cloned())
                .collect();
            if files.len() < dropped.len() {
                let name = dropped[0].path().display().to_string();
                self.inbox.borrow_mut().push(Arrival::Done(
                    name,
                    Err("the browser gave no file to read".to_owned()),
                ));
            } else {
                read_files(files, self.inbox.clone(), ctx.clone());
            }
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
            log_steps(&self.viewer);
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
        self.web_actions(&mut act, &ctx);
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
        // The tab's title names the mesh, as the desktop window's does.
        if let Some(document) = web_sys::window().and_then(|w| w.document())
            && document.title() != self.viewer.title
        {
            document.set_title(&self.viewer.title);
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
            h.drawn += 1;
            h.frame_ms = self.last_frame_ms;
            h.loading = v.jobs.loading.as_ref().map(|(_, p)| {
                let (fraction, stage) = p.now();
                (stage, fraction)
            });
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
    meshlight_gpu::target_texture(
        device,
        label,
        size,
        VIEW_FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
    )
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

/// The text of a JavaScript error.
fn js_error(e: &JsValue) -> String {
    e.as_string()
        .or_else(|| {
            e.dyn_ref::<js_sys::Error>()
                .map(|e| String::from(e.message()))
        })
        .unwrap_or_else(|| format!("{e:?}"))
}

/// Room for a file of `size` bytes, or why there is none: a clear refusal
/// rather than a tab that dies.
fn room_for(size: u64) -> Result<Vec<u8>, String> {
    let mb = size as f64 / 1e6;
    let refuse = || {
        format!(
            "the file is {mb:.0} MB: more than this page can hold (a page's WebAssembly memory ends at 4 GiB, \
             and it must hold the file and the mesh made of it). Open it with the desktop viewer: meshlight view FILE"
        )
    };
    if size > MAX_FILE {
        return Err(refuse());
    }
    let mut v = Vec::new();
    v.try_reserve_exact(usize::try_from(size).map_err(|_| refuse())?)
        .map_err(|_| refuse())?;
    Ok(v)
}

/// Reads files (dropped or picked together) a slice at a time into the
/// inbox, with their progress; a later read cancels it. One file is
/// opened as it is; of several, the first model among them is opened with
/// the others beside it.
fn read_files(files: Vec<web_sys::File>, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let names: Vec<String> = files.iter().map(web_sys::File::name).collect();
        // The first whose extension is a model's, not a file a model names.
        let model = match names
            .iter()
            .position(|n| meshlight_formats::Format::from_extension(n).is_some())
        {
            Some(k) => k,
            None if files.len() == 1 => 0,
            None => {
                inbox.borrow_mut().push(Arrival::Done(
                    names.join(", "),
                    Err("none of these files is a model (PLY, OBJ, STL, OFF, glTF)".into()),
                ));
                ctx.request_repaint();
                return;
            }
        };
        let size: u64 = files.iter().map(|f| f.size() as u64).sum();
        let progress = Arc::new(Progress::default());
        progress.stage("reading the file");
        progress.total.store(size, Relaxed);
        inbox
            .borrow_mut()
            .push(Arrival::Started(names[model].clone(), progress.clone()));
        ctx.request_repaint();
        let mut read: Vec<Vec<u8>> = Vec::with_capacity(files.len());
        let mut at = 0;
        for file in &files {
            match read_slices(file, &progress, &ctx, at).await {
                Ok(Some(bytes)) => {
                    at += bytes.len() as u64;
                    read.push(bytes);
                }
                Ok(None) => return,
                Err(e) => {
                    inbox.borrow_mut().push(Arrival::Done(file.name(), Err(e)));
                    ctx.request_repaint();
                    return;
                }
            }
        }
        let bytes = std::mem::take(&mut read[model]);
        let arrival = if files.len() == 1 {
            Arrival::Done(names[model].clone(), Ok(bytes))
        } else {
            let sides = names
                .iter()
                .zip(read)
                .enumerate()
                .filter(|(k, _)| *k != model)
                .map(|(_, (n, b))| (n.clone(), Arc::new(b)))
                .collect();
            Arrival::DoneWith(
                names[model].clone(),
                bytes,
                meshlight_viewer::SideSet(Arc::new(sides)),
            )
        };
        inbox.borrow_mut().push(arrival);
        ctx.request_repaint();
    });
}

/// One file's bytes, a slice at a time, its progress counted from `base`
/// (`None`: cancelled by a later read).
async fn read_slices(
    file: &web_sys::File,
    progress: &Progress,
    ctx: &egui::Context,
    base: u64,
) -> Result<Option<Vec<u8>>, String> {
    let size = file.size() as u64;
    let mut bytes = room_for(size)?;
    let mut at = 0;
    while at < size {
        if progress.cancelled.load(Relaxed) {
            return Ok(None);
        }
        let end = (at + SLICE).min(size);
        let blob = file
            .slice_with_f64_and_f64(at as f64, end as f64)
            .map_err(|e| js_error(&e))?;
        let buffer = wasm_bindgen_futures::JsFuture::from(blob.array_buffer())
            .await
            .map_err(|e| format!("could not read it: {}", js_error(&e)))?;
        append(&mut bytes, &js_sys::Uint8Array::new(&buffer));
        at = end;
        progress.done.store(base + at, Relaxed);
        ctx.request_repaint();
    }
    Ok(Some(bytes))
}

/// Appends a JavaScript byte array to `bytes`.
fn append(bytes: &mut Vec<u8>, chunk: &js_sys::Uint8Array) {
    let at = bytes.len();
    bytes.resize(at + chunk.length() as usize, 0);
    chunk.copy_to(&mut bytes[at..]);
}

/// Fetches `url` into the inbox as its body arrives, with its progress; a
/// network or CORS error becomes the error's text.
fn fetch_into(url: String, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let progress = Arc::new(Progress::default());
        progress.stage("fetching the file");
        inbox
            .borrow_mut()
            .push(Arrival::Started(url.clone(), progress.clone()));
        ctx.request_repaint();
        match fetch(&url, &progress, &ctx).await {
            Ok(None) => {}
            Ok(Some(bytes)) => {
                let sides = fetch_sides(&url, &bytes, &progress, &ctx).await;
                if !progress.cancelled.load(Relaxed) {
                    inbox.borrow_mut().push(match sides {
                        Some(s) => Arrival::DoneWith(url, bytes, s),
                        None => Arrival::Done(url, Ok(bytes)),
                    });
                }
            }
            Err(e) => inbox.borrow_mut().push(Arrival::Done(url, Err(e))),
        }
        ctx.request_repaint();
    });
}

/// The side files the model fetched from `url` names (an OBJ's MTL and
/// then the MTL's images, a glTF's `.bin` and images, a PLY's
/// TextureFile), fetched beside it; `None` when it names none. One that
/// cannot be fetched is left out: the reader then says it is missing.
async fn fetch_sides(
    url: &str,
    bytes: &[u8],
    progress: &Progress,
    ctx: &egui::Context,
) -> Option<meshlight_viewer::SideSet> {
    let mut todo: Vec<(String, String)> = meshlight_formats::side_names(bytes, Some(url))
        .into_iter()
        .map(|n| (n, url.to_owned()))
        .collect();
    if todo.is_empty() {
        return None;
    }
    todo.reverse();
    let mut got: Vec<(String, Arc<Vec<u8>>)> = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    // At most 64 files: a model names a handful.
    while let Some((name, base)) = todo.pop() {
        if seen.contains(&name) || seen.len() >= 64 || progress.cancelled.load(Relaxed) {
            continue;
        }
        seen.push(name.clone());
        let Some(at) = resolve(&name.replace('\\', "/"), &base) else {
            continue;
        };
        progress.stage("fetching the files it names");
        if let Ok(Some(b)) = fetch(&at, progress, ctx).await {
            if name.to_ascii_lowercase().ends_with(".mtl") {
                let images = meshlight_formats::side_names(&b, Some(&name));
                todo.extend(images.into_iter().rev().map(|n| (n, at.clone())));
            }
            got.push((name, Arc::new(b)));
        }
    }
    Some(meshlight_viewer::SideSet(Arc::new(got)))
}

/// `name` as a URL beside `base` (itself relative to the page, or not).
fn resolve(name: &str, base: &str) -> Option<String> {
    let page = web_sys::window()?.location().href().ok()?;
    let base = web_sys::Url::new_with_base(base, &page).ok()?;
    web_sys::Url::new_with_base(name, &base.href())
        .ok()
        .map(|u| u.href())
}

/// The body at `url`, read as it arrives (`None`: cancelled by a later read).
async fn fetch(
    url: &str,
    progress: &Progress,
    ctx: &egui::Context,
) -> Result<Option<Vec<u8>>, String> {
    use wasm_bindgen_futures::JsFuture;
    let why = |e: JsValue| js_error(&e);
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
    // The length when the server says it (not when it compresses the body).
    let length = response
        .headers()
        .get("content-length")
        .ok()
        .flatten()
        .and_then(|l| l.parse::<u64>().ok())
        .filter(|_| {
            response
                .headers()
                .get("content-encoding")
                .ok()
                .flatten()
                .is_none_or(|e| e == "identity")
        });
    let mut bytes = room_for(length.unwrap_or(0))?;
    progress.total.store(length.unwrap_or(0), Relaxed);
    let Some(body) = response.body() else {
        return Ok(Some(bytes));
    };
    let reader: web_sys::ReadableStreamDefaultReader = body.get_reader().unchecked_into();
    loop {
        if progress.cancelled.load(Relaxed) {
            let _ = reader.cancel();
            return Ok(None);
        }
        let chunk = JsFuture::from(reader.read())
            .await
            .map_err(|e| format!("the download broke off: {}", why(e)))?;
        let done = js_sys::Reflect::get(&chunk, &"done".into()).map_err(why)?;
        if done.as_bool() == Some(true) {
            return Ok(Some(bytes));
        }
        let value: js_sys::Uint8Array = js_sys::Reflect::get(&chunk, &"value".into())
            .map_err(why)?
            .unchecked_into();
        let total = bytes.len() as u64 + u64::from(value.length());
        if total > MAX_FILE {
            return Err(room_for(total).err().unwrap_or_default());
        }
        if bytes.try_reserve(value.length() as usize).is_err() {
            return Err(room_for(u64::MAX).err().unwrap_or_default());
        }
        append(&mut bytes, &value);
        progress.done.store(total, Relaxed);
        if length.is_none() {
            progress.total.store(total, Relaxed);
        }
        ctx.request_repaint();
    }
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
    // A model with its MTL, textures or `.bin` can be chosen together.
    input.set_multiple(true);
    input.set_accept(".ply,.obj,.stl,.off,.gltf,.glb,.mtl,.bin,.png,.jpg,.jpeg");
    let chosen = input.clone();
    let on_change = Closure::<dyn FnMut()>::new(move || {
        if let Some(list) = chosen.files() {
            let files: Vec<web_sys::File> =
                (0..list.length()).filter_map(|k| list.get(k)).collect();
            if !files.is_empty() {
                read_files(files, inbox.clone(), ctx.clone());
            }
        }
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

/// Logs to the console what each stage of the load just finished took in
/// steps between frames, one line a stage: `meshlight steps: {json}`
/// (`web/test/bench.mjs` reads them).
fn log_steps(viewer: &Viewer) {
    let Some(m) = &viewer.mesh else { return };
    for s in &m.loaded.steps {
        let line = format!(
            "meshlight steps: {{\"name\":{:?},\"stage\":{:?},\"steps\":{},\"longest_ms\":{:.1},\"total_ms\":{:.1}}}",
            m.loaded.name, s.stage, s.steps, s.longest_ms, s.total_ms
        );
        web_sys::console::log_1(&line.into());
    }
}
