site_name: gapjax
site_description: Batched, differentiable gap-feature path planning (Wang et al. 2025) in JAX
docs_dir: docs
site_dir: site
strict: true
nav:
  - Pipeline: pipeline.md
  - Command line: command_line.md
  - Sweeps: sweeps.md
  - Tuning: tuning.md
  - Notebook studies: notebooks.md
  - Readings of the paper: readings.md
  - Results: results.md
  - Known limits: limits.md
  - Design decisions: decisions.md
  - API reference:
      - api/index.md
      - gapjax.core: api/core.md
      - gapjax.maps: api/maps.md
      - gapjax.gaps: api/gaps.md
      - gapjax.search: api/search.md
      - gapjax.path: api/path.md
      - gapjax.trajectory: api/trajectory.md
      - gapjax.local: api/local.md
      - gapjax.episode: api/episode.md
      - gapjax.sweep: api/sweep.md
      - gapjax.tuning: api/tuning.md
      - gapjax.plot: api/plot.md
      - gapjax.app: api/app.md
      - gapjax.testing: api/testing.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
validation:
  links:
    not_found: warn
    absolute_links: info
    unrecognized_links: info
