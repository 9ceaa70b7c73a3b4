#!/usr/bin/python3
"""Writes a small OpenScene v1.1 / NAVSIM layout fixture for tests/scripts/test_navsim_import.cpp.

usage: make_openscene_fixture.py ROOT CAM_L0.jpg CAM_F0.jpg CAM_R0.jpg [MAPS_ROOT]

With MAPS_ROOT it also writes the split navsim_logs/mapped (logs L = 3, 4) and a nuPlan map root for
them (see MAPPED below): MAPS_ROOT/nuplan-maps-v1.0.json and
MAPS_ROOT/us-nv-las-vegas-strip/9.15.1915/map.gpkg, a GeoPackage with nuPlan's layer names and
columns, geometries in WGS84 lon/lat and meta.projectedCoordSystem = epsg:32611 (UTM 11N), as the
real nuplan-maps-v1.0 files store them.

The values follow closed-form rules that the C++ test re-derives by hand (keep both in sync):
  logs        L = 0, 1 in navsim_logs/mini (16 and 15 frames), L = 2 in navsim_logs/test (14 frames)
  token       "%02x%014x" % (0xa0 + L, k)            frame k of log L
  timestamp   1622541600000000 + L * 10**9 + 500000 * k  (us)
  ego pose    x = 664000 + 100 L + 4 k, y = 3997000 + 0.25 k^2, yaw = wrap(YAW0[L] + 0.05 k),
              quaternion (cos(yaw/2), 0, 0, sin(yaw/2)), negated (same rotation) at k = 2
  dynamics    [4 + 0.1 k, 0.01 k, 0.2, -0.1]
  command     k % 5: 0 left, 1 forward, 2 right, 3 unknown (one-hot), 4 all zeros (unknown)
  route       ["1000", "1001"]; [] for log 0 frame 5; ["rb_x"] (not an integer) in log 2
  lidar2ego   yaw +90 deg, translation (1.0, 0.0, 1.8)
  cameras     cam_to_ego: F0 looks along ego +x (R = [[0,0,1],[-1,0,0],[0,-1,0]], t = (1.6, 0, 1.55)),
              L0 / R0 are F0 yawed by +55 / -55 deg at (1.5, +-0.3, 1.55); K = [[1545,0,960],[0,1545,560],[0,0,1]]
              stored as sensor2lidar = inv(lidar2ego) * cam_to_ego, as OpenScene does
  boxes       ego frame: vehicle (10, 2, .8, 4.5, 1.9, 1.6, yaw .1) v (3, .5); pedestrian (5, -3, .9, .6,
              .7, 1.8, -.5) v (.2, 1) (NaN vx at k = 3); traffic_cone (8, 0, .3, .4, .4, .7, 0) v 0;
              an "animal" box the importer must skip
  lidar       50 + k points, point j = (0.5 j - 10 + L, j % 7 - 3, 0.1 (j % 5) + 0.05, intensity 3 j % 256),
              point 1 has x = NaN; binary PCD (x y z intensity F4, ring U2, lidar_info U1) with 16 zero
              bytes of padding, ascii at log 0 frame 4; log 2 frame 13 has no PCD file
  missing     log 1 frame 4 has no CAM_L0 file (its data_path is still listed)
"""

import json
import math
import os
import pickle
import shutil
import sys

import numpy as np

YAW0 = (0.3, 3.0, -1.2)
LOGS = (("2021.06.01.10.00.00_veh-01_00001_00100", "mini", 16),
        ("2021.06.01.11.00.00_veh-02_00001_00100", "mini", 15),
        ("2021.06.02.09.00.00_veh-03_00001_00100", "test", 14))


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def se3(r, t):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, t
    return m


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def pcd_points(L, k):
    n = 50 + k
    j = np.arange(n)
    pts = np.stack([0.5 * j - 10 + L, (j % 7) - 3.0, 0.1 * (j % 5) + 0.05, (3 * j) % 256], axis=1)
    pts[1, 0] = np.nan
    return pts.astype(np.float32), j


def write_pcd(path, L, k, ascii):
    pts, j = pcd_points(L, k)
    n = len(pts)
    head = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity ring lidar_info\n"
            "SIZE 4 4 4 4 2 1\nTYPE F F F F U U\nCOUNT 1 1 1 1 1 1\nWIDTH %d\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
            "POINTS %d\nDATA %s\n" % (n, n, "ascii" if ascii else "binary"))
    with open(path, "wb") as f:
        f.write(head.encode())
        if ascii:
            for p, jj in zip(pts, j):
                f.write(("%r %r %r %r %d %d\n" % (float(p[0]), float(p[1]), float(p[2]), float(p[3]),
                                                   jj % 32, jj % 5)).encode())
        else:
            rec = np.zeros(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"),
                                     ("ring", "<u2"), ("lidar_info", "<u1")])
            for c, name in enumerate(("x", "y", "z", "intensity")):
                rec[name] = pts[:, c]
            rec["ring"], rec["lidar_info"] = j % 32, j % 5
            f.write(rec.tobytes() + b"\0" * 16)


def main(root, jpegs):
    l2e = se3(rz(math.pi / 2), [1.0, 0.0, 1.8])
    r_f = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    cam_to_ego = {"CAM_L0": se3(rz(math.radians(55)) @ r_f, [1.5, 0.3, 1.55]),
                  "CAM_F0": se3(r_f, [1.6, 0.0, 1.55]),
                  "CAM_R0": se3(rz(math.radians(-55)) @ r_f, [1.5, -0.3, 1.55])}
    cam_to_ego["CAM_B0"] = se3(rz(math.pi) @ r_f, [-1.0, 0.0, 1.55])
    jpeg_of = {"CAM_L0": jpegs[0], "CAM_F0": jpegs[1], "CAM_R0": jpegs[2], "CAM_B0": jpegs[1]}
    K = np.array([[1545.0, 0.0, 960.0], [0.0, 1545.0, 560.0], [0.0, 0.0, 1.0]])
    for L, (log, split, nframes) in enumerate(LOGS):
        blobs = os.path.join(root, "sensor_blobs", split, log)
        for c in list(cam_to_ego) + ["MergedPointCloud"]:
            os.makedirs(os.path.join(blobs, c), exist_ok=True)
        os.makedirs(os.path.join(root, "navsim_logs", split), exist_ok=True)
        frames = []
        for k in range(nframes):
            token = "%02x%014x" % (0xA0 + L, k)
            yaw = wrap(YAW0[L] + 0.05 * k)
            q = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
            if k == 2:
                q = -q
            t = np.array([664000.0 + 100 * L + 4 * k, 3997000.0 + 0.25 * k * k, 0.5])
            cmd = np.zeros(4)
            if k % 5 < 4:
                cmd[k % 5] = 1.0
            route = ["1000", "1001"]
            if L == 0 and k == 5:
                route = []
            if L == 2:
                route = ["rb_x"]
            cams = {}
            for c, c2e in cam_to_ego.items():
                s2l = np.linalg.inv(l2e) @ c2e
                rel = "%s/%s/%s.jpg" % (log, c, token)
                cams[c] = {"data_path": rel, "sensor2lidar_rotation": s2l[:3, :3],
                           "sensor2lidar_translation": s2l[:3, 3], "cam_intrinsic": K.copy(),
                           "distortion": np.zeros(5)}
                if not (L == 1 and k == 4 and c == "CAM_L0"):
                    shutil.copyfile(jpeg_of[c], os.path.join(blobs, c, token + ".jpg"))
            lidar_rel = "%s/MergedPointCloud/%s.pcd" % (log, token)
            if not (L == 2 and k == 13):
                write_pcd(os.path.join(root, "sensor_blobs", split, lidar_rel), L, k, ascii=(L == 0 and k == 4))
            ped_v = [float("nan") if k == 3 else 0.2, 1.0, 0.0]
            anns = {"gt_boxes": np.array([[10, 2, 0.8, 4.5, 1.9, 1.6, 0.1], [5, -3, 0.9, 0.6, 0.7, 1.8, -0.5],
                                          [8, 0, 0.3, 0.4, 0.4, 0.7, 0.0], [3, 3, 0.5, 1.0, 0.5, 0.8, 0.0]]),
                    "gt_names": np.array(["vehicle", "pedestrian", "traffic_cone", "animal"]),
                    "gt_velocity_3d": np.array([[3, 0.5, 0], ped_v, [0, 0, 0], [0, 0, 0]]),
                    "instance_tokens": ["inst_veh", "inst_ped", "inst_cone", "inst_animal"],
                    "track_tokens": ["veh_1", "ped_1", "cone_1", "animal_1"]}
            e2g = se3(rz(yaw), t)
            frames.append({
                "token": token, "frame_idx": k, "timestamp": 1622541600000000 + L * 10**9 + 500000 * k,
                "log_name": log, "log_token": "log%d" % L, "scene_name": "scene%d" % L,
                "scene_token": "scenetok%d" % L, "map_location": "us-nv-las-vegas-strip",
                "roadblock_ids": route, "vehicle_name": "veh", "can_bus": np.zeros(18),
                "lidar_path": lidar_rel, "lidar2ego_translation": l2e[:3, 3].copy(),
                "lidar2ego_rotation": np.array([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]),
                "ego2global_translation": t, "ego2global_rotation": q,
                "ego_dynamic_state": [4 + 0.1 * k, 0.01 * k, 0.2, -0.1], "traffic_lights": [],
                "driving_command": cmd, "cams": cams, "sample_prev": None, "sample_next": None,
                "ego2global": e2g, "lidar2ego": l2e, "lidar2global": e2g @ l2e, "anns": anns})
        with open(os.path.join(root, "navsim_logs", split, log + ".pkl"), "wb") as f:
            pickle.dump(frames, f)


MAPPED = """
MAPPED (UTM 11N, X0 = 664400, Y0 = 3997400; every lane 3.5 m wide, speed limit 8 m/s):
  lane group 100   x in [X0-20, X0+60], y in [Y0-1.75, Y0+5.25]: lanes 1001 (centre y = Y0) and
                   1002 (y = Y0+3.5), both driving +x
  lane group 110   x in [X0-20, X0+60], y in [Y0+5.25, Y0+8.75]: lane 1101 (y = Y0+7) driving -x
  intersection 300 x in [X0+60, X0+80], y in [Y0-1.75, Y0+8.75]
  lane group connector 200 (in 300, from 100 to 400): lane connectors 2001 (1001 -> 3001, y = Y0)
                   and 2002 (1002 -> 3002, y = Y0+3.5); polygons in
                   gen_lane_connectors_scaled_width_polygons
  lane group 400   x in [X0+80, X0+260], y in [Y0-1.75, Y0+5.25]: lanes 3001 (y = Y0), 3002 (y = Y0+3.5)
  car park 500     x in [X0, X0+30], y in [Y0-25, Y0-8]
  far lane group 900 (x in [X0+5000, X0+5100]): outside every log's margin, never written
logs (split "mapped", 30 frames, 0.5 s apart): L = 3 route ["100", "200", "400"]; L = 4 route
  ["100", "400"] (a gap that route correction fills with 200). Ego rear axle (X0 + 4 k, Y0), yaw 0,
  dynamics [8, 0, 0, 0]; boxes: a lead vehicle 30 m ahead in the ego lane at 8 m/s (ego frame
  (30, 0), velocity (8, 0)) and an oncoming vehicle in lane 1101 (ego frame (100 - 8 k, 7, yaw pi),
  velocity (-8, 0)); traffic_lights [(2001, False), (2002, k >= 10)].
"""

X0, Y0 = 664400.0, 3997400.0


def gp_blob(geom, srs_id=4326):
    """GeoPackage binary geometry: 'GP', version 0, flags (little endian, xy envelope), srs, WKB."""
    import struct
    import shapely.wkb
    minx, miny, maxx, maxy = geom.bounds
    return (b"GP" + bytes([0, 0x03]) + struct.pack("<i", srs_id) + struct.pack("<4d", minx, maxx, miny, maxy)
            + shapely.wkb.dumps(geom, hex=False, big_endian=False))


def write_map(maps_root):
    import sqlite3
    import pyproj
    from shapely.geometry import LineString, Polygon
    to_ll = pyproj.Transformer.from_crs("epsg:32611", "EPSG:4326", always_xy=True)

    def ll(coords):
        xs, ys = to_ll.transform([X0 + c[0] for c in coords], [Y0 + c[1] for c in coords])
        return list(zip(xs, ys))

    def rect(x0, y0, x1, y1):
        return Polygon(ll([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]))

    def line(pts):
        return LineString(ll(pts))

    folder = os.path.join(maps_root, "us-nv-las-vegas-strip", "9.15.1915")
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(maps_root, "nuplan-maps-v1.0.json"), "w") as f:
        json.dump({"us-nv-las-vegas-strip": {"version": "9.15.1915"}, "sg-one-north": {"version": "9.17.1964"}}, f)
    path = os.path.join(folder, "map.gpkg")
    if os.path.exists(path):
        os.remove(path)
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE gpkg_spatial_ref_sys (srs_name TEXT, srs_id INTEGER PRIMARY KEY, organization TEXT,"
               " organization_coordsys_id INTEGER, definition TEXT, description TEXT)")
    db.execute("INSERT INTO gpkg_spatial_ref_sys VALUES ('WGS 84 geodetic', 4326, 'EPSG', 4326, '', '')")
    db.execute("CREATE TABLE gpkg_contents (table_name TEXT PRIMARY KEY, data_type TEXT, identifier TEXT,"
               " description TEXT, last_change TEXT, min_x REAL, min_y REAL, max_x REAL, max_y REAL, srs_id INTEGER)")
    db.execute("CREATE TABLE gpkg_geometry_columns (table_name TEXT, column_name TEXT, geometry_type_name TEXT,"
               " srs_id INTEGER, z INTEGER, m INTEGER)")
    db.execute("CREATE TABLE meta (fid INTEGER PRIMARY KEY AUTOINCREMENT, key TEXT, value TEXT)")
    db.execute("INSERT INTO gpkg_contents (table_name, data_type) VALUES ('meta', 'attributes')")
    db.execute("INSERT INTO meta (key, value) VALUES ('projectedCoordSystem', 'epsg:32611')")

    def layer(name, gtype, columns, rows):
        db.execute("CREATE TABLE \"%s\" (fid INTEGER PRIMARY KEY AUTOINCREMENT, geom %s%s)"
                   % (name, gtype, "".join(", \"%s\" %s" % c for c in columns)))
        db.execute("INSERT INTO gpkg_contents (table_name, data_type, srs_id) VALUES (?, 'features', 4326)", (name,))
        db.execute("INSERT INTO gpkg_geometry_columns VALUES (?, 'geom', ?, 4326, 0, 0)", (name, gtype))
        for fid, geom, values in rows:
            db.execute("INSERT INTO \"%s\" VALUES (?, ?%s)" % (name, ", ?" * len(columns)),
                       (fid, gp_blob(geom)) + tuple(values))

    lanes = [(1001, 100, -20, 60, 0.0), (1002, 100, -20, 60, 3.5), (1101, 110, -20, 60, 7.0),
             (3001, 400, 80, 260, 0.0), (3002, 400, 80, 260, 3.5), (9001, 900, 5000, 5100, 0.0)]
    layer("lanes_polygons", "POLYGON", [("lane_fid", "INTEGER"), ("lane_group_fid", "INTEGER"),
                                       ("lane_index", "INTEGER"), ("speed_limit_mps", "REAL"),
                                       ("left_boundary_fid", "INTEGER"), ("right_boundary_fid", "INTEGER")],
          [(fid, rect(x0, y - 1.75, x1, y + 1.75), (fid, g, 0, 8.0, 0, 0)) for fid, g, x0, x1, y in lanes])
    layer("lane_connectors", "LINESTRING", [("entry_lane_fid", "TEXT"), ("exit_lane_fid", "TEXT"),
                                           ("lane_group_connector_fid", "TEXT"), ("speed_limit_mps", "REAL"),
                                           ("traffic_light_stop_line_fids", "TEXT")],
          [(2001, line([(60, 0), (80, 0)]), ("1001", "3001", "200", 8.0, "")),
           (2002, line([(60, 3.5), (80, 3.5)]), ("1002", "3002", "200", 8.0, ""))])
    layer("gen_lane_connectors_scaled_width_polygons", "POLYGON",
          [("lane_connector_fid", "TEXT"), ("left_boundary_fid", "INTEGER"), ("right_boundary_fid", "INTEGER")],
          [(1, rect(60, -1.75, 80, 1.75), ("2001", 0, 0)), (2, rect(60, 1.75, 80, 5.25), ("2002", 0, 0))])
    base = []
    for fid, g, x0, x1, y in lanes:
        pts = [(x0, y), (0.5 * (x0 + x1), y), (x1, y)]
        base.append((len(base) + 1, line(pts if fid != 1101 else pts[::-1]), (fid, None)))
    base.append((len(base) + 1, line([(60, 0), (70, 0), (80, 0)]), (None, 2001)))
    base.append((len(base) + 1, line([(60, 3.5), (70, 3.5), (80, 3.5)]), (None, 2002)))
    layer("baseline_paths", "LINESTRING", [("lane_fid", "INTEGER"), ("lane_connector_fid", "INTEGER")], base)
    layer("lane_groups_polygons", "POLYGON", [("from_edge_fid", "INTEGER"), ("to_edge_fid", "INTEGER")],
          [(100, rect(-20, -1.75, 60, 5.25), (0, 0)), (110, rect(-20, 5.25, 60, 8.75), (0, 0)),
           (400, rect(80, -1.75, 260, 5.25), (0, 0)), (900, rect(5000, -1.75, 5100, 1.75), (0, 0))])
    layer("lane_group_connectors", "POLYGON", [("from_lane_group_fid", "TEXT"), ("to_lane_group_fid", "TEXT"),
                                              ("intersection_fid", "TEXT")],
          [(200, rect(60, -1.75, 80, 5.25), ("100", "400", "300"))])
    layer("intersections", "POLYGON", [("intersection_type_fid", "INTEGER")],
          [(300, rect(60, -1.75, 80, 8.75), (1,))])
    layer("carpark_areas", "POLYGON", [], [(500, rect(0, -25, 30, -8), ())])
    db.commit()
    db.close()


def write_mapped_logs(root, jpegs):
    l2e = se3(rz(math.pi / 2), [1.0, 0.0, 1.8])
    r_f = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    cam_to_ego = {"CAM_L0": se3(rz(math.radians(55)) @ r_f, [1.5, 0.3, 1.55]),
                  "CAM_F0": se3(r_f, [1.6, 0.0, 1.55]),
                  "CAM_R0": se3(rz(math.radians(-55)) @ r_f, [1.5, -0.3, 1.55])}
    K = np.array([[1545.0, 0.0, 960.0], [0.0, 1545.0, 560.0], [0.0, 0.0, 1.0]])
    for L, route in ((3, ["100", "200", "400"]), (4, ["100", "400"])):
        log = "2021.06.03.12.00.00_veh-0%d_00001_00100" % L
        blobs = os.path.join(root, "sensor_blobs", "mapped", log)
        for c in list(cam_to_ego) + ["MergedPointCloud"]:
            os.makedirs(os.path.join(blobs, c), exist_ok=True)
        os.makedirs(os.path.join(root, "navsim_logs", "mapped"), exist_ok=True)
        frames = []
        for k in range(30):
            token = "%02x%014x" % (0xA0 + L, k)
            t = np.array([X0 + 4.0 * k, Y0, 0.5])
            cams = {}
            for j, (c, c2e) in enumerate(cam_to_ego.items()):
                s2l = np.linalg.inv(l2e) @ c2e
                rel = "%s/%s/%s.jpg" % (log, c, token)
                cams[c] = {"data_path": rel, "sensor2lidar_rotation": s2l[:3, :3],
                           "sensor2lidar_translation": s2l[:3, 3], "cam_intrinsic": K.copy(), "distortion": np.zeros(5)}
                shutil.copyfile(jpegs[j], os.path.join(blobs, c, token + ".jpg"))
            lidar_rel = "%s/MergedPointCloud/%s.pcd" % (log, token)
            write_pcd(os.path.join(root, "sensor_blobs", "mapped", lidar_rel), 0, k, ascii=False)
            anns = {"gt_boxes": np.array([[30, 0, 0.8, 4.5, 1.9, 1.6, 0.0], [100 - 8 * k, 7, 0.8, 4.5, 1.9, 1.6, math.pi]]),
                    "gt_names": np.array(["vehicle", "vehicle"]),
                    "gt_velocity_3d": np.array([[8.0, 0, 0], [-8.0, 0, 0]]),
                    "instance_tokens": ["inst_lead", "inst_oncoming"], "track_tokens": ["lead_1", "oncoming_1"]}
            e2g = se3(rz(0.0), t)
            frames.append({
                "token": token, "frame_idx": k, "timestamp": 1622700000000000 + L * 10**9 + 500000 * k,
                "log_name": log, "log_token": "log%d" % L, "scene_name": "scene%d" % L,
                "scene_token": "scenetok%d" % L, "map_location": "us-nv-las-vegas-strip",
                "roadblock_ids": route, "vehicle_name": "veh", "can_bus": np.zeros(18),
                "lidar_path": lidar_rel, "lidar2ego_translation": l2e[:3, 3].copy(),
                "lidar2ego_rotation": np.array([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]),
                "ego2global_translation": t, "ego2global_rotation": np.array([1.0, 0.0, 0.0, 0.0]),
                "ego_dynamic_state": [8.0, 0.0, 0.0, 0.0], "traffic_lights": [("2001", False), ("2002", k >= 10)],
                "driving_command": np.array([0.0, 1.0, 0.0, 0.0]), "cams": cams, "sample_prev": None,
                "sample_next": None, "ego2global": e2g, "lidar2ego": l2e, "lidar2global": e2g @ l2e, "anns": anns})
        with open(os.path.join(root, "navsim_logs", "mapped", log + ".pkl"), "wb") as f:
            pickle.dump(frames, f)


if __name__ == "__main__":
    if len(sys.argv) not in (5, 6):
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2:5])
    if len(sys.argv) == 6:
        write_map(sys.argv[5])
        write_mapped_logs(sys.argv[1], sys.argv[2:5])
