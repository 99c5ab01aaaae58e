//! The interface between a road and a vehicle model.

/// One of the two wheel tracks of a road.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RoadTrack {
    /// The track under the left wheels (y > 0 in ISO 8855).
    Left,
    /// The track under the right wheels.
    Right,
}

/// A road's height profile along the travelled distance, per track.
///
/// Implementations are evaluated several times per 1 ms tick in the vehicle's hot loop:
/// they must be cheap (O(1)), allocate nothing and never panic; any distance ≥ 0 is
/// valid (a profile of finite length documents what it does past its end).
pub trait RoadSurface: Send + Sync {
    /// Height of `track` above the reference plane at `distance_m` travelled, m (z up).
    fn height_m(&self, track: RoadTrack, distance_m: f64) -> f64;
}

/// A perfectly flat road: height 0 everywhere.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FlatRoad;

impl RoadSurface for FlatRoad {
    fn height_m(&self, _track: RoadTrack, _distance_m: f64) -> f64 {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flat_road_is_flat_on_both_tracks() {
        for distance_m in [0.0, 1.0, 1.0e6] {
            assert_eq!(FlatRoad.height_m(RoadTrack::Left, distance_m), 0.0);
            assert_eq!(FlatRoad.height_m(RoadTrack::Right, distance_m), 0.0);
        }
    }
}
