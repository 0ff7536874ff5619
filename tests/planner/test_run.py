"""The engine's entry point: request parameters validated, mapped onto the one configuration;
the host's choices (the NLP cache) read at the CLI's edge."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any, cast

import pytest
from helpers import REPO
from pydantic import ValidationError

from planner.cli import NLP_CACHE_ENV, nlp_cache
from planner.design import Design
from planner.run import PlannerParams, configs


def test_parameters_map_onto_the_bounds_configurations() -> None:
    planner = configs(
        PlannerParams(stability="statics", n_max=3, seed=7, t_subgoal=20, time_limit_s=600)
    )
    search, horizon = planner.search, planner.horizon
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
    config = configs(PlannerParams(), compile_dir=nlp_cache())
    assert config.nlp.compile_dir is None  # CasADi's VM by default
    monkeypatch.setenv(NLP_CACHE_ENV, str(tmp_path))
    config = configs(PlannerParams(), compile_dir=nlp_cache())
    assert config.nlp.compile_dir == str(tmp_path)


@pytest.mark.parametrize("paths", [True, False])
def test_the_run_hands_the_path_planner_to_the_horizon_when_paths_are_asked_for(
    monkeypatch: pytest.MonkeyPatch, paths: bool
) -> None:
    import planner.run
    from planner.paths import plan_paths

    seen: dict[str, Any] = {}
    monkeypatch.setattr(planner.run, "run_horizon", lambda *a, **kw: seen.update(kw))
    planner.run.plan_design(cast(Design, None), {"paths": paths})
    assert seen["paths"] is (plan_paths if paths else None)


def test_a_broken_path_planner_fails_the_import_instead_of_planning_without_motions() -> None:
    """``planner.paths`` unimportable (a missing dependency, a bad edit): ``planner.run`` does
    not import, rather than quietly giving plans without motions."""
    code = (
        "import sys; sys.modules['planner.paths'] = None\n"
        "try:\n"
        "    import planner.run\n"
        "except ImportError as e:\n"
        "    print('ImportError', e.name)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO
    )
    assert out.stdout.split() == ["ImportError", "planner.paths"], out
