//! The subscribers of the side processes (recorder, live view): one per recorded channel,
//! type-erased so that a loop drains them all alike into a [`SampleSink`].

use std::time::Duration;

use efds_runtime::ports::{Ipc, Node, PassiveSubscriber, PortError, SampleService};
use serde::Serialize;
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, Carried, DriverInput, LaneDepartureWarning, OperatorCommand,
    PlatformPose, PlcStatus, Sample, ServiceSpec, StageHeartbeat, VehicleMotion, WatchdogStatus,
    WheelFeedback,
};

use crate::channels::{SampleKind, RECORDED};

/// Where drained samples go.
pub trait SampleSink {
    /// Why a sample could not be taken.
    type Error: From<PortError>;
    /// Take one sample of channel `index` (of [`RECORDED`]) from `publisher`.
    fn put<S: Sample + Serialize>(
        &mut self,
        index: usize,
        publisher: u128,
        sample: &S,
    ) -> Result<(), Self::Error>;
}

/// One service's subscriber.
pub trait Tap<K: SampleSink> {
    /// Drain the subscriber into `sink`; the number of samples taken.
    fn drain(&mut self, index: usize, sink: &mut K) -> Result<usize, K::Error>;
}

impl<S: Carried + Serialize, K: SampleSink> Tap<K> for PassiveSubscriber<S> {
    fn drain(&mut self, index: usize, sink: &mut K) -> Result<usize, K::Error> {
        let mut n = 0;
        while let Some((sample, publisher)) = self.receive_with_publisher()? {
            sink.put(index, publisher, &sample)?;
            n += 1;
        }
        Ok(n)
    }
}

fn tap<S: Carried + Serialize, K: SampleSink>(
    node: &Node<Ipc>,
    prefix: &str,
    spec: ServiceSpec,
    wait: Duration,
) -> Result<Box<dyn Tap<K>>, PortError> {
    let service = SampleService::<S>::open_waiting_as(node, prefix, spec, wait)?;
    Ok(Box::new(service.recording_subscriber()?))
}

/// A subscriber with the service's largest buffer on every recorded channel, in
/// [`RECORDED`] order, waiting up to `wait` for each service (the supervisor creates them).
pub fn open_taps<K: SampleSink + 'static>(
    node: &Node<Ipc>,
    prefix: &str,
    wait: Duration,
) -> Result<Vec<Box<dyn Tap<K>>>, PortError> {
    RECORDED
        .iter()
        .map(|channel| {
            let spec = channel.service;
            match channel.kind {
                SampleKind::DriverInput => tap::<DriverInput, K>(node, prefix, spec, wait),
                SampleKind::VehicleMotion => tap::<VehicleMotion, K>(node, prefix, spec, wait),
                SampleKind::PlatformPose => tap::<PlatformPose, K>(node, prefix, spec, wait),
                SampleKind::ActuatorCommand => tap::<ActuatorCommand, K>(node, prefix, spec, wait),
                SampleKind::ApprovedSetpoint => {
                    tap::<ApprovedSetpoint, K>(node, prefix, spec, wait)
                }
                SampleKind::WatchdogStatus => tap::<WatchdogStatus, K>(node, prefix, spec, wait),
                SampleKind::PlcStatus => tap::<PlcStatus, K>(node, prefix, spec, wait),
                SampleKind::OperatorCommand => tap::<OperatorCommand, K>(node, prefix, spec, wait),
                SampleKind::StageHeartbeat => tap::<StageHeartbeat, K>(node, prefix, spec, wait),
                SampleKind::LaneDepartureWarning => {
                    tap::<LaneDepartureWarning, K>(node, prefix, spec, wait)
                }
                SampleKind::WheelFeedback => tap::<WheelFeedback, K>(node, prefix, spec, wait),
            }
        })
        .collect()
}

/// CLOCK_REALTIME − CLOCK_MONOTONIC now, ns (the wall clock read between two monotonic
/// reads, against their mean): what turns a sample's monotonic times into wall-clock
/// log times.
pub fn realtime_minus_monotonic_ns() -> i64 {
    let before = efds_runtime::clock::monotonic_ns();
    let wall_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let after = efds_runtime::clock::monotonic_ns();
    let mono_ns = (u128::from(before) + u128::from(after)) / 2;
    i64::try_from(wall_ns as i128 - mono_ns as i128).unwrap_or(0)
}
