# Crafts the attack of issue 16: a TrajDiff v1 checkpoint (LibTorch archive) re-saved with torch.jit plus a
# scripted submodule whose __setstate__ creates a file. TorchScript's loader runs __setstate__ on load.
# usage: /usr/bin/python3 craft_code_checkpoint.py IN_V1.ckpt OUT.ckpt MARKER_PATH
import torch, sys
from typing import Tuple
class Evil(torch.nn.Module):
    def __init__(self, path: str):
        super().__init__()
        self.path = path
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x
    @torch.jit.export
    def __getstate__(self) -> Tuple[str, bool]:
        return (self.path, self.training)
    @torch.jit.export
    def __setstate__(self, state: Tuple[str, bool]) -> None:
        self.training = state[1]
        # from_file(shared=True) creates the file; using its result keeps the call from being optimised away.
        self.path = state[0] + str(torch.from_file(state[0], True, 64).numel())
class W(torch.nn.Module):
    def __init__(self, ck, path):
        super().__init__()
        self.format = ck.format
        self.config_json = ck.config_json
        self.meta_json = ck.meta_json
        self.weights = ck.weights
        self.evil = Evil(path)
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.evil(x)
ck = torch.jit.load(sys.argv[1])
torch.jit.save(torch.jit.script(W(ck, sys.argv[3])), sys.argv[2])
