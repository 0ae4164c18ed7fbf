"""Independent readers of `asv export`: rasterio (GDAL) for the GeoTIFF, shapely and pyproj for
the GeoJSON, mcap-ros2-support for the bag it came from.

Usage: check_export.py EXPORT_DIR BAG_DIR LAT LON ALT

Reads the bag's last /asv/map (grid_map's conventions: data column-major from the +x, +y corner)
and its observations, and the map origin LAT LON ALT (WGS84); then
  * map.tif: its CRS, bands and their names, and, for every cell, the value rasterio finds at the
    cell centre's latitude and longitude (computed by PROJ's topocentric conversion, not ours)
    against the map's value there;
  * map.geojson: the spill extent's validity and area (in the local plane, through PROJ) against
    the cells of the map's mean at or above 0.05; the track; the readings, their count and where
    they lie against the recorded observations.
Prints one JSON object with those figures.
"""

import json
import sys
from pathlib import Path

import numpy as np
import rasterio
import shapely
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from pyproj import Transformer
from shapely.geometry import shape


def last_map_and_observations(bag):
    files = sorted(Path(bag).glob("*.mcap")) if Path(bag).is_dir() else [Path(bag)]
    last, observations = None, []
    with open(files[0], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, msg in reader.iter_decoded_messages():
            if channel.topic.endswith("/map"):
                last = msg
            elif channel.topic.endswith("/observations"):
                observations.append((int(msg.sequence), float(msg.position.x), float(msg.position.y)))
    n = int(round(last.info.length_x / last.info.resolution))
    layers = {
        name: np.asarray(a.data, dtype=np.float32).reshape(n, n)[::-1, ::-1]
        for name, a in zip(last.layers, last.data)
    }
    return layers, float(last.info.resolution), n, observations


def main():
    out, bag = Path(sys.argv[1]), sys.argv[2]
    lat0, lon0, h0 = map(float, sys.argv[3:6])
    pipeline = (
        "+proj=pipeline +step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0} +lon_0={lon0} +h_0={h0}"
    )
    to_local = Transformer.from_pipeline(pipeline)
    layers, res, n, observations = last_map_and_observations(bag)

    report = {}
    with rasterio.open(out / "map.tif") as ds:
        report["crs"] = ds.crs.to_string()
        report["bands"] = ds.count
        report["shape"] = [ds.height, ds.width]
        report["descriptions"] = list(ds.descriptions)
        data = ds.read()
        mismatched = 0
        for r in range(n):
            for c in range(n):
                lon, lat, _h = to_local.transform((c + 0.5) * res, (r + 0.5) * res, 0.0,
                                                  direction="INVERSE")
                row, col = ds.index(lon, lat)
                for b, name in enumerate(["mean", "epistemic", "aleatoric"]):
                    if data[b, row, col] != layers[name][r, c]:
                        mismatched += 1
        report["cells_mismatched"] = mismatched

    features = json.loads((out / "map.geojson").read_text())["features"]
    by_name = {}
    for f in features:
        by_name.setdefault(f["properties"]["name"], []).append(f)
    extent = shape(by_name["spill_extent"][0]["geometry"])
    local = shapely.transform(
        extent,
        lambda xy: np.column_stack(to_local.transform(xy[:, 0], xy[:, 1], np.zeros(len(xy)))[:2]),
    )
    report["extent_valid"] = bool(extent.is_valid)
    report["extent_reason"] = shapely.is_valid_reason(extent)
    report["extent_area_m2"] = float(local.area)
    report["map_cells_above"] = int((layers["mean"] > 0.05).sum())
    report["cell_area_m2"] = res * res
    track = shape(by_name["track"][0]["geometry"]) if "track" in by_name else None
    report["track_points"] = len(track.coords) if track is not None else 0
    points = by_name.get("reading", [])
    report["readings"] = len(points)
    report["observations"] = len(observations)
    worst = 0.0
    for p, (seq, x, y) in zip(points, observations):
        lon, lat = p["geometry"]["coordinates"]
        e, nn, _u = to_local.transform(lon, lat, h0)
        worst = max(worst, float(np.hypot(e - x, nn - y)))
        if p["properties"]["sequence"] != seq:
            report["sequence_mismatch"] = [p["properties"]["sequence"], seq]
    report["reading_max_error_m"] = worst
    print(json.dumps(report))


if __name__ == "__main__":
    main()
