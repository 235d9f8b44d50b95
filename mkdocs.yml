site_name: sensorimotor
site_description: Object recognition, categorisation, ordering and fit detection from what a robot feels and hears
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
exclude_docs: |
  hooks/
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            extensions:
              - docs/hooks/sphinx_roles.py:SphinxRoles
nav:
  - Home: index.md
  - Installing: install.md
  - The simulated robot: simulator.md
  - Experiments: experiments.md
  - Active exploration: active.md
  - Driving the explorer from your robot: own-robot.md
  - Which method wins where: benchmark.md
  - Data commands and the Python API: data.md
  - Your own data: own-data.md
  - Formats: formats.md
  - ROS 2 bags: rosbag2.md
  - Architecture: architecture.md
  - Deviations from the papers: deviations.md
  - API reference:
      - api/index.md
      - Data: api/data.md
      - Models: api/models.md
      - Active exploration: api/active.md
      - Experiments and reports: api/experiments.md
      - Simulator: api/sim.md
