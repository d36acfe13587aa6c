"""The genetic algorithm over the air suspension (``ga``, ``genome``), the evaluations it runs, here or on
a Dask cluster (``evaluation``), and the parameter sets side by side (``compare_sets``)."""
