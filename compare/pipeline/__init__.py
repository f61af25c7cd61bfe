"""The suite's pipeline and its records: simulate every scenario on every simulator
(``suite``), measure the divergences (``metrics``) into plain records (``results``), check them
(``checks``, with the regression bands of ``tolerances`` + ``tolerances.toml``, drawn by
``measure``) and keep them on disk (``bundle``); ``arrow_tables`` turns a run's metrics and budgets
into Arrow tables for notebooks."""
