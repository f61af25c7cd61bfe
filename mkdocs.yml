# The documentation site: docs/*.md, built with `mkdocs build --strict` (CI does, warnings as
# errors) into build/site. Install its tools with `pip install -e '.[docs]'`.
site_name: ddxval
site_description: >-
  Cross-validation of a differential-drive robot simulated two independent ways: a bond-graph
  reference and a MuJoCo twin, with an error budget for every millimetre of divergence.
docs_dir: docs
site_dir: build/site

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

extra_css:
  - stylesheets/extra.css

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Commands: commands.md
  - Scenario files: scenarios.md
  - Sweeps: sweeps.md
  - The error budget: error-budget.md
  - The models: models.md
  - Python use: python.md
  - Adding a simulator: adding-a-simulator.md
  - The Drake twin: drake.md
  - Speed: speed.md
  - Code layout: layout.md
  - API reference: api.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      # speed.md includes benchmarks/README.md: one copy of the measurements.
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          # The import names ddxval.compare, ddxval.reference and ddxval.mjcf map folders at
          # the repository's root (pyproject.toml), which a static reader cannot follow: the
          # API page names those modules by their folders (compare.pipeline.suite ...).
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
