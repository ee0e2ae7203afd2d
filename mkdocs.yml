site_name: singletrack
docs_dir: docs
nav:
  - Home: index.md
