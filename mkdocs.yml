# The documentation site: `mkdocs build --strict` (tests/test_docs_site.py builds it; a broken
# link or a page missing from the navigation fails it). `mkdocs serve` to read it locally.
site_name: cdrm-cosim
site_description: FMU co-simulation toolchain for cable-driven robots
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.suggest
    - search.highlight
plugins:
  - search
markdown_extensions:
  - tables
  - toc:
      permalink: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Using it:
      - Command line: cli.md
      - Python API: api.md
      - Experiment files and the orchestrator: orchestrator.md
      - Run files and statuses: run_files.md
      - Sweeps: sweeps.md
      - Workspace analysis: workspace.md
  - Robots:
      - CDRM (Wang et al.): families/cdrm.md
      - KNTU planar (Babaghasabha et al.): families/kntu.md
      - LCDR (Alikhani & Vali): families/lcdr.md
      - Generic cable robots: families/cdpr.md
      - "Tutorial: model your own cable robot": tutorial_own_robot.md
      - Experiments and results: experiments.md
  - Toolchain:
      - Architecture: architecture.md
      - Cable layer: cable_layer.md
      - FMUs: fmus.md
      - SSP packages: ssp.md
      - Elastic catenary: catenary.md
      - Benchmarks: benchmarks.md
  - Development: development.md
  - References: references.md
