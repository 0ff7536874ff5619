"""The engine's entry point: request parameters validated, turned into the bounds' configs."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from planner.run import NLP_CACHE_ENV, PlannerParams, configs


def test_parameters_map_onto_the_bounds_configurations() -> None:
    planner, search, horizon = configs(
        PlannerParams(stability="statics", n_max=3, seed=7, t_subgoal=20, time_limit_s=600)
    )
    assert planner.pose.seed == planner.seq.seed == 7
    assert search.stab.psi == "statics"
    assert (horizon.n_max, horizon.t_subgoal, horizon.t_total) == (3, 20, 600)


@pytest.mark.parametrize(
    "bad", [{"n_max": 0}, {"n_max": "2"}, {"paths": "yes"}, {"stability": "wind"}]
)
def test_bad_parameters_are_refused(bad: dict) -> None:
    with pytest.raises(ValidationError):
        PlannerParams.model_validate(bad)


def test_the_nlp_cache_directory_comes_from_the_environment(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.delenv(NLP_CACHE_ENV, raising=False)
    assert configs(PlannerParams())[0].nlp.compile_dir is None  # CasADi's VM by default
    monkeypatch.setenv(NLP_CACHE_ENV, str(tmp_path))
    assert configs(PlannerParams())[0].nlp.compile_dir == str(tmp_path)
