#![allow(clippy::expect_used)] // a bench that cannot set up has nothing to measure
//! The iceoryx2 transport as the stages use it: publish (loan, write, send, notify) and
//! receive of one sample, in one process. Run: `cargo bench -p efds-benches --bench transport`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, SampleService};
use shared_types::{ActuatorCommand, SampleHeader, VehicleMotion};

fn transport(c: &mut Criterion) {
    quiet_iceoryx2_logging();
    let prefix = format!("efds-bench-{}", std::process::id());
    let node = create_node("transport-bench").expect("node");
    let motion = SampleService::<VehicleMotion>::open_or_create(&node, &prefix).expect("service");
    let mut publisher = motion.publisher().expect("publisher");
    let subscriber = motion.subscriber().expect("subscriber");
    let mut tick = 0u64;
    c.bench_function("publish_receive_vehicle_motion", |b| {
        b.iter(|| {
            tick += 1;
            let sample = VehicleMotion {
                header: SampleHeader::for_sample::<VehicleMotion>(tick, tick),
                ..VehicleMotion::default()
            };
            publisher.publish(sample).expect("publish");
            black_box(subscriber.receive().expect("receive"))
        })
    });
    let commands =
        SampleService::<ActuatorCommand>::open_or_create(&node, &prefix).expect("service");
    let mut publisher = commands.publisher().expect("publisher");
    let subscriber = commands.subscriber().expect("subscriber");
    c.bench_function("publish_receive_actuator_command", |b| {
        b.iter(|| {
            publisher
                .publish(ActuatorCommand::default())
                .expect("publish");
            black_box(subscriber.receive().expect("receive"))
        })
    });
}

criterion_group!(benches, transport);
criterion_main!(benches);
