"""The service's Settings read the engine's two variables under the names docs/service.md gives,
and resolve the BLAS threads a job's process sets (planner.nlp.komo.blas_threads_for)."""

from __future__ import annotations

import pytest

from backend.settings import Settings


def test_the_engines_variables_are_read_by_the_settings(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MONTAGE_NLP_CACHE", "/tmp/montage-nlp")
    monkeypatch.setenv("MONTAGE_BLAS_THREADS", "2")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    settings = Settings()
    assert settings.nlp_cache == "/tmp/montage-nlp"
    assert settings.blas_threads == settings.job_blas_threads == 2  # ours over OpenBLAS's own


def test_a_job_keeps_the_users_openblas_threads_unless_told_otherwise(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    for name in ("MONTAGE_NLP_CACHE", "MONTAGE_BLAS_THREADS", "OPENBLAS_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)
    settings = Settings()
    assert settings.nlp_cache is None and settings.job_blas_threads == 1  # the engine's default
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    assert Settings().job_blas_threads is None  # OpenBLAS keeps the count it read itself
