"""Studies of many episodes: a TOML spec file -> RunSpecs -> a results store.

``mjsat sweep SPEC.toml --out DIR`` turns the file into episodes
(:mod:`mjsat.sweep.specfile`), skips those already in ``DIR/results.sqlite``
(:mod:`mjsat.sweep.store`), sends the rest to an engine (a local process pool,
:mod:`mjsat.sweep.local`, or Ray tasks, :mod:`mjsat.sweep.rayengine`) that
runs each in a worker (:mod:`mjsat.sweep.worker`), and writes every result as
it returns (:mod:`mjsat.sweep.driver`).  :mod:`mjsat.sweep.summary`,
:mod:`mjsat.sweep.export` and :mod:`mjsat.sweep.figures` read a store.

This package imports nothing heavy at import time: the local engine's worker
processes import it before they set their thread count.
"""
