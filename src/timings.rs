//! Where one run's time goes: wall time per phase (read, parse JSON, decode, weld,
//! diameter, plan, encode, write JSON, write bytes), for `--timings`.
//!
//! Recording is off until [`enable`] is called, and then costs two clock reads per
//! phase entered. The totals are process-wide atomics, so library functions need no
//! extra parameter and parallel callers (batch jobs, primitives) may record at once;
//! spans are placed where the pipeline runs one phase at a time, so the sum of the
//! phases is close to the run's wall time. Nothing here reaches output bytes, and the
//! library never prints: [`render_text`] returns the table for the command line to show.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// One phase of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Reading the asset, its external buffers and images, the recipe and its textures.
    Read,
    /// Parsing the glTF JSON and checking the document's structure.
    ParseJson,
    /// Decoding accessors into the mesh model.
    Decode,
    /// Welding vertices into nodes and building the node graph.
    Weld,
    /// The exact diameter D of the base expression.
    Diameter,
    /// Selections, falloff, refinement and composite deltas.
    Plan,
    /// Appending the new targets and masks to the document (accessor encoding).
    Encode,
    /// Serialising the glTF JSON.
    WriteJson,
    /// Writing the output files (temporary file, then rename).
    WriteBytes,
}

impl Phase {
    /// Every phase, in pipeline order.
    pub const ALL: [Phase; 9] = [
        Phase::Read,
        Phase::ParseJson,
        Phase::Decode,
        Phase::Weld,
        Phase::Diameter,
        Phase::Plan,
        Phase::Encode,
        Phase::WriteJson,
        Phase::WriteBytes,
    ];

    /// The phase's name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Read => "read",
            Phase::ParseJson => "parse JSON",
            Phase::Decode => "decode",
            Phase::Weld => "weld",
            Phase::Diameter => "diameter",
            Phase::Plan => "plan",
            Phase::Encode => "encode",
            Phase::WriteJson => "write JSON",
            Phase::WriteBytes => "write bytes",
        }
    }
}

static ENABLED: AtomicBool = AtomicBool::new(false);
static NANOS: [AtomicU64; 9] = [const { AtomicU64::new(0) }; 9];

/// Starts recording (for the rest of the process).
pub fn enable() {
    ENABLED.store(true, Ordering::Relaxed);
}

/// True when [`enable`] was called.
pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

/// A running phase; its wall time is added to the phase's total when it is dropped.
#[must_use = "a span records when it is dropped"]
pub struct Span {
    phase: Phase,
    started: Option<Instant>,
}

/// Starts timing `phase` (a no-op unless recording is enabled).
pub fn span(phase: Phase) -> Span {
    Span { phase, started: enabled().then(Instant::now) }
}

impl Drop for Span {
    fn drop(&mut self) {
        if let Some(started) = self.started {
            add(self.phase, started.elapsed());
        }
    }
}

/// Adds `elapsed` to `phase` (when recording is enabled).
pub fn add(phase: Phase, elapsed: Duration) {
    if enabled() {
        let nanos = u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX);
        NANOS[phase as usize].fetch_add(nanos, Ordering::Relaxed);
    }
}

/// The total of one phase so far.
pub fn total(phase: Phase) -> Duration {
    Duration::from_nanos(NANOS[phase as usize].load(Ordering::Relaxed))
}

/// The totals so far, in pipeline order.
pub fn snapshot() -> Vec<(Phase, Duration)> {
    Phase::ALL.iter().map(|&p| (p, Duration::from_nanos(NANOS[p as usize].load(Ordering::Relaxed)))).collect()
}

/// The phase table: one line per phase with milliseconds and share of the sum, then
/// the sum, the run's wall time `total`, and the part of it no phase covers.
pub fn render_text(phases: &[(Phase, Duration)], total: Duration) -> String {
    let sum: Duration = phases.iter().map(|&(_, d)| d).sum();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let mut out = String::from("phase          ms      share\n");
    for &(phase, d) in phases {
        let share = if sum.is_zero() { 0.0 } else { 100.0 * d.as_secs_f64() / sum.as_secs_f64() };
        out += &format!("{:<12} {:>8.1}  {:>6.1} %\n", phase.name(), ms(d), share);
    }
    out += &format!("{:<12} {:>8.1}\n", "sum", ms(sum));
    out += &format!("{:<12} {:>8.1}\n", "wall", ms(total));
    // What no phase covers: resolving the recipe, freeing the model, starting threads.
    out += &format!("{:<12} {:>8.1}\n", "other", ms(total.saturating_sub(sum)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_lists_every_phase_in_order() {
        let phases: Vec<(Phase, Duration)> =
            Phase::ALL.iter().map(|&p| (p, Duration::from_millis(p as u64 + 1))).collect();
        let text = render_text(&phases, Duration::from_millis(50));
        let names: Vec<&str> = text.lines().skip(1).take(9).map(|l| l[..12].trim_end()).collect();
        assert_eq!(names, Phase::ALL.map(Phase::name));
        assert!(text.contains("sum              45.0"), "{text}");
        assert!(text.contains("wall             50.0"), "{text}");
    }
}
