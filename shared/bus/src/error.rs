//! The one error type of the bus: what failed, on which service, and iceoryx2's reason.
//!
//! iceoryx2's own errors are small `Copy` enums; they are kept typed in [`IceoryxError`] so a
//! caller can react to a specific one (e.g. a payload type mismatch when opening a service)
//! and so that building an error on the real-time path allocates nothing.

use std::sync::Arc;

use iceoryx2::node::{NodeCreationFailure, NodeListFailure};
use iceoryx2::port::listener::{ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::service_name::ServiceNameError;

/// Anything the bus can fail with. Every variant names what was being done.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The service-name prefix breaks the rules of [`crate::validate_prefix`].
    #[error("invalid bus prefix {prefix:?}: {reason}")]
    InvalidPrefix {
        /// The rejected prefix.
        prefix: String,
        /// Which rule it breaks.
        reason: String,
    },
    /// The node name is not accepted by iceoryx2 (too long: at most 128 bytes).
    #[error("invalid bus node name {name:?}: {reason}")]
    InvalidNodeName {
        /// The rejected name.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// The iceoryx2 node could not be created (e.g. no permission for `/tmp/iceoryx2` or
    /// `/dev/shm`).
    #[error("cannot create the iceoryx2 node for bus prefix {prefix:?}: {error}")]
    Node {
        /// The bus prefix the node was for.
        prefix: String,
        /// iceoryx2's reason.
        error: NodeCreationFailure,
    },
    /// Listing the iceoryx2 nodes of the machine (for cleanup, or to find a prefix in use) failed.
    #[error("cannot list the iceoryx2 nodes: {error}")]
    NodeList {
        /// iceoryx2's reason.
        error: NodeListFailure,
    },
    /// An operation on one service failed.
    #[error("service {service:?}: cannot {op}: {error}")]
    Service {
        /// Full service name, `<prefix>/<topic>`.
        service: Arc<str>,
        /// What was being done, e.g. "loan a sample".
        op: &'static str,
        /// iceoryx2's reason.
        error: IceoryxError,
    },
    /// A system call on one service's resources failed (e.g. polling the listener socket).
    #[error("service {service:?}: cannot {op}: {error}")]
    Os {
        /// Full service name, `<prefix>/<topic>`.
        service: Arc<str>,
        /// What was being done.
        op: &'static str,
        /// The operating system's reason.
        error: std::io::Error,
    },
}

impl BusError {
    pub(crate) fn service(
        service: &Arc<str>,
        op: &'static str,
        error: impl Into<IceoryxError>,
    ) -> Self {
        BusError::Service { service: Arc::clone(service), op, error: error.into() }
    }
}

/// iceoryx2's error, by the operation that produced it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum IceoryxError {
    /// The service name was rejected.
    #[error(transparent)]
    ServiceName(#[from] ServiceNameError),
    /// Opening or creating the publish-subscribe service failed; `IncompatiblePayload`-style
    /// variants mean another process created it with a different payload type or settings.
    #[error(transparent)]
    OpenPubSub(#[from] PublishSubscribeOpenOrCreateError),
    /// Opening or creating the event service failed.
    #[error(transparent)]
    OpenEvent(#[from] EventOpenOrCreateError),
    /// Creating a publisher failed (e.g. the service's publisher limit is reached).
    #[error(transparent)]
    CreatePublisher(#[from] PublisherCreateError),
    /// Creating a subscriber failed (e.g. the service's subscriber limit is reached).
    #[error(transparent)]
    CreateSubscriber(#[from] SubscriberCreateError),
    /// Creating a notifier failed.
    #[error(transparent)]
    CreateNotifier(#[from] NotifierCreateError),
    /// Creating a listener failed.
    #[error(transparent)]
    CreateListener(#[from] ListenerCreateError),
    /// Loaning a sample from the publisher's shared memory failed.
    #[error(transparent)]
    Loan(#[from] LoanError),
    /// Delivering a sample failed.
    #[error(transparent)]
    Send(#[from] SendError),
    /// Receiving a sample failed.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// Notifying the listeners failed (the sample itself was delivered).
    #[error(transparent)]
    Notify(#[from] NotifierNotifyError),
    /// Consuming the listener's notifications failed.
    #[error(transparent)]
    Wait(#[from] ListenerWaitError),
}
