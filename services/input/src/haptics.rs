//! The force on the driver's wheel, as the haptics loop computes it at its own rate: the
//! vehicle model's steering-wheel torque plus the lane departure warning's vibration,
//! scaled to the device, limited, and faded by the watchdog's state.
//!
//! - **Torque**: `gain · (T_steering + vibration)`, clamped to ±`max_torque_nm`, then
//!   `level = torque / device_max_torque_nm · 0x7FFF` for the kernel's constant effect
//!   (negated with `invert`, for a wheel whose driver turns a positive level clockwise).
//! - **Vibration**: while a warning is active, `A · sin(2π f t)` on top of the torque, its phase
//!   running on the loop's own clock.
//! - **Fade**: a factor 0…1 on everything. It rises to 1 over `fade_s` while the watchdog is
//!   soft-starting or active and the vehicle's motion is fresh; it falls to 0 over `fade_s`
//!   in every other state, with no watchdog status, or when the newest motion is older than
//!   `motion_stale_s`; on an emergency stop it is 0 at once.
//!
//! [`WheelForceSink`] is where the force goes: a real wheel through the kernel's
//! force-feedback interface ([`crate::force_feedback`]) in the input process, a
//! [`RecordingSink`] in tests.

use shared_types::WatchdogState;

/// What the haptics loop needs to know of the wheel and the feel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HapticsSettings {
    /// The device's torque at full level (0x7FFF), N·m.
    pub device_max_torque_nm: f64,
    /// Overall gain on the model's torque and the vibration.
    pub gain: f64,
    /// Hard limit of the torque sent, N·m (at most the device's maximum).
    pub max_torque_nm: f64,
    /// The wheel's driver turns a positive level clockwise.
    pub invert: bool,
    /// Fade-in and fade-out time, s.
    pub fade_s: f64,
    /// Motion older than this fades the force out, s.
    pub motion_stale_s: f64,
    /// The warning's vibration frequency, Hz.
    pub vibration_frequency_hz: f64,
    /// The warning's vibration amplitude at the steering wheel, N·m.
    pub vibration_amplitude_nm: f64,
}

/// One step's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HapticsInput {
    /// The newest steering-wheel torque of the vehicle model and its age, (N·m, s); `None`
    /// before the first.
    pub torque: Option<(f64, f64)>,
    /// A lane departure warning vibrates the wheel now.
    pub warning_active: bool,
    /// The watchdog's state, `None` before its first status.
    pub watchdog: Option<WatchdogState>,
}

/// One step's output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelForce {
    /// The torque the wheel should exert on the hands, N·m, positive counter-clockwise,
    /// after gain, vibration, fade and limit.
    pub torque_nm: f64,
    /// The constant effect's level for the device (−0x7FFF…0x7FFF).
    pub level: i16,
    /// The fade factor, 0…1.
    pub fade: f64,
}

/// Where the force goes.
pub trait WheelForceSink {
    /// Apply one step's force; an error means the device is gone (the caller reports it
    /// once and goes on without).
    fn apply(&mut self, force: &WheelForce) -> std::io::Result<()>;
}

/// A sink that keeps every force it is given, in order (preallocate with `with_capacity`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingSink {
    /// The forces applied so far.
    pub forces: Vec<WheelForce>,
}

impl RecordingSink {
    /// Room for `steps` forces before any allocation.
    pub fn with_capacity(steps: usize) -> Self {
        Self {
            forces: Vec::with_capacity(steps),
        }
    }
}

impl WheelForceSink for RecordingSink {
    fn apply(&mut self, force: &WheelForce) -> std::io::Result<()> {
        self.forces.push(*force);
        Ok(())
    }
}

/// The haptics loop's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Haptics {
    settings: HapticsSettings,
    fade: f64,
    vibration_phase: f64,
}

impl Haptics {
    /// Faded out, at rest.
    pub fn new(settings: HapticsSettings) -> Self {
        Self {
            settings,
            fade: 0.0,
            vibration_phase: 0.0,
        }
    }

    /// One step of `dt_s`.
    pub fn step(&mut self, dt_s: f64, input: &HapticsInput) -> WheelForce {
        let s = &self.settings;
        let torque = input
            .torque
            .filter(|(value, age_s)| value.is_finite() && *age_s <= s.motion_stale_s);
        let driving = matches!(
            input.watchdog,
            Some(WatchdogState::Active | WatchdogState::SoftStart)
        );
        if input.watchdog == Some(WatchdogState::EStop) {
            self.fade = 0.0;
        } else {
            let rate = if s.fade_s > 0.0 { dt_s / s.fade_s } else { 1.0 };
            let target = if driving && torque.is_some() {
                1.0
            } else {
                0.0
            };
            self.fade = if target > self.fade {
                (self.fade + rate).min(target)
            } else {
                (self.fade - rate).max(target)
            };
        }
        let vibration_nm = if input.warning_active {
            self.vibration_phase = (self.vibration_phase
                + std::f64::consts::TAU * s.vibration_frequency_hz * dt_s)
                % std::f64::consts::TAU;
            s.vibration_amplitude_nm * self.vibration_phase.sin()
        } else {
            self.vibration_phase = 0.0;
            0.0
        };
        let model_nm = torque.map_or(0.0, |(value, _)| value);
        let torque_nm = (s.gain * (model_nm + vibration_nm) * self.fade)
            .clamp(-s.max_torque_nm, s.max_torque_nm);
        let sign = if s.invert { -1.0 } else { 1.0 };
        let level = (sign * torque_nm / s.device_max_torque_nm * 32767.0)
            .round()
            .clamp(-32767.0, 32767.0) as i16;
        WheelForce {
            torque_nm,
            level,
            fade: self.fade,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn settings() -> HapticsSettings {
        HapticsSettings {
            device_max_torque_nm: 2.5,
            gain: 1.0,
            max_torque_nm: 2.0,
            invert: false,
            fade_s: 0.5,
            motion_stale_s: 0.05,
            vibration_frequency_hz: 30.0,
            vibration_amplitude_nm: 1.0,
        }
    }

    fn input(torque_nm: f64, watchdog: WatchdogState) -> HapticsInput {
        HapticsInput {
            torque: Some((torque_nm, 0.001)),
            warning_active: false,
            watchdog: Some(watchdog),
        }
    }

    const DT: f64 = 0.002;

    #[test]
    fn the_torque_fades_in_while_active_and_reaches_the_device_level() {
        let mut haptics = Haptics::new(settings());
        let mut sink = RecordingSink::with_capacity(1000);
        for _ in 0..500 {
            let force = haptics.step(DT, &input(-1.0, WatchdogState::Active));
            sink.apply(&force).unwrap();
        }
        // Linear over 0.5 s = 250 steps of 2 ms, then held.
        assert!(
            (sink.forces[124].fade - 0.5).abs() < 1e-9,
            "{:?}",
            sink.forces[124]
        );
        assert!((sink.forces[124].torque_nm + 0.5).abs() < 1e-9);
        let last = sink.forces[499];
        assert_eq!(last.fade, 1.0);
        assert_eq!(last.torque_nm, -1.0);
        // −1 N·m of a 2.5 N·m device: −0.4 · 32767 = −13 106.8.
        assert_eq!(last.level, -13107);
        // The fade never jumps by more than one step's share.
        for pair in sink.forces.windows(2) {
            assert!((pair[1].fade - pair[0].fade).abs() <= DT / 0.5 + 1e-12);
        }
    }

    #[test]
    fn limits_gain_and_inversion() {
        let mut haptics = Haptics::new(HapticsSettings {
            gain: 2.0,
            invert: true,
            fade_s: 0.0,
            ..settings()
        });
        // 2 · 1.5 = 3 N·m, limited to 2 N·m; inverted for the device.
        let force = haptics.step(DT, &input(1.5, WatchdogState::Active));
        assert_eq!(force.torque_nm, 2.0);
        assert_eq!(force.level, -26214);
        let force = haptics.step(DT, &input(-0.25, WatchdogState::Active));
        assert_eq!(force.torque_nm, -0.5);
        assert_eq!(force.level, 6553);
    }

    #[test]
    fn parking_fades_out_smoothly_and_an_emergency_stop_cuts_at_once() {
        let mut haptics = Haptics::new(settings());
        for _ in 0..300 {
            haptics.step(DT, &input(1.0, WatchdogState::Active));
        }
        let mut previous = 1.0;
        for step in 1..=250 {
            let force = haptics.step(DT, &input(1.0, WatchdogState::Parking));
            let expected = 1.0 - f64::from(step) * DT / 0.5;
            assert!(
                (force.fade - expected.max(0.0)).abs() < 1e-9,
                "step {step}: {force:?}"
            );
            assert!(force.fade <= previous);
            previous = force.fade;
        }
        assert_eq!(
            haptics
                .step(DT, &input(1.0, WatchdogState::Parking))
                .torque_nm,
            0.0
        );
        for _ in 0..300 {
            haptics.step(DT, &input(1.0, WatchdogState::Active));
        }
        let cut = haptics.step(DT, &input(1.0, WatchdogState::EStop));
        assert_eq!((cut.fade, cut.torque_nm, cut.level), (0.0, 0.0, 0));
    }

    #[test]
    fn stale_or_missing_motion_and_no_watchdog_fade_out() {
        let mut haptics = Haptics::new(HapticsSettings {
            fade_s: 0.0,
            ..settings()
        });
        assert_eq!(
            haptics
                .step(DT, &input(1.0, WatchdogState::Active))
                .torque_nm,
            1.0
        );
        let stale = HapticsInput {
            torque: Some((1.0, 0.2)),
            ..input(1.0, WatchdogState::Active)
        };
        assert_eq!(haptics.step(DT, &stale).torque_nm, 0.0);
        let none = HapticsInput {
            torque: None,
            ..input(1.0, WatchdogState::Active)
        };
        assert_eq!(haptics.step(DT, &none).torque_nm, 0.0);
        let nan = HapticsInput {
            torque: Some((f64::NAN, 0.0)),
            ..input(1.0, WatchdogState::Active)
        };
        assert_eq!(haptics.step(DT, &nan).torque_nm, 0.0);
        let no_watchdog = HapticsInput {
            watchdog: None,
            ..input(1.0, WatchdogState::Active)
        };
        assert_eq!(haptics.step(DT, &no_watchdog).torque_nm, 0.0);
    }

    #[test]
    fn a_warning_vibrates_at_its_frequency_and_amplitude() {
        let mut haptics = Haptics::new(HapticsSettings {
            fade_s: 0.0,
            ..settings()
        });
        let warning = HapticsInput {
            warning_active: true,
            ..input(0.0, WatchdogState::Active)
        };
        // 1 s at 1 kHz: 30 periods of a 1 N·m sine.
        let torques: Vec<f64> = (0..1000)
            .map(|_| haptics.step(0.001, &warning).torque_nm)
            .collect();
        let peak = torques.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        assert!((peak - 1.0).abs() < 0.01, "{peak}");
        let rising_zero_crossings = torques
            .windows(2)
            .filter(|w| w[0] < 0.0 && w[1] >= 0.0)
            .count();
        assert!(
            (29..=30).contains(&rising_zero_crossings),
            "{rising_zero_crossings}"
        );
        // Without a warning, nothing but the model's torque.
        assert_eq!(
            haptics
                .step(0.001, &input(0.3, WatchdogState::Active))
                .torque_nm,
            0.3
        );
    }
}
