//! Progress of long work, reported as events to a callback.
//!
//! The library draws nothing: the CLI turns the events into progress bars, Python callers may
//! print them or pass none. Every long call (`generate`, `train`, `select`, `evaluate`, the
//! demo) takes a [`Progress`]; [`Progress::NONE`] reports nothing.
//!
//! The work is a sequence of phases (`"shards"`, `"sample"`, `"codebook"`, `"svm"`, …); each
//! begins with its size (0 when it is one step that is not counted), advances, and ends; a
//! [`Event::Note`] is a line worth keeping above the bars (a resumed run, a validation
//! candidate's figures).

use std::sync::atomic::{AtomicU64, Ordering};

/// What a long call reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event<'a> {
    /// A phase begins: `total` units of work (0 = not counted).
    Begin { phase: &'static str, total: u64 },
    /// `done` units of `phase` are finished; `message`, when given, says what is under way.
    Advance {
        phase: &'static str,
        done: u64,
        message: Option<&'a str>,
    },
    /// A line to keep.
    Note(&'a str),
    /// The phase ended.
    End { phase: &'static str },
}

/// Where a long call reports its progress: a callback, or nowhere.
#[derive(Clone, Copy)]
pub struct Progress<'a>(Option<&'a (dyn Fn(Event<'_>) + Sync)>);

impl<'a> Progress<'a> {
    /// Reports nothing.
    pub const NONE: Progress<'static> = Progress(None);

    /// Reports every event to `f` (called from worker threads too).
    pub fn new(f: &'a (dyn Fn(Event<'_>) + Sync)) -> Self {
        Progress(Some(f))
    }

    fn send(&self, e: Event<'_>) {
        if let Some(f) = self.0 {
            f(e)
        }
    }

    /// A line to keep.
    pub fn note(&self, line: &str) {
        self.send(Event::Note(line));
    }

    /// Begins a phase of `total` units; it ends when the handle is dropped.
    pub fn phase(&self, name: &'static str, total: u64) -> Phase<'a> {
        self.send(Event::Begin { phase: name, total });
        Phase {
            to: *self,
            name,
            done: AtomicU64::new(0),
        }
    }
}

/// A phase under way ([`Progress::phase`]); shared by the threads that do its work.
pub struct Phase<'a> {
    to: Progress<'a>,
    name: &'static str,
    done: AtomicU64,
}

impl Phase<'_> {
    /// One more unit done.
    pub fn inc(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        self.to.send(Event::Advance {
            phase: self.name,
            done,
            message: None,
        });
    }

    /// `done` units done (e.g. those a resumed run finds finished).
    pub fn set_done(&self, done: u64) {
        self.done.store(done, Ordering::Relaxed);
        self.to.send(Event::Advance {
            phase: self.name,
            done,
            message: None,
        });
    }

    /// What is under way now.
    pub fn message(&self, message: &str) {
        self.to.send(Event::Advance {
            phase: self.name,
            done: self.done.load(Ordering::Relaxed),
            message: Some(message),
        });
    }

    /// A line to keep.
    pub fn note(&self, line: &str) {
        self.to.note(line);
    }
}

impl Drop for Phase<'_> {
    fn drop(&mut self) {
        self.to.send(Event::End { phase: self.name });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn a_phase_reports_its_size_its_units_and_its_end() {
        let seen = Mutex::new(Vec::new());
        let f = |e: Event<'_>| seen.lock().unwrap().push(format!("{e:?}"));
        let p = Progress::new(&f);
        {
            let ph = p.phase("shards", 3);
            ph.set_done(1);
            ph.inc();
            ph.message("shorts_001.mcap: drape");
            p.note("resumed");
        }
        let seen = seen.into_inner().unwrap();
        assert_eq!(
            seen,
            [
                r#"Begin { phase: "shards", total: 3 }"#,
                r#"Advance { phase: "shards", done: 1, message: None }"#,
                r#"Advance { phase: "shards", done: 2, message: None }"#,
                r#"Advance { phase: "shards", done: 2, message: Some("shorts_001.mcap: drape") }"#,
                r#"Note("resumed")"#,
                r#"End { phase: "shards" }"#,
            ]
        );
        // NONE reports nothing and costs nothing.
        let ph = Progress::NONE.phase("x", 1);
        ph.inc();
    }
}
