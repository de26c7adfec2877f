//! The flags' shared types and parsers, and the usage error (exit 2).

use clap::ValueEnum;
use meshlight_ply::Format;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum FormatArg {
    Ascii,
    #[value(name = "binary_little_endian", alias = "binary-little-endian")]
    BinaryLittleEndian,
    #[value(name = "binary_big_endian", alias = "binary-big-endian")]
    BinaryBigEndian,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Format {
        match f {
            FormatArg::Ascii => Format::Ascii,
            FormatArg::BinaryLittleEndian => Format::BinaryLittleEndian,
            FormatArg::BinaryBigEndian => Format::BinaryBigEndian,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum ShadingArg {
    Flat,
    Gouraud,
    Phong,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum SpecularArg {
    Phong,
    #[value(name = "blinn-phong", alias = "blinn")]
    BlinnPhong,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum OrientArg {
    Auto,
    Keep,
}

impl From<OrientArg> for meshlight_scene::OrientKind {
    fn from(o: OrientArg) -> meshlight_scene::OrientKind {
        match o {
            OrientArg::Auto => meshlight_scene::OrientKind::Auto,
            OrientArg::Keep => meshlight_scene::OrientKind::Keep,
        }
    }
}

/// An up axis: +x, -x, +y, -y, +z or -z.
pub(crate) fn parse_up(s: &str) -> Result<[f32; 3], String> {
    meshlight_scene::up_axis(s)
        .ok_or_else(|| format!("expected one of +x, -x, +y, -y, +z, -z, got {s:?}"))
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum ProjectionArg {
    Perspective,
    Orthographic,
}

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, like 1280x960, got {s:?}"))?;
    let num = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| (1..=16384).contains(&n))
            .ok_or_else(|| format!("{v:?} is not a size from 1 to 16384"))
    };
    Ok((num(w)?, num(h)?))
}

/// A number, for the range parsers below.
pub(crate) fn parse_number(s: &str) -> Result<f32, String> {
    s.trim()
        .parse::<f32>()
        .map_err(|_| format!("expected a number, got {s:?}"))
}

/// A finite number (an angle): out-of-range flag values are usage errors,
/// exit 2, like every other flag clap refuses.
pub(crate) fn parse_finite(s: &str) -> Result<f32, String> {
    let v = parse_number(s)?;
    v.is_finite()
        .then_some(v)
        .ok_or_else(|| format!("must be a finite number, got {s:?}"))
}

/// An angle of 0 to 180 degrees (a crease).
pub(crate) fn parse_angle(s: &str) -> Result<f32, String> {
    let v = parse_number(s)?;
    (0.0..=180.0)
        .contains(&v)
        .then_some(v)
        .ok_or_else(|| format!("must be 0 to 180 degrees, got {s:?}"))
}

/// A positive finite number (gamma).
pub(crate) fn parse_positive(s: &str) -> Result<f32, String> {
    let v = parse_number(s)?;
    (v > 0.0 && v.is_finite())
        .then_some(v)
        .ok_or_else(|| format!("must be a positive number, got {s:?}"))
}

/// A splat diameter: above 0 and at most 256 pixels (the scene's rule).
pub(crate) fn parse_point_size(s: &str) -> Result<f32, String> {
    let v = parse_number(s)?;
    (v > 0.0 && v <= 256.0)
        .then_some(v)
        .ok_or_else(|| format!("must be a number of pixels above 0 and at most 256, got {s:?}"))
}

pub(crate) fn parse_rgb(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let [r, g, b] = parts.as_slice() else {
        return Err(format!("expected R,G,B like 0.1,0.1,0.12, got {s:?}"));
    };
    let num = |v: &str| {
        v.trim()
            .parse::<f32>()
            .ok()
            .filter(|x| (0.0..=1.0).contains(x))
            .ok_or_else(|| format!("{v:?} is not a number from 0 to 1"))
    };
    Ok([num(r)?, num(g)?, num(b)?])
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Example {
    /// The lecture's cube: 8 vertices, 6 quads.
    Cube,
}

/// A usage error found after parsing (flags that do not go together):
/// exit 2, like the ones clap finds.
#[derive(Debug)]
pub(crate) struct Usage(pub(crate) String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// The flags `render` and `view` share: how the mesh is loaded, lit and
/// stood up.
#[derive(clap::Args)]
pub(crate) struct Shared {
    /// Orientation at load: auto (the default) makes the winding consistent
    /// in every piece and turns each piece outwards; keep draws the
    /// file's winding as it is.
    #[arg(long, value_enum)]
    pub(crate) orient: Option<OrientArg>,
    /// Which axis of the file points up: +x, -x, +y, -y, +z or -z (Z-up
    /// is what most scanners and CAD tools write). The orbit turns around it.
    #[arg(long, value_parser = parse_up, value_name = "AXIS", allow_hyphen_values = true)]
    pub(crate) up: Option<[f32; 3]>,
    /// Treat every PLY warning as an error.
    #[arg(long)]
    pub(crate) strict: bool,
    /// Every light casts shadows (shadow maps; an extension of the
    /// lecture's local model: each light's diffuse and specular terms
    /// are scaled by its visibility), with the CPU rasterizer, --gpu and in
    /// the window (whose panel has a checkbox per light).
    #[arg(long)]
    pub(crate) shadows: bool,
    /// A ground plane under the model, across the up axis, which
    /// receives shadows (its colour: the scene's ground_color, else the
    /// material's; the window's panel toggles it).
    #[arg(long)]
    pub(crate) ground: bool,
    /// Eye-dome lighting of points: shades each pixel from the depths of
    /// its neighbours, so near and far separate. auto (the default): on
    /// for points drawn unlit (a cloud without normals); on: every point
    /// cloud; off. Strength and radius: the scene's edl_strength and
    /// edl_radius.
    #[arg(long, value_enum, value_name = "WHEN")]
    pub(crate) edl: Option<EdlArg>,
    /// The file's texture (an OBJ's map_Kd, a glTF's base colour texture,
    /// a PLY's TextureFile comment) as ρd on the faces it covers, sampled
    /// trilinearly from its mipmaps: on (the default) or off (the scene's
    /// `[material] texture`).
    #[arg(long, value_enum, value_name = "ON_OFF")]
    pub(crate) texture: Option<OnOff>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum OnOff {
    On,
    Off,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum EdlArg {
    Auto,
    On,
    Off,
}

impl From<EdlArg> for meshlight_scene::Auto {
    fn from(e: EdlArg) -> meshlight_scene::Auto {
        match e {
            EdlArg::Auto => meshlight_scene::Auto::Auto,
            EdlArg::On => meshlight_scene::Auto::On,
            EdlArg::Off => meshlight_scene::Auto::Off,
        }
    }
}

impl Shared {
    /// These flags as render flags, the others unset.
    pub(crate) fn flags(&self) -> meshlight_scene::RenderFlags {
        meshlight_scene::RenderFlags {
            orient: self.orient.map(Into::into),
            up: self.up,
            shadows: self.shadows.then_some(true),
            ground: self.ground.then_some(true),
            edl: self.edl.map(Into::into),
            texture: self.texture.map(|t| t == OnOff::On),
            ..Default::default()
        }
    }
}
