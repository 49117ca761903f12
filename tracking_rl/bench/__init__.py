"""``python -m tracking_rl.bench``: throughput benchmarks, one module per section (:mod:`tracking_rl.bench.cli`
assembles the JSON report).

Sections: ``environment`` (env / occlusion), ``tracking`` (on ``synthetic`` detections), ``perception``,
``render``, ``video``, ``update`` (against the plain-torch agents of ``reference``), ``training``; ``machine``
describes the host; ``timing`` holds the shared timing helpers.
"""
from tracking_rl.bench.cli import main, parse_args, run

__all__ = ["main", "parse_args", "run"]
