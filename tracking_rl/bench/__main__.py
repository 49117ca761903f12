"""``python -m tracking_rl.bench``: see :mod:`tracking_rl.bench.cli`."""
from tracking_rl.bench.cli import main

main()
