"""Sweeps: a sweep file and its design of points (``spec``; the worked examples
``*.toml`` sit beside it), run chunk by chunk (``run``) on a Dask cluster (``cluster``) into a
Parquet store that resumes (``store``), read back as agreement maps and sensitivities
(``agreement``), a report (``report``) and a Rerun recording (``recording``)."""
