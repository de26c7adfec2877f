//! Input: keys, the pointer, dropped files and the panel's actions, as
//! transitions of the [`Viewer`], each handing back the [`Effect`] the front
//! end must carry out.

use std::path::{Path, PathBuf};

use glam::Vec3;
use meshlight_scene::{
    LightSection, LightType, ProjectionKind, ShadingKind, SpaceKind, SpecularKind,
};
use meshlight_shading::Projection;

use crate::jobs::Source;
use crate::state::{DOUBLE_CLICK_MS, Handle, MAX_LIGHTS, Picked, Viewer, error_chain};
use crate::{
    OrbitMode, drag_in_view_plane, handle_reach, light_handle, light_handle_at, project_to_pixel,
    spot_aim_handle,
};

/// A mouse button.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Button {
    /// Orbits, drags light handles, clicks to inspect.
    Left,
    /// Pans.
    Right,
    /// Pans.
    Middle,
}

/// A key, as the viewer's shortcuts need it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Key {
    /// Quits.
    Escape,
    /// Saves a screenshot.
    F12,
    /// A character key.
    Char(String),
}

/// What the front end must do after an input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Effect {
    /// Nothing changed.
    None,
    /// The view changed: draw again.
    Redraw,
    /// Save a numbered screenshot (and its scene) at this path, then draw again.
    Screenshot(PathBuf),
    /// Close the viewer.
    Quit,
}

/// The pointer: where it is, which buttons are down, how far it moved while
/// one was, and the last click (for double clicks).
#[derive(Clone, Copy, Debug, Default)]
pub struct Pointer {
    /// The cursor in the window's pixels.
    pub cursor: (f32, f32),
    /// Left, right and middle.
    pub buttons: [bool; 3],
    /// Pixels moved (|dx| + |dy|) since a button went down.
    pub moved: f32,
    /// When (milliseconds on the front end's clock) and where the last click was.
    pub last_click: Option<(f64, (f32, f32))>,
    /// The inspector's point before the last click, which a double click
    /// (centring the view) puts back.
    pub picked_before: Option<Picked>,
}

/// What the panel (or any front end's controls) asked for this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[allow(clippy::struct_excessive_bools)]
pub struct Actions {
    /// Save the scene at [`Viewer::scene_path`].
    pub save_scene: bool,
    /// Load the scene at [`Viewer::scene_path`].
    pub load_scene: bool,
    /// Open the mesh at [`Viewer::mesh_path`].
    pub open_mesh: bool,
    /// Add a spot light.
    pub add_spot: bool,
    /// Save a numbered screenshot.
    pub screenshot: bool,
    /// Hide the error message.
    pub dismiss_error: bool,
    /// Clear the inspector.
    pub clear_inspector: bool,
}

impl Viewer {
    /// Carries out what the panel asked for.
    pub fn act(&mut self, act: &Actions) -> Effect {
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
                Err(e) => format!("could not save {}: {}", path.display(), error_chain(&e)),
            };
        }
        if act.load_scene {
            let path = PathBuf::from(&self.scene_path);
            self.load_scene(&path);
        }
        if act.open_mesh {
            let path = PathBuf::from(&self.mesh_path);
            self.jobs.load(Source::File(path), &self.scene, self.strict);
        }
        if act.screenshot {
            return Effect::Screenshot(self.next_screenshot());
        }
        if *act == Actions::default() {
            Effect::None
        } else {
            Effect::Redraw
        }
    }

    /// A warm spot light in the upper left of the view, aimed at the orbit's
    /// target (world space).
    pub fn add_spot(&mut self) {
        let lights = self.scene.lights.get_or_insert_with(Vec::new);
        if lights.len() >= MAX_LIGHTS {
            self.status = format!("at most {MAX_LIGHTS} lights");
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

    /// The path of the next numbered screenshot in the working directory:
    /// the first number from the session's count on whose PNG and scene
    /// file both do not exist yet, so an earlier session's pair is never
    /// overwritten.
    #[must_use]
    pub fn next_screenshot(&self) -> PathBuf {
        self.next_screenshot_in(Path::new(""))
    }

    /// [`Viewer::next_screenshot`] in another directory.
    #[must_use]
    pub fn next_screenshot_in(&self, dir: &Path) -> PathBuf {
        (self.shots..)
            .map(|k| dir.join(format!("meshlight-screenshot-{k:03}.png")))
            .find(|p| !p.exists() && !p.with_extension("toml").exists())
            .unwrap_or_else(|| dir.join("meshlight-screenshot.png"))
    }

    /// Records a saved screenshot, and says where it went (the status line
    /// and a notice over the view).
    pub fn saved_screenshot(&mut self, path: &Path) {
        self.shots += 1;
        self.status = format!("saved {}", path.display());
        let scene = path.with_extension("toml");
        self.notice = Some(if scene.exists() {
            format!("saved {} and {}", path.display(), scene.display())
        } else {
            format!("saved {}", path.display())
        });
    }

    /// Turns the home orbit to these angles (the standard views).
    pub fn reset_to(&mut self, azimuth: f32, elevation: f32) {
        let mut o = self.home;
        o.set_angles(azimuth, elevation);
        o.mode = self.orbit.mode;
        self.orbit = o;
    }

    /// A key press (not a repeat).
    pub fn key(&mut self, key: &Key) -> Effect {
        match key {
            Key::Escape => return Effect::Quit,
            Key::F12 => return Effect::Screenshot(self.next_screenshot()),
            // A splat scene is flown through: W A S D, Q E (its lights,
            // wireframe and normals do not apply).
            Key::Char(c) if self.splats().is_some() && fly_step(c).is_some() => {
                let [x, y, z] = fly_step(c).unwrap_or_default();
                self.orbit.fly(x, y, z);
            }
            Key::Char(c) => match c.as_str() {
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
                "w" | "W" => self.show.wire = !self.show.wire,
                "n" | "N" => self.show.normals = !self.show.normals,
                "g" | "G" => self.show.gizmos = !self.show.gizmos,
                "a" | "A" => self.add_spot(),
                "s" | "S" => return Effect::Screenshot(self.next_screenshot()),
                "h" | "H" => self.show.help = !self.show.help,
                "l" | "L" => self.show.panel = !self.show.panel,
                "u" | "U" => self.cycle_up(),
                _ => return Effect::None,
            },
        }
        Effect::Redraw
    }

    /// The light handle within a few pixels of the cursor, if any.
    #[must_use]
    pub fn handle_under_cursor(&self) -> Option<(usize, Handle)> {
        if !self.show.gizmos {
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
    pub fn drag_light(&mut self, i: usize, handle: Handle) {
        let Some(s) = self.settings() else { return };
        let Some((_, center, radius)) = self.frame() else {
            return;
        };
        let Some(l) = s.lights.get(i) else { return };
        let aspect = s.width as f32 / s.height.max(1) as f32;
        let anchor = match handle {
            Handle::Position => light_handle_at(
                l,
                center,
                radius,
                handle_reach(l, center, radius, &s.camera, aspect),
            ),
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

    /// A file dropped on the view: a `.toml` scene is loaded, anything else
    /// opened as a mesh.
    pub fn dropped(&mut self, path: PathBuf) -> Effect {
        let toml = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
        if toml {
            self.load_scene(&path);
        } else {
            self.mesh_path = path.display().to_string();
            self.jobs.load(Source::File(path), &self.scene, self.strict);
        }
        Effect::Redraw
    }

    /// The cursor moved to `(x, y)` (window pixels): drags a light, orbits
    /// or pans while a button is down.
    pub fn cursor_moved(&mut self, x: f32, y: f32) -> Effect {
        let p = (x, y);
        let (dx, dy) = (p.0 - self.pointer.cursor.0, p.1 - self.pointer.cursor.1);
        self.pointer.cursor = p;
        let buttons = self.pointer.buttons;
        if buttons.iter().any(|&b| b) {
            self.pointer.moved += dx.abs() + dy.abs();
        }
        if let Some((i, h)) = self.dragging {
            self.drag_light(i, h);
        } else if buttons[0] {
            self.orbit.drag(dx, dy);
        } else if buttons[1] || buttons[2] {
            let h = self.viewport[3];
            self.orbit.pan(dx, dy, self.projection(), h);
        } else {
            return Effect::None;
        }
        Effect::Redraw
    }

    /// A button went down or up, at `now_ms` on the front end's clock. A
    /// press outside the 3-D view is not the view's.
    pub fn button(&mut self, button: Button, pressed: bool, now_ms: f64) -> Effect {
        let i = match button {
            Button::Left => 0,
            Button::Right => 1,
            Button::Middle => 2,
        };
        if pressed && !self.in_view() {
            return Effect::None;
        }
        let was = self.pointer.buttons[i];
        self.pointer.buttons[i] = pressed;
        if pressed {
            self.pointer.moved = 0.0;
            if i == 0 {
                self.dragging = self.handle_under_cursor();
            }
        } else if i == 0 && was {
            let dragged_light = self.dragging.take().is_some();
            if !dragged_light && self.pointer.moved < 4.0 {
                self.click(now_ms);
            }
        }
        Effect::Redraw
    }

    /// The wheel turned by `steps` notches (positive: away from the user),
    /// zooming towards the point under the cursor.
    pub fn wheel(&mut self, steps: f32) -> Effect {
        if !self.in_view() {
            return Effect::None;
        }
        let factor = 0.85f32.powf(steps);
        let point = self
            .hit_at(self.view_cursor())
            .map_or(self.orbit.target, |h| h.point);
        if let Projection::Orthographic { height } =
            self.orbit.zoom_towards(factor, point, self.projection())
        {
            self.ortho_height = height;
        }
        Effect::Redraw
    }

    /// A left click without a drag: inspect the point (the background clears
    /// the inspector); a second click soon after centres the view on it.
    pub fn click(&mut self, now_ms: f64) {
        let cursor = self.pointer.cursor;
        let double = self.pointer.last_click.is_some_and(|(t, p)| {
            now_ms - t < DOUBLE_CLICK_MS && (p.0 - cursor.0).abs() + (p.1 - cursor.1).abs() < 6.0
        });
        self.pointer.last_click = Some((now_ms, cursor));
        // The inspector looks at the centre of the pixel under the cursor:
        // the value it computes is that pixel's.
        let (cx, cy) = self.view_cursor();
        let pixel = (cx.floor() + 0.5, cy.floor() + 0.5);
        let hit = self.hit_at(pixel);
        if double {
            if let Some(h) = hit {
                self.orbit.center_on(h.point);
            }
            // A double click centres; it does not inspect.
            self.picked = self.pointer.picked_before;
        } else {
            self.pointer.picked_before = self.picked;
            self.picked = hit.map(|h| Picked {
                triangle: h.triangle,
                bary: h.bary,
                pixel,
            });
            self.picked_at_ms = now_ms;
        }
    }

    /// Whether a front end shows the inspector at `now_ms`: a point is
    /// picked, and longer ago than a double click takes, so that the
    /// second click of a double click never lands on an inspector opened
    /// by the first.
    #[must_use]
    pub fn inspector_shown(&self, now_ms: f64) -> bool {
        self.picked.is_some() && now_ms - self.picked_at_ms >= DOUBLE_CLICK_MS
    }

    /// How many milliseconds from `now_ms` until the inspector shows, while
    /// a pick waits for the double-click time to pass.
    #[must_use]
    pub fn inspector_due_in(&self, now_ms: f64) -> Option<f64> {
        (self.picked.is_some() && !self.inspector_shown(now_ms))
            .then_some(self.picked_at_ms + DOUBLE_CLICK_MS - now_ms)
    }
}

/// The fly step (right, up, forward) of a key in a splat scene.
fn fly_step(c: &str) -> Option<[f32; 3]> {
    match c {
        "w" | "W" => Some([0.0, 0.0, 1.0]),
        "s" | "S" => Some([0.0, 0.0, -1.0]),
        "a" | "A" => Some([-1.0, 0.0, 0.0]),
        "d" | "D" => Some([1.0, 0.0, 0.0]),
        "q" | "Q" => Some([0.0, -1.0, 0.0]),
        "e" | "E" => Some([0.0, 1.0, 0.0]),
        _ => None,
    }
}
