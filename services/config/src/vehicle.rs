//! `[vehicle]`: the nonlinear single-track vehicle model (MODELS.md §4.4, §4.2).
//!
//! The default car is a Golf IV class compact: MODELS.md §4.2 gives the mass (1300 kg) and
//! the axle distances (l_v 1.11 m, l_h 1.23 m); everything else is a documented choice for
//! such a car (1.6 l petrol, 75 kW, 150 N·m, front-wheel drive, 195/65 R15 tyres).
//! Frames are ISO 8855 (x forward, y left, z up); positions of the driver's head are
//! relative to the centre of gravity in the body frame.

use serde::Deserialize;

use crate::{check, ConfigError};

/// Gravity used by the consistency checks, m/s² (MODELS.md §0).
const GRAVITY_M_S2: f64 = 9.81;

/// `[vehicle]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Total vehicle mass, kg (MODELS.md §4.2 m_v).
    pub mass_kg: f64,
    /// Sprung (body) mass that rolls and pitches, kg; the rest is the unsprung mass of
    /// wheels, brakes and axles (≈ 4 × 35 kg).
    pub sprung_mass_kg: f64,
    /// Yaw inertia of the whole vehicle about the vertical axis through the CG, kg·m².
    /// 1850 ≈ 0.97·m·l_f·l_r, within the usual 0.9–1.1 band of compact cars.
    pub yaw_inertia_kg_m2: f64,
    /// Roll inertia of the sprung mass about the roll axis, kg·m².
    pub roll_inertia_kg_m2: f64,
    /// Pitch inertia of the sprung mass about the pitch axis, kg·m².
    pub pitch_inertia_kg_m2: f64,
    /// Distance from the CG to the front axle, m (MODELS.md §4.2 l_v).
    pub cg_to_front_axle_m: f64,
    /// Distance from the CG to the rear axle, m (MODELS.md §4.2 l_h).
    pub cg_to_rear_axle_m: f64,
    /// Height of the CG above the road, m; sets the longitudinal load transfer.
    pub cg_height_m: f64,
    /// Height of the roll axis under the CG above the road, m (at most `cg_height_m`).
    pub roll_centre_height_m: f64,
    /// Height of the pitch centre above the road, m (at most `cg_height_m`); it lumps the
    /// anti-dive/anti-squat geometry: the higher, the less the body pitches.
    pub pitch_centre_height_m: f64,
    /// Roll stiffness of the suspension (springs and anti-roll bars), N·m/rad: 45 kN·m/rad
    /// from 20 kN/m wheel rates on a 1.5 m track plus 25 kN·m/rad of anti-roll bars.
    pub roll_stiffness_nm_rad: f64,
    /// Roll damping, N·m·s/rad (damping ratio ≈ 0.4 with the defaults).
    pub roll_damping_nms_rad: f64,
    /// Pitch stiffness of the suspension, N·m/rad: 2·20 kN/m·(l_f² + l_r²).
    pub pitch_stiffness_nm_rad: f64,
    /// Pitch damping, N·m·s/rad (damping ratio ≈ 0.4 with the defaults).
    pub pitch_damping_nms_rad: f64,
    /// Rolling radius of the tyres, m (195/65 R15).
    pub wheel_radius_m: f64,
    /// Spin inertia of the front axle (two wheels, discs, drive shafts), kg·m². The engine
    /// is not coupled in: its reflected inertia is not modelled.
    pub front_axle_spin_inertia_kg_m2: f64,
    /// Spin inertia of the rear axle (two wheels, discs), kg·m².
    pub rear_axle_spin_inertia_kg_m2: f64,
    /// Magic Formula stiffness factor B of the front axle on slip angle, 1/rad. Below the
    /// tyre's 10 on purpose: the single track has neither lateral load transfer nor tyre
    /// load sensitivity, where a real front-drive car's understeer comes from, so a softer
    /// front axle lumps it in (understeer gradient ≈ 1.3e-3 rad/(m/s²)).
    pub tyre_lateral_b_front: f64,
    /// Magic Formula stiffness factor B of the rear axle on slip angle, 1/rad.
    pub tyre_lateral_b_rear: f64,
    /// Magic Formula stiffness factor B on slip ratio (both axles).
    pub tyre_longitudinal_b: f64,
    /// Magic Formula shape factor C.
    pub tyre_c: f64,
    /// Magic Formula peak factor D (friction-normalised).
    pub tyre_d: f64,
    /// Magic Formula curvature factor E.
    pub tyre_e: f64,
    /// Road friction coefficient μ (1 = dry asphalt).
    pub road_friction_coefficient: f64,
    /// Maximum engine torque, N·m (below the power limit).
    pub engine_max_torque_nm: f64,
    /// Maximum engine power, W.
    pub engine_max_power_w: f64,
    /// Overall ratio engine to wheels of the one gear modelled (≈ the Golf's 2nd gear times
    /// final drive). Above the speed where the torque limit meets the power limit the model
    /// assumes ideal gear changes that hold the engine at its power limit: no shifts, no
    /// rev limiter.
    pub drivetrain_ratio: f64,
    /// Drivetrain efficiency engine to wheels, 0–1.
    pub drivetrain_efficiency: f64,
    /// Total brake torque of all four wheels at `brake_ratio` 1, N·m. 3750 N·m demand
    /// 0.95 g on 1300 kg with 0.31 m wheels: close to 1 g, yet below the tyre peak on both
    /// axles with the default front share, so that no wheel locks on a dry road.
    pub brake_max_torque_nm: f64,
    /// Share of the brake torque on the front axle, 0–1 (the ideal share at 0.95 g is
    /// (l_r + 0.95·h)/L ≈ 0.75).
    pub brake_front_share: f64,
    /// Drag coefficient times frontal area c_w·A, m².
    pub drag_area_m2: f64,
    /// Air density, kg/m³.
    pub air_density_kg_m3: f64,
    /// Rolling resistance coefficient f_r (force / normal load).
    pub rolling_resistance_coefficient: f64,
    /// Steering ratio: steering-wheel angle / front road-wheel angle.
    pub steering_ratio: f64,
    /// Largest front road-wheel angle (the rack's end stop), degrees.
    pub front_steer_limit_deg: f64,
    /// Time constant of the first-order low-pass on the held 20 ms driver input, s
    /// (0 = no smoothing).
    pub input_time_constant_s: f64,
    /// Speed floor of the slip denominators, m/s: below it slip ratio and slip angle are
    /// taken relative to this speed, which turns the tyre into a stiff damper at standstill
    /// instead of a singularity.
    pub slip_speed_floor_m_s: f64,
    /// Integration sub-steps per tick.
    pub integration_substeps: u32,
    /// Forward speed at start and after a reset, m/s (wheels rolling freely).
    pub initial_speed_m_s: f64,
    /// Position of the driver's head relative to the CG in the body frame (x fwd, y left,
    /// z up), m: behind the CG, left seat, 0.6 m above the CG.
    pub head_position_m: [f64; 3],
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            mass_kg: 1300.0,
            sprung_mass_kg: 1160.0,
            yaw_inertia_kg_m2: 1850.0,
            roll_inertia_kg_m2: 450.0,
            pitch_inertia_kg_m2: 1700.0,
            cg_to_front_axle_m: 1.11,
            cg_to_rear_axle_m: 1.23,
            cg_height_m: 0.55,
            roll_centre_height_m: 0.1,
            pitch_centre_height_m: 0.2,
            roll_stiffness_nm_rad: 70000.0,
            roll_damping_nms_rad: 4300.0,
            pitch_stiffness_nm_rad: 110000.0,
            pitch_damping_nms_rad: 11000.0,
            wheel_radius_m: 0.31,
            front_axle_spin_inertia_kg_m2: 2.0,
            rear_axle_spin_inertia_kg_m2: 1.8,
            tyre_lateral_b_front: 8.0,
            tyre_lateral_b_rear: 10.0,
            tyre_longitudinal_b: 10.0,
            tyre_c: 1.9,
            tyre_d: 1.0,
            tyre_e: 0.97,
            road_friction_coefficient: 1.0,
            engine_max_torque_nm: 150.0,
            engine_max_power_w: 75000.0,
            drivetrain_ratio: 9.0,
            drivetrain_efficiency: 0.9,
            brake_max_torque_nm: 3750.0,
            brake_front_share: 0.75,
            drag_area_m2: 0.65,
            air_density_kg_m3: 1.2,
            rolling_resistance_coefficient: 0.012,
            steering_ratio: 16.0,
            front_steer_limit_deg: 35.0,
            input_time_constant_s: 0.03,
            slip_speed_floor_m_s: 0.5,
            integration_substeps: 2,
            initial_speed_m_s: 0.0,
            head_position_m: [-0.2, 0.37, 0.6],
        }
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

    /// Check every value and the consistency between them.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::in_range("vehicle.mass_kg", self.mass_kg, 100.0, 10_000.0)?;
        check::above(
            "vehicle.sprung_mass_kg",
            self.sprung_mass_kg,
            0.0,
            self.mass_kg,
        )?;
        check::in_range(
            "vehicle.yaw_inertia_kg_m2",
            self.yaw_inertia_kg_m2,
            10.0,
            1.0e5,
        )?;
        check::in_range(
            "vehicle.roll_inertia_kg_m2",
            self.roll_inertia_kg_m2,
            1.0,
            1.0e5,
        )?;
        check::in_range(
            "vehicle.pitch_inertia_kg_m2",
            self.pitch_inertia_kg_m2,
            1.0,
            1.0e5,
        )?;
        check::in_range(
            "vehicle.cg_to_front_axle_m",
            self.cg_to_front_axle_m,
            0.1,
            5.0,
        )?;
        check::in_range(
            "vehicle.cg_to_rear_axle_m",
            self.cg_to_rear_axle_m,
            0.1,
            5.0,
        )?;
        check::in_range("vehicle.cg_height_m", self.cg_height_m, 0.0, 2.0)?;
        check::in_range(
            "vehicle.roll_centre_height_m",
            self.roll_centre_height_m,
            0.0,
            self.cg_height_m,
        )?;
        check::in_range(
            "vehicle.pitch_centre_height_m",
            self.pitch_centre_height_m,
            0.0,
            self.cg_height_m,
        )?;
        // The body is statically stable only if the spring beats the gravity moment of the
        // sprung mass leaning over its roll (pitch) axis.
        let roll_gravity_nm_rad =
            self.sprung_mass_kg * GRAVITY_M_S2 * (self.cg_height_m - self.roll_centre_height_m);
        check::above(
            "vehicle.roll_stiffness_nm_rad",
            self.roll_stiffness_nm_rad,
            roll_gravity_nm_rad,
            1.0e7,
        )?;
        check::in_range(
            "vehicle.roll_damping_nms_rad",
            self.roll_damping_nms_rad,
            0.0,
            1.0e6,
        )?;
        let pitch_gravity_nm_rad =
            self.sprung_mass_kg * GRAVITY_M_S2 * (self.cg_height_m - self.pitch_centre_height_m);
        check::above(
            "vehicle.pitch_stiffness_nm_rad",
            self.pitch_stiffness_nm_rad,
            pitch_gravity_nm_rad,
            1.0e7,
        )?;
        check::in_range(
            "vehicle.pitch_damping_nms_rad",
            self.pitch_damping_nms_rad,
            0.0,
            1.0e6,
        )?;
        check::in_range("vehicle.wheel_radius_m", self.wheel_radius_m, 0.1, 1.5)?;
        check::in_range(
            "vehicle.front_axle_spin_inertia_kg_m2",
            self.front_axle_spin_inertia_kg_m2,
            0.01,
            100.0,
        )?;
        check::in_range(
            "vehicle.rear_axle_spin_inertia_kg_m2",
            self.rear_axle_spin_inertia_kg_m2,
            0.01,
            100.0,
        )?;
        check::in_range(
            "vehicle.tyre_lateral_b_front",
            self.tyre_lateral_b_front,
            0.1,
            100.0,
        )?;
        check::in_range(
            "vehicle.tyre_lateral_b_rear",
            self.tyre_lateral_b_rear,
            0.1,
            100.0,
        )?;
        check::in_range(
            "vehicle.tyre_longitudinal_b",
            self.tyre_longitudinal_b,
            0.1,
            100.0,
        )?;
        // C < 2 keeps C·atan(·) < π: the force never changes sign at large slip.
        check::in_range("vehicle.tyre_c", self.tyre_c, 0.5, 1.99)?;
        check::in_range("vehicle.tyre_d", self.tyre_d, 0.1, 2.0)?;
        // E ≤ 1 keeps the Magic Formula argument increasing with slip.
        check::in_range("vehicle.tyre_e", self.tyre_e, -5.0, 1.0)?;
        check::in_range(
            "vehicle.road_friction_coefficient",
            self.road_friction_coefficient,
            0.05,
            1.5,
        )?;
        check::in_range(
            "vehicle.engine_max_torque_nm",
            self.engine_max_torque_nm,
            0.0,
            5000.0,
        )?;
        check::in_range(
            "vehicle.engine_max_power_w",
            self.engine_max_power_w,
            0.0,
            1.0e6,
        )?;
        check::in_range("vehicle.drivetrain_ratio", self.drivetrain_ratio, 0.5, 50.0)?;
        check::above(
            "vehicle.drivetrain_efficiency",
            self.drivetrain_efficiency,
            0.0,
            1.0,
        )?;
        check::in_range(
            "vehicle.brake_max_torque_nm",
            self.brake_max_torque_nm,
            0.0,
            50_000.0,
        )?;
        check::in_range(
            "vehicle.brake_front_share",
            self.brake_front_share,
            0.0,
            1.0,
        )?;
        check::in_range("vehicle.drag_area_m2", self.drag_area_m2, 0.0, 10.0)?;
        check::in_range(
            "vehicle.air_density_kg_m3",
            self.air_density_kg_m3,
            0.0,
            2.0,
        )?;
        check::in_range(
            "vehicle.rolling_resistance_coefficient",
            self.rolling_resistance_coefficient,
            0.0,
            0.1,
        )?;
        check::in_range("vehicle.steering_ratio", self.steering_ratio, 1.0, 50.0)?;
        check::above(
            "vehicle.front_steer_limit_deg",
            self.front_steer_limit_deg,
            0.0,
            60.0,
        )?;
        check::in_range(
            "vehicle.input_time_constant_s",
            self.input_time_constant_s,
            0.0,
            1.0,
        )?;
        check::in_range(
            "vehicle.slip_speed_floor_m_s",
            self.slip_speed_floor_m_s,
            0.05,
            5.0,
        )?;
        check::int_in_range(
            "vehicle.integration_substeps",
            i64::from(self.integration_substeps),
            1,
            100,
        )?;
        check::in_range(
            "vehicle.initial_speed_m_s",
            self.initial_speed_m_s,
            0.0,
            100.0,
        )?;
        check::all_finite("vehicle.head_position_m", &self.head_position_m)?;
        for (index, &coordinate_m) in self.head_position_m.iter().enumerate() {
            check::in_range(
                &format!("vehicle.head_position_m[{index}]"),
                coordinate_m,
                -3.0,
                3.0,
            )?;
        }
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
        // `VehicleParams` has 40 fields.
        let table: toml::Table = toml::from_str(&section_toml()).expect("valid TOML");
        let vehicle = table["vehicle"].as_table().expect("[vehicle] table");
        assert_eq!(vehicle.len(), 40, "{vehicle:?}");
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        type Spoil = fn(&mut VehicleParams);
        let cases: [(&str, Spoil); 6] = [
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
    }
}
