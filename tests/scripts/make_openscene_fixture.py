#!/usr/bin/python3
"""Writes a small OpenScene v1.1 / NAVSIM layout fixture for tests/scripts/test_navsim_import.cpp.

usage: make_openscene_fixture.py ROOT CAM_L0.jpg CAM_F0.jpg CAM_R0.jpg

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


if __name__ == "__main__":
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2:5])
