"""Helpers of the frontend's tests: hand-made plan steps, a stand-in tool pose, a live app."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from helpers import LiveUvicorn, bundle, wait_for

from planner.logic import ActionName
from planner.plan import ActionRecord, BoundTiming, Failure, Holding, PlanStep, Trajectory


def make_step(
    order: int,
    element: str,
    *,
    n_dof: int = 6,
    agents: tuple[str, ...] = ("crane", "mobile"),
    holds: bool = True,
    psi: float | None = -1.0,
    needs_support: bool = False,
    base: dict[str, np.ndarray] | None = None,
) -> PlanStep:
    """A plan step shaped like the engine's without paths: switching configurations at
    t = 0, 2, 4, 6, 8 s; the crane holds from 2 to 6 s, the mobile robot from 4 to 8 s.

    Agent ``a``'s joint values are ``order + k/10`` at switch ``k`` (easy to interpolate), or
    ``base[a] + k/20`` when ``base`` gives real configurations.
    """
    t = [0.0, 2.0, 4.0, 6.0, 8.0]

    def q(agent: str, k: int) -> list[float]:
        if base is not None:
            return [float(v) + k / 20 for v in base[agent]]
        return [order + k / 10] * n_dof

    trajectories = [Trajectory(agent=a, t=t, q=[q(a, k) for k in range(5)]) for a in agents]
    holding = (
        [
            Holding(
                agent="crane",
                t_start=2.0,
                t_end=6.0,
                grasp_position=[0.0, 0.0, -0.5],
                grasp_quaternion_wxyz=[1.0, 0.0, 0.0, 0.0],
            ),
            Holding(
                agent="mobile",
                t_start=4.0,
                t_end=8.0,
                grasp_position=[0.5, 0.0, 0.0],
                grasp_quaternion_wxyz=[1.0, 0.0, 0.0, 0.0],
            ),
        ]
        if holds
        else []
    )
    sequence: list[tuple[ActionName, str]] = [
        ("pick", "crane"),
        ("liftUp", "crane"),
        ("handover", "mobile"),
        ("place", "mobile"),
    ]
    actions = [
        ActionRecord(action=name, agent=agent, element=element, t_start=2.0 * i, t_end=2.0 * i + 2)
        for i, (name, agent) in enumerate(sequence)
    ]
    return PlanStep(
        order=order,
        subgoal=order,
        element=element,
        actions=actions,
        duration=8.0,
        trajectories=trajectories,
        holding=holding,
        psi=psi,
        stable=not needs_support,
        needs_support=needs_support,
        support_note="hold it at its left end" if needs_support else None,
        support_parts=[element] if needs_support else [],
        timings=[
            BoundTiming(bound="stab", seconds=0.002, outcome="feasible"),
            BoundTiming(bound="seq", seconds=0.4, outcome="feasible", restarts=2),
        ],
        restarts=2 if order == 0 else 0,
    )


def translation_tool(_agent: str, q: np.ndarray) -> np.ndarray:
    """A stand-in tool pose: the first three joints are the tool's position."""
    T = np.eye(4)
    T[:3, 3] = q[:3]
    return T


# --- a live server -------------------------------------------------------------------------

REPO = Path(__file__).resolve().parents[2]
#: The backend tests' stand-in engine (fast, deterministic steps without holds).
STANDIN_DIR = REPO / "tests" / "backend"
STANDIN = "standin_engine:plan_design"


def settings_for(tmp_path: Path, **over: Any) -> Any:
    """Service settings for a test: its own SQLite file, short intervals, no preload."""
    from backend.settings import Settings

    values: dict[str, Any] = {
        "database_url": f"sqlite:///{tmp_path / 'montage.sqlite'}",
        "data_dir": tmp_path,
        "lease_seconds": 10.0,
        "heartbeat_seconds": 1.0,
        "reap_seconds": 1.0,
        "poll_seconds": 0.2,
        "sse_poll_seconds": 0.05,
        "progress_seconds": 0.2,
        "preload": (),
        **over,
    }
    return Settings(**values)


class LiveApp(LiveUvicorn):
    """The whole app (API, workers, pages, review) on a real uvicorn in a thread, on a free
    loopback port (the server of the backend tests' LiveServer, with websockets)."""

    def __init__(self, settings: Any) -> None:
        from backend.api import create_app

        super().__init__(create_app(settings), join_seconds=20, ws="websockets-sansio")


def zip_bundle(
    meshes: dict[str, Any], name: str = "test", paths: dict[str, str] | None = None
) -> bytes:
    """A ``montage.design/1`` ZIP of meshes (id → trimesh) in world coordinates; ``paths``
    points elements at other mesh files than their own (to break a bundle)."""
    elements = [{"id": eid, "mesh": (paths or {}).get(eid, f"meshes/{eid}.obj")} for eid in meshes]
    return bundle(meshes, elements, name=name)


def wait_job(client: httpx.Client, job_id: int, timeout: float = 120) -> dict[str, Any]:
    """Poll a job until it has ended."""
    final = ("succeeded", "failed", "cancelled")
    job: dict[str, Any] = wait_for(
        lambda: (j := client.get(f"/api/jobs/{job_id}").json())["status"] in final and j,
        timeout,
        0.2,
    )
    return job


class FakeViewer:
    """A websocket client in place of viser's page: it offers viser's subprotocol and sends
    the first camera message, which is when viser counts a client as connected."""

    PROTOCOL = "viser-v1.1.1"

    def __init__(self, url: str) -> None:
        import msgspec
        from viser import _messages
        from websockets.sync.client import connect

        self.ws = connect(url, subprotocols=[self.PROTOCOL], max_size=None, max_queue=None)  # type: ignore[list-item]
        camera = _messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0),
            position=(3.0, 3.0, 3.0),
            fov=1.0,
            near=0.01,
            far=1000.0,
            image_height=600,
            image_width=800,
            look_at=(0.0, 0.0, 0.0),
            up_direction=(0.0, 0.0, 1.0),
        )
        self.ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))

    def close(self) -> None:
        """Close the connection (the review session ends)."""
        self.ws.close()


class PlanWriter:
    """Stores a job's plan as a worker would, step by step, through the service's job queue
    (with ``executor="none"`` no worker competes for the job): the review then reads real
    rows over the real API, at the pace the test chooses."""

    def __init__(self, app: LiveApp, job_id: int) -> None:
        from backend.services.queue import JobQueue

        state = app.app.state.montage
        self.queue = JobQueue(state.store, state.settings)
        claim = self.queue.claim_next("test-writer")
        assert claim is not None and claim.job_id == job_id, claim
        self.claim = claim
        self.steps: list[PlanStep] = []
        self.subgoal = 0

    def solve(self, *steps: PlanStep, n_h: int = 1) -> None:
        """One solved subgoal: its events and its steps, stored in one transaction."""
        started = {
            "type": "subgoal_started",
            "subgoal": self.subgoal,
            "n_h": n_h,
            "parts_placed": len(self.steps),
        }
        self.steps += steps
        solved = {
            "type": "subgoal_solved",
            "subgoal": self.subgoal,
            "n_h": n_h,
            "seconds": 0.5,
            "parts_placed": len(self.steps),
            "steps": [{"order": s.order, "element": s.element} for s in steps],
        }
        assert self.queue.record(self.claim, [started, solved], list(steps)).held
        self.subgoal += 1

    def finish(self, total: int, failures: Sequence[Failure] = ()) -> None:
        """Close the job as succeeded with the plan of the steps stored (and ``failures``,
        the parts it did not place)."""
        from planner.plan import Plan, PlanSummary

        summary = PlanSummary(
            parts_total=total,
            parts_placed=len(self.steps),
            planning_seconds=1.0,
            construction_seconds=sum(s.duration for s in self.steps),
            subgoals=self.subgoal,
            failures=list(failures),
        )
        plan = Plan(
            design_name="test",
            design_hash="",
            steps=self.steps,
            summary=summary,
            status="complete" if len(self.steps) == total else "partial",
        )
        assert self.queue.finish(self.claim, "succeeded", plan=plan)
