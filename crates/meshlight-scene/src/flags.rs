//! The render settings a person types: the `meshlight render` flags and
//! Python's keyword overrides, one struct with one rule for laying them
//! over a scene, so that both front ends give the same scene for the same
//! words.

use serde::Deserialize;
use serde::de::Deserializer;

use crate::{
    Auto, OrientKind, PrimitiveKind, ProjectionKind, Rgb, Scene, SceneError, ShadingKind,
    SpecularKind, WeightingKind,
};

/// Which vertex normals to draw with (`--normals`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NormalsFlag {
    /// The file's own; computed smooth ones when it has faces and none,
    /// and never estimated.
    Keep,
    /// Recomputed from the faces (split at the crease).
    Smooth,
    /// One normal per face.
    Flat,
    /// None: each face lit with its own (flat shading).
    None,
    /// Estimated from each vertex's nearest neighbours.
    Estimate,
}

/// Every render flag, each `None` when not given. The names are the
/// flags' (`--point-size` is `point_size`); `size` is `width` and `height`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderFlags {
    /// `--size`'s width, pixels.
    pub width: Option<u32>,
    /// `--size`'s height, pixels.
    pub height: Option<u32>,
    /// `--shading`.
    pub shading: Option<ShadingKind>,
    /// `--specular`: the specular model.
    pub specular: Option<SpecularKind>,
    /// `--projection`.
    pub projection: Option<ProjectionKind>,
    /// `--azimuth`, degrees.
    pub azimuth: Option<f32>,
    /// `--elevation`, degrees.
    pub elevation: Option<f32>,
    /// The vertical field of view, degrees (Python only).
    pub fov_y: Option<f32>,
    /// `--background`, linear RGB.
    pub background: Option<Rgb>,
    /// `--samples` per axis.
    pub samples: Option<u32>,
    /// `--gamma`.
    pub gamma: Option<f32>,
    /// `--normals`.
    pub normals: Option<NormalsFlag>,
    /// `--weighting`.
    pub weighting: Option<WeightingKind>,
    /// `--crease`, degrees.
    pub crease: Option<f32>,
    /// `--neighbours` for estimation.
    pub neighbours: Option<u32>,
    /// `true`: draw the vertices as points; `false`: as the file says (auto).
    pub points: Option<bool>,
    /// `--point-size`, pixels.
    pub point_size: Option<f32>,
    /// `--orient`.
    pub orient: Option<OrientKind>,
    /// `--up`: a vector or an axis ("+z").
    #[serde(default, deserialize_with = "some_up")]
    pub up: Option<[f32; 3]>,
    /// `true`: every light casts shadows; `false`: none does.
    pub shadows: Option<bool>,
    /// `--ground`.
    pub ground: Option<bool>,
    /// The ground's colour (Python only).
    pub ground_color: Option<Rgb>,
    /// Shadow maps' side, texels (Python only).
    pub shadow_map_size: Option<u32>,
    /// The shadow filter's radius, texels (Python only).
    pub shadow_softness: Option<u32>,
    /// The shadow bias, texels (Python only).
    pub shadow_bias: Option<f32>,
    /// `--edl`: eye-dome lighting of points ("auto", on or off).
    pub edl: Option<Auto>,
    /// `--texture`: the file's textures as ρ_d (on or off: `true`,
    /// `false`, `"on"` or `"off"`).
    #[serde(default, deserialize_with = "on_off")]
    pub texture: Option<bool>,
}

/// `*dst = v` when a value was given.
fn set<T>(dst: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *dst = v;
    }
}

/// `true`, `false`, `"on"` or `"off"`, as the CLI's `on|off` flags take.
fn on_off<'de, D: Deserializer<'de>>(d: D) -> Result<Option<bool>, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = Option<bool>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("true, false, \"on\" or \"off\"")
        }
        fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<Option<bool>, E> {
            Ok(Some(v))
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Option<bool>, E> {
            match v {
                "on" => Ok(Some(true)),
                "off" => Ok(Some(false)),
                _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
            }
        }
    }
    d.deserialize_any(V)
}

fn some_up<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f32; 3]>, D::Error> {
    crate::up_vector(d).map(Some)
}

impl RenderFlags {
    /// The flags from JSON (Python's keywords), a wrong type or an unknown
    /// name reported with the keyword it is under.
    ///
    /// # Errors
    /// The keyword and what was wrong with it.
    pub fn from_json(text: &str) -> Result<RenderFlags, SceneError> {
        crate::from_json_named(text)
    }

    /// Lays the flags over `scene`, as `meshlight render` does: a weighting
    /// or a crease without `normals` means recomputed normals, `normals =
    /// flat` a crease of 0, `normals = none` flat shading.
    ///
    /// # Errors
    /// Flags that do not go together (`normals = none` with Gouraud or
    /// Phong shading), in words; the caller's range checks come after, from
    /// [`Scene::validate`].
    pub fn apply(&self, sc: &mut Scene) -> Result<(), String> {
        set(&mut sc.render.width, self.width);
        set(&mut sc.render.height, self.height);
        set(&mut sc.render.shading, self.shading);
        set(&mut sc.render.specular_model, self.specular);
        set(&mut sc.camera.projection, self.projection);
        set(&mut sc.camera.azimuth, self.azimuth);
        set(&mut sc.camera.elevation, self.elevation);
        set(&mut sc.camera.fov_y, self.fov_y);
        set(&mut sc.render.background, self.background);
        set(&mut sc.render.samples, self.samples);
        set(&mut sc.render.gamma, self.gamma);
        set(&mut sc.camera.up, self.up);
        set(&mut sc.normals.orient, self.orient);
        set(&mut sc.render.ground, self.ground);
        set(&mut sc.render.shadow_map_size, self.shadow_map_size);
        set(&mut sc.render.shadow_softness, self.shadow_softness);
        set(&mut sc.render.edl, self.edl);
        set(&mut sc.material.texture, self.texture);
        if self.ground_color.is_some() {
            sc.render.ground_color = self.ground_color;
        }
        if self.shadow_bias.is_some() {
            sc.render.shadow_bias = self.shadow_bias;
        }
        if let Some(on) = self.shadows {
            let mut lights = sc.light_sections();
            for l in &mut lights {
                l.shadows = on;
            }
            sc.lights = Some(lights);
        }
        match self.normals {
            None => {}
            // The file's normals, or none: never estimated.
            Some(NormalsFlag::Keep) => sc.normals.estimate = Auto::Off,
            Some(NormalsFlag::Smooth) => sc.normals.recompute = true,
            Some(NormalsFlag::Flat) => {
                sc.normals.recompute = true;
                sc.normals.crease = 0.0;
            }
            Some(NormalsFlag::Estimate) => sc.normals.estimate = Auto::On,
            Some(NormalsFlag::None) => {
                if self.shading.is_some_and(|s| s != ShadingKind::Flat) {
                    return Err("normals \"none\" leaves Gouraud and Phong shading no vertex normals to interpolate: use shading \"flat\", or other normals".into());
                }
                sc.render.shading = ShadingKind::Flat;
            }
        }
        if let Some(w) = self.weighting {
            sc.normals.weighting = w;
            // Asking for a weighting means computing normals.
            sc.normals.recompute |= self.normals.is_none();
        }
        if let Some(c) = self.crease {
            sc.normals.crease = c;
            // Asking for a crease means computing normals.
            sc.normals.recompute |= self.normals.is_none();
        }
        set(&mut sc.normals.neighbours, self.neighbours);
        if let Some(p) = self.points {
            sc.render.primitive = if p {
                PrimitiveKind::Points
            } else {
                PrimitiveKind::Auto
            };
        }
        if self.point_size.is_some() {
            sc.render.point_size = self.point_size;
        }
        Ok(())
    }
}
