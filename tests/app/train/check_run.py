# Checks a run folder's committed pair without our code (zipfile + json + hashlib): RUN/last is a link to
# a last-* folder holding model.ckpt and train.state, every tensor's SHA-256 matches, and both are at the
# same step. Prints "STEP SIGNATURE", where SIGNATURE hashes every tensor digest of both files (the
# weights and the optimiser/RNG state), so two runs compare bit for bit.
# usage: /usr/bin/python3 check_run.py RUN
import hashlib
import json
import os
import sys
import zipfile

run = sys.argv[1]
link = os.path.join(run, "last")
target = os.readlink(link)
assert "/" not in target and target.startswith("last-"), target
sig = hashlib.sha256()
steps = []
for name in ("model.ckpt", "train.state"):
    z = zipfile.ZipFile(os.path.join(run, target, name))
    m = json.loads(z.read("manifest.json"))
    for t in m["tensors"]:
        raw = z.read(t["entry"])
        assert hashlib.sha256(raw).hexdigest() == t["sha256"], (name, t["name"])
        sig.update((t["name"] + t["sha256"]).encode())
    steps.append(m["meta"]["step"] if name == "model.ckpt" else m["step"])
assert steps[0] == steps[1], steps
for f in ("last.ckpt", "last.state"):
    p = os.path.join(run, f)
    assert os.path.realpath(p).startswith(os.path.realpath(os.path.join(run, target))), p
print(steps[0], sig.hexdigest())
