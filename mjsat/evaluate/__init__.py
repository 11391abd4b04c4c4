"""Benchmarking a controller: ``mjsat evaluate`` and ``mjsat leaderboard``.

:mod:`mjsat.evaluate.tracks` reads the shipped tracks (``mjsat/tracks/*.toml``:
named, versioned sets of episodes), :mod:`mjsat.evaluate.command` runs a
controller and the baselines on them through the sweep engine and store,
:mod:`mjsat.evaluate.scoring` is the scoring rule, :mod:`mjsat.evaluate.card`
writes the scorecard and :mod:`mjsat.evaluate.leaderboard` the leaderboard.
"""
