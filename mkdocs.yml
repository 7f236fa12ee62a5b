# The documentation site. Build it (warnings are errors) with
#   pip install -e ".[docs]" && mkdocs build --strict
# into site/; `mkdocs serve` shows it at http://127.0.0.1:8000 while you edit. The build runs every
# script of examples/ (the gallery, mkdocs-gallery) and writes the scenario-key page from the
# schema (docs/hooks.py).
site_name: elregion
site_description: Singularity-aware task-space control of robot arms on Pinocchio
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  /hooks.py
  /griffe_rst.py
  /gallery_conf.py
  /assets/hero.py
not_in_nav: |
  /generated/gallery/mg_execution_times.md
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  font: false          # no web fonts: the site works offline
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - content.code.copy
    - search.highlight
    - toc.follow
  palette:
    - scheme: default
      primary: indigo
      accent: indigo

extra_css:
  - assets/extra.css

hooks:
  - docs/hooks.py

plugins:
  - search:
      # Split on dots too, so that `afrbc.boundary_layer` is found as `boundary_layer`.
      separator: '[\s\-,:!=\[\]()"/]+|\.(?!\d)'
  - gallery:
      examples_dirs: examples
      gallery_dirs: docs/generated/gallery
      filename_pattern: '.*\.py'
      conf_script: docs/gallery_conf.py   # the order of the examples
      download_all_examples: false
      matplotlib_animations: false
      show_memory: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_rst.py:RstRoles
            docstring_style: google
            docstring_options:
              warn_missing_types: false   # the types are in the signatures
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: false
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
            inherited_members: false
            show_bases: true

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - def_list
  - footnotes
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      anchor_linenums: false
  - pymdownx.inlinehilite

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts:
      - Singular sets and their discovery: concepts/singular-sets.md
      - Regions: concepts/regions.md
      - "The law (AFRBC) and the paper": concepts/law.md
      - The baselines: concepts/baselines.md
      - Metrics and the status rule: concepts/status.md
      - The safety layer of step: concepts/safety.md
  - How-to guides:
      - Your own URDF: how-to/own-urdf.md
      - A task-space path: how-to/task-path.md
      - Your own loop with step: how-to/own-loop.md
      - Your own controller: how-to/own-controller.md
      - MuJoCo as the plant: how-to/mujoco.md
      - Sweeps on Dask: how-to/sweeps.md
      - The C++ loop: how-to/cpp-loop.md
      - ros2_control: how-to/ros2-control.md
  - Examples: generated/gallery
  - Results:
      - The reference case: results/reference-case.md
      - UR5 and Panda: results/arms.md
      - Every arm (the zoo): results/zoo.md
      - Robustness: results/robustness.md
      - Speed: results/speed.md
  - Reference:
      - Command line: reference/cli.md
      - Scenario keys: reference/scenario-keys.md
      - API:
          - Overview: reference/api/index.md
          - Robot and singular sets: reference/api/robot.md
          - Scenarios and building a run: reference/api/scenario.md
          - Simulation and results: reference/api/simulation.md
          - Controllers: reference/api/controllers.md
          - Trajectories and task paths: reference/api/trajectories.md
          - Regions: reference/api/regions.md
          - Views: reference/api/viz.md
          - Sweeps: reference/api/sweep.md
          - Deployment: reference/api/deploy.md
          - Exceptions: reference/api/exceptions.md
  - Changelog: changelog.md
