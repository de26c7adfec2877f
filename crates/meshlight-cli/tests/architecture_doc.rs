//! ARCHITECTURE.md stays a design a newcomer reads in ten minutes: at most
//! 300 lines, every crate under crates/ named, and no measurements (those
//! go to docs/performance.md, which must exist).

use std::path::Path;

#[test]
fn the_architecture_page_is_short_names_every_crate_and_holds_no_timings() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let lines = text.lines().count();
    assert!(
        lines <= 300,
        "ARCHITECTURE.md has {lines} lines (at most 300)"
    );
    for e in std::fs::read_dir(root.join("crates")).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(text.contains(&name), "ARCHITECTURE.md does not name {name}");
    }
    // A timing is a number followed by a unit of time or a speed-up.
    let timing = |w: &[&str]| {
        w[0].trim_start_matches(['(', '~'])
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_digit())
            && ["ms", "s", "us", "ns", "x", "fps", "MB/s", "files/s"]
                .contains(&w[1].trim_end_matches([',', '.', ')', ';']))
    };
    for (k, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        assert!(
            !words.windows(2).any(timing) && !line.contains("per-round"),
            "ARCHITECTURE.md line {} holds a measurement (move it to docs/performance.md): {line}",
            k + 1
        );
    }
    assert!(root.join("docs/performance.md").is_file());
}
