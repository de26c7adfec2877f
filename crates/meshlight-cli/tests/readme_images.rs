//! The README's pictures are what their commands render today:
//! `scripts/readme-images` is run into a temporary folder with this
//! build's binary, and every picture must match docs/images byte for byte
//! (run the script to regenerate them after a change that moves pixels).

use std::path::Path;
use std::process::Command;

#[test]
fn the_readme_pictures_match_their_commands() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = tempfile::tempdir().unwrap();
    let run = Command::new("bash")
        .arg(root.join("scripts/readme-images"))
        .arg(dir.path())
        .env("MESHLIGHT_BIN", env!("CARGO_BIN_EXE_meshlight"))
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let made: Vec<String> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            Path::new(l)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    // Every picture in docs/images is made by the script, and is shown in
    // the README.
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let mut shipped: Vec<String> = std::fs::read_dir(root.join("docs/images"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png"))
        .collect();
    shipped.sort();
    let mut sorted = made.clone();
    sorted.sort();
    assert_eq!(sorted, shipped, "docs/images and the script's pictures");
    let stale: Vec<&String> = made
        .iter()
        .filter(|name| {
            assert!(
                readme.contains(&format!("docs/images/{name}")),
                "{name} is not in the README"
            );
            std::fs::read(dir.path().join(name.as_str())).unwrap()
                != std::fs::read(root.join("docs/images").join(name.as_str())).unwrap()
        })
        .collect();
    assert!(
        stale.is_empty(),
        "these README pictures no longer match their commands: {stale:?} (run bash scripts/readme-images)"
    );
    // The flags the script uses are the ones the README says.
    for flags in [
        "--shading flat --azimuth -40",
        "--azimuth 60",
        "--samples 2",
    ] {
        assert!(readme.contains(flags), "the README's caption lacks {flags}");
    }
}
