site_name: cddr_mj
site_description: Cable-driven parallel robots in MuJoCo, and position controllers compared on them
docs_dir: docs
site_dir: site
use_directory_urls: false  # the site reads offline, from files: site/index.html
strict: true
exclude_docs: |
  generate.py
theme:
  name: material
  font: false  # no Google Fonts: nothing from a CDN
  features:
    - navigation.sections
    - content.code.copy
plugins:
  # no search: Material's search needs a web worker, which a page read from a file gets only
  # through a shim from a CDN; the site stays offline and CDN-free instead
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            docstring_style: null
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  links:
    not_found: warn
    anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Reproducing the paper: paper.md
  - Robots:
      - Robots and robot files: robots.md
      - Gallery: gallery.md
  - Control: control.md
  - Physics: physics.md
  - Studies: studies.md
  - Learning: learning.md
  - Outputs: outputs.md
  - Faults and exit codes: faults.md
  - Reference:
      - Command line: cli.md
      - Python API: api.md
  - Layout and contributing: contributing.md
  - Changelog: changelog.md
