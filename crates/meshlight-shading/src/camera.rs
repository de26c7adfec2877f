//! Cameras: right-handed, y up, looking down -z in view space, as in OpenGL.
//! Projections map depth to [0, 1] (the wgpu and Direct3D convention), so the
//! CPU rasterizer and the GPU pipeline use the same matrices.

use glam::{Mat4, Quat, Vec3};

/// How the view volume is projected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Perspective, with the vertical field of view in degrees.
    Perspective {
        /// Vertical field of view, degrees.
        fov_y_degrees: f32,
    },
    /// Orthographic, with the full view height in world units.
    Orthographic {
        /// Full height of the view, world units.
        height: f32,
    },
}

/// A camera looking from `eye` at `target`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Where the camera is.
    pub eye: Vec3,
    /// The point it looks at.
    pub target: Vec3,
    /// Which way is up (need not be orthogonal to the view direction).
    pub up: Vec3,
    /// Perspective or orthographic.
    pub projection: Projection,
    /// Near plane distance (positive).
    pub near: f32,
    /// Far plane distance (larger than `near`).
    pub far: f32,
}

/// The rotation that takes the y-up orbit frame (azimuth around +y, 0 on
/// +z) to one whose up is `up`, so that orbits, turntables and fits work
/// the same for any up axis. The six axes get fixed quarter and half turns
/// that keep the usual front views: +z up looks from -y at azimuth 0 (CAD's
/// front view), -y up turns half around z (the file's x mirrored, z kept),
/// +x and -x up turn a quarter around z. Any other vector turns along the
/// shortest arc. Identity for +y (and for a zero or non-finite vector).
#[must_use]
pub fn up_frame(up: Vec3) -> Quat {
    use std::f32::consts::{FRAC_PI_2, PI};
    let Some(u) = up.try_normalize() else {
        return Quat::IDENTITY;
    };
    let near = |a: Vec3| u.dot(a) > 1.0 - 1e-6;
    if near(Vec3::Y) {
        Quat::IDENTITY
    } else if near(Vec3::NEG_Y) {
        Quat::from_rotation_z(PI)
    } else if near(Vec3::Z) {
        Quat::from_rotation_x(FRAC_PI_2)
    } else if near(Vec3::NEG_Z) {
        Quat::from_rotation_x(-FRAC_PI_2)
    } else if near(Vec3::X) {
        Quat::from_rotation_z(-FRAC_PI_2)
    } else if near(Vec3::NEG_X) {
        Quat::from_rotation_z(FRAC_PI_2)
    } else {
        Quat::from_rotation_arc(Vec3::Y, u)
    }
}

/// The eye of an orbit around `target`: `azimuth` degrees around +y (0 puts
/// the eye on +z), `elevation` degrees above the horizon, at `distance`.
#[must_use]
pub fn orbit_eye(target: Vec3, distance: f32, azimuth: f32, elevation: f32) -> Vec3 {
    let (sa, ca) = azimuth.to_radians().sin_cos();
    let (se, ce) = elevation.to_radians().sin_cos();
    target + distance * Vec3::new(sa * ce, se, ca * ce)
}

impl Camera {
    /// A camera whose near and far planes enclose the sphere (`center`, `radius`).
    #[must_use]
    pub fn looking_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        projection: Projection,
        center: Vec3,
        radius: f32,
    ) -> Camera {
        let radius = if radius > 0.0 && radius.is_finite() {
            radius
        } else {
            1.0
        };
        let forward = (target - eye).try_normalize().unwrap_or(Vec3::NEG_Z);
        // Depth of the sphere's centre along the view direction.
        let depth = (center - eye).dot(forward);
        let far = (depth + radius * 1.01).max(radius * 1e-2);
        let near = match projection {
            Projection::Perspective { .. } => (depth - radius * 1.01).max(far * 1e-4),
            // Orthographic depth is linear: the near plane may sit behind the eye.
            Projection::Orthographic { .. } => depth - radius * 1.01,
        };
        Camera {
            eye,
            target,
            up,
            projection,
            near,
            far,
        }
    }

    /// A camera orbiting the sphere (`center`, `radius`) at the given angles,
    /// far enough that the sphere just fills the view: it touches the nearer
    /// pair of frustum sides (perspective), or the view height is its diameter
    /// (orthographic, unless `height` is given there).
    #[must_use]
    pub fn framing(
        center: Vec3,
        radius: f32,
        projection: Projection,
        azimuth: f32,
        elevation: f32,
        aspect: f32,
    ) -> Camera {
        let radius = if radius > 0.0 && radius.is_finite() {
            radius
        } else {
            1.0
        };
        let distance = match projection {
            Projection::Perspective { fov_y_degrees } => {
                let half_y = (fov_y_degrees.clamp(1e-3, 179.0) * 0.5).to_radians();
                let half_x = (aspect.max(1e-6) * half_y.tan()).atan();
                radius / half_y.min(half_x).sin()
            }
            Projection::Orthographic { .. } => 3.0 * radius,
        };
        let eye = orbit_eye(center, distance, azimuth, elevation);
        // Straight above or below, +y is no longer a usable up.
        let up = if elevation.abs() >= 89.999 {
            let (sa, ca) = azimuth.to_radians().sin_cos();
            -elevation.signum() * Vec3::new(sa, 0.0, ca)
        } else {
            Vec3::Y
        };
        Camera::looking_at(eye, center, up, projection, center, radius)
    }

    /// The world → view matrix.
    #[must_use]
    pub fn view(&self) -> Mat4 {
        let forward = (self.target - self.eye)
            .try_normalize()
            .unwrap_or(Vec3::NEG_Z);
        let up = if forward.cross(self.up).length_squared() > 1e-12 {
            self.up
        } else {
            // Up parallel to the view: any perpendicular will do.
            forward.any_orthonormal_vector()
        };
        glam::camera::rh::view::look_to_mat4(self.eye, forward, up)
    }

    /// The view → clip matrix for an image of the given aspect (width / height),
    /// with depth in [0, 1].
    #[must_use]
    pub fn projection_matrix(&self, aspect: f32) -> Mat4 {
        let aspect = if aspect > 0.0 && aspect.is_finite() {
            aspect
        } else {
            1.0
        };
        match self.projection {
            Projection::Perspective { fov_y_degrees } => {
                glam::camera::rh::proj::directx::perspective(
                    fov_y_degrees.clamp(1e-3, 179.0).to_radians(),
                    aspect,
                    self.near,
                    self.far,
                )
            }
            Projection::Orthographic { height } => {
                let h = 0.5 * height;
                let w = h * aspect;
                glam::camera::rh::proj::directx::orthographic(-w, w, -h, h, self.near, self.far)
            }
        }
    }

    /// The world → clip matrix.
    #[must_use]
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection_matrix(aspect) * self.view()
    }

    /// The unit view vector `v` at world point `p`, from `p` towards the eye.
    /// Orthographic cameras see along parallel rays, so `v` is the same everywhere.
    #[must_use]
    pub fn view_vector(&self, p: Vec3) -> Vec3 {
        self.view_vector_with(p, self.backward())
    }

    /// [`Camera::view_vector`] with the camera's backward direction given, for
    /// callers that evaluate it many times.
    #[inline]
    #[must_use]
    pub fn view_vector_with(&self, p: Vec3, back: Vec3) -> Vec3 {
        match self.projection {
            Projection::Perspective { .. } => (self.eye - p).try_normalize().unwrap_or(back),
            Projection::Orthographic { .. } => back,
        }
    }

    /// The unit vector from the target back to the eye (+z in view space).
    #[must_use]
    pub fn backward(&self) -> Vec3 {
        (self.eye - self.target).try_normalize().unwrap_or(Vec3::Z)
    }

    /// Whether the camera is orthographic.
    #[must_use]
    pub fn is_orthographic(&self) -> bool {
        matches!(self.projection, Projection::Orthographic { .. })
    }
}
