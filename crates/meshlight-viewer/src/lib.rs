//! The interactive viewer without a window, GPU or widget toolkit, so that
//! it can be tested and shared by every front end (the desktop window in
//! `meshlight-window` today, a browser later):
//!
//! - [`Viewer`] (`state.rs`): the app's state: the scene being edited, the
//!   mesh on show and its generation, the camera, the inspector's picked
//!   point, the overlays' toggles, messages; what to draw
//!   ([`Viewer::settings`]); finished jobs applied ([`Viewer::poll_jobs`]);
//!   scenes saved and loaded;
//! - input (`input.rs`): keys, the pointer (orbit, pan, light drags, clicks
//!   and double clicks), the wheel, dropped files and the panel's
//!   [`Actions`] as transitions, each handing back an [`Effect`] for the
//!   front end (draw again, save a screenshot, quit);
//! - what is drawn over the mesh from the state (`lighting.rs`): the light
//!   gizmos and handles, and the lighting inspector at the picked point;
//! - [`Jobs`] (`jobs.rs`): loading, normals recompute and wireframe edges on
//!   threads, reporting through a channel that the front end polls;
//! - rays through pixels, picking the triangle under the cursor, and the
//!   camera controls (turntable or trackball orbit, pan, zoom towards the
//!   cursor) (this file);
//! - the overlays as world-space segments (`overlay.rs`) and the lighting
//!   inspector (`inspect.rs`).
//!
//! Pixel coordinates follow the renderers: (0, 0) is the top-left corner of
//! the image, pixel centres sit at half-integers, y grows downwards.
//!
//! A front end makes a [`Viewer`], opens a mesh, polls the jobs from its
//! event loop and draws what [`Viewer::settings`] says:
//!
//! ```
//! use meshlight_viewer::{Source, Viewer};
//! let cube = include_bytes!("../../../testdata/ply/lecture_cube.ply");
//! let mut v = Viewer::new(&meshlight_scene::Scene::default(), "cube".into(), false, true);
//! v.open(Source::Static("cube".into(), cube));
//! while v.jobs.pending() {
//!     let _ = v.poll_jobs(); // never blocks: the load runs on a thread of its own
//!     std::thread::sleep(std::time::Duration::from_millis(5));
//! }
//! let settings = v.settings().expect("a mesh to draw");
//! assert!(settings.width > 0 && settings.height > 0);
//! ```

pub mod input;
pub mod inspect;
pub mod jobs;
mod lighting;
pub mod overlay;
pub mod state;

pub use input::{Actions, Button, Effect, Key, Pointer};
pub use inspect::{Inspection, LightAtPoint, inspect};
pub use jobs::{Done, JobError, Jobs, Loaded, Progress, SideSet, Source, StageSteps, recompute};
pub use overlay::{
    REACH, Segment, drag_in_view_plane, handle_reach, light_gizmo, light_gizmo_at, light_handle,
    light_handle_at, normal_segments, spot_aim_handle, wire_edges,
};
pub use state::{
    Current, DOUBLE_CLICK_MS, Handle, MAX_LIGHTS, Picked, Polled, Show, Viewer, error_chain,
};

use glam::{Mat4, Quat, Vec3};
use meshlight_shading::{Camera, Projection};
use rayon::prelude::*;

/// A ray `origin + t * dir`, `dir` of unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Where it starts (on the near plane).
    pub origin: Vec3,
    /// Its unit direction.
    pub dir: Vec3,
}

impl Ray {
    /// The point at parameter `t`.
    #[must_use]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }
}

/// The world-space ray through image point `(x, y)` of a `width` × `height`
/// image: from the near plane towards the far plane.
#[must_use]
pub fn pixel_ray(camera: &Camera, x: f32, y: f32, width: f32, height: f32) -> Ray {
    let inv = camera.view_projection(width / height).inverse();
    let ndc_x = x / width * 2.0 - 1.0;
    let ndc_y = 1.0 - y / height * 2.0;
    let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
    let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    Ray {
        origin: near,
        dir: (far - near).try_normalize().unwrap_or(Vec3::NEG_Z),
    }
}

/// Where an image point is: the inverse of [`pixel_ray`] for a world point.
#[must_use]
pub fn project_to_pixel(camera: &Camera, p: Vec3, width: f32, height: f32) -> (f32, f32) {
    let ndc = camera.view_projection(width / height).project_point3(p);
    ((ndc.x + 1.0) * 0.5 * width, (1.0 - ndc.y) * 0.5 * height)
}

/// A ray's nearest hit on a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the ray.
    pub t: f32,
    /// The triangle (index into the triangle list).
    pub triangle: usize,
    /// Barycentric weights of the hit point in the triangle's three vertices.
    pub bary: Vec3,
    /// The world-space point.
    pub point: Vec3,
}

/// The point drawn at image point `(x, y)` of a `width` x `height` view: of
/// the points whose splat (radius `radius` pixels, at least 1.5) covers it,
/// the nearest the eye (ties: the lower index), as the splat renderers
/// decide. The hit's `triangle` is the point's index, `bary` is (1, 0, 0).
#[must_use]
#[allow(clippy::too_many_arguments)]
pub fn pick_point(
    camera: &Camera,
    positions: &[Vec3],
    model: Mat4,
    (x, y): (f32, f32),
    width: f32,
    height: f32,
    radius: f32,
) -> Option<Hit> {
    let vp = camera.view_projection(width / height);
    let r2 = radius.max(1.5).powi(2);
    let best = positions
        .par_iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let world = model.transform_point3(*p);
            let c = vp * world.extend(1.0);
            if c.w <= 0.0 || c.z < 0.0 || c.z > c.w {
                return None;
            }
            let px = (c.x / c.w + 1.0) * 0.5 * width;
            let py = (1.0 - c.y / c.w) * 0.5 * height;
            let d2 = (px - x).powi(2) + (py - y).powi(2);
            (d2 <= r2).then_some((c.z / c.w, i, world))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))?;
    let (_, i, point) = best;
    Some(Hit {
        t: (point - camera.eye).length(),
        triangle: i,
        bary: Vec3::X,
        point,
    })
}

/// Möller-Trumbore: the distance and barycentrics where `ray` crosses the
/// triangle (either side), if it does in front of the origin.
#[inline]
#[must_use]
pub fn ray_triangle(ray: &Ray, a: Vec3, b: Vec3, c: Vec3) -> Option<(f32, Vec3)> {
    let (e1, e2) = (b - a, c - a);
    let p = ray.dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = ray.dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t >= 0.0 && t.is_finite()).then(|| (t, Vec3::new(1.0 - u - v, u, v)))
}

/// The nearest triangle the ray hits (ties go to the lower triangle index),
/// with the mesh placed in the world by `model`. All cores, no acceleration
/// structure: one pass over the triangles.
#[must_use]
pub fn pick(ray: &Ray, positions: &[Vec3], indices: &[u32], model: Mat4) -> Option<Hit> {
    // Intersect in object space: the ray is carried there instead of every vertex.
    let inv = model.inverse();
    let origin = inv.transform_point3(ray.origin);
    let end = inv.transform_point3(ray.origin + ray.dir);
    let local = Ray {
        origin,
        dir: end - origin,
    };
    let (tris, _) = indices.as_chunks::<3>();
    tris.par_iter()
        .enumerate()
        .with_min_len(1 << 12)
        .filter_map(|(i, t)| {
            let [a, b, c] = t.map(|v| positions[v as usize]);
            ray_triangle(&local, a, b, c).map(|(t, bary)| (t, i, bary))
        })
        .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
        .map(|(t, i, bary)| {
            // `local.dir` is `ray.dir` carried by the inverse model, so t is in world units.
            Hit {
                t,
                triangle: i,
                bary,
                point: ray.at(t),
            }
        })
}

/// How a left drag rotates the view.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum OrbitMode {
    /// Azimuth around the world's up axis and elevation above the horizon;
    /// up stays up.
    #[default]
    Turntable,
    /// A virtual ball under the cursor: drags rotate about the axis
    /// perpendicular to the drag in the view plane; any orientation.
    Trackball,
}

/// The viewer's camera state: it looks at `target` from `distance`, turned by
/// `rotation` (the camera's orientation; identity looks down -z with +y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// The point orbited.
    pub target: Vec3,
    /// Distance from the eye to the target.
    pub distance: f32,
    /// The camera's orientation.
    pub rotation: Quat,
    /// Turntable or trackball.
    pub mode: OrbitMode,
    /// Degrees of rotation per pixel of drag.
    pub degrees_per_pixel: f32,
    /// The world's up frame (`meshlight_shading::up_frame` of `world_up`):
    /// turntable angles are measured in it.
    pub frame: Quat,
    /// The world's up axis, as the scene gives it: a turntable camera is
    /// built with it, as `render` builds one from a scene's eye and up, so
    /// both give the same view matrix.
    pub world_up: Vec3,
}

impl Orbit {
    /// The orbit at the given angles (as in scene files: azimuth around +y, 0
    /// looking from +z; elevation above the horizon).
    #[must_use]
    pub fn from_angles(target: Vec3, distance: f32, azimuth: f32, elevation: f32) -> Orbit {
        let rotation = Quat::from_rotation_y(azimuth.to_radians())
            * Quat::from_rotation_x(-elevation.to_radians());
        Orbit {
            target,
            distance,
            rotation,
            mode: OrbitMode::Turntable,
            degrees_per_pixel: 0.4,
            frame: Quat::IDENTITY,
            world_up: Vec3::Y,
        }
    }

    /// The same angles around another up axis.
    #[must_use]
    pub fn with_up(mut self, up: Vec3) -> Orbit {
        let (az, el) = self.angles();
        self.frame = meshlight_shading::up_frame(up);
        self.world_up = up;
        self.set_angles(az, el);
        self
    }

    /// Turns the orbit to these turntable angles, in its up frame.
    pub fn set_angles(&mut self, azimuth: f32, elevation: f32) {
        let r = Orbit::from_angles(self.target, self.distance, azimuth, elevation).rotation;
        self.rotation = if self.frame == Quat::IDENTITY {
            r
        } else {
            (self.frame * r).normalize()
        };
    }

    /// Where the eye is.
    #[must_use]
    pub fn eye(&self) -> Vec3 {
        self.target + self.rotation * Vec3::Z * self.distance
    }

    /// Flies the camera (eye and target together) by `right`, `up` and
    /// `forward` steps in its own frame, a step a tenth of the distance to
    /// the target.
    pub fn fly(&mut self, right: f32, up: f32, forward: f32) {
        let step = 0.1 * self.distance;
        let d = self.rotation * Vec3::new(right, up, -forward);
        self.target += d * step;
    }

    /// The camera's up direction.
    #[must_use]
    pub fn up(&self) -> Vec3 {
        self.rotation * Vec3::Y
    }

    /// A camera for this orbit whose near and far planes enclose the sphere.
    /// A turntable (which never rolls) takes the world's up, a trackball
    /// its own.
    #[must_use]
    pub fn camera(&self, projection: Projection, center: Vec3, radius: f32) -> Camera {
        let up = match self.mode {
            OrbitMode::Turntable => self.world_up,
            _ => self.up(),
        };
        Camera::looking_at(self.eye(), self.target, up, projection, center, radius)
    }

    /// Azimuth and elevation of the eye (turntable terms, in the up
    /// frame), degrees.
    #[must_use]
    pub fn angles(&self) -> (f32, f32) {
        let d = self.frame.inverse() * (self.rotation * Vec3::Z);
        (
            d.x.atan2(d.z).to_degrees(),
            d.y.clamp(-1.0, 1.0).asin().to_degrees(),
        )
    }

    /// A left drag of `(dx, dy)` pixels (x right, y down).
    pub fn drag(&mut self, dx: f32, dy: f32) {
        let k = self.degrees_per_pixel.to_radians();
        match self.mode {
            OrbitMode::Turntable => {
                let (az, el) = self.angles();
                let az = az - dx * k.to_degrees();
                let el = (el + dy * k.to_degrees()).clamp(-89.9, 89.9);
                self.set_angles(az, el);
            }
            OrbitMode::Trackball => {
                // Dragging right turns the object right: the camera turns the
                // other way, about the view's up; dragging down tips it about
                // the view's right axis.
                let drag = Vec3::new(dx, -dy, 0.0);
                let len = drag.length();
                if len == 0.0 {
                    return;
                }
                let axis_view = Vec3::Z.cross(drag / len);
                let axis = self.rotation * axis_view;
                self.rotation = (Quat::from_axis_angle(axis, -len * k) * self.rotation).normalize();
            }
        }
    }

    /// A right or middle drag of `(dx, dy)` pixels: the target moves in the
    /// view plane so that a point at the target's depth follows the cursor.
    /// `view_height` is the image height in pixels.
    pub fn pan(&mut self, dx: f32, dy: f32, projection: Projection, view_height: f32) {
        let world_per_pixel = match projection {
            Projection::Perspective { fov_y_degrees } => {
                2.0 * self.distance * (fov_y_degrees.to_radians() * 0.5).tan() / view_height
            }
            Projection::Orthographic { height } => height / view_height,
        };
        let right = self.rotation * Vec3::X;
        let up = self.rotation * Vec3::Y;
        self.target += (-dx * right + dy * up) * world_per_pixel;
    }

    /// Zooms by `factor` (below 1 moves in) towards `point`, the world point
    /// under the cursor: it stays under the cursor. Perspective views move the
    /// eye; orthographic ones scale `height` instead, returned.
    pub fn zoom_towards(&mut self, factor: f32, point: Vec3, projection: Projection) -> Projection {
        let factor = factor.clamp(1e-3, 1e3);
        // Scaling the eye-to-target vector and the target-to-point offset
        // about the point keeps the point's direction from the eye.
        self.target = point + (self.target - point) * factor;
        match projection {
            Projection::Perspective { .. } => {
                self.distance *= factor;
                projection
            }
            Projection::Orthographic { height } => Projection::Orthographic {
                height: height * factor,
            },
        }
    }

    /// Centres the view on `point` (a double click), keeping distance and angles.
    pub fn center_on(&mut self, point: Vec3) {
        self.target = point;
    }
}
