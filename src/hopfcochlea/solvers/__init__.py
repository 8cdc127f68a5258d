"""Numerical kernels. Pure numerics: no plotting, no file I/O, no xarray."""
