"""``python -m tracking_rl.report report.dir=outputs/sweeps/<sweep>``: one table for a sweep (or a run directory).

Also a Hydra callback (``ReportCallback``) that writes the same files when a multirun ends.
Collects every ``eval.json`` under ``report.dir`` with its job's resolved config, groups the runs by the
``report.group_by`` config keys (seeds pooled), and writes ``report.csv``, ``report.md`` (mean, std and
count per metric), ``report.png`` (a bar per group and metric) and ``report.html`` (self-contained: the table, plots
and videos; for one run directory its config and metrics) into ``report.dir``; the table also goes to the log.
"""
from __future__ import annotations

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.core.errors import user_errors
from tracking_rl.experiment.report import to_markdown, write_report

log = logging.getLogger("tracking_rl.report")


@hydra.main(config_path="../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    rep = cfg.report
    with user_errors():
        if not rep.dir:
            raise ValueError("report.dir: expected a run or sweep directory (report.dir=outputs/sweeps/<sweep>)")
        group_by = list(rep.group_by)
        rows, metrics = write_report(Path(hydra.utils.to_absolute_path(rep.dir)), group_by, rep.metrics,
                                     OmegaConf.to_container(rep.reference))
    log.info("\n%s", to_markdown(rows, group_by, metrics))


if __name__ == "__main__":
    main()
