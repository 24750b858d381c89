site_name: predik
site_description: >-
  Predictive redundancy resolution for robot manipulators: joint motion within position,
  velocity and acceleration bounds over a look-ahead horizon, one QP per cycle.
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

markdown_extensions:
  - attr_list
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/hooks/griffe_rst.py:RstRoles
            docstring_style: google
            show_source: false
            show_root_heading: false
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            filters: ["!^_"]
            heading_level: 2

not_in_nav: |
  /figures/**
exclude_docs: |
  /hooks/

nav:
  - Home: index.md
  - Design and readings of the paper: design.md
  - Architecture: architecture.md
  - Scenario files: scenarios.md
  - Viewer: viewer.md
  - Real time and robot bridges: realtime.md
  - Servo mode (streamed targets): servo.md
  - Physics plant (MuJoCo) and mink: mujoco.md
  - Obstacles and self-collision: obstacles.md
  - Studies on Dask (predik sweep): sweep.md
  - Performance: performance.md
  - Robustness: robustness.md
  - Derivations and notation: derivations.md
  - API reference:
      - Overview: api/index.md
      - predik.controllers: api/controllers.md
      - predik.cycle: api/cycle.md
      - predik.qp: api/qp.md
      - predik.tasks: api/tasks.md
      - predik.limits: api/limits.md
      - predik.collision: api/collision.md
      - predik.costs: api/costs.md
      - predik.robots: api/robots.md
      - predik.scenarios: api/scenarios.md
      - predik.simulation: api/simulation.md
      - predik.model: api/model.md
      - predik.timegrid: api/timegrid.md
      - predik.exceptions: api/exceptions.md
      - predik.plots: api/plots.md
      - predik.sweep: api/sweep.md
