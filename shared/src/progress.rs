//! A sign of life from inside a long integration: [`integrate_on_grid`] calls [`step`]
//! after every step, and a hook installed on the integrating thread ([`install`]) runs at
//! the first step after each interval. A worker process sends its coordinator a heartbeat
//! from the hook, so a chunk may take far longer than the coordinator's timeout while the
//! worker still proves that it progresses; a stopped or stuck worker takes no steps and
//! sends nothing, even though its timer goes on.
//!
//! The clock is not read during integration: a timer thread raises the hook's flag once
//! per interval, and a step only loads one process-wide counter of raised flags (a plain
//! load on every target; it changes once per interval and only where a hook is
//! installed, so in the coordinator and in-process farms it never does). A raised flag
//! runs the hook at the very next step, however long steps take; no step allocates. The
//! hook never sees or changes the numbers.
//!
//! [`integrate_on_grid`]: crate::integrate::integrate_on_grid

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How many installed hooks are due (their flag raised, their hook not yet run).
static DUE: AtomicUsize = AtomicUsize::new(0);

/// One installed hook: its flag (raised by its timer) and the hook.
struct Hook {
    due: Arc<AtomicBool>,
    run: Box<dyn FnMut()>,
}

thread_local! {
    static HOOK: RefCell<Option<Hook>> = const { RefCell::new(None) };
}

/// One integration step was taken on this thread: runs this thread's hook if its interval
/// has passed since it last ran.
#[inline]
pub fn step() {
    if DUE.load(Ordering::Relaxed) != 0 {
        due();
    }
}

#[cold]
fn due() {
    HOOK.with(|h| {
        // A hook that integrates (it should not) does not re-enter itself.
        let Ok(mut h) = h.try_borrow_mut() else {
            return;
        };
        // Another thread's hook may be the due one: this thread has nothing to do.
        let Some(h) = h.as_mut() else {
            return;
        };
        if h.due.swap(false, Ordering::Relaxed) {
            DUE.fetch_sub(1, Ordering::Relaxed);
            (h.run)();
        }
    });
}

/// Raises `flag` (counting it in [`DUE`] once).
fn raise(flag: &AtomicBool) {
    if !flag.swap(true, Ordering::Relaxed) {
        DUE.fetch_add(1, Ordering::Relaxed);
    }
}

/// While the returned guard lives, `hook` runs on this thread at the first integration
/// step after each `every` (at least 1 ms); between two runs at least `every` passes.
/// Replaces a hook installed before on this thread; dropping the guard removes the hook
/// and stops its timer thread.
pub fn install(every: Duration, hook: impl FnMut() + 'static) -> Installed {
    let every = every.max(Duration::from_millis(1));
    let due = Arc::new(AtomicBool::new(false));
    let stop = Arc::new((Mutex::new(false), Condvar::new()));
    let timer = {
        let (due, stop) = (due.clone(), stop.clone());
        std::thread::Builder::new()
            .name("progress-timer".into())
            .spawn(move || {
                let (lock, wake) = &*stop;
                let mut stopped = lock.lock().unwrap_or_else(|e| e.into_inner());
                let mut next = Instant::now() + every;
                while !*stopped {
                    let now = Instant::now();
                    if now >= next {
                        raise(&due);
                        next = now + every;
                        continue;
                    }
                    stopped = wake
                        .wait_timeout(stopped, next - now)
                        .unwrap_or_else(|e| e.into_inner())
                        .0;
                }
            })
            .ok()
    };
    let old = HOOK.with(|h| {
        h.borrow_mut().replace(Hook {
            due,
            run: Box::new(hook),
        })
    });
    drop_hook(old);
    Installed {
        stop,
        timer,
        _not_send: std::marker::PhantomData,
    }
}

/// A removed hook's flag no longer counts.
fn drop_hook(h: Option<Hook>) {
    if let Some(h) = h {
        if h.due.swap(false, Ordering::Relaxed) {
            DUE.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

/// Removes the hook of [`install`] and stops its timer when dropped (on the thread that
/// installed it).
pub struct Installed {
    stop: Arc<(Mutex<bool>, Condvar)>,
    timer: Option<JoinHandle<()>>,
    _not_send: std::marker::PhantomData<*const ()>,
}

impl Drop for Installed {
    fn drop(&mut self) {
        let (lock, wake) = &*self.stop;
        *lock.lock().unwrap_or_else(|e| e.into_inner()) = true;
        wake.notify_all();
        if let Some(t) = self.timer.take() {
            let _ = t.join();
        }
        let old = HOOK.with(|h| h.try_borrow_mut().ok().and_then(|mut h| h.take()));
        drop_hook(old);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;
    use std::rc::Rc;

    fn steps_for(d: Duration, step_time: Duration) {
        let t0 = Instant::now();
        while t0.elapsed() < d {
            if !step_time.is_zero() {
                std::thread::sleep(step_time);
            }
            step();
        }
    }

    /// The hook runs while steps are taken, at most once per interval (fast steps or
    /// slow ones), not without steps, and not after its guard is gone.
    #[test]
    fn the_hook_runs_once_per_interval_while_steps_are_taken() {
        let calls = Rc::new(Cell::new(0u32));
        let c = calls.clone();
        let guard = install(Duration::from_millis(20), move || c.set(c.get() + 1));
        steps_for(Duration::from_millis(210), Duration::ZERO);
        let n = calls.get();
        assert!((3..=10).contains(&n), "{n} calls in 210 ms at 20 ms");
        // Steps that take long (a few ms each) still beat, soon after each interval.
        calls.set(0);
        steps_for(Duration::from_millis(200), Duration::from_millis(3));
        let n = calls.get();
        assert!((3..=10).contains(&n), "{n} calls in 200 ms of slow steps");
        // No steps, no calls; the first step after a pause runs the hook once.
        calls.set(0);
        std::thread::sleep(Duration::from_millis(100));
        assert_eq!(calls.get(), 0);
        step();
        step();
        assert_eq!(calls.get(), 1);
        drop(guard);
        calls.set(0);
        std::thread::sleep(Duration::from_millis(30));
        steps_for(Duration::from_millis(50), Duration::ZERO);
        assert_eq!(calls.get(), 0, "no hook after its guard is dropped");
    }
}
