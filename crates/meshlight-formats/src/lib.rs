//! The mesh formats besides PLY: OBJ (with its MTL), STL (binary and ascii),
//! OFF (with its colour, normal, 4-D and binary variants) and glTF 2.0
//! (`.gltf` and `.glb`), read into the
//! PLY crate's mesh view ([`PlyMesh`]) so that every stage after the reader
//! treats them as it treats a PLY file.
//!
//! [`detect`] chooses the format by content first and by the name's
//! extension second; [`read_mesh`] reads any of them. A foreign file comes
//! with a [`Header`] made for it that describes its mesh view as PLY would
//! (so `info` and `convert` need no second path), and with the lines that
//! belong to its format ([`Loaded::details`]).

use std::fmt;

use meshlight_ply::{
    ElementDef, Header, PlyMesh, PropertyDef, PropertyType, ReadOptions, ScalarType, Spelling,
    Warning,
};

mod gltf;
mod obj;
mod off;
mod stl;
pub mod texture;
mod weld;
mod write;

pub use stl::weld;
pub use write::{Dropped, Mtl, WriteOptions, write_mesh};

/// A mesh file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// Stanford PLY (ascii or binary).
    Ply,
    /// Wavefront OBJ, with its MTL.
    Obj,
    /// STL, binary or ascii.
    Stl,
    /// Geomview OFF and its variants.
    Off,
    /// glTF 2.0, JSON (`.gltf`) or binary (`.glb`).
    Gltf,
}

impl Format {
    /// The format's usual name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Format::Ply => "PLY",
            Format::Obj => "OBJ",
            Format::Stl => "STL",
            Format::Off => "OFF",
            Format::Gltf => "glTF",
        }
    }

    /// The format a file name's extension names, if any.
    #[must_use]
    pub fn from_extension(name: &str) -> Option<Format> {
        let ext = name.rsplit_once('.')?.1.to_ascii_lowercase();
        Some(match ext.as_str() {
            "ply" => Format::Ply,
            "obj" => Format::Obj,
            "stl" => Format::Stl,
            "off" => Format::Off,
            "gltf" | "glb" => Format::Gltf,
            _ => return None,
        })
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The format of `bytes`: by content where the content says (a PLY or OFF
/// magic line, an STL whose size matches its facet count, ascii STL's
/// `solid`, OBJ's statements), else by the extension of `name`, else PLY
/// (whose reader then says what is wrong).
#[must_use]
pub fn detect(bytes: &[u8], name: Option<&str>) -> Format {
    let by_name = name.and_then(Format::from_extension);
    let start = trim_start(bytes);
    if start.starts_with(b"ply") && matches!(start.get(3), Some(b'\n' | b'\r')) {
        return Format::Ply;
    }
    if off::is_off(start) {
        return Format::Off;
    }
    if bytes.starts_with(b"glTF") || gltf::is_gltf_json(start) {
        return Format::Gltf;
    }
    if stl::is_binary(bytes) {
        return Format::Stl;
    }
    if start.starts_with(b"solid")
        && start
            .get(5)
            .is_none_or(|c| c.is_ascii_whitespace() || *c == 0)
    {
        // An OBJ or OFF file never starts so; ascii, or a binary STL of the
        // wrong size (the reader tells them apart).
        return Format::Stl;
    }
    if by_name.is_none() && obj::looks_like_obj(start) {
        return Format::Obj;
    }
    // A binary STL whose size is wrong is still an STL when its name says so
    // (the reader reports the truncation).
    by_name.unwrap_or(Format::Ply)
}

fn trim_start(b: &[u8]) -> &[u8] {
    let n = b.iter().take_while(|c| c.is_ascii_whitespace()).count();
    &b[n..]
}

/// Reads the files a model names beside itself (an OBJ's MTL and textures):
/// given the name as the model spells it, the bytes, or why not.
pub type SideFiles<'a> = &'a dyn Fn(&str) -> std::io::Result<Vec<u8>>;

/// A side-file reader that finds nothing (for bytes with no folder).
pub fn no_side_files(name: &str) -> std::io::Result<Vec<u8>> {
    Err(std::io::Error::new(
        std::io::ErrorKind::NotFound,
        format!("{name}: no folder to look in"),
    ))
}

/// A mesh read from any format.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The format it was read as.
    pub format: Format,
    /// A PLY file's header; for another format, a header made for the mesh
    /// view (a `vertex` and a `face` element with the properties it has).
    pub header: Header,
    /// The mesh view.
    pub mesh: PlyMesh,
    /// The PLY reader's warnings (none for another format).
    pub warnings: Vec<Warning>,
    /// Another format's warnings, in words (a missing MTL, say); strict
    /// mode makes the first an error.
    pub notes: Vec<String>,
    /// What the file holds and meshlight does not draw (a glTF's cameras,
    /// animations, textures), in words: notes that strict mode lets be.
    pub left_out: Vec<String>,
    /// The lines `info` adds for the format: (what, value) pairs such as
    /// ("solids", "2") or ("materials", "red, blue").
    pub details: Vec<(String, String)>,
}

/// Where in a foreign file an error is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// A 1-based line of a text file.
    Line(u64),
    /// A byte offset into a binary file.
    Offset(u64),
    /// The file as a whole.
    File,
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Line(l) => write!(f, "line {l}: "),
            Place::Offset(o) => write!(f, "byte {o}: "),
            Place::File => Ok(()),
        }
    }
}

/// An error reading a file of another format than PLY.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ForeignError {
    /// The format it was read as.
    pub format: Format,
    /// The file's name, once known.
    pub path: Option<String>,
    /// Where the problem is.
    pub place: Place,
    /// What is wrong.
    pub message: String,
}

impl ForeignError {
    pub(crate) fn new(format: Format, place: Place, message: impl Into<String>) -> ForeignError {
        ForeignError {
            format,
            path: None,
            place,
            message: message.into(),
        }
    }
}

impl fmt::Display for ForeignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "{p}: ")?;
        }
        write!(f, "{}{} ({})", self.place, self.message, self.format)
    }
}

impl std::error::Error for ForeignError {}

/// An error from [`read_mesh`].
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The PLY reader's error.
    #[error(transparent)]
    Ply(meshlight_ply::Error),
    /// Another format's.
    #[error("{0}")]
    Foreign(Box<ForeignError>),
}

impl Error {
    /// The error with the file's name, for the message.
    #[must_use]
    pub fn with_path(self, path: &str) -> Error {
        match self {
            Error::Ply(e) => Error::Ply(e.with_path(path)),
            Error::Foreign(mut e) => {
                e.path = Some(path.to_string());
                Error::Foreign(e)
            }
        }
    }
}

impl From<meshlight_ply::Error> for Error {
    fn from(e: meshlight_ply::Error) -> Error {
        Error::Ply(e)
    }
}

impl From<ForeignError> for Error {
    fn from(e: ForeignError) -> Error {
        Error::Foreign(Box::new(e))
    }
}

/// Reads `bytes` as the mesh of whatever format [`detect`] finds, `name`
/// being the file's name (for its extension, and to say where an error
/// is) and `side` the reader of the files it names beside itself.
///
/// `opts` applies to PLY (strictness, progress, page release); the other
/// readers take only its strictness, which turns their notes into errors.
///
/// # Errors
/// The format's reader's, naming the file when `name` is given.
pub fn read_mesh(
    bytes: &[u8],
    name: Option<&str>,
    side: SideFiles<'_>,
    opts: &ReadOptions<'_>,
) -> Result<Loaded, Error> {
    let format = detect(bytes, name);
    let named = |e: Error| match name {
        Some(n) => e.with_path(n),
        None => e,
    };
    let read = match format {
        Format::Ply => {
            // MeshLab's per-corner texture coordinates (a face `texcoord`
            // list) are in the rest of the face element.
            let corners = meshlight_ply::read_header(bytes, opts)
                .is_ok_and(|(h, _)| face_texcoord(&h) && ply_texture_files(&h).next().is_some());
            let (header, mut mesh, rest, warnings) = if corners {
                meshlight_ply::read_mesh_with_rest(bytes, opts).map_err(|e| named(Error::Ply(e)))?
            } else {
                let (h, m, w) =
                    meshlight_ply::read_mesh(bytes, opts).map_err(|e| named(Error::Ply(e)))?;
                (h, m, meshlight_ply::MeshRest::default(), w)
            };
            let mut notes = Vec::new();
            let mut left_out = Vec::new();
            let mut details = Vec::new();
            ply_textures(
                &header,
                &mut mesh,
                rest.face.as_ref(),
                side,
                &mut notes,
                &mut left_out,
                &mut details,
            );
            return Ok(Loaded {
                format,
                header,
                mesh,
                warnings,
                notes,
                left_out,
                details,
            });
        }
        Format::Obj => obj::read(bytes, side),
        Format::Stl => stl::read(bytes),
        Format::Off => off::read(bytes),
        Format::Gltf => gltf::read(bytes, side),
    };
    let mut loaded = read.map_err(|e| named(e.into()))?;
    if opts.strict
        && let Some(n) = loaded.notes.first()
    {
        return Err(named(
            ForeignError::new(format, Place::File, format!("{n} (strict)")).into(),
        ));
    }
    loaded.header = header_for(format, &loaded.mesh);
    Ok(loaded)
}

/// A PLY header that describes `mesh` (binary little-endian, float
/// positions, normals and uvs, uchar colours, int indices), with a comment
/// naming the source format.
#[must_use]
pub fn header_for(format: Format, mesh: &PlyMesh) -> Header {
    let scalar = |name: &str, ty: ScalarType| PropertyDef {
        name: name.into(),
        ty: PropertyType::Scalar(ty),
        spelling: Spelling::default(),
    };
    let mut vertex = vec![
        scalar("x", ScalarType::F32),
        scalar("y", ScalarType::F32),
        scalar("z", ScalarType::F32),
    ];
    if mesh.normals.is_some() {
        vertex.extend(["nx", "ny", "nz"].map(|n| scalar(n, ScalarType::F32)));
    }
    if mesh.colors.is_some() {
        vertex.extend(["red", "green", "blue", "alpha"].map(|n| scalar(n, ScalarType::U8)));
    }
    if mesh.uvs.is_some() {
        vertex.extend(["u", "v"].map(|n| scalar(n, ScalarType::F32)));
    }
    let mut h = Header::new(meshlight_ply::Format::BinaryLittleEndian);
    h.comments.push(format!("read from {format} by meshlight"));
    // An OBJ's one texture file, named as the OBJ's material did (relative
    // to its folder), so that a PLY written from it keeps its texture.
    // Several need a face's texnumber, which the mesh view does not carry.
    if format == Format::Obj
        && let [image] = mesh.textures.images.as_slice()
        && mesh.uvs.is_some()
    {
        h.comments.push(format!("TextureFile {}", image.name));
    }
    h.elements.push(ElementDef {
        name: "vertex".into(),
        count: mesh.positions.len() as u64,
        properties: vertex,
    });
    if !mesh.faces.is_empty() {
        let mut face = vec![PropertyDef {
            name: "vertex_indices".into(),
            ty: PropertyType::List {
                count: ScalarType::U8,
                item: ScalarType::I32,
            },
            spelling: Spelling::default(),
        }];
        if mesh.face_colors.is_some() {
            face.extend(["red", "green", "blue", "alpha"].map(|n| scalar(n, ScalarType::U8)));
        }
        h.elements.push(ElementDef {
            name: "face".into(),
            count: mesh.faces.len() as u64,
            properties: face,
        });
    }
    h
}

/// A foreign file's result before its header is made.
pub(crate) fn loaded(format: Format, mesh: PlyMesh) -> Loaded {
    Loaded {
        format,
        header: Header::new(meshlight_ply::Format::BinaryLittleEndian),
        mesh,
        warnings: Vec::new(),
        notes: Vec::new(),
        left_out: Vec::new(),
        details: Vec::new(),
    }
}

/// Reads the textures a PLY header names (`comment TextureFile`) through
/// `side` into `mesh`, for a caller that read the PLY itself (`face`: the
/// rest of its face element, for `texcoord` lists and `texnumber`): what
/// could not be read or is not drawn, in words.
pub fn read_ply_textures(
    header: &Header,
    mesh: &mut PlyMesh,
    face: Option<&meshlight_ply::ElementData>,
    side: SideFiles<'_>,
) -> Vec<String> {
    let (mut notes, mut left_out, mut details) = (Vec::new(), Vec::new(), Vec::new());
    ply_textures(
        header,
        mesh,
        face,
        side,
        &mut notes,
        &mut left_out,
        &mut details,
    );
    notes.extend(left_out);
    notes
}

/// The side files a model names, as it spells them, found without reading
/// it whole: an OBJ's `mtllib` libraries, an MTL's `map_Kd` images, a
/// glTF's external buffers and images (percent-decoded, `data:` URIs left
/// out), a PLY's `comment TextureFile`. For a reader that must fetch them
/// before the model is read (a page that opened a model by URL); an MTL's
/// images are named by calling this on the MTL's bytes (`name` ending in
/// `.mtl`).
#[must_use]
pub fn side_names(bytes: &[u8], name: Option<&str>) -> Vec<String> {
    let mtl = name.is_some_and(|n| n.to_ascii_lowercase().ends_with(".mtl"));
    if mtl {
        return obj::mtl_texture_names(bytes);
    }
    match detect(bytes, name) {
        Format::Obj => obj::library_names(bytes),
        Format::Gltf => gltf::side_names(bytes),
        Format::Ply => meshlight_ply::read_header(bytes, &ReadOptions::new())
            .map(|(h, _)| ply_texture_files(&h).map(str::to_owned).collect())
            .unwrap_or_default(),
        Format::Stl | Format::Off => Vec::new(),
    }
}

/// Whether a PLY header names a texture (`comment TextureFile`): such a
/// file is read through [`read_mesh`], which reads the texture beside it.
#[must_use]
pub fn names_textures(header: &Header) -> bool {
    ply_texture_files(header).next().is_some()
}

/// The files a PLY header's `comment TextureFile NAME` lines name.
fn ply_texture_files(header: &Header) -> impl Iterator<Item = &str> {
    header.comments.iter().filter_map(|c| {
        let c = c.trim_start();
        let (key, rest) = c.split_at_checked(11)?;
        key.eq_ignore_ascii_case("texturefile")
            .then(|| rest.trim())
            .filter(|r| !r.is_empty())
    })
}

/// Whether a PLY's face element has a `texcoord` list.
fn face_texcoord(header: &Header) -> bool {
    header
        .elements
        .iter()
        .filter(|e| e.name == "face")
        .any(|f| f.properties.iter().any(|p| p.name == "texcoord"))
}

/// A PLY's `comment TextureFile NAME` (MeshLab's, and most scanners'),
/// read beside the file, on the vertices' texture coordinates or the
/// faces' `texcoord` lists (`face`: the rest of the face element), each
/// face's `texnumber` choosing among several files.
fn ply_textures(
    header: &Header,
    mesh: &mut PlyMesh,
    face: Option<&meshlight_ply::ElementData>,
    side: SideFiles<'_>,
    notes: &mut Vec<String>,
    left_out: &mut Vec<String>,
    details: &mut Vec<(String, String)>,
) {
    let files: Vec<&str> = ply_texture_files(header).collect();
    if files.is_empty() {
        return;
    }
    details.push(("textures".into(), obj::list(&files)));
    if mesh.uvs.is_none() {
        let why = match face.map(|f| corner_uvs(f, &mesh.faces)) {
            Some(Ok(c)) => {
                mesh.textures.corner_uvs = Some(c);
                None
            }
            Some(Err(why)) => Some(why),
            None if face_texcoord(header) => {
                Some("per-face texture coordinates (texcoord) are not read here".to_owned())
            }
            None => Some("the vertices have no texture coordinates".to_owned()),
        };
        if let Some(why) = why {
            left_out.push(format!("texture {}: {why}", files[0]));
            return;
        }
    }
    // Each face's file: its texnumber, where there is one.
    let texnumber: Option<Vec<u32>> = match face.and_then(|f| f.property("texnumber")) {
        Some(meshlight_ply::PropertyData::Scalar(c)) if c.len() == mesh.faces.len() => Some(
            (0..c.len())
                .map(|i| {
                    let v = c.get_f64(i);
                    if v >= 0.0 && v < files.len() as f64 {
                        v as u32
                    } else {
                        meshlight_ply::Textures::NONE
                    }
                })
                .collect(),
        ),
        _ => None,
    };
    let wanted: Vec<usize> = match &texnumber {
        Some(t) => (0..files.len())
            .filter(|k| t.contains(&(*k as u32)))
            .collect(),
        None => {
            if files.len() > 1 {
                left_out.push(format!(
                    "{} texture files and no face texnumber; only the first, {}, is drawn",
                    files.len(),
                    files[0]
                ));
            }
            vec![0]
        }
    };
    // Each file the faces use, read once; a face whose file cannot be read
    // is untextured.
    let mut index = vec![meshlight_ply::Textures::NONE; files.len()];
    for k in wanted {
        if let Some(t) = texture::load(files[k], side, true, notes) {
            index[k] = mesh.textures.images.len() as u32;
            mesh.textures.images.push(t);
        }
    }
    if mesh.textures.images.is_empty() {
        mesh.textures = meshlight_ply::Textures::default();
        return;
    }
    mesh.textures.per_face = Some(match texnumber {
        Some(t) => t
            .iter()
            .map(|&k| {
                index
                    .get(k as usize)
                    .copied()
                    .unwrap_or(meshlight_ply::Textures::NONE)
            })
            .collect(),
        None => vec![index[0]; mesh.faces.len()],
    });
}

/// A face element's `texcoord` lists as one uv per face corner, in the
/// order of the faces' indices; why not, in words, when a list does not
/// hold two values per corner.
fn corner_uvs(
    face: &meshlight_ply::ElementData,
    faces: &meshlight_ply::Faces,
) -> Result<Vec<[f32; 2]>, String> {
    let Some(meshlight_ply::PropertyData::List(list)) = face.property("texcoord") else {
        return Err("the faces have no texcoord list".into());
    };
    if list.rows != faces.len() {
        return Err(format!(
            "{} texcoord rows for {} faces",
            list.rows,
            faces.len()
        ));
    }
    let mut out = Vec::new();
    for f in 0..faces.len() {
        let corners = faces.face(f).len();
        let r = list.row_range(f);
        if r.len() != 2 * corners {
            return Err(format!(
                "face {f} has {corners} corners and {} texcoord values",
                r.len()
            ));
        }
        for k in (r.start..r.end).step_by(2) {
            out.push([
                list.values.get_f64(k) as f32,
                list.values.get_f64(k + 1) as f32,
            ]);
        }
    }
    Ok(out)
}

/// A colour in 0..=1 as a byte, rounded.
pub(crate) fn unit_to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The side-file reader for a model at `path`: a name is read from the
/// model's folder, as written and then with `\` read as `/` (OBJ files
/// written on Windows spell their MTL and texture paths so).
pub fn beside(path: &std::path::Path) -> impl Fn(&str) -> std::io::Result<Vec<u8>> + use<> {
    let dir = path
        .parent()
        .map(std::path::Path::to_path_buf)
        .unwrap_or_default();
    move |name: &str| {
        let first = std::fs::read(dir.join(name));
        match first {
            Err(e) if name.contains('\\') => {
                std::fs::read(dir.join(name.replace('\\', "/"))).map_err(|_| e)
            }
            other => other,
        }
    }
}
