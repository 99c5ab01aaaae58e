//! The stage cores of the pipeline, chained without iceoryx2 for the baselines, and the
//! trace of timestamps that travels with each tick through such a chain.
//!
//! The cores are the pipeline's own (`efds_vehicle`, `efds_mca`, `efds_ik`,
//! `efds_watchdog`, plc-udp's guard and encoder), set up from the same config; only the
//! transport between them differs.

use anyhow::Context;
use efds_config::{Config, PlcFormat};
use efds_ik::Ik;
use efds_mca::Mca;
use efds_plc_udp::guard::{GuardTiming, LinkGuard};
use efds_plc_udp::link::{encode_datagram, LinkCore, LinkSettings, DATAGRAM_MAX_LEN};
use efds_plc_udp::protocol::SETPOINT_V1_LEN;
use efds_vehicle::VehicleModel;
use efds_watchdog::Watchdog;
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, DriverInput, OperatorCommandKind, PlatformPose, Sample,
    SampleHeader, VehicleMotion,
};

/// Stages of a chain, in order: vehicle, mca, ik, watchdog, encoder (plc-udp's part).
pub const STAGES: usize = 5;

/// The timestamps of one tick through a baseline chain, monotonic ns. Stage `k`
/// received its input at `receive_ns[k]` (for the vehicle: its timer woke) and
/// published its output at `publish_ns[k]` (for the encoder: just before `send`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Trace {
    /// The vehicle tick.
    pub tick: u64,
    /// Its deadline.
    pub t_origin_ns: u64,
    /// When each stage took its input.
    pub receive_ns: [u64; STAGES],
    /// When each stage handed its output on.
    pub publish_ns: [u64; STAGES],
}

/// Size of a [`Trace`] on the wire, bytes.
pub const TRACE_LEN: usize = core::mem::size_of::<Trace>();
const _: () = assert!(TRACE_LEN == 8 * (2 + 2 * STAGES));

impl Trace {
    /// Little-endian bytes.
    pub fn to_bytes(&self) -> [u8; TRACE_LEN] {
        let mut bytes = [0_u8; TRACE_LEN];
        let words = [self.tick, self.t_origin_ns]
            .into_iter()
            .chain(self.receive_ns)
            .chain(self.publish_ns);
        for (chunk, word) in bytes.chunks_exact_mut(8).zip(words) {
            chunk.copy_from_slice(&word.to_le_bytes());
        }
        bytes
    }

    /// From little-endian bytes; `None` when too short.
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        let bytes = bytes.get(..TRACE_LEN)?;
        let mut words = [0_u64; 2 + 2 * STAGES];
        for (word, chunk) in words.iter_mut().zip(bytes.chunks_exact(8)) {
            let mut array = [0_u8; 8];
            array.copy_from_slice(chunk);
            *word = u64::from_le_bytes(array);
        }
        let mut trace = Trace {
            tick: words[0],
            t_origin_ns: words[1],
            ..Trace::default()
        };
        trace.receive_ns.copy_from_slice(&words[2..2 + STAGES]);
        trace.publish_ns.copy_from_slice(&words[2 + STAGES..]);
        Some(trace)
    }
}

/// The bytes of a sample (all samples are `#[repr(C)]` of integers and floats with no
/// padding, as shared-types checks at compile time).
pub fn sample_bytes<S: Sample>(sample: &S) -> &[u8] {
    // SAFETY: `S` is a padding-free #[repr(C)] struct of plain numbers (shared-types
    // asserts each size equals the sum of its fields), so every byte is initialised.
    unsafe {
        core::slice::from_raw_parts((sample as *const S).cast::<u8>(), core::mem::size_of::<S>())
    }
}

/// A sample from its bytes; `None` when too short.
pub fn sample_from_bytes<S: Sample>(bytes: &[u8]) -> Option<S> {
    let size = core::mem::size_of::<S>();
    let bytes = bytes.get(..size)?;
    let mut sample = S::default();
    // SAFETY: `S` is made of integers and floats only, for which every bit pattern is a
    // valid value; the source has exactly `size` bytes and does not overlap `sample`.
    unsafe {
        core::ptr::copy_nonoverlapping(bytes.as_ptr(), (&mut sample as *mut S).cast::<u8>(), size);
    }
    Some(sample)
}

/// The driver input of the baselines: a slow steering sine at part throttle, a function
/// of the tick only (the pipeline's own input process runs its scripted manoeuvre).
pub fn baseline_driver_input(tick: u64, tick_period_s: f64) -> DriverInput {
    let t_s = tick as f64 * tick_period_s;
    DriverInput {
        t_input_s: t_s,
        steering_wheel_angle_rad: 0.5 * (2.0 * core::f64::consts::PI * 0.2 * t_s).sin(),
        throttle_ratio: 0.2,
        gear: 1,
        ..DriverInput::default()
    }
}

/// The vehicle stage: the model and the driver input.
pub struct VehicleStage {
    model: VehicleModel,
    tick_period_s: f64,
}

impl VehicleStage {
    /// From the config.
    pub fn new(config: &Config) -> anyhow::Result<Self> {
        Ok(Self {
            model: VehicleModel::from_config(config).context("cannot set up the vehicle model")?,
            tick_period_s: config.tick_period_s(),
        })
    }

    /// One tick: the motion with its header.
    pub fn step(&mut self, tick: u64, deadline_ns: u64, woke_ns: u64) -> VehicleMotion {
        let input = baseline_driver_input(tick, self.tick_period_s);
        let mut motion = self.model.step(&input);
        motion.header = SampleHeader::for_sample::<VehicleMotion>(tick, deadline_ns);
        motion.header.t_input_receive_ns = woke_ns;
        motion
    }
}

/// Stamps what the pipeline's publisher stamps: sequence, layout version, publish time
/// (plc-udp's guard checks the sequence and freshness).
#[derive(Debug, Default)]
pub struct Stamper {
    sequence: u32,
}

impl Stamper {
    /// Stamp `sample` as published at `now_ns`.
    pub fn stamp<S: Sample>(&mut self, sample: &mut S, now_ns: u64) {
        self.sequence = self.sequence.wrapping_add(1);
        let header = sample.header_mut();
        header.sequence = self.sequence;
        header.layout_version = S::LAYOUT_VERSION;
        header.t_publish_ns = now_ns;
    }
}

/// The output's header from the input's, as the pipeline's relay makes it (the receive
/// time is the trace's business here).
fn relay_header<I: Sample, O: Sample>(input: &I, output: &mut O) {
    *output.header_mut() = SampleHeader::relayed::<O>(input.header(), 0);
}

/// The MCA stage.
pub struct McaStage(Mca);

impl McaStage {
    /// From the config.
    pub fn new(config: &Config) -> anyhow::Result<Self> {
        Ok(Self(
            Mca::new(&config.mca, config.tick_period_s())
                .context("cannot set up the motion-cueing algorithm")?,
        ))
    }

    /// One step.
    pub fn step(&mut self, motion: &VehicleMotion) -> PlatformPose {
        let mut pose = self.0.step(motion);
        relay_header(motion, &mut pose);
        pose
    }
}

/// The IK stage.
pub struct IkStage(Ik);

impl IkStage {
    /// From the config.
    pub fn new(config: &Config) -> anyhow::Result<Self> {
        Ok(Self(
            Ik::with_tick(&config.platform, config.tick_period_s())
                .context("cannot set up the kinematics")?,
        ))
    }

    /// One step.
    pub fn step(&mut self, pose: &PlatformPose) -> ActuatorCommand {
        let mut command = self.0.step(pose);
        relay_header(pose, &mut command);
        command
    }
}

/// The watchdog stage (told to start on its first command, as the supervisor does).
pub struct WatchdogStage {
    watchdog: Watchdog,
    started: bool,
}

impl WatchdogStage {
    /// From the config.
    pub fn new(config: &Config) -> anyhow::Result<Self> {
        Ok(Self {
            watchdog: Watchdog::new(&config.watchdog, &config.platform, config.tick_period_s())
                .context("cannot set up the watchdog")?,
            started: false,
        })
    }

    /// One step at `now_ns`.
    pub fn step(&mut self, now_ns: u64, command: &ActuatorCommand) -> ApprovedSetpoint {
        let operator = if self.started {
            None
        } else {
            self.started = true;
            Some(OperatorCommandKind::Start)
        };
        self.watchdog
            .step(now_ns, operator, Some(command), None)
            .setpoint
    }
}

/// plc-udp's part: the guard's re-check and the v1 encoding.
pub struct EncoderStage {
    core: LinkCore,
    sequence: u32,
    /// Setpoints the guard refused.
    pub rejected: u64,
}

impl EncoderStage {
    /// From the config: plc-udp's own core ([`LinkCore`]) and encoder.
    pub fn new(config: &Config) -> anyhow::Result<Self> {
        let guard = LinkGuard::new(
            &config.watchdog,
            &config.platform,
            GuardTiming::from_config(config),
        )
        .context("cannot set up plc-udp's guard")?;
        Ok(Self {
            core: LinkCore::new(LinkSettings::from_config(config), guard, 0),
            sequence: 0,
            rejected: 0,
        })
    }

    /// Check and encode in the v1 format as plc-udp does; `None` (and counted) when the
    /// guard refuses.
    pub fn encode(
        &mut self,
        now_ns: u64,
        setpoint: &ApprovedSetpoint,
    ) -> Option<[u8; SETPOINT_V1_LEN]> {
        let out = self.core.step(now_ns, Some(setpoint), None);
        if out.rejection.is_some() {
            self.rejected += 1;
        }
        // A refused setpoint after 50 ms of silence answers with the core's park: the
        // bench measures setpoints only.
        let datagram = out.datagram.filter(|_| out.rejection.is_none())?;
        self.sequence = self.sequence.wrapping_add(1);
        let mut buffer = [0_u8; DATAGRAM_MAX_LEN];
        match encode_datagram(&datagram, PlcFormat::V1, self.sequence, &mut buffer) {
            Ok(SETPOINT_V1_LEN) => buffer[..SETPOINT_V1_LEN].try_into().ok(),
            _ => {
                self.rejected += 1;
                None
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn trace_round_trips_through_bytes() {
        let trace = Trace {
            tick: 7,
            t_origin_ns: 11,
            receive_ns: [1, 2, 3, 4, 5],
            publish_ns: [6, 7, 8, 9, u64::MAX],
        };
        assert_eq!(Trace::from_bytes(&trace.to_bytes()), Some(trace));
        assert_eq!(Trace::from_bytes(&[0_u8; TRACE_LEN - 1]), None);
    }

    #[test]
    fn samples_round_trip_through_bytes() {
        let motion = VehicleMotion {
            header: SampleHeader::for_sample::<VehicleMotion>(3, 4),
            speed_m_s: 12.5,
            yaw_rad: -0.25,
            ..VehicleMotion::default()
        };
        let bytes = sample_bytes(&motion).to_vec();
        assert_eq!(bytes.len(), core::mem::size_of::<VehicleMotion>());
        assert_eq!(sample_from_bytes::<VehicleMotion>(&bytes), Some(motion));
        assert_eq!(sample_from_bytes::<VehicleMotion>(&bytes[1..]), None);
    }

    #[test]
    fn the_chain_of_cores_produces_a_setpoint_that_encodes() {
        let config = Config::default();
        let mut vehicle = VehicleStage::new(&config).unwrap();
        let mut mca = McaStage::new(&config).unwrap();
        let mut ik = IkStage::new(&config).unwrap();
        let mut watchdog = WatchdogStage::new(&config).unwrap();
        let mut encoder = EncoderStage::new(&config).unwrap();
        let mut stamper = Stamper::default();
        let period_ns = 1_000_000;
        let mut sent = 0;
        for tick in 1..=50_u64 {
            let deadline_ns = tick * period_ns;
            let motion = vehicle.step(tick, deadline_ns, deadline_ns + 10);
            let pose = mca.step(&motion);
            let command = ik.step(&pose);
            assert_eq!(
                (command.header.tick, command.header.t_origin_ns),
                (tick, deadline_ns)
            );
            let mut setpoint = watchdog.step(deadline_ns + 100, &command);
            stamper.stamp(&mut setpoint, deadline_ns + 150);
            assert_eq!(setpoint.header.sequence, tick as u32);
            assert_eq!(setpoint.header.tick, tick);
            if encoder.encode(deadline_ns + 200, &setpoint).is_some() {
                sent += 1;
            }
        }
        // Every tick cleared the guard (a model at rest, at the middle).
        assert_eq!((sent, encoder.rejected), (50, 0));
    }
}
