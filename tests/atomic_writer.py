"""``python -m tests.atomic_writer KIND PATH``: rewrite PATH forever with tracking_rl.core.atomic, alternating two
payloads, after printing ``go`` (tests/test_rundir.py kills it mid-write)."""
import sys

import torch

from tracking_rl.core import atomic

kind, path = sys.argv[1], sys.argv[2]
big = [torch.full((300_000,), float(i)) for i in range(2)]
print("go", flush=True)
i = 0
while True:
    i ^= 1
    if kind == "torch":
        atomic.save_torch(path, {"i": i, "x": big[i]})
    else:
        atomic.write_json(path, {"i": i, "x": [i] * 200_000})
