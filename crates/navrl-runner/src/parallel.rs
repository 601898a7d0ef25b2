//! A work queue on scoped threads: the experiments' trainings and evaluations, one item per
//! thread at a time, results in item order.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `f` applied to every item on up to `threads` threads (at least one), the results in the
/// order of `items`. Each thread takes the next item not yet taken, so long and short items
/// share the threads well.
///
/// ```
/// let squares = navrl_runner::parallel::map(&[1, 2, 3, 4], 2, |x| x * x);
/// assert_eq!(squares, vec![1, 4, 9, 16]);
/// ```
pub fn map<T: Sync, R: Send>(items: &[T], threads: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    if threads <= 1 || items.len() <= 1 {
        return items.iter().map(f).collect();
    }
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..threads.min(items.len()) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(item) = items.get(i) else { break };
                    let r = f(item);
                    *slots[i].lock().expect("no panics while holding") = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| m.into_inner().expect("no panics").expect("every item ran"))
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn results_keep_the_item_order_whatever_the_threads() {
        let items: Vec<u64> = (0..37).collect();
        let slow_first = |x: &u64| {
            std::thread::sleep(std::time::Duration::from_millis(if *x < 3 {
                20
            } else {
                0
            }));
            x * 10
        };
        for threads in [0, 1, 2, 5, 64] {
            let got = super::map(&items, threads, slow_first);
            assert_eq!(got, items.iter().map(|x| x * 10).collect::<Vec<_>>());
        }
        assert!(super::map(&[] as &[u8], 2, |x| *x).is_empty());
    }
}
