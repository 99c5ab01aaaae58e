//! A real steering wheel and pedals: the pure mapping from raw evdev axis values and key
//! presses to the driver's controls (calibration, inversion, dead zones, clamping, gear
//! and platform buttons). The process shell reads the device ([`crate::device`]) and feeds
//! the events here; nothing here does I/O or allocates, and no raw value (any `i32`) can
//! give a NaN or a value outside the controls' ranges.

use efds_config::input::{AxisParams, WheelParams};
use shared_types::buttons;

use crate::InputError;

/// Number of evdev absolute-axis codes (ABS_CNT in linux/input-event-codes.h).
pub const ABS_SLOTS: usize = 64;

/// One calibrated axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisMap {
    /// The evdev axis code; `None`: not connected.
    pub code: Option<u16>,
    raw_min: f64,
    raw_max: f64,
    raw_centre: f64,
    invert: bool,
    dead_zone_ratio: f64,
}

impl AxisMap {
    /// The map of a validated `[input.wheel.*]` table.
    pub fn new(params: &AxisParams) -> Self {
        Self {
            code: params.code(),
            raw_min: params.raw_min,
            raw_max: params.raw_max,
            raw_centre: params.raw_centre,
            invert: params.invert,
            dead_zone_ratio: params.dead_zone_ratio.clamp(0.0, 0.5),
        }
    }

    /// A pedal, 0 (released) … 1 (floored): raw_min → 0 and raw_max → 1 (swapped when
    /// inverted), clamped; below the dead zone 0, the rest rescaled to reach 1.
    pub fn pedal_ratio(&self, raw: i32) -> f64 {
        let span = self.raw_max - self.raw_min;
        if span.is_nan() || span <= 0.0 {
            return 0.0;
        }
        let mut ratio = ((f64::from(raw) - self.raw_min) / span).clamp(0.0, 1.0);
        if self.invert {
            ratio = 1.0 - ratio;
        }
        remove_dead_zone(ratio, self.dead_zone_ratio)
    }

    /// The steering wheel, −1 (full lock one way) … +1 (the other), 0 at raw_centre; each
    /// side scaled on its own (raw_min → −1, raw_max → +1, negated when inverted), clamped;
    /// inside the dead zone around the centre 0, the rest rescaled to reach ±1.
    pub fn steering_ratio(&self, raw: i32) -> f64 {
        let raw = f64::from(raw);
        let ratio = if raw >= self.raw_centre {
            let span = self.raw_max - self.raw_centre;
            if span > 0.0 {
                (raw - self.raw_centre) / span
            } else {
                0.0
            }
        } else {
            let span = self.raw_centre - self.raw_min;
            if span > 0.0 {
                (raw - self.raw_centre) / span
            } else {
                0.0
            }
        };
        let ratio = ratio.clamp(-1.0, 1.0);
        let ratio = if self.invert { -ratio } else { ratio };
        remove_dead_zone(ratio.abs(), self.dead_zone_ratio).copysign(ratio)
    }
}

/// `ratio` in [0, 1] with [0, dead zone] cut to 0 and the rest stretched back to [0, 1].
fn remove_dead_zone(ratio: f64, dead_zone_ratio: f64) -> f64 {
    if ratio <= dead_zone_ratio {
        0.0
    } else {
        ((ratio - dead_zone_ratio) / (1.0 - dead_zone_ratio)).clamp(0.0, 1.0)
    }
}

/// The driver's controls read from the wheel and pedals.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WheelControls {
    /// Steering-wheel angle, rad, positive left.
    pub steering_wheel_angle_rad: f64,
    /// Throttle, 0…1.
    pub throttle_ratio: f64,
    /// Brake, 0…1.
    pub brake_ratio: f64,
    /// Clutch, 0 (engaged) … 1 (pressed); 0 without a clutch pedal.
    pub clutch_ratio: f64,
    /// Gear, 1 … gears.
    pub gear: i32,
    /// Buttons pressed since the last read, and the turn indicator that is on, bits of
    /// [`shared_types::buttons`].
    pub buttons: u32,
}

/// The state of a wheel and pedals, fed with raw events.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelInput {
    steering: AxisMap,
    throttle: AxisMap,
    brake: AxisMap,
    clutch: AxisMap,
    half_lock_rad: f64,
    gears: i32,
    gear: i32,
    keys: WheelKeys,
    /// Latest raw value of every axis; `None` until the device reported it.
    raw: [Option<i32>; ABS_SLOTS],
    pending_buttons: u32,
    /// The turn indicator that is on (`INDICATOR_LEFT`, `INDICATOR_RIGHT` or 0).
    indicator: u32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct WheelKeys {
    gear_up: u16,
    gear_down: u16,
    start: u16,
    park: u16,
    estop: u16,
    reset: u16,
    indicator_left: u16,
    indicator_right: u16,
}

impl WheelInput {
    /// The mapping of `[input.wheel]` (validated here).
    pub fn new(params: &WheelParams) -> Result<Self, InputError> {
        params.validate()?;
        Ok(Self {
            steering: AxisMap::new(&params.steering),
            throttle: AxisMap::new(&params.throttle),
            brake: AxisMap::new(&params.brake),
            clutch: AxisMap::new(&params.clutch),
            half_lock_rad: 0.5 * params.lock_to_lock_deg.to_radians(),
            gears: params.gears,
            gear: 1,
            keys: WheelKeys {
                gear_up: params.gear_up_key,
                gear_down: params.gear_down_key,
                start: params.start_key,
                park: params.park_key,
                estop: params.estop_key,
                reset: params.reset_key,
                indicator_left: params.indicator_left_key,
                indicator_right: params.indicator_right_key,
            },
            raw: [None; ABS_SLOTS],
            pending_buttons: 0,
            indicator: 0,
        })
    }

    /// The axis codes the mapping reads (steering, throttle, brake, clutch).
    pub fn axis_codes(&self) -> [Option<u16>; 4] {
        [
            self.steering.code,
            self.throttle.code,
            self.brake.code,
            self.clutch.code,
        ]
    }

    /// An absolute-axis event (EV_ABS `code`, `value`); codes beyond ABS_CNT are ignored.
    pub fn axis_event(&mut self, code: u16, value: i32) {
        if let Some(slot) = self.raw.get_mut(usize::from(code)) {
            *slot = Some(value);
        }
    }

    /// A key event (EV_KEY `code`; value 1 press, 0 release, 2 auto-repeat). A press of
    /// a configured key shifts or requests its button; a press of an indicator key switches
    /// that indicator on (and the other off) or, when it is on, off, like a car's indicator
    /// stalk; repeats and releases do nothing.
    pub fn key_event(&mut self, code: u16, value: i32) {
        if value != 1 || code == 0 {
            return;
        }
        let keys = self.keys;
        if code == keys.gear_up {
            self.gear = (self.gear + 1).min(self.gears);
        }
        if code == keys.gear_down {
            self.gear = (self.gear - 1).max(1);
        }
        for (key, bit) in [
            (keys.start, buttons::START),
            (keys.park, buttons::PARK),
            (keys.estop, buttons::ESTOP),
            (keys.reset, buttons::RESET),
        ] {
            if code == key {
                self.pending_buttons |= bit;
            }
        }
        for (key, bit) in [
            (keys.indicator_left, buttons::INDICATOR_LEFT),
            (keys.indicator_right, buttons::INDICATOR_RIGHT),
        ] {
            if code == key {
                self.indicator = if self.indicator == bit { 0 } else { bit };
            }
        }
    }

    fn raw_of(&self, map: &AxisMap) -> Option<i32> {
        map.code
            .and_then(|code| self.raw.get(usize::from(code)).copied().flatten())
    }

    /// The controls now; the buttons pressed since the last call (each reported once).
    /// An axis the device has not reported yet reads as centred or released.
    pub fn controls(&mut self) -> WheelControls {
        let pedal = |map: &AxisMap| self.raw_of(map).map_or(0.0, |raw| map.pedal_ratio(raw));
        let steering_ratio = self
            .raw_of(&self.steering)
            .map_or(0.0, |raw| self.steering.steering_ratio(raw));
        WheelControls {
            steering_wheel_angle_rad: steering_ratio * self.half_lock_rad,
            throttle_ratio: pedal(&self.throttle),
            brake_ratio: pedal(&self.brake),
            clutch_ratio: pedal(&self.clutch),
            gear: self.gear,
            buttons: core::mem::take(&mut self.pending_buttons) | self.indicator,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn axis(raw_min: f64, raw_max: f64, raw_centre: f64, invert: bool, dz: f64) -> AxisMap {
        AxisMap::new(&AxisParams {
            axis: "ABS_X".into(),
            raw_min,
            raw_max,
            raw_centre,
            invert,
            dead_zone_ratio: dz,
        })
    }

    #[test]
    fn pedal_calibration_edges_dead_zone_and_inversion() {
        // 0…255 with a 10 % dead zone: 25.5 raw is the edge; 127.5 (50 %) →
        // (0.5 − 0.1)/0.9 = 0.4444.
        let pedal = axis(0.0, 255.0, 127.5, false, 0.1);
        assert_eq!(pedal.pedal_ratio(0), 0.0);
        assert_eq!(pedal.pedal_ratio(25), 0.0);
        assert!(pedal.pedal_ratio(26) > 0.0);
        assert_eq!(pedal.pedal_ratio(255), 1.0);
        let half = 0.5 * 255.0;
        let expected = (half / 255.0 - 0.1) / 0.9;
        assert!((pedal.pedal_ratio(127) - (127.0 / 255.0 - 0.1) / 0.9).abs() < 1e-12);
        assert!(expected > 0.444 && expected < 0.445);
        // Beyond the calibration: clamped.
        assert_eq!(pedal.pedal_ratio(-1000), 0.0);
        assert_eq!(pedal.pedal_ratio(1000), 1.0);
        // Inverted (a pedal that reads 255 released, 0 floored), no dead zone.
        let inverted = axis(0.0, 255.0, 127.5, true, 0.0);
        assert_eq!(inverted.pedal_ratio(255), 0.0);
        assert_eq!(inverted.pedal_ratio(0), 1.0);
        assert!((inverted.pedal_ratio(51) - 0.8).abs() < 1e-12);
    }

    #[test]
    fn steering_calibration_centre_dead_zone_and_inversion() {
        // An off-centre calibration: 0 … 1000 … 3000. Each side scales on its own.
        let wheel = axis(0.0, 3000.0, 1000.0, false, 0.0);
        assert_eq!(wheel.steering_ratio(1000), 0.0);
        assert_eq!(wheel.steering_ratio(0), -1.0);
        assert_eq!(wheel.steering_ratio(3000), 1.0);
        assert!((wheel.steering_ratio(500) + 0.5).abs() < 1e-12);
        assert!((wheel.steering_ratio(2000) - 0.5).abs() < 1e-12);
        assert_eq!(wheel.steering_ratio(-50_000), -1.0);
        assert_eq!(wheel.steering_ratio(50_000), 1.0);
        // Inverted with a 5 % dead zone: 1040 is inside it (2 % right), 1500 (25 %) →
        // −(0.25 − 0.05)/0.95.
        let wheel = axis(0.0, 3000.0, 1000.0, true, 0.05);
        assert_eq!(wheel.steering_ratio(1040), 0.0);
        assert_eq!(wheel.steering_ratio(960), 0.0);
        assert!((wheel.steering_ratio(1500) + 0.2 / 0.95).abs() < 1e-12);
        assert_eq!(wheel.steering_ratio(0), 1.0);
    }

    #[test]
    fn any_raw_value_maps_into_range_without_nan() {
        let maps = [
            axis(0.0, 255.0, 127.5, false, 0.03),
            axis(0.0, 255.0, 127.5, true, 0.5),
            axis(-32768.0, 32767.0, 0.0, true, 0.0),
            axis(0.0, 65535.0, 32767.5, false, 0.2),
        ];
        let mut raws = vec![
            i32::MIN,
            i32::MIN + 1,
            -1,
            0,
            1,
            255,
            256,
            i32::MAX - 1,
            i32::MAX,
        ];
        // A deterministic sweep over the whole i32 range.
        let mut value: i64 = i64::from(i32::MIN);
        while value <= i64::from(i32::MAX) {
            raws.push(value as i32);
            value += 9_999_991;
        }
        for map in &maps {
            for &raw in &raws {
                let pedal = map.pedal_ratio(raw);
                let steering = map.steering_ratio(raw);
                assert!((0.0..=1.0).contains(&pedal), "{map:?} {raw}: {pedal}");
                assert!(
                    (-1.0..=1.0).contains(&steering),
                    "{map:?} {raw}: {steering}"
                );
            }
        }
    }

    #[test]
    fn indicator_keys_switch_one_indicator_on_or_off_and_it_stays_in_every_output() {
        let params = WheelParams {
            indicator_left_key: 0x122,
            indicator_right_key: 0x123,
            ..WheelParams::default()
        };
        let mut wheel = WheelInput::new(&params).unwrap();
        assert_eq!(wheel.controls().buttons, 0);
        wheel.key_event(0x122, 1);
        wheel.key_event(0x122, 0); // the release changes nothing
        wheel.key_event(0x122, 2); // nor does an auto-repeat
                                   // A level, not an edge: reported in every output while it is on.
        assert_eq!(wheel.controls().buttons, buttons::INDICATOR_LEFT);
        assert_eq!(wheel.controls().buttons, buttons::INDICATOR_LEFT);
        // The right one replaces it; pressing it again switches it off.
        wheel.key_event(0x123, 1);
        assert_eq!(wheel.controls().buttons, buttons::INDICATOR_RIGHT);
        wheel.key_event(0x123, 1);
        assert_eq!(wheel.controls().buttons, 0);
    }

    #[test]
    fn wheel_maps_events_to_controls_with_lock_and_buttons() {
        let mut params = WheelParams {
            lock_to_lock_deg: 900.0,
            gears: 5,
            gear_up_key: 0x126,
            gear_down_key: 0x127,
            start_key: 0x120,
            estop_key: 0x121,
            ..WheelParams::default()
        };
        let mut wheel = WheelInput::new(&params).unwrap();
        // Nothing reported yet: centred, released, first gear.
        let controls = wheel.controls();
        assert_eq!(
            controls,
            WheelControls {
                gear: 1,
                ..WheelControls::default()
            }
        );
        // Default G29 calibration: ABS_X 0…65535, centre 32767.5, inverted (raw rising to
        // the right, output positive left): raw 0 = full left = +450°.
        wheel.axis_event(0x00, 0);
        wheel.axis_event(0x02, 0); // throttle floored (inverted pedal)
        wheel.axis_event(0x05, 255); // brake released
        wheel.axis_event(0x01, 255); // clutch released
        wheel.axis_event(200, 5); // beyond ABS_CNT: ignored
        let controls = wheel.controls();
        assert!((controls.steering_wheel_angle_rad - 450_f64.to_radians()).abs() < 1e-12);
        assert_eq!(
            (
                controls.throttle_ratio,
                controls.brake_ratio,
                controls.clutch_ratio
            ),
            (1.0, 0.0, 0.0)
        );
        // Gears: up three times, down once, clamped at 1…5.
        for _ in 0..3 {
            wheel.key_event(0x126, 1);
            wheel.key_event(0x126, 0);
        }
        wheel.key_event(0x126, 2); // auto-repeat: ignored
        wheel.key_event(0x127, 1);
        assert_eq!(wheel.controls().gear, 3);
        for _ in 0..10 {
            wheel.key_event(0x126, 1);
        }
        assert_eq!(wheel.controls().gear, 5);
        for _ in 0..10 {
            wheel.key_event(0x127, 1);
        }
        assert_eq!(wheel.controls().gear, 1);
        // Buttons are reported once.
        wheel.key_event(0x120, 1);
        wheel.key_event(0x121, 1);
        assert_eq!(wheel.controls().buttons, buttons::START | buttons::ESTOP);
        assert_eq!(wheel.controls().buttons, 0);
        // A bad calibration is refused with its key.
        params.steering.raw_max = -1.0;
        let message = WheelInput::new(&params).unwrap_err().to_string();
        assert!(
            message.contains("input.wheel.steering.raw_max"),
            "{message}"
        );
    }
}
