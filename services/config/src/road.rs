//! `[road]`: the road under the vehicle (docs/models.md §3): an ISO 8608 random profile of a
//! class A–H (or none: flat), a sinusoidal obstacle of eq. 3.20, or a recorded profile
//! played back from a CSV file.
//!
//! The default is class B ("good" road, Gd(n0) = 64e-6 m³): on a compact car at 50 km/h
//! it gives a seat vibration of about 0.3 m/s² rms (road-report), a gentle cue that exercises the
//! road path of every default run without shaking the platform against its limits.
//! The profile is built by `efds_ride::road` (services/ride); this section only says which.

use serde::Deserialize;

use crate::section::config_section;
use crate::ConfigError;

/// The ISO 8608 class of the random profile, or none (a flat road).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum RoadClassName {
    /// No random profile: flat (an obstacle or a CSV profile may still be set).
    #[serde(rename = "none")]
    None,
    /// Gd(n0) = 16e-6 m³ (very good).
    A,
    /// Gd(n0) = 64e-6 m³ (good).
    B,
    /// Gd(n0) = 256e-6 m³ (average).
    C,
    /// Gd(n0) = 1024e-6 m³ (poor).
    D,
    /// Gd(n0) = 4096e-6 m³ (very poor).
    E,
    /// Gd(n0) = 16384e-6 m³.
    F,
    /// Gd(n0) = 65536e-6 m³.
    G,
    /// Gd(n0) = 262144e-6 m³.
    H,
}

/// Which wheel track an obstacle lies across.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObstacleTracks {
    /// Across the whole road: both tracks.
    Both,
    /// Under the left wheels only (rolls the body).
    Left,
    /// Under the right wheels only.
    Right,
}

config_section! {
/// `[road.obstacle]`: one sinusoidal bump, eq. 3.20 in space:
/// `h = (h0/2)(1 − cos(2π(x − x0)/l_r))` for x0 ≤ x ≤ x0 + l_r, 0 elsewhere.
pub struct ObstacleParams in "road.obstacle" |s| {
    /// Whether the obstacle is there at all.
    enabled: bool = false;
    /// Peak height h0, m (negative: a pothole).
    height_m: f64 = 0.05, in_range(-0.5, 0.5);
    /// Length l_r along the road, m.
    length_m: f64 = 1.0, above(0.0, 1000.0);
    /// Distance x0 from the start at which it begins, m.
    start_distance_m: f64 = 50.0, in_range(0.0, 1.0e7);
    /// The tracks it lies across.
    tracks: ObstacleTracks = ObstacleTracks::Both;
}
}

config_section! {
/// `[road]`.
pub struct RoadParams in "road" |s| {
    /// The ISO 8608 class of the random profile, "none" or "A" … "H".
    class: RoadClassName = RoadClassName::B;
    /// Seed of the random profile: the same seed gives the same road, bit for bit.
    seed: u64 = 1;
    /// Correlation coefficient of the right track with the left, 0 (independent, as
    /// docs/models.md §3) to 1 (identical: no road-induced roll). The same at every
    /// wavelength: a simplification of real roads, whose coherence falls with frequency.
    track_correlation: f64 = 0.0, in_range(0.0, 1.0);
    /// The random profile rises from 0 to its full height over this distance from the
    /// start (a smooth ramp), so that the vehicle starts at rest on level ground, m.
    fade_in_m: f64 = 20.0, in_range(0.0, 10_000.0);
    /// A recorded profile to play back in place of the random one: a CSV with the columns
    /// `x_m, z_left_m, z_right_m` (a leading `t_s` column, as road-report writes, is
    /// allowed) at uniform spacing; "" for none. Needs `class = "none"`.
    profile_csv: String = String::new();
    /// The obstacle.
    obstacle: ObstacleParams = ObstacleParams::default();
}
}

impl RoadParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        if !self.profile_csv.is_empty() && self.class != RoadClassName::None {
            return Err(ConfigError::invalid(
                "road.class",
                format!("{:?}", self.class),
                "\"none\" when road.profile_csv names a file (one source of profile at a time)",
            ));
        }
        self.obstacle.check_keys()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn key_of(err: ConfigError) -> String {
        err.key()
            .map(str::to_string)
            .unwrap_or_else(|| panic!("not an invalid value: {err}"))
    }

    #[test]
    fn defaults_are_valid() {
        RoadParams::default().validate().unwrap();
    }

    #[test]
    fn out_of_range_values_are_named() {
        let correlation = RoadParams {
            track_correlation: 1.5,
            ..RoadParams::default()
        };
        let fade = RoadParams {
            fade_in_m: f64::NAN,
            ..RoadParams::default()
        };
        let both = RoadParams {
            profile_csv: "road.csv".into(),
            ..RoadParams::default()
        };
        let mut height = RoadParams::default();
        height.obstacle.height_m = 2.0;
        let mut length = RoadParams::default();
        length.obstacle.length_m = 0.0;
        let mut start = RoadParams::default();
        start.obstacle.start_distance_m = -1.0;
        let cases = [
            (correlation, "road.track_correlation"),
            (fade, "road.fade_in_m"),
            (both, "road.class"),
            (height, "road.obstacle.height_m"),
            (length, "road.obstacle.length_m"),
            (start, "road.obstacle.start_distance_m"),
        ];
        for (params, key) in cases {
            assert_eq!(key_of(params.validate().unwrap_err()), key);
        }
    }

    #[test]
    fn classes_and_tracks_parse_by_name_and_bad_names_are_refused() {
        #[derive(Deserialize)]
        struct Wrap {
            road: RoadParams,
        }
        let parsed: Wrap = toml::from_str(
            "[road]\nclass = \"none\"\n[road.obstacle]\nenabled = true\ntracks = \"left\"\n",
        )
        .unwrap();
        assert_eq!(parsed.road.class, RoadClassName::None);
        assert!(parsed.road.obstacle.enabled);
        assert_eq!(parsed.road.obstacle.tracks, ObstacleTracks::Left);
        let parsed: Wrap = toml::from_str("[road]\nclass = \"H\"\n").unwrap();
        assert_eq!(parsed.road.class, RoadClassName::H);
        let err = toml::from_str::<Wrap>("[road]\nclass = \"Z\"\n")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains('Z') && err.contains("none"), "{err}");
        assert!(toml::from_str::<Wrap>("[road.obstacle]\nheigth_m = 0.1\n").is_err());
    }

    #[test]
    fn section_file_parses_to_the_defaults() {
        #[derive(Deserialize)]
        struct Wrap {
            road: RoadParams,
        }
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/default.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let parsed: Wrap = toml::from_str(&text).unwrap();
        assert_eq!(parsed.road, RoadParams::default());
    }
}
