"""The store: migrations match the models, SQLite runs WAL with immediate write transactions."""

from __future__ import annotations

import threading
from datetime import UTC, datetime, timedelta

import pytest
from sqlalchemy import func, inspect, select, text

from backend.store import Store
from backend.store import migrate as migrations
from backend.store import models as m


def test_migrations_create_every_table_and_match_the_models(store: Store) -> None:
    tables = set(inspect(store.write_engine).get_table_names())
    assert {t.name for t in m.Base.metadata.sorted_tables} <= tables
    migrations.check(store)  # `alembic check`: no difference between models and migrations


def test_migrating_twice_is_a_no_op(store: Store) -> None:
    store.migrate()
    with store.read() as s:
        assert s.execute(text("SELECT version_num FROM alembic_version")).scalar_one() == "0002"


def test_sqlite_pragmas(store: Store) -> None:
    with store.write_engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == 5000
        assert conn.exec_driver_sql("PRAGMA synchronous").scalar() == 1  # NORMAL
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1


def test_concurrent_read_then_write_transactions_do_not_fail(store: Store) -> None:
    """Deferred transactions that read then write fail at once with "database is locked";
    BEGIN IMMEDIATE makes them wait their turn."""
    with store.write() as s:
        s.add(m.Account(name="counter"))
    errors: list[BaseException] = []

    def bump() -> None:
        try:
            for _ in range(25):
                with store.write() as s:
                    acc = s.scalars(select(m.Account).where(m.Account.name == "counter")).one()
                    n = s.scalar(select(func.count()).select_from(m.ApiToken)) or 0
                    s.add(
                        m.ApiToken(account_id=acc.id, token_sha256=f"{threading.get_ident()}-{n}")
                    )
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=bump) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    with store.read() as s:
        assert s.scalar(select(func.count()).select_from(m.ApiToken)) == 150


def test_insert_ignore_stores_each_key_once(store: Store) -> None:
    with store.write() as s:
        acc = m.Account(name="a")
        s.add(acc)
        s.flush()
        design = m.Design(
            account_id=acc.id,
            name="d",
            filename="d.zip",
            source_format="bundle",
            content_hash="h",
            size_bytes=1,
            elements=2,
            options={},
            summary={},
        )
        s.add(design)
        s.flush()
        job = m.Job(account_id=acc.id, design_id=design.id, params={}, progress={})
        s.add(job)
        s.flush()
        job_id = job.id
    table = m.PlanStep.__table__
    row = {"job_id": job_id, "element": "e", "subgoal": 0, "data": "{}"}
    with store.write() as s:
        assert (
            store.insert_ignore(s, table, [{**row, "step_order": 0}], ["job_id", "step_order"]) == 1
        )
    with store.write() as s:
        rows = [{**row, "step_order": 0}, {**row, "step_order": 1}]
        assert store.insert_ignore(s, table, rows, ["job_id", "step_order"]) == 1
    with store.read() as s:
        assert s.scalar(select(func.count()).select_from(m.PlanStep)) == 2


def test_times_are_utc_both_ways(store: Store) -> None:
    when = datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC) + timedelta(microseconds=7)
    with store.write() as s:
        s.add(m.Account(name="t", created_at=when))
    with store.read() as s:
        got = s.scalars(select(m.Account.created_at)).one()
    assert got == when and got.tzinfo is not None
    with pytest.raises(Exception, match="naive"), store.write() as s:
        s.add(m.Account(name="naive", created_at=datetime(2026, 1, 1)))
        s.flush()
