# The documentation: Markdown pages in docs/, MkDocs' built-in theme (the `docs` extra installs MkDocs).
#   .venv/bin/mkdocs serve           a live preview at http://127.0.0.1:8000
#   .venv/bin/mkdocs build --strict  the site into site/; tests/test_docs.py runs this, so a warning fails the suite
site_name: tracking-rl
site_description: TorchRL + Hydra experiment framework for vision-based UAV target tracking with deep RL
docs_dir: docs
site_dir: site
theme:
  name: mkdocs
# Every link between pages, and every anchor, must resolve (strict turns each warning into a failure). Files of the
# repository outside docs/ are not linked but named as code spans: MkDocs knows only docs/, and a link to
# ../conf/... would be a "not found" warning. Absolute links (/...) would break on GitHub: warned too.
validation:
  omitted_files: warn
  not_found: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started:
      - Installation: installation.md
      - Usage: usage.md
      - Episode videos: videos.md
      - SLURM sweeps: slurm.md
      - Configuration: configuration.md
  - How it works:
      - Architecture: architecture.md
      - Multi-object tracking: mot.md
      - Choices: choices.md
  - Results:
      - Overview: results.md
      - IBVS: ibvs.md
      - Occlusion: occlusion.md
      - Learned perception: perception.md
      - RL Baselines3 Zoo: zoo.md
      - Benchmarks: benchmarks.md
  - Development: development.md
