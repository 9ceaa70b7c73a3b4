# Builds the PyTorch mirror with a fixed seed and writes its state_dict, inputs, noise and outputs for the C++ test.
"""Usage: make_reference.py --out DIR [--config tiny] [--seed 1234]

Writes into DIR:
  state_dict.pt  torch.save(model.state_dict(), f) in the default (OrderedDict + _metadata) form
  reference.pt   torch.save(dict_of_tensors, f): inputs, one-step x_t / t / eps, heatmap logits,
                 intermediate encodings and two full DDIM plans (x_T, x0 per step, trajectories)
  meta.json      config name, seeds, plan settings and DDIM timesteps (for the C++ side and humans)

Every weight is re-drawn at O(1) scale after construction (the C++ init zeroes adaLN and the final
layer, which would make eps identically zero and the comparison vacuous), and the BatchNorm running
statistics are random so that eval-mode BatchNorm is really exercised.
"""
import argparse
import json
import math
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import trajdiff_ref as ref  # noqa: E402

# Names of free tensors (positions, learned queries) that are not layer weights.
_EMBEDDINGS = ("pos_emb", "heatmap_queries", "kv_pos", "ego_query", "bev_pos", "qformer_queries",
               "traj_pos")


def randomize(model, gen):
    """Re-draws all parameters and BatchNorm buffers from `gen` at scales that keep activations O(1)."""
    with torch.no_grad():
        for name, p in model.named_parameters():
            leaf = name.rsplit(".", 1)[-1]
            if leaf in _EMBEDDINGS:
                p.copy_(torch.randn(p.shape, generator=gen) * 0.5)
            elif p.dim() >= 2:  # Linear / conv / in_proj weights: std 1/sqrt(fan_in)
                fan_in = p[0].numel()
                p.copy_(torch.randn(p.shape, generator=gen) / math.sqrt(fan_in))
            elif leaf == "weight":  # LayerNorm / BatchNorm gains
                p.copy_(1.0 + 0.1 * torch.randn(p.shape, generator=gen))
            else:  # biases
                p.copy_(0.1 * torch.randn(p.shape, generator=gen))
        for name, b in model.named_buffers():
            leaf = name.rsplit(".", 1)[-1]
            if leaf == "running_mean":
                b.copy_(0.1 * torch.randn(b.shape, generator=gen))
            elif leaf == "running_var":
                b.copy_(0.5 + 1.5 * torch.rand(b.shape, generator=gen))
            elif leaf == "num_batches_tracked":
                b.fill_(7)


def make_inputs(cfg, batch, gen):
    camera = torch.rand((batch, 3, cfg.cam_height, cfg.cam_width), generator=gen)
    # A sparse-ish LiDAR histogram: most cells empty, some with normalised point counts.
    lidar = torch.rand((batch, 1, cfg.lidar_size, cfg.lidar_size), generator=gen)
    lidar = torch.where(lidar > 0.8, lidar, torch.zeros_like(lidar))
    status = torch.zeros((batch, 8))
    for b in range(batch):
        status[b, b % 4] = 1.0  # driving command one-hot
    status[:, 4:] = torch.randn((batch, 4), generator=gen) * torch.tensor([5.0, 0.5, 1.0, 0.3])
    return camera, lidar, status


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--config", default="tiny")
    ap.add_argument("--seed", type=int, default=1234)
    ap.add_argument("--batch", type=int, default=2)
    ap.add_argument("--plan-k", type=int, default=4)
    ap.add_argument("--plan-seed", type=int, default=7)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()

    torch.set_num_threads(args.threads)
    cfg = ref.load_config(args.config)
    torch.manual_seed(args.seed)
    model = ref.TrajDiff(cfg)
    gen = torch.Generator().manual_seed(args.seed)
    randomize(model, gen)
    model.eval()
    os.makedirs(args.out, exist_ok=True)
    torch.save(model.state_dict(), os.path.join(args.out, "state_dict.pt"))  # default form, on purpose

    camera, lidar, status = make_inputs(cfg, args.batch, gen)
    # One denoising step at two very different noise levels (one per scene).
    xt = torch.randn((args.batch, cfg.num_poses, 3), generator=gen)
    t = torch.tensor([950, 437, 10, 0][: args.batch] + [500] * max(0, args.batch - 4), dtype=torch.long)

    out = {"camera": camera, "lidar": lidar, "status": status, "step_xt": xt, "step_t": t}
    plans = [{"name": "plan", "k": args.plan_k, "seed": args.plan_seed, "eta": cfg.diffusion.eta},
             {"name": "plan_eta", "k": 3, "seed": args.plan_seed + 1, "eta": 0.5}]
    with torch.no_grad():
        enc = model.encode(camera, lidar, status)
        for key in ("bev", "ego", "heatmap_logits", "traj_bev", "ego_q", "qbev"):
            if enc[key] is not None:
                out[key] = enc[key]
        out["step_eps"] = model.denoise(xt, t, enc["ego_q"], enc["qbev"])
        # Full plans for scene 0 (the C++ sampler draws the same noise from the same seed).
        ego0 = enc["ego_q"][:1]
        qbev0 = enc["qbev"][:1] if enc["qbev"] is not None else None
        for p in plans:
            r = ref.ddim_sample(model, ego0, qbev0, cfg, p["k"], p["seed"], eta=p["eta"])
            out[p["name"] + "_xT"] = r["x_T"]
            out[p["name"] + "_x0"] = r["x0"]
            out[p["name"] + "_traj"] = r["trajectories"]
            p["timesteps"] = r["timesteps"]
            p["steps"] = len(r["timesteps"])
    torch.save({k: v.contiguous() for k, v in out.items()}, os.path.join(args.out, "reference.pt"))
    meta = {"config": args.config, "seed": args.seed, "batch": args.batch, "plans": plans,
            "torch_version": torch.__version__,
            "parameters": sum(p.numel() for p in model.parameters())}
    with open(os.path.join(args.out, "meta.json"), "w") as f:
        json.dump(meta, f, indent=1)
    print(json.dumps({"out": args.out, "parameters": meta["parameters"],
                      "heatmap_logits_absmax": float(out["heatmap_logits"].abs().max()),
                      "step_eps_absmax": float(out["step_eps"].abs().max())}))


if __name__ == "__main__":
    main()
