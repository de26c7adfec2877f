//! PlayCanvas's compressed PLY (SuperSplat, splat-transform): splats in
//! chunks of 256, each chunk with the ranges of its positions, log scales
//! and colours, and each splat packed into four `uint`s (position 11-10-11
//! bits, rotation as the smallest three of four 10-bit components plus the
//! largest one's index, log scale 11-10-11, colour and opacity 8-8-8-8),
//! with an optional `sh` element of one byte a coefficient.
//!
//! Decoded exactly as playcanvas/splat-transform's reader does it
//! (`decompress-ply.ts`): the same arithmetic in f64, each value rounded
//! once to f32, into the standard 3DGS columns (`x y z`, `f_dc_*`,
//! `opacity`, `rot_*`, `scale_*`, `f_rest_*`), which are then activated as
//! an uncompressed scene's are.

use meshlight_ply::{
    Column, ElementData, ElementDef, Format, Header, PlyData, PropertyData, PropertyDef, ScalarType,
};
use rayon::prelude::*;

use crate::SplatError;

/// Splats a chunk.
pub const CHUNK: usize = 256;

/// The chunk element's range properties, in splat-transform's order (the
/// colour ranges are optional).
const CHUNK_RANGES: [&str; 12] = [
    "min_x",
    "min_y",
    "min_z",
    "max_x",
    "max_y",
    "max_z",
    "min_scale_x",
    "min_scale_y",
    "min_scale_z",
    "max_scale_x",
    "max_scale_y",
    "max_scale_z",
];
const CHUNK_COLOURS: [&str; 6] = ["min_r", "min_g", "min_b", "max_r", "max_g", "max_b"];
const PACKED: [&str; 4] = [
    "packed_position",
    "packed_rotation",
    "packed_scale",
    "packed_color",
];

/// The SH band 0 constant, as splat-transform writes it.
const SH_C0: f64 = 0.282_094_791_773_878_14;

/// Whether a header declares a compressed splat scene: an element `chunk`
/// and a `vertex` with `packed_position` (the rest is checked when it is
/// read, with an error that names what is wrong).
#[must_use]
pub fn is_compressed(elements: &[ElementDef]) -> bool {
    let has = |name: &str, prop: &str| {
        elements
            .iter()
            .any(|e| e.name == name && e.property_index(prop).is_some())
    };
    has("chunk", "min_x") && has("vertex", "packed_position")
}

/// A compressed scene decoded into the columns of an uncompressed one, in
/// splat-transform's order: x y z, f_dc_0..2, opacity, rot_0..3,
/// scale_0..2, then the sh element's f_rest_k.
#[derive(Debug, Clone, PartialEq)]
pub struct Decompressed {
    /// How many splats.
    pub count: usize,
    /// `(name, values)`, one value a splat.
    pub columns: Vec<(String, Vec<f32>)>,
}

impl Decompressed {
    /// Takes a column out by name (an empty one once taken).
    pub(crate) fn take(&mut self, name: &str) -> Option<Vec<f32>> {
        self.columns
            .iter_mut()
            .find(|(n, _)| n == name)
            .map(|(_, v)| std::mem::take(v))
    }
}

impl Decompressed {
    /// The decoded scene as an uncompressed PLY: one vertex element of
    /// float columns, in splat-transform's order, with `comments`.
    #[must_use]
    pub fn into_ply(self, comments: Vec<String>) -> PlyData {
        let mut header = Header::new(Format::BinaryLittleEndian);
        header.comments = comments;
        let def = ElementDef {
            name: "vertex".into(),
            count: self.count as u64,
            properties: self
                .columns
                .iter()
                .map(|(n, _)| PropertyDef::scalar(n, ScalarType::F32))
                .collect(),
        };
        header.elements.push(def.clone());
        let properties = self
            .columns
            .into_iter()
            .map(|(_, v)| PropertyData::Scalar(Column::F32(v)))
            .collect();
        PlyData {
            header,
            elements: vec![ElementData { def, properties }],
            warnings: Vec::new(),
        }
    }
}

fn bad(what: String) -> SplatError {
    SplatError::Compressed(what)
}

/// Takes the scalar column `prop` of `e`, checking its type.
fn column(e: &mut ElementData, prop: &str, ty: ScalarType) -> Result<Column, SplatError> {
    let name = e.def.name.clone();
    let i = e
        .def
        .property_index(prop)
        .ok_or_else(|| bad(format!("element '{name}' has no property '{prop}'")))?;
    match std::mem::replace(
        &mut e.properties[i],
        PropertyData::Scalar(Column::U8(Vec::new())),
    ) {
        PropertyData::Scalar(c) if c.scalar_type() == ty => Ok(c),
        PropertyData::Scalar(c) => Err(bad(format!(
            "element '{name}' property '{prop}' is {}, not {}",
            c.scalar_type().name(),
            ty.name()
        ))),
        PropertyData::List(_) => Err(bad(format!(
            "element '{name}' property '{prop}' is a list, not {}",
            ty.name()
        ))),
    }
}

fn f32s(e: &mut ElementData, prop: &str) -> Result<Vec<f32>, SplatError> {
    match column(e, prop, ScalarType::F32)? {
        Column::F32(v) => Ok(v),
        _ => unreachable!("column() checked the type"),
    }
}

fn u32s(e: &mut ElementData, prop: &str) -> Result<Vec<u32>, SplatError> {
    match column(e, prop, ScalarType::U32)? {
        Column::U32(v) => Ok(v),
        _ => unreachable!("column() checked the type"),
    }
}

/// `bits` low bits of `v` as a fraction of their largest value.
fn unorm(v: u32, bits: u32) -> f64 {
    let t = (1u32 << bits) - 1;
    f64::from(v & t) / f64::from(t)
}

/// `a + (b - a) t` as splat-transform writes it, in f64.
fn lerp64(a: f32, b: f32, t: f64) -> f64 {
    f64::from(a) * (1.0 - t) + f64::from(b) * t
}

fn lerp(a: f32, b: f32, t: f64) -> f32 {
    lerp64(a, b, t) as f32
}

/// 11-10-11 bits: x in the top 11, y in the middle 10, z in the low 11.
fn unpack_111011(v: u32) -> [f64; 3] {
    [unorm(v >> 21, 11), unorm(v >> 11, 10), unorm(v, 11)]
}

/// The four components (in rot_0..3 order) of a quaternion packed as the
/// largest's index in the top 2 bits and the other three in 10 bits each,
/// scaled by √2 (each lies in ±1/√2).
fn unpack_rotation(v: u32) -> [f64; 4] {
    let norm = 1.0 / (std::f64::consts::SQRT_2 * 0.5);
    let a = (unorm(v >> 20, 10) - 0.5) * norm;
    let b = (unorm(v >> 10, 10) - 0.5) * norm;
    let c = (unorm(v, 10) - 0.5) * norm;
    let m = (1.0 - (a * a + b * b + c * c)).max(0.0).sqrt();
    match v >> 30 {
        0 => [m, a, b, c],
        1 => [a, m, b, c],
        2 => [a, b, m, c],
        _ => [a, b, c, m],
    }
}

/// One SH byte: 0 and 255 are the ends exactly, the rest the middle of
/// their 1/256 step, over [-4, 4].
fn sh_byte(b: u8) -> f32 {
    let n = match b {
        0 => 0.0,
        255 => 1.0,
        _ => (f64::from(b) + 0.5) / 256.0,
    };
    ((n - 0.5) * 8.0) as f32
}

/// Decodes a compressed splat scene ([`is_compressed`]) as splat-transform
/// reads it.
///
/// # Errors
/// [`SplatError::Compressed`] naming what breaks the layout: a missing or
/// mistyped property, a chunk count that is not ceil(splats / 256), an sh
/// element of another size or of a count of no SH degree.
pub fn decompress(mut data: PlyData) -> Result<Decompressed, SplatError> {
    let mut take = |name: &str| {
        data.elements
            .iter()
            .position(|e| e.def.name == name)
            .map(|i| data.elements.swap_remove(i))
    };
    let mut chunk = take("chunk").ok_or_else(|| bad("no element 'chunk'".into()))?;
    let mut vertex = take("vertex").ok_or_else(|| bad("no element 'vertex'".into()))?;
    let sh = take("sh");
    if let Some(other) = data.elements.first() {
        return Err(bad(format!(
            "element '{}' is not part of the compressed layout (chunk, vertex, sh)",
            other.def.name
        )));
    }
    drop(data);
    let n = vertex.def.count as usize;
    let chunks = chunk.def.count as usize;
    if n.div_ceil(CHUNK) != chunks {
        return Err(bad(format!(
            "element 'chunk' has {chunks} rows, but {n} splats make {} chunks of {CHUNK}",
            n.div_ceil(CHUNK)
        )));
    }
    let ranges = CHUNK_RANGES
        .iter()
        .map(|p| f32s(&mut chunk, p))
        .collect::<Result<Vec<_>, _>>()?;
    let colours = if chunk.def.property_index("min_r").is_some() {
        Some(
            CHUNK_COLOURS
                .iter()
                .map(|p| f32s(&mut chunk, p))
                .collect::<Result<Vec<_>, _>>()?,
        )
    } else {
        None
    };
    let [pos, rot, scale, colour] = PACKED.map(|p| u32s(&mut vertex, p));
    let (pos, rot, scale, colour) = (pos?, rot?, scale?, colour?);
    drop(vertex);

    // Each output column on all cores, straight from the packed words (no
    // table of rows in between).
    const OUT: [&str; 14] = [
        "x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "rot_0", "rot_1", "rot_2", "rot_3",
        "scale_0", "scale_1", "scale_2",
    ];
    let value = |k: usize, i: usize| -> f32 {
        let ci = i / CHUNK;
        let r = |a: usize| ranges[a][ci];
        match k {
            0..=2 => lerp(r(k), r(3 + k), unpack_111011(pos[i])[k]),
            3..=5 => {
                let a = k - 3;
                let c = unorm(colour[i] >> (24 - 8 * a), 8);
                let v = match &colours {
                    // Not rounded to f32 before the SH constant.
                    Some(cr) => lerp64(cr[a][ci], cr[3 + a][ci], c),
                    None => c,
                };
                ((v - 0.5) / SH_C0) as f32
            }
            6 => (-(1.0 / unorm(colour[i], 8) - 1.0).ln()) as f32,
            7..=10 => unpack_rotation(rot[i])[k - 7] as f32,
            _ => {
                let a = k - 11;
                lerp(r(6 + a), r(9 + a), unpack_111011(scale[i])[a])
            }
        }
    };
    let mut columns: Vec<(String, Vec<f32>)> = OUT
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let v = (0..n).into_par_iter().map(|i| value(k, i)).collect();
            ((*name).to_owned(), v)
        })
        .collect();
    drop((pos, rot, scale, colour));

    if let Some(mut sh) = sh {
        if sh.def.count as usize != n {
            return Err(bad(format!(
                "element 'sh' has {} rows, element 'vertex' {n}",
                sh.def.count
            )));
        }
        let k = sh.def.properties.len();
        if crate::degree_of_rest(k).is_none() {
            return Err(SplatError::RestCount(k));
        }
        for j in 0..k {
            let name = format!("f_rest_{j}");
            let Column::U8(bytes) = column(&mut sh, &name, ScalarType::U8)? else {
                unreachable!("column() checked the type")
            };
            columns.push((name, bytes.par_iter().map(|&b| sh_byte(b)).collect()));
        }
    }
    Ok(Decompressed { count: n, columns })
}
