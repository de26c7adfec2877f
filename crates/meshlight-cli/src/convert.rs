//! `meshlight convert`: a PLY file rewritten, its mesh oriented, tessellated or given normals.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use meshlight_ply::Format;

use crate::args::*;
use crate::io::*;
use crate::meshops;
use crate::timings::Timings;

/// `meshlight convert`'s flags.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Input mesh file: PLY, OBJ, STL, OFF or glTF (.gltf, .glb).
    pub(crate) input: PathBuf,
    /// Output file, PLY, or OBJ (with an MTL beside it), STL or OFF by its
    /// extension (written to a temporary name, then renamed).
    pub(crate) output: PathBuf,
    /// Output format (default: the input's).
    #[arg(long, value_enum)]
    pub(crate) format: Option<FormatArg>,
    /// Treat every warning as an error.
    #[arg(long)]
    pub(crate) strict: bool,
    /// Write a triangle mesh: polygons are tessellated, degenerate faces dropped.
    #[arg(long)]
    pub(crate) triangulate: bool,
    /// Which normals to write (keep: the file's, else smooth ones; with
    /// --weighting or --crease and no --normals: smooth, recomputed, as in
    /// render). Giving --normals, --weighting or --crease writes the mesh
    /// (vertex and face elements) instead of copying every element.
    #[arg(long, value_enum)]
    pub(crate) normals: Option<meshops::NormalsMode>,
    /// How face normals are weighted into vertex normals [default: area].
    #[arg(long, value_enum)]
    pub(crate) weighting: Option<meshops::WeightingArg>,
    /// Crease angle in degrees: faces meeting at a sharper angle do not share
    /// a normal (0 = flat, 180 = fully smooth).
    #[arg(long, value_name = "DEGREES", value_parser = parse_angle)]
    pub(crate) crease: Option<f32>,
    /// With --normals estimate: neighbours per point (3 to 64).
    #[arg(long, value_name = "N", default_value_t = 16, value_parser = clap::value_parser!(u32).range(3..=64))]
    pub(crate) neighbours: u32,
    /// auto: make the winding consistent in every piece and turn each
    /// closed piece outwards (open ones follow the file's normals), and
    /// write the mesh so; keep (the default): the file's winding.
    #[arg(long, value_enum)]
    pub(crate) orient: Option<OrientArg>,
}

/// Runs `meshlight convert`.
pub(crate) fn run(args: Args, timings: &mut Timings) -> anyhow::Result<()> {
    let Args {
        input,
        output,
        format,
        strict,
        triangulate,
        normals,
        weighting,
        crease,
        neighbours,
        orient,
    } = args;
    let orient = orient == Some(OrientArg::Auto);
    if same_file(&input, &output) {
        bail!(
            "{}: refusing to overwrite the input file; choose another output path",
            output.display()
        );
    }
    // The output's format: PLY, or OBJ, STL or OFF by its extension. An STL
    // holds triangles only, so polygons are tessellated for it.
    let out_format = meshlight_formats::Format::from_extension(&output.to_string_lossy())
        .filter(|f| *f != meshlight_formats::Format::Ply);
    // Writing an STL changes no normals: only the faces it must.
    let as_is = normals.is_none() && crease.is_none() && weighting.is_none() && !triangulate;
    let triangulate = triangulate || out_format == Some(meshlight_formats::Format::Stl);
    if let (Some(f), Some(fa)) = (out_format, format)
        && fa != FormatArg::Ascii
        && f != meshlight_formats::Format::Stl
    {
        return Err(Usage(format!("{f} is written as text only: leave out --format")).into());
    }
    let src = open(&input, timings)?;
    let mesh_job =
        triangulate || normals.is_some() || crease.is_some() || weighting.is_some() || orient;
    // Asking for a weighting or a crease means computing normals,
    // here as in render.
    // Orienting alone changes only the winding: no normals are
    // added to a file that has none.
    let normals = normals.unwrap_or(if crease.is_some() || weighting.is_some() {
        meshops::NormalsMode::Smooth
    } else {
        meshops::NormalsMode::Keep
    });
    // Another format than PLY has only its mesh view to write.
    let foreign = meshlight_formats::detect(src_bytes(&src), Some(&src.name))
        != meshlight_formats::Format::Ply;
    // A foreign file's textures, for an OBJ written from it (a PLY's
    // TextureFile is read when the OBJ is written).
    let mut source_textures = None;
    let data = if mesh_job || foreign {
        let (header, mesh, rest, warnings) = if foreign {
            let l = read_with_progress(&src, strict, timings, |b, o| src.read_mesh(b, o))?;
            print_notes(&src.name, &l.notes);
            source_textures = Some(l.mesh.textures.clone());
            for n in &l.left_out {
                eprintln!("note: {}: {n}", src.name);
            }
            (
                l.header,
                l.mesh,
                meshlight_ply::MeshRest::default(),
                l.warnings,
            )
        } else {
            read_with_progress(&src, strict, timings, |b, o| {
                meshlight_ply::read_mesh_with_rest(b, o)
            })?
        };
        print_warnings(&src.name, &warnings);
        let args = meshlight_pipeline::MeshArgs {
            triangulate,
            normals: if as_is {
                meshlight_pipeline::NormalsChoice::AsIs
            } else {
                normals.choice(neighbours)
            },
            weighting: weighting.unwrap_or(meshops::WeightingArg::Area).into(),
            crease,
            orient,
        };
        let (data, report) = meshlight_pipeline::convert(mesh, &header, rest, args, timings)
            .with_context(|| format!("{}: mesh", src.name))?;
        print_mesh_report(&src.name, &report);
        data
    } else {
        let data = read_with_progress(&src, strict, timings, meshlight_ply::read)?;
        print_warnings(&src.name, &data.warnings);
        data
    };
    if let Some(f) = out_format {
        let out = Output {
            format: f,
            ascii: format == Some(FormatArg::Ascii),
            path: &output,
        };
        return write_foreign(data, out, &input, source_textures, timings);
    }
    let format = format.map_or(data.header.format, Format::from);
    let t = Instant::now();
    if is_stdout(&output) {
        if format != Format::Ascii && std::io::stdout().is_terminal() {
            return Err(Usage(
                "refusing to write a binary PLY to a terminal: redirect stdout, name a file or give --format ascii".into(),
            )
            .into());
        }
        write_stdout(|w| meshlight_ply::write(&data, format, w).context("writing to stdout"))?;
    } else {
        meshlight_ply::write_file(&data, format, &output)
            .with_context(|| format!("writing {}", output.display()))?;
    }
    timings.add("write_ms", t);
    Ok(())
}

/// Where [`write_foreign`] writes, and how.
struct Output<'a> {
    format: meshlight_formats::Format,
    ascii: bool,
    path: &'a std::path::Path,
}

/// Writes the mesh of `data` as an OBJ (with an MTL beside it when the
/// faces have colours or textures, and each texture image as a PNG beside
/// that), an STL or an OFF file. `source_textures`: a foreign file's
/// textures; `None` for a PLY, whose `comment TextureFile` is read beside
/// `input` for an OBJ.
fn write_foreign(
    data: meshlight_ply::PlyData,
    out: Output<'_>,
    input: &std::path::Path,
    source_textures: Option<meshlight_ply::Textures>,
    timings: &mut Timings,
) -> anyhow::Result<()> {
    let Output {
        format,
        ascii,
        path: output,
    } = out;
    let t = Instant::now();
    let obj = format == meshlight_formats::Format::Obj;
    let names_textures = obj && meshlight_formats::names_textures(&data.header);
    let header = names_textures.then(|| data.header.clone());
    let mut mesh = meshlight_ply::PlyMesh::from_data(data).context("the mesh to write")?;
    match (source_textures, header) {
        (Some(t), _) => mesh.textures = t,
        (None, Some(h)) => {
            let side = meshlight_formats::beside(input);
            for n in meshlight_formats::read_ply_textures(&h, &mut mesh, None, &side) {
                eprintln!("note: {}: {n}", input.display());
            }
        }
        (None, None) => {}
    }
    // A mesh tessellated here has more faces than the list of their
    // textures: one image still holds for every face, several do not.
    if mesh
        .textures
        .per_face
        .as_ref()
        .is_some_and(|p| p.len() != mesh.faces.len())
    {
        if mesh.textures.images.len() == 1 {
            mesh.textures.per_face = None;
        } else {
            eprintln!(
                "note: {}: the faces were tessellated, and which face uses which of its {} textures is lost",
                output.display(),
                mesh.textures.images.len()
            );
            mesh.textures = meshlight_ply::Textures::default();
        }
    }
    let options = meshlight_formats::WriteOptions { format, ascii };
    let mtl_path = output.with_extension("mtl");
    let mtl_name = mtl_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // The texture images, written beside the OBJ as `STEM_textureK.png`.
    let textured = obj && !is_stdout(output) && !mesh.textures.is_empty() && mesh.uvs.is_some();
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let texture_names: Vec<String> = if textured {
        (0..mesh.textures.images.len())
            .map(|k| format!("{stem}_texture{k}.png"))
            .collect()
    } else {
        Vec::new()
    };
    let texture_paths: Vec<std::path::PathBuf> = texture_names
        .iter()
        .map(|n| output.with_file_name(n))
        .collect();
    let input_dir = input.parent().unwrap_or(std::path::Path::new("."));
    for p in &texture_paths {
        if same_file(input, p)
            || mesh
                .textures
                .images
                .iter()
                .any(|i| same_file(&input_dir.join(&i.name), p))
        {
            bail!(
                "{}: refusing to overwrite the input's own file; choose another output name",
                p.display()
            );
        }
    }
    let wants_mtl = obj && (mesh.face_colors.is_some() || textured);
    let mut mtl = Vec::new();
    let dropped = if is_stdout(output) {
        if format == meshlight_formats::Format::Stl && !ascii && std::io::stdout().is_terminal() {
            return Err(Usage(
                "refusing to write a binary STL to a terminal: redirect stdout, name a file or give --format ascii".into(),
            )
            .into());
        }
        let mut d = None;
        write_stdout(|w| {
            d = Some(meshlight_formats::write_mesh(&mesh, options, w, None)?);
            Ok(())
        })?;
        d.unwrap_or_default()
    } else {
        // The images first: an OBJ is not left naming files that are not
        // there.
        for (img, p) in mesh.textures.images.iter().zip(&texture_paths) {
            let png = meshlight_formats::texture::png_v_up(img)
                .map_err(|e| anyhow::anyhow!("texture '{}': {e}", img.name))?;
            write_file(p, |w| std::io::Write::write_all(w, &png))?;
        }
        let mut d = None;
        write_file(output, |w| {
            let side = wants_mtl.then_some(meshlight_formats::Mtl {
                name: mtl_name.as_str(),
                out: &mut mtl,
                textures: &texture_names,
            });
            d = Some(meshlight_formats::write_mesh(&mesh, options, w, side)?);
            Ok(())
        })?;
        if wants_mtl {
            write_file(&mtl_path, |w| std::io::Write::write_all(w, &mtl))?;
        }
        d.unwrap_or_default()
    };
    if !texture_names.is_empty() {
        eprintln!(
            "note: {}: its textures are written beside it: {}",
            output.display(),
            texture_names.join(", ")
        );
    }
    let name = output.display();
    let mut lost = Vec::new();
    if dropped.vertex_colours {
        lost.push("vertex colours");
    }
    if dropped.normals {
        lost.push("normals (STL has one per facet, computed)");
    }
    if dropped.uvs {
        lost.push("texture coordinates");
    }
    if dropped.face_colours {
        lost.push("face colours");
    }
    if dropped.textures {
        lost.push("textures");
    }
    if !lost.is_empty() {
        eprintln!(
            "note: {name}: {format} has no place for the {}",
            lost.join(", ")
        );
    }
    timings.add("write_ms", t);
    Ok(())
}

/// Writes a file through a temporary name ([`meshlight_ply::output::write_output`]),
/// its error naming the file.
fn write_file(
    path: &std::path::Path,
    produce: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    meshlight_ply::output::write_output(path, produce).map_err(|e| {
        let (meshlight_ply::output::OutputSource::Io(why)
        | meshlight_ply::output::OutputSource::Produce(why)) = &e.source;
        anyhow::anyhow!("writing {}: {why}", e.path.display())
    })
}

fn print_mesh_report(name: &str, r: &meshlight_pipeline::MeshReport) {
    if let Some(o) = &r.orientation {
        eprintln!(
            "note: {name}: oriented {} pieces: {} faces flipped, {} non-orientable pieces left as they are, {} with non-manifold edges, {} whose normals point against their winding",
            o.pieces,
            o.flipped_faces,
            o.inconsistent_pieces,
            o.non_manifold_pieces,
            o.normals_disagree
        );
    }
    if r.non_finite.0 > 0 {
        eprintln!(
            "warning: {name}: {} vertices with a non-finite position skipped, with the {} faces that use them",
            r.non_finite.0, r.non_finite.1
        );
    }
    if let Some(t) = &r.tessellation {
        eprintln!(
            "note: {name}: {} faces -> {} triangles; {} degenerate faces dropped ({} with fewer than 3 distinct vertices, {} with zero area), {} zero-area slivers dropped",
            t.faces,
            t.triangles,
            t.dropped_faces(),
            t.dropped_too_few_vertices,
            t.dropped_zero_area,
            t.dropped_slivers
        );
    }
    if r.fallbacks > 0 {
        eprintln!(
            "note: {name}: {} vertices touch no face with area; they got the fallback normal +z",
            r.fallbacks
        );
    }
    if r.split_vertices > 0 {
        eprintln!(
            "note: {name}: normals {}: {} vertices added by splitting along creases",
            r.normals, r.split_vertices
        );
    }
    if !r.not_written.is_empty() {
        eprintln!(
            "note: {name}: not written: {} (convert without mesh options keeps everything)",
            r.not_written.join(", ")
        );
    }
    if !r.changed.is_empty() {
        eprintln!(
            "note: {name}: written differently from the file: {}",
            r.changed.join("; ")
        );
    }
}
