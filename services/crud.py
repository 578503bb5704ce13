"""Persistence functions, keyword-only, one transaction each."""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sqlalchemy import delete, func, select, update
from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session

from platoon.statuses import RunStatus
from services.core.db import BatchRow, BatchTaskRow, NetworkRow, RunRow, ScenarioRow, WorkerRow, now

CANCELLED_ON_REQUEST = "cancelled on request"  # the error of a run cancelled through the API


def create_scenario(*, engine: Engine, name: str, kind: str, body: dict[str, Any]) -> ScenarioRow:
    row = ScenarioRow(id=str(uuid.uuid4()), name=name, kind=kind, body=json.dumps(body))
    with Session(engine, expire_on_commit=False) as s, s.begin():
        s.add(row)
    return row


def get_scenario(*, engine: Engine, scenario_id: str) -> ScenarioRow | None:
    with Session(engine, expire_on_commit=False) as s:
        return s.get(ScenarioRow, scenario_id)


def list_scenarios(*, engine: Engine, limit: int, offset: int) -> tuple[list[ScenarioRow], int]:
    with Session(engine, expire_on_commit=False) as s:
        rows = s.scalars(select(ScenarioRow).order_by(ScenarioRow.created_at).limit(limit).offset(offset)).all()
        return list(rows), s.scalar(select(func.count()).select_from(ScenarioRow)) or 0


def create_network(
    *, engine: Engine, network_id: str, name: str, size: int, edges: int, routes: list[str]
) -> NetworkRow:
    row = NetworkRow(id=network_id, name=name, size_bytes=size, edges=edges, routes=json.dumps(routes))
    with Session(engine, expire_on_commit=False) as s, s.begin():
        s.add(row)
    return row


def get_network(*, engine: Engine, network_id: str) -> NetworkRow | None:
    with Session(engine, expire_on_commit=False) as s:
        return s.get(NetworkRow, network_id)


def list_networks(*, engine: Engine, limit: int, offset: int) -> tuple[list[NetworkRow], int]:
    with Session(engine, expire_on_commit=False) as s:
        rows = s.scalars(select(NetworkRow).order_by(NetworkRow.created_at).limit(limit).offset(offset)).all()
        return list(rows), s.scalar(select(func.count()).select_from(NetworkRow)) or 0


def create_run(
    *, engine: Engine, name: str, kind: str, backend: str, scenario: dict[str, Any], key_id: str, plots: bool = True
) -> RunRow:
    row = RunRow(
        id=str(uuid.uuid4()),
        status=RunStatus.QUEUED,
        name=name,
        kind=kind,
        backend=backend,
        scenario=json.dumps(scenario),
        key_id=key_id,
        plots=plots,
    )
    with Session(engine, expire_on_commit=False) as s, s.begin():
        s.add(row)
    return row


def get_run(*, engine: Engine, run_id: str) -> RunRow | None:
    with Session(engine, expire_on_commit=False) as s:
        return s.get(RunRow, run_id)


def list_runs(*, engine: Engine, statuses: list[str] | None, limit: int, offset: int) -> tuple[list[RunRow], int]:
    """A page of runs, newest first, of any of ``statuses`` (every run when None), and how many there are."""
    with Session(engine, expire_on_commit=False) as s:
        q = select(RunRow)
        c = select(func.count()).select_from(RunRow)
        if statuses:
            q, c = q.where(RunRow.status.in_(statuses)), c.where(RunRow.status.in_(statuses))
        rows = s.scalars(q.order_by(RunRow.created_at.desc()).limit(limit).offset(offset)).all()
        return list(rows), s.scalar(c) or 0


def count_queued(*, engine: Engine, key_id: str | None = None) -> int:
    with Session(engine) as s:
        q = select(func.count()).select_from(RunRow).where(RunRow.status == RunStatus.QUEUED)
        if key_id is not None:
            q = q.where(RunRow.key_id == key_id)
        return s.scalar(q) or 0


def claim_run(*, engine: Engine, pid: int) -> RunRow | None:
    """Take the oldest queued run for worker ``pid``; safe against other workers claiming it too."""
    with engine.begin() as conn:
        run_id = conn.execute(
            select(RunRow.id).where(RunRow.status == RunStatus.QUEUED).order_by(RunRow.created_at).limit(1)
        ).scalar()
        if run_id is None:
            return None
        done = conn.execute(
            update(RunRow)
            .where(RunRow.id == run_id, RunRow.status == RunStatus.QUEUED)
            .values(
                status=RunStatus.RUNNING, worker_pid=pid, started_at=now(), progress=0.0, attempts=RunRow.attempts + 1
            )
        )
        if done.rowcount != 1:
            return None
    return get_run(engine=engine, run_id=run_id)


def set_progress(*, engine: Engine, run_id: str, pid: int, progress: float) -> bool:
    """Record progress; False when worker ``pid`` no longer holds the run (cancelled, deleted or
    settled meanwhile), which tells it to stop."""
    with engine.begin() as conn:
        done = conn.execute(
            update(RunRow)
            .where(RunRow.id == run_id, RunRow.status == RunStatus.RUNNING, RunRow.worker_pid == pid)
            .values(progress=progress)
        )
        return done.rowcount == 1


def finish_run(
    *,
    engine: Engine,
    run_id: str,
    pid: int,
    status: str,
    error: str | None,
    publish: Callable[[], None] | None = None,
) -> bool:
    """Record the outcome of a run that worker ``pid`` still holds; False when it no longer does
    (cancelled, deleted or settled meanwhile).

    ``publish`` (moving the run folder into place) runs inside the same transaction, after the row
    is locked and before the commit: a cancel waits for it, and a failing ``publish`` records nothing.
    """
    if error is not None:
        error = error.replace("\x00", "\\x00")  # an exception's text may hold a NUL; PostgreSQL's text cannot
    with engine.begin() as conn:
        done = conn.execute(
            update(RunRow)
            .where(RunRow.id == run_id, RunRow.status == RunStatus.RUNNING, RunRow.worker_pid == pid)
            .values(
                status=status,
                error=error,
                finished_at=now(),
                progress=1.0 if status == RunStatus.SUCCEEDED else RunRow.progress,
            )
        )
        if done.rowcount != 1:
            return False
        if publish is not None:
            publish()
    return True


def keep_cancelled(*, engine: Engine, run_id: str, pid: int, publish: Callable[[], None]) -> bool:
    """Publish what a run computed until its cancel: only for a run cancelled on request while worker ``pid``
    held it, and not deleted since; False otherwise (then the worker drops the folder).

    ``publish`` runs inside the transaction, after the row is locked, as :func:`finish_run`'s does: a DELETE
    either comes before (no row: nothing is published) or after (it removes the folder with the row).
    """
    with engine.begin() as conn:
        done = conn.execute(
            update(RunRow)
            .where(
                RunRow.id == run_id,
                RunRow.status == RunStatus.CANCELLED,
                RunRow.worker_pid == pid,
                RunRow.error == CANCELLED_ON_REQUEST,
            )
            .values(progress=RunRow.progress)  # takes the row's lock, changes nothing
        )
        if done.rowcount != 1:
            return False
        publish()
    return True


def record_outcome(*, engine: Engine, run_id: str, status: str) -> None:
    """The outcome of a run still marked running whose folder holds it (a crash came between the two)."""
    with engine.begin() as conn:
        conn.execute(
            update(RunRow)
            .where(RunRow.id == run_id, RunRow.status == RunStatus.RUNNING)
            .values(
                status=status, finished_at=now(), progress=1.0 if status == RunStatus.SUCCEEDED else RunRow.progress
            )
        )


def running_ids(*, engine: Engine, pids: set[int] | None = None, spare: set[int] = frozenset()) -> list[str]:
    """Runs ``running`` under workers ``pids`` (any when None) but none of ``spare``."""
    q = select(RunRow.id).where(RunRow.status == RunStatus.RUNNING)
    if pids is not None:
        q = q.where(RunRow.worker_pid.in_(pids))
    if spare:
        q = q.where(RunRow.worker_pid.not_in(spare))
    with Session(engine) as s:
        return list(s.scalars(q).all())


def requeue(*, engine: Engine, pids: set[int]) -> list[str]:
    """Put the runs of workers ``pids`` back in the queue, keeping their attempt counts: they were
    stopped from outside (a shutdown, their service's death), not by anything in the run."""
    with engine.begin() as conn:
        ids = list(
            conn.execute(
                select(RunRow.id).where(RunRow.status == RunStatus.RUNNING, RunRow.worker_pid.in_(pids))
            ).scalars()
        )
        if ids:
            conn.execute(
                update(RunRow)
                .where(RunRow.id.in_(ids), RunRow.status == RunStatus.RUNNING)
                .values(status=RunStatus.QUEUED, worker_pid=None, progress=0.0, started_at=None)
            )
    return ids


def register_worker(*, engine: Engine, pid: int, started: float, parent_pid: int, parent_started: float) -> None:
    with Session(engine) as s, s.begin():
        s.merge(WorkerRow(pid=pid, started=started, parent_pid=parent_pid, parent_started=parent_started))


def list_workers(*, engine: Engine) -> list[WorkerRow]:
    with Session(engine, expire_on_commit=False) as s:
        return list(s.scalars(select(WorkerRow)).all())


def forget_workers(*, engine: Engine, pids: set[int]) -> None:
    if pids:
        with engine.begin() as conn:
            conn.execute(delete(WorkerRow).where(WorkerRow.pid.in_(pids)))


def cancel_run(*, engine: Engine, run_id: str) -> RunRow | None:
    with engine.begin() as conn:
        conn.execute(
            update(RunRow)
            .where(RunRow.id == run_id, RunRow.status.in_((RunStatus.QUEUED, RunStatus.RUNNING)))
            .values(status=RunStatus.CANCELLED, finished_at=now(), error=CANCELLED_ON_REQUEST)
        )
    return get_run(engine=engine, run_id=run_id)


def delete_run(*, engine: Engine, run_id: str) -> bool:
    """Delete the row of a run that has ended; False when it is queued or running (or there is none).

    The status is checked in the same statement, so a worker cannot claim the run in between.
    """
    with engine.begin() as conn:
        done = conn.execute(
            delete(RunRow).where(RunRow.id == run_id, RunRow.status.not_in((RunStatus.QUEUED, RunStatus.RUNNING)))
        )
    return done.rowcount == 1


def settle_orphans(*, engine: Engine, pids: set[int] | None, reason: str, spare: set[int] = frozenset()) -> list[str]:
    """Runs left ``running`` by dead workers (``pids``; when None, all but those of live workers
    ``spare``): retried once if they had not started stepping, failed with ``reason`` otherwise."""
    settled = []
    with engine.begin() as conn:
        q = select(RunRow.id, RunRow.progress, RunRow.attempts).where(RunRow.status == RunStatus.RUNNING)
        if pids is not None:
            q = q.where(RunRow.worker_pid.in_(pids))
        if spare:
            q = q.where(RunRow.worker_pid.not_in(spare))
        for run_id, progress, attempts in conn.execute(q).all():
            if progress == 0.0 and attempts < 2:
                conn.execute(update(RunRow).where(RunRow.id == run_id).values(status=RunStatus.QUEUED, worker_pid=None))
            else:
                conn.execute(
                    update(RunRow)
                    .where(RunRow.id == run_id)
                    .values(
                        status=RunStatus.FAILED,
                        finished_at=now(),
                        error=f"{reason} at {100 * progress:.0f} % of the run",
                    )
                )
            settled.append(run_id)
    return settled


ACTIVE = (RunStatus.QUEUED, RunStatus.RUNNING)


@dataclass(frozen=True)
class NewRun:
    """A run a batch queues: one per distinct scenario key."""

    key: str
    name: str
    kind: str
    backend: str
    scenario: dict[str, Any]


@dataclass(frozen=True)
class NewTask:
    """A task of a batch; its run is the one of its key."""

    task: int
    point: int
    seed: int
    values: dict[str, Any]
    key: str


def create_batch(
    *,
    engine: Engine,
    name: str,
    key_id: str,
    plots: bool,
    description: dict[str, Any],
    runs: list[NewRun],
    tasks: list[NewTask],
) -> BatchRow:
    """A batch, its tasks and one queued run per key, in one transaction: workers see all of them or none."""
    batch = BatchRow(id=str(uuid.uuid4()), name=name, key_id=key_id, plots=plots, description=json.dumps(description))
    run_ids = {r.key: str(uuid.uuid4()) for r in runs}
    with Session(engine, expire_on_commit=False) as s, s.begin():
        s.add(batch)
        for r in runs:
            s.add(
                RunRow(
                    id=run_ids[r.key],
                    status=RunStatus.QUEUED,
                    name=r.name,
                    kind=r.kind,
                    backend=r.backend,
                    scenario=json.dumps(r.scenario),
                    key_id=key_id,
                    plots=plots,
                )
            )
        s.add_all(
            BatchTaskRow(
                batch_id=batch.id,
                task=t.task,
                point=t.point,
                seed=t.seed,
                values=json.dumps(t.values),
                key=t.key,
                run_id=run_ids[t.key],
            )
            for t in tasks
        )
    return batch


def get_batch(*, engine: Engine, batch_id: str) -> BatchRow | None:
    with Session(engine, expire_on_commit=False) as s:
        return s.get(BatchRow, batch_id)


def list_batches(*, engine: Engine, limit: int, offset: int) -> tuple[list[BatchRow], int]:
    with Session(engine, expire_on_commit=False) as s:
        rows = s.scalars(select(BatchRow).order_by(BatchRow.created_at.desc()).limit(limit).offset(offset)).all()
        return list(rows), s.scalar(select(func.count()).select_from(BatchRow)) or 0


def batch_runs(*, engine: Engine, batch_ids: list[str]) -> list[tuple[BatchTaskRow, RunRow | None]]:
    """Each task of the batches with its run (None once the run was deleted), by batch, in plan order.

    One query for a whole page of batches, one snapshot: a batch's counts, progress and results
    all come from the same moment.
    """
    if not batch_ids:
        return []
    q = (
        select(BatchTaskRow, RunRow)
        .outerjoin(RunRow, RunRow.id == BatchTaskRow.run_id)
        .where(BatchTaskRow.batch_id.in_(batch_ids))
        .order_by(BatchTaskRow.batch_id, BatchTaskRow.task)
    )
    with Session(engine, expire_on_commit=False) as s:
        return [(task, run) for task, run in s.execute(q).all()]


def _batch_run_ids(batch_id: str):
    return select(BatchTaskRow.run_id).where(BatchTaskRow.batch_id == batch_id)


def cancel_batch(*, engine: Engine, batch_id: str) -> int:
    """Cancel every queued or running run of a batch at once (as :func:`cancel_run`); how many were."""
    with engine.begin() as conn:
        done = conn.execute(
            update(RunRow)
            .where(RunRow.id.in_(_batch_run_ids(batch_id)), RunRow.status.in_(ACTIVE))
            .values(status=RunStatus.CANCELLED, finished_at=now(), error=CANCELLED_ON_REQUEST)
        )
    return done.rowcount


def delete_batch(*, engine: Engine, batch_id: str) -> list[str] | None:
    """Delete a batch whose runs have all ended: its rows, its tasks and its runs' rows; the run ids deleted.

    None when one of its runs is queued or running. Checked in the same transaction as the deletes, and
    an ended run never becomes active again, so no worker claims a run that is being deleted.
    """
    with engine.begin() as conn:
        ids = list(conn.execute(_batch_run_ids(batch_id).distinct()).scalars())
        runs = RunRow.id.in_(_batch_run_ids(batch_id))
        if conn.execute(select(func.count()).select_from(RunRow).where(runs, RunRow.status.in_(ACTIVE))).scalar():
            return None
        conn.execute(delete(RunRow).where(runs, RunRow.status.not_in(ACTIVE)))
        conn.execute(delete(BatchTaskRow).where(BatchTaskRow.batch_id == batch_id))
        conn.execute(delete(BatchRow).where(BatchRow.id == batch_id))
    return ids
