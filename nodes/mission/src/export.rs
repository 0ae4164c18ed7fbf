//! A run's result in the formats GIS tools open: the final map as a GeoTIFF (bands mean,
//! epistemic, aleatoric; EPSG:4326) and a GeoJSON of the spill's extent, the track and the
//! readings. Pure: bytes and JSON values from the map, the path and the origin; writing them is
//! the caller's.

use asv_core::geo::MapOrigin;
use asv_core::grid::GridFrame;
use serde_json::{Value, json};
use std::io::Cursor;

/// The concentration above which a cell counts as spill (the paper's IoU threshold).
pub use asv_core::metrics::SPILL_THRESHOLD;

/// Why a GeoTIFF could not be made.
#[derive(Debug, thiserror::Error)]
#[error("cannot encode the GeoTIFF: {0}")]
pub struct TiffError(String);

/// The geographic frame of the raster: longitude and latitude of the north-west corner and the
/// size of a cell in degrees (EPSG:4326 is not the map's plane; over a 2.5 km grid the cells'
/// geographic corners depart from this regular lattice by well under a metre).
fn lattice(frame: &GridFrame, origin: &MapOrigin) -> (f64, f64, f64, f64) {
    let length = frame.size as f64 * frame.resolution;
    let (lat_n, _, _) = origin.to_geodetic(0.0, length);
    let (_, lon_e, _) = origin.to_geodetic(length, 0.0);
    let n = frame.size as f64;
    (
        origin.longitude_deg,
        lat_n,
        (lon_e - origin.longitude_deg) / n,
        (lat_n - origin.latitude_deg) / n,
    )
}

/// A GeoTIFF of `bands` (row-major layers of the map, row 0 south) as float32 samples, north
/// up, georeferenced in EPSG:4326 (ModelPixelScale, ModelTiepoint, GeoKeyDirectory), the band
/// names in GDAL's metadata tag.
pub fn geotiff(
    frame: &GridFrame,
    origin: &MapOrigin,
    bands: &[(&str, &[f32])],
) -> Result<Vec<u8>, TiffError> {
    let err = |e: tiff::TiffError| TiffError(e.to_string());
    let n = frame.size;
    let (lon_w, lat_n, dlon, dlat) = lattice(frame, origin);
    // Pixel-interleaved samples, north row first.
    let mut data = Vec::with_capacity(n * n * bands.len());
    for r in (0..n).rev() {
        for c in 0..n {
            for (_, b) in bands {
                data.push(b.get(r * n + c).copied().unwrap_or(f32::NAN));
            }
        }
    }
    let names: String = bands
        .iter()
        .enumerate()
        .map(|(i, (name, _))| {
            format!("<Item name=\"DESCRIPTION\" sample=\"{i}\" role=\"description\">{name}</Item>")
        })
        .collect();
    let gdal_metadata = format!("<GDALMetadata>{names}</GDALMetadata>");
    let mut out = Cursor::new(Vec::new());
    {
        let mut tiff = tiff::encoder::TiffEncoder::new(&mut out).map_err(err)?;
        let mut image = tiff
            .new_image::<tiff::encoder::colortype::RGB32Float>(n as u32, n as u32)
            .map_err(err)?;
        if bands.len() != 3 {
            return Err(TiffError(format!("3 bands expected, got {}", bands.len())));
        }
        let e = image.encoder();
        // ModelPixelScaleTag, ModelTiepointTag (raster (0, 0) at the north-west corner).
        e.write_tag(tiff::tags::Tag::Unknown(33550), &[dlon, dlat, 0.0][..])
            .map_err(err)?;
        e.write_tag(
            tiff::tags::Tag::Unknown(33922),
            &[0.0, 0.0, 0.0, lon_w, lat_n, 0.0][..],
        )
        .map_err(err)?;
        // GeoKeyDirectoryTag: version 1.1.0, 3 keys: a geographic model, pixels are areas,
        // EPSG:4326.
        let keys: [u16; 16] = [1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326];
        e.write_tag(tiff::tags::Tag::Unknown(34735), &keys[..])
            .map_err(err)?;
        // GDAL_METADATA: the band names.
        e.write_tag(tiff::tags::Tag::Unknown(42112), gdal_metadata.as_str())
            .map_err(err)?;
        image.write_data(&data).map_err(err)?;
    }
    Ok(out.into_inner())
}

/// The outlines of the cells where `mask` (row-major, row 0 south) is set, as polygons of cell
/// corners (column, row) on the lattice: each an exterior ring counter-clockwise, then its holes
/// clockwise, each ring closed (its first corner repeated). Cells that touch only at a corner
/// are separate polygons, so the set is a valid MultiPolygon.
pub fn outlines(mask: &[bool], n: usize) -> Vec<Vec<Vec<(i64, i64)>>> {
    let set = |r: i64, c: i64| {
        r >= 0
            && c >= 0
            && (r as usize) < n
            && (c as usize) < n
            && mask[r as usize * n + c as usize]
    };
    // Boundary edges, the set cells on their left.
    let mut from: std::collections::BTreeMap<(i64, i64), Vec<(i64, i64)>> = Default::default();
    let mut edges = 0usize;
    for r in 0..n as i64 {
        for c in 0..n as i64 {
            if !set(r, c) {
                continue;
            }
            let mut add = |a: (i64, i64), b: (i64, i64)| {
                from.entry(a).or_default().push(b);
                edges += 1;
            };
            if !set(r - 1, c) {
                add((c, r), (c + 1, r));
            }
            if !set(r, c + 1) {
                add((c + 1, r), (c + 1, r + 1));
            }
            if !set(r + 1, c) {
                add((c + 1, r + 1), (c, r + 1));
            }
            if !set(r, c - 1) {
                add((c, r + 1), (c, r));
            }
        }
    }
    // Chain them; at a corner where two cells touch diagonally, turn left (keep to one cell).
    let mut rings: Vec<Vec<(i64, i64)>> = Vec::new();
    while let Some((&start, _)) = from.iter().find(|(_, v)| !v.is_empty()) {
        let mut ring = vec![start];
        let mut prev = start;
        let mut at = from.get_mut(&start).and_then(Vec::pop).unwrap_or(start);
        while at != start || ring.len() < 2 {
            ring.push(at);
            let d_in = (at.0 - prev.0, at.1 - prev.1);
            let Some(outs) = from.get_mut(&at).filter(|o| !o.is_empty()) else {
                break;
            };
            let left = (-d_in.1, d_in.0);
            let pick = outs
                .iter()
                .position(|o| (o.0 - at.0, o.1 - at.1) == left)
                .unwrap_or(0);
            let next = outs.swap_remove(pick);
            prev = at;
            at = next;
        }
        ring.push(start);
        // Turning left keeps touching cells apart but joins holes that touch at a corner into
        // one ring through that corner twice: split such a ring into its loops.
        rings.extend(loops(ring));
    }
    debug_assert_eq!(rings.iter().map(|r| r.len() - 1).sum::<usize>(), edges);
    let area = |r: &[(i64, i64)]| -> i64 {
        r.windows(2)
            .map(|w| w[0].0 * w[1].1 - w[1].0 * w[0].1)
            .sum()
    };
    let (exteriors, holes): (Vec<_>, Vec<_>) = rings.into_iter().partition(|r| area(r) > 0);
    let mut polygons: Vec<Vec<Vec<(i64, i64)>>> = exteriors.into_iter().map(|e| vec![e]).collect();
    for hole in holes {
        // A point just on the set side of the hole's first edge: inside the polygon it belongs to.
        let (a, b) = (hole[0], hole[1]);
        let d = (b.0 - a.0, b.1 - a.1);
        let p = (
            (a.0 + b.0) as f64 / 2.0 - 0.25 * d.1 as f64,
            (a.1 + b.1) as f64 / 2.0 + 0.25 * d.0 as f64,
        );
        let owner = polygons
            .iter()
            .enumerate()
            .filter(|(_, poly)| contains(&poly[0], p))
            .min_by_key(|(_, poly)| area(&poly[0]))
            .map(|(i, _)| i);
        if let Some(i) = owner {
            polygons[i].push(hole);
        }
    }
    polygons
}

/// The simple loops of a closed ring that may pass a corner more than once.
fn loops(ring: Vec<(i64, i64)>) -> Vec<Vec<(i64, i64)>> {
    let mut out = Vec::new();
    let mut path: Vec<(i64, i64)> = Vec::new();
    for v in ring {
        if let Some(i) = path.iter().position(|p| *p == v) {
            let mut lp: Vec<(i64, i64)> = path.split_off(i);
            lp.push(v);
            out.push(lp);
        }
        path.push(v);
    }
    out
}

/// Whether `p` lies inside the closed ring `ring` (even-odd rule; `p` never on an edge here).
fn contains(ring: &[(i64, i64)], p: (f64, f64)) -> bool {
    let mut inside = false;
    for w in ring.windows(2) {
        let (a, b) = (
            (w[0].0 as f64, w[0].1 as f64),
            (w[1].0 as f64, w[1].1 as f64),
        );
        if (a.1 > p.1) != (b.1 > p.1) && p.0 < a.0 + (p.1 - a.1) * (b.0 - a.0) / (b.1 - a.1) {
            inside = !inside;
        }
    }
    inside
}

/// A GeoJSON position `[longitude, latitude]` of map point (x, y).
fn position(origin: &MapOrigin, x: f64, y: f64) -> Value {
    let (lat, lon, _) = origin.to_geodetic(x, y);
    json!([lon, lat])
}

/// One reading for the GeoJSON: where, its value and its noise.
pub struct Reading {
    pub sequence: u64,
    pub x_m: f64,
    pub y_m: f64,
    pub value: f32,
    pub noise_std: f32,
}

/// A GeoJSON FeatureCollection (RFC 7946, WGS84 longitude and latitude) of the spill's extent
/// in `mean` at [`SPILL_THRESHOLD`] (a MultiPolygon of cell outlines), the `track` (map points)
/// as a LineString and each reading as a Point with its value.
pub fn geojson(
    frame: &GridFrame,
    origin: &MapOrigin,
    mean: &[f32],
    track: &[(f64, f64)],
    readings: &[Reading],
) -> Value {
    let n = frame.size;
    let mask: Vec<bool> = mean
        .iter()
        .map(|&v| asv_core::metrics::is_spill(v))
        .collect();
    let res = frame.resolution;
    let polygons: Vec<Value> = outlines(&mask, n)
        .iter()
        .map(|poly| {
            Value::Array(
                poly.iter()
                    .map(|ring| {
                        Value::Array(
                            ring.iter()
                                .map(|&(c, r)| position(origin, c as f64 * res, r as f64 * res))
                                .collect(),
                        )
                    })
                    .collect(),
            )
        })
        .collect();
    let cells = mask.iter().filter(|m| **m).count();
    let mut features = vec![json!({
        "type": "Feature",
        "properties": {
            "name": "spill_extent",
            "threshold": SPILL_THRESHOLD,
            "cells": cells,
            "area_m2": cells as f64 * res * res,
        },
        "geometry": {"type": "MultiPolygon", "coordinates": polygons},
    })];
    let mut path: Vec<(f64, f64)> = Vec::new();
    for &p in track {
        if path.last() != Some(&p) {
            path.push(p);
        }
    }
    if path.len() >= 2 {
        let length: f64 = path
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum();
        features.push(json!({
            "type": "Feature",
            "properties": {"name": "track", "length_m": length},
            "geometry": {
                "type": "LineString",
                "coordinates": path.iter().map(|&(x, y)| position(origin, x, y)).collect::<Vec<_>>(),
            },
        }));
    }
    for r in readings {
        features.push(json!({
            "type": "Feature",
            "properties": {
                "name": "reading",
                "sequence": r.sequence,
                "value": if r.value.is_finite() { json!(r.value) } else { Value::Null },
                "noise_std": r.noise_std,
            },
            "geometry": {"type": "Point", "coordinates": position(origin, r.x_m, r.y_m)},
        }));
    }
    json!({"type": "FeatureCollection", "features": features})
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn mask(rows: &[&str]) -> (Vec<bool>, usize) {
        // Rows given north first, as drawn.
        let n = rows.len();
        let mut m = vec![false; n * n];
        for (k, row) in rows.iter().enumerate() {
            for (c, ch) in row.chars().enumerate() {
                m[(n - 1 - k) * n + c] = ch == '#';
            }
        }
        (m, n)
    }

    fn ring_area(r: &[(i64, i64)]) -> i64 {
        r.windows(2)
            .map(|w| w[0].0 * w[1].1 - w[1].0 * w[0].1)
            .sum::<i64>()
            / 2
    }

    #[test]
    fn a_ring_of_cells_is_one_polygon_with_its_hole() {
        let (m, n) = mask(&["###", "#.#", "###"]);
        let p = outlines(&m, n);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].len(), 2, "{p:?}");
        assert_eq!(ring_area(&p[0][0]), 9);
        assert_eq!(ring_area(&p[0][1]), -1);
    }

    #[test]
    fn cells_touching_at_a_corner_are_two_polygons() {
        let (m, n) = mask(&["#.", ".#"]);
        let p = outlines(&m, n);
        assert_eq!(p.len(), 2);
        assert!(
            p.iter()
                .all(|poly| poly.len() == 1 && ring_area(&poly[0]) == 1)
        );
        let (m, n) = mask(&["...", "...", "..."]);
        assert!(outlines(&m, n).is_empty());
    }

    #[test]
    fn holes_touching_at_a_corner_are_two_holes() {
        let (m, n) = mask(&["####", "##.#", "#.##", "####"]);
        let p = outlines(&m, n);
        assert_eq!(p.len(), 1, "{p:?}");
        let mut areas: Vec<i64> = p[0].iter().map(|r| ring_area(r)).collect();
        areas.sort_unstable();
        assert_eq!(areas, [-1, -1, 16]);
    }

    #[test]
    fn an_island_in_a_hole_is_its_own_polygon() {
        let (m, n) = mask(&["#####", "#...#", "#.#.#", "#...#", "#####"]);
        let p = outlines(&m, n);
        assert_eq!(p.len(), 2);
        let areas: Vec<Vec<i64>> = p
            .iter()
            .map(|poly| poly.iter().map(|r| ring_area(r)).collect())
            .collect();
        assert!(
            areas.contains(&vec![25, -9]) && areas.contains(&vec![1]),
            "{areas:?}"
        );
    }

    #[test]
    fn the_geotiff_is_tiled_north_up() {
        let f = GridFrame {
            size: 4,
            resolution: 25.0,
        };
        let v: Vec<f32> = (0..16).map(|i| i as f32).collect();
        let bytes = geotiff(
            &f,
            &MapOrigin::default(),
            &[("mean", &v), ("e", &v), ("a", &v)],
        )
        .unwrap();
        assert_eq!(&bytes[..4], b"II*\0");
        assert!(geotiff(&f, &MapOrigin::default(), &[("mean", &v)]).is_err());
    }
}
