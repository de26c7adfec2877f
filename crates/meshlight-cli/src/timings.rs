//! Printing the per-stage timings of `--timings` (the stages are recorded by
//! [`meshlight_pipeline::Timings`]).

pub use meshlight_pipeline::Timings;

/// Prints one JSON object, or a table, on stderr.
pub fn print(timings: &Timings, json: bool) {
    if json {
        let map: serde_json::Map<String, serde_json::Value> = timings
            .stages()
            .iter()
            .map(|(k, v)| {
                (
                    (*k).to_owned(),
                    serde_json::json!((v * 1000.0).round() / 1000.0),
                )
            })
            .collect();
        eprintln!("{}", serde_json::Value::Object(map));
    } else {
        eprintln!("stage                  ms");
        for (k, v) in timings.stages() {
            eprintln!("{:<16} {:>8.1}", k.trim_end_matches("_ms"), v);
        }
    }
}
