site_name: gaitbench
site_description: Evolved CTRNN biped gaits compared across four physics engines
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    scheme: default
hooks:
  - docs/hooks.py
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - mkdocs-click
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            show_source: false
            show_root_heading: true
            members_order: source
            docstring_style: sphinx
            show_signature_annotations: true
            filters: ["!^_"]
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Guide:
      - Install: guide/install.md
      - A two-minute tour: guide/tour.md
      - The main job: guide/main-job.md
      - The commands in depth: guide/commands.md
      - Evolving across engines and conditions: guide/ensembles.md
      - Robustness sweeps: guide/robustness.md
      - Your own URDF: guide/robots.md
      - The store: guide/store.md
      - Running on a Ray cluster: guide/cluster.md
  - Engines compared: engines.md
  - Reference:
      - CLI: reference/cli.md
      - Settings (--set): reference/settings.md
      - The model and its units: reference/model.md
      - Fitness and walker rule: reference/fitness.md
      - Gait classes and walker rule 3: reference/gaits.md
      - Guarantees: reference/guarantees.md
      - Backend protocol (API): reference/api-backends.md
      - Core (API): reference/api-core.md
      - Code layout: reference/layout.md
      - Dependencies: reference/dependencies.md
  - Verification:
      - Conformance: verification/conformance.md
      - The physics step: verification/accuracy.md
      - Speed: verification/speed.md
  - Findings:
      - Overview: findings/index.md
      - The main job's champion: findings/main-job.md
      - Oscillation census: findings/oscillation.md
      - "Fig. 1: one network, many starts": findings/fig1.md
      - "Fig. 2: the strategies": findings/fig2.md
      - "Fig. 3: a gait on a slope": findings/fig3-slope.md
      - The walker census: findings/walkers.md
      - "Gaits by name: the closed loop reclassified": findings/gaits.md
      - "Rewarding a walk: fitness version 4 and CMA-ES": findings/walks.md
      - "A reference walk: can this biped walk step-through?": findings/reference-walk.md
      - Transfer between engines: findings/transfer.md
      - The closed loop: findings/closed-loop.md
      - Robustness: findings/robustness.md
      - What a four-engine gait costs: findings/efficiency.md
  - Changelog: changelog.md
