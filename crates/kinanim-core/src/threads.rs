//! How many threads one long computation may start: one budget for the whole process.
//!
//! Long trials share their work over the cores (C3D decoding, filtering, residual analysis,
//! the angle pass). A batch that already runs several trials at once must not let each of them
//! start a thread per core again: its workers hand each trial a share of the cores
//! ([`with_budget`]), and the computations ask [`budget`]. Results never depend on it: every
//! parallel computation gives the same bits at any thread count.

use std::cell::Cell;

thread_local! {
    static BUDGET: Cell<Option<usize>> = const { Cell::new(None) };
}

/// The cores this process may use: `KINANIM_THREADS` if set to a positive number, else what
/// the system offers.
pub fn available() -> usize {
    std::env::var("KINANIM_THREADS")
        .ok()
        .and_then(|t| thread_count(&t))
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |t| t.get()))
}

/// A `KINANIM_THREADS` value's count: a positive whole number, or none.
fn thread_count(setting: &str) -> Option<usize> {
    setting.trim().parse::<usize>().ok().filter(|&t| t > 0)
}

/// What is wrong with `KINANIM_THREADS`, when it is set to anything but a positive whole number
/// (it is then ignored): for the program to say so.
pub fn env_warning() -> Option<String> {
    let v = std::env::var_os("KINANIM_THREADS")?;
    match v.to_str().and_then(thread_count) {
        Some(_) => None,
        None => Some(format!(
            "KINANIM_THREADS={:?} is not a positive whole number: ignored (every core is used)",
            v.to_string_lossy()
        )),
    }
}

/// Threads the current computation may use: the share set by [`with_budget`] on this thread,
/// else [`available`]. At least 1.
pub fn budget() -> usize {
    BUDGET.with(|b| b.get()).unwrap_or_else(available).max(1)
}

/// Runs `f` with this thread's budget set to `threads` (at least 1), restored afterwards.
pub fn with_budget<R>(threads: usize, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<usize>);
    impl Drop for Restore {
        fn drop(&mut self) {
            BUDGET.with(|b| b.set(self.0));
        }
    }
    let _restore = Restore(BUDGET.with(|b| b.replace(Some(threads.max(1)))));
    f()
}

/// The result of a scoped thread, its panic passed on to the caller (a thread's share of a
/// computation is never silently dropped: the parallel work gives its result or the panic the
/// same work gives on one thread).
pub fn join<T>(handle: std::thread::ScopedJoinHandle<'_, T>) -> T {
    handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// Every series cut into runs of `run` items, run by run: `runs` lists (the k-th holds each
/// series' k-th run, in the series' order; lists past the series' end are empty), for threads
/// that each write their own run of every series.
pub fn cut_runs<T>(series: &mut [Vec<T>], run: usize, runs: usize) -> Vec<Vec<&mut [T]>> {
    let mut out: Vec<Vec<&mut [T]>> = (0..runs).map(|_| Vec::with_capacity(series.len())).collect();
    for s in series.iter_mut() {
        for (r, c) in s.chunks_mut(run.max(1)).enumerate() {
            if let Some(o) = out.get_mut(r) {
                o.push(c);
            }
        }
    }
    out
}

/// `f` of every item, in the items' order: the items cut into `threads` runs computed at once
/// (on this thread alone for one thread or one item). Whatever the number of threads, each
/// item's result is the same and in its place; a panic in one is the caller's.
pub fn map_in_order<T: Sync, R: Send>(items: &[T], threads: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = threads.min(items.len());
    if threads <= 1 {
        return items.iter().map(f).collect();
    }
    let per = items.len().div_ceil(threads);
    std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> =
            items.chunks(per).map(|part| s.spawn(move || part.iter().map(f).collect::<Vec<_>>())).collect();
        handles.into_iter().flat_map(join).collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_holds_inside_and_is_restored_after() {
        let outside = budget();
        with_budget(1, || {
            assert_eq!(budget(), 1);
            with_budget(3, || assert_eq!(budget(), 3));
            assert_eq!(budget(), 1);
        });
        assert_eq!(budget(), outside);
        assert_eq!(with_budget(0, budget), 1);
    }

    #[test]
    fn map_in_order_keeps_the_order_at_any_thread_count() {
        let items: Vec<u64> = (0..1001).collect();
        let want: Vec<u64> = items.iter().map(|k| k * k).collect();
        for threads in [0, 1, 2, 3, 7, 5000] {
            assert_eq!(map_in_order(&items, threads, |k| k * k), want, "{threads} threads");
        }
        assert!(map_in_order(&[] as &[u64], 4, |k| *k).is_empty());
    }
}
