"""Alembic environment: the models' metadata, batch mode for SQLite (ALTER TABLE is limited)."""

from __future__ import annotations

from alembic import context

from backend.store.models import Base

config = context.config
target_metadata = Base.metadata


def _run(connection: object) -> None:
    context.configure(
        connection=connection,  # type: ignore[arg-type]
        target_metadata=target_metadata,
        render_as_batch=True,
        compare_type=True,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    """Migrate on the connection given by :func:`backend.store.migrate.upgrade`, or the URL."""
    connection = config.attributes.get("connection")
    if connection is not None:
        _run(connection)
        return
    from backend.settings import Settings
    from backend.store.database import Store

    url = config.get_main_option("sqlalchemy.url") or Settings().url
    store = Store(url)
    try:
        with store.write_engine.begin() as conn:
            _run(conn)
    finally:
        store.dispose()


if context.is_offline_mode():
    raise SystemExit("offline (--sql) migrations are not supported; run them on a database")
run_migrations_online()
