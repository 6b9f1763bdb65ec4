//! Callback gate: lets an undeclare (or a session close) wait until every in-flight C callback
//! of an entity has returned, so the C side may free the callback's context right after.

use std::cell::RefCell;
use std::sync::{Arc, Condvar, Mutex};

struct State {
    open: bool,
    in_flight: usize,
}

pub(crate) struct Gate {
    state: Mutex<State>,
    idle: Condvar,
}

thread_local! {
    // Gates whose callback is running on this thread (callbacks may nest through local delivery).
    static ACTIVE: RefCell<Vec<usize>> = const { RefCell::new(Vec::new()) };
}

/// Held while one callback runs; leaving it lets a waiting close() proceed.
pub(crate) struct Pass<'a> {
    gate: &'a Gate,
}

impl Gate {
    pub fn new() -> Arc<Gate> {
        Arc::new(Gate {
            state: Mutex::new(State {
                open: true,
                in_flight: 0,
            }),
            idle: Condvar::new(),
        })
    }

    fn id(&self) -> usize {
        self as *const Gate as usize
    }

    /// Admits one callback run, or None once the gate is closed.
    pub fn enter(&self) -> Option<Pass<'_>> {
        let mut st = self.state.lock().unwrap_or_else(|p| p.into_inner());
        if !st.open {
            return None;
        }
        st.in_flight += 1;
        drop(st);
        ACTIVE.with(|a| a.borrow_mut().push(self.id()));
        Some(Pass { gate: self })
    }

    /// Closes the gate and waits for callbacks in flight on other threads. Runs of this gate's
    /// callback on the calling thread (undeclare from inside its own callback) are not waited for,
    /// which would deadlock.
    pub fn close(&self) {
        let mine = ACTIVE.with(|a| a.borrow().iter().filter(|&&g| g == self.id()).count());
        let mut st = self.state.lock().unwrap_or_else(|p| p.into_inner());
        st.open = false;
        while st.in_flight > mine {
            st = self.idle.wait(st).unwrap_or_else(|p| p.into_inner());
        }
    }
}

impl Drop for Pass<'_> {
    fn drop(&mut self) {
        let id = self.gate.id();
        ACTIVE.with(|a| {
            let mut a = a.borrow_mut();
            if let Some(pos) = a.iter().rposition(|&g| g == id) {
                a.remove(pos);
            }
        });
        let mut st = self.gate.state.lock().unwrap_or_else(|p| p.into_inner());
        st.in_flight -= 1;
        if st.in_flight == 0 || !st.open {
            self.gate.idle.notify_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Duration;

    #[test]
    fn close_waits_for_a_callback_on_another_thread() {
        let gate = Gate::new();
        let done = Arc::new(AtomicBool::new(false));
        let (g, d) = (gate.clone(), done.clone());
        let (tx, rx) = std::sync::mpsc::channel();
        let t = std::thread::spawn(move || {
            let _pass = g.enter().unwrap();
            tx.send(()).unwrap();
            std::thread::sleep(Duration::from_millis(100));
            d.store(true, Ordering::SeqCst);
        });
        rx.recv().unwrap();
        gate.close();
        assert!(
            done.load(Ordering::SeqCst),
            "close returned while a callback was running"
        );
        assert!(gate.enter().is_none(), "a closed gate admits no callback");
        t.join().unwrap();
    }

    #[test]
    fn close_from_inside_own_callback_does_not_deadlock() {
        let gate = Gate::new();
        let _pass = gate.enter().unwrap();
        gate.close();
        assert!(gate.enter().is_none());
    }
}
