"""Engines: outcomes by index whatever the order they finish in, an error handed back as the
outcome; local Dask workers start without the defaults that slowed cells down."""

import os

import pytest

from coloc_fg.engine import DaskEngine, Engine, make_engine
from coloc_fg.errors import ConfigError


def _square_or_fail(x: int) -> int:
    if x == 3:
        raise ValueError("three")
    return x * x


def _worker_settings(_: int) -> dict:
    import dask

    return {"profile": dask.config.get("distributed.worker.profile.enabled"),
            "env": {k: os.environ.get(k) for k in ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS",
                                                   "OPENBLAS_NUM_THREADS")}}


def _check(outcomes):
    by = dict(outcomes)
    assert sorted(by) == [0, 1, 2, 3, 4]
    assert [by[i] for i in (0, 1, 2, 4)] == [0, 1, 4, 16]
    assert isinstance(by[3], ValueError) and str(by[3]) == "three"


def test_this_process_runs_in_order_and_hands_errors_back():
    with Engine() as engine:
        outcomes = list(engine.run(_square_or_fail, range(5)))
    assert [i for i, _ in outcomes] == [0, 1, 2, 3, 4]
    _check(outcomes)


def test_local_dask_workers():
    with make_engine(2) as engine:
        assert isinstance(engine, DaskEngine) and engine.describe() == "2 local worker processes"
        _check(engine.run(_square_or_fail, range(5)))
        settings = [s for _, s in engine.run(_worker_settings, range(2))]
    for s in settings:
        assert s["profile"] is False
        assert s["env"] == {"MALLOC_TRIM_THRESHOLD_": None, "OMP_NUM_THREADS": "1",
                            "OPENBLAS_NUM_THREADS": "1"}
    engine.close()  # closing again is harmless


def test_one_worker_is_this_process_and_nonsense_is_refused():
    assert type(make_engine(1)) is Engine
    with pytest.raises(ConfigError, match="--workers 0: expected at least 1"):
        make_engine(0)
