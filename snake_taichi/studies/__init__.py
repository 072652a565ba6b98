"""Studies: parameter sweeps and CMA-ES optimisation over many runs, on Dask.

``spec`` reads and checks a study's TOML (every case's scene is validated before any
runs); ``cases`` runs one case as a subprocess of the command line; ``engine`` hands
cases to a Dask cluster (a local one by default, a scheduler's address, or SLURM
through dask-jobqueue); ``sweep`` and ``optimise`` drive them and write the tables;
``plots`` draws them. Dask and pycma are the optional extra ``studies``.
"""
