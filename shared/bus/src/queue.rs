//! A topic read in order, every sample, sleeping between them: [`Queue`].
//!
//! A [`Subscriber`]'s own `wait` returns the newest sample and drops the older ones, and a
//! subscriber with an event listener collects one notification per sample, which pile up if
//! it is only drained. So a loop that must see every sample (the observer's states and
//! commands, the behavior's states) reads two subscribers of the one topic, both on its one
//! node ([`Bus::queue`]), each of which gets every sample: `data`, without an event listener,
//! queues up to [`qos::MAX_SUBSCRIBER_BUFFER`] samples and is drained; `wake`, with the bus's
//! wake mode, holds one sample and only sleeps until the next arrives.

#[cfg(doc)]
use crate::{qos, Bus};
use crate::{BusError, Payload, Subscriber};
use std::time::Duration;

/// Every sample of one topic, oldest first, and a wait for the next.
pub struct Queue<T: Payload> {
    wake: Subscriber<T>,
    data: Subscriber<T>,
}

impl<T: Payload> Queue<T> {
    /// The queue of a waking subscriber (buffer 1) and a drained one ([`Bus::queue`]).
    pub(crate) fn from_parts(wake: Subscriber<T>, data: Subscriber<T>) -> Self {
        Self { wake, data }
    }

    /// Calls `f` with every queued sample, oldest first; returns how many.
    pub fn drain(&self, f: impl FnMut(T)) -> Result<usize, BusError> {
        self.data.drain(f)
    }

    /// The queued samples copied into `buf`, oldest first; returns how many.
    pub fn drain_into(&self, buf: &mut [T]) -> Result<usize, BusError> {
        self.data.drain_into(buf)
    }

    /// Sleeps until a sample arrives (or one arrived since the last wait), a signal, or
    /// `timeout`.
    pub fn wait(&self, timeout: Duration) -> Result<(), BusError> {
        self.wake.wait(timeout).map(|_| ())
    }
}
