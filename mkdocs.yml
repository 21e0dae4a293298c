site_name: fmu_carbody
site_description: Flexible-carbody vertical railway vehicle model, ride comfort and FMI co-simulation
repo_name: fmu_carbody
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
nav:
  - Getting started: index.md
  - The model: model.md
  - Ride analysis: ride.md
  - Track: track.md
  - The FMU: fmu.md
  - The host: host.md
  - The FMI system: system.md
  - Controllers: control.md
  - Studies: studies.md
  - Benchmarks: benchmarks.md
  - The paper's reproduction: reproduction.md
  - Design: design.md
  - Develop: develop.md
  - Changelog: changelog.md
  - API reference:
      - Model: api/model.md
      - Track: api/track.md
      - Carbody files: api/carbody.md
      - Ride analysis: api/analysis.md
      - FMUs: api/fmu.md
      - Control: api/control.md
      - Host: api/cosim.md
      - FMI system: api/system.md
      - The paper: api/paper.md
      - Studies: api/study.md
      - Command line: api/cli.md
