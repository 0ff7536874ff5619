"""The store: SQLAlchemy engines and transactions on SQLite (default) or PostgreSQL.

SQLite runs in WAL mode so that readers never wait for the writer. Every write transaction
starts with ``BEGIN IMMEDIATE``: a deferred transaction that reads and then writes fails at
once with "database is locked" when another writer got there first, ignoring busy_timeout,
whereas an immediate one waits for the lock. Reads keep plain (deferred) ``BEGIN`` so that an
event stream polling the database never queues behind the workers. The same code runs on
PostgreSQL, where claims compile to ``FOR UPDATE SKIP LOCKED``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, Table, create_engine, event, insert
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

log = logging.getLogger(__name__)

#: Milliseconds a SQLite writer waits for the lock. Write transactions here last
#: milliseconds (an event, a step, a lease), so 5 s means real overload, not bad luck.
SQLITE_BUSY_TIMEOUT_MS = 5000


def _sqlite_engine(url: str, begin: str) -> Engine:
    engine = create_engine(
        url,
        connect_args={"check_same_thread": False, "timeout": SQLITE_BUSY_TIMEOUT_MS / 1000},
        # Enough connections for the thread pool's uploads, the supervisors and the streams.
        pool_size=10,
        max_overflow=30,
    )

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: Any, _record: Any) -> None:
        # Let SQLAlchemy's "begin" event issue BEGIN instead of pysqlite's implicit one.
        dbapi_connection.isolation_level = None
        cur = dbapi_connection.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Any) -> None:
        conn.exec_driver_sql(begin)

    return engine


class Store:
    """Engines and sessions for one database URL.

    ``with store.write() as session:`` is one write transaction (committed on exit, rolled back
    on an exception); ``with store.read() as session:`` is a read-only snapshot.
    """

    def __init__(self, url: str) -> None:
        self.url = url
        parsed = make_url(url)
        self.dialect = parsed.get_backend_name()
        if self.dialect == "sqlite":
            if parsed.database and parsed.database != ":memory:":
                Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
            self.write_engine = _sqlite_engine(url, "BEGIN IMMEDIATE")
            self.read_engine = _sqlite_engine(url, "BEGIN")
        else:
            self.write_engine = create_engine(url, pool_pre_ping=True, pool_size=10)
            self.read_engine = self.write_engine
        self._writer = sessionmaker(self.write_engine, expire_on_commit=False)
        self._reader = sessionmaker(self.read_engine, expire_on_commit=False)

    @contextmanager
    def write(self) -> Iterator[Session]:
        """One write transaction."""
        with self._writer.begin() as session:
            yield session

    @contextmanager
    def read(self) -> Iterator[Session]:
        """One read transaction (nothing is committed)."""
        with self._reader() as session, session.begin():
            yield session

    def insert_ignore(
        self, session: Session, table: Table, rows: Sequence[dict[str, Any]], keys: Sequence[str]
    ) -> int:
        """Insert rows, skipping those whose ``keys`` already exist; returns how many went in."""
        if not rows:
            return 0
        stmt: Any
        if self.dialect == "sqlite":
            from sqlalchemy.dialects.sqlite import insert as sqlite_insert

            stmt = sqlite_insert(table).on_conflict_do_nothing(index_elements=list(keys))
        elif self.dialect == "postgresql":
            from sqlalchemy.dialects.postgresql import insert as pg_insert

            stmt = pg_insert(table).on_conflict_do_nothing(index_elements=list(keys))
        else:  # pragma: no cover - only SQLite and PostgreSQL are supported
            stmt = insert(table).prefix_with("IGNORE")
        result = session.execute(stmt, list(rows))
        return max(int(getattr(result, "rowcount", 0) or 0), 0)

    def migrate(self) -> None:
        """Bring the schema to the newest migration (alembic ``upgrade head``)."""
        from backend.store.migrate import upgrade

        upgrade(self)

    def dispose(self) -> None:
        """Close every pooled connection."""
        self.write_engine.dispose()
        if self.read_engine is not self.write_engine:
            self.read_engine.dispose()
