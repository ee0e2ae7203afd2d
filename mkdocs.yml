site_name: singletrack
docs_dir: docs
strict: true
nav:
  - Home: index.md
  - User guide: guide.md
  - Model and steady state: model.md
  - Symbols: symbols.md
  - Discrepancies with the paper: discrepancies.md
