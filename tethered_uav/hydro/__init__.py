"""The buoy's linear hydrodynamics: BEM tables (``bem``, needs the ``[hydro]`` extra), the committed
tables and their comparison with Table 1 (``tables``), and the radiation fit (``radiation``)."""
