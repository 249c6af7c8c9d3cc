# conda / Binder environment: the same dependencies as pyproject.toml
name: hypoidlib
channels:
  - conda-forge
dependencies:
  - python>=3.10
  - numpy>=1.24
  - scipy>=1.10
  - sympy>=1.14,<1.15
  - matplotlib>=3.7
  - ipywidgets>=8
  - ipympl>=0.9
  - numba>=0.58
  - tqdm>=4.60
  - jupyterlab>=4
  - ipykernel>=6
  - pytest>=7
  - nbval>=0.10
  - hypothesis>=6.80
  - dask>=2024.1
  - distributed>=2024.1
  - pip
  - pip:
      - -e .
