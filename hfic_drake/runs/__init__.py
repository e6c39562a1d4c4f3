"""Many runs: the Dask executor, variants compared side by side and on speed grids, sweeps."""
