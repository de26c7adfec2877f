//! Scene files: everything about an image except the mesh, as TOML.
//!
//! ```toml
//! [camera]
//! projection = "perspective"     # or "orthographic"
//! fov_y = 45.0
//! [material]
//! diffuse = [0.8, 0.6, 0.5]      # a number means grey
//! [render]
//! shading = "phong"
//! [[light]]
//! type = "spot"
//! position = [0.0, 0.0, 5.0]
//! ```
//!
//! Every key and its default is listed in `docs/scene.md`. Unknown keys and
//! wrong types are errors that name the key and the line. Leaving out every
//! `[[light]]` table gives the default lights ([`default_lights`]); `light = []`
//! gives none.

use std::fmt;

mod flags;
pub use flags::{NormalsFlag, RenderFlags};

use glam::Vec3;
use meshlight_raster::ShadingMode;
use meshlight_shading::{
    Attenuation, Light, LightKind, Material, Projection, Space, SpecularModel,
};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

/// An RGB triple; in a file, a number (grey) or `[r, g, b]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgb(pub [f32; 3]);

impl Rgb {
    /// The same value in all three channels.
    #[must_use]
    pub const fn grey(v: f32) -> Rgb {
        Rgb([v, v, v])
    }

    /// As a vector.
    #[must_use]
    pub fn vec(self) -> Vec3 {
        Vec3::from_array(self.0)
    }
}

impl Serialize for Rgb {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Rgb {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Rgb, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Rgb;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number or an array of three numbers [r, g, b]")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Rgb, E> {
                Ok(Rgb::grey(v as f32))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Rgb, E> {
                Ok(Rgb::grey(v as f32))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Rgb, E> {
                Ok(Rgb::grey(v as f32))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Rgb, A::Error> {
                three(seq, &self).map(Rgb)
            }
        }
        d.deserialize_any(V)
    }
}

/// `[camera]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSection {
    /// "perspective" or "orthographic".
    pub projection: ProjectionKind,
    /// Vertical field of view in degrees (perspective).
    pub fov_y: f32,
    /// Full view height in world units (orthographic). Unset: the bounding
    /// sphere's diameter (2 for a fitted mesh).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ortho_height: Option<f32>,
    /// Fit the mesh to the unit view volume first (false: file coordinates).
    pub fit: bool,
    /// Where the camera is; unset, it orbits the mesh by azimuth and elevation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eye: Option<[f32; 3]>,
    /// What it looks at; unset, the centre of the mesh's bounding sphere.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<[f32; 3]>,
    /// Which way is up: a vector, or an axis `"+x"`, `"-x"`, `"+y"`, `"-y"`,
    /// `"+z"`, `"-z"`. The orbit turns around it and elevation rises
    /// towards it.
    #[serde(deserialize_with = "up_vector")]
    pub up: [f32; 3],
    /// Orbit: degrees around +y (0 looks from +z).
    pub azimuth: f32,
    /// Orbit: degrees above the horizon.
    pub elevation: f32,
    /// Orbit: distance from the target; unset, the bounding sphere fills the view.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance: Option<f32>,
}

impl Default for CameraSection {
    fn default() -> CameraSection {
        CameraSection {
            projection: ProjectionKind::Perspective,
            fov_y: 45.0,
            ortho_height: None,
            fit: true,
            eye: None,
            target: None,
            up: [0.0, 1.0, 0.0],
            azimuth: DEFAULT_AZIMUTH,
            elevation: DEFAULT_ELEVATION,
            distance: None,
        }
    }
}

/// The unit vector of an axis name: `+x`, `-x`, `+y`, `-y`, `+z` or `-z`
/// (the sign may be left out for `+`, and case does not matter).
#[must_use]
pub fn up_axis(name: &str) -> Option<[f32; 3]> {
    let name = name.trim().to_ascii_lowercase();
    let (sign, axis) = match name.as_bytes() {
        [b'+', a] | [a] => (1.0, *a),
        [b'-', a] => (-1.0, *a),
        _ => return None,
    };
    let k = match axis {
        b'x' => 0,
        b'y' => 1,
        b'z' => 2,
        _ => return None,
    };
    let mut v = [0.0; 3];
    v[k] = sign;
    Some(v)
}

/// Exactly three numbers from a sequence.
fn three<'de, A: SeqAccess<'de>>(
    mut seq: A,
    expected: &dyn de::Expected,
) -> Result<[f32; 3], A::Error> {
    let mut out = [0f32; 3];
    for (k, slot) in out.iter_mut().enumerate() {
        *slot = seq
            .next_element()?
            .ok_or_else(|| de::Error::invalid_length(k, expected))?;
    }
    if seq.next_element::<f32>()?.is_some() {
        return Err(de::Error::invalid_length(4, expected));
    }
    Ok(out)
}

/// `[camera] up`: three numbers, or an axis name ([`up_axis`]).
fn up_vector<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; 3], D::Error> {
    struct V;
    impl<'de> Visitor<'de> for V {
        type Value = [f32; 3];
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("an array of three numbers, or one of \"+x\", \"-x\", \"+y\", \"-y\", \"+z\", \"-z\"")
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<[f32; 3], E> {
            up_axis(v).ok_or_else(|| de::Error::invalid_value(de::Unexpected::Str(v), &self))
        }
        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<[f32; 3], A::Error> {
            three(seq, &self)
        }
    }
    d.deserialize_any(V)
}

/// Default orbit azimuth, degrees: a three-quarter view.
pub const DEFAULT_AZIMUTH: f32 = 30.0;
/// Default orbit elevation, degrees.
pub const DEFAULT_ELEVATION: f32 = 20.0;

/// Perspective or orthographic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProjectionKind {
    /// Perspective.
    Perspective,
    /// Orthographic.
    Orthographic,
}

/// `[material]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialSection {
    /// ρ_a.
    pub ambient: Rgb,
    /// ρ_d.
    pub diffuse: Rgb,
    /// ρ_sp.
    pub specular: Rgb,
    /// f, the Phong exponent.
    pub shininess: f32,
    /// Vertex colours from the file replace ρ_a and ρ_d.
    pub vertex_colors: bool,
    /// The file's textures (on faces with texture coordinates) replace ρ_d.
    pub texture: bool,
    /// A texture replaces ρ_a too (else ρ_a stays `ambient`).
    pub texture_ambient: bool,
}

impl Default for MaterialSection {
    fn default() -> MaterialSection {
        let m = Material::default();
        MaterialSection {
            ambient: Rgb(m.ambient.to_array()),
            diffuse: Rgb(m.diffuse.to_array()),
            specular: Rgb(m.specular.to_array()),
            shininess: m.shininess,
            vertex_colors: true,
            texture: true,
            texture_ambient: true,
        }
    }
}

/// `[render]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSection {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// "flat", "gouraud" or "phong".
    pub shading: ShadingKind,
    /// "phong" or "blinn-phong".
    pub specular_model: SpecularKind,
    /// Linear RGB behind the mesh.
    pub background: Rgb,
    /// Light back faces with the flipped normal.
    pub two_sided: bool,
    /// Skip faces that face away from the camera.
    pub cull: bool,
    /// Supersampling factor per axis.
    pub samples: u32,
    /// Output gamma (1 writes the equation's linear values).
    pub gamma: f32,
    /// What to draw: "auto" (points when the file has no faces, else
    /// triangles), "triangles" or "points" (every vertex as a splat).
    pub primitive: PrimitiveKind,
    /// Points: the splat's diameter in output pixels. Unset: from the point
    /// density (see docs/scene.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub point_size: Option<f32>,
    /// Points: the splat's radius in world units (perspective-correct: near
    /// points are bigger). Takes precedence over `point_size`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub point_radius: Option<f32>,
    /// Shadows: the side of each light's depth map, in texels (a point
    /// light has six).
    pub shadow_map_size: u32,
    /// Shadows: the filter radius in texels (percentage-closer filtering
    /// over a square of 2r + 1 texels a side; 0 gives hard edges).
    pub shadow_softness: u32,
    /// Shadows: the depth bias in texels. Unset: automatic, slope-scaled
    /// (see docs/scene.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shadow_bias: Option<f32>,
    /// A ground plane under the model's bounds, across the up axis, which
    /// receives shadows.
    pub ground: bool,
    /// The ground's colour (linear RGB, replacing ρ_a and ρ_d); unset: the
    /// material's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_color: Option<Rgb>,
    /// Eye-dome lighting of points: "auto" (on for points drawn unlit),
    /// true (every point cloud) or false.
    pub edl: Auto,
    /// Eye-dome lighting: how dark a depth step gets.
    pub edl_strength: f32,
    /// Eye-dome lighting: the neighbours' distance in output pixels.
    pub edl_radius: f32,
}

/// The default `edl_strength`.
pub const EDL_STRENGTH: f32 = 1.0;
/// The default `edl_radius`.
pub const EDL_RADIUS: f32 = 1.4;

/// The default `shadow_map_size`.
pub const SHADOW_MAP_SIZE: u32 = 2048;
/// The default `shadow_softness`.
pub const SHADOW_SOFTNESS: u32 = 1;

/// What a mesh is drawn as, as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PrimitiveKind {
    /// Points when the file has no faces, else triangles.
    Auto,
    /// The faces, tessellated.
    Triangles,
    /// Every vertex as a round splat.
    Points,
}

impl Default for RenderSection {
    fn default() -> RenderSection {
        RenderSection {
            width: 1280,
            height: 960,
            shading: ShadingKind::Phong,
            specular_model: SpecularKind::BlinnPhong,
            background: Rgb([0.1, 0.1, 0.12]),
            two_sided: true,
            cull: false,
            samples: 1,
            gamma: 1.0,
            primitive: PrimitiveKind::Auto,
            point_size: None,
            point_radius: None,
            shadow_map_size: SHADOW_MAP_SIZE,
            shadow_softness: SHADOW_SOFTNESS,
            shadow_bias: None,
            ground: false,
            ground_color: None,
            edl: Auto::Auto,
            edl_strength: EDL_STRENGTH,
            edl_radius: EDL_RADIUS,
        }
    }
}

/// Shading modes, as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShadingKind {
    /// One normal per face.
    Flat,
    /// Per-vertex lighting.
    Gouraud,
    /// Per-pixel lighting.
    Phong,
}

impl From<ShadingKind> for ShadingMode {
    fn from(k: ShadingKind) -> ShadingMode {
        match k {
            ShadingKind::Flat => ShadingMode::Flat,
            ShadingKind::Gouraud => ShadingMode::Gouraud,
            ShadingKind::Phong => ShadingMode::Phong,
        }
    }
}

/// Specular models, as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpecularKind {
    /// (r·v)^f.
    Phong,
    /// (h·m)^f.
    BlinnPhong,
}

impl From<SpecularKind> for SpecularModel {
    fn from(k: SpecularKind) -> SpecularModel {
        match k {
            SpecularKind::Phong => SpecularModel::Phong,
            SpecularKind::BlinnPhong => SpecularModel::BlinnPhong,
        }
    }
}

/// `[normals]`: where vertex normals come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NormalsSection {
    /// Ignore normals stored in the file and compute them.
    pub recompute: bool,
    /// "area", "angle" or "uniform".
    pub weighting: WeightingKind,
    /// Crease angle in degrees for computed normals: faces meeting at a sharper
    /// angle do not share a normal (180 = fully smooth).
    pub crease: f32,
    /// "auto": make each piece's winding consistent and turn it outwards
    /// when the mesh is loaded (see `meshlight_mesh::plan_orientation`);
    /// "keep": the file's winding as it is.
    pub orient: OrientKind,
    /// Estimate vertex normals from each vertex's nearest neighbours (PCA,
    /// consistently oriented) instead of the faces: for point clouds, and
    /// scans with broken faces. Replaces the file's normals. "auto" (the
    /// default): for a cloud with no normals and no colours
    /// ([`NormalsSection::estimates`]).
    pub estimate: Auto,
    /// Estimation: neighbours per point (3 to 64).
    pub neighbours: u32,
    /// Estimation: only neighbours closer than this (world units) count.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
    /// Estimation: orient the normals towards this point (a scanner's
    /// position, in file coordinates) instead of away from the centroid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viewpoint: Option<[f32; 3]>,
}

impl Default for NormalsSection {
    fn default() -> NormalsSection {
        NormalsSection {
            recompute: false,
            orient: OrientKind::Auto,
            weighting: WeightingKind::Area,
            crease: DEFAULT_CREASE,
            estimate: Auto::Auto,
            neighbours: 16,
            radius: None,
            viewpoint: None,
        }
    }
}

impl NormalsSection {
    /// Whether normals are estimated for a mesh with `faces` faces, with or
    /// without normals and vertex colours of its own (zero normals count as
    /// none): as `estimate` says, and for "auto", a cloud (no faces) that
    /// has neither, which would otherwise be drawn as a flat silhouette.
    #[must_use]
    pub fn estimates(&self, faces: usize, normals: bool, colors: bool) -> bool {
        self.estimate.or(faces == 0 && !normals && !colors)
    }
}

/// `"auto"`, `true` or `false` in a scene file: a choice made for each file
/// unless the scene makes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Auto {
    /// Decided for each file (the key's own rule).
    #[default]
    Auto,
    /// Always.
    On,
    /// Never.
    Off,
}

impl Auto {
    /// On or off; for [`Auto::Auto`], `auto`.
    #[must_use]
    pub fn or(self, auto: bool) -> bool {
        match self {
            Auto::Auto => auto,
            Auto::On => true,
            Auto::Off => false,
        }
    }
}

impl From<bool> for Auto {
    fn from(on: bool) -> Auto {
        if on { Auto::On } else { Auto::Off }
    }
}

impl Serialize for Auto {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Auto::Auto => s.serialize_str("auto"),
            Auto::On => s.serialize_bool(true),
            Auto::Off => s.serialize_bool(false),
        }
    }
}

impl<'de> Deserialize<'de> for Auto {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Auto, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Auto;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("\"auto\", true or false")
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<Auto, E> {
                Ok(v.into())
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Auto, E> {
                match v {
                    "auto" => Ok(Auto::Auto),
                    // The CLI's words for it (`--edl on`), for Python's keywords.
                    "on" => Ok(Auto::On),
                    "off" => Ok(Auto::Off),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// The default crease angle, degrees: sharp enough to keep a cube's edges,
/// loose enough that scans stay smooth.
pub const DEFAULT_CREASE: f32 = 60.0;

/// Orientation at load, as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OrientKind {
    /// Consistent winding, pieces facing outwards.
    Auto,
    /// The file's winding.
    Keep,
}

/// Vertex normal weightings, as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WeightingKind {
    /// By face area.
    Area,
    /// By corner angle.
    Angle,
    /// Plain average.
    Uniform,
}

/// One `[[light]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LightSection {
    /// "point", "directional" or "spot".
    #[serde(rename = "type")]
    pub kind: LightType,
    /// Point and spot: where the light is.
    pub position: [f32; 3],
    /// Directional and spot: the way the light travels.
    pub direction: [f32; 3],
    /// I_s.
    pub intensity: Rgb,
    /// I_a.
    pub ambient: Rgb,
    /// Spot: the cone's half angle in degrees.
    pub cutoff: f32,
    /// Spot: e in cos(beta)^e.
    pub exponent: f32,
    /// Point and spot: k_c, k_l, k_q in 1 / (k_c + k_l d + k_q d^2).
    pub attenuation: [f32; 3],
    /// "world" (moves with the object) or "camera" (a headlight).
    pub space: SpaceKind,
    /// Whether the light casts shadows: its diffuse and specular terms are
    /// scaled by its visibility at each point (the ambient term is not).
    pub shadows: bool,
}

impl Default for LightSection {
    fn default() -> LightSection {
        LightSection {
            kind: LightType::Directional,
            position: [0.0, 0.0, 5.0],
            direction: [0.0, 0.0, -1.0],
            intensity: Rgb::grey(1.0),
            ambient: Rgb::grey(0.0),
            cutoff: 30.0,
            exponent: 0.0,
            attenuation: [1.0, 0.0, 0.0],
            space: SpaceKind::World,
            shadows: false,
        }
    }
}

/// Light kinds, as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightType {
    /// A point light.
    Point,
    /// A directional light.
    Directional,
    /// A spotlight.
    Spot,
}

/// Light spaces, as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpaceKind {
    /// Moves with the object.
    World,
    /// Moves with the camera.
    Camera,
}

impl LightSection {
    /// The light it describes.
    #[must_use]
    pub fn light(&self) -> Light {
        let v = Vec3::from_array;
        let kind = match self.kind {
            LightType::Point => LightKind::Point {
                position: v(self.position),
            },
            LightType::Directional => LightKind::Directional {
                direction: v(self.direction),
            },
            LightType::Spot => LightKind::Spot {
                position: v(self.position),
                direction: v(self.direction),
                cutoff_degrees: self.cutoff,
                exponent: self.exponent,
            },
        };
        let [constant, linear, quadratic] = self.attenuation;
        Light {
            kind,
            intensity: self.intensity.vec(),
            ambient: self.ambient.vec(),
            attenuation: Attenuation {
                constant,
                linear,
                quadratic,
            },
            space: match self.space {
                SpaceKind::World => Space::World,
                SpaceKind::Camera => Space::Camera,
            },
        }
    }
}

/// The lights used when a scene has no `[[light]]`: a white key light from the
/// upper left, a dimmer fill light from the right and a little ambient, all in
/// camera space so the visible side is always lit, from any angle.
#[must_use]
pub fn default_lights() -> Vec<LightSection> {
    vec![
        LightSection {
            kind: LightType::Directional,
            direction: [0.45, -0.55, -0.7],
            intensity: Rgb::grey(0.85),
            ambient: Rgb::grey(0.25),
            space: SpaceKind::Camera,
            ..LightSection::default()
        },
        LightSection {
            kind: LightType::Directional,
            direction: [-0.7, 0.2, -0.6],
            intensity: Rgb([0.3, 0.32, 0.36]),
            ambient: Rgb::grey(0.0),
            space: SpaceKind::Camera,
            ..LightSection::default()
        },
    ]
}

/// `[points]`: what a point cloud's loading leaves out.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PointsSection {
    /// Keep points at exactly (0, 0, 0) in a cloud where they are invalid
    /// depth samples (see `meshlight_mesh::origin_samples`), which are
    /// otherwise skipped like NaN rows.
    pub keep_origin: bool,
}

/// A whole scene file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// `[camera]`.
    pub camera: CameraSection,
    /// `[material]`.
    pub material: MaterialSection,
    /// `[render]`.
    pub render: RenderSection,
    /// `[normals]`.
    pub normals: NormalsSection,
    /// `[points]`.
    pub points: PointsSection,
    /// `[[light]]`; `None` (no tables at all) means [`default_lights`].
    #[serde(rename = "light", skip_serializing_if = "Option::is_none")]
    pub lights: Option<Vec<LightSection>>,
}

/// A scene file that could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneError {
    /// 1-based line of the problem, when known.
    pub line: Option<usize>,
    /// The key, as a dotted path (`camera.fov_y`, `light[1].type`), when known.
    pub key: Option<String>,
    /// What was wrong.
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.line, &self.key) {
            (Some(l), Some(k)) => write!(f, "line {l}, key `{k}`: {}", self.message),
            (Some(l), None) => write!(f, "line {l}: {}", self.message),
            (None, Some(k)) => write!(f, "key `{k}`: {}", self.message),
            (None, None) => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for SceneError {}

fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

impl Scene {
    /// Reads a scene from TOML text.
    ///
    /// # Errors
    /// A [`SceneError`] naming the line and key of a syntax error, an unknown
    /// key, a wrong type or a value out of range.
    pub fn from_toml(text: &str) -> Result<Scene, SceneError> {
        Scene::from_toml_impl(text)
    }

    /// Whether a scene file's text sets `[section] key` itself (rather than
    /// leaving it to its default): a splat scene's up axis defaults to -y
    /// unless the scene says otherwise.
    #[must_use]
    pub fn text_sets(text: &str, section: &str, key: &str) -> bool {
        toml::from_str::<toml::Table>(text).is_ok_and(|t| {
            t.get(section)
                .and_then(toml::Value::as_table)
                .is_some_and(|s| s.contains_key(key))
        })
    }

    fn from_toml_impl(text: &str) -> Result<Scene, SceneError> {
        let de = toml::Deserializer::parse(text).map_err(|e| SceneError {
            line: e.span().map(|s| line_of(text, s.start)),
            key: None,
            message: e.message().to_owned(),
        })?;
        let scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            SceneError {
                line: inner.span().map(|s| line_of(text, s.start)),
                key: (path != ".").then_some(path),
                message: inner.message().to_owned(),
            }
        })?;
        scene.validate().map_err(|(key, message)| SceneError {
            line: find_key_line(text, &key),
            key: Some(key),
            message,
        })?;
        Ok(scene)
    }

    /// A scene from JSON text (Python's dict of the same keys), validated;
    /// a wrong type names its key path (`render.width`).
    ///
    /// # Errors
    /// The key and what was wrong with it.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        let scene: Scene = from_json_named(text)?;
        scene.validate().map_err(|(key, message)| SceneError {
            line: None,
            key: Some(key),
            message,
        })?;
        Ok(scene)
    }

    /// The scene as TOML with every key, the unset ones too, as comments
    /// (`# eye = unset`) under their section: what `render --print-scene`
    /// shows, so a reader sees everything there is to set. It reads back as
    /// [`Scene::to_toml`] does.
    #[must_use]
    pub fn to_toml_every_key(&self) -> String {
        let (c, r, n) = (&self.camera, &self.render, &self.normals);
        let unset: [(&str, &str, bool); 10] = [
            ("camera", "ortho_height", c.ortho_height.is_none()),
            ("camera", "eye", c.eye.is_none()),
            ("camera", "target", c.target.is_none()),
            ("camera", "distance", c.distance.is_none()),
            ("render", "point_size", r.point_size.is_none()),
            ("render", "point_radius", r.point_radius.is_none()),
            ("render", "shadow_bias", r.shadow_bias.is_none()),
            ("render", "ground_color", r.ground_color.is_none()),
            ("normals", "radius", n.radius.is_none()),
            ("normals", "viewpoint", n.viewpoint.is_none()),
        ];
        let mut out = String::new();
        for line in self.to_toml().lines() {
            out.push_str(line);
            out.push('\n');
            if let Some(section) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                for (_, key, _) in unset.iter().filter(|u| u.0 == section && u.2) {
                    out.push_str(&format!("# {key} = unset (see docs/scene.md)\n"));
                }
            }
        }
        out
    }

    /// The scene as TOML, every key that has a value written out (feed it
    /// back to [`Scene::from_toml`]).
    #[must_use]
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# could not write the scene: {e}\n"))
    }

    /// The lights, with the defaults when the scene names none.
    #[must_use]
    pub fn light_sections(&self) -> Vec<LightSection> {
        self.lights.clone().unwrap_or_else(default_lights)
    }

    /// Checks the values that types alone do not.
    ///
    /// # Errors
    /// The key and what is wrong with its value.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let c = &self.camera;
        let r = &self.render;
        let m = &self.material;
        let n = &self.normals;
        let checks: [(&str, bool, &str); 22] = [
            (
                "render.edl_strength",
                r.edl_strength > 0.0 && r.edl_strength <= 100.0,
                "must be above 0 and at most 100",
            ),
            (
                "render.edl_radius",
                r.edl_radius >= 1.0 && r.edl_radius <= 16.0,
                "must be 1 to 16 pixels",
            ),
            (
                "render.shadow_map_size",
                (16..=8192).contains(&r.shadow_map_size),
                "must be 16 to 8192 texels",
            ),
            (
                "render.shadow_softness",
                r.shadow_softness <= 8,
                "must be 0 to 8 texels",
            ),
            (
                "render.shadow_bias",
                r.shadow_bias.is_none_or(|b| (0.0..=64.0).contains(&b)),
                "must be 0 to 64 texels",
            ),
            (
                "normals.neighbours",
                (3..=64).contains(&n.neighbours),
                "must be 3 to 64",
            ),
            (
                "normals.radius",
                n.radius.is_none_or(|r| r > 0.0 && r.is_finite()),
                "must be a positive number",
            ),
            (
                "normals.viewpoint",
                n.viewpoint.is_none_or(|v| v.iter().all(|c| c.is_finite())),
                "must be three finite numbers",
            ),
            (
                "render.point_size",
                r.point_size.is_none_or(|p| p > 0.0 && p <= 256.0),
                "must be a number of pixels above 0 and at most 256",
            ),
            (
                "render.point_radius",
                r.point_radius.is_none_or(|p| p > 0.0 && p.is_finite()),
                "must be a positive number",
            ),
            (
                "camera.fov_y",
                c.fov_y > 0.0 && c.fov_y < 180.0,
                "must be between 0 and 180 degrees",
            ),
            (
                "camera.ortho_height",
                c.ortho_height.is_none_or(|h| h > 0.0 && h.is_finite()),
                "must be a positive number",
            ),
            (
                "camera.distance",
                c.distance.is_none_or(|d| d > 0.0 && d.is_finite()),
                "must be a positive number",
            ),
            (
                "render.width",
                (1..=16384).contains(&r.width),
                "must be 1 to 16384",
            ),
            (
                "render.height",
                (1..=16384).contains(&r.height),
                "must be 1 to 16384",
            ),
            (
                "render.samples",
                (1..=16).contains(&r.samples),
                "must be 1 to 16",
            ),
            (
                "render.gamma",
                r.gamma > 0.0 && r.gamma.is_finite(),
                "must be a positive number",
            ),
            (
                "render.samples",
                u64::from(r.width.max(r.height)) * u64::from(r.samples) <= 16384,
                "width or height times samples must be at most 16384",
            ),
            (
                "material.shininess",
                m.shininess >= 0.0 && m.shininess.is_finite(),
                "must be 0 or more",
            ),
            (
                "normals.crease",
                (0.0..=180.0).contains(&self.normals.crease),
                "must be 0 to 180 degrees",
            ),
            (
                "camera.azimuth",
                c.azimuth.is_finite(),
                "must be a finite number",
            ),
            (
                "camera.elevation",
                c.elevation.is_finite(),
                "must be a finite number",
            ),
        ];
        for (key, ok, why) in checks {
            if !ok {
                return Err((key.to_owned(), why.to_owned()));
            }
        }
        let vector_ok = |v: [f32; 3]| {
            v.iter().all(|c| c.is_finite()) && v.iter().map(|c| c * c).sum::<f32>() > 0.0
        };
        if !vector_ok(c.up) {
            return Err((
                "camera.up".into(),
                "must be three finite numbers, not all 0".into(),
            ));
        }
        if let Some(g) = r.ground_color
            && !g.0.iter().all(|v| (0.0..=1.0).contains(v))
        {
            return Err((
                "render.ground_color".into(),
                "must be three numbers from 0 to 1".into(),
            ));
        }
        if !r.background.0.iter().all(|v| (0.0..=1.0).contains(v)) {
            return Err((
                "render.background".into(),
                "must be three numbers from 0 to 1".into(),
            ));
        }
        for (i, l) in self.lights.iter().flatten().enumerate() {
            // A zero or NaN direction would light nothing, silently.
            if matches!(l.kind, LightType::Directional | LightType::Spot) && !vector_ok(l.direction)
            {
                return Err((
                    format!("light[{i}].direction"),
                    "must be three finite numbers, not all 0".into(),
                ));
            }
            if !l.position.iter().all(|v| v.is_finite()) {
                return Err((
                    format!("light[{i}].position"),
                    "must be three finite numbers".into(),
                ));
            }
            if !(0.0..=180.0).contains(&l.cutoff) {
                return Err((
                    format!("light[{i}].cutoff"),
                    "must be 0 to 180 degrees".into(),
                ));
            }
            if l.exponent < 0.0 || !l.exponent.is_finite() {
                return Err((format!("light[{i}].exponent"), "must be 0 or more".into()));
            }
        }
        Ok(())
    }

    /// The material it describes.
    #[must_use]
    pub fn material(&self) -> Material {
        Material {
            ambient: self.material.ambient.vec(),
            diffuse: self.material.diffuse.vec(),
            specular: self.material.specular.vec(),
            shininess: self.material.shininess,
        }
    }

    /// The projection, given the height to use for an orthographic view without one.
    #[must_use]
    pub fn projection(&self, default_height: f32) -> Projection {
        match self.camera.projection {
            ProjectionKind::Perspective => Projection::Perspective {
                fov_y_degrees: self.camera.fov_y,
            },
            ProjectionKind::Orthographic => Projection::Orthographic {
                height: self.camera.ortho_height.unwrap_or(default_height),
            },
        }
    }
}

/// The line where the last part of a dotted key is set, for errors found
/// after parsing (best effort).
fn find_key_line(text: &str, key: &str) -> Option<usize> {
    let last = key.rsplit('.').next()?;
    // A light's key is looked for after its own `[[light]]` header.
    let skip = match key.strip_prefix("light[").and_then(|k| k.split_once(']')) {
        Some((i, _)) => {
            let i: usize = i.parse().ok()?;
            text.lines()
                .enumerate()
                .filter(|(_, l)| l.trim() == "[[light]]")
                .nth(i)?
                .0
        }
        None => 0,
    };
    text.lines()
        .enumerate()
        .skip(skip)
        .find(|(_, l)| {
            let l = l.trim_start();
            l.strip_prefix(last)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map(|(i, _)| i + 1)
}

/// JSON text as `T`, an error naming the key path it was found under.
pub(crate) fn from_json_named<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, SceneError> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        // serde_json ends its message with a place in the text ("at line 1
        // column 26"), which is the caller's dict turned into JSON: the key
        // path says where instead.
        let mut message = e.into_inner().to_string();
        if let Some(at) = message.rfind(" at line ") {
            message.truncate(at);
        }
        SceneError {
            line: None,
            key: (path != ".").then_some(path),
            message,
        }
    })
}
