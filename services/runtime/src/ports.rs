//! iceoryx2 nodes and ports with the QoS of [`shared_types::ServiceSpec`].
//!
//! Every sample travels on a publish-subscribe service and wakes the next stage through
//! the event service of the same name. Everything here is created before a loop starts;
//! in the loop, `publish` loans, writes, sends and notifies without allocating.

use core::time::Duration;

pub use iceoryx2::node::Node;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use shared_types::{Carried, ServiceSpec};

use crate::clock::monotonic_ns;

/// The iceoryx2 service flavour of every EFDS port: inter-process, shared memory, with
/// the futex event of [`crate::futex_event`] (publish-subscribe is `ipc::Service`'s).
pub type Ipc = crate::futex_event::Service;

/// A port or node that could not be created or used.
#[derive(Debug, thiserror::Error)]
#[error("{action} `{what}`: {detail}")]
pub struct PortError {
    /// What was being done (e.g. "cannot create publisher for service").
    pub action: &'static str,
    /// The service or node name.
    pub what: String,
    /// The underlying iceoryx2 error.
    pub detail: String,
}

impl PortError {
    fn new(action: &'static str, what: &str, detail: impl core::fmt::Debug) -> Self {
        Self {
            action,
            what: what.to_string(),
            detail: format!("{detail:?}"),
        }
    }
}

/// Quiet iceoryx2's own console logger down to errors (our loops report their own).
pub fn quiet_iceoryx2_logging() {
    set_log_level(LogLevel::Error);
}

/// Create this process's node. iceoryx2's own signal handling is disabled: the runtime's
/// [`crate::signals::ShutdownFlag`] owns SIGINT/SIGTERM.
pub fn create_node(name: &str) -> Result<Node<Ipc>, PortError> {
    let node_name =
        NodeName::new(name).map_err(|e| PortError::new("invalid node name", name, e))?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| PortError::new("cannot create node", name, e))
}

/// Remove the resources of nodes whose processes died without cleaning up (earlier runs,
/// SIGKILLed stages). Returns the number of dead nodes cleaned.
pub fn cleanup_dead_nodes() -> Result<usize, PortError> {
    let mut cleaned = 0;
    let mut failures = Vec::new();
    Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            match view.try_remove_stale_resources() {
                Ok(()) => cleaned += 1,
                Err(err) => failures.push(format!("{err:?}")),
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| PortError::new("cannot list nodes", "iceoryx2", e))?;
    if let Some(first) = failures.first() {
        eprintln!(
            "warning: could not clean {} dead iceoryx2 node(s): {first}",
            failures.len()
        );
    }
    Ok(cleaned)
}

/// The most nodes that may open one service (publish-subscribe and event alike). Every
/// participant must ask for the same number (python/efds_samples.py too): a service
/// created with fewer refuses an opener that asks for more.
pub const MAX_NODES: usize = 32;

/// The largest event id of the event services. One event id is used (the default, 0):
/// every drain of a listener walks all `event_id_max_value + 1` counters, 256 by default
/// (~1.3 µs per wake-up).
pub const EVENT_ID_MAX_VALUE: usize = 1;

fn service_name(spec: &ServiceSpec, prefix: &str) -> Result<ServiceName, PortError> {
    let full = spec.full_name(prefix);
    ServiceName::new(&full).map_err(|e| PortError::new("invalid service name", &full, e))
}

/// The QoS settings a service was found with (or must have).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FoundQos {
    max_publishers: usize,
    max_subscribers: usize,
    history_size: usize,
    subscriber_buffer_size: usize,
    safe_overflow: bool,
    pubsub_max_nodes: usize,
    max_notifiers: usize,
    max_listeners: usize,
    event_id_max_value: usize,
    event_max_nodes: usize,
}

fn expected_qos(spec: &ServiceSpec, fault_injection: bool) -> FoundQos {
    FoundQos {
        max_publishers: spec.publishers(fault_injection),
        max_subscribers: spec.max_subscribers,
        history_size: spec.history_size,
        subscriber_buffer_size: spec.subscriber_max_buffer_size,
        safe_overflow: true,
        pubsub_max_nodes: MAX_NODES,
        max_notifiers: spec.max_notifiers,
        max_listeners: spec.max_listeners,
        event_id_max_value: EVENT_ID_MAX_VALUE,
        event_max_nodes: MAX_NODES,
    }
}

/// The first setting in which `found` differs from `expected`, as an error naming the
/// service, the setting, both values and the likely cause.
fn verify_qos(service: &str, found: &FoundQos, expected: &FoundQos) -> Result<(), PortError> {
    let settings: [(&str, String, String); 10] = [
        (
            "max_publishers",
            found.max_publishers.to_string(),
            expected.max_publishers.to_string(),
        ),
        (
            "max_subscribers",
            found.max_subscribers.to_string(),
            expected.max_subscribers.to_string(),
        ),
        (
            "history_size",
            found.history_size.to_string(),
            expected.history_size.to_string(),
        ),
        (
            "subscriber_max_buffer_size",
            found.subscriber_buffer_size.to_string(),
            expected.subscriber_buffer_size.to_string(),
        ),
        (
            "safe_overflow",
            found.safe_overflow.to_string(),
            expected.safe_overflow.to_string(),
        ),
        (
            "max_nodes",
            found.pubsub_max_nodes.to_string(),
            expected.pubsub_max_nodes.to_string(),
        ),
        (
            "event max_notifiers",
            found.max_notifiers.to_string(),
            expected.max_notifiers.to_string(),
        ),
        (
            "event max_listeners",
            found.max_listeners.to_string(),
            expected.max_listeners.to_string(),
        ),
        (
            "event event_id_max_value",
            found.event_id_max_value.to_string(),
            expected.event_id_max_value.to_string(),
        ),
        (
            "event max_nodes",
            found.event_max_nodes.to_string(),
            expected.event_max_nodes.to_string(),
        ),
    ];
    match settings.iter().find(|(_, f, e)| f != e) {
        None => Ok(()),
        Some((setting, f, e)) => Err(PortError {
            action: "refusing service",
            what: service.to_string(),
            detail: format!(
                "it exists with {setting} = {f}, this pipeline needs {e} (created by another process or another EFDS version, or a test rig's `[pipeline] fault_injection_publishers` differs; stop that process, or remove the service)"
            ),
        }),
    }
}

/// Which pipeline's services to open: the prefix, and whether it is a test rig whose
/// model services admit a fault-injection publisher (`[pipeline]
/// fault_injection_publishers`). A plain `&str` prefix is a production pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceScope<'a> {
    /// `[pipeline] service_prefix`.
    pub prefix: &'a str,
    /// `[pipeline] fault_injection_publishers`.
    pub fault_injection: bool,
}

impl<'a> ServiceScope<'a> {
    /// The scope of a configured pipeline.
    pub fn of(pipeline: &'a efds_config::PipelineParams) -> Self {
        Self {
            prefix: &pipeline.service_prefix,
            fault_injection: pipeline.fault_injection_publishers,
        }
    }
}

impl<'a> From<&'a str> for ServiceScope<'a> {
    fn from(prefix: &'a str) -> Self {
        Self {
            prefix,
            fault_injection: false,
        }
    }
}

impl<'a> From<&'a String> for ServiceScope<'a> {
    fn from(prefix: &'a String) -> Self {
        Self::from(prefix.as_str())
    }
}

/// Create (an error if it exists), open (an error if it does not), or open and create
/// when absent.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Create,
    Open,
    OpenOrCreate,
}

/// The publish-subscribe and event services of one sample type, created or opened with
/// the QoS of its [`ServiceSpec`].
///
/// Whoever opens a service checks that it has **exactly** that QoS: iceoryx2 opens a
/// service whose limits are larger than the ones asked for, so a process that created
/// `approved_setpoint` with four publisher slots before the pipeline started would
/// otherwise be opened normally and could publish beside the watchdog. A service with
/// other settings is an error that names the service, the setting, what it has and what
/// it must have.
pub struct SampleService<S: Carried> {
    name: String,
    spec: ServiceSpec,
    pubsub: iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, S, ()>,
    event: iceoryx2::service::port_factory::event::PortFactory<Ipc>,
}

impl<S: Carried> SampleService<S> {
    /// Open the services, creating them if they do not exist yet, and verify their QoS.
    pub fn open_or_create<'a>(
        node: &Node<Ipc>,
        scope: impl Into<ServiceScope<'a>>,
    ) -> Result<Self, PortError> {
        Self::build(node, scope.into(), S::SERVICE, Mode::OpenOrCreate)
    }

    /// Create the services; an error if they exist already (another pipeline with this
    /// prefix, or a process that created them first). The supervisor creates every
    /// service of its pipeline this way before any stage starts.
    pub fn create<'a>(
        node: &Node<Ipc>,
        scope: impl Into<ServiceScope<'a>>,
    ) -> Result<Self, PortError> {
        Self::build(node, scope.into(), S::SERVICE, Mode::Create)
    }

    /// Open the services of `spec` (not `S`'s own [`Carried::SERVICE`]) for samples of
    /// type `S`, creating them if they do not exist yet: a second stream of the same type,
    /// e.g. [`shared_types::VEHICLE_MOTION_EXTERNAL`], which an external process publishes
    /// and the vehicle stage relays onto `S`'s own service.
    pub fn open_or_create_as<'a>(
        node: &Node<Ipc>,
        scope: impl Into<ServiceScope<'a>>,
        spec: ServiceSpec,
    ) -> Result<Self, PortError> {
        Self::build(node, scope.into(), spec, Mode::OpenOrCreate)
    }

    /// Open the services of a running pipeline, waiting up to `timeout` for its
    /// supervisor to create them; never creates them (a monitor or an operator tool that
    /// created them first would make the supervisor refuse to start). The QoS is
    /// verified as by [`Self::open_or_create`].
    pub fn open_waiting<'a>(
        node: &Node<Ipc>,
        scope: impl Into<ServiceScope<'a>>,
        timeout: Duration,
    ) -> Result<Self, PortError> {
        Self::open_waiting_as(node, scope, S::SERVICE, timeout)
    }

    /// [`Self::open_waiting`] for the services of `spec`.
    pub fn open_waiting_as<'a>(
        node: &Node<Ipc>,
        scope: impl Into<ServiceScope<'a>>,
        spec: ServiceSpec,
        timeout: Duration,
    ) -> Result<Self, PortError> {
        let scope = scope.into();
        let deadline = std::time::Instant::now() + timeout;
        loop {
            match Self::build(node, scope, spec, Mode::Open) {
                Ok(service) => return Ok(service),
                Err(err) if err.action != "no such service" => return Err(err),
                Err(err) if std::time::Instant::now() >= deadline => {
                    return Err(PortError {
                        detail: format!(
                            "{} (is the pipeline running? waited {:.1} s for its supervisor to create it)",
                            err.detail,
                            timeout.as_secs_f64()
                        ),
                        ..err
                    })
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }

    /// [`Self::create`] for the services of `spec`.
    pub fn create_as<'a>(
        node: &Node<Ipc>,
        scope: impl Into<ServiceScope<'a>>,
        spec: ServiceSpec,
    ) -> Result<Self, PortError> {
        Self::build(node, scope.into(), spec, Mode::Create)
    }

    fn build(
        node: &Node<Ipc>,
        scope: ServiceScope<'_>,
        spec: ServiceSpec,
        mode: Mode,
    ) -> Result<Self, PortError> {
        let name = service_name(&spec, scope.prefix)?;
        let full = spec.full_name(scope.prefix);
        let publishers = spec.publishers(scope.fault_injection);
        let pubsub_builder = node
            .service_builder(&name)
            .publish_subscribe::<S>()
            .max_publishers(publishers)
            .max_subscribers(spec.max_subscribers)
            .history_size(spec.history_size)
            .subscriber_max_buffer_size(spec.subscriber_max_buffer_size)
            .enable_safe_overflow(true)
            .max_nodes(MAX_NODES);
        let pubsub = match mode {
            Mode::Create => pubsub_builder.create().map_err(|e| {
                // Say why: a service with other settings is named by the setting that
                // differs; one with the same settings is another pipeline's.
                match Self::build(node, scope, spec, Mode::OpenOrCreate) {
                    Err(differs) => differs,
                    Ok(_) => PortError::new(
                        "cannot create publish-subscribe service",
                        &full,
                        format!("{e:?}: it exists already with this pipeline's settings (another pipeline with this prefix is running)"),
                    ),
                }
            }),
            Mode::Open => pubsub_builder.open().map_err(|e| {
                let action = if matches!(e, iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::DoesNotExist) {
                    "no such service"
                } else {
                    "cannot open publish-subscribe service"
                };
                PortError::new(action, &full, e)
            }),
            Mode::OpenOrCreate => pubsub_builder
                .open_or_create()
                .map_err(|e| PortError::new("cannot open publish-subscribe service", &full, e)),
        }?;
        let event_builder = node
            .service_builder(&name)
            .event()
            .max_notifiers(spec.max_notifiers)
            .max_listeners(spec.max_listeners)
            .event_id_max_value(EVENT_ID_MAX_VALUE)
            .max_nodes(MAX_NODES);
        let event = match mode {
            Mode::Create => event_builder
                .create()
                .map_err(|e| PortError::new("cannot create event service", &full, e)),
            Mode::Open => event_builder.open().map_err(|e| {
                // The supervisor creates the event service just after the other one.
                let action = if matches!(
                    e,
                    iceoryx2::service::builder::event::EventOpenError::DoesNotExist
                ) {
                    "no such service"
                } else {
                    "cannot open event service"
                };
                PortError::new(action, &full, e)
            }),
            Mode::OpenOrCreate => event_builder
                .open_or_create()
                .map_err(|e| PortError::new("cannot open event service", &full, e)),
        }?;
        let found = FoundQos {
            max_publishers: pubsub.static_config().max_publishers(),
            max_subscribers: pubsub.static_config().max_subscribers(),
            history_size: pubsub.static_config().history_size(),
            subscriber_buffer_size: pubsub.static_config().subscriber_max_buffer_size(),
            safe_overflow: pubsub.static_config().has_safe_overflow(),
            pubsub_max_nodes: pubsub.static_config().max_nodes(),
            max_notifiers: event.static_config().max_notifiers(),
            max_listeners: event.static_config().max_listeners(),
            event_id_max_value: event.static_config().event_id_max_value(),
            event_max_nodes: event.static_config().max_nodes(),
        };
        verify_qos(&full, &found, &expected_qos(&spec, scope.fault_injection))?;
        Ok(Self {
            name: full,
            spec,
            pubsub,
            event,
        })
    }

    /// The full service name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// A publisher that stamps headers and wakes the listeners.
    pub fn publisher(&self) -> Result<SamplePublisher<S>, PortError> {
        let publisher = self
            .pubsub
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| PortError::new("cannot create publisher for service", &self.name, e))?;
        let notifier = self
            .event
            .notifier_builder()
            .create()
            .map_err(|e| PortError::new("cannot create notifier for service", &self.name, e))?;
        Ok(SamplePublisher {
            name: self.name.clone(),
            publisher,
            notifier,
            sequence: 0,
            last_timing: PublishTiming::default(),
        })
    }

    /// A subscriber that is never woken (no listener): see [`PassiveSubscriber`].
    pub fn passive_subscriber(&self) -> Result<PassiveSubscriber<S>, PortError> {
        self.passive_subscriber_with(self.spec.subscriber_buffer_size)
    }

    fn passive_subscriber_with(&self, buffer: usize) -> Result<PassiveSubscriber<S>, PortError> {
        let subscriber = self
            .pubsub
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| PortError::new("cannot create subscriber for service", &self.name, e))?;
        Ok(PassiveSubscriber {
            name: self.name.clone(),
            subscriber,
        })
    }

    /// A passive subscriber with the service's largest buffer
    /// ([`ServiceSpec::subscriber_max_buffer_size`]), for the recorder and the live view:
    /// polled every few milliseconds off the 1 ms path, it holds a quarter of a second of
    /// a 1 kHz stream before the oldest sample is dropped.
    pub fn recording_subscriber(&self) -> Result<PassiveSubscriber<S>, PortError> {
        self.passive_subscriber_with(self.spec.subscriber_max_buffer_size)
    }

    /// A subscriber that can wait for the publisher's wake-up.
    pub fn subscriber(&self) -> Result<SampleSubscriber<S>, PortError> {
        let subscriber = self
            .pubsub
            .subscriber_builder()
            .buffer_size(self.spec.subscriber_buffer_size)
            .create()
            .map_err(|e| PortError::new("cannot create subscriber for service", &self.name, e))?;
        let listener = self
            .event
            .listener_builder()
            .create()
            .map_err(|e| PortError::new("cannot create listener for service", &self.name, e))?;
        Ok(SampleSubscriber {
            name: self.name.clone(),
            subscriber,
            listener,
        })
    }
}

/// A subscriber without a listener, for monitors and benches that poll on their own
/// clock: no publisher wakes it, so it costs the publishers nothing but the delivery.
pub struct PassiveSubscriber<S: Carried> {
    name: String,
    subscriber: Subscriber<Ipc, S, ()>,
}

impl<S: Carried> PassiveSubscriber<S> {
    /// The next received sample, oldest first; `None` when the buffer is empty.
    pub fn receive(&self) -> Result<Option<S>, PortError> {
        self.subscriber
            .receive()
            .map(|sample| sample.map(|s| *s))
            .map_err(|e| PortError::new("cannot receive on", &self.name, e))
    }

    /// The next received sample with the id of the publisher that sent it (iceoryx2's
    /// unique publisher id: sequence numbers count per publisher).
    pub fn receive_with_publisher(&self) -> Result<Option<(S, u128)>, PortError> {
        self.subscriber
            .receive()
            .map(|sample| sample.map(|s| (*s, s.header().publisher_id().value())))
            .map_err(|e| PortError::new("cannot receive on", &self.name, e))
    }

    /// Drain the buffer; the newest sample, if any.
    pub fn receive_latest(&self) -> Result<Option<S>, PortError> {
        let mut latest = None;
        while let Some(sample) = self.receive()? {
            latest = Some(sample);
        }
        Ok(latest)
    }
}

/// Where the time of one [`SamplePublisher::publish`] went, ns: for a loop that finds an
/// iteration slow and must say which call it waited in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PublishTiming {
    /// Loaning the sample slot.
    pub loan_ns: u64,
    /// Writing and delivering it to the subscribers.
    pub send_ns: u64,
    /// Waking the listeners (the event service).
    pub notify_ns: u64,
}

/// Publishes samples of one type: stamps the sequence, layout version and publish time,
/// sends, and wakes the next stage.
pub struct SamplePublisher<S: Carried> {
    name: String,
    publisher: Publisher<Ipc, S, ()>,
    notifier: Notifier<Ipc>,
    sequence: u32,
    last_timing: PublishTiming,
}

impl<S: Carried> SamplePublisher<S> {
    /// Publish one sample; its header's tick and origin time must already be set.
    /// Returns the publish time written into the header, monotonic ns.
    pub fn publish(&mut self, mut sample: S) -> Result<u64, PortError> {
        self.sequence = self.sequence.wrapping_add(1);
        let t_publish_ns = monotonic_ns();
        {
            let header = sample.header_mut();
            header.sequence = self.sequence;
            header.layout_version = S::LAYOUT_VERSION;
            header.t_publish_ns = t_publish_ns;
        }
        let uninit = self
            .publisher
            .loan_uninit()
            .map_err(|e| PortError::new("cannot loan a sample on", &self.name, e))?;
        let loaned_ns = monotonic_ns();
        uninit
            .write_payload(sample)
            .send()
            .map_err(|e| PortError::new("cannot send on", &self.name, e))?;
        let sent_ns = monotonic_ns();
        self.notifier
            .notify()
            .map_err(|e| PortError::new("cannot notify on", &self.name, e))?;
        self.last_timing = PublishTiming {
            loan_ns: loaned_ns.saturating_sub(t_publish_ns),
            send_ns: sent_ns.saturating_sub(loaned_ns),
            notify_ns: monotonic_ns().saturating_sub(sent_ns),
        };
        Ok(t_publish_ns)
    }

    /// Where the time of the last [`Self::publish`] went.
    pub fn last_timing(&self) -> PublishTiming {
        self.last_timing
    }

    /// The sequence number of the last published sample.
    pub fn last_sequence(&self) -> u32 {
        self.sequence
    }
}

/// Receives samples of one type and waits for the publisher's wake-up.
pub struct SampleSubscriber<S: Carried> {
    name: String,
    subscriber: Subscriber<Ipc, S, ()>,
    listener: Listener<Ipc>,
}

impl<S: Carried> SampleSubscriber<S> {
    /// Wait until a publisher notified or the timeout passed. Returns the number of
    /// notifications; the notifications are consumed here, the samples stay to be
    /// received. A signal (SIGTERM, SIGINT) interrupting the wait is a normal wake-up: the
    /// loop then sees its stop flag.
    ///
    /// The wait is one `FUTEX_WAIT` with a relative `CLOCK_MONOTONIC` timeout
    /// ([`crate::futex_event`]), honoured at sub-jiffy resolution. (The socket event's
    /// `Listener::timed_wait` set `SO_RCVTIMEO`, which the kernel counts in jiffies: a 1 ms
    /// timeout took 8–12 ms on this project's VM, HZ = 250.) A wake-up that brings no
    /// notification waits again for what is left of the timeout: iceoryx2 marks an event
    /// *notified* after its trigger, so a notify that lands while the listener drains has
    /// its activation taken by that drain and leaves the mark for the next wait, which then
    /// returns at once with nothing.
    pub fn wait(&self, timeout: Duration) -> Result<u64, PortError> {
        let deadline_ns = monotonic_ns().saturating_add(timeout.as_nanos() as u64);
        let mut remaining = timeout;
        loop {
            match self.listener.timed_wait(|_| {}, remaining) {
                Ok(0) => {}
                Ok(count) => return Ok(count),
                Err(ListenerWaitError::InterruptSignal) => return Ok(0),
                Err(e) => return Err(PortError::new("cannot wait on", &self.name, e)),
            }
            let now_ns = monotonic_ns();
            if now_ns >= deadline_ns {
                return Ok(0);
            }
            remaining = Duration::from_nanos(deadline_ns - now_ns);
        }
    }

    /// Consume pending notifications without blocking.
    pub fn clear_notifications(&self) -> Result<u64, PortError> {
        match self.listener.try_wait(|_| {}) {
            Ok(count) => Ok(count),
            Err(ListenerWaitError::InterruptSignal) => Ok(0),
            Err(e) => Err(PortError::new("cannot wait on", &self.name, e)),
        }
    }

    /// The next received sample, oldest first; `None` when the buffer is empty.
    pub fn receive(&self) -> Result<Option<S>, PortError> {
        self.subscriber
            .receive()
            .map(|sample| sample.map(|s| *s))
            .map_err(|e| PortError::new("cannot receive on", &self.name, e))
    }

    /// Drain the buffer and return the newest sample, if any.
    pub fn receive_latest(&self) -> Result<Option<S>, PortError> {
        let mut latest = None;
        while let Some(sample) = self.receive()? {
            latest = Some(sample);
        }
        Ok(latest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::{ApprovedSetpoint, Sample, SampleHeader, VehicleMotion};

    fn prefix(tag: &str) -> String {
        format!("efds-unit-{tag}-{}", std::process::id())
    }

    #[test]
    fn publish_stamps_the_header_and_the_subscriber_receives_in_order() {
        quiet_iceoryx2_logging();
        let node = create_node("ports-roundtrip").unwrap();
        let service = SampleService::<VehicleMotion>::open_or_create(&node, &prefix("rt")).unwrap();
        let mut publisher = service.publisher().unwrap();
        let subscriber = service.subscriber().unwrap();
        for tick in 1..=3u64 {
            let sample = VehicleMotion {
                header: SampleHeader::for_sample::<VehicleMotion>(tick, tick * 1000),
                speed_m_s: tick as f64,
                ..VehicleMotion::default()
            };
            let t_publish_ns = publisher.publish(sample).unwrap();
            assert!(t_publish_ns > 0);
        }
        // The publisher woke the listener.
        assert!(subscriber.wait(Duration::from_millis(10)).unwrap() >= 1);
        for tick in 1..=3u64 {
            let received = subscriber.receive().unwrap().unwrap();
            assert_eq!(received.header.tick, tick);
            assert_eq!(received.header.sequence, tick as u32);
            assert_eq!(
                received.header.layout_version,
                VehicleMotion::LAYOUT_VERSION
            );
            assert_eq!(received.speed_m_s, tick as f64);
        }
        assert!(subscriber.receive().unwrap().is_none());
    }

    /// The timeout is honoured at sub-jiffy resolution: the median 1 ms wait is well
    /// under half the median 5 ms wait (with `SO_RCVTIMEO` both took 8–12 ms here).
    /// Medians and a ratio, so a stall of the machine does not decide the test.
    #[test]
    fn a_short_wait_times_out_after_its_own_timeout_not_a_jiffy() {
        quiet_iceoryx2_logging();
        let node = create_node("ports-wait").unwrap();
        let service =
            SampleService::<VehicleMotion>::open_or_create(&node, &prefix("wait")).unwrap();
        let subscriber = service.subscriber().unwrap();
        let median_wait_ns = |timeout: Duration| {
            let mut waits: Vec<u64> = (0..21)
                .map(|_| {
                    let start = monotonic_ns();
                    assert_eq!(subscriber.wait(timeout).unwrap(), 0, "nobody notified");
                    monotonic_ns() - start
                })
                .collect();
            waits.sort_unstable();
            waits[waits.len() / 2]
        };
        let short_ns = median_wait_ns(Duration::from_millis(1));
        let long_ns = median_wait_ns(Duration::from_millis(5));
        assert!(short_ns >= 1_000_000, "a wait ended early: {short_ns} ns");
        assert!(
            2 * short_ns < long_ns,
            "median 1 ms wait {short_ns} ns, median 5 ms wait {long_ns} ns"
        );
    }

    /// A second stream of one sample type (`open_or_create_as`) is a service of its own:
    /// what is published there does not reach the type's own service.
    #[test]
    fn a_second_stream_of_one_type_is_a_service_of_its_own() {
        quiet_iceoryx2_logging();
        let node = create_node("ports-second-stream").unwrap();
        let prefix = prefix("second");
        let own = SampleService::<VehicleMotion>::open_or_create(&node, &prefix).unwrap();
        let external = SampleService::<VehicleMotion>::open_or_create_as(
            &node,
            &prefix,
            shared_types::VEHICLE_MOTION_EXTERNAL,
        )
        .unwrap();
        assert_eq!(external.name(), format!("{prefix}/vehicle_motion_external"));
        let on_own = own.passive_subscriber().unwrap();
        let on_external = external.passive_subscriber().unwrap();
        let mut publisher = external.publisher().unwrap();
        let sample = VehicleMotion {
            speed_m_s: 3.0,
            ..VehicleMotion::default()
        };
        publisher.publish(sample).unwrap();
        let received = on_external.receive().unwrap().map(|m| m.speed_m_s);
        assert_eq!(received, Some(3.0));
        assert!(on_own.receive().unwrap().is_none());
    }

    #[test]
    fn the_approved_setpoint_service_admits_exactly_one_publisher() {
        quiet_iceoryx2_logging();
        let node = create_node("ports-one-door").unwrap();
        let prefix = prefix("door");
        let service = SampleService::<ApprovedSetpoint>::open_or_create(&node, &prefix).unwrap();
        let _watchdog = service.publisher().unwrap();
        let second = service.publisher();
        assert!(second.is_err(), "a second publisher was admitted");
        // Also through a second node, as another process would open it.
        let other = create_node("ports-intruder").unwrap();
        let reopened = SampleService::<ApprovedSetpoint>::open_or_create(&other, &prefix).unwrap();
        assert!(reopened.publisher().is_err());
    }

    #[test]
    fn a_service_created_first_with_other_qos_is_refused_by_name() {
        quiet_iceoryx2_logging();
        let node = create_node("ports-qos").unwrap();
        let prefix = prefix("qos");
        let spec = <ApprovedSetpoint as Carried>::SERVICE;
        let name = ServiceName::new(&spec.full_name(&prefix)).unwrap();
        // A foreign process creates the approved setpoints with four publisher slots and
        // holds a publisher: iceoryx2 alone would open it for the watchdog as it is.
        let foreign = node
            .service_builder(&name)
            .publish_subscribe::<ApprovedSetpoint>()
            .max_publishers(4)
            .max_subscribers(spec.max_subscribers)
            .history_size(spec.history_size)
            .subscriber_max_buffer_size(spec.subscriber_max_buffer_size)
            .enable_safe_overflow(true)
            .max_nodes(MAX_NODES)
            .create()
            .unwrap();
        let _held = foreign.publisher_builder().create().unwrap();
        let err = SampleService::<ApprovedSetpoint>::open_or_create(&node, &prefix)
            .err()
            .expect("refused");
        let text = err.to_string();
        assert!(text.contains(&spec.full_name(&prefix)), "{text}");
        assert!(text.contains("max_publishers = 4"), "{text}");
        assert!(text.contains("needs 1"), "{text}");
        // The supervisor's create refuses it too (it exists).
        let err = SampleService::<ApprovedSetpoint>::create(&node, &prefix)
            .err()
            .expect("refused");
        assert!(err.to_string().contains("max_publishers = 4"), "{err}");
    }

    #[test]
    fn create_refuses_an_existing_service_and_open_verifies_what_create_made() {
        quiet_iceoryx2_logging();
        let node = create_node("ports-create").unwrap();
        let prefix = prefix("create");
        let created = SampleService::<VehicleMotion>::create(&node, &prefix).unwrap();
        assert!(SampleService::<VehicleMotion>::create(&node, &prefix).is_err());
        let opened = SampleService::<VehicleMotion>::open_or_create(&node, &prefix).unwrap();
        // One publisher on a production rig's model service.
        let _first = created.publisher().unwrap();
        assert!(opened.publisher().is_err(), "a second publisher is refused");
    }

    #[test]
    fn a_test_rig_admits_a_second_model_publisher_and_a_production_opener_refuses_it() {
        quiet_iceoryx2_logging();
        let node = create_node("ports-fi").unwrap();
        let prefix = prefix("fi");
        let test_rig = ServiceScope {
            prefix: &prefix,
            fault_injection: true,
        };
        let service = SampleService::<VehicleMotion>::create(&node, test_rig).unwrap();
        let _first = service.publisher().unwrap();
        let _second = service.publisher().expect("the fault-injection publisher");
        assert!(service.publisher().is_err(), "no third");
        let err = SampleService::<VehicleMotion>::open_or_create(&node, &prefix)
            .err()
            .expect("a production opener refuses a test rig's service");
        assert!(err.to_string().contains("max_publishers = 2"), "{err}");
        // The approved setpoints admit one publisher on a test rig too.
        let approved = SampleService::<ApprovedSetpoint>::create(&node, test_rig).unwrap();
        let _watchdog = approved.publisher().unwrap();
        assert!(approved.publisher().is_err());
    }

    #[test]
    fn a_monitor_waits_for_the_services_and_never_creates_them() {
        quiet_iceoryx2_logging();
        let node = create_node("ports-wait-open").unwrap();
        let prefix = prefix("wait-open");
        let err =
            SampleService::<VehicleMotion>::open_waiting(&node, &prefix, Duration::from_millis(60))
                .err()
                .expect("nothing to open");
        assert!(err.to_string().contains("is the pipeline running"), "{err}");
        // It created nothing: the supervisor's create still succeeds.
        let created = SampleService::<VehicleMotion>::create(&node, &prefix).unwrap();
        let opened =
            SampleService::<VehicleMotion>::open_waiting(&node, &prefix, Duration::from_secs(1))
                .unwrap();
        assert_eq!(opened.name(), created.name());
    }
}
