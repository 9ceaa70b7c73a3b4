# Times the PyTorch mirror (tests/reference/trajdiff_ref.py) for comparison with the C++ engine; prints JSON.
"""Usage: /usr/bin/python3 tests/bench/reference/bench_reference.py [--configs small,paper] [--threads 2]

Measures, per config, with B = 1 scene under torch.inference_mode():
  encode       scene encoder (backbone + status MLP + TrajBEV + G_EB + Q-former), once per plan
  dit_step_k1  one TB-DiT denoising step, K = 1
  dit_step_k10 one TB-DiT denoising step, K = 10 rollouts as one batch
  plan_k1      encode + the full DDIM plan (sample_steps, 20 in the presets), K = 1
  plan_k10     the same with K = 10
Each is run `--warmup` times, then repeated until `--min-time` seconds or `--max-reps` runs have passed
(at least `--min-reps`); the median, mean and min in milliseconds are reported.
Use the same --threads as the C++ benchmark (its ctest environment sets OMP_NUM_THREADS=2).
"""
import argparse
import json
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "reference"))
import trajdiff_ref as ref  # noqa: E402


def timeit(fn, warmup, min_time, min_reps, max_reps):
    for _ in range(warmup):
        fn()
    times = []
    start = time.perf_counter()
    while len(times) < max_reps and (len(times) < min_reps or time.perf_counter() - start < min_time):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return {"median_ms": statistics.median(times), "mean_ms": statistics.fmean(times),
            "min_ms": min(times), "reps": len(times)}


def bench_config(name, args):
    cfg = ref.load_config(name)
    torch.manual_seed(0)
    model = ref.TrajDiff(cfg).eval()
    gen = torch.Generator().manual_seed(0)
    camera = torch.rand((1, 3, cfg.cam_height, cfg.cam_width), generator=gen)
    lidar = torch.rand((1, 1, cfg.lidar_size, cfg.lidar_size), generator=gen)
    status = torch.zeros((1, 8))
    status[0, 1] = 1.0
    status[0, 4] = 8.0
    out = {"config": name, "parameters": sum(p.numel() for p in model.parameters()),
           "sample_steps": cfg.diffusion.sample_steps}
    t = lambda **kw: timeit(warmup=args.warmup, min_time=args.min_time, min_reps=args.min_reps,  # noqa
                            max_reps=args.max_reps, **kw)
    with torch.inference_mode():
        enc = model.encode(camera, lidar, status)
        out["encode"] = t(fn=lambda: model.encode(camera, lidar, status))
        for k in (1, 10):
            ego = enc["ego_q"].repeat_interleave(k, 0)
            qbev = enc["qbev"].repeat_interleave(k, 0) if enc["qbev"] is not None else None
            xt = torch.randn((k, cfg.num_poses, 3), generator=gen)
            tt = torch.full((k,), 500, dtype=torch.long)
            out[f"dit_step_k{k}"] = t(fn=lambda: model.denoise(xt, tt, ego, qbev))
        for k in (1, 10):
            def plan():
                e = model.encode(camera, lidar, status)
                return ref.ddim_sample(model, e["ego_q"], e["qbev"], cfg, k, seed=0)
            out[f"plan_k{k}"] = t(fn=plan)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--configs", default="small,paper")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--min-time", type=float, default=2.0)
    ap.add_argument("--min-reps", type=int, default=3)
    ap.add_argument("--max-reps", type=int, default=50)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    res = {"torch_version": torch.__version__, "threads": torch.get_num_threads(),
           "results": [bench_config(c, args) for c in args.configs.split(",")]}
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
