# The software of the `rl` rules (workflow/rules/rl.smk): the package with its `rl` extra
# (stable-baselines3 + torch; torch's CPU build from conda-forge, not pip's CUDA default).
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pytorch-cpu
  - pip:
      - -e ../..[rl]
