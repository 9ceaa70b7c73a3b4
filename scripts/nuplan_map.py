"""Reads nuPlan's GeoPackage maps (nuplan-maps-v1.0) for scripts/navsim_import.py --maps.

A map root holds <map_version>.json ({location: {"version": V, ...}}) and <location>/<V>/map.gpkg,
the layout nuplan-devkit's GPKGMapsDB reads (_get_gpkg_file_path). A map.gpkg is SQLite: every
vector layer is a table whose geometry column (named in gpkg_geometry_columns) holds GeoPackage
binary geometries (a "GP" header, an optional envelope, then standard WKB), stored in WGS84
longitude/latitude (their srs_id in gpkg_spatial_ref_sys); the table "meta" (key, value) names the
projected system under the key "projectedCoordSystem" (a UTM zone, e.g. epsg:32611), and
GPKGMapsDB.load_vector_layer reprojects every layer with to_crs(that system), which we do with
pyproj (always_xy, as GeoPandas). The layer and column names are nuplan-devkit's
(nuplan/common/maps/nuplan_map/nuplan_map.py, lane.py, lane_connector.py, roadblock*.py):

  lanes_polygons            fid, lane_group_fid, speed_limit_mps              (lane polygons)
  lane_connectors           fid, entry_lane_fid, exit_lane_fid, lane_group_connector_fid,
                            speed_limit_mps
  gen_lane_connectors_scaled_width_polygons   lane_connector_fid              (connector polygons)
  baseline_paths            lane_fid, lane_connector_fid                      (centrelines)
  lane_groups_polygons      fid                                               (roadblocks)
  lane_group_connectors     fid, from_lane_group_fid, to_lane_group_fid       (roadblock connectors)
  intersections, carpark_areas   fid

Needs python3-shapely and python3-pyproj (Debian) besides sqlite3 from the standard library.
"""

import json
import math
import os
import sqlite3
import struct

try:
    import shapely.wkb
    from shapely.geometry import LineString, MultiPolygon, Polygon, box
    from shapely.ops import transform as shapely_transform
    import pyproj
except ImportError as e:  # reported by the importer only when --maps is used
    IMPORT_ERROR = e
else:
    IMPORT_ERROR = None


class MapFailure(Exception):
    """Bad map input: the message names the file and the problem."""

    def __init__(self, file, problem):
        super().__init__("%s: %s" % (file, problem))


# GeoPackage binary header: envelope sizes by the indicator in bits 1-3 of the flags byte.
ENVELOPE_BYTES = {0: 0, 1: 32, 2: 48, 3: 48, 4: 64}


def gpkg_geometry(blob, where):
    """GeoPackage binary geometry -> shapely geometry (None for an empty one)."""
    blob = bytes(blob)
    if len(blob) < 8 or blob[:2] != b"GP":
        raise MapFailure(where, "not a GeoPackage geometry blob (no 'GP' magic)")
    flags = blob[3]
    if flags & 0x10:  # empty geometry
        return None
    indicator = (flags >> 1) & 0x07
    if indicator not in ENVELOPE_BYTES:
        raise MapFailure(where, "GeoPackage geometry with an invalid envelope indicator %d" % indicator)
    try:
        return shapely.wkb.loads(blob[8 + ENVELOPE_BYTES[indicator]:])
    except Exception as e:  # shapely raises several types on bad WKB
        raise MapFailure(where, "unreadable WKB (%s)" % e)


def gpkg_srs_of_blob(blob):
    """The srs_id in a GeoPackage geometry header (byte order from flags bit 0)."""
    blob = bytes(blob)
    return struct.unpack("<i" if blob[3] & 1 else ">i", blob[4:8])[0]


def largest_polygon(geom):
    """Our format stores simple polygons: a MultiPolygon keeps its largest part, holes are dropped."""
    if geom is None:
        return None
    if isinstance(geom, MultiPolygon):
        geom = max(geom.geoms, key=lambda g: g.area)
    if not isinstance(geom, Polygon) or geom.is_empty:
        return None
    return geom


def ccw_ring(poly):
    """Exterior ring counter-clockwise, without the repeated closing vertex."""
    pts = list(poly.exterior.coords)[:-1]
    area = sum(pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
               for i in range(len(pts)))
    return pts if area > 0 else pts[::-1]


class NuplanMap:
    """One location's map.gpkg, layers read lazily, geometries projected to the location's UTM."""

    def __init__(self, root, version_name, location):
        if IMPORT_ERROR is not None:
            raise MapFailure(root, "--maps needs python3-shapely and python3-pyproj (%s)" % IMPORT_ERROR)
        meta_path = os.path.join(root, version_name + ".json")
        try:
            with open(meta_path, "r") as f:
                versions = json.load(f)
        except OSError as e:
            raise MapFailure(meta_path, "cannot read the map version file: %s" % e.strerror)
        except ValueError as e:
            raise MapFailure(meta_path, "not JSON (%s)" % e)
        loc = location.replace(".gpkg", "")
        if not isinstance(versions, dict) or loc not in versions or "version" not in versions[loc]:
            raise MapFailure(meta_path, "no entry '%s' with a version (map locations: %s)"
                             % (loc, ", ".join(sorted(versions)) if isinstance(versions, dict) else "none"))
        self.path = os.path.join(root, loc, str(versions[loc]["version"]), "map.gpkg")
        if not os.path.isfile(self.path):
            raise MapFailure(self.path, "missing (expected MAPS_ROOT/<location>/<version>/map.gpkg)")
        try:
            self.db = sqlite3.connect("file:%s?mode=ro" % os.path.abspath(self.path), uri=True)
            row = self.db.execute("SELECT value FROM meta WHERE key = 'projectedCoordSystem'").fetchone()
        except sqlite3.DatabaseError as e:
            raise MapFailure(self.path, "not a readable GeoPackage with a 'meta' table (%s)" % e)
        if row is None or not row[0]:
            raise MapFailure(self.path, "table 'meta' has no projectedCoordSystem")
        self.projected = str(row[0])
        self._srs = {}
        self._layers = {}
        self._to_utm = {}

    def _crs_of(self, srs_id):
        if srs_id not in self._srs:
            row = self.db.execute("SELECT organization, organization_coordsys_id, definition FROM "
                                  "gpkg_spatial_ref_sys WHERE srs_id = ?", (srs_id,)).fetchone()
            if row is None:
                raise MapFailure(self.path, "srs_id %d is not in gpkg_spatial_ref_sys" % srs_id)
            org, code, definition = row
            self._srs[srs_id] = ("%s:%d" % (org, code)) if org and code and code > 0 else definition
        return self._srs[srs_id]

    def _transformer(self, srs_id):
        if srs_id not in self._to_utm:
            try:
                self._to_utm[srs_id] = pyproj.Transformer.from_crs(self._crs_of(srs_id), self.projected,
                                                                   always_xy=True)
            except pyproj.exceptions.CRSError as e:
                raise MapFailure(self.path, "cannot project srs %d to %s (%s)" % (srs_id, self.projected, e))
        return self._to_utm[srs_id]

    def layer(self, name, columns):
        """Rows of a layer as dicts (fid + the named columns + 'geometry' in UTM), all features."""
        if name in self._layers:
            return self._layers[name]
        try:
            geom_col = self.db.execute("SELECT column_name FROM gpkg_geometry_columns WHERE table_name = ?",
                                       (name,)).fetchone()
        except sqlite3.DatabaseError as e:
            raise MapFailure(self.path, "no gpkg_geometry_columns table (%s)" % e)
        if geom_col is None:
            raise MapFailure(self.path, "layer '%s' is missing" % name)
        cols = ", ".join(["fid", geom_col[0]] + ['"%s"' % c for c in columns])
        try:
            rows = self.db.execute("SELECT %s FROM \"%s\" ORDER BY fid" % (cols, name)).fetchall()
        except sqlite3.DatabaseError as e:
            raise MapFailure(self.path, "layer '%s': %s" % (name, e))
        out = []
        for r in rows:
            where = "%s layer '%s' fid %s" % (self.path, name, r[0])
            raw = gpkg_geometry(r[1], where) if r[1] is not None else None
            row = {"fid": int(r[0]), "_raw": raw, "_srs": gpkg_srs_of_blob(r[1]) if raw is not None else 0,
                   "_bounds": raw.bounds if raw is not None else None}
            for c, v in zip(columns, r[2:]):
                row[c] = v
            out.append(row)
        self._layers[name] = out
        return out

    def geometry(self, row):
        """A row's geometry in the projected (UTM) system, projected once."""
        if "geometry" not in row:
            raw = row["_raw"]
            row["geometry"] = None if raw is None else shapely_transform(
                self._transformer(row["_srs"]).transform, raw)
        return row["geometry"]

    def native_box(self, region, srs_id):
        """Bounds (in a layer's stored system) of a projected region, padded, for a cheap pre-filter."""
        inv = pyproj.Transformer.from_crs(self.projected, self._crs_of(srs_id), always_xy=True)
        x0, y0, x1, y1 = region.bounds
        xs, ys = inv.transform([x0, x1, x0, x1], [y0, y0, y1, y1])
        px, py = 0.05 * (max(xs) - min(xs)) + 1e-9, 0.05 * (max(ys) - min(ys)) + 1e-9
        return min(xs) - px, min(ys) - py, max(xs) + px, max(ys) + py


def _int_or_none(v):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return None
    try:
        return int(v)
    except (TypeError, ValueError):
        try:
            return int(str(v))
        except ValueError:
            return None


def _speed(v):
    try:
        s = float(v)
    except (TypeError, ValueError):
        return 0.0
    return s if math.isfinite(s) and s > 0 else 0.0


def log_map(nmap, path_xy, margin, r4, stats=None):
    """Our map (docs/data-format.md "map") of the area within `margin` m of the ego path (UTM x, y),
    plus the id remapping for route roadblocks and traffic-light lane connectors.

    Lanes and lane connectors become lanes (roadblock = lane_group_fid / lane_group_connector_fid,
    polygon, baseline path as centreline, speed_limit_mps, successors from entry/exit_lane_fid);
    lane groups become non-intersection drivable polygons, intersections intersection polygons and
    car parks non-intersection drivable polygons with negative ids (-fid); those are the polygon
    types NAVSIM's PDMDrivableMap and its drivable-area check use (ROADBLOCK, INTERSECTION,
    CARPARK_AREA). Lane-group-connector polygons are not drivable for NAVSIM's DAC (only their lane
    connectors are), so they are not written; route correction uses the connector lanes' polygons.
    Returns (map dict, roadblock id function, lane connector id function)."""
    region = LineString(path_xy).buffer(margin) if len(path_xy) > 1 else box(
        path_xy[0][0] - margin, path_xy[0][1] - margin, path_xy[0][0] + margin, path_xy[0][1] + margin)

    boxes = {}

    def candidate(r):
        if r["_raw"] is None:
            return False
        if r["_srs"] not in boxes:
            boxes[r["_srs"]] = nmap.native_box(region, r["_srs"])
        b, (x0, y0, x1, y1) = r["_bounds"], boxes[r["_srs"]]
        return b[0] <= x1 and b[2] >= x0 and b[1] <= y1 and b[3] >= y0

    def near(rows):
        return [r for r in rows if candidate(r) and nmap.geometry(r).intersects(region)]

    lanes = near(nmap.layer("lanes_polygons", ["lane_group_fid", "speed_limit_mps"]))
    lc_polys = {_int_or_none(r["lane_connector_fid"]): nmap.geometry(r) for r in
                near(nmap.layer("gen_lane_connectors_scaled_width_polygons", ["lane_connector_fid"]))}
    connectors = [r for r in nmap.layer("lane_connectors", ["entry_lane_fid", "exit_lane_fid",
                                                             "lane_group_connector_fid", "speed_limit_mps"])
                  if r["fid"] in lc_polys]
    lane_fids, conn_fids = {r["fid"] for r in lanes}, {r["fid"] for r in connectors}
    baselines_lane, baselines_conn = {}, {}
    for r in nmap.layer("baseline_paths", ["lane_fid", "lane_connector_fid"]):
        lf, cf = _int_or_none(r["lane_fid"]), _int_or_none(r["lane_connector_fid"])
        if lf in lane_fids:
            baselines_lane.setdefault(lf, nmap.geometry(r))
        if cf in conn_fids:
            baselines_conn.setdefault(cf, nmap.geometry(r))
    all_groups = nmap.layer("lane_groups_polygons", [])
    groups_near = near(all_groups)
    all_group_conns = nmap.layer("lane_group_connectors", ["from_lane_group_fid", "to_lane_group_fid"])
    intersections = near(nmap.layer("intersections", []))
    carparks = near(nmap.layer("carpark_areas", []))

    # nuPlan keeps lanes / lane connectors and lane groups / lane group connectors in separate
    # tables; our format has one id space each. A connector fid that is also a lane (group) fid gets
    # a fresh id from 1 << 29 up (NAVSIM's _load_route_dicts looks roadblock ids up as lane groups
    # first, so a route id names the lane group then).
    lane_ids = {r["fid"] for r in lanes}
    group_ids = {r["fid"] for r in all_groups}
    conn_id, group_conn_id = {}, {}
    next_id = [1 << 29]

    def fresh():
        next_id[0] += 1
        return next_id[0] - 1

    for r in connectors:
        conn_id[r["fid"]] = fresh() if r["fid"] in lane_ids else r["fid"]
    for r in all_group_conns:
        group_conn_id[r["fid"]] = fresh() if r["fid"] in group_ids else r["fid"]
    if stats is not None:
        n = sum(1 for k, v in conn_id.items() if k != v) + sum(1 for k, v in group_conn_id.items() if k != v)
        if n:
            stats.warn("map id clash", "%s: %d connector ids clash with lane / lane group ids; renumbered"
                       % (nmap.path, n))

    def roadblock_id(s):
        v = _int_or_none(s)
        if v is None:
            return None
        if v in group_ids:
            return v
        return group_conn_id.get(v, v)

    def connector_id(s):
        v = _int_or_none(s)
        return None if v is None else conn_id.get(v, v)

    succ_of_lane = {}
    for r in connectors:
        e = _int_or_none(r["entry_lane_fid"])
        if e is not None:
            succ_of_lane.setdefault(e, []).append(conn_id[r["fid"]])

    def pts(coords):
        return [[r4(x), r4(y)] for x, y in coords]

    out_lanes = []
    skipped = 0
    for r in lanes:
        poly = largest_polygon(nmap.geometry(r))
        base = baselines_lane.get(r["fid"])
        group = _int_or_none(r["lane_group_fid"])
        if poly is None or base is None or base.length <= 0 or group is None:
            skipped += 1
            continue
        out_lanes.append({"id": r["fid"], "roadblock": group, "connector": False,
                          "width": r4(poly.area / base.length), "centerline": pts(base.coords),
                          "polygon": pts(ccw_ring(poly)), "successors": succ_of_lane.get(r["fid"], [])})
        if _speed(r["speed_limit_mps"]) > 0:
            out_lanes[-1]["speed_limit"] = r4(_speed(r["speed_limit_mps"]))
    for r in connectors:
        poly = largest_polygon(lc_polys.get(r["fid"]))
        base = baselines_conn.get(r["fid"])
        group = _int_or_none(r["lane_group_connector_fid"])
        if poly is None or base is None or base.length <= 0 or group is None:
            skipped += 1
            continue
        exit_lane = _int_or_none(r["exit_lane_fid"])
        out_lanes.append({"id": conn_id[r["fid"]], "roadblock": group_conn_id.get(group, group),
                          "connector": True, "width": r4(poly.area / base.length),
                          "centerline": pts(base.coords), "polygon": pts(ccw_ring(poly)),
                          "successors": [exit_lane] if exit_lane is not None else []})
        if _speed(r["speed_limit_mps"]) > 0:
            out_lanes[-1]["speed_limit"] = r4(_speed(r["speed_limit_mps"]))
    if skipped and stats is not None:
        stats.warn("map lane skipped", "%s: %d lanes / connectors near the log lack a polygon, a baseline "
                   "path or a lane group" % (nmap.path, skipped))
    # Successors only to lanes that are in this log's map.
    written = {l["id"] for l in out_lanes}
    for l in out_lanes:
        l["successors"] = [s for s in l["successors"] if s in written]

    drivable = []
    for r in groups_near:
        poly = largest_polygon(nmap.geometry(r))
        if poly is not None:
            drivable.append({"roadblock": r["fid"], "intersection": False, "polygon": pts(ccw_ring(poly))})
    for r in intersections:
        poly = largest_polygon(nmap.geometry(r))
        if poly is not None:
            drivable.append({"roadblock": r["fid"], "intersection": True, "polygon": pts(ccw_ring(poly))})
    for r in carparks:
        poly = largest_polygon(nmap.geometry(r))
        if poly is not None:
            drivable.append({"roadblock": -r["fid"], "intersection": False, "polygon": pts(ccw_ring(poly))})
    return {"lanes": out_lanes, "drivable": drivable, "curbs": []}, roadblock_id, connector_id
