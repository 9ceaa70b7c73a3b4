# Reads a TrajDiff v2 checkpoint with the standard library and numpy only (the snippet in docs/model.md),
# verifies every SHA-256 and prints: format, tensor count, and name + float64 sum of each tensor.
# usage: /usr/bin/python3 read_checkpoint.py FILE.ckpt
import hashlib
import json
import sys
import zipfile

import numpy as np

z = zipfile.ZipFile(sys.argv[1])
m = json.loads(z.read("manifest.json"))
weights = {}
for t in m["tensors"]:
    raw = z.read(t["entry"])
    assert hashlib.sha256(raw).hexdigest() == t["sha256"], t["name"]
    dtype = np.dtype(t["dtype"]).newbyteorder("<")  # bfloat16 has no numpy dtype: read it as uint16
    weights[t["name"]] = np.frombuffer(raw, dtype=dtype).reshape(t["shape"])
print(m["format"], len(weights), m["config"]["name"], m["meta"]["step"])
for name, w in weights.items():
    print(name, repr(float(w.astype(np.float64).sum())))
