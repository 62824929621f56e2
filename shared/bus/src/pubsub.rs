//! Typed publisher and subscriber ports for one topic.
//!
//! After creation, [`Subscriber::latest`], [`Subscriber::drain`] and [`Subscriber::wait`]
//! allocate nothing: samples are copied out of shared memory, and errors carry the service name
//! as a shared `Arc<str>`. [`Publisher::send`] writes into shared memory but iceoryx2 0.10
//! boxes one small reference-counted handle per loaned sample (48 bytes, freed on send): the
//! one heap allocation per message the bus cannot avoid, counted by `tests/no_alloc.rs`.

use std::fmt::Debug;
use std::io;
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::{FileDescriptor, FileDescriptorBased, ZeroCopySend};
use iceoryx2::service::ipc;

use crate::bus::Wake;
use crate::error::BusError;
use crate::names::Topic;

/// What may travel over the bus: plain-old-data, `ZeroCopySend` types (see [`crate::payload`]).
/// Implemented for every such type, including the payloads later crates define.
pub trait Payload: Debug + Copy + ZeroCopySend + 'static {}

impl<T: Debug + Copy + ZeroCopySend + 'static> Payload for T {}

/// Sends `T` on one topic and wakes the topic's `Wake::Event` subscribers.
#[derive(Debug)]
pub struct Publisher<T: Payload> {
    topic: Topic,
    service: Arc<str>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
}

impl<T: Payload> Publisher<T> {
    pub(crate) fn new(
        topic: Topic,
        service: Arc<str>,
        publisher: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
        notifier: Notifier<ipc::Service>,
    ) -> Self {
        Self { topic, service, publisher, notifier }
    }

    /// The topic this publisher sends on.
    pub fn topic(&self) -> Topic {
        self.topic
    }

    /// The full service name, `<prefix>/<topic>`.
    pub fn service_name(&self) -> &str {
        &self.service
    }

    /// Delivers `value` to every subscriber of the topic, then notifies their listeners.
    ///
    /// Never blocks: a subscriber whose queue is full loses its oldest sample. An error from the
    /// notification means the sample was delivered but `Wake::Event` subscribers may sleep
    /// until their timeout.
    pub fn send(&self, value: T) -> Result<(), BusError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| BusError::service(&self.service, "loan a sample", e))?;
        let delivered = sample
            .write_payload(value)
            .send()
            .map_err(|e| BusError::service(&self.service, "send a sample", e))?;
        // No subscriber, no listener waiting for this sample: skip the notification.
        if delivered > 0 {
            self.notifier
                .notify()
                .map_err(|e| BusError::service(&self.service, "notify the listeners", e))?;
        }
        Ok(())
    }
}

/// Receives `T` on one topic.
#[derive(Debug)]
pub struct Subscriber<T: Payload> {
    topic: Topic,
    service: Arc<str>,
    wake: Wake,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    // Present exactly when `wake` is `Wake::Event`.
    listener: Option<Listener<ipc::Service>>,
}

impl<T: Payload> Subscriber<T> {
    pub(crate) fn new(
        topic: Topic,
        service: Arc<str>,
        wake: Wake,
        subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
        listener: Option<Listener<ipc::Service>>,
    ) -> Self {
        Self { topic, service, wake, subscriber, listener }
    }

    /// The topic this subscriber receives.
    pub fn topic(&self) -> Topic {
        self.topic
    }

    /// The full service name, `<prefix>/<topic>`.
    pub fn service_name(&self) -> &str {
        &self.service
    }

    /// How [`Subscriber::wait`] waits.
    pub fn wake(&self) -> Wake {
        self.wake
    }

    /// The listener of the topic's event service (with `Wake::Event` only), to attach to an
    /// iceoryx2 `WaitSet` when one loop waits on several topics. After a wake-up, consume its
    /// notifications with `Listener::try_wait` and read samples with [`Subscriber::latest`].
    pub fn listener(&self) -> Option<&Listener<ipc::Service>> {
        self.listener.as_ref()
    }

    /// Calls `f` with every queued sample, oldest first, and returns how many there were.
    ///
    /// With several publishers on one topic, samples are ordered per publisher only.
    pub fn drain(&self, mut f: impl FnMut(T)) -> Result<usize, BusError> {
        let mut count = 0;
        loop {
            let sample = self
                .subscriber
                .receive()
                .map_err(|e| BusError::service(&self.service, "receive a sample", e))?;
            match sample {
                // Copy out and release the shared-memory sample at once, so the subscriber
                // never holds more than one.
                Some(sample) => {
                    f(*sample.payload());
                    count += 1;
                }
                None => return Ok(count),
            }
        }
    }

    /// Copies the queued samples, oldest first, into `buf` and returns how many it holds now;
    /// samples beyond its length are received and dropped (a subscriber's queue is at most
    /// [`crate::qos::MAX_SUBSCRIBER_BUFFER`] long, the size a loop gives `buf`).
    pub fn drain_into(&self, buf: &mut [T]) -> Result<usize, BusError> {
        let mut count = 0;
        self.drain(|s| {
            if let Some(slot) = buf.get_mut(count) {
                *slot = s;
                count += 1;
            }
        })?;
        Ok(count)
    }

    /// The newest sample received since the last call, or `None` if nothing new arrived.
    /// Older queued samples are discarded.
    pub fn latest(&self) -> Result<Option<T>, BusError> {
        let mut newest = None;
        self.drain(|v| newest = Some(v))?;
        Ok(newest)
    }

    /// Waits until a sample arrives or `timeout` passes, and returns the newest one (`None` on
    /// timeout). A sample already queued returns at once.
    ///
    /// With `Wake::Event` this sleeps on the topic's event; with `Wake::Spin` it busy-polls.
    /// A signal interrupting the sleep returns early (with whatever is queued), so a process
    /// can check its shutdown flag.
    pub fn wait(&self, timeout: Duration) -> Result<Option<T>, BusError> {
        match &self.listener {
            Some(listener) => self.wait_event(listener, timeout),
            None => self.wait_spin(timeout),
        }
    }

    fn wait_event(
        &self,
        listener: &Listener<ipc::Service>,
        timeout: Duration,
    ) -> Result<Option<T>, BusError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            // Consume notifications first, then look at the queue: a sample sent after this
            // point leaves a fresh notification, so the sleep below cannot miss it.
            listener
                .try_wait(|_| {})
                .map_err(|e| BusError::service(&self.service, "consume notifications", e))?;
            if let Some(v) = self.latest()? {
                return Ok(Some(v));
            }
            let remaining = match deadline {
                Some(deadline) => {
                    let now = Instant::now();
                    if now >= deadline {
                        return Ok(None);
                    }
                    Some(deadline - now)
                }
                None => None,
            };
            // Not `Listener::timed_wait`: it sleeps via SO_RCVTIMEO, which the kernel rounds up
            // to scheduler ticks (several ms), far too coarse for a 1 kHz loop. `ppoll` on the
            // listener's socket sleeps on a high-resolution timer.
            match poll_readable(listener.file_descriptor(), remaining) {
                Ok(Readiness::Ready | Readiness::TimedOut) => {}
                Ok(Readiness::Interrupted) => return self.latest(),
                Err(error) => {
                    return Err(BusError::Os {
                        service: Arc::clone(&self.service),
                        op: "wait for a notification",
                        error,
                    })
                }
            }
        }
    }

    fn wait_spin(&self, timeout: Duration) -> Result<Option<T>, BusError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            if let Some(v) = self.latest()? {
                return Ok(Some(v));
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return Ok(None);
            }
            std::hint::spin_loop();
        }
    }
}

enum Readiness {
    Ready,
    TimedOut,
    Interrupted,
}

/// Sleeps until `fd` is readable or `timeout` (`None`: forever) passes.
fn poll_readable(fd: &FileDescriptor, timeout: Option<Duration>) -> io::Result<Readiness> {
    let mut pollfd = libc::pollfd {
        // SAFETY: the descriptor is only used for this call, while the listener owning it is
        // borrowed, so it stays open; it is never closed or stored.
        fd: unsafe { fd.native_handle() },
        events: libc::POLLIN,
        revents: 0,
    };
    let timespec = timeout.map(|t| libc::timespec {
        tv_sec: libc::time_t::try_from(t.as_secs()).unwrap_or(libc::time_t::MAX),
        // Below 10⁹, fits every `c_long`.
        tv_nsec: t.subsec_nanos() as libc::c_long,
    });
    let timespec_ptr = timespec.as_ref().map_or(std::ptr::null(), |t| t as *const libc::timespec);
    // SAFETY: `pollfd` is one valid, writable entry (count 1); `timespec_ptr` is null (wait
    // forever) or points to `timespec`, alive until the call returns; a null signal mask leaves
    // the thread's mask unchanged.
    let rc = unsafe { libc::ppoll(&mut pollfd, 1, timespec_ptr, std::ptr::null()) };
    match rc {
        0 => Ok(Readiness::TimedOut),
        n if n > 0 => {
            if pollfd.revents & (libc::POLLERR | libc::POLLNVAL) != 0 {
                // Without this the caller would spin on a broken descriptor.
                Err(io::Error::other("the listener socket reports an error"))
            } else {
                Ok(Readiness::Ready)
            }
        }
        _ => {
            let error = io::Error::last_os_error();
            if error.kind() == io::ErrorKind::Interrupted {
                Ok(Readiness::Interrupted)
            } else {
                Err(error)
            }
        }
    }
}
