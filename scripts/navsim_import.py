#!/usr/bin/python3
"""Imports NAVSIM / OpenScene v1.1 logs into the TrajDiff dataset format (docs/data-format.md).

Reads OPENSCENE_ROOT/navsim_logs/<split>/<log>.pkl (pickled lists of 2 Hz frame dicts) and
OPENSCENE_ROOT/sensor_blobs/<split>/... (cameras as JPEG, the merged LiDAR as PCD) and writes
DIR/dataset.json, DIR/splits/*.txt and one DIR/<log>/ folder per log with log.json, the three front
cameras (CAM_L0, CAM_F0, CAM_R0, raw 1920x1080 JPEGs, layout "raw") and lidar/<token>.bin (float32
x, y, z, intensity in the LiDAR frame).

Needs only python3 and numpy (Debian: /usr/bin/python3 with python3-numpy); no navsim install.
With --maps NUPLAN_MAPS_ROOT it also reads each log's nuPlan GeoPackage map (scripts/nuplan_map.py;
python3-shapely and python3-pyproj) and writes the lanes, lane connectors, roadblocks,
intersections and car parks around the ego path, and each frame's traffic-light status.
Field conventions: docs/data-format.md "Importing NAVSIM"; they follow navsim v1.1
(navsim/common/dataloader.py, dataclasses.py) and OpenScene's create_openscene_metadata.py.
The .pkl files are Python pickles: only import logs from a source you trust.

Exit codes: 0 ok, 1 bad input / runtime error, 2 bad usage.
"""

import argparse
import json
import math
import os
import pickle
import re
import shutil
import sys
import time

try:
    import numpy as np
except ImportError:
    sys.stderr.write(
        "navsim_import.py: error: numpy is missing for the interpreter %s.\n"
        "  Run the importer with Debian's /usr/bin/python3 (apt-get install python3-numpy),\n"
        "  or install numpy for this interpreter (pip install numpy).\n" % sys.executable)
    sys.exit(1)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import nuplan_map  # noqa: E402  (scripts/nuplan_map.py: the GeoPackage map reader for --maps)

DATASET_VERSION = 1  # engine/data/dataset.hpp kDatasetVersion
CAMERAS = ("CAM_L0", "CAM_F0", "CAM_R0")  # engine/data/scene.cpp kCameraNames
HISTORY_FRAMES, FUTURE_FRAMES = 4, 10  # NAVSIM SceneFilter defaults (navtrain / navtest)
SCENE_FRAMES = HISTORY_FRAMES + FUTURE_FRAMES
CURRENT_FRAME = HISTORY_FRAMES - 1
COMMANDS = ("left", "forward", "right", "unknown")  # OpenScene driving_command one-hot order
AGENT_TYPES = ("vehicle", "pedestrian", "bicycle", "traffic_cone", "barrier", "czone_sign",
               "generic_object")  # OpenScene gt_names
SPLITS = ("train", "val", "test")
TOKEN_RE = re.compile(r"^[0-9a-f]{16}$")
INT32_MAX = 2**31 - 1
# Roadblock ids that are not decimal integers get ids from here up (our format stores ints).
FALLBACK_ROADBLOCK_BASE = 1 << 30


class InputFailure(Exception):
    """Bad input: the message names the file and the problem."""

    def __init__(self, file, problem):
        super().__init__("%s: %s" % (file, problem))


def r4(v):
    """0.1 mm rounding, as the C++ writer (engine/data/dataset.cpp r4)."""
    return round(float(v), 4)


def r8(v):
    return round(float(v), 8)


def wrap_angle(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def quat_to_rot(q):
    """Rotation matrix of a (w, x, y, z) quaternion (pyquaternion order, as OpenScene stores it)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 0 or not math.isfinite(n):
        raise ValueError("not a valid quaternion")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_yaw(q):
    """Yaw of a (w, x, y, z) quaternion (pyquaternion yaw_pitch_roll[0], what NAVSIM uses)."""
    w, x, y, z = (float(v) for v in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def se3(rot, trans):
    m = np.eye(4)
    m[:3, :3] = rot
    m[:3, 3] = np.asarray(trans, dtype=np.float64).reshape(3)
    return m


# ---- field access with file + field path in every error ------------------------------------------

class Fields:
    def __init__(self, obj, file, path):
        self.obj, self.file, self.path = obj, file, path

    def fail(self, problem, key=None):
        p = self.path if key is None else ("%s.%s" % (self.path, key) if self.path else key)
        raise InputFailure(self.file, "field '%s': %s" % (p, problem))

    def get(self, key):
        if not isinstance(self.obj, dict):
            self.fail("expected a dict")
        if key not in self.obj:
            self.fail("missing", key)
        return self.obj[key]

    def sub(self, key):
        return Fields(self.get(key), self.file, "%s.%s" % (self.path, key) if self.path else key)

    def array(self, key, shape):
        """A finite float array of the given shape (None = any length in that axis)."""
        v = self.get(key)
        try:
            a = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            self.fail("expected numbers", key)
        if len(shape) != a.ndim or any(s is not None and s != d for s, d in zip(shape, a.shape)):
            want = "x".join("N" if s is None else str(s) for s in shape)
            self.fail("expected shape %s, got %s" % (want, "x".join(map(str, a.shape)) or "scalar"), key)
        return a

    def finite(self, key, shape):
        a = self.array(key, shape)
        if not np.all(np.isfinite(a)):
            self.fail("contains a non-finite value", key)
        return a

    def string(self, key):
        v = self.get(key)
        if not isinstance(v, str):
            self.fail("expected a string", key)
        return v


# ---- sensors ------------------------------------------------------------------------------------

PCD_DTYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("I", 1): "<i1", ("I", 2): "<i2", ("I", 4): "<i4",
              ("I", 8): "<i8", ("U", 1): "<u1", ("U", 2): "<u2", ("U", 4): "<u4", ("U", 8): "<u8"}


def read_pcd(path):
    """PCD (ascii / binary) -> (N, 4) float32 x, y, z, intensity and the number of non-finite points
    dropped. Same rules as the C++ reader engine/data/pcd.hpp: x, y, z required, intensity optional
    (0 when absent), COUNT > 1 takes the first element, bytes after the last binary record ignored."""
    with open(path, "rb") as f:
        data = f.read()
    kv, pos = {}, 0
    while True:
        if pos >= len(data):
            raise InputFailure(path, "PCD header 'DATA': missing (not a PCD file, or truncated header)")
        eol = data.find(b"\n", pos)
        eol = len(data) if eol < 0 else eol
        line = data[pos:eol].decode("ascii", "replace").strip()
        pos = eol + 1
        if not line or line.startswith("#"):
            continue
        words = line.split()
        key = words[0].upper()
        if key not in ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT",
                       "POINTS", "DATA"):
            raise InputFailure(path, "PCD header '%s': unknown header keyword" % words[0])
        kv[key] = words[1:]
        if key == "DATA":
            break
    for k in ("FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT"):
        if k not in kv:
            raise InputFailure(path, "PCD header '%s': missing" % k)
    names = kv["FIELDS"]
    counts = kv.get("COUNT", ["1"] * len(names))
    for k, v in (("SIZE", kv["SIZE"]), ("TYPE", kv["TYPE"]), ("COUNT", counts)):
        if len(v) != len(names):
            raise InputFailure(path, "PCD header '%s': %d values for %d FIELDS" % (k, len(v), len(names)))
    try:
        sizes, counts = [int(s) for s in kv["SIZE"]], [int(c) for c in counts]
        width, height = int(kv["WIDTH"][0]), int(kv["HEIGHT"][0])
        points = int(kv["POINTS"][0]) if "POINTS" in kv else width * height
    except (ValueError, IndexError):
        raise InputFailure(path, "PCD header: SIZE, COUNT, WIDTH, HEIGHT and POINTS must be integers")
    if points != width * height:
        raise InputFailure(path, "PCD header 'POINTS': %d is not WIDTH * HEIGHT = %d" % (points, width * height))
    fields = []
    for name, size, typ, count in zip(names, sizes, kv["TYPE"], counts):
        dt = PCD_DTYPES.get((typ.upper(), size))
        if dt is None:
            raise InputFailure(path, "PCD header 'TYPE': field '%s': TYPE %s with SIZE %d is not supported"
                               % (name, typ, size))
        if count < 1:
            raise InputFailure(path, "PCD header 'COUNT': field '%s': count must be at least 1" % name)
        fields.append((name, dt, count))
    for req in ("x", "y", "z"):
        if req not in names:
            raise InputFailure(path, "PCD header 'FIELDS': no field '%s' (x, y and z are required)" % req)
    encoding = (kv["DATA"] or [""])[0]
    out = np.zeros((points, 4), dtype=np.float64)
    if encoding == "binary":
        dtype = np.dtype([(n, d, (c,)) if c > 1 else (n, d) for n, d, c in fields])
        need = dtype.itemsize * points
        if len(data) - pos < need:
            raise InputFailure(path, "PCD data truncated: POINTS %d x %d bytes per record needs %d bytes, the "
                               "file has %d" % (points, dtype.itemsize, need, len(data) - pos))
        rec = np.frombuffer(data, dtype=dtype, count=points, offset=pos)
        for col, name in enumerate(("x", "y", "z", "intensity")):
            if name in names:
                v = rec[name]
                out[:, col] = v[:, 0] if v.ndim == 2 else v
    elif encoding == "ascii":
        per_line = sum(counts)
        first = np.cumsum([0] + counts[:-1])
        rows = [ln.split() for ln in data[pos:].decode("ascii", "replace").splitlines() if ln.strip()]
        if len(rows) != points:
            raise InputFailure(path, "PCD data: POINTS %d but %d records" % (points, len(rows)))
        for i, row in enumerate(rows):
            if len(row) != per_line:
                raise InputFailure(path, "PCD data record %d: expected %d values, got %d" % (i + 1, per_line, len(row)))
        try:
            vals = np.array(rows, dtype=np.float64).reshape(points, per_line)
        except ValueError:
            raise InputFailure(path, "PCD data: a value is not a number")
        for col, name in enumerate(("x", "y", "z", "intensity")):
            if name in names:
                out[:, col] = vals[:, first[names.index(name)]] if points else 0
    elif encoding == "binary_compressed":
        raise InputFailure(path, "PCD header 'DATA': binary_compressed is not supported (convert to binary)")
    else:
        raise InputFailure(path, "PCD header 'DATA': '%s' is not ascii or binary" % encoding)
    keep = np.all(np.isfinite(out[:, :3]), axis=1)
    out = out[keep]
    out[~np.isfinite(out[:, 3]), 3] = 0.0
    return out.astype(np.float32), int(points - keep.sum())


def jpeg_size(path):
    """(width, height) from a JPEG's SOF marker, or None (no PIL needed)."""
    try:
        with open(path, "rb") as f:
            d = f.read()
    except OSError:
        return None
    if d[:2] != b"\xff\xd8":
        return None
    i = 2
    while i + 9 <= len(d):
        if d[i] != 0xFF:
            i += 1
            continue
        marker = d[i + 1]
        if marker == 0xFF:
            i += 1
            continue
        if marker in (0x01, 0xD8) or 0xD0 <= marker <= 0xD7:
            i += 2
            continue
        length = int.from_bytes(d[i + 2:i + 4], "big")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            return int.from_bytes(d[i + 7:i + 9], "big"), int.from_bytes(d[i + 5:i + 7], "big")
        i += 2 + length
    return None


# ---- atomic output --------------------------------------------------------------------------------

def tmp_name(path):
    return "%s.tmp%d" % (path, os.getpid())


def write_atomic(path, data):
    tmp = tmp_name(path)
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def place_file(src, dst, mode):
    """Copies / hard-links / symlinks src to dst through a temporary name."""
    tmp = tmp_name(dst)
    if os.path.lexists(tmp):
        os.remove(tmp)
    if mode == "copy":
        shutil.copyfile(src, tmp)
    elif mode == "hardlink":
        os.link(src, tmp)
    else:
        os.symlink(os.path.abspath(src), tmp)
    os.replace(tmp, dst)


def dump_json(obj):
    # allow_nan=False: the C++ reader rejects NaN, so fail here instead of writing a broken file.
    return (json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n").encode()


# ---- one log --------------------------------------------------------------------------------------

class Stats:
    def __init__(self):
        self.warnings = {}
        self.points = 0
        self.dropped_points = 0

    def warn(self, kind, detail):
        n = self.warnings.get(kind, 0)
        self.warnings[kind] = n + 1
        if n < 3:
            sys.stderr.write("navsim_import.py: warning: %s: %s\n" % (kind, detail))
        elif n == 3:
            sys.stderr.write("navsim_import.py: warning: %s: more of these, counted in the summary\n" % kind)


class Roadblocks:
    """OpenScene roadblock ids are strings (nuPlan map ids are decimal); ours are ints."""

    def __init__(self):
        self.fallback = {}

    def id(self, s):
        s = str(s)
        if s.isdigit() and int(s) <= INT32_MAX and int(s) < FALLBACK_ROADBLOCK_BASE:
            return int(s)
        if s not in self.fallback:
            self.fallback[s] = FALLBACK_ROADBLOCK_BASE + len(self.fallback)
        return self.fallback[s]


def load_pickle(path):
    try:
        with open(path, "rb") as f:
            frames = pickle.load(f)
    except OSError as e:
        raise InputFailure(path, "cannot read: %s" % e.strerror)
    except Exception as e:  # a corrupt pickle raises many types
        raise InputFailure(path, "not a readable pickle (%s: %s)" % (type(e).__name__, e))
    if not isinstance(frames, list) or not all(isinstance(f, dict) for f in frames):
        raise InputFailure(path, "expected a pickled list of frame dicts (OpenScene navsim_logs format)")
    return frames


def camera_calibration(frames, pkl, sensor_root, name, l2e, stats):
    """Our CameraCalibration of one camera: raw K, cam_to_ego = lidar2ego * sensor2lidar. The first
    frame that has the camera gives it; later frames are only checked (our format has one per log)."""
    calib = None
    for i, fr in enumerate(frames):
        cams = Fields(fr, pkl, "frames[%d]" % i).sub("cams")
        if not isinstance(cams.obj, dict) or name not in cams.obj:
            continue
        c = cams.sub(name)
        K = c.finite("cam_intrinsic", (3, 3))
        s2l = se3(c.finite("sensor2lidar_rotation", (3, 3)), c.finite("sensor2lidar_translation", (3,)))
        c2e = l2e @ s2l
        if calib is None:
            size = jpeg_size(os.path.join(sensor_root, c.string("data_path")))
            if size is None:
                stats.warn("camera size", "%s: %s has no readable JPEG in frame %d; assuming 1920x1080"
                           % (pkl, name, i))
                size = (1920, 1080)
            dist = c.get("distortion") if "distortion" in c.obj else None
            if dist is not None and np.any(np.abs(np.asarray(dist, dtype=np.float64)) > 1e-9):
                stats.warn("distortion", "%s: %s has non-zero distortion; stored as a pinhole K only"
                           % (pkl, name))
            calib = {"name": name, "width": int(size[0]), "height": int(size[1]),
                     "K": [r8(v) for v in K.reshape(-1)], "cam_to_ego": [r8(v) for v in c2e.reshape(-1)],
                     "layout": "raw"}
        elif (np.max(np.abs(np.asarray(calib["K"]) - K.reshape(-1))) > 1e-3 or
              np.max(np.abs(np.asarray(calib["cam_to_ego"]) - c2e.reshape(-1))) > 1e-4):
            stats.warn("calibration changes", "%s: %s calibration in frame %d differs from the first; "
                       "the first is kept" % (pkl, name, i))
    if calib is None:
        raise InputFailure(pkl, "no frame has camera %s (field 'frames[*].cams.%s')" % (name, name))
    return calib


def convert_log(pkl, sensor_root, out_dir, log_name, args, stats, roadblocks, seen_tokens, maps):
    frames = load_pickle(pkl)
    if not frames:
        raise InputFailure(pkl, "the log has no frames")
    log_dir = os.path.join(out_dir, log_name)
    for sub in ["lidar"] + ["cams/" + c for c in CAMERAS]:
        os.makedirs(os.path.join(log_dir, sub), exist_ok=True)

    f0 = Fields(frames[0], pkl, "frames[0]")
    l2e = se3(quat_to_rot(f0.finite("lidar2ego_rotation", (4,))), f0.finite("lidar2ego_translation", (3,)))
    cameras = [camera_calibration(frames, pkl, sensor_root, c, l2e, stats) for c in CAMERAS]
    map_name = frames[0].get("map_location", "") or ""

    out_frames, last_ts = [], None
    raw_routes, raw_lights = [], []
    for i, fr in enumerate(frames):
        F = Fields(fr, pkl, "frames[%d]" % i)
        token = F.string("token")
        if not TOKEN_RE.match(token):
            F.fail("'%s' is not a 16-hex lidar_pc token" % token, "token")
        if token in seen_tokens:
            F.fail("token %s also appears in %s" % (token, seen_tokens[token]), "token")
        seen_tokens[token] = pkl
        ts = F.get("timestamp")
        if not isinstance(ts, (int, np.integer)) or isinstance(ts, bool):
            F.fail("expected an integer (microseconds)", "timestamp")
        ts = int(ts)
        if last_ts is not None and ts <= last_ts:
            F.fail("timestamps must increase (frames in time order)", "timestamp")
        last_ts = ts
        if "log_name" in fr and fr["log_name"] != log_name:
            F.fail("'%s' does not match the file name" % fr["log_name"], "log_name")
        # Ego: ego2global is the rear axle (nuPlan's ego frame origin); pose = (x, y, yaw).
        t = F.finite("ego2global_translation", (3,))
        q = F.finite("ego2global_rotation", (4,))
        try:
            yaw = quat_yaw(q)
            quat_to_rot(q)
        except ValueError:
            F.fail("not a valid quaternion", "ego2global_rotation")
        dyn = F.finite("ego_dynamic_state", (None,))
        if dyn.shape[0] < 4:
            F.fail("expected [vx, vy, ax, ay]", "ego_dynamic_state")
        cmd = F.finite("driving_command", (4,))
        command = COMMANDS[int(np.argmax(cmd))] if np.max(cmd) > 0 else "unknown"
        ego = {"x": r4(t[0]), "y": r4(t[1]), "heading": r4(yaw), "vx": r4(dyn[0]), "vy": r4(dyn[1]),
               "ax": r4(dyn[2]), "ay": r4(dyn[3]), "command": command}

        # Sensors: a missing or broken file keeps the frame (history and targets stay intact) but
        # leaves the sensor file absent, so the reader drops the scenes that need it with a warning.
        cam_files = {}
        cams = F.get("cams")
        for c in CAMERAS:
            rel = "cams/%s/%s.jpg" % (c, token)
            cam_files[c] = rel
            src = None
            if isinstance(cams, dict) and c in cams and isinstance(cams[c], dict) and "data_path" in cams[c]:
                src = os.path.join(sensor_root, str(cams[c]["data_path"]))
            if src is None or not os.path.isfile(src):
                stats.warn("missing camera", "%s frame %d %s: %s" % (pkl, i, c, src or "no data_path"))
                continue
            place_file(src, os.path.join(log_dir, rel), args.link)
        lidar_rel = "lidar/%s.bin" % token
        lidar_path = F.get("lidar_path")  # NAVSIM allows None (no sweep for this frame)
        if lidar_path is not None and not isinstance(lidar_path, str):
            F.fail("expected a string or None", "lidar_path")
        lidar_src = os.path.join(sensor_root, lidar_path) if lidar_path else None
        if lidar_src is None or not os.path.isfile(lidar_src):
            stats.warn("missing lidar", "%s frame %d: %s" % (pkl, i, lidar_src or "lidar_path is None"))
        else:
            try:
                pts, dropped = read_pcd(lidar_src)
                stats.points += pts.shape[0]
                stats.dropped_points += dropped
                write_atomic(os.path.join(log_dir, lidar_rel), np.ascontiguousarray(pts).tobytes())
            except InputFailure as e:
                stats.warn("broken lidar", str(e))

        # Annotations: ego-frame boxes (x, y, z, l, w, h, yaw - ego_yaw) -> global box centres.
        agents = []
        anns = F.sub("anns")
        boxes = anns.array("gt_boxes", (None, 7)) if np.size(anns.get("gt_boxes")) else np.zeros((0, 7))
        n = boxes.shape[0]
        names = list(anns.get("gt_names"))
        tracks = list(anns.get("track_tokens"))
        vel = anns.array("gt_velocity_3d", (None, 3)) if n else np.zeros((0, 3))
        for key, seq in (("gt_names", names), ("track_tokens", tracks), ("gt_velocity_3d", vel)):
            if len(seq) != n:
                anns.fail("%d entries for %d gt_boxes" % (len(seq), n), key)
        c, s = math.cos(yaw), math.sin(yaw)
        for k in range(n):
            bx, by, _, length, width, height, byaw = (float(v) for v in boxes[k])
            name = str(names[k])
            if name not in AGENT_TYPES:
                stats.warn("unknown object type", "%s frame %d box %d: '%s' skipped" % (pkl, i, k, name))
                continue
            if not all(math.isfinite(v) for v in (bx, by, byaw, length, width, height)):
                stats.warn("non-finite box", "%s frame %d box %d skipped" % (pkl, i, k))
                continue
            if length <= 0 or width <= 0 or height <= 0:
                stats.warn("empty box", "%s frame %d box %d has a non-positive size; skipped" % (pkl, i, k))
                continue
            vx, vy = float(vel[k][0]), float(vel[k][1])
            if not (math.isfinite(vx) and math.isfinite(vy)):
                stats.warn("non-finite velocity", "%s frame %d box %d: velocity set to 0" % (pkl, i, k))
                vx = vy = 0.0
            # NAVSIM treats gt_velocity_3d as ego-frame and rotates it by the ego heading.
            agents.append({"track": str(tracks[k]), "type": name,
                           "x": r4(t[0] + c * bx - s * by), "y": r4(t[1] + s * bx + c * by),
                           "heading": r4(wrap_angle(byaw + yaw)),
                           "length": r4(length), "width": r4(width), "height": r4(height),
                           "vx": r4(c * vx - s * vy), "vy": r4(s * vx + c * vy)})
        route_ids = F.get("roadblock_ids")
        raw_routes.append([str(r) for r in (route_ids if route_ids is not None else [])])
        lights = fr.get("traffic_lights") or []
        if not isinstance(lights, (list, tuple)):
            F.fail("expected a list of (lane_connector_id, is_red)", "traffic_lights")
        raw_lights.append(lights)
        out_frames.append({"token": token, "timestamp_us": ts, "ego": ego, "cams": cam_files,
                           "lidar": lidar_rel,
                           "annotations": {"route_roadblocks": [], "agents": agents}})

    # The map: NAVSIM logs carry none (it lives in the nuPlan maps); --maps reads it from there.
    log_map = {"lanes": [], "drivable": [], "curbs": []}
    roadblock_id = connector_id = None
    if args.maps:
        location = str(map_name)
        if not location:
            raise InputFailure(pkl, "field 'frames[0].map_location': empty, cannot pick a nuPlan map")
        if location not in maps:
            try:
                maps[location] = nuplan_map.NuplanMap(args.maps, args.map_version, location)
            except nuplan_map.MapFailure as e:
                raise InputFailure(pkl, "map '%s': %s" % (location, e))
        path_xy = [(f["ego"]["x"], f["ego"]["y"]) for f in out_frames]
        try:
            log_map, roadblock_id, connector_id = nuplan_map.log_map(maps[location], path_xy, args.map_margin,
                                                                     r4, stats)
        except nuplan_map.MapFailure as e:
            raise InputFailure(pkl, "map '%s': %s" % (location, e))
    for i, fr in enumerate(out_frames):
        route = []
        for r in raw_routes[i]:
            v = roadblock_id(r) if roadblock_id else None
            route.append(v if v is not None and 0 <= v <= INT32_MAX else roadblocks.id(r))
        fr["annotations"]["route_roadblocks"] = route
        # nuPlan / OpenScene traffic_lights: (lane_connector_id, is_red) per frame; NAVSIM's PDM-Closed
        # acts on the red ones (pdm_observation._get_traffic_light_geometries).
        lights = []
        for k, entry in enumerate(raw_lights[i]):
            try:
                lc, red = entry[0], entry[1]
                lc_id = connector_id(lc) if connector_id else int(str(lc))
            except (TypeError, ValueError, IndexError):
                lc_id = None
            if lc_id is None or not 0 <= lc_id <= INT32_MAX:
                stats.warn("traffic light", "%s frame %d entry %d: %r is not (lane_connector_id, is_red); "
                           "skipped" % (pkl, i, k, entry))
                continue
            lights.append({"lane_connector": lc_id, "status": "red" if bool(red) else "green"})
        if lights:
            fr["annotations"]["traffic_lights"] = lights

    log = {"version": DATASET_VERSION, "name": log_name, "map_name": str(map_name), "scenario": "",
           "cameras": cameras, "lidar_to_ego": [r8(v) for v in l2e.reshape(-1)],
           "map": log_map, "frames": out_frames}
    write_atomic(os.path.join(log_dir, "log.json"), dump_json(log))  # last: marks the log finished
    return log


def scene_summary(log):
    """Scene tokens (NAVSIM sliding window, frame_interval 1, has_route) and command counts."""
    fr = log["frames"]
    tokens, commands = [], {}
    for first in range(0, len(fr) - SCENE_FRAMES + 1):
        cur = fr[first + CURRENT_FRAME]
        if not cur["annotations"]["route_roadblocks"]:
            continue
        tokens.append(cur["token"])
        key = "command_" + cur["ego"]["command"]
        commands[key] = commands.get(key, 0) + 1
    return tokens, commands


def read_token_filter(path):
    """Any 16-hex words in the file: a plain list or a NAVSIM train_test_split yaml (tokens: - ...)."""
    try:
        with open(path, "r", errors="replace") as f:
            return set(re.findall(r"\b[0-9a-f]{16}\b", f.read()))
    except OSError as e:
        raise InputFailure(path, "cannot read: %s" % e.strerror)


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="navsim_import.py",
        description="Convert NAVSIM / OpenScene v1.1 logs (navsim_logs + sensor_blobs) to a TrajDiff dataset.")
    p.add_argument("--root", required=True, help="OPENSCENE_DATA_ROOT (holds navsim_logs/ and sensor_blobs/)")
    p.add_argument("--split", action="append", required=True, metavar="NAME[:DEST]",
                   help="an OpenScene split folder (mini, trainval, test, ...) and the split it goes to "
                        "(train|val|test; default test if NAME contains 'test', else train). Repeatable.")
    p.add_argument("--out", required=True, help="output dataset folder")
    p.add_argument("--preset", default="paper", choices=("paper", "small", "tiny"),
                   help="sensor preset recorded in dataset.json (default paper)")
    p.add_argument("--val-fraction", type=float, default=0.0,
                   help="move this fraction of the train-bound logs (the last ones by name) to val")
    p.add_argument("--tokens", help="keep only these scene tokens in the split files (a text file or a "
                                    "NAVSIM train_test_split yaml such as navtrain.yaml)")
    p.add_argument("--max-logs", type=int, default=0, help="import at most N logs per split (0 = all)")
    p.add_argument("--sensor-root", help="sensor_blobs/<split> folder to use instead of ROOT/sensor_blobs/<split>"
                                         " (only with one --split)")
    p.add_argument("--link", default="copy", choices=("copy", "hardlink", "symlink"),
                   help="how camera JPEGs reach the dataset (default copy)")
    p.add_argument("--maps", metavar="NUPLAN_MAPS_ROOT",
                   help="nuPlan maps root (holds nuplan-maps-v1.0.json and <location>/<version>/map.gpkg): "
                        "writes each log's lanes, lane connectors, roadblocks, intersections and car parks "
                        "around the ego path, so the logs can be PDM-scored")
    p.add_argument("--map-version", default="nuplan-maps-v1.0", help="map version file name (default "
                                                                     "nuplan-maps-v1.0)")
    p.add_argument("--map-margin", type=float, default=120.0,
                   help="metres of map kept around the ego path (default 120; NAVSIM reads 100 m around "
                        "the ego and PDM-Closed plans up to ~80 m ahead)")
    p.add_argument("--resume", action="store_true",
                   help="keep logs whose log.json already exists from an earlier run")
    a = p.parse_args(argv)
    a.split_map = []
    for s in a.split:
        name, _, dest = s.partition(":")
        dest = dest or ("test" if "test" in name else "train")
        if not name or dest not in SPLITS:
            p.error("--split %s: expected NAME[:train|val|test]" % s)
        a.split_map.append((name, dest))
    if not 0.0 <= a.val_fraction < 1.0:
        p.error("--val-fraction must be in [0, 1)")
    if a.sensor_root and len(a.split_map) != 1:
        p.error("--sensor-root needs exactly one --split")
    if a.max_logs < 0:
        p.error("--max-logs must be >= 0")
    if a.maps and not os.path.isdir(a.maps):
        p.error("--maps %s: not a folder" % a.maps)
    if not a.map_margin > 0:
        p.error("--map-margin must be > 0")
    return a


def run(args):
    plan = []  # (pkl, sensor_root, log_name, dest split)
    for name, dest in args.split_map:
        log_dir = os.path.join(args.root, "navsim_logs", name)
        if not os.path.isdir(log_dir):
            raise InputFailure(log_dir, "missing (expected OPENSCENE_ROOT/navsim_logs/<split>/*.pkl)")
        pkls = sorted(f for f in os.listdir(log_dir) if f.endswith(".pkl"))
        if not pkls:
            raise InputFailure(log_dir, "no .pkl logs")
        if args.max_logs:
            pkls = pkls[:args.max_logs]
        sensor_root = args.sensor_root or os.path.join(args.root, "sensor_blobs", name)
        if not os.path.isdir(sensor_root):
            raise InputFailure(sensor_root, "missing (expected OPENSCENE_ROOT/sensor_blobs/<split>/)")
        entries = [(os.path.join(log_dir, f), sensor_root, f[:-4], dest) for f in pkls]
        if dest == "train" and args.val_fraction > 0:
            n_val = int(round(args.val_fraction * len(entries)))
            entries = entries[:len(entries) - n_val] + [e[:3] + ("val",) for e in entries[len(entries) - n_val:]]
        plan.extend(entries)
    names = [e[2] for e in plan]
    if len(set(names)) != len(names):
        raise InputFailure(args.root, "the same log name appears in two splits")
    token_filter = read_token_filter(args.tokens) if args.tokens else None

    os.makedirs(os.path.join(args.out, "splits"), exist_ok=True)
    stats, roadblocks, seen, maps = Stats(), Roadblocks(), {}, {}
    split_logs = {s: [] for s in SPLITS}
    split_tokens = {s: [] for s in SPLITS}
    mix = {}
    start = time.time()
    for idx, (pkl, sensor_root, log_name, dest) in enumerate(plan):
        log = None
        path = os.path.join(args.out, log_name, "log.json")
        if args.resume and os.path.isfile(path):
            try:
                with open(path, "rb") as f:
                    log = json.loads(f.read())
                for fr in log["frames"]:
                    seen[fr["token"]] = pkl
            except (ValueError, KeyError, TypeError):
                log = None
        if log is None:
            log = convert_log(pkl, sensor_root, args.out, log_name, args, stats, roadblocks, seen, maps)
        tokens, commands = scene_summary(log)
        if token_filter is not None:
            tokens = [t for t in tokens if t in token_filter]
        split_logs[dest].append(log_name)
        split_tokens[dest].extend(tokens)
        m = mix.setdefault(dest, {"logs": 0, "scenes": 0, "log_scenarios": {}, "scene_tags": {}})
        m["logs"] += 1
        m["scenes"] += len(tokens)
        m["log_scenarios"]["navsim"] = m["log_scenarios"].get("navsim", 0) + 1
        for k, v in commands.items():
            m["scene_tags"][k] = m["scene_tags"].get(k, 0) + v
        done = idx + 1
        eta = (time.time() - start) / done * (len(plan) - done)
        sys.stderr.write("[%d/%d] %s -> %s: %d frames, %d scenes (ETA %.0f s)\n"
                         % (done, len(plan), log_name, dest, len(log["frames"]), len(tokens), eta))

    for s in SPLITS:
        write_atomic(os.path.join(args.out, "splits", s + ".txt"), "".join(t + "\n" for t in split_tokens[s]).encode())
    info = {"version": DATASET_VERSION, "seed": 0, "preset": args.preset,
            "settings": {"source": "navsim_import", "has_map": bool(args.maps),
                         "map_version": args.map_version if args.maps else "",
                         "navsim_splits": {n: d for n, d in args.split_map},
                         "val_fraction": args.val_fraction,
                         "token_filter": os.path.basename(args.tokens) if args.tokens else "",
                         "camera_layout": "raw", "lidar": "MergedPointCloud, lidar frame"},
            "logs": [e[2] for e in plan], "splits": split_logs, "scenario_mix": mix}
    write_atomic(os.path.join(args.out, "dataset.json"), (json.dumps(info, indent=1, sort_keys=True) + "\n").encode())

    print("dataset %s: %d logs imported from %s (%s)"
          % (args.out, len(plan), args.root,
             "maps from %s" % args.maps if args.maps else "no map polygons: see docs/data-format.md"))
    for s in SPLITS:
        print("  %s: %d logs, %d scenes" % (s, len(split_logs[s]), len(split_tokens[s])))
    if token_filter is not None:
        found = sum(len(v) for v in split_tokens.values())
        print("  token filter: %d of %d listed tokens found" % (found, len(token_filter)))
    print("  lidar: %d points written, %d non-finite dropped" % (stats.points, stats.dropped_points))
    for k in sorted(stats.warnings):
        print("  warnings: %s x%d" % (k, stats.warnings[k]))
    return 0


def main(argv):
    args = parse_args(argv)
    try:
        return run(args)
    except InputFailure as e:
        sys.stderr.write("navsim_import.py: error: %s\n" % e)
        return 1
    except OSError as e:
        sys.stderr.write("navsim_import.py: error: %s: %s\n" % (e.filename or "", e.strerror))
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
