site_name: fricjam
site_description: Jammed packings of frictional grains, and what makes them solid
repo_url: https://github.com/fricjam/fricjam
theme: readthedocs
strict: true
nav:
  - Home: index.md
  - Tutorial: tutorial.ipynb
  - Tour: tour.md
  - Physics: physics.md
  - Results: results.md
  - Command line: cli.md
  - Upgrading: upgrading.md
  - Package layout: layout.md
  - API:
      - fricjam: api/fricjam.md
      - core (the model): api/core.md
      - dem (making packings): api/dem.md
      - analysis (what makes them solid): api/analysis.md
      - io (files): api/io.md
      - studies (sweeps): api/studies.md
      - viz (pictures): api/viz.md
plugins:
  - search
  # the tutorial, executed by every build (so CI runs it, and its cells' assertions), with outputs
  - mkdocs-jupyter:
      execute: true
      allow_errors: false
      include: ["tutorial.ipynb"]
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
