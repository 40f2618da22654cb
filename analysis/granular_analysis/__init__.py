"""Analysis of the granular tools' output: loader, ensembles, reference theory, figures."""
__version__ = "0.1.0"
