//! Progress reports of one plan (issue 19, item 10): Phase 1 per episode, pruning per lattice
//! state and Phase 2 per node, through the caller's one callback, from whichever worker did the
//! work (under a lock, at most about 100 reports per stage), and the cancel flag those loops poll.

use super::{PlanProgress, Stage};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// The caller's callback (if any) and what the current stage has done.
pub(crate) struct Reporter<'a> {
    callback: Mutex<Option<&'a mut (dyn FnMut(PlanProgress) + Send)>>,
    cancel: Option<&'a AtomicBool>,
    /// Units of the current stage done so far, and in all.
    done: AtomicUsize,
    total: AtomicUsize,
    /// Phase-1 run (alternation) in progress.
    run: AtomicUsize,
    /// Episodes done in the current Phase-1 run (for the `episode` field of later stages).
    episode: AtomicUsize,
    /// `planner.episodes`.
    episodes: usize,
}

impl<'a> Reporter<'a> {
    pub(crate) fn new(
        callback: Option<&'a mut (dyn FnMut(PlanProgress) + Send)>,
        cancel: Option<&'a AtomicBool>,
        episodes: usize,
    ) -> Self {
        Reporter {
            callback: Mutex::new(callback),
            cancel,
            done: AtomicUsize::new(0),
            total: AtomicUsize::new(0),
            run: AtomicUsize::new(0),
            episode: AtomicUsize::new(0),
            episodes,
        }
    }

    /// The cancel flag, if the caller gave one.
    pub(crate) fn cancel_flag(&self) -> Option<&'a AtomicBool> {
        self.cancel
    }

    /// Whether the caller asked the plan to stop.
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    fn send(&self, stage: Stage, done: usize, total: usize) {
        let mut cb = self.callback.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(cb) = cb.as_mut() {
            cb(PlanProgress {
                run: self.run.load(Ordering::Relaxed),
                episode: self.episode.load(Ordering::Relaxed),
                episodes: self.episodes,
                greedy_steps: None,
                stage,
                done,
                total,
            });
        }
    }

    /// Phase 1 of run `run` with the callback (None without one); its episodes are reported by
    /// `phase1::run` itself.
    pub(crate) fn phase1<T>(
        &self,
        run: usize,
        f: impl FnOnce(&mut Option<&mut (dyn FnMut(PlanProgress) + Send)>) -> T,
    ) -> T {
        self.run.store(run, Ordering::Relaxed);
        self.episode.store(0, Ordering::Relaxed);
        let mut guard = self.callback.lock().unwrap_or_else(|e| e.into_inner());
        let episode = &self.episode;
        let out = match guard.as_mut() {
            Some(cb) => {
                let mut tracked = |p: PlanProgress| {
                    episode.store(p.episode, Ordering::Relaxed);
                    cb(p)
                };
                let mut tracked: Option<&mut (dyn FnMut(PlanProgress) + Send)> = Some(&mut tracked);
                f(&mut tracked)
            }
            None => f(&mut None),
        };
        out
    }

    /// A stage of `total` units begins: reported as 0 of `total`.
    pub(crate) fn start(&self, stage: Stage, total: usize) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
        self.send(stage, 0, total);
    }

    /// `k` more units of the stage are done; reported when the count crosses a percent of the
    /// stage's total (and at the total).
    pub(crate) fn advance(&self, stage: Stage, k: usize) {
        let total = self.total.load(Ordering::Relaxed);
        if k == 0 || total == 0 {
            return;
        }
        let done = (self.done.fetch_add(k, Ordering::Relaxed) + k).min(total);
        let before = done.saturating_sub(k);
        let every = (total / 100).max(1);
        if done == total || before / every != done / every {
            self.send(stage, done, total);
        }
    }

    /// The stage ended (also early, when a first configuration succeeded): reported as `total` of `total`.
    pub(crate) fn finish(&self, stage: Stage) {
        let total = self.total.load(Ordering::Relaxed);
        if self.done.swap(total, Ordering::Relaxed) < total {
            self.send(stage, total, total);
        }
    }
}
