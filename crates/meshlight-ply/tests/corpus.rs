//! Every file of `../shared/corpus`, checked against `MANIFEST.tsv`.
//!
//! The manifest's `expected` column records what plyfile 1.1.5 made of each
//! file and, after `||`, where that verdict is wrong. Verdicts are compared,
//! not message texts. A few files are "should be rejected" in the manifest but
//! fall under the cosmetic deviations that issue 2 accepts by default with a
//! warning (blank header lines, mixed line endings, float list counts with
//! whole values, float literals beyond the float range): for those the test
//! requires acceptance *with a warning* by default, and rejection in strict
//! mode, which is the manifest's verdict.

mod common;

use meshlight_ply::{ReadOptions, read, read_mesh};

/// Files the cosmetic list accepts with a warning, which strict mode rejects.
const COSMETIC: &[&str] = &[
    "malformed/plyodine_header_empty_line.ply",
    "malformed/plyodine_ply_ascii_mismatched_line_endings.ply",
    "malformed/plyodine_ply_ascii_mismatched_line_endings_2.ply",
    "malformed/mesh3dloader_ant_float_list_count.ply",
    "malformed/plyodine_ply_ascii_entry_too_large_double.ply",
    "malformed/plyodine_ply_ascii_entry_too_large_float.ply",
];

#[derive(Debug)]
enum Expect {
    Accept(Option<Vec<(String, u64)>>),
    Reject,
}

fn parse_expected(s: &str) -> Expect {
    let (verdict, note) = match s.split_once("||") {
        Some((a, b)) => (a.trim(), b.trim()),
        None => (s.trim(), ""),
    };
    if note.contains("should be rejected") {
        return Expect::Reject;
    }
    if let Some(counts) = verdict.strip_prefix("plyfile 1.1.5 ok:") {
        let counts = counts
            .split_whitespace()
            .map(|kv| {
                let (k, v) = kv.rsplit_once(':').expect("name:count");
                (k.to_owned(), v.parse().expect("count"))
            })
            .collect();
        return Expect::Accept(Some(counts));
    }
    if note.contains("should be accepted") {
        return Expect::Accept(None);
    }
    Expect::Reject
}

#[test]
fn corpus_matches_manifest() {
    let dir = common::corpus_dir();
    let manifest = std::fs::read_to_string(dir.join("MANIFEST.tsv")).expect("manifest");
    let mut failures = Vec::new();
    let mut checked = 0;
    for line in manifest.lines().skip(1) {
        let cols: Vec<&str> = line.split('\t').collect();
        let (file, expected) = (cols[0], cols[cols.len() - 1]);
        let bytes = std::fs::read(dir.join(file)).expect("corpus file");
        let lenient = read(&bytes, &ReadOptions::new());
        let strict = read(&bytes, &ReadOptions::new().with_strict(true));
        checked += 1;
        if COSMETIC.contains(&file) {
            match (&lenient, &strict) {
                (Ok(d), Err(_)) if !d.warnings.is_empty() => {}
                _ => failures.push(format!(
                    "{file}: expected accept-with-warning and strict reject, got {:?} / {:?}",
                    lenient.as_ref().map(|d| d.warnings.clone()),
                    strict.as_ref().err()
                )),
            }
            continue;
        }
        match (parse_expected(expected), lenient) {
            (Expect::Reject, Ok(_)) => {
                failures.push(format!("{file}: accepted, expected rejection"))
            }
            (Expect::Reject, Err(_)) => {
                assert!(
                    strict.is_err(),
                    "{file}: strict accepts what lenient rejects"
                );
            }
            (Expect::Accept(_), Err(e)) => failures.push(format!("{file}: rejected: {e}")),
            (Expect::Accept(counts), Ok(data)) => {
                let got: Vec<(String, u64)> = data
                    .elements
                    .iter()
                    .map(|e| (e.def.name.clone(), e.def.count))
                    .collect();
                if let Some(c) = counts
                    && c != got
                {
                    failures.push(format!("{file}: counts {got:?}, expected {c:?}"));
                }
                for e in &data.elements {
                    if let Err(msg) = e.check() {
                        failures.push(format!("{file}: {msg}"));
                    }
                }
                if strict.is_ok() != data.warnings.is_empty() {
                    failures.push(format!(
                        "{file}: strict verdict disagrees with the warnings"
                    ));
                }
                // The mesh view must not fail on a file the reader accepts,
                // except where indices are out of range (checked separately).
                if let Err(e) = read_mesh(&bytes, &ReadOptions::new()) {
                    failures.push(format!("{file}: mesh view failed: {e}"));
                }
            }
        }
    }
    assert!(
        checked >= 239,
        "only {checked} corpus files in the manifest"
    );
    assert!(
        failures.is_empty(),
        "{} corpus mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
