site_name: gripwalk
site_description: Simulate and plan ground-gripping legged robots walking on asteroids and comets (Pinocchio).
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocs-jupyter:
      # `make docs` executes the notebooks (GRIPWALK_DOCS_EXECUTE=true); the docs test
      # renders them as committed (without outputs), to stay within its time.
      execute: !ENV [GRIPWALK_DOCS_EXECUTE, false]
      allow_errors: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            # the units and shapes are in the docstrings, not always in type hints;
            # and gripwalk's docstrings document a pair in one line ("q, v: ..."),
            # which griffe reads as one unknown parameter
            docstring_options:
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The paper and how gripwalk reproduces it: paper.md
  - User guide:
      - One walk: guide/one-walk.md
      - The scenario file: guide/scenario-file.md
      - Reproduce the paper: guide/reproduce.md
      - View a run: guide/view.md
      - Sweeps: guide/sweep.md
      - Monte Carlo: guide/monte-carlo.md
      - The fastest safe gait: guide/safe-speed.md
      - Optimise the swing: guide/optimise-gait.md
      - Your own robot: guide/own-robot.md
      - Your own part: guide/own-part.md
      - Parts by name: guide/registries.md
      - Your own site: guide/terrain-files.md
  - Notebooks:
      - Quickstart: notebooks/01_quickstart.ipynb
      - "Comparison I: the trajectory's shape": notebooks/02_comparison_1_shape.ipynb
      - "Comparison II: the speed": notebooks/03_comparison_2_speed.ipynb
      - Speed against peak force: notebooks/04_speed_vs_force.ipynb
      - Your own parts: notebooks/05_your_own_parts.ipynb
      - A holding envelope: notebooks/06_holding_envelope.ipynb
      - Stability margins: notebooks/07_stability_margins.ipynb
      - A free gait on sparse graspable rock: notebooks/08_free_gait.ipynb
      - Optimise the swing: notebooks/09_optimise_the_swing.ipynb
  - Command line: cli.md
  - API reference:
      - Overview: api/index.md
      - "gripwalk/":
          - "The package": api/gripwalk.md
          - "Scenario": api/scenario.md
          - "Parts: protocols and registries": api/parts.md
          - "Errors, progress, lazy imports": api/errors.md
      - "model/":
          - "model/": api/model.md
          - "Robot and legs": api/robot.md
          - "Kinematics": api/kinematics.md
          - "Dynamics": api/dynamics.md
      - "world/":
          - "world/": api/world.md
          - "Terrain": api/terrain.md
          - "Gripper model": api/contact.md
          - "Body contact": api/bodies.md
          - "Graspability maps": api/graspability.md
      - "plan/":
          - "plan/: gait, trajectories, plan": api/plan.md
          - "The free gait": api/free_gait.md
      - "engine/":
          - "engine/": api/engine.md
          - "simulate": api/simulation.md
          - "Assembly": api/assembly.md
          - "Driver and steppers": api/driver.md
          - "Control": api/control.md
          - "Parts of one's own": api/own_parts.md
          - "Native kernel": api/native.md
      - "analysis/":
          - "analysis/": api/analysis.md
          - "SimulationResult": api/results.md
          - "Stability margins": api/stability.md
      - "studies/": api/studies.md
      - "viz/": api/viz.md
