//! A topic read in order, every sample, sleeping between them: [`Queue`].
//!
//! A [`Subscriber`]'s own `wait` returns the newest sample and drops the older ones, and a
//! subscriber with an event listener collects one notification per sample, which pile up if
//! it is only drained. So a loop that must see every sample (the observer's states and
//! commands, the behavior's states) holds two subscribers of the one topic, each of which gets
//! every sample: `data`, on a node without events (`Wake::Spin`), queues up to
//! [`qos::MAX_SUBSCRIBER_BUFFER`] samples and is drained; `wake`, on the event node, holds one
//! sample and only sleeps until the next arrives.

use crate::{qos, Bus, BusError, Payload, Subscriber, Topic};
use std::time::Duration;

/// Every sample of one topic, oldest first, and a wait for the next.
pub struct Queue<T: Payload> {
    wake: Subscriber<T>,
    data: Subscriber<T>,
}

impl<T: Payload> Queue<T> {
    /// Subscribes to `topic` twice: to wake on `events` (a `Wake::Event` node) and to queue on
    /// `polled` (a `Wake::Spin` node, which may hold other drained subscribers too).
    pub fn new(events: &Bus, polled: &Bus, topic: Topic) -> Result<Self, BusError> {
        Ok(Self {
            wake: events.subscriber_with_buffer::<T>(topic, 1)?,
            data: polled.subscriber_with_buffer::<T>(topic, qos::MAX_SUBSCRIBER_BUFFER)?,
        })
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
