//! `[vehicle]`: the vehicle model (docs/models.md §4.4, §4.2): the 14-DOF two-track model
//! (default, `[vehicle.two_track]` holds its own keys) or the nonlinear single track.
//!
//! The default car is a Golf IV class compact: docs/models.md §4.2 gives the mass (1300 kg) and
//! the axle distances (l_v 1.11 m, l_h 1.23 m); everything else is a documented choice for
//! such a car (1.6 l petrol, 75 kW, 150 N·m, front-wheel drive, 195/65 R15 tyres).
//! Frames are ISO 8855 (x forward, y left, z up); positions of the driver's head are
//! relative to the centre of gravity in the body frame.

use serde::Deserialize;

use crate::section::config_section;
use crate::{check, ConfigError};

// Gravity for the consistency checks (docs/models.md §0): the one constant of shared-types.
use shared_types::GRAVITY_M_S2;

config_section! {
/// `[vehicle]`.
pub struct VehicleParams in "vehicle" |s| {
    /// Which vehicle core runs: `"two-track"` (the 14-DOF model of docs/models.md §4.4, the
    /// default) or `"single-track"` (the nonlinear single track with load-transfer roll and
    /// pitch). Both share every key of `[vehicle]`; the two-track adds `[vehicle.two_track]`
    /// and takes its roll and pitch from the springs, so it ignores `roll_stiffness_nm_rad`,
    /// `roll_damping_nms_rad`, `pitch_stiffness_nm_rad` and `pitch_damping_nms_rad`.
    model: VehicleModelKind = VehicleModelKind::TwoTrack;
    /// Total vehicle mass, kg (docs/models.md §4.2 m_v).
    mass_kg: f64 = 1300.0, in_range(100.0, 10_000.0);
    /// Sprung (body) mass that rolls and pitches, kg; the rest is the unsprung mass of
    /// wheels, brakes and axles (≈ 4 × 35 kg).
    sprung_mass_kg: f64 = 1160.0, above(0.0, s.mass_kg);
    /// Yaw inertia of the whole vehicle about the vertical axis through the CG, kg·m².
    /// 1850 ≈ 0.97·m·l_f·l_r, within the usual 0.9–1.1 band of compact cars.
    yaw_inertia_kg_m2: f64 = 1850.0, in_range(10.0, 1.0e5);
    /// Roll inertia of the sprung mass about the roll axis, kg·m².
    roll_inertia_kg_m2: f64 = 450.0, in_range(1.0, 1.0e5);
    /// Pitch inertia of the sprung mass about the pitch axis, kg·m².
    pitch_inertia_kg_m2: f64 = 1700.0, in_range(1.0, 1.0e5);
    /// Distance from the CG to the front axle, m (docs/models.md §4.2 l_v).
    cg_to_front_axle_m: f64 = 1.11, in_range(0.1, 5.0);
    /// Distance from the CG to the rear axle, m (docs/models.md §4.2 l_h).
    cg_to_rear_axle_m: f64 = 1.23, in_range(0.1, 5.0);
    /// Height of the CG above the road, m; sets the longitudinal load transfer.
    cg_height_m: f64 = 0.55, in_range(0.0, 2.0);
    /// Height of the roll axis under the CG above the road, m (at most `cg_height_m`).
    roll_centre_height_m: f64 = 0.1, in_range(0.0, s.cg_height_m);
    /// Height of the pitch centre above the road, m (at most `cg_height_m`); it lumps the
    /// anti-dive/anti-squat geometry: the higher, the less the body pitches.
    pitch_centre_height_m: f64 = 0.2, in_range(0.0, s.cg_height_m);
    /// Roll stiffness of the suspension (springs and anti-roll bars), N·m/rad: 45 kN·m/rad
    /// from 20 kN/m wheel rates on a 1.5 m track plus 25 kN·m/rad of anti-roll bars.
    roll_stiffness_nm_rad: f64 = 70000.0, above(s.roll_gravity_nm_rad(), 1.0e7);
    /// Roll damping, N·m·s/rad (damping ratio ≈ 0.4 with the defaults).
    roll_damping_nms_rad: f64 = 4300.0, in_range(0.0, 1.0e6);
    /// Pitch stiffness of the suspension, N·m/rad: 2·20 kN/m·(l_f² + l_r²).
    pitch_stiffness_nm_rad: f64 = 110000.0, above(s.pitch_gravity_nm_rad(), 1.0e7);
    /// Pitch damping, N·m·s/rad (damping ratio ≈ 0.4 with the defaults).
    pitch_damping_nms_rad: f64 = 11000.0, in_range(0.0, 1.0e6);
    /// Rolling radius of the tyres, m (195/65 R15).
    wheel_radius_m: f64 = 0.31, in_range(0.1, 1.5);
    /// Spin inertia of the front axle (two wheels, discs, drive shafts), kg·m². The engine
    /// is not coupled in: its reflected inertia is not modelled.
    front_axle_spin_inertia_kg_m2: f64 = 2.0, in_range(0.01, 100.0);
    /// Spin inertia of the rear axle (two wheels, discs), kg·m².
    rear_axle_spin_inertia_kg_m2: f64 = 1.8, in_range(0.01, 100.0);
    /// Magic Formula stiffness factor B of the front axle on slip angle, 1/rad. Below the
    /// tyre's 10 on purpose: the single track has neither lateral load transfer nor tyre
    /// load sensitivity, where a real front-drive car's understeer comes from, so a softer
    /// front axle lumps it in (understeer gradient ≈ 1.3e-3 rad/(m/s²)). The two-track
    /// model uses the same B: its linear understeer gradient at the static loads is then
    /// 1.38e-3 rad/(m/s²), to which its load transfer adds at large lateral acceleration.
    tyre_lateral_b_front: f64 = 8.0, in_range(0.1, 100.0);
    /// Magic Formula stiffness factor B of the rear axle on slip angle, 1/rad.
    tyre_lateral_b_rear: f64 = 10.0, in_range(0.1, 100.0);
    /// Magic Formula stiffness factor B on slip ratio (both axles).
    tyre_longitudinal_b: f64 = 10.0, in_range(0.1, 100.0);
    /// Magic Formula shape factor C.
    // C < 2 keeps C·atan(·) < π: the force never changes sign at large slip.
    tyre_c: f64 = 1.9, in_range(0.5, 1.99);
    /// Magic Formula peak factor D (friction-normalised).
    tyre_d: f64 = 1.0, in_range(0.1, 2.0);
    /// Magic Formula curvature factor E.
    // E ≤ 1 keeps the Magic Formula argument increasing with slip.
    tyre_e: f64 = 0.97, in_range(-5.0, 1.0);
    /// Road friction coefficient μ (1 = dry asphalt).
    road_friction_coefficient: f64 = 1.0, in_range(0.05, 1.5);
    /// Maximum engine torque, N·m (below the power limit).
    engine_max_torque_nm: f64 = 150.0, in_range(0.0, 5000.0);
    /// Maximum engine power, W.
    engine_max_power_w: f64 = 75000.0, in_range(0.0, 1.0e6);
    /// Overall ratio engine to wheels of the one gear modelled (≈ the Golf's 2nd gear times
    /// final drive). Above the speed where the torque limit meets the power limit the model
    /// assumes ideal gear changes that hold the engine at its power limit: no shifts, no
    /// rev limiter.
    drivetrain_ratio: f64 = 9.0, in_range(0.5, 50.0);
    /// Drivetrain efficiency engine to wheels, 0–1.
    drivetrain_efficiency: f64 = 0.9, above(0.0, 1.0);
    /// Total brake torque of all four wheels at `brake_ratio` 1, N·m. 3750 N·m demand
    /// 0.95 g on 1300 kg with 0.31 m wheels: close to 1 g, yet below the tyre peak on both
    /// axles with the default front share, so that no wheel locks on a dry road.
    brake_max_torque_nm: f64 = 3750.0, in_range(0.0, 50_000.0);
    /// Share of the brake torque on the front axle, 0–1 (the ideal share at 0.95 g is
    /// (l_r + 0.95·h)/L ≈ 0.75).
    brake_front_share: f64 = 0.75, in_range(0.0, 1.0);
    /// Drag coefficient times frontal area c_w·A, m².
    drag_area_m2: f64 = 0.65, in_range(0.0, 10.0);
    /// Air density, kg/m³.
    air_density_kg_m3: f64 = 1.2, in_range(0.0, 2.0);
    /// Rolling resistance coefficient f_r (force / normal load).
    rolling_resistance_coefficient: f64 = 0.012, in_range(0.0, 0.1);
    /// Steering ratio: steering-wheel angle / front road-wheel angle.
    steering_ratio: f64 = 16.0, in_range(1.0, 50.0);
    /// Largest front road-wheel angle (the rack's end stop), degrees.
    front_steer_limit_deg: f64 = 35.0, above(0.0, 60.0);
    /// Time constant of the first-order low-pass on the held 20 ms driver input, s
    /// (0 = no smoothing).
    input_time_constant_s: f64 = 0.03, in_range(0.0, 1.0);
    /// Speed floor of the slip denominators, m/s: below it slip ratio and slip angle are
    /// taken relative to this speed, which turns the tyre into a stiff damper at standstill
    /// instead of a singularity.
    slip_speed_floor_m_s: f64 = 0.5, in_range(0.05, 5.0);
    /// Integration sub-steps per tick.
    integration_substeps: u32 = 2, int(1, 100);
    /// Forward speed at start and after a reset, m/s (wheels rolling freely).
    initial_speed_m_s: f64 = 0.0, in_range(0.0, 100.0);
    /// Position of the driver's head relative to the CG in the body frame (x fwd, y left,
    /// z up), m: behind the CG, left seat, 0.6 m above the CG.
    head_position_m: [f64; 3] = [-0.2, 0.37, 0.6];
    /// `[vehicle.two_track]`: the keys only the two-track model uses.
    two_track: TwoTrackParams = TwoTrackParams::default();
    /// `[vehicle.steering]`: the steering system behind the steering-wheel torque (both
    /// models).
    steering: SteeringParams = SteeringParams::default();
    /// Where the vehicle's motion comes from: `"model"` (EFDS's own vehicle model, driven
    /// by `[input]`, the default), `"telemetry"` (a game's or a lab simulator's UDP motion
    /// stream, `[telemetry]`; the model does not run) or `"external"` (another process
    /// publishes `VehicleMotion` on `vehicle_motion_external`, e.g.
    /// python/examples/vehicle_model.py; the vehicle stage relays it on its 1 ms clock and
    /// stamps it, docs/python.md).
    source: VehicleSource = VehicleSource::Model;
    /// With `source = "external"`: a motion sample older than this (its publish time to the
    /// tick) is not relayed; the chain then goes stale and the watchdog parks, ms.
    external_stale_ms: f64 = 20.0, in_range(1.0, 1000.0);
}
}

/// `[vehicle] source`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VehicleSource {
    /// EFDS's own vehicle model.
    #[default]
    Model,
    /// A telemetry stream decoded by the vehicle stage (`[telemetry]`).
    Telemetry,
    /// Another process publishes `VehicleMotion`.
    External,
}

/// `[vehicle] model`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VehicleModelKind {
    /// The 14-DOF two-track model (docs/models.md §4.4).
    #[default]
    TwoTrack,
    /// The nonlinear single-track model.
    SingleTrack,
}

config_section! {
/// `[vehicle.two_track]`: suspension, track widths and tyre details of the 14-DOF model.
///
/// The dissertation's 14-DOF model (eq. 3.71–3.78) prints no parameters; the springs come
/// from docs/models.md §4.2 (Table 3.12) where they fit a Golf IV class car, the rest are
/// documented choices (docs/vehicle-model.md). Rates are wheel rates (force at the wheel
/// per wheel travel), per wheel.
pub struct TwoTrackParams in "vehicle.two_track" |s| {
    /// Front track width, m (Golf IV: 1513 mm).
    front_track_m: f64 = 1.513, in_range(0.5, 3.0);
    /// Rear track width, m (Golf IV: 1494 mm).
    rear_track_m: f64 = 1.494, in_range(0.5, 3.0);
    /// Unsprung mass of one front wheel (wheel, tyre, brake, upright, half the links), kg.
    /// With the two-track model, `vehicle.sprung_mass_kg` + 2·front + 2·rear must equal
    /// `vehicle.mass_kg` (±1 kg).
    unsprung_mass_front_kg: f64 = 37.5, above(1.0, 500.0);
    /// Unsprung mass of one rear wheel, kg.
    unsprung_mass_rear_kg: f64 = 32.5, above(1.0, 500.0);
    /// Suspension spring wheel rate of one front wheel, N/m (docs/models.md §4.2 k_A = 17 000).
    spring_rate_front_n_m: f64 = 17000.0, in_range(1000.0, 1.0e6);
    /// Suspension spring wheel rate of one rear wheel, N/m (docs/models.md §4.2 k_A = 17 000).
    spring_rate_rear_n_m: f64 = 17000.0, in_range(1000.0, 1.0e6);
    /// Damper wheel rate of one front wheel, N·s/m. Table 3.12's c_A = 5401 N·s/m would damp
    /// the body at ζ ≈ 1.1 (no production car); 1500 gives ζ ≈ 0.3, a usual comfort tune.
    damper_rate_front_ns_m: f64 = 1500.0, in_range(0.0, 1.0e5);
    /// Damper wheel rate of one rear wheel, N·s/m (ζ ≈ 0.33 on the lighter rear corner).
    damper_rate_rear_ns_m: f64 = 1500.0, in_range(0.0, 1.0e5);
    /// Front anti-roll bar, N/m: the force on each wheel per metre of difference between
    /// the left and right suspension travel. The axle's roll stiffness is
    /// `(k_spring/2 + k_bar)·track²`: 19.5 kN·m/rad of springs plus 22.9 of bar at the front.
    anti_roll_bar_front_n_m: f64 = 10000.0, in_range(0.0, 1.0e6);
    /// Rear anti-roll bar, N/m (19.0 + 6.7 kN·m/rad at the rear: the front carries ~63 % of
    /// the roll stiffness, as front-drive compacts do, which adds understeer at large a_y).
    anti_roll_bar_rear_n_m: f64 = 3000.0, in_range(0.0, 1.0e6);
    /// Vertical stiffness of one tyre, N/m (docs/models.md §4.1 k_R = 190 000, a 195/65 R15 at
    /// its rated pressure; Table 3.12's 85 000 is half of what such a tyre has).
    tyre_vertical_stiffness_n_m: f64 = 190000.0, in_range(1.0e4, 1.0e7);
    /// Load sensitivity of the tyre's friction: the peak factor is
    /// `D·(1 − sensitivity·(Fz/Fz0 − 1))`, so the cornering stiffness `B·C·D(Fz)·Fz` grows less
    /// than linearly with the load and lateral load transfer costs axle grip. 0 = none.
    // Below 1 the peak factor stays positive up to twice the nominal load.
    tyre_load_sensitivity: f64 = 0.1, in_range(0.0, 0.5);
    /// Nominal load Fz0 of the load sensitivity, N (≈ the static wheel load of the car).
    tyre_nominal_load_n: f64 = 3200.0, in_range(100.0, 1.0e5);
}
}

config_section! {
/// `[vehicle.steering]`: the steering system between the front tyres and the steering wheel,
/// which turns the tyres' aligning moments into the torque the driver feels (docs/wheel.md).
/// The trails and loads come from the tyres of `[vehicle]` (the tyre's vertical stiffness
/// from `[vehicle.two_track]`, for both models); the rest is a documented choice for an
/// electrically assisted compact car.
pub struct SteeringParams in "vehicle.steering" |s| {
    /// Mechanical (caster) trail: how far behind the steer axis's ground point the tyre's
    /// contact centre lies, m (compact MacPherson fronts: 15–30 mm).
    mechanical_trail_m: f64 = 0.02, in_range(-0.05, 0.15);
    /// Inertia of the whole steering system referred to the steering wheel, kg·m²: the wheel
    /// itself (≈ 0.03), the column, the rack and the road wheels about their steer axes
    /// through the ratio squared, and the assist motor.
    inertia_kg_m2: f64 = 0.05, above(0.0, 10.0);
    /// Viscous damping of rack and column referred to the steering wheel, N·m·s/rad.
    damping_nms_rad: f64 = 0.5, in_range(0.0, 100.0);
    /// Dry friction of rack and column at the steering wheel, N·m.
    friction_nm: f64 = 0.3, in_range(0.0, 20.0);
    /// The steering rate over which the dry friction builds up (`F·tanh(θ̇/ω_F)`), rad/s.
    friction_rate_rad_s: f64 = 0.02, above(0.0, 10.0);
    /// Power-assist gain at standstill: the assist adds this many times the driver's torque
    /// (4: the driver carries a fifth of the load when parking).
    assist_gain_parking: f64 = 4.0, in_range(0.0, 50.0);
    /// Power-assist gain from `assist_fade_speed_m_s` up (1: the driver carries half).
    assist_gain_high_speed: f64 = 1.0, in_range(0.0, 50.0);
    /// Speed at which the assist gain has fallen linearly from its parking to its high-speed
    /// value, m/s.
    assist_fade_speed_m_s: f64 = 30.0, in_range(0.0, 100.0);
}
}

impl TwoTrackParams {
    /// Check every value; with `mass_balance` = Some((`mass_kg`, `sprung_mass_kg`)) of
    /// `[vehicle]` (when the two-track model runs) also that the masses add up.
    pub fn validate(&self, mass_balance: Option<(f64, f64)>) -> Result<(), ConfigError> {
        self.check_keys()?;
        let key = |name: &str| format!("{}.{name}", Self::SECTION);
        let wheels_kg = 2.0 * (self.unsprung_mass_front_kg + self.unsprung_mass_rear_kg);
        if let Some((mass_kg, sprung_mass_kg)) = mass_balance {
            let unsprung_kg = mass_kg - sprung_mass_kg;
            if (wheels_kg - unsprung_kg).abs() > 1.0 {
                return Err(ConfigError::invalid(
                    key("unsprung_mass_front_kg"),
                    self.unsprung_mass_front_kg,
                    format!(
                    "2·(front + rear unsprung mass) = {wheels_kg} kg to equal vehicle.mass_kg − \
                     vehicle.sprung_mass_kg = {unsprung_kg} kg within 1 kg"
                ),
                ));
            }
        }
        Ok(())
    }
}

impl VehicleParams {
    /// Wheelbase l_f + l_r, m.
    pub fn wheelbase_m(&self) -> f64 {
        self.cg_to_front_axle_m + self.cg_to_rear_axle_m
    }

    /// The front steer limit in radians.
    pub fn front_steer_limit_rad(&self) -> f64 {
        self.front_steer_limit_deg.to_radians()
    }

    /// The gravity moment of the sprung mass leaning over its roll axis, N·m/rad: the
    /// body is statically stable only if the roll stiffness beats it.
    pub fn roll_gravity_nm_rad(&self) -> f64 {
        self.sprung_mass_kg * GRAVITY_M_S2 * (self.cg_height_m - self.roll_centre_height_m)
    }

    /// The same over the pitch axis, N·m/rad (the pitch stiffness must beat it).
    pub fn pitch_gravity_nm_rad(&self) -> f64 {
        self.sprung_mass_kg * GRAVITY_M_S2 * (self.cg_height_m - self.pitch_centre_height_m)
    }

    /// Check every value and the consistency between them.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        check::all_finite("vehicle.head_position_m", &self.head_position_m)?;
        for (index, &coordinate_m) in self.head_position_m.iter().enumerate() {
            check::in_range(
                &format!("vehicle.head_position_m[{index}]"),
                coordinate_m,
                -3.0,
                3.0,
            )?;
        }
        // The unused model's masses need not add up (a single-track car may set mass_kg
        // alone).
        let mass_balance = (self.model == VehicleModelKind::TwoTrack)
            .then_some((self.mass_kg, self.sprung_mass_kg));
        self.two_track.validate(mass_balance)?;
        self.steering.check_keys()?;
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct VehicleSection {
        vehicle: VehicleParams,
    }

    fn section_toml() -> String {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/default.toml");
        std::fs::read_to_string(path).expect("config/default.toml is readable")
    }

    #[test]
    fn section_file_equals_the_defaults() {
        let parsed: VehicleSection = toml::from_str(&section_toml()).expect("valid TOML");
        assert_eq!(parsed.vehicle, VehicleParams::default());
        VehicleParams::default()
            .validate()
            .expect("defaults are valid");
    }

    #[test]
    fn section_file_sets_every_key() {
        // Every field of the struct must appear in the section file: an empty table
        // parses to the defaults as well, so equality alone would not show a missing key.
        // `VehicleParams` has 45 fields, `TwoTrackParams` 13, `SteeringParams` 8.
        let table: toml::Table = toml::from_str(&section_toml()).expect("valid TOML");
        let vehicle = table["vehicle"].as_table().expect("[vehicle] table");
        assert_eq!(vehicle.len(), 45, "{vehicle:?}");
        let two_track = vehicle["two_track"]
            .as_table()
            .expect("[vehicle.two_track] table");
        assert_eq!(two_track.len(), 13, "{two_track:?}");
        let steering = vehicle["steering"]
            .as_table()
            .expect("[vehicle.steering] table");
        assert_eq!(steering.len(), 8, "{steering:?}");
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        type Spoil = fn(&mut VehicleParams);
        let cases: [(&str, Spoil); 8] = [
            ("vehicle.two_track.unsprung_mass_rear_kg", |p| {
                p.two_track.unsprung_mass_rear_kg = 0.0
            }),
            ("vehicle.two_track.unsprung_mass_front_kg", |p| {
                p.mass_kg = 1400.0
            }),
            ("vehicle.mass_kg", |p| p.mass_kg = f64::NAN),
            ("vehicle.sprung_mass_kg", |p| p.sprung_mass_kg = 2000.0),
            ("vehicle.roll_centre_height_m", |p| {
                p.roll_centre_height_m = 0.6
            }),
            ("vehicle.roll_stiffness_nm_rad", |p| {
                p.roll_stiffness_nm_rad = 4000.0
            }),
            ("vehicle.integration_substeps", |p| {
                p.integration_substeps = 0
            }),
            ("vehicle.head_position_m[2]", |p| p.head_position_m[2] = 9.0),
        ];
        for (key, spoil) in cases {
            let mut params = VehicleParams::default();
            spoil(&mut params);
            let text = params.validate().unwrap_err().to_string();
            assert!(text.contains(key), "{key}: {text}");
        }
    }

    #[test]
    fn unknown_key_is_rejected() {
        let err = toml::from_str::<VehicleSection>("[vehicle]\nmass_kgs = 1.0\n").unwrap_err();
        assert!(err.to_string().contains("mass_kgs"), "{err}");
        let err =
            toml::from_str::<VehicleSection>("[vehicle]\nmodel = \"unicycle\"\n").unwrap_err();
        assert!(err.to_string().contains("unicycle"), "{err}");
        let parsed: VehicleSection =
            toml::from_str("[vehicle]\nmodel = \"single-track\"\n").expect("valid");
        assert_eq!(parsed.vehicle.model, VehicleModelKind::SingleTrack);
        // The single track does not care whether the two-track masses add up.
        let single = VehicleParams {
            model: VehicleModelKind::SingleTrack,
            mass_kg: 1564.0,
            ..VehicleParams::default()
        };
        single.validate().expect("valid single-track parameters");
    }
}
