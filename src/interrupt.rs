//! Interrupts: `run`, `check` and `bench` take SIGINT and SIGTERM as a request to stop, not
//! a kill. The handler only records the signal; the harness looks between steps, finishes the
//! step it is in, writes every finished case, marks the cut case and the run `interrupted`
//! and lands its folder; `check` looks between finders and simulated steps, `bench` between
//! timed calls, and each reports what finished. The process exits with 128 + the signal (130,
//! 143). A second signal, once the first is recorded, ends the process at once; what it leaves
//! behind (a lock, a staging folder) names a dead process, which the next run on that folder
//! cleans up, or `run --resume` continues.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The first signal received, and whether one was.
struct Received {
    any: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

static RECEIVED: OnceLock<Received> = OnceLock::new();

#[cfg(feature = "full")]
/// Installs the handlers for SIGINT and SIGTERM; from then on the process stops only where
/// it looks at [`requested`], or at a second signal. Call it once, early, in a command that
/// looks.
pub fn install() -> std::io::Result<()> {
    let received = RECEIVED.get_or_init(|| Received {
        any: Arc::new(AtomicBool::new(false)),
        signal: Arc::new(AtomicUsize::new(0)),
    });
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Registered first, so it sees the flag before this signal sets it: a second signal.
        signal_hook::flag::register_conditional_shutdown(
            signal,
            128 + signal,
            received.any.clone(),
        )?;
        signal_hook::flag::register_usize(signal, received.signal.clone(), signal as usize)?;
        signal_hook::flag::register(signal, received.any.clone())?;
    }
    Ok(())
}

/// The signal that asked the process to stop, if one did.
pub fn requested() -> Option<i32> {
    let received = RECEIVED.get()?;
    if !received.any.load(Ordering::SeqCst) {
        return None;
    }
    Some(received.signal.load(Ordering::SeqCst) as i32)
}

/// A signal's conventional name, for messages.
pub fn signal_name(signal: i32) -> String {
    match signal {
        libc::SIGINT => "SIGINT".into(),
        libc::SIGTERM => "SIGTERM".into(),
        other => format!("signal {other}"),
    }
}
