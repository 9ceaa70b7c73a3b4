# Writes a torchvision/timm-named ResNet state_dict (random values) for the `--init` tests.
"""Usage: make_resnet_state_dict.py OUT.pt [--channels 64,128,256,512] [--blocks 3,4,6,3] [--stem 64]
                                   [--drop PREFIX ...] [--prefix module.] [--seed 0]

torchvision is not needed: the dict is built by hand with torchvision.models.resnet34's key names and
shapes (conv1, bn1, layer{1..4}.{i}.{conv1,bn1,conv2,bn2,downsample.0,downsample.1}, fc), each batch norm
with weight, bias, running_mean, running_var and num_batches_tracked, and saved the way
torch.save(model.state_dict(), f) saves it (an OrderedDict carrying _metadata).
"""
import argparse
from collections import OrderedDict

import torch


def resnet_state_dict(channels, blocks, stem, classes=1000):
    sd = OrderedDict()

    def conv(name, out_ch, in_ch, k):
        sd[name + ".weight"] = torch.randn(out_ch, in_ch, k, k) * 0.05

    def bn(name, c):
        sd[name + ".weight"] = torch.rand(c) + 0.5
        sd[name + ".bias"] = torch.randn(c) * 0.1
        sd[name + ".running_mean"] = torch.randn(c) * 0.1
        sd[name + ".running_var"] = torch.rand(c) + 0.5
        sd[name + ".num_batches_tracked"] = torch.tensor(12345, dtype=torch.long)

    conv("conv1", stem, 3, 7)
    bn("bn1", stem)
    inp = stem
    for s, (ch, n) in enumerate(zip(channels, blocks)):
        for b in range(n):
            stride = 2 if (b == 0 and s > 0) else 1
            p = f"layer{s + 1}.{b}"
            conv(p + ".conv1", ch, inp, 3)
            bn(p + ".bn1", ch)
            conv(p + ".conv2", ch, ch, 3)
            bn(p + ".bn2", ch)
            if stride != 1 or inp != ch:
                conv(p + ".downsample.0", ch, inp, 1)
                bn(p + ".downsample.1", ch)
            inp = ch
    sd["fc.weight"] = torch.randn(classes, inp) * 0.01
    sd["fc.bias"] = torch.zeros(classes)
    return sd


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--channels", default="64,128,256,512")
    ap.add_argument("--blocks", default="3,4,6,3")
    ap.add_argument("--stem", type=int, default=64)
    ap.add_argument("--drop", action="append", default=[])
    ap.add_argument("--prefix", default="")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.manual_seed(a.seed)
    sd = resnet_state_dict([int(v) for v in a.channels.split(",")], [int(v) for v in a.blocks.split(",")], a.stem)
    out = OrderedDict((a.prefix + k, v) for k, v in sd.items() if not any(k.startswith(d) for d in a.drop))
    out._metadata = OrderedDict([("", {"version": 1})])  # what Module.state_dict() attaches
    torch.save(out, a.out)


if __name__ == "__main__":
    main()
