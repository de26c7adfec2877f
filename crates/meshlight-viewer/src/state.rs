//! The viewer's state and its transitions, without a window, GPU or widget
//! toolkit: the scene being edited, the mesh on show and its background
//! jobs, the camera (orbit, projection, the 3-D view's rectangle), the
//! pointer and what it is doing (orbiting, panning, dragging a light), the
//! inspector's picked point, the overlays' toggles and the messages shown.
//!
//! A front end (the winit + egui window today, a browser later) turns its
//! events into calls here ([`Viewer::key`], [`Viewer::cursor_moved`],
//! [`Viewer::button`], [`Viewer::wheel`], [`Viewer::dropped`],
//! [`Viewer::act`], in `input.rs`), draws what [`Viewer::settings`]
//! describes, and carries out the [`Effect`](crate::Effect)s it is handed
//! back (a screenshot, quitting), which need its GPU or event loop.

use std::path::Path;

use glam::{Mat4, Vec3};
use meshlight_raster::{RenderSettings, ShadowMap};
use meshlight_scene::{ProjectionKind, Rgb, Scene, ShadingKind};
use meshlight_shading::{Camera, Projection};

use crate::input::Pointer;
use crate::jobs::{Done, Jobs, Loaded, Source};
use crate::{Hit, Orbit, pick, pixel_ray};

/// The most lights a scene may have in the viewer (the GPU pipeline's limit).
pub const MAX_LIGHTS: usize = 16;

/// A click and the next one closer in time than this are a double click.
pub const DOUBLE_CLICK_MS: f64 = 400.0;

/// The mesh on show, and the generation its buffers belong to (each new mesh
/// or new normals is a new generation, so results of older jobs are dropped).
pub struct Current {
    /// The mesh as loaded and prepared.
    pub loaded: Loaded,
    /// Its generation.
    pub generation: u64,
    /// The ground plane its triangles end with: the up axis and the colour
    /// baked into its vertices it was made for (`None`: no ground; a
    /// colour only for a mesh with vertex colours, where the ground's
    /// vertices carry `ground_color`, or else the material's diffuse one).
    pub ground: Option<([f32; 3], Option<Rgb>)>,
}

/// What a frame's shadow maps depend on.
#[derive(Debug, Clone, PartialEq)]
struct ShadowKey {
    generation: u64,
    lights: Vec<meshlight_shading::Light>,
    shadows: meshlight_raster::Shadows,
    model: Mat4,
}

impl ShadowKey {
    /// Every light's map for these settings, of these triangles.
    fn build(&self, tri: &meshlight_mesh::TriMesh) -> Maps {
        std::sync::Arc::new(meshlight_raster::build_maps(
            &tri.positions,
            &tri.indices,
            self.model,
            &self.lights,
            &self.shadows,
        ))
    }
}

/// Every light's CPU shadow map for one frame (`None`: a light without).
type Maps = std::sync::Arc<Vec<Option<ShadowMap>>>;

/// The inspector's CPU shadow maps: the last ones built, and the build in
/// flight on its own thread (a big mesh's maps take a few hundred
/// milliseconds, and with lights that move with the camera every frame of
/// an orbit needs new ones: the window keeps drawing meanwhile).
#[derive(Default)]
struct ShadowWork {
    /// The last maps built, and what for.
    done: Option<(ShadowKey, Maps)>,
    /// The build in flight: what for, and where its maps arrive.
    running: Option<(ShadowKey, std::sync::mpsc::Receiver<Maps>)>,
}

impl ShadowWork {
    /// Takes the maps of a finished build.
    fn collect(&mut self) {
        if let Some((key, rx)) = &self.running {
            match rx.try_recv() {
                Ok(maps) => {
                    self.done = Some((key.clone(), maps));
                    self.running = None;
                }
                Err(std::sync::mpsc::TryRecvError::Disconnected) => self.running = None,
                Err(std::sync::mpsc::TryRecvError::Empty) => {}
            }
        }
    }

    /// The maps built for `key`, if they are the last ones.
    fn ready(&self, key: &ShadowKey) -> Option<Maps> {
        self.done
            .as_ref()
            .filter(|(k, _)| k == key)
            .map(|(_, maps)| maps.clone())
    }
}

type ShadowCache = std::sync::Mutex<ShadowWork>;

/// A light handle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handle {
    /// A point or spot light's position, or where a directional light comes from.
    Position,
    /// A spot light's aim.
    Aim,
}

/// A surface point picked for the inspector: a triangle and barycentrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Picked {
    /// The triangle.
    pub triangle: usize,
    /// Barycentric coordinates in it.
    pub bary: Vec3,
    /// The clicked pixel's centre in the 3-D view.
    pub pixel: (f32, f32),
}

/// What is shown besides the shaded mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Show {
    /// The wireframe.
    pub wire: bool,
    /// The normals.
    pub normals: bool,
    /// The light gizmos and their handles.
    pub gizmos: bool,
    /// The side panel.
    pub panel: bool,
    /// The help window.
    pub help: bool,
}

/// What finished background jobs changed.
#[derive(Default)]
pub struct Polled {
    /// Whether anything changed (draw again).
    pub changed: bool,
    /// A wireframe edge list for the mesh of this generation, to upload.
    pub wire: Option<(u64, Vec<u32>)>,
}

/// The viewer's whole state.
pub struct Viewer {
    /// The scene being edited (its lights always listed in full).
    pub scene: Scene,
    /// The mesh on show.
    pub mesh: Option<Current>,
    generations: u64,
    /// Background work: loading, normals, wireframe edges.
    pub jobs: Jobs,
    /// The camera's orbit.
    pub orbit: Orbit,
    /// The orbit that R returns to.
    pub home: Orbit,
    /// Perspective or orthographic.
    pub projection_kind: ProjectionKind,
    /// The orthographic view's height, world units.
    pub ortho_height: f32,
    /// The 3-D view's rectangle in the window, pixels: x, y, width, height.
    pub viewport: [f32; 4],
    /// The pointer.
    pub pointer: Pointer,
    /// The light handle being dragged.
    pub dragging: Option<(usize, Handle)>,
    /// The inspector's point.
    pub picked: Option<Picked>,
    /// When it was picked, on the front end's clock (milliseconds; see
    /// [`Viewer::inspector_shown`]).
    pub picked_at_ms: f64,
    /// The overlays and windows shown.
    pub show: Show,
    /// An error to show until dismissed.
    pub message: Option<String>,
    /// The last thing done, in words (saved a file, added a light).
    pub status: String,
    /// A short notice for the front end to show over the view for a few
    /// seconds (a saved screenshot's path), taken by it when shown.
    pub notice: Option<String>,
    /// Where the panel saves and loads scenes.
    pub scene_path: String,
    /// The mesh path the panel opens.
    pub mesh_path: String,
    /// Treat every PLY warning as an error when loading.
    pub strict: bool,
    /// The window's title: `meshlight - NAME`.
    pub title: String,
    /// Screenshots saved so far (numbers the next one).
    pub shots: u32,
    /// The last mesh shown: reading it and preparing it, milliseconds.
    pub loaded_ms: (f64, f64),
    /// The inspector's shadow maps (see [`Viewer::shadow_maps`]).
    shadow_cache: ShadowCache,
    /// The scene file or a flag named the up axis: a splat scene keeps it
    /// (else its up is -y, COLMAP's frame).
    pub up_given: bool,
}

impl Viewer {
    /// A viewer of `scene` with no mesh yet, its 3-D view the scene's size.
    #[must_use]
    pub fn new(scene: &Scene, title: String, strict: bool, panel: bool) -> Viewer {
        let mut scene = scene.clone();
        scene.lights = Some(scene.light_sections());
        let (w, h) = (scene.render.width as f32, scene.render.height as f32);
        Viewer {
            projection_kind: scene.camera.projection,
            scene,
            mesh: None,
            generations: 0,
            jobs: Jobs::new(),
            orbit: Orbit::from_angles(Vec3::ZERO, 3.0, 30.0, 20.0),
            home: Orbit::from_angles(Vec3::ZERO, 3.0, 30.0, 20.0),
            ortho_height: 2.0,
            viewport: [0.0, 0.0, w, h],
            pointer: Pointer::default(),
            dragging: None,
            picked: None,
            picked_at_ms: f64::NEG_INFINITY,
            show: Show {
                wire: false,
                normals: false,
                gizmos: true,
                panel,
                help: false,
            },
            message: None,
            status: String::new(),
            notice: None,
            scene_path: "meshlight-scene.toml".into(),
            mesh_path: String::new(),
            strict,
            title,
            shots: 0,
            loaded_ms: (0.0, 0.0),
            shadow_cache: ShadowCache::default(),
            up_given: false,
        }
    }

    /// Starts loading a mesh in the background.
    pub fn open(&mut self, source: Source) {
        if let Source::File(p) = &source {
            self.mesh_path = p.display().to_string();
        }
        self.jobs.load(source, &self.scene, self.strict);
    }

    /// Shows a mesh that is already loaded (as a finished load job would).
    pub fn show_loaded(&mut self, loaded: Loaded) {
        self.title = format!("meshlight - {}", loaded.name);
        self.loaded_ms = (loaded.load_ms, loaded.normals_ms);
        if loaded.splats.is_some() && !self.up_given {
            // Captures come in COLMAP's camera frame, y down.
            self.scene.camera.up = [0.0, -1.0, 0.0];
        }
        self.generations += 1;
        self.mesh = Some(Current {
            loaded,
            generation: self.generations,
            ground: None,
        });
        self.sync_ground();
        self.picked = None;
        self.orbit_from_scene();
        self.message = None;
    }

    /// The splat scene on show, if the file is one (drawn in place of the
    /// mesh: the lights, shadows and ground do not apply).
    #[must_use]
    pub fn splats(&self) -> Option<&std::sync::Arc<meshlight_splat::Gaussians>> {
        self.mesh.as_ref()?.loaded.splats.as_ref()
    }

    /// Whether the view shows a mesh and no job is in flight.
    #[must_use]
    pub fn ready(&self) -> bool {
        self.mesh.is_some() && !self.jobs.pending()
    }

    /// Whether the scene asks for flat shading.
    #[must_use]
    pub fn flat(&self) -> bool {
        self.scene.render.shading == ShadingKind::Flat
    }

    /// The projection now.
    #[must_use]
    pub fn projection(&self) -> Projection {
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
    #[must_use]
    pub fn frame(&self) -> Option<(Mat4, Vec3, f32)> {
        self.mesh
            .as_ref()
            .map(|m| meshlight_pipeline::world_frame(&m.loaded.prepared, &self.scene))
    }

    /// The camera now.
    #[must_use]
    pub fn camera(&self) -> Camera {
        let (_, center, radius) = self.frame().unwrap_or((Mat4::IDENTITY, Vec3::ZERO, 1.0));
        self.orbit.camera(self.projection(), center, radius)
    }

    /// The scene as it is now: the 3-D view's size, the camera, mode and lights.
    #[must_use]
    pub fn scene_now(&self) -> Scene {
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
        // A turntable keeps the world's up (its camera is built from it, see
        // `Orbit::camera`, as render builds one from the scene's eye and up),
        // so loading the scene again orbits the same axis; a trackball may
        // roll, so it keeps the camera's own up.
        s.camera.up = match self.orbit.mode {
            crate::OrbitMode::Turntable => self.orbit.world_up.to_array(),
            crate::OrbitMode::Trackball => self.orbit.up().to_array(),
        };
        s.camera.distance = None;
        s.camera.target = Some(self.orbit.target.to_array());
        s.lights = Some(s.light_sections());
        s
    }

    /// What to draw: the rasterizer's settings for the 3-D view, or `None`
    /// without a mesh.
    #[must_use]
    pub fn settings(&self) -> Option<RenderSettings> {
        let m = self.mesh.as_ref()?;
        let mut s =
            meshlight_pipeline::settings_for(&m.loaded.prepared, &self.scene, self.camera());
        s.width = (self.viewport[2] as u32).max(1);
        s.height = (self.viewport[3] as u32).max(1);
        s.samples = 1;
        // A closed surface facing outwards, seen from outside its bounding
        // sphere: no back face can show, so skip them (half the triangles).
        // Not when triangles were turned to follow the file's normals: their
        // winding no longer says which side faces out.
        let (_, center, radius) = self.frame()?;
        if m.loaded.closure.back_faces_hidden()
            && m.loaded.prepared.report.turned_triangles == 0
            && m.loaded.prepared.ground_from.is_none()
            && (s.camera.eye - center).length() > radius * 1.001
        {
            s.cull = true;
        }
        Some(s)
    }

    /// The cursor in the 3-D view's pixels.
    #[must_use]
    pub fn view_cursor(&self) -> (f32, f32) {
        (
            self.pointer.cursor.0 - self.viewport[0],
            self.pointer.cursor.1 - self.viewport[1],
        )
    }

    /// Whether the cursor is over the 3-D view.
    #[must_use]
    pub fn in_view(&self) -> bool {
        let (x, y) = self.view_cursor();
        x >= 0.0 && y >= 0.0 && x < self.viewport[2] && y < self.viewport[3]
    }

    /// The triangle at a point of the 3-D view (pixels), if the mesh is there.
    #[must_use]
    pub fn hit_at(&self, (x, y): (f32, f32)) -> Option<Hit> {
        let m = self.mesh.as_ref()?;
        if m.loaded.prepared.primitive == meshlight_pipeline::Primitive::Points {
            let s = self.settings()?;
            let radius = match meshlight_pipeline::point_size(&m.loaded.prepared, &self.scene, &s) {
                meshlight_raster::PointSize::Pixels(d) => d / 2.0,
                // The pick allows a pixel and a half either way.
                meshlight_raster::PointSize::World(_) => 1.5,
            };
            let (model, _, _) = self.frame()?;
            return crate::pick_point(
                &s.camera,
                &m.loaded.prepared.tri.positions,
                model,
                (x, y),
                self.viewport[2],
                self.viewport[3],
                radius,
            );
        }
        let ray = pixel_ray(&self.camera(), x, y, self.viewport[2], self.viewport[3]);
        let (model, _, _) = self.frame()?;
        pick(
            &ray,
            &m.loaded.prepared.tri.positions,
            &m.loaded.prepared.tri.indices,
            model,
        )
    }

    /// The up axes `U` steps through, in order.
    pub const UP_AXES: [(&'static str, [f32; 3]); 6] = [
        ("+y", [0.0, 1.0, 0.0]),
        ("+z", [0.0, 0.0, 1.0]),
        ("+x", [1.0, 0.0, 0.0]),
        ("-y", [0.0, -1.0, 0.0]),
        ("-z", [0.0, 0.0, -1.0]),
        ("-x", [-1.0, 0.0, 0.0]),
    ];

    /// The name of the scene's up axis (`+z`, ...), or `None` for another vector.
    #[must_use]
    pub fn up_name(&self) -> Option<&'static str> {
        Viewer::UP_AXES
            .iter()
            .find(|(_, v)| *v == self.scene.camera.up)
            .map(|(n, _)| *n)
    }

    /// Makes `up` the world's up axis: the scene keeps it (a saved scene
    /// says so), and the view and the home view keep their turntable angles
    /// around the new axis, so the model turns upright.
    pub fn set_up(&mut self, up: [f32; 3]) {
        self.scene.camera.up = up;
        let u = Vec3::from_array(up);
        self.orbit = self.orbit.with_up(u);
        self.home = self.home.with_up(u);
        self.status = match self.up_name() {
            Some(n) => format!("up: {n}"),
            None => format!("up: {up:?}"),
        };
    }

    /// The next up axis after the scene's (`U`): +y, +z, +x, -y, -z, -x.
    pub fn cycle_up(&mut self) {
        let k = Viewer::UP_AXES
            .iter()
            .position(|(_, v)| *v == self.scene.camera.up)
            .map_or(0, |k| (k + 1) % Viewer::UP_AXES.len());
        self.set_up(Viewer::UP_AXES[k].1);
    }

    /// Sets the 3-D view's rectangle (x, y, width, height in window pixels).
    /// While the view is still the one a load or a scene framed (the orbit
    /// untouched), a new size frames the mesh again for it, so the view
    /// that the side panel leaves shows what `render` shows at that size.
    pub fn set_viewport(&mut self, rect: [f32; 4]) {
        let resized = rect[2] != self.viewport[2] || rect[3] != self.viewport[3];
        self.viewport = rect;
        if resized && self.mesh.is_some() && self.orbit == self.home {
            let (projection, height) = (self.projection_kind, self.ortho_height);
            self.orbit_from_scene();
            self.projection_kind = projection;
            self.ortho_height = height;
        }
    }

    /// The orbit a scene's camera asks for, around the current mesh.
    pub fn orbit_from_scene(&mut self) {
        let (_, center, radius) = self.frame().unwrap_or((Mat4::IDENTITY, Vec3::ZERO, 1.0));
        let (w, h) = (self.viewport[2].max(1.0), self.viewport[3].max(1.0));
        let s = &self.scene;
        let start = meshlight_pipeline::camera(s, center, radius, w / h, s.camera.azimuth);
        let mode = self.orbit.mode;
        let frame = meshlight_shading::up_frame(Vec3::from_array(s.camera.up));
        // The eye's direction in the up frame gives the turntable angles.
        let d = frame.inverse() * (start.eye - start.target);
        let mut orbit = Orbit::from_angles(
            start.target,
            d.length(),
            d.x.atan2(d.z).to_degrees(),
            (d.y / d.length().max(1e-20))
                .clamp(-1.0, 1.0)
                .asin()
                .to_degrees(),
        );
        if frame != glam::Quat::IDENTITY {
            let (az, el) = orbit.angles();
            orbit.frame = frame;
            orbit.world_up = Vec3::from_array(s.camera.up);
            orbit.set_angles(az, el);
        }
        orbit.mode = mode;
        self.orbit = orbit;
        self.home = orbit;
        self.projection_kind = s.camera.projection;
        self.ortho_height = s.camera.ortho_height.unwrap_or(2.0 * radius);
    }

    /// Applies finished background jobs, and starts a normals recompute when
    /// the scene's normals settings differ from the mesh's.
    pub fn poll_jobs(&mut self) -> Polled {
        let mut out = Polled::default();
        while let Some(done) = self.jobs.poll() {
            out.changed = true;
            match done {
                Done::Loaded(r) => match *r {
                    Ok(loaded) => self.show_loaded(loaded),
                    Err(e) => self.message = Some(error_chain(&e)),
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
                            m.loaded.prepared = std::sync::Arc::new(prepared);
                            // Prepared afresh, without the ground.
                            m.ground = None;
                            m.loaded.normals = normals;
                            m.loaded.normals_ms = ms;
                            m.loaded.crease = setup;
                            self.picked = None;
                        }
                        Err(e) => {
                            // Keep the old normals, and stop asking for these.
                            m.loaded.normals = normals;
                            self.message =
                                Some(format!("recomputing normals: {}", error_chain(&e)));
                        }
                    }
                }
                Done::Wire(generation, edges) => {
                    if self
                        .mesh
                        .as_ref()
                        .is_some_and(|m| m.generation == generation)
                    {
                        out.wire = Some((generation, edges));
                    }
                }
            }
        }
        if self.sync_ground() {
            out.changed = true;
        }
        // Normals settings that changed while a recompute ran (or just now);
        // a splat scene has none to recompute.
        if let Some(m) = &self.mesh
            && m.loaded.splats.is_none()
            && !self.jobs.normals
            && m.loaded.normals != self.scene.normals
        {
            self.jobs.normals(
                m.generation,
                m.loaded.poly.clone(),
                &self.scene,
                m.loaded.crease.clone(),
                (m.loaded.prepared.sphere, m.loaded.prepared.textures.clone()),
            );
            out.changed = true;
        }
        out
    }

    /// Puts the ground plane on the mesh, or takes it off, or moves it, as
    /// the scene asks (`[render] ground`, the up axis, `ground_color`); a
    /// changed mesh is a new generation (the front end uploads it again).
    /// Point clouds get none, as in `meshlight render`. Whether it changed.
    pub fn sync_ground(&mut self) -> bool {
        let Some(m) = &self.mesh else {
            return false;
        };
        let prepared = &m.loaded.prepared;
        if prepared.primitive != meshlight_pipeline::Primitive::Triangles {
            return false;
        }
        let r = &self.scene.render;
        // A mesh with vertex colours gives the ground its colour in its
        // vertices (the material's when there is no `ground_color`), so a
        // new diffuse colour makes the ground again; without them the
        // ground is shaded with the material as it is now.
        let baked = prepared.tri.attributes.colors.is_some();
        let colour = r
            .ground_color
            .or_else(|| baked.then_some(self.scene.material.diffuse));
        let want = r.ground.then_some((self.scene.camera.up, colour));
        if want == m.ground {
            return false;
        }
        // A shadow map build in flight shares the mesh; once it is over
        // (its thread lets go of the mesh before its maps arrive), the
        // mesh changes in place, with no copy.
        self.wait_for_shadow_build();
        let Some(m) = &mut self.mesh else {
            return false;
        };
        let prepared = std::sync::Arc::make_mut(&mut m.loaded.prepared);
        meshlight_pipeline::remove_ground(prepared);
        if want.is_some() {
            meshlight_pipeline::add_ground(prepared, &self.scene);
        }
        m.ground = want;
        self.generations += 1;
        m.generation = self.generations;
        self.picked = None;
        true
    }

    /// Waits for the shadow map build in flight, if any, and keeps its maps.
    fn wait_for_shadow_build(&self) {
        let mut work = self.shadow_work();
        // Without threads (wasm32) the build may not have run yet.
        crate::jobs::run_all_deferred();
        if let Some((k, rx)) = work.running.take()
            && let Ok(maps) = rx.recv()
        {
            work.done = Some((k, maps));
        }
    }

    /// Each light's shadow map as the CPU renderer draws it for these
    /// settings (`None` for a light without shadows; empty without
    /// shadows): the inspector's `v`. Kept while the mesh, the lights, the
    /// shadow settings and the model stay the same. When they change, the
    /// maps are built on a thread of their own and this is `None` until
    /// they are there (one build at a time: the next starts from the
    /// settings of the call after it ends); see
    /// [`Viewer::shadows_pending`] and [`Viewer::shadow_maps_now`].
    #[must_use]
    pub fn shadow_maps(&self, s: &RenderSettings) -> Option<Maps> {
        let (m, key) = self.shadow_key(s)?;
        let mut work = self.shadow_work();
        work.collect();
        if let Some(maps) = work.ready(&key) {
            return Some(maps);
        }
        if work.running.is_none() {
            // The thread shares the mesh (no copy of its triangles), and
            // lets go of it before the maps arrive: see `sync_ground`.
            let casters = m.loaded.prepared.clone();
            let (tx, rx) = std::sync::mpsc::channel();
            let for_thread = key.clone();
            crate::jobs::spawn(move || {
                let maps = for_thread.build(&casters.tri);
                drop(casters);
                let _ = tx.send(maps);
            });
            work.running = Some((key, rx));
        }
        None
    }

    /// [`Viewer::shadow_maps`], waiting for them (a build in flight for
    /// these settings is waited for; otherwise they are built here).
    #[must_use]
    pub fn shadow_maps_now(&self, s: &RenderSettings) -> Maps {
        let Some((m, key)) = self.shadow_key(s) else {
            return Maps::default();
        };
        self.wait_for_shadow_build();
        let mut work = self.shadow_work();
        if let Some(maps) = work.ready(&key) {
            return maps;
        }
        let maps = key.build(&m.loaded.prepared.tri);
        work.done = Some((key, maps.clone()));
        maps
    }

    /// Whether the inspector's shadow maps are being built (the front end
    /// draws again soon, to show them).
    #[must_use]
    pub fn shadows_pending(&self) -> bool {
        let mut work = self.shadow_work();
        work.collect();
        work.running.is_some()
    }

    /// The mesh, and what its shadow maps depend on (`None` without shadows).
    fn shadow_key(&self, s: &RenderSettings) -> Option<(&Current, ShadowKey)> {
        let (Some(m), Some(sh)) = (&self.mesh, &s.shadows) else {
            return None;
        };
        let key = ShadowKey {
            generation: m.generation,
            lights: s.lights.clone(),
            shadows: sh.clone(),
            model: s.model,
        };
        Some((m, key))
    }

    fn shadow_work(&self) -> std::sync::MutexGuard<'_, ShadowWork> {
        self.shadow_cache
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Writes the scene as the window shows it (with the inspector's numbers
    /// as comments), by the rules of [`meshlight_ply::output`] (a temporary
    /// file renamed into place).
    ///
    /// # Errors
    /// When the path has no file name or the file cannot be written.
    pub fn write_scene(&self, path: &Path) -> std::io::Result<()> {
        use std::io::Write;
        if path.file_name().is_none() {
            return Err(std::io::Error::other("the scene path has no file name"));
        }
        let text = self.scene_text();
        meshlight_ply::output::write_output(path, |w| w.write_all(text.as_bytes())).map_err(|e| {
            let why = match e.source {
                meshlight_ply::output::OutputSource::Io(err)
                | meshlight_ply::output::OutputSource::Produce(err) => err,
            };
            std::io::Error::new(why.kind(), format!("writing {}: {why}", e.path.display()))
        })
    }

    /// The scene as the window shows it, as TOML (with the inspector's
    /// numbers as comments): what [`Viewer::write_scene`] writes.
    #[must_use]
    pub fn scene_text(&self) -> String {
        let mut text = self.scene_now().to_toml();
        text.push_str(&self.inspector_comments());
        text
    }

    /// Takes a scene from TOML `text` (named `name` in messages), keeping
    /// the window's size.
    ///
    /// # Errors
    /// The scene's error, naming `name`, the line and the key.
    pub fn set_scene_text(&mut self, text: &str, name: &str) -> Result<(), String> {
        let mut s = Scene::from_toml(text).map_err(|e| format!("{name}: {e}"))?;
        s.render.width = self.scene.render.width;
        s.render.height = self.scene.render.height;
        s.lights = Some(s.light_sections());
        self.scene = s;
        self.orbit_from_scene();
        self.picked = None;
        self.status = format!("loaded {name}");
        self.message = None;
        Ok(())
    }

    /// Loads a scene file, keeping the window's size; an error is shown.
    pub fn load_scene(&mut self, path: &Path) {
        let name = path.display().to_string();
        let read = std::fs::read_to_string(path)
            .map_err(|e| format!("reading {name}: {e}"))
            .and_then(|t| self.set_scene_text(&t, &name));
        if let Err(e) = read {
            self.message = Some(e);
        }
    }
}

/// An error and its causes, joined by ": " (as the command line prints them).
#[must_use]
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        out.push_str(": ");
        out.push_str(&c.to_string());
        cause = c.source();
    }
    out
}
