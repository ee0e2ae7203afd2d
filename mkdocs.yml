site_name: singletrack
docs_dir: docs
strict: true
nav:
  - Home: index.md
  - User guide: guide.md
  - Model and steady state: model.md
  - Simulation schemes: schemes.md
  - Spectrum and characteristic function: spectrum.md
  - Stability charts: charts.md
  - Reproducing the paper: reproduce.md
  - Symbols: symbols.md
  - Discrepancies with the paper: discrepancies.md
