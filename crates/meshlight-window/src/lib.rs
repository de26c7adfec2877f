//! `meshlight view`: a winit window drawing a [`meshlight_viewer::Viewer`]
//! through the GPU pipeline, with an egui side panel beside the 3-D view.
//!
//! This crate is plumbing only. The viewer's state and every transition
//! (keys, pointer, drops, panel actions, background jobs) live in
//! `meshlight-viewer`; here winit's events are turned into calls on it
//! (`lib.rs`), the GPU buffers follow it and frames are drawn (`gfx.rs`), and
//! egui shows and edits it (`meshlight_ui::panel`). See `panel::HELP` for the mouse and
//! keys.

mod gfx;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use meshlight_scene::{Scene, ShadingKind};
use meshlight_viewer::{Button, Effect, Key, Viewer};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::NamedKey;
use winit::window::WindowId;

use gfx::Gfx;

pub use meshlight_viewer::Source;

/// What `view` was asked to do.
pub struct ViewArgs {
    /// The window's title.
    pub title: String,
    /// The mesh to open (none: an empty window, waiting for a dropped file).
    pub source: Option<Source>,
    /// The scene to start from.
    pub scene: Scene,
    /// Save a screenshot after this many frames of the loaded mesh, then exit.
    pub screenshot_after: Option<(u32, PathBuf)>,
    /// Show the side panel at the start.
    pub panel: bool,
    /// Treat every PLY warning as an error.
    pub strict: bool,
    /// The scene file or a flag named the up axis (a splat scene keeps it;
    /// else its up is -y).
    pub up_given: bool,
}

/// What happened in the window, for `--timings`.
#[derive(Default)]
pub struct ViewReport {
    /// Frames drawn with a mesh.
    pub frames: u32,
    /// Their mean time, milliseconds (the first, which uploads the mesh, left out).
    pub mean_frame_ms: f64,
    /// The adapter, in words.
    pub adapter: String,
    /// Reading and building the last mesh, milliseconds.
    pub load_ms: f64,
    /// Preparing it, milliseconds.
    pub normals_ms: f64,
}

/// The window around a viewer: the GPU side, egui, and the frame counters.
struct App {
    viewer: Viewer,
    screenshot_after: Option<(u32, PathBuf)>,
    gfx: Option<Gfx>,
    egui: egui::Context,
    /// The clock of the viewer's double clicks.
    clock: Instant,
    frames: u32,
    frame_ms_total: f64,
    last_frame_ms: f64,
    fatal: Option<anyhow::Error>,
    /// A pick is waiting for its inspector to show.
    inspector_waiting: bool,
    /// The notice over the view and when it appeared.
    notice: Option<(String, Instant)>,
    /// For tests: where to write the noted controls' rectangles
    /// (`MESHLIGHT_LAYOUT_FILE`), and what was last written.
    layout_file: Option<(PathBuf, String)>,
}

/// How long a notice stays over the view.
const NOTICE: Duration = Duration::from_secs(3);

impl App {
    /// For tests: every labelled widget's rectangle in window pixels, as
    /// egui's own accessibility tree describes it (so a test finds any
    /// control by the words it shows, wherever the panel's rows put it): a
    /// line `role<TAB>label<TAB>x y width height`, written (atomically)
    /// when the layout changes.
    fn write_layout(&mut self, update: Option<&egui::accesskit::TreeUpdate>, ppp: f32) {
        let (Some((path, last)), Some(update)) = (&mut self.layout_file, update) else {
            return;
        };
        let text = layout_lines(update, ppp);
        if text != *last {
            let _ = meshlight_pipeline::write_encoded(text.as_bytes(), path);
            *last = text;
        }
    }

    fn redraw_later(&self) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }

    fn window_size(&self) -> (f32, f32) {
        match &self.gfx {
            Some(g) => g.size(),
            None => (
                self.viewer.scene.render.width as f32,
                self.viewer.scene.render.height as f32,
            ),
        }
    }

    /// Applies finished jobs (uploading a finished wireframe). Returns
    /// whether anything changed.
    fn poll_jobs(&mut self) -> bool {
        let polled = self.viewer.poll_jobs();
        if let (Some((generation, edges)), Some(g)) = (&polled.wire, &mut self.gfx) {
            g.view.upload_wire(&mut self.viewer, *generation, edges);
        }
        polled.changed
    }

    /// Carries out what the viewer handed back.
    fn apply(&mut self, event_loop: &ActiveEventLoop, effect: Effect) -> anyhow::Result<()> {
        match effect {
            Effect::None => return Ok(()),
            Effect::Redraw => {}
            Effect::Quit => event_loop.exit(),
            Effect::Screenshot(path) => {
                let g = self.gfx.as_mut().context("no window")?;
                g.screenshot(&mut self.viewer, &path, true)?;
            }
        }
        self.redraw_later();
        Ok(())
    }

    fn redraw(&mut self) -> anyhow::Result<()> {
        self.poll_jobs();
        self.draw()?;
        if let Some((after, path)) = &self.screenshot_after {
            if self.viewer.ready() && self.frames >= *after {
                let path = path.clone();
                let g = self.gfx.as_mut().context("no window")?;
                g.screenshot(&mut self.viewer, &path, false)?;
            } else {
                self.redraw_later();
            }
        }
        Ok(())
    }

    /// One frame: the panel first (it decides the 3-D view's rectangle and
    /// may change the scene), then the GPU buffers, then the drawing.
    fn draw(&mut self) -> anyhow::Result<()> {
        let t = Instant::now();
        let raw = {
            let g = self.gfx.as_mut().context("no window")?;
            g.egui_state.take_egui_input(&g.window)
        };
        let now = self.now_ms();
        if let Some(n) = self.viewer.notice.take() {
            self.notice = Some((n, Instant::now()));
        }
        let notice = self.notice.as_ref().map(|(n, _)| n.clone());
        let v = &mut self.viewer;
        // Shown once the double-click time has passed (see about_to_wait).
        let inspected = v
            .settings()
            .filter(|_| v.inspector_shown(now))
            .and_then(|s| v.inspection(&s));
        let mut act = meshlight_viewer::Actions::default();
        let ctx = self.egui.clone();
        let mut central = None;
        let mut out = {
            let g = self.gfx.as_ref().context("no window")?;
            let info = meshlight_ui::FrameInfo {
                adapter: &g.adapter,
                frame_ms: self.last_frame_ms,
                normals_stride: g.view.normals_stride(),
                notice: notice.as_deref(),
                inspection: inspected.as_ref().map(|i| &i.0),
            };
            ctx.run_ui(raw, |ui| {
                central = Some(meshlight_ui::show(ui, v, &info, &mut act));
            })
        };
        let ppp = out.pixels_per_point;
        self.write_layout(out.platform_output.accesskit_update.as_ref(), ppp);
        let (ww, wh) = self.window_size();
        let v = &mut self.viewer;
        if let Some(r) = central {
            let x0 = (r.min.x * ppp).round().clamp(0.0, ww - 1.0);
            let y0 = (r.min.y * ppp).round().clamp(0.0, wh - 1.0);
            let x1 = (r.max.x * ppp).round().clamp(x0 + 1.0, ww);
            let y1 = (r.max.y * ppp).round().clamp(y0 + 1.0, wh);
            v.set_viewport([x0, y0, x1 - x0, y1 - y0]);
        }
        let g = self.gfx.as_mut().context("no window")?;
        let why = v
            .mesh
            .as_ref()
            .and_then(|m| meshlight_ui::undrawable(&m.loaded.prepared));
        if let Some(why) = why {
            // Shown in the window over a clear view (a script ends with it
            // as its error, see about_to_wait).
            if v.message.is_none() {
                v.message = Some(why.to_owned());
            }
        } else if let Err(e) = g.view.sync(v) {
            v.message = Some(format!("{e:#}"));
            v.scene.render.shading = ShadingKind::Flat;
            g.view.sync(v)?;
        }
        let mut on_top = Vec::new();
        if let Some(s) = &v.settings()
            && v.show.gizmos
        {
            on_top.extend(v.gizmos(s).1);
        }
        // The inspector's vectors, as the panel showed them this frame.
        if let Some((_, segs)) = inspected {
            on_top.extend(segs);
        }
        if !g.draw(v, &on_top, &self.egui, &mut out)? {
            return Ok(());
        }
        let ms = t.elapsed().as_secs_f64() * 1000.0;
        self.last_frame_ms = ms;
        if v.mesh.is_some() {
            // The first frame of a mesh includes its upload: not a frame time.
            if self.frames > 0 {
                self.frame_ms_total += ms;
            }
            self.frames += 1;
        }
        let (tris, verts) = v.mesh.as_ref().map_or((0, 0), |m| {
            let t = &m.loaded.prepared.tri;
            (t.triangle_count(), t.positions.len())
        });
        g.window.set_title(&format!(
            "{} - {:.1} ms ({:.0} fps) - {} triangles, {} vertices",
            v.title,
            ms,
            1000.0 / ms.max(1e-3),
            tris,
            verts
        ));
        match v.act(&act) {
            Effect::Screenshot(path) => {
                if let Err(e) = g.screenshot(v, &path, true) {
                    v.message = Some(format!("screenshot: {e:#}"));
                }
                self.redraw_later();
            }
            Effect::None => {}
            _ => self.redraw_later(),
        }
        Ok(())
    }

    fn now_ms(&self) -> f64 {
        self.clock.elapsed().as_secs_f64() * 1000.0
    }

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
        let effect = match event {
            WindowEvent::CloseRequested => Effect::Quit,
            WindowEvent::Resized(size) => {
                if let Some(g) = &mut self.gfx {
                    g.resize(size);
                }
                Effect::None
            }
            WindowEvent::RedrawRequested => {
                self.redraw()?;
                if self
                    .screenshot_after
                    .as_ref()
                    .is_some_and(|(n, _)| self.frames >= *n && self.viewer.ready())
                {
                    event_loop.exit();
                }
                Effect::None
            }
            WindowEvent::DroppedFile(path) => self.viewer.dropped(path),
            WindowEvent::CursorMoved { position, .. } => self
                .viewer
                .cursor_moved(position.x as f32, position.y as f32),
            WindowEvent::MouseInput { state, button, .. } => {
                let button = match button {
                    MouseButton::Left => Button::Left,
                    MouseButton::Right => Button::Right,
                    MouseButton::Middle => Button::Middle,
                    _ => return Ok(()),
                };
                let now = self.now_ms();
                self.viewer
                    .button(button, state == ElementState::Pressed, now)
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.viewer.wheel(steps)
            }
            // A held key does not repeat its action (a screenshot, a toggle).
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed && !event.repeat =>
            {
                let key = match &event.logical_key {
                    winit::keyboard::Key::Named(NamedKey::Escape) => Key::Escape,
                    winit::keyboard::Key::Named(NamedKey::F12) => Key::F12,
                    winit::keyboard::Key::Character(c) => Key::Char(c.to_string()),
                    _ => return Ok(()),
                };
                self.viewer.key(&key)
            }
            _ => Effect::None,
        };
        self.apply(event_loop, effect)
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        let size = (
            self.viewer.scene.render.width,
            self.viewer.scene.render.height,
        );
        match Gfx::new(event_loop, &self.viewer.title, size, &self.egui) {
            Ok(g) => {
                self.viewer
                    .set_viewport([0.0, 0.0, g.config.width as f32, g.config.height as f32]);
                self.gfx = Some(g);
            }
            Err(e) => {
                self.fatal = Some(e);
                event_loop.exit();
                return;
            }
        }
        self.redraw_later();
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if let Err(e) = self.handle(event_loop, event) {
            if self.screenshot_after.is_some() {
                // A test or a script: fail, do not wait for a person.
                self.fatal = Some(e);
                event_loop.exit();
            } else {
                self.viewer.message = Some(format!("{e:#}"));
                self.redraw_later();
            }
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.poll_jobs() {
            self.redraw_later();
        }
        let jobs = &self.viewer.jobs;
        if self.screenshot_after.is_some() && self.viewer.message.is_some() && !jobs.pending() {
            // A script: an error (a load that failed) ends it.
            event_loop.exit();
            return;
        }
        // A notice goes after a few seconds.
        let notice_left = self
            .notice
            .as_ref()
            .map(|(_, t)| NOTICE.saturating_sub(t.elapsed()));
        if notice_left == Some(Duration::ZERO) {
            self.notice = None;
            self.redraw_later();
        }
        // A pick waits out the double-click time before its inspector shows:
        // wake then, and draw it.
        let due = self.viewer.inspector_due_in(self.now_ms());
        if due.is_some() {
            self.inspector_waiting = true;
        } else if std::mem::take(&mut self.inspector_waiting) {
            self.redraw_later();
        }
        let jobs = &self.viewer.jobs;
        if jobs.pending() {
            // Keep the progress bar and spinners moving, and look for results.
            event_loop.set_control_flow(ControlFlow::WaitUntil(
                Instant::now() + Duration::from_millis(50),
            ));
            if jobs.loading.is_some() {
                self.redraw_later();
            }
        } else if due.is_some() || notice_left.is_some_and(|d| !d.is_zero()) {
            let wait = [
                due.map(|ms| Duration::from_secs_f64(ms.max(1.0) / 1000.0)),
                notice_left.filter(|d| !d.is_zero()),
            ]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(NOTICE);
            event_loop.set_control_flow(ControlFlow::WaitUntil(Instant::now() + wait));
        } else {
            event_loop.set_control_flow(ControlFlow::Wait);
        }
        // The inspector's shadow maps are being built, or the splats sorted
        // for a new view: draw again soon, to show them when they are there.
        if self.viewer.shadows_pending() || self.gfx.as_ref().is_some_and(|g| g.view.sorting()) {
            event_loop.set_control_flow(ControlFlow::WaitUntil(
                Instant::now() + Duration::from_millis(30),
            ));
            self.redraw_later();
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
    let mut viewer = Viewer::new(&args.scene, args.title, args.strict, args.panel);
    viewer.viewport = [0.0, 0.0, 1.0, 1.0];
    viewer.up_given = args.up_given;
    if let Some(src) = args.source {
        viewer.open(src);
    }
    let mut app = App {
        viewer,
        screenshot_after: args.screenshot_after,
        gfx: None,
        egui: {
            let ctx = egui::Context::default();
            // No animations: frames are deterministic (and tests repeatable).
            ctx.all_styles_mut(|s| s.animation_time = 0.0);
            if std::env::var_os("MESHLIGHT_LAYOUT_FILE").is_some() {
                // The layout a test reads comes from the accessibility tree.
                ctx.enable_accesskit();
            }
            ctx
        },
        clock: Instant::now(),
        inspector_waiting: false,
        notice: None,
        frames: 0,
        frame_ms_total: 0.0,
        last_frame_ms: 0.0,
        fatal: None,
        layout_file: std::env::var_os("MESHLIGHT_LAYOUT_FILE")
            .map(|p| (PathBuf::from(p), String::new())),
    };
    event_loop.run_app(&mut app)?;
    if let Some(e) = app.fatal {
        return Err(e);
    }
    if let Some(m) = app.viewer.message {
        // The window closed on an error (a load that failed): the command
        // fails, closed by a person or by a --screenshot-after script.
        return Err(anyhow!(m));
    }
    let (load_ms, normals_ms) = app.viewer.loaded_ms;
    Ok(ViewReport {
        frames: app.frames,
        mean_frame_ms: app.frame_ms_total / f64::from(app.frames.saturating_sub(1).max(1)),
        adapter: app
            .gfx
            .as_ref()
            .map_or_else(String::new, |g| g.adapter.clone()),
        load_ms,
        normals_ms,
    })
}

/// The lines of [`App::write_layout`]: each node of the tree with bounds and
/// a name: its label, a text's words, or the name of the node it is
/// labelled by (a slider is named by its text). Sorted, so that an unchanged
/// layout writes nothing.
fn layout_lines(update: &egui::accesskit::TreeUpdate, ppp: f32) -> String {
    use egui::accesskit::{Node, Role};
    fn own(n: &Node) -> Option<&str> {
        n.label().or(if n.role() == Role::Label {
            n.value()
        } else {
            None
        })
    }
    let names: std::collections::HashMap<_, _> = update
        .nodes
        .iter()
        .filter_map(|(id, n)| own(n).map(|l| (*id, l)))
        .collect();
    let mut lines: Vec<String> = update
        .nodes
        .iter()
        .filter_map(|(_, n)| {
            let name =
                own(n).or_else(|| n.labelled_by().iter().find_map(|t| names.get(t).copied()))?;
            let r = n.bounds()?;
            let name = name.replace(['\t', '\n'], " ");
            let (x, y) = (r.x0 as f32 * ppp, r.y0 as f32 * ppp);
            let (w, h) = (r.width() as f32 * ppp, r.height() as f32 * ppp);
            Some(format!("{:?}\t{name}\t{x} {y} {w} {h}\n", n.role()))
        })
        .collect();
    lines.sort();
    lines.concat()
}
