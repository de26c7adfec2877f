//! `meshlight info`: what a PLY file holds (the report is
//! `meshlight_pipeline::info`'s).

use std::path::PathBuf;

use anyhow::bail;
use meshlight_pipeline::info::Report;

use crate::args::*;
use crate::io::*;
use crate::timings::Timings;

/// `meshlight info`'s flags.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// The mesh file: PLY, OBJ, STL, OFF or glTF (or use --example).
    #[arg(required_unless_present = "example")]
    pub(crate) file: Option<PathBuf>,
    /// Use a built-in example mesh instead of a file.
    #[arg(long, value_enum, conflicts_with = "file")]
    pub(crate) example: Option<Example>,
    /// Print one JSON object (the stable interface for scripts).
    #[arg(long)]
    pub(crate) json: bool,
    /// Treat every warning as an error.
    #[arg(long)]
    pub(crate) strict: bool,
}

/// Runs `meshlight info`.
pub(crate) fn run(args: Args, timings: &mut Timings) -> anyhow::Result<()> {
    let Args {
        file,
        example,
        json,
        strict,
    } = args;
    let input = match (file, example) {
        (Some(path), _) => open(&path, timings)?,
        (None, Some(Example::Cube)) => Input {
            name: "example:cube".into(),
            bytes: InputBytes::Static(EXAMPLE_CUBE),
            path: None,
        },
        (None, None) => bail!("no input file"),
    };
    let report = read_with_progress(&input, strict, timings, |b, o| {
        Report::read_loaded(&input.name, b, o, |b, o| input.read_mesh(b, o))
    })?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report.to_json())?);
    } else {
        print_warnings(&input.name, &report.warnings);
        print_notes(&input.name, &report.notes);
        for n in &report.left_out {
            eprintln!("note: {}: {n}", input.name);
        }
        print!("{}", report.to_text());
    }
    Ok(())
}
