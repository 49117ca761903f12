import numpy as np
import torch
from tensordict import TensorDict

from tracking_rl.agents.buffers import make_buffer


def test_prioritized_buffer_samples_updates_priorities_and_weights(compose):
    """Needs torchrl's compiled extension (segment trees), which only loads with the matching torch build."""
    cfg = compose("buffer=prioritized")
    rb = make_buffer(cfg.buffer, batch_size=256)
    rb.extend(TensorDict({"x": torch.arange(100.0)}, [100]))
    np.random.seed(0)
    torch.manual_seed(0)
    s = rb.sample()
    assert s["priority_weight"].shape == (256,) and torch.allclose(s["priority_weight"], torch.ones(256))
    # give item 7 a large |TD error|: it must dominate the next samples and get a small importance weight
    td_error = torch.where(s["index"] == 7, 100.0, 0.01).float()
    if not (s["index"] == 7).any():
        s["index"][0] = 7
        td_error[0] = 100.0
    s.set("td_error", td_error)
    rb.update_tensordict_priority(s)
    s2 = rb.sample()
    frac = (s2["index"] == 7).float().mean().item()
    assert frac > 0.5
    w7 = s2["priority_weight"][s2["index"] == 7]
    others = s2["priority_weight"][s2["index"] != 7]
    assert (w7 < others.min()).all()


def test_uniform_buffer_and_unknown_kind(compose):
    cfg = compose("buffer=uniform")
    rb = make_buffer(cfg.buffer, batch_size=8)
    rb.extend(TensorDict({"x": torch.arange(10.0)}, [10]))
    assert rb.sample()["x"].shape == (8,)
    cfg.buffer.kind = "fifo"
    import pytest

    with pytest.raises(ValueError, match="buffer.kind"):
        make_buffer(cfg.buffer, batch_size=8)
