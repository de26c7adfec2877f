//! Per-stage timings (`--timings`, the viewer's load report).

use web_time::Instant;

/// Milliseconds per stage, in the order the stages ran. The pipeline adds
/// its stages (`normals_ms`, `tessellate_ms`); a front end adds its own and
/// prints them.
#[derive(Debug, Clone)]
pub struct Timings {
    start: Instant,
    stages: Vec<(&'static str, f64)>,
}

impl Default for Timings {
    fn default() -> Timings {
        Timings::new()
    }
}

impl Timings {
    /// No stages yet; the total counts from now.
    #[must_use]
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

    /// Records the total since [`Timings::new`] as the stage `total_ms`.
    pub fn finish(&mut self) {
        let ms = self.start.elapsed().as_secs_f64() * 1000.0;
        self.stages.push(("total_ms", ms));
    }

    /// The stages and their milliseconds, in the order they first ran.
    #[must_use]
    pub fn stages(&self) -> &[(&'static str, f64)] {
        &self.stages
    }

    /// One stage's milliseconds, if it ran.
    #[must_use]
    pub fn get(&self, stage: &str) -> Option<f64> {
        self.stages.iter().find(|(s, _)| *s == stage).map(|s| s.1)
    }
}

#[cfg(test)]
mod tests {
    use super::Timings;

    #[test]
    fn stages_add_up_in_first_run_order() {
        let mut t = Timings::new();
        t.add_ms("b_ms", 2.0);
        t.add_ms("a_ms", 1.0);
        t.add_ms("b_ms", 3.5);
        assert_eq!(t.stages(), &[("b_ms", 5.5), ("a_ms", 1.0)]);
        assert_eq!(t.get("a_ms"), Some(1.0));
        assert_eq!(t.get("c_ms"), None);
        t.finish();
        assert_eq!(t.stages().last().map(|s| s.0), Some("total_ms"));
    }
}
