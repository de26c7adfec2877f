//! Light sources.

use glam::{Mat4, Vec3};

/// Where a light's position and direction are given.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Space {
    /// World space: the light is under the same modelling transform as the
    /// object and moves with it (the lecture's "Moving Lights").
    #[default]
    World,
    /// Camera space: a headlight that moves with the viewer (the camera sits at
    /// the origin looking down -z, y up).
    Camera,
}

/// Distance attenuation `1 / (k_c + k_l d + k_q d^2)` of point and spot lights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attenuation {
    /// k_c.
    pub constant: f32,
    /// k_l.
    pub linear: f32,
    /// k_q.
    pub quadratic: f32,
}

impl Default for Attenuation {
    /// None: `1 / 1`.
    fn default() -> Attenuation {
        Attenuation::NONE
    }
}

impl Attenuation {
    /// No attenuation.
    pub const NONE: Attenuation = Attenuation {
        constant: 1.0,
        linear: 0.0,
        quadratic: 0.0,
    };

    /// The factor at distance `d`. A denominator that is not positive (only
    /// possible with negative coefficients) gives 0 rather than a negative or
    /// infinite light.
    #[must_use]
    pub fn factor(&self, d: f32) -> f32 {
        let den = self.constant + self.linear * d + self.quadratic * d * d;
        if den > 0.0 && den.is_finite() {
            1.0 / den
        } else {
            0.0
        }
    }
}

/// The kind of a light and its geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    /// Emits equally in all directions from a point.
    Point {
        /// Where the light is.
        position: Vec3,
    },
    /// So far away that the source vector is the same everywhere.
    Directional {
        /// The way the light travels: the source vector is `s = -direction`.
        direction: Vec3,
    },
    /// A point light restricted to a cone, fading as `cos(beta)^exponent`.
    Spot {
        /// Where the light is.
        position: Vec3,
        /// The axis of the cone, the way the light travels.
        direction: Vec3,
        /// The cone's half angle, in degrees from the axis.
        cutoff_degrees: f32,
        /// e in `I_s cos(beta)^e`.
        exponent: f32,
    },
}

/// A light source: its kind, colour and ambient level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Kind and geometry.
    pub kind: LightKind,
    /// I_s: the intensity of the source, per channel.
    pub intensity: Vec3,
    /// I_a: the ambient light this light adds, per channel.
    pub ambient: Vec3,
    /// Distance attenuation (point and spot lights only).
    pub attenuation: Attenuation,
    /// World or camera space.
    pub space: Space,
}

impl Light {
    /// A white directional light travelling along `direction`, without ambient.
    #[must_use]
    pub fn directional(direction: Vec3) -> Light {
        Light {
            kind: LightKind::Directional { direction },
            intensity: Vec3::ONE,
            ambient: Vec3::ZERO,
            attenuation: Attenuation::NONE,
            space: Space::World,
        }
    }

    /// A white point light at `position`, without ambient or attenuation.
    #[must_use]
    pub fn point(position: Vec3) -> Light {
        Light {
            kind: LightKind::Point { position },
            ..Light::directional(Vec3::NEG_Z)
        }
    }

    /// A white spot light.
    #[must_use]
    pub fn spot(position: Vec3, direction: Vec3, cutoff_degrees: f32, exponent: f32) -> Light {
        Light {
            kind: LightKind::Spot {
                position,
                direction,
                cutoff_degrees,
                exponent,
            },
            ..Light::directional(Vec3::NEG_Z)
        }
    }

    /// The light in world space: camera-space lights are carried by
    /// `camera_to_world` (the inverse of the view matrix); world lights are
    /// returned as they are. Directions are normalised (a zero direction stays zero).
    #[must_use]
    pub fn to_world(&self, camera_to_world: Mat4) -> Light {
        let point = |v: Vec3| match self.space {
            Space::World => v,
            Space::Camera => camera_to_world.transform_point3(v),
        };
        let dir = |v: Vec3| {
            match self.space {
                Space::World => v,
                Space::Camera => camera_to_world.transform_vector3(v),
            }
            .normalize_or_zero()
        };
        let kind = match self.kind {
            LightKind::Point { position } => LightKind::Point {
                position: point(position),
            },
            LightKind::Directional { direction } => LightKind::Directional {
                direction: dir(direction),
            },
            LightKind::Spot {
                position,
                direction,
                cutoff_degrees,
                exponent,
            } => LightKind::Spot {
                position: point(position),
                direction: dir(direction),
                cutoff_degrees,
                exponent,
            },
        };
        Light {
            kind,
            space: Space::World,
            ..*self
        }
    }
}
