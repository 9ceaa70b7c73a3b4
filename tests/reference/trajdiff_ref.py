# PyTorch mirror of the C++ TrajDiff (engine/model, engine/diffusion): same module tree and parameter names.
"""A plain-PyTorch re-implementation of the engine's TrajDiff network and its DDIM sampler.

Every module here has the parameter names of its C++ counterpart (engine/model/*.cpp), so
`torch.save(TrajDiff(cfg).state_dict(), f)` loads into the C++ model with
`td::engine::runtime::loadPythonStateDict`. It reads the same JSON configs (assets/configs/*.json) and
fills missing keys with the defaults of engine/model/config.hpp.

Written from the paper's description and the C++ source, not from any other code base; the numerics
follow the C++ forward step by step (attention as softmax(QK^T/sqrt(d))V with a split in_proj, post-norm
decoder layers, pre-norm GPT blocks, bilinear interpolation with align_corners=False, GELU(tanh) in the
DiT MLP, DiT's sinusoidal timestep embedding with cos first).
"""
import json
import math
import os

import torch
import torch.nn as nn
import torch.nn.functional as F

# ---------------------------------------------------------------------------------------------------
# Configuration (defaults = engine/model/config.hpp).

_DEFAULTS = {
    "name": "custom", "variant": "trajdiff", "cam_width": 1024, "cam_height": 256,
    "lidar_size": 256, "lidar_range": 32.0, "bev_size": 64, "d_model": 256, "status_dim": 8,
    "heatmap_downsample": 4, "heatmap_layers": 2, "heads": 8, "ffn_mult": 4, "ego_bev_layers": 2,
    "qformer_queries": 64, "qformer_layers": 2, "dit_depth": 6, "num_poses": 8,
    "use_trajbev": True, "use_ego_bev": True, "use_bev_cross_attn": True,
    "ego_status_condition": False,  # absent from a config file: off (config.cpp)
}
_BACKBONE_DEFAULTS = {
    "channels": [64, 128, 256, 512], "blocks": [3, 4, 6, 3], "stem": 64, "gpt_layers": 2,
    "gpt_heads": 4, "img_anchor": [8, 32], "lidar_anchor": [8, 8], "dropout": 0.1, "fpn_channels": 64,
}
_DIFFUSION_DEFAULTS = {
    "train_steps": 1000, "schedule": "scaled_linear", "beta_start": 1e-4, "beta_end": 0.02,
    "sample_steps": 20, "eta": 0.0, "clip_sample": 0.0,
}
_NORM_DEFAULTS = {"x": [-1.2, 55.7], "y": [-20.0, 26.0], "heading": [-2.0, 1.9]}


class Config(dict):
    """The JSON config as a dict with attribute access; nested sections are Configs too."""

    def __getattr__(self, key):
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None

    @property
    def heatmap_side(self):
        return self.bev_size // self.heatmap_downsample


def load_config(name_or_path, assets_dir=None):
    """Loads a preset name (tiny, small, paper) or a JSON path; unknown top-level keys are errors."""
    path = name_or_path
    if not os.path.exists(path) and "/" not in path and not path.endswith(".json"):
        if assets_dir is None:
            assets_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "assets")
        path = os.path.join(assets_dir, "configs", name_or_path + ".json")
    with open(path) as f:
        j = json.load(f)
    sections = {"backbone": _BACKBONE_DEFAULTS, "diffusion": _DIFFUSION_DEFAULTS, "norm": _NORM_DEFAULTS}
    for k in j:
        if k not in _DEFAULTS and k not in sections and k != "target":
            raise ValueError(f"{path}: unknown config key '{k}'")
    c = Config(_DEFAULTS)
    c.update({k: v for k, v in j.items() if k in _DEFAULTS})
    for sec, dflt in sections.items():
        s = Config(dflt)
        s.update(j.get(sec, {}))
        c[sec] = s
    if c.variant != "trajdiff":
        raise ValueError(f"{path}: only variant 'trajdiff' is mirrored, got '{c.variant}'")
    return c


# ---------------------------------------------------------------------------------------------------
# Attention (engine/model/attention.cpp).


class MultiheadAttention(nn.Module):
    """Batch-first multi-head attention with torch.nn.MultiheadAttention's parameter names.

    Written out rather than using nn.MultiheadAttention so that the arithmetic is exactly the C++ one
    (its eval-mode fast path fuses the projections differently)."""

    def __init__(self, dim, heads):
        super().__init__()
        assert dim % heads == 0
        self.dim, self.heads = dim, heads
        self.in_proj_weight = nn.Parameter(torch.empty(3 * dim, dim))
        self.in_proj_bias = nn.Parameter(torch.zeros(3 * dim))
        self.out_proj = nn.Linear(dim, dim)
        nn.init.xavier_uniform_(self.in_proj_weight)
        nn.init.zeros_(self.out_proj.bias)

    def forward(self, query, key, value):
        B, Lq, C = query.shape
        Lk = key.shape[1]
        H = self.heads
        d = C // H
        wq, wk, wv = self.in_proj_weight.chunk(3, 0)
        bq, bk, bv = self.in_proj_bias.chunk(3, 0)
        q = F.linear(query, wq, bq).view(B, Lq, H, d).transpose(1, 2)
        k = F.linear(key, wk, bk).view(B, Lk, H, d).transpose(1, 2)
        v = F.linear(value, wv, bv).view(B, Lk, H, d).transpose(1, 2)
        attn = torch.softmax(torch.matmul(q, k.transpose(-2, -1)) * (1.0 / math.sqrt(d)), -1)
        out = torch.matmul(attn, v).transpose(1, 2).reshape(B, Lq, C)
        return self.out_proj(out)


class DecoderLayer(nn.Module):
    """nn.TransformerDecoderLayer semantics: post-norm, ReLU FFN, no dropout (G_H and the Q-former)."""

    def __init__(self, dim, heads, ffn):
        super().__init__()
        self.self_attn = MultiheadAttention(dim, heads)
        self.multihead_attn = MultiheadAttention(dim, heads)
        self.linear1 = nn.Linear(dim, ffn)
        self.linear2 = nn.Linear(ffn, dim)
        self.norm1 = nn.LayerNorm(dim)
        self.norm2 = nn.LayerNorm(dim)
        self.norm3 = nn.LayerNorm(dim)

    def forward(self, x, memory):
        x = self.norm1(x + self.self_attn(x, x, x))
        x = self.norm2(x + self.multihead_attn(x, memory, memory))
        return self.norm3(x + self.linear2(F.relu(self.linear1(x))))


# ---------------------------------------------------------------------------------------------------
# Backbone (engine/model/backbone.cpp).


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride=stride, bias=False),
                                            nn.BatchNorm2d(cout))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return F.relu(y + (self.downsample(x) if self.downsample is not None else x))


class ResNet(nn.Module):
    def __init__(self, cin, b):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, b.stem, 7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(b.stem)
        c = b.stem
        for s in range(4):
            blocks = []
            for i in range(b.blocks[s]):
                blocks.append(BasicBlock(c, b.channels[s], 2 if (i == 0 and s > 0) else 1))
                c = b.channels[s]
            setattr(self, f"layer{s + 1}", nn.Sequential(*blocks))

    def stem(self, x):
        return F.max_pool2d(F.relu(self.bn1(self.conv1(x))), 3, stride=2, padding=1)

    def stage(self, i, x):
        return getattr(self, f"layer{i + 1}")(x)


class GptBlock(nn.Module):
    """Pre-norm self-attention + ReLU MLP (x4)."""

    def __init__(self, dim, heads, dropout):
        super().__init__()
        self.ln1 = nn.LayerNorm(dim)
        self.ln2 = nn.LayerNorm(dim)
        self.attn = MultiheadAttention(dim, heads)
        self.mlp_fc1 = nn.Linear(dim, 4 * dim)
        self.mlp_fc2 = nn.Linear(4 * dim, dim)
        self.drop = nn.Dropout(dropout)

    def forward(self, x):
        h = self.ln1(x)
        y = x + self.drop(self.attn(h, h, h))
        return y + self.drop(self.mlp_fc2(F.relu(self.mlp_fc1(self.ln2(y)))))


class GptFusion(nn.Module):
    def __init__(self, dim, b):
        super().__init__()
        self.img_hw = tuple(b.img_anchor)
        self.lid_hw = tuple(b.lidar_anchor)
        n = self.img_hw[0] * self.img_hw[1] + self.lid_hw[0] * self.lid_hw[1]
        self.pos_emb = nn.Parameter(torch.zeros(1, n, dim))
        self.drop = nn.Dropout(b.dropout)
        self.blocks = nn.ModuleList([GptBlock(dim, b.gpt_heads, b.dropout) for _ in range(b.gpt_layers)])
        self.ln_f = nn.LayerNorm(dim)

    def forward(self, img, lidar):
        B, C = img.shape[:2]
        ni = self.img_hw[0] * self.img_hw[1]
        x = self.drop(torch.cat([img.flatten(2).transpose(1, 2), lidar.flatten(2).transpose(1, 2)], 1)
                      + self.pos_emb)
        for blk in self.blocks:
            x = blk(x)
        x = self.ln_f(x)
        oi = x[:, :ni].transpose(1, 2).reshape(B, C, *self.img_hw)
        ol = x[:, ni:].transpose(1, 2).reshape(B, C, *self.lid_hw)
        return oi, ol


def _resize(x, h, w):
    if x.shape[2] == h and x.shape[3] == w:
        return x
    return F.interpolate(x, size=(h, w), mode="bilinear", align_corners=False)


class TransfuserBackbone(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        b = cfg.backbone
        self.cfg = cfg
        self.image_encoder = ResNet(3, b)
        self.lidar_encoder = ResNet(1, b)
        self.transformers = nn.ModuleList([GptFusion(b.channels[s], b) for s in range(4)])
        c4, fpn, C = b.channels[3], b.fpn_channels, cfg.d_model
        self.c5_conv = nn.Conv2d(c4, fpn, 1)
        self.up_conv5 = nn.Conv2d(fpn, fpn, 3, padding=1)
        self.up_conv4 = nn.Conv2d(fpn, fpn, 3, padding=1)
        self.keyval_conv = nn.Conv2d(c4, C, 1)
        self.bev_proj = nn.Linear(C + fpn, C)
        self.bev_norm = nn.LayerNorm(C)
        self.bev_conv = nn.Conv2d(C, C, 3, padding=1)

    def forward(self, camera, lidar):
        b, S = self.cfg.backbone, self.cfg.bev_size
        xi = self.image_encoder.stem(camera)
        xl = self.lidar_encoder.stem(lidar)
        for s in range(4):
            xi = self.image_encoder.stage(s, xi)
            xl = self.lidar_encoder.stage(s, xl)
            pi = F.adaptive_avg_pool2d(xi, tuple(b.img_anchor))
            pl = F.adaptive_avg_pool2d(xl, tuple(b.lidar_anchor))
            fi, fl = self.transformers[s](pi, pl)
            xi = xi + _resize(fi, xi.shape[2], xi.shape[3])
            xl = xl + _resize(fl, xl.shape[2], xl.shape[3])
        p5 = F.relu(self.c5_conv(xl))
        p4 = F.relu(self.up_conv5(_resize(p5, 2 * p5.shape[2], 2 * p5.shape[3])))
        p3 = F.relu(self.up_conv4(_resize(p4, S, S)))
        kv = _resize(self.keyval_conv(xl), S, S)
        cat = torch.cat([kv, p3], 1).permute(0, 2, 3, 1)
        bev = self.bev_norm(F.relu(self.bev_proj(cat))).permute(0, 3, 1, 2)
        return self.bev_conv(bev)


class StatusEncoder(nn.Module):
    def __init__(self, cin, dim):
        super().__init__()
        self.fc1 = nn.Linear(cin, dim)
        self.fc2 = nn.Linear(dim, dim)

    def forward(self, s):
        return self.fc2(F.relu(self.fc1(s)))


# ---------------------------------------------------------------------------------------------------
# TrajBEV encoder (engine/model/trajbev.cpp), paper Eqs. 1-2.


class TrajBevEncoder(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        C, n, HW = cfg.d_model, cfg.heatmap_side, cfg.bev_size * cfg.bev_size
        self.heatmap_queries = nn.Parameter(torch.randn(n * n, C) * 0.02)
        self.kv_pos = nn.Parameter(torch.randn(HW + 1, C) * 0.02)
        self.layers = nn.ModuleList([DecoderLayer(C, cfg.heads, C * cfg.ffn_mult)
                                     for _ in range(cfg.heatmap_layers)])
        self.up1_conv = nn.Conv2d(C, C // 2, 3, padding=1)
        self.up2_conv = nn.Conv2d(C // 2, C // 4, 3, padding=1)
        self.out_conv = nn.Conv2d(C // 4, 1, 1)
        nn.init.constant_(self.out_conv.bias, -math.log((1 - 0.1) / 0.1))
        self.fuse_conv1 = nn.Conv2d(C + 1, C, 3, padding=1)
        self.fuse_conv2 = nn.Conv2d(C, C, 1)

    def forward(self, bev, ego):
        B, C, H, W = bev.shape
        n = self.cfg.heatmap_side
        kv = torch.cat([bev.flatten(2).transpose(1, 2), ego.unsqueeze(1)], 1) + self.kv_pos  # Eq. 1
        q = self.heatmap_queries.unsqueeze(0).expand(B, -1, -1)
        for layer in self.layers:
            q = layer(q, kv)

        def up(x):
            return F.interpolate(x, scale_factor=(2.0, 2.0), mode="bilinear", align_corners=False)

        x = q.transpose(1, 2).reshape(B, C, n, n)
        x = F.relu(self.up1_conv(up(x)))
        x = F.relu(self.up2_conv(up(x)))
        x = _resize(x, H, W)
        logits = self.out_conv(x)
        fused = self.fuse_conv2(F.relu(self.fuse_conv1(torch.cat([bev, torch.sigmoid(logits)], 1))))  # Eq. 2
        return logits, fused


# ---------------------------------------------------------------------------------------------------
# TB-DiT (engine/model/tb_dit.cpp), paper Eqs. 6-10.


def _plain_norm(dim):
    return nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)


def _modulate(x, shift, scale):
    return x * (1 + scale.unsqueeze(1)) + shift.unsqueeze(1)


def timestep_embedding(t, dim, max_period=10000.0):
    """DiT sinusoidal embedding: [cos(t f_i), sin(t f_i)], f_i = exp(-ln(max_period) i / half)."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(0, half, dtype=torch.float32) / float(half))
    args = t.to(torch.float32).unsqueeze(1) * freqs.unsqueeze(0)
    return torch.cat([torch.cos(args), torch.sin(args)], 1)


class TimestepEmbedder(nn.Module):
    def __init__(self, dim, freq_dim=256):
        super().__init__()
        self.freq_dim = freq_dim
        self.fc1 = nn.Linear(freq_dim, dim)
        self.fc2 = nn.Linear(dim, dim)

    def forward(self, t):
        return self.fc2(F.silu(self.fc1(timestep_embedding(t, self.freq_dim))))


class EgoBevLayer(nn.Module):
    def __init__(self, dim, heads, ffn):
        super().__init__()
        self.cross_attn = MultiheadAttention(dim, heads)
        self.norm1 = nn.LayerNorm(dim)
        self.norm2 = nn.LayerNorm(dim)
        self.linear1 = nn.Linear(dim, ffn)
        self.linear2 = nn.Linear(ffn, dim)

    def forward(self, q, memory):
        q = self.norm1(q + self.cross_attn(q, memory, memory))
        return self.norm2(q + self.linear2(F.relu(self.linear1(q))))


class DitBlock(nn.Module):
    def __init__(self, dim, heads, ffn, cross):
        super().__init__()
        self.norm1, self.norm2, self.norm3 = _plain_norm(dim), _plain_norm(dim), _plain_norm(dim)
        self.self_attn = MultiheadAttention(dim, heads)
        self.cross_attn = MultiheadAttention(dim, heads) if cross else None
        self.mlp_fc1 = nn.Linear(dim, ffn)
        self.mlp_fc2 = nn.Linear(ffn, dim)
        self.adaLN_modulation = nn.Linear(dim, 9 * dim)
        nn.init.zeros_(self.adaLN_modulation.weight)  # adaLN-Zero
        nn.init.zeros_(self.adaLN_modulation.bias)

    def forward(self, z, qbev, c):
        m = self.adaLN_modulation(F.silu(c)).chunk(9, 1)
        h = _modulate(self.norm1(z), m[0], m[1])
        z = z + m[2].unsqueeze(1) * self.self_attn(h, h, h)  # Eq. 8
        if self.cross_attn is not None:
            h = _modulate(self.norm2(z), m[3], m[4])
            z = z + m[5].unsqueeze(1) * self.cross_attn(h, qbev, qbev)  # Eq. 9
        h = _modulate(self.norm3(z), m[6], m[7])
        return z + m[8].unsqueeze(1) * self.mlp_fc2(F.gelu(self.mlp_fc1(h), approximate="tanh"))  # Eq. 10


class TbDit(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        C, HW, ffn = cfg.d_model, cfg.bev_size * cfg.bev_size, cfg.d_model * cfg.ffn_mult
        self.t_embedder = TimestepEmbedder(C)
        self.ego_query = nn.Parameter(torch.randn(1, C) * 0.02)
        if cfg.use_ego_bev or cfg.use_bev_cross_attn:
            self.bev_pos = nn.Parameter(torch.randn(HW + 1, C) * 0.02)
        self.ego_bev = nn.ModuleList([EgoBevLayer(C, cfg.heads, ffn) for _ in range(cfg.ego_bev_layers)]
                                     if cfg.use_ego_bev else [])
        if cfg.use_bev_cross_attn:
            self.qformer_queries = nn.Parameter(torch.randn(cfg.qformer_queries, C) * 0.02)
        self.qformer = nn.ModuleList([DecoderLayer(C, cfg.heads, ffn) for _ in range(cfg.qformer_layers)]
                                     if cfg.use_bev_cross_attn else [])
        self.traj_fc1 = nn.Linear(3, C)
        self.traj_fc2 = nn.Linear(C, C)
        self.traj_pos = nn.Parameter(torch.randn(cfg.num_poses, C) * 0.02)
        self.blocks = nn.ModuleList([DitBlock(C, cfg.heads, ffn, cfg.use_bev_cross_attn)
                                     for _ in range(cfg.dit_depth)])
        self.final_norm = _plain_norm(C)
        self.final_adaLN = nn.Linear(C, 2 * C)
        self.final_linear = nn.Linear(C, 3)
        for p in (self.final_adaLN.weight, self.final_adaLN.bias, self.final_linear.weight,
                  self.final_linear.bias):
            nn.init.zeros_(p)

    def condition(self, traj_bev, ego):
        """Returns (Q̂_ego [B, C], Q_BEV [B, M, C] or None)."""
        cfg = self.cfg
        B = traj_bev.shape[0]
        memory = None
        if cfg.use_ego_bev or cfg.use_bev_cross_attn:
            memory = torch.cat([traj_bev.flatten(2).transpose(1, 2), ego.unsqueeze(1)], 1) + self.bev_pos
        q = self.ego_query.unsqueeze(0).expand(B, 1, -1)
        if cfg.use_ego_bev:
            for layer in self.ego_bev:  # Eq. 6
                q = layer(q, memory)
            ego_q = q.squeeze(1)
            if cfg.ego_status_condition:  # F_ego into the condition as well
                ego_q = ego_q + ego
        else:
            ego_q = q.squeeze(1) + ego
        qbev = None
        if cfg.use_bev_cross_attn:
            qbev = self.qformer_queries.unsqueeze(0).expand(B, -1, -1)
            for layer in self.qformer:
                qbev = layer(qbev, memory)
        return ego_q, qbev

    def forward(self, xt, t, ego_q, qbev):
        c = self.t_embedder(t) + ego_q  # Eq. 7
        z = self.traj_fc2(F.silu(self.traj_fc1(xt))) + self.traj_pos
        for blk in self.blocks:
            z = blk(z, qbev, c)
        shift, scale = self.final_adaLN(F.silu(c)).chunk(2, 1)
        return self.final_linear(_modulate(self.final_norm(z), shift, scale))


class TrajDiff(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        self.backbone = TransfuserBackbone(cfg)
        self.status_encoding = StatusEncoder(cfg.status_dim, cfg.d_model)
        self.trajbev = TrajBevEncoder(cfg) if cfg.use_trajbev else None
        self.dit = TbDit(cfg)

    def encode(self, camera, lidar, status):
        """Returns a dict: bev, ego, heatmap_logits (or None), traj_bev, ego_q, qbev (or None)."""
        bev = self.backbone(camera, lidar)
        ego = self.status_encoding(status)
        logits, traj_bev = None, bev
        if self.trajbev is not None:
            logits, traj_bev = self.trajbev(bev, ego)
        ego_q, qbev = self.dit.condition(traj_bev, ego)
        return {"bev": bev, "ego": ego, "heatmap_logits": logits, "traj_bev": traj_bev,
                "ego_q": ego_q, "qbev": qbev}

    def denoise(self, xt, t, ego_q, qbev):
        return self.dit(xt, t, ego_q, qbev)


# ---------------------------------------------------------------------------------------------------
# Diffusion (engine/diffusion/scheduler.cpp, sampler.cpp): DDPM forward process, DDIM (Song et al. 2021).


def betas(dcfg):
    """Betas in float64, as the C++ scheduler computes them."""
    T = dcfg.train_steps
    if dcfg.schedule == "linear":
        return [dcfg.beta_start + (dcfg.beta_end - dcfg.beta_start) * i / (T - 1) for i in range(T)]
    if dcfg.schedule == "scaled_linear":
        a, b = math.sqrt(dcfg.beta_start), math.sqrt(dcfg.beta_end)
        return [(a + (b - a) * i / (T - 1)) ** 2 for i in range(T)]
    if dcfg.schedule == "cosine":
        def f(t):
            return math.cos((t / T + 0.008) / 1.008 * math.pi / 2) ** 2
        return [min(1 - f(i + 1) / f(i), 0.999) for i in range(T)]
    raise ValueError(f"unknown schedule {dcfg.schedule}")


def alphas_cumprod(dcfg):
    out, p = [], 1.0
    for b in betas(dcfg):
        p *= 1.0 - b
        out.append(p)
    return out


def ddim_timesteps(train_steps, steps):
    """'Leading' spacing: t_i = i * (T // S), descending (1000 / 20 -> 950, 900, ..., 0)."""
    ratio = train_steps // steps
    return [(steps - 1 - i) * ratio for i in range(steps)]


class Normalizer:
    """x_hat = 2 (x - lo) / (hi - lo) - 1 per channel (x, y, heading)."""

    def __init__(self, norm):
        self.lo = torch.tensor([norm.x[0], norm.y[0], norm.heading[0]], dtype=torch.float32)
        self.scale = torch.tensor([(norm.x[1] - norm.x[0]) / 2, (norm.y[1] - norm.y[0]) / 2,
                                   (norm.heading[1] - norm.heading[0]) / 2], dtype=torch.float32)

    def normalize(self, x):
        return (x - self.lo) / self.scale - 1.0

    def denormalize(self, x):
        return (x + 1.0) * self.scale + self.lo


def ddim_sample(model, ego_q, qbev, cfg, k, seed, steps=None, eta=None):
    """DDIM plan for one scene with K rollouts as one batch; noise from a CPU generator seeded with
    `seed`, drawn in the C++ sampler's order (x_T first, then one draw per step where sigma > 0).

    Returns dict: x_T (normalised), timesteps, x0 per step (normalised) and trajectories (metres)."""
    d = cfg.diffusion
    steps = d.sample_steps if steps is None else steps
    eta = d.eta if eta is None else eta
    ab = alphas_cumprod(d)
    ts = ddim_timesteps(d.train_steps, steps)
    gen = torch.Generator().manual_seed(seed)
    x = torch.randn((k, cfg.num_poses, 3), generator=gen)
    x_T = x.clone()
    ego_k = ego_q.repeat_interleave(k, 0)
    qbev_k = qbev.repeat_interleave(k, 0) if qbev is not None else None
    x0s = []
    for s, t in enumerate(ts):
        prev = ts[s + 1] if s + 1 < len(ts) else -1
        eps = model.denoise(x, torch.full((k,), t, dtype=torch.long), ego_k, qbev_k)
        a_t = ab[t]
        a_prev = ab[prev] if prev >= 0 else 1.0  # set_alpha_to_one
        x0 = (x - math.sqrt(1 - a_t) * eps) / math.sqrt(a_t)
        if d.clip_sample > 0:
            x0 = x0.clamp(-d.clip_sample, d.clip_sample)
        var = (1 - a_prev) / (1 - a_t) * (1 - a_t / a_prev)
        sigma = eta * math.sqrt(max(var, 0.0))
        x_next = math.sqrt(a_prev) * x0 + math.sqrt(max(1 - a_prev - sigma * sigma, 0.0)) * eps
        if sigma > 0:
            x_next = x_next + sigma * torch.randn((k, cfg.num_poses, 3), generator=gen)
        x0s.append(x0)
        x = x_next
    norm = Normalizer(cfg.norm)
    return {"x_T": x_T, "timesteps": ts, "x0": torch.stack(x0s), "trajectories": norm.denormalize(x)}
