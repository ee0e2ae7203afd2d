site_name: singletrack
site_description: Single-track vehicle models with distributed tire friction dynamics
docs_dir: docs
theme:
  name: material
  features:
    - content.code.copy
    - navigation.top
    - navigation.indexes
    - search.suggest
    - search.highlight
    - toc.follow
strict: true
# the griffe extension of the API reference (docs/_ext/roles.py) and its site check are tooling, not pages
exclude_docs: |
  _ext/
validation:
  links:
    anchors: warn
nav:
  - Home: index.md
  - User guide: guide.md
  - Your own vehicle: vehicle.md
  - Conventions and model: conventions.md
  - Interfaces (API, config, CLI): interfaces.md
  - Model and steady state: model.md
  - Simulation schemes: schemes.md
  - Spectrum and characteristic function: spectrum.md
  - Stability charts: charts.md
  - Frequency response and handling tests: handling.md
  - Output feedback and observers: observer.md
  - Any LTI controller: controllers.md
  - Certified rational models: rational.md
  - Lumped tire models and the atlas: tire_models.md
  - Beyond local stability: regional.md
  - Identifying a car from test data: identification.md
  - Reproducing the paper: reproduce.md
  - Discrepancies with the paper: discrepancies.md
  - Architecture: architecture.md
  - Benchmarks: benchmarks.md
  - Symbols: symbols.md
  - API reference:
      - api/index.md
      - singletrack: api/singletrack.md
      - Foundations: api/foundations.md
      - Parameters and config: api/params.md
      - Tire laws: api/tire.md
      - Model: api/model.md
      - Analysis: api/analysis.md
      - Control: api/control.md
      - Schemes: api/schemes.md
      - Simulation and results: api/simulation.md
      - Spectra: api/spectra.md
      - Charts: api/charts.md
      - Response: api/response.md
      - Rational models: api/rational.md
      - Regional: api/regional.md
      - Identification: api/identification.md
      - Plotting: api/plotting.md
      - Reproduction: api/reproduce.md
      - Command line: api/cli.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            # the members of each module's __all__ (or, without __all__, the names without "_")
            filters: public
            show_submodules: false
            members_order: source
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: false
            separate_signature: true
            heading_level: 2
            merge_init_into_class: true
            docstring_section_style: table
            # numpydoc's reST roles and math directives as Markdown cross-references and MathJax
            extensions:
              - docs/_ext/roles.py:RolesToMarkdown
markdown_extensions:
  - pymdownx.arithmatex:
      generic: true
  - admonition
  - attr_list
  - pymdownx.highlight
  - pymdownx.superfences
  - toc:
      permalink: true
extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js
