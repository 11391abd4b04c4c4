# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` to read it locally or
# `mkdocs build --strict` (what CI runs: any warning fails). Every sh and python block of the
# pages is run by `python docs/check_blocks.py`.
site_name: mjsat
site_description: >-
  A physics benchmark for a flexible spacecraft: FE and MuJoCo plants of a hub with a 5 m
  flexible beam, and the controllers that slew it.
docs_dir: docs
site_dir: site
copyright: mjsat, Apache License 2.0

# docs/ also holds the scripts and data behind docs/BASELINES.md, the script of a README figure
# and the tools of this site: not pages, and not published.
exclude_docs: |
  *.py
  /baselines/

# Strict builds fail on any of these: a broken link, a missing anchor, a page left out.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

hooks:
  - docs/hooks.py  # links to repository files outside docs/ (an example's figure, LICENSE)

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - toc.follow
    - content.code.copy
    - search.highlight
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      toggle:
        icon: material/brightness-4
        name: Light mode

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  # `--8<-- "README.md:commands"` shows the README's command table, kept there for its tests.
  - pymdownx.snippets:
      base_path: [!relative $config_dir]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            filters: ["!^_"]
            heading_level: 2
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            show_source: false

nav:
  - Home: index.md
  - Get started:
      - Installing: guides/installing.md
      - Benchmark your controller: guides/benchmark-your-controller.md
      - Commands and run specs: guides/commands.md
  - Guides:
      - Reproducing Table I: guides/reproduction.md
      - Studies: guides/studies.md
      - Sweeps: guides/sweeps.md
      - Gymnasium and RL: guides/gymnasium.md
      - dm_control suite: guides/suite.md
      - The linear model: guides/linear-model.md
      - Recording runs with rerun: guides/rerun.md
      - Controller plug-ins: guides/plugins.md
      - Limits: guides/limits.md
      - The scoring rule: guides/scoring.md
  - Results:
      - Leaderboard: leaderboard.md
      - A sample scorecard: scorecard/index.md
      - Table I in detail: REPRODUCTION.md
      - Studies in detail: STUDY.md
      - Baselines: BASELINES.md
  - API reference:
      - api/index.md
      - mjsat.spec: api/spec.md
      - mjsat.experiment: api/experiment.md
      - mjsat.metrics: api/metrics.md
      - mjsat.params: api/params.md
      - mjsat.trajectory: api/trajectory.md
      - mjsat.control.protocol: api/protocol.md
      - mjsat.plugins: api/plugins.md
      - mjsat.linearize: api/linearize.md
      - mjsat.record: api/record.md
      - mjsat.suite: api/suite.md
      - mjsat.sweep: api/sweep.md
      - mjsat.evaluate: api/evaluate.md
  - Code layout: layout.md
