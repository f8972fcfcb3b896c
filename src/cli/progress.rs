//! Progress of long work (`bench --fit`, `scan`): a bar on stderr when it is a terminal,
//! nothing otherwise or when the output is JSON, so pipes and scripts see only results.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of a known number of steps; hidden (every call a no-op) when quiet.
pub(crate) struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar named `what` of `steps` steps, shown when stderr is a terminal and `quiet`
    /// (e.g. `--json`) is false.
    pub(crate) fn new(what: &str, steps: u64, quiet: bool) -> Self {
        Self::with_visibility(what, steps, !quiet && std::io::stderr().is_terminal())
    }

    fn with_visibility(what: &str, steps: u64, shown: bool) -> Self {
        if !shown {
            return Self {
                bar: ProgressBar::hidden(),
            };
        }
        let bar = ProgressBar::new(steps);
        let template = "{prefix} [{bar:30}] {pos}/{len}, {elapsed} so far, about {eta} to go {msg}";
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(what.to_string());
        Self { bar }
    }

    /// One step done.
    pub(crate) fn step(&self) {
        self.bar.inc(1);
    }

    /// A line (what a step found) printed above the bar.
    pub(crate) fn note(&self, line: &str) {
        if !self.bar.is_hidden() {
            self.bar
                .println(deligrasp_core::printable::for_display(line));
        }
    }

    /// What is under way, shown beside the bar.
    pub(crate) fn message(&self, message: String) {
        self.bar.set_message(message);
    }

    /// Removes the bar.
    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        // An error cuts the work short: the bar must not stay on the terminal.
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quiet_bar_counts_without_drawing() {
        let p = Progress::new("fit", 3, true);
        assert!(p.bar.is_hidden());
        p.note("one");
        p.step();
        p.message("two".into());
        // Hidden bars still count, so callers never branch on visibility.
        assert_eq!(p.bar.position(), 1);
        let shown = Progress::with_visibility("scan", 254, true);
        assert_eq!(shown.bar.length(), Some(254));
    }
}
