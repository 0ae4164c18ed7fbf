//! The map frame on the Earth: where its origin (the outer corner of cell (0, 0)) is, and the
//! conversions between map metres (x east, y north) and WGS84 latitude, longitude and ellipsoid
//! height.
//!
//! Through the local tangent plane (east-north-up) at the origin, by `map_3d` (geodetic -> ECEF
//! -> ENU and back, exact on the WGS84 ellipsoid), rather than UTM: the map's axes are then
//! exactly east and north (a UTM grid is turned against true north by the meridian convergence,
//! up to a few degrees off its central meridian), no zone has to be chosen, and a grid that
//! straddles a zone boundary needs nothing special. Over a 2.5 km grid the plane departs from the
//! ellipsoid by about half a metre at the far corner, in height only.

use crate::params::{InvalidParam, in_range};
use serde::{Deserialize, Serialize};

/// The geographic position of the map origin.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct MapOrigin {
    /// Latitude [deg, WGS84], north positive.
    pub latitude_deg: f64,
    /// Longitude [deg, WGS84], east positive.
    pub longitude_deg: f64,
    /// Height above the WGS84 ellipsoid of the water surface at the origin \[m\].
    pub altitude_m: f64,
}

impl Default for MapOrigin {
    /// A sample site: open water in the Gulf of Cadiz off Huelva's oil terminal (Spain). Set the
    /// real origin of the mission area on a vessel.
    fn default() -> Self {
        MapOrigin {
            latitude_deg: 37.05,
            longitude_deg: -6.95,
            altitude_m: 0.0,
        }
    }
}

impl MapOrigin {
    /// Checks that it is a place on the Earth; `key` is the parameter's dotted prefix
    /// (`map_origin`).
    pub fn validate(&self, key: &str) -> Result<(), InvalidParam> {
        in_range(
            &format!("{key}.latitude_deg"),
            self.latitude_deg,
            -90.0,
            90.0,
        )?;
        in_range(
            &format!("{key}.longitude_deg"),
            self.longitude_deg,
            -180.0,
            180.0,
        )?;
        in_range(&format!("{key}.altitude_m"), self.altitude_m, -1.0e4, 1.0e5)
    }

    /// The latitude and longitude \[deg\] and height \[m\] of map point (x, y) on the water surface
    /// (the tangent plane at the origin).
    pub fn to_geodetic(&self, x_m: f64, y_m: f64) -> (f64, f64, f64) {
        let (lat, lon, alt) = map_3d::enu2geodetic(
            x_m,
            y_m,
            0.0,
            self.latitude_deg.to_radians(),
            self.longitude_deg.to_radians(),
            self.altitude_m,
            map_3d::Ellipsoid::WGS84,
        );
        (lat.to_degrees(), lon.to_degrees(), alt)
    }

    /// The map point (x, y) \[m\] of a latitude and longitude \[deg\] at height `altitude_m`.
    pub fn to_map(&self, latitude_deg: f64, longitude_deg: f64, altitude_m: f64) -> (f64, f64) {
        let (e, n, _u) = map_3d::geodetic2enu(
            latitude_deg.to_radians(),
            longitude_deg.to_radians(),
            altitude_m,
            self.latitude_deg.to_radians(),
            self.longitude_deg.to_radians(),
            self.altitude_m,
            map_3d::Ellipsoid::WGS84,
        );
        (e, n)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn map_points_go_to_the_earth_and_back() {
        let o = MapOrigin::default();
        assert!((o.to_geodetic(0.0, 0.0).0 - o.latitude_deg).abs() < 1e-12);
        for (x, y) in [(0.0, 0.0), (1262.5, 1262.5), (2500.0, 0.0), (0.0, 2500.0)] {
            let (lat, lon, alt) = o.to_geodetic(x, y);
            let (bx, by) = o.to_map(lat, lon, alt);
            assert!(
                (bx - x).abs() < 1e-6 && (by - y).abs() < 1e-6,
                "{x} {y}: {bx} {by}"
            );
        }
        // North is north and east is east: 2.5 km north is about 0.0225 deg of latitude.
        let (lat, lon, _) = o.to_geodetic(0.0, 2500.0);
        assert!((lat - o.latitude_deg - 0.02252).abs() < 1e-4, "{lat}");
        assert!((lon - o.longitude_deg).abs() < 1e-9);
        let (lat, lon, _) = o.to_geodetic(2500.0, 0.0);
        // The plane drifts from the parallel by about 0.4 m (3e-6 deg) at 2.5 km.
        assert!(
            lon > o.longitude_deg && (lat - o.latitude_deg).abs() < 1e-5,
            "{lat}"
        );
    }

    #[test]
    fn a_place_off_the_earth_is_refused_by_name() {
        let bad = MapOrigin {
            latitude_deg: 91.0,
            ..MapOrigin::default()
        };
        let e = bad.validate("map_origin").unwrap_err();
        assert_eq!(e.key, "map_origin.latitude_deg");
        let bad = MapOrigin {
            longitude_deg: f64::NAN,
            ..MapOrigin::default()
        };
        assert_eq!(
            bad.validate("map_origin").unwrap_err().key,
            "map_origin.longitude_deg"
        );
        assert!(MapOrigin::default().validate("map_origin").is_ok());
    }
}
