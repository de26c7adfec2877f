//! What the commands share: their input (a file or the example), reading
//! it with a progress bar, the scene, the prepared mesh, and where output
//! may go.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use meshlight_ply::{FileBytes, ReadOptions};

use crate::args::*;
use crate::timings::Timings;

/// The lecture's cube: 8 vertices and 6 quads, built into the binary.
pub(crate) const EXAMPLE_CUBE: &[u8] = include_bytes!("../../../testdata/ply/lecture_cube.ply");

/// `-o -`: the output is stdout.
pub(crate) fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Writes bytes to stdout (`-o -`), all of them or an error.
pub(crate) fn write_stdout(
    write: impl FnOnce(&mut dyn std::io::Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    use std::io::Write;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::with_capacity(1 << 20, stdout.lock());
    write(&mut out)?;
    out.flush().context("writing to stdout")
}

/// Input bytes with a display name.
pub(crate) struct Input {
    pub(crate) name: String,
    pub(crate) bytes: InputBytes,
    /// The file, for the files it names beside itself (an OBJ's MTL).
    pub(crate) path: Option<PathBuf>,
}

pub(crate) enum InputBytes {
    File(FileBytes),
    Static(&'static [u8]),
}

impl Input {
    fn release(&self, start: usize, end: usize) {
        if let InputBytes::File(f) = &self.bytes {
            f.release(start, end);
        }
    }

    /// Reads `bytes` as a mesh of any format (`meshlight_formats`).
    pub(crate) fn read_mesh(
        &self,
        bytes: &[u8],
        opts: &ReadOptions<'_>,
    ) -> Result<meshlight_formats::Loaded, meshlight_formats::Error> {
        let nothing = meshlight_formats::no_side_files;
        let side = self.path.as_deref().map(meshlight_formats::beside);
        let side: meshlight_formats::SideFiles<'_> = match &side {
            Some(s) => s,
            None => &nothing,
        };
        meshlight_formats::read_mesh(bytes, Some(&self.name), side, opts)
    }

    fn bytes(&self) -> &[u8] {
        match &self.bytes {
            InputBytes::File(f) => f,
            InputBytes::Static(s) => s,
        }
    }
}

pub(crate) fn open(path: &Path, timings: &mut Timings) -> anyhow::Result<Input> {
    let t = Instant::now();
    let bytes = FileBytes::open(path)?;
    timings.add("read_ms", t);
    Ok(Input {
        name: path.display().to_string(),
        bytes: InputBytes::File(bytes),
        path: Some(path.to_path_buf()),
    })
}

/// A progress bar on stderr for big inputs, only when stderr is a terminal.
pub(crate) fn progress_bar(len: usize) -> Option<indicatif::ProgressBar> {
    if len < (32 << 20) || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {bytes}/{total_bytes} {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message("reading");
    Some(bar)
}

pub(crate) fn print_warnings(name: &str, warnings: &[meshlight_ply::Warning]) {
    for w in warnings {
        eprintln!("warning: {name}: {w}");
    }
}

/// The input's bytes.
pub(crate) fn src_bytes(src: &Input) -> &[u8] {
    src.bytes()
}

/// Another format's warnings (a missing MTL, say).
pub(crate) fn print_notes(name: &str, notes: &[String]) {
    for n in notes {
        eprintln!("warning: {name}: {n}");
    }
}

/// Reads the input with `read` (a reader of `meshlight_ply` or
/// `meshlight_formats`), with a progress bar on a terminal.
pub(crate) fn read_with_progress<T, E: Into<meshlight_formats::Error>>(
    src: &Input,
    strict: bool,
    timings: &mut Timings,
    read: impl FnOnce(&[u8], &ReadOptions<'_>) -> Result<T, E>,
) -> anyhow::Result<T> {
    let bar = progress_bar(src.bytes().len());
    let cb = |done: u64, _total: u64| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    };
    let release = |a: usize, b: usize| src.release(a, b);
    let mut opts = ReadOptions::new()
        .with_strict(strict)
        .with_release(&release);
    if bar.is_some() {
        opts = opts.with_progress(&cb);
    }
    let t = Instant::now();
    let result = read(src.bytes(), &opts);
    timings.add("parse_ms", t);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    Ok(result.map_err(|e| e.into().with_path(&src.name))?)
}

/// The scene file, or the default scene.
pub(crate) fn read_scene(path: Option<&Path>) -> anyhow::Result<meshlight_scene::Scene> {
    match path {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            meshlight_scene::Scene::from_toml(&text)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
        }
        None => Ok(meshlight_scene::Scene::default()),
    }
}

/// A splat scene read from `path`, with its display name, when the file's
/// header declares one (else `None`: the file is read as a mesh).
pub(crate) fn load_gaussians(
    path: &Path,
    strict: bool,
    timings: &mut Timings,
) -> anyhow::Result<Option<(String, meshlight_splat::Gaussians)>> {
    let input = open(path, timings)?;
    let bytes: &[u8] = match &input.bytes {
        InputBytes::File(f) => f,
        InputBytes::Static(b) => b,
    };
    let opts = meshlight_ply::ReadOptions::new().with_strict(strict);
    if !meshlight_pipeline::splats::declares_splats(bytes, &opts) {
        return Ok(None);
    }
    let t = Instant::now();
    // Read as a mesh is: with a progress bar, and the mapped file's pages
    // let go of as the body is read.
    let read = read_with_progress(&input, strict, timings, |bytes, opts| {
        match meshlight_pipeline::splats::read_gaussians(bytes, opts) {
            Err(meshlight_pipeline::PipelineError::Ply(e)) => Err(e),
            other => Ok(other),
        }
    })?;
    let (g, warnings) = read.map_err(|e| anyhow::Error::new(e).context(input.name.clone()))?;
    timings.add("load_ms", t);
    print_warnings(&input.name, &warnings);
    Ok(Some((input.name.clone(), g)))
}

/// Reads the mesh (a file or a built-in example) and prepares it for the
/// scene: normals, flat data, tessellation. Returns its display name too.
pub(crate) fn load_prepared(
    mesh: Option<PathBuf>,
    example: Option<Example>,
    strict: bool,
    sc: &meshlight_scene::Scene,
    timings: &mut Timings,
) -> anyhow::Result<(String, meshlight_pipeline::Prepared)> {
    let input = match (mesh, example) {
        (Some(path), _) => open(&path, timings)?,
        (None, Some(Example::Cube)) => Input {
            name: "example:cube".into(),
            bytes: InputBytes::Static(EXAMPLE_CUBE),
            path: None,
        },
        (None, None) => bail!("no input mesh"),
    };
    let t = Instant::now();
    let loaded = read_with_progress(&input, strict, timings, |b, o| input.read_mesh(b, o))?;
    let meshlight_formats::Loaded {
        header,
        mesh: ply,
        warnings,
        notes,
        left_out,
        ..
    } = loaded;
    print_warnings(&input.name, &warnings);
    print_notes(&input.name, &notes);
    for n in &left_out {
        eprintln!("note: {}: {n}", input.name);
    }
    if let Some(note) =
        meshlight_pipeline::check_positions(&header).with_context(|| input.name.clone())?
    {
        eprintln!("note: {}: {note}", input.name);
    }
    let (poly, skipped) = meshlight_mesh::PolyMesh::from_ply_skipping_non_finite(ply)
        .with_context(|| format!("{}: building the mesh", input.name))?;
    if skipped.vertices > 0 {
        eprintln!(
            "warning: {}: {} vertices with a non-finite position skipped, with the {} faces that use them",
            input.name, skipped.vertices, skipped.faces
        );
    }
    let (poly, origin) = meshlight_pipeline::skip_origin_points(poly, sc);
    if let Some(note) = meshlight_pipeline::origin_note(origin) {
        eprintln!("note: {}: {note}", input.name);
    }
    let name = input.name.clone();
    drop(input);
    timings.add("load_ms", t);
    let prepared = meshlight_pipeline::prepare(poly, sc, timings).with_context(|| name.clone())?;
    if prepared.primitive == meshlight_pipeline::Primitive::Points && prepared.normals.is_none() {
        let depth = if meshlight_pipeline::edl_of(&prepared, sc).is_some() {
            ", with eye-dome lighting for depth (--edl off leaves it out)"
        } else {
            ""
        };
        eprintln!(
            "note: {name}: the points have no normals, so they are drawn unlit in their colour{depth}"
        );
    }
    if prepared.report.estimated_normals && sc.normals.estimate == meshlight_scene::Auto::Auto {
        eprintln!(
            "note: {name}: the points have no normals or colours, so their normals were estimated from each point's {} nearest neighbours (--normals keep draws them unlit)",
            sc.normals.neighbours
        );
    }
    if let Some(note) = prepared
        .report
        .orientation
        .as_ref()
        .and_then(meshlight_pipeline::orientation_note)
    {
        eprintln!("note: {name}: {note}");
    }
    let tess = &prepared.report.tessellation;
    if tess.dropped_faces() > 0 {
        eprintln!(
            "note: {name}: {} degenerate faces dropped ({} with fewer than 3 distinct vertices, {} with zero area)",
            tess.dropped_faces(),
            tess.dropped_too_few_vertices,
            tess.dropped_zero_area
        );
    }
    Ok((name, prepared))
}

/// Whether two paths name the same existing file.
pub(crate) fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Checks that the output can be written before the work starts.
pub(crate) fn check_output(out: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    for input in inputs {
        if same_file(input, out) {
            bail!(
                "{}: refusing to overwrite an input file; choose another output path",
                out.display()
            );
        }
    }
    Ok(())
}
