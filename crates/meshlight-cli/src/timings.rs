//! Per-stage timings for `--timings`.

use std::time::Instant;

/// Milliseconds per stage, in the order the stages ran.
pub struct Timings {
    start: Instant,
    stages: Vec<(&'static str, f64)>,
}

impl Timings {
    pub fn new() -> Timings {
        Timings {
            start: Instant::now(),
            stages: Vec::new(),
        }
    }

    /// Adds the time since `since` to a stage.
    pub fn add(&mut self, stage: &'static str, since: Instant) {
        self.add_ms(stage, since.elapsed().as_secs_f64() * 1000.0);
    }

    /// Adds milliseconds measured elsewhere to a stage.
    pub fn add_ms(&mut self, stage: &'static str, ms: f64) {
        match self.stages.iter_mut().find(|(s, _)| *s == stage) {
            Some((_, t)) => *t += ms,
            None => self.stages.push((stage, ms)),
        }
    }

    /// Records the total.
    pub fn finish(&mut self) {
        let ms = self.start.elapsed().as_secs_f64() * 1000.0;
        self.stages.push(("total_ms", ms));
    }

    /// Prints one JSON object, or a table, on stderr.
    pub fn print(&self, json: bool) {
        if json {
            let map: serde_json::Map<String, serde_json::Value> = self
                .stages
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
            for (k, v) in &self.stages {
                eprintln!("{:<16} {:>8.1}", k.trim_end_matches("_ms"), v);
            }
        }
    }
}
