# Crafts a torch.save file whose pickle calls os.system (the classic pickle attack) next to real tensors.
# usage: /usr/bin/python3 craft_pickle_state_dict.py OUT.pt MARKER_PATH
import os
import sys

import torch


class Payload:
    def __reduce__(self):
        return (os.system, ("touch " + sys.argv[2],))


torch.save({"weight": torch.ones(2), "payload": Payload()}, sys.argv[1])
