# The software of every rule: `snakemake --sdm conda` builds it; by default the workflow
# runs in the environment where `pip install -e '.[test]'` was done (see workflow/README.md).
# The pip line installs this repository (the path is relative to this file).
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ../..
