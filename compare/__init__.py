"""The comparison suite (``ddxval.compare``, the folder ``compare/``): runs every registered
simulator on identical scenarios, measures how their trajectories diverge, explains the
divergence of the MuJoCo twin from the bond-graph reference, and writes bundle, report, Rerun
recording and sweeps.

Its parts from the bottom up, each with what it may import besides itself and the shared
vocabulary of ``ddxval`` (parameters, scenario, simulator, trajectory, voltage, soft_contact,
noslip, errors, files, forking); ``reference`` and ``mjcf`` are the built-in simulators,
``ddxval.reference`` and ``ddxval.mjcf``:

=============== ================================================ ===============================
part            job                                              may also import
=============== ================================================ ===============================
``simulators``  the registry: which simulators run, from where   (entry points, no import)
``analysis``    the reference-vs-MuJoCo physics (``matching``,   ``reference``, ``mjcf``
                ``predict``, ``budget``, ``cone_effect``): the
                one part that knows both built-in simulators
``inputs``      reading TOML, scenario files, the built-in suite ``simulators``, ``analysis``
``pipeline``    suite, metrics, results, checks, tolerances,     ``simulators``, ``analysis``,
                bundle                                           ``inputs``
``outputs``     report, figures, findings, tables, Rerun         ``simulators``, ``analysis``,
                recording, viewer, styles                        ``inputs``, ``pipeline``
``sweeps``      sweep files, chunks on Dask, the Parquet store,  ``simulators``, ``inputs``,
                agreement maps, sweep report and recording       ``pipeline``
``cli``         the ``ddxval`` command; ``__main__``, its entry  everything
                point, takes Ctrl-C over first
=============== ================================================ ===============================

Outside ``compare``: ``bgmodel`` (the bond-graph engine) imports nothing of the project;
``ddxval``'s own modules import only each other; ``ddxval.reference`` imports them and
``bgmodel``; ``ddxval.mjcf`` imports them; nothing outside ``compare`` imports it. No import
circles, and no private (``_name``) import from another module. ``tests/test_layout.py``
enforces all of it by reading every import of the source.
"""
