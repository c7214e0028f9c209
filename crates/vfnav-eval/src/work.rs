//! Work spread over the cores: a queue of items handed to workers that each build their own
//! state once (models, caches), and the progress bar of a long run.

use std::sync::Mutex;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

pub(crate) fn bar(len: u64, what: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {what} ({{eta}} left) {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b
}

/// Runs `job` on every item of `items` with `workers` threads (at most one per item), each with
/// its worker made once by `init` on its thread, taking the next item as it gets free.
/// The results come back in the items' order; a worker that cannot be made fails the whole run.
pub(crate) fn work_queue<I: Copy + Sync, W, R: Send>(
    items: &[I],
    workers: usize,
    init: impl Fn() -> anyhow::Result<W> + Sync,
    job: impl Fn(&mut W, I) -> R + Sync,
) -> anyhow::Result<Vec<R>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    let workers = workers.clamp(1, items.len().max(1));
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| -> anyhow::Result<()> {
                    let mut w = init().inspect_err(|_| {
                        // The others stop after their current item.
                        next.store(items.len(), std::sync::atomic::Ordering::Relaxed);
                    })?;
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&item) = items.get(k) else { return Ok(()) };
                        let r = job(&mut w, item);
                        if let Ok(mut slot) = slots[k].lock() {
                            *slot = Some(r);
                        }
                    }
                })
            })
            .collect();
        for h in handles {
            h.join().map_err(|_| anyhow::anyhow!("an evaluation worker panicked"))??;
        }
        Ok(())
    })?;
    slots
        .into_iter()
        .map(|m| m.into_inner().ok().flatten().context("an evaluation job did not run"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_work_queue_keeps_order_makes_each_worker_once_and_fails_on_a_bad_worker() {
        let items: Vec<u64> = (0..50).collect();
        let made = std::sync::atomic::AtomicUsize::new(0);
        let out = work_queue(
            &items,
            3,
            || {
                made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                Ok(Vec::<u64>::new())
            },
            |seen: &mut Vec<u64>, k| {
                seen.push(k);
                k * k
            },
        )
        .unwrap_or_default();
        assert_eq!(out, items.iter().map(|k| k * k).collect::<Vec<_>>());
        let workers = made.load(std::sync::atomic::Ordering::Relaxed);
        assert_eq!(workers, 3);
        let e = work_queue(&items, 2, || -> anyhow::Result<()> { anyhow::bail!("no models here") }, |_, k| k);
        assert!(e.is_err_and(|e| e.to_string().contains("no models here")));
        let none: Vec<u64> = work_queue(&[], 2, || Ok(()), |_, k: u64| k).unwrap_or_default();
        assert!(none.is_empty());
    }
}
