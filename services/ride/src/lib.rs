//! # Road and ride comfort
//!
//! The road under the vehicle and the models that say what its unevenness does to the
//! body, the seat and the driver's head (docs/models.md §3, §4.1, §4.2, §4.5).
//!
//! [`surface::RoadSurface`] is the one interface between a road and a vehicle model: the
//! height of the left or right track at a travelled distance. The vehicle samples it at
//! each wheel's own distance, so the rear axle sees the front profile delayed by the
//! wheelbase by construction.
//!
//! - [`road`]: ISO 8608 random profiles (classes A–H), the sinusoidal obstacle of eq. 3.20,
//!   recorded profiles from CSV; [`road_from_config`] builds the road of `[road]`.
//! - [`quarter_car`]: the quarter car of eq. 3.27–3.28.
//! - [`comfort7`]: the seven-DOF body of eq. 3.57–3.60, with the driver's seat point.
//! - [`human`]: the seated human of ISO 5982 (eq. 3.53–3.56), driven by the seat.
//! - [`inverse4post`]: the inverse comfort model of the four-post rig (eq. 3.66–3.70): the
//!   post heights under the wheels for a wanted body motion.
//! - [`rig4post`]: the four-post rig as a plant: four hydraulic posts and the car on them.
//! - [`vibration`]: the vibration level in pal and vibrar (eq. 3.17–3.19), DIN 4150.
//! - [`spectrum`]: Welch PSD estimates.
//!
//! The ride chain of `road-report`: road → seven-DOF body → seat point (the seat base) →
//! seated human → head. Every model here is a plain struct stepped by its caller: no I/O,
//! no clock, no allocation in a step.

pub mod comfort7;
pub mod human;
pub mod hydraulic;
pub mod inverse4post;
pub mod quarter_car;
pub mod rig4post;
pub mod road;
pub mod spectrum;
pub mod surface;
pub mod vibration;

#[cfg(test)]
mod test_support;

use efds_config::{ObstacleTracks, RoadClassName, RoadParams};

use road::{
    IsoProfileSpec, IsoRoad, Road, RoadClass, RoadError, RoadProfile, SinusoidalObstacle,
    TabulatedRoad,
};
use surface::RoadSurface;

/// Gravity, m/s² (docs/models.md §0): the one constant of shared-types.
pub use shared_types::GRAVITY_M_S2;

/// The ISO 8608 class of a config class name (`None` for "none").
pub fn road_class_of(name: RoadClassName) -> Option<RoadClass> {
    match name {
        RoadClassName::None => None,
        RoadClassName::A => Some(RoadClass::A),
        RoadClassName::B => Some(RoadClass::B),
        RoadClassName::C => Some(RoadClass::C),
        RoadClassName::D => Some(RoadClass::D),
        RoadClassName::E => Some(RoadClass::E),
        RoadClassName::F => Some(RoadClass::F),
        RoadClassName::G => Some(RoadClass::G),
        RoadClassName::H => Some(RoadClass::H),
    }
}

/// The road `[road]` describes (profile at the default [`IsoProfileSpec`]; reads the CSV
/// file if one is named). Build it before the loop: a random profile takes ≈ 0.13 s.
pub fn road_of_params(params: &RoadParams) -> Result<Road, RoadError> {
    let profile = if !params.profile_csv.is_empty() {
        RoadProfile::Tabulated(TabulatedRoad::from_csv_path(std::path::Path::new(
            &params.profile_csv,
        ))?)
    } else if let Some(class) = road_class_of(params.class) {
        RoadProfile::Iso(IsoRoad::new(
            class,
            params.seed,
            params.track_correlation,
            params.fade_in_m,
            IsoProfileSpec::default(),
        )?)
    } else {
        RoadProfile::Flat
    };
    let obstacle = if params.obstacle.enabled {
        let mut obstacle = SinusoidalObstacle::new(
            params.obstacle.height_m,
            params.obstacle.length_m,
            params.obstacle.start_distance_m,
        )?;
        obstacle.on_left = params.obstacle.tracks != ObstacleTracks::Right;
        obstacle.on_right = params.obstacle.tracks != ObstacleTracks::Left;
        Some(obstacle)
    } else {
        None
    };
    Ok(Road { profile, obstacle })
}

/// [`road_of_params`], boxed as the interface the vehicle models take.
pub fn road_from_config(params: &RoadParams) -> Result<Box<dyn RoadSurface>, RoadError> {
    Ok(Box::new(road_of_params(params)?))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use surface::RoadTrack;

    #[test]
    fn the_default_config_road_is_class_b_from_seed_1_and_faded_in() {
        let params = RoadParams::default();
        let road = road_of_params(&params).unwrap();
        let RoadProfile::Iso(iso) = &road.profile else {
            panic!("not an ISO road: {:?}", road.profile);
        };
        assert_eq!(iso.class(), RoadClass::B);
        assert!(road.obstacle.is_none());
        assert_eq!(road.height_m(RoadTrack::Left, 0.0), 0.0);
        let boxed = road_from_config(&params).unwrap();
        for x in [25.0, 100.0, 4321.0] {
            assert_eq!(
                boxed.height_m(RoadTrack::Right, x),
                road.height_m(RoadTrack::Right, x)
            );
        }
    }

    #[test]
    fn a_config_obstacle_on_one_track_and_a_flat_profile() {
        let mut params = RoadParams {
            class: RoadClassName::None,
            ..RoadParams::default()
        };
        params.obstacle.enabled = true;
        params.obstacle.tracks = ObstacleTracks::Right;
        let road = road_of_params(&params).unwrap();
        let top = params.obstacle.start_distance_m + params.obstacle.length_m / 2.0;
        assert_eq!(road.height_m(RoadTrack::Left, top), 0.0);
        assert!((road.height_m(RoadTrack::Right, top) - params.obstacle.height_m).abs() < 1e-12);
        params.profile_csv = "/nonexistent/profile.csv".into();
        let err = road_of_params(&params).unwrap_err().to_string();
        assert!(err.contains("/nonexistent/profile.csv"), "{err}");
    }
}
