//! The force on the driver's wheel, as the haptics loop computes it at its own rate: the
//! vehicle model's steering-wheel torque plus the lane departure warning's vibration,
//! scaled to the device, limited, and faded by the watchdog's state.
//!
//! - **Torque**: `gain · (lowpass(T_steering) + vibration)`, clamped to ±`max_torque_nm`, then
//!   `level = torque / device_max_torque_nm · 0x7FFF` for the kernel's constant effect
//!   (negated with `invert`, for a wheel whose driver turns a positive level clockwise).
//! - **Low-pass**: a first-order filter with corner `torque_filter_hz` on the model's torque
//!   (`y += (1 − e^(−2π f_c Δt))·(T − y)`), against the ripple of the driver's 20 ms
//!   steering steps.
//! - **Vibration**: while a warning is active, `A · sin(2π f t)` on top of the torque, its phase
//!   running on the loop's own clock.
//! - **Fade**: a factor 0…1 on everything. It rises to 1 over `fade_s` while the watchdog is
//!   soft-starting or active and the vehicle's motion is fresh; it falls to 0 over `fade_s`
//!   in every other state, with no watchdog status, or when the newest motion or watchdog
//!   status is older than `motion_stale_s` (a watchdog that stopped publishing is not
//!   active); on an emergency stop it is 0 at once.
//!
//! [`WheelForceSink`] is where the force goes: a real wheel through the kernel's
//! force-feedback interface ([`crate::force_feedback`]) in the input process, a
//! [`RecordingSink`] in tests.

use efds_config::HapticsParams;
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
    /// Corner frequency of the low-pass on the model's torque, Hz (0: none).
    pub torque_filter_hz: f64,
}

impl HapticsSettings {
    /// The settings of `[input.haptics]`.
    pub fn from_params(params: &HapticsParams) -> Self {
        Self {
            device_max_torque_nm: params.device_max_torque_nm,
            gain: params.gain,
            max_torque_nm: params.max_torque_nm,
            invert: params.invert,
            fade_s: params.fade_s,
            motion_stale_s: params.motion_stale_s,
            vibration_frequency_hz: params.vibration_frequency_hz,
            vibration_amplitude_nm: params.vibration_amplitude_nm,
            torque_filter_hz: params.torque_filter_hz,
        }
    }
}

/// One step's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HapticsInput {
    /// The newest steering-wheel torque of the vehicle model and its age, (N·m, s); `None`
    /// before the first.
    pub torque: Option<(f64, f64)>,
    /// A lane departure warning vibrates the wheel now.
    pub warning_active: bool,
    /// The watchdog's newest state and its age, (state, s); `None` before its first status.
    pub watchdog: Option<(WatchdogState, f64)>,
}

/// One step's output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelForce {
    /// The model's torque taken this step, N·m (0 without fresh motion).
    pub model_torque_nm: f64,
    /// That torque after the low-pass, N·m.
    pub filtered_torque_nm: f64,
    /// The warning's vibration, before gain and fade, N·m.
    pub vibration_nm: f64,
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
    filtered_torque_nm: f64,
}

impl Haptics {
    /// Faded out, at rest.
    pub fn new(settings: HapticsSettings) -> Self {
        Self {
            settings,
            fade: 0.0,
            vibration_phase: 0.0,
            filtered_torque_nm: 0.0,
        }
    }

    /// One step of `dt_s`.
    pub fn step(&mut self, dt_s: f64, input: &HapticsInput) -> WheelForce {
        let s = &self.settings;
        let torque = input
            .torque
            .filter(|(value, age_s)| value.is_finite() && *age_s <= s.motion_stale_s);
        let watchdog = input
            .watchdog
            .filter(|(_, age_s)| *age_s <= s.motion_stale_s)
            .map(|(state, _)| state);
        let driving = matches!(
            watchdog,
            Some(WatchdogState::Active | WatchdogState::SoftStart)
        );
        if matches!(input.watchdog, Some((WatchdogState::EStop, _))) {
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
        let alpha = if s.torque_filter_hz > 0.0 {
            1.0 - (-std::f64::consts::TAU * s.torque_filter_hz * dt_s).exp()
        } else {
            1.0
        };
        self.filtered_torque_nm += alpha * (model_nm - self.filtered_torque_nm);
        let torque_nm = (s.gain * (self.filtered_torque_nm + vibration_nm) * self.fade)
            .clamp(-s.max_torque_nm, s.max_torque_nm);
        let sign = if s.invert { -1.0 } else { 1.0 };
        let level = (sign * torque_nm / s.device_max_torque_nm * 32767.0)
            .round()
            .clamp(-32767.0, 32767.0) as i16;
        WheelForce {
            model_torque_nm: model_nm,
            filtered_torque_nm: self.filtered_torque_nm,
            vibration_nm,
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
            torque_filter_hz: 0.0,
        }
    }

    fn input(torque_nm: f64, watchdog: WatchdogState) -> HapticsInput {
        HapticsInput {
            torque: Some((torque_nm, 0.001)),
            warning_active: false,
            watchdog: Some((watchdog, 0.001)),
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

    /// The hard limit holds on the sum: a model torque just below it plus the warning's
    /// vibration never exceeds it, on either side, and the sum below the limit passes.
    #[test]
    fn the_limit_holds_on_torque_plus_vibration() {
        let mut haptics = Haptics::new(HapticsSettings {
            fade_s: 0.0,
            ..settings()
        });
        let (mut high, mut low) = (f64::NEG_INFINITY, f64::INFINITY);
        for step in 0..1000 {
            let sign = if step < 500 { 1.0 } else { -1.0 };
            let warning = HapticsInput {
                warning_active: true,
                ..input(sign * 1.8, WatchdogState::Active)
            };
            let force = haptics.step(0.001, &warning);
            assert!(force.torque_nm.abs() <= 2.0, "{force:?}");
            assert!(force.level.unsigned_abs() <= (2.0 / 2.5 * 32767.0_f64).round() as u16);
            high = high.max(force.torque_nm);
            low = low.min(force.torque_nm);
        }
        // 1.8 ± 1 N·m: clipped at +2 on top, down to 0.8 below it; mirrored after the sign change.
        assert_eq!((high, low), (2.0, -2.0));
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
        let silent_watchdog = HapticsInput {
            watchdog: Some((WatchdogState::Active, 0.2)),
            ..input(1.0, WatchdogState::Active)
        };
        assert_eq!(haptics.step(DT, &silent_watchdog).torque_nm, 0.0);
        assert_eq!(
            haptics
                .step(DT, &input(1.0, WatchdogState::Active))
                .torque_nm,
            1.0,
            "back with fresh status and motion"
        );
    }

    /// The low-pass against the closed form of a first-order lag: a step reaches
    /// `1 − e^(−2π f_c t)`, and a 25 Hz square ripple (the 20 ms steering steps) comes out
    /// with the first-order gain `1/√(1 + (f/f_c)²)` on its fundamental.
    #[test]
    fn the_low_pass_follows_a_first_order_lag() {
        let corner_hz = 15.0;
        let mut haptics = Haptics::new(HapticsSettings {
            fade_s: 0.0,
            torque_filter_hz: corner_hz,
            ..settings()
        });
        for step in 1..=50 {
            let force = haptics.step(DT, &input(1.0, WatchdogState::Active));
            let t = f64::from(step) * DT;
            let expected = 1.0 - (-std::f64::consts::TAU * corner_hz * t).exp();
            assert!(
                (force.filtered_torque_nm - expected).abs() < 1e-12,
                "step {step}: {force:?} against {expected}"
            );
            assert_eq!(force.model_torque_nm, 1.0);
        }
        // A ±0.3 N·m square wave of 40 ms period around 1 N·m, for 2 s; then the
        // fundamental's amplitude over the last second by correlation.
        let period_steps = 20; // 40 ms at 2 ms
        let mut out = Vec::new();
        for step in 0..1000 {
            let ripple = if (step / (period_steps / 2)) % 2 == 0 {
                0.3
            } else {
                -0.3
            };
            let force = haptics.step(DT, &input(1.0 + ripple, WatchdogState::Active));
            if step >= 500 {
                out.push(force.filtered_torque_nm - 1.0);
            }
        }
        let f = 1.0 / (period_steps as f64 * DT);
        let (mut c, mut q) = (0.0, 0.0);
        for (i, y) in out.iter().enumerate() {
            let phase = std::f64::consts::TAU * f * (i as f64 * DT);
            c += y * phase.cos();
            q += y * phase.sin();
        }
        let amplitude = 2.0 * (c * c + q * q).sqrt() / out.len() as f64;
        let fundamental_in = 4.0 * 0.3 / std::f64::consts::PI;
        // The discrete filter's exact gain at f (the continuous one is within 2 % here).
        let alpha = 1.0 - (-std::f64::consts::TAU * corner_hz * DT).exp();
        let w = std::f64::consts::TAU * f * DT;
        let z = num_complex_abs(alpha, 1.0 - alpha, w);
        let continuous = 1.0 / (1.0 + (f / corner_hz).powi(2)).sqrt();
        assert!(
            (z - continuous).abs() < 0.02 * continuous,
            "{z} {continuous}"
        );
        assert!(
            (amplitude / fundamental_in - z).abs() < 0.03 * z,
            "ripple fundamental {amplitude} of {fundamental_in}: gain {} against {z}",
            amplitude / fundamental_in
        );
    }

    /// |α / (1 − (1 − α)·e^(−iω))|, the gain of `y += α (x − y)` at ω rad per step.
    fn num_complex_abs(alpha: f64, pole: f64, w: f64) -> f64 {
        let re = 1.0 - pole * w.cos();
        let im = pole * w.sin();
        alpha / (re * re + im * im).sqrt()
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
