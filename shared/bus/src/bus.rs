//! The per-process handle on the bus: one iceoryx2 node, the topic prefix and the wake strategy.
//!
//! All services are opened with the same quality-of-service settings ([`qos`]), because
//! iceoryx2 refuses to open an existing service with incompatible settings: whichever process
//! comes first creates the service, the others open it.

use std::sync::Arc;
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeBuilder, NodeState, NodeView};
use iceoryx2::prelude::{CallbackProgression, NodeName, ServiceName, SignalHandlingMode};
use iceoryx2::service::ipc;

use crate::error::BusError;
use crate::names::{ServiceNames, Topic};
use crate::pubsub::{Payload, Publisher, Subscriber};
use crate::queue::Queue;

/// Quality-of-service settings of every bus service, chosen for a 1 kHz control loop where
/// consumers want the newest sample and a producer must never wait for a consumer.
pub mod qos {
    /// Publishers per service: the producer plus spares for alternative command sources and
    /// test probes.
    pub const MAX_PUBLISHERS: usize = 8;
    /// Subscribers per service: gateway, observer, behavior, recorder and test probes.
    pub const MAX_SUBSCRIBERS: usize = 8;
    /// Nodes (processes, or bus handles) that may open one service.
    pub const MAX_NODES: usize = 16;
    /// Samples a publisher keeps for late subscribers: the newest one. iceoryx2 hands it over
    /// when the *publisher* next updates its connections (on its next send), not when the
    /// subscriber connects, so a late subscriber of a silent publisher still sees nothing.
    pub const HISTORY_SIZE: usize = 1;
    /// Queue depth of a latest-value subscriber ([`crate::Bus::subscriber`]). With safe overflow
    /// the oldest sample is overwritten, so a consumer that falls behind sees only fresh data.
    pub const SUBSCRIBER_BUFFER: usize = 2;
    /// Largest queue a subscriber may ask for ([`crate::Bus::subscriber_with_buffer`]), e.g. a
    /// recorder that drains every sample in batches. Fixed when the service is created.
    pub const MAX_SUBSCRIBER_BUFFER: usize = 16;
    /// Samples a subscriber may hold at once; the bus copies each out and releases it at once.
    pub const SUBSCRIBER_MAX_BORROWED: usize = 2;
    /// Samples a publisher may have loaned at once; the bus loans, writes and sends one.
    pub const PUBLISHER_MAX_LOANED: usize = 1;
    /// Full subscriber queues overwrite their oldest sample instead of blocking the publisher.
    pub const SAFE_OVERFLOW: bool = true;
    /// Only relevant without safe overflow; set anyway so a publisher never retries.
    pub const BACKPRESSURE: iceoryx2::port::backpressure_strategy::BackpressureStrategy =
        iceoryx2::port::backpressure_strategy::BackpressureStrategy::DiscardData;
}

type PubSubFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
type EventFactory = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// How a subscriber waits for the next sample in [`Subscriber::wait`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wake {
    /// Sleep on an iceoryx2 event (one per topic, notified by every publisher) until a sample
    /// arrives or the timeout passes. Costs a wake-up latency, frees the core.
    #[default]
    Event,
    /// Busy-poll the subscriber queue. Lowest latency, burns one core per waiting process.
    Spin,
}

/// One process's connection to the bus under a prefix. Dropping it (and all its ports) removes
/// the process's shared-memory resources; services disappear with their last user.
///
/// The node is `Send`; the ports it creates are not (iceoryx2's `ipc` service is
/// single-threaded), so create ports in the thread that uses them.
#[derive(Debug)]
pub struct Bus {
    node: Node<ipc::Service>,
    names: ServiceNames,
    wake: Wake,
}

impl Bus {
    /// Connects to the bus under `prefix` with an unnamed node.
    pub fn new(prefix: &str, wake: Wake) -> Result<Self, BusError> {
        Self::build(prefix, None, wake)
    }

    /// Connects to the bus under `prefix` with a node named `node_name` (shown by iceoryx2
    /// tooling, e.g. "gateway"; at most 128 bytes).
    pub fn named(prefix: &str, node_name: &str, wake: Wake) -> Result<Self, BusError> {
        Self::build(prefix, Some(node_name), wake)
    }

    fn build(prefix: &str, node_name: Option<&str>, wake: Wake) -> Result<Self, BusError> {
        let names = ServiceNames::new(prefix)?;
        let mut builder = NodeBuilder::new()
            .config(&bus_config())
            // The services own their signal handling; the bus must not install SIGINT/SIGTERM
            // handlers behind their back.
            .signal_handling_mode(SignalHandlingMode::Disabled);
        if let Some(name) = node_name {
            NodeName::new(name).map_err(|e| BusError::InvalidNodeName {
                name: name.to_owned(),
                reason: format!("{e:?} (at most {} bytes)", NodeName::max_len()),
            })?;
        }
        // The node carries its prefix in its name, so that [`nodes_under`] can tell a prefix
        // in use.
        let full = node_label(node_name.unwrap_or(""), prefix);
        let label = NodeName::new(&full).map_err(|e| BusError::InvalidNodeName {
            name: full.clone(),
            reason: format!("{e:?} (at most {} bytes)", NodeName::max_len()),
        })?;
        builder = builder.name(&label);
        let node = builder
            .create::<ipc::Service>()
            .map_err(|error| BusError::Node { prefix: prefix.to_owned(), error })?;
        Ok(Self { node, names, wake })
    }

    /// The prefix all topics live under.
    pub fn prefix(&self) -> &str {
        self.names.prefix()
    }

    /// The wake strategy of subscribers created by this bus.
    pub fn wake(&self) -> Wake {
        self.wake
    }

    /// The full service name of `topic`: `<prefix>/<topic>`.
    pub fn service_name(&self, topic: Topic) -> &str {
        self.names.get(topic)
    }

    /// The underlying iceoryx2 node, for what the bus does not wrap.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// A publisher of `T` on `topic`, creating the service if no process has yet.
    ///
    /// Fails if the service exists with another payload type, or its publisher limit
    /// ([`qos::MAX_PUBLISHERS`]) is reached.
    pub fn publisher<T: Payload>(&self, topic: Topic) -> Result<Publisher<T>, BusError> {
        let name: Arc<str> = Arc::from(self.service_name(topic));
        let service_name = self.iceoryx_name(&name)?;
        let service = self.open_pubsub_service::<T>(&name, &service_name)?;
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(qos::PUBLISHER_MAX_LOANED)
            .backpressure_strategy(qos::BACKPRESSURE)
            .create()
            .map_err(|e| BusError::service(&name, "create a publisher", e))?;
        // Every publisher notifies, whatever its own wake mode, so that subscribers in other
        // processes may use `Wake::Event` independently.
        let events = self.open_event_service(&name, &service_name)?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|e| BusError::service(&name, "create a notifier", e))?;
        Ok(Publisher::new(topic, name, publisher, notifier))
    }

    /// A latest-value subscriber of `T` on `topic` (queue of [`qos::SUBSCRIBER_BUFFER`]),
    /// creating the service if no process has yet.
    pub fn subscriber<T: Payload>(&self, topic: Topic) -> Result<Subscriber<T>, BusError> {
        self.subscriber_with_buffer(topic, qos::SUBSCRIBER_BUFFER)
    }

    /// A subscriber with a queue of `buffer` samples (1..=[`qos::MAX_SUBSCRIBER_BUFFER`];
    /// larger values are clamped), for consumers that want every sample, e.g. a recorder
    /// calling [`Subscriber::drain`] less often than the publisher sends.
    pub fn subscriber_with_buffer<T: Payload>(
        &self,
        topic: Topic,
        buffer: usize,
    ) -> Result<Subscriber<T>, BusError> {
        self.subscriber_waking(topic, buffer, self.wake)
    }

    /// A subscriber that is only drained, never waited on, whatever this bus's wake mode: it
    /// has no event listener, whose one notification per sample would pile up undrained.
    pub fn polled_subscriber<T: Payload>(
        &self,
        topic: Topic,
        buffer: usize,
    ) -> Result<Subscriber<T>, BusError> {
        self.subscriber_waking(topic, buffer, Wake::Spin)
    }

    /// Every sample of `topic` in order, and a wait that wakes on the next ([`Queue`]).
    pub fn queue<T: Payload>(&self, topic: Topic) -> Result<Queue<T>, BusError> {
        Ok(Queue::from_parts(
            self.subscriber_with_buffer::<T>(topic, 1)?,
            self.polled_subscriber::<T>(topic, qos::MAX_SUBSCRIBER_BUFFER)?,
        ))
    }

    fn subscriber_waking<T: Payload>(
        &self,
        topic: Topic,
        buffer: usize,
        wake: Wake,
    ) -> Result<Subscriber<T>, BusError> {
        let name: Arc<str> = Arc::from(self.service_name(topic));
        let service_name = self.iceoryx_name(&name)?;
        let service = self.open_pubsub_service::<T>(&name, &service_name)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, qos::MAX_SUBSCRIBER_BUFFER))
            .create()
            .map_err(|e| BusError::service(&name, "create a subscriber", e))?;
        let listener = match wake {
            Wake::Event => {
                let events = self.open_event_service(&name, &service_name)?;
                Some(
                    events
                        .listener_builder()
                        .create()
                        .map_err(|e| BusError::service(&name, "create a listener", e))?,
                )
            }
            Wake::Spin => None,
        };
        Ok(Subscriber::new(topic, name, wake, subscriber, listener))
    }

    /// Removes the stale resources of crashed processes' nodes (see [`cleanup_dead_nodes`]).
    pub fn cleanup_dead_nodes(&self) -> CleanupReport {
        let state = self.node.try_cleanup_dead_nodes();
        CleanupReport { cleaned: state.cleanups, failed: state.failed_cleanups }
    }

    fn iceoryx_name(&self, name: &Arc<str>) -> Result<ServiceName, BusError> {
        ServiceName::new(name).map_err(|e| BusError::service(name, "use the service name", e))
    }

    fn open_pubsub_service<T: Payload>(
        &self,
        name: &Arc<str>,
        service_name: &ServiceName,
    ) -> Result<PubSubFactory<T>, BusError> {
        self.node
            .service_builder(service_name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(qos::SAFE_OVERFLOW)
            .history_size(qos::HISTORY_SIZE)
            .subscriber_max_buffer_size(qos::MAX_SUBSCRIBER_BUFFER)
            .subscriber_max_borrowed_samples(qos::SUBSCRIBER_MAX_BORROWED)
            .max_publishers(qos::MAX_PUBLISHERS)
            .max_subscribers(qos::MAX_SUBSCRIBERS)
            .max_nodes(qos::MAX_NODES)
            .open_or_create()
            .map_err(|e| BusError::service(name, "open or create the publish-subscribe service", e))
    }

    // The event service shares the topic's name: iceoryx2 keys services by name *and*
    // messaging pattern, so `<prefix>/state` exists once as publish-subscribe, once as event.
    fn open_event_service(
        &self,
        name: &Arc<str>,
        service_name: &ServiceName,
    ) -> Result<EventFactory, BusError> {
        self.node
            .service_builder(service_name)
            .event()
            .max_notifiers(qos::MAX_PUBLISHERS)
            .max_listeners(qos::MAX_SUBSCRIBERS)
            .max_nodes(qos::MAX_NODES)
            .open_or_create()
            .map_err(|e| BusError::service(name, "open or create the event service", e))
    }
}

/// The iceoryx2 configuration of every bus node: the built-in defaults (root `/tmp/iceoryx2/`,
/// shared memory in `/dev/shm` with the `iox2_` prefix).
///
/// Deliberately not `Config::global_config()`: that one loads `config/iceoryx2.toml` relative to
/// the *working directory* (then `~/.config/iceoryx2/`, then `/etc/iceoryx2/`), and this project
/// has its own `config/` directory; a stray file there must not change the bus.
fn bus_config() -> Config {
    Config::default()
}

/// Result of removing dead nodes' resources.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CleanupReport {
    /// Dead nodes whose resources were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be removed (no permission, or another process is cleaning
    /// them up right now).
    pub failed: u64,
}

/// Removes the shared-memory resources left behind by processes that died without dropping their
/// bus (crash, `SIGKILL`), on the whole machine, and their registrations in the services.
///
/// iceoryx2 already does this whenever a node is created or a service is opened, so it is
/// rarely needed; test harnesses and the CLI call it before starting a run. Needs no [`Bus`].
pub fn cleanup_dead_nodes() -> Result<CleanupReport, BusError> {
    let config = bus_config();
    let mut report = CleanupReport::default();
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Dead(view) = state {
            match view.blocking_remove_stale_resources(Duration::from_millis(100)) {
                Ok(()) => report.cleaned += 1,
                Err(_) => report.failed += 1,
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|error| BusError::NodeList { error })?;
    Ok(report)
}

/// The iceoryx2 name of a node named `name` under `prefix`: `name@prefix`, cut to the 128
/// bytes iceoryx2 allows (prefixes and node names are ASCII).
fn node_label(name: &str, prefix: &str) -> String {
    let mut label = format!("{name}@{prefix}");
    label.truncate(NodeName::max_len());
    label
}

/// A live process's node under a prefix: its name (`gateway`, `sim-recorder`, … or empty)
/// and its process id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveNode {
    pub name: String,
    pub pid: i32,
}

/// The nodes of live processes under `prefix` (made by [`Bus::new`] or [`Bus::named`]): a
/// prefix in use. Dead nodes are not counted; nodes iceoryx2 cannot inspect are skipped.
pub fn nodes_under(prefix: &str) -> Result<Vec<LiveNode>, BusError> {
    let config = bus_config();
    let mut found = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(details) = view.details() {
                let label = details.name().as_str();
                if let Some((name, _)) = label.split_once('@') {
                    if label == node_label(name, prefix) {
                        found.push(LiveNode {
                            name: name.to_owned(),
                            pid: details.process_id().value(),
                        });
                    }
                }
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|error| BusError::NodeList { error })?;
    Ok(found)
}

/// A live process's node under any prefix: its name, its prefix and its process id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PrefixedNode {
    pub name: String,
    pub prefix: String,
    pub pid: i32,
}

/// The nodes of live processes named `name` (made by [`Bus::named`]) under every prefix: e.g.
/// every running gateway, for `proprio stop`.
pub fn live_nodes_named(name: &str) -> Result<Vec<PrefixedNode>, BusError> {
    let config = bus_config();
    let mut found = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(details) = view.details() {
                if let Some((n, prefix)) = details.name().as_str().split_once('@') {
                    if n == name {
                        found.push(PrefixedNode {
                            name: n.to_owned(),
                            prefix: prefix.to_owned(),
                            pid: details.process_id().value(),
                        });
                    }
                }
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|error| BusError::NodeList { error })?;
    Ok(found)
}

/// Process ids of the nodes iceoryx2 currently considers dead (crashed without cleanup).
pub fn dead_node_pids() -> Result<Vec<i32>, BusError> {
    let config = bus_config();
    let mut pids = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Dead(view) = &state {
            if let Some(details) = view.details() {
                pids.push(details.process_id().value());
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|error| BusError::NodeList { error })?;
    Ok(pids)
}
