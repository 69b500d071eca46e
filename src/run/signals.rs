//! Stopping a run by signal: the first SIGINT/SIGTERM stops scheduling new captures, a second
//! abandons the captures in flight (the caller then writes the partial report).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// Signal state shared by the run's workers: SIGINT/SIGTERM count and which came first.
#[derive(Debug, Default)]
pub struct Stop {
    count: AtomicUsize,
    first: AtomicUsize,
    /// Set after the second signal, by the thread that writes the partial report.
    pub abandoned: AtomicBool,
    /// Set (under the journal lock) when the run writes its final report: a late second
    /// signal then leaves the report to it.
    pub finishing: AtomicBool,
}

impl Stop {
    /// Whether a stop was requested (workers start no new capture).
    pub fn requested(&self) -> bool {
        self.count.load(Ordering::SeqCst) > 0
    }
    /// The name of the first signal received.
    pub fn signal_name(&self) -> &'static str {
        match self.first.load(Ordering::SeqCst) as i32 {
            libc::SIGTERM => "SIGTERM",
            _ => "SIGINT",
        }
    }
}

/// Installs SIGINT/SIGTERM handling (signal-hook): the first signal sets [`Stop::requested`];
/// the second calls `abandon` on the signal thread (which writes the partial report and exits).
pub fn install_signals(stop: Arc<Stop>, quiet: bool, abandon: impl Fn() + Send + 'static) -> anyhow::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new().name("luxcheck-signals".into()).spawn(move || {
        for sig in signals.forever() {
            let n = stop.count.fetch_add(1, Ordering::SeqCst) + 1;
            if n == 1 {
                stop.first.store(sig as usize, Ordering::SeqCst);
                if !quiet {
                    eprintln!("\nluxcheck: {}: finishing the captures in flight, starting no new ones (send it again to abandon them)", stop.signal_name());
                }
            } else {
                stop.abandoned.store(true, Ordering::SeqCst);
                if !quiet {
                    eprintln!("\nluxcheck: second signal: abandoning the captures in flight");
                }
                abandon();
            }
        }
    })?;
    Ok(())
}
