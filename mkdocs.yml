site_name: sparsescan
site_description: Adaptive depth acquisition for scanning LiDAR (Nguyen, Kim, Lee, IEEE TCSVT 2020)
docs_dir: docs
site_dir: site
# Warnings are errors (`make docs` runs `mkdocs build --strict`); these make the link checks count.
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
theme:
  name: readthedocs
  navigation_depth: 3
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            # Wrong or missing sections in a numpy docstring are warnings, hence build errors.
            docstring_options:
              warn_unknown_params: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
nav:
  - Guide: index.md
  - Experiments and the result store: experiments.md
  - Adding a sampler: adding-a-sampler.md
  - Options of every method: options.md
  - Scene sources and families: scene-sources.md
  - The frame loop from Python: frame-loop.md
  - Limits: limits.md
  - The frame container (.ssf): container.md
  - Sequences and temporal sampling: sequences.md
  - "Depth completion: the KITTI protocol": completion.md
  - The native kernel: kernel.md
  - The Rust workspace: native.md
  - API reference:
      - Overview: api/index.md
      - sparsescan: api/sparsescan.md
      - sparsescan.sampling: api/sampling.md
      - sparsescan.reconstruct: api/reconstruct.md
      - sparsescan.operators: api/operators.md
      - sparsescan.budget: api/budget.md
      - sparsescan.timing: api/timing.md
      - sparsescan.container: api/container.md
      - sparsescan.metrics: api/metrics.md
      - sparsescan.data: api/data.md
      - sparsescan.pipeline: api/pipeline.md
      - sparsescan.experiments: api/experiments.md
      - sparsescan.limits: api/limits.md
      - sparsescan.files: api/files.md
