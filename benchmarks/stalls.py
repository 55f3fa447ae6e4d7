"""Count stalls of headless notebook execution: plain nbclient against our HeadlessClient.

A *stall* (jupyter/nbclient#312) is an executed cell holding a widget whose client waits
forever for a reply that has already arrived: the kernel is idle, nothing moves. Each run here
executes one lesson top to bottom in quick mode, in a fresh kernel, in its own process; a cell
that has not finished after ``--cell-timeout`` seconds (quick-mode cells take seconds) counts
as a stall, with the cell's number, when that cell's reply was already waiting on the shell
socket (the client was not woken: #312); a timeout with no reply waiting is a *slow* cell (the
kernel was still working), counted apart. A stalled client can also be woken by its own
timeout (the poll that times out finds the reply and returns it), so the run finishes, one cell
timeout late: each run also records how long after the kernel sent each cell's reply the client
took it (``reply_lag``, the worst cell's), and a lag over :data:`LATE_REPLY` seconds counts as a
stall too ("recovered"). ``--parallel`` runs execute at once (2 keeps both cores of this
machine class busy: the stall needs load to show)::

    python benchmarks/stalls.py --client nbclient --lessons 02,07 --runs 30   # before
    python benchmarks/stalls.py --client headless --runs 30                   # after

Every run is one line of ``--out`` (JSON lines, appended as it finishes), so an interrupted
measurement resumes where it stopped; the summary counts stalls per lesson and client.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LATE_REPLY = 10.0
"""Seconds between the kernel sending a cell's reply and the client taking it, above which the
run counts as a stall even though it finished (nbclient waits up to 4 s for the last outputs)."""
NOTEBOOKS = ROOT / "notebooks"


def widget_lessons() -> list[str]:
    return sorted(
        p.stem for p in NOTEBOOKS.glob("[0-9][0-9]_*.ipynb") if "ipywidgets" in p.read_text()
    )


def run_one(lesson: str, client_name: str, cell_timeout: int) -> dict:
    """Execute ``lesson`` once in this process; what happened."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    from dqn_lessons._execution import HeadlessClient

    path = NOTEBOOKS / f"{lesson}.ipynb"
    nb = nbformat.read(path, as_version=4)
    client_class = observed(HeadlessClient if client_name == "headless" else NotebookClient)
    client = client_class(
        nb,
        kernel_name="python3",
        timeout=cell_timeout,
        startup_timeout=180,
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    start = time.perf_counter()
    outcome = {"lesson": lesson, "client": client_name, "outcome": "ok", "cell": None}
    try:
        client.execute()
    except CellTimeoutError as error:
        # a stall only if the cell's reply was already waiting on the shell socket; otherwise
        # the kernel was still working on it (a slow cell on overloaded cores, not #312)
        stalled = client.reply_waiting_at_timeout
        outcome.update(outcome="stall" if stalled else "slow", detail=str(error)[:300])
    except CellExecutionError as error:
        outcome.update(outcome="error", detail=str(error)[-300:])
    else:
        lag, cell = client.worst_reply_lag
        outcome["reply_lag"] = round(lag, 1)
        if lag > LATE_REPLY:  # finished, but only after its client sat on a waiting reply
            outcome.update(
                outcome="stall",
                cell=cell,
                detail=f"recovered: the reply of cell {cell} was taken {lag:.0f} s after the "
                "kernel sent it",
            )
    finally:
        outcome["seconds"] = round(time.perf_counter() - start, 1)
        running = [
            i
            for i, cell in enumerate(nb.cells)
            if cell.cell_type == "code" and cell.get("execution_count") is None
        ]
        if outcome["outcome"] != "ok" and running and outcome["cell"] is None:
            outcome["cell"] = running[0]
    return outcome


def observed(client_class):
    """``client_class`` that, when a cell times out, notes whether that cell's reply was already
    waiting on the shell socket (``reply_waiting_at_timeout``): the signature of the stall, a
    reply that arrived without waking the client (dqn_lessons/_execution.py says why)."""
    import zmq

    class Observed(client_class):
        reply_waiting_at_timeout = None
        worst_reply_lag = (0.0, None)  # (seconds, cell index): see async_execute_cell

        async def async_execute_cell(self, cell, cell_index, *args, **kwargs):
            """How late the client took the cell's reply: the kernel stamps the reply with the
            time it sent it (``shell.execute_reply``, kept by ``record_timing``), the client
            notes when it has it. A few seconds is the wait for the last outputs on iopub; a
            lag near the cell timeout is a stalled client woken by its timeout's poll."""
            result = await super().async_execute_cell(cell, cell_index, *args, **kwargs)
            sent = cell.get("metadata", {}).get("execution", {}).get("shell.execute_reply")
            if sent:
                lag = (datetime.now(UTC) - datetime.fromisoformat(sent)).total_seconds()
                if lag > self.worst_reply_lag[0]:
                    self.worst_reply_lag = (lag, cell_index)
            return result

        async def _async_handle_timeout(self, timeout, cell=None):
            socket = self.kc.shell_channel.socket
            # reading EVENTS re-checks the socket's state: POLLIN means a message is waiting
            self.reply_waiting_at_timeout = bool(socket.get(zmq.EVENTS) & zmq.POLLIN)
            return await super()._async_handle_timeout(timeout, cell)

    return Observed


def measure(lessons, client_name, runs, parallel, cell_timeout, out: Path) -> list[dict]:
    done = [json.loads(line) for line in out.read_text().splitlines()] if out.exists() else []
    have = Counter((r["lesson"], r["client"]) for r in done)
    # round by round, every lesson once per round: each lesson meets the others under load
    todo = [
        lesson
        for round_ in range(runs)
        for lesson in lessons
        if round_ >= have[(lesson, client_name)]
    ]
    lock = threading.Lock()
    env = dict(os.environ, DQN_LESSONS_QUICK="1", SDL_VIDEODRIVER="dummy")
    env.pop("MPLBACKEND", None)

    def one(lesson: str) -> dict:
        command = [
            sys.executable,
            __file__,
            "--one",
            lesson,
            "--client",
            client_name,
            "--cell-timeout",
            str(cell_timeout),
        ]
        process = subprocess.run(
            command, capture_output=True, text=True, env=env, timeout=cell_timeout * 40
        )
        lines = [line for line in process.stdout.splitlines() if line.startswith("{")]
        result = (
            json.loads(lines[-1])
            if lines
            else {
                "lesson": lesson,
                "client": client_name,
                "outcome": "crash",
                "detail": process.stderr[-300:],
            }
        )
        with lock:
            with out.open("a") as file:
                file.write(json.dumps(result) + "\n")
                file.flush()
                os.fsync(file.fileno())
            print(
                f"{lesson} [{client_name}]: {result['outcome']} in {result.get('seconds', '?')} s"
                + (f" at cell {result['cell']}" if result.get("cell") is not None else ""),
                flush=True,
            )
        return result

    out.parent.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(parallel) as pool:
        list(pool.map(one, todo))
    return [json.loads(line) for line in out.read_text().splitlines()]


def summary(results: list[dict]) -> str:
    rows = Counter((r["lesson"], r["client"], r["outcome"]) for r in results)
    keys = sorted({(r["lesson"], r["client"]) for r in results})
    lines = [
        "| lesson | client | runs | stalls | slow cells | errors | median s |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for lesson, client in keys:
        mine = [r for r in results if (r["lesson"], r["client"]) == (lesson, client)]
        seconds = sorted(r.get("seconds", 0) for r in mine)
        lines.append(
            f"| {lesson} | {client} | {len(mine)} | {rows[(lesson, client, 'stall')]} | "
            f"{rows[(lesson, client, 'slow')]} | "
            f"{rows[(lesson, client, 'error')] + rows[(lesson, client, 'crash')]} | "
            f"{seconds[len(seconds) // 2]:.0f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--client", choices=["headless", "nbclient"], default="headless")
    parser.add_argument(
        "--lessons", default=None, help="comma-separated (default: every widget lesson)"
    )
    parser.add_argument("--runs", type=int, default=30, help="runs per lesson (default 30)")
    parser.add_argument("--parallel", type=int, default=2, help="runs at once (default 2)")
    parser.add_argument("--cell-timeout", type=int, default=150, help="seconds (default 150)")
    parser.add_argument("--out", type=Path, default=Path("build/stalls.jsonl"))
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(run_one(args.one, args.client, args.cell_timeout)), flush=True)
        return 0
    known = widget_lessons()
    lessons = args.lessons.split(",") if args.lessons else known
    unknown = [lesson for lesson in lessons if lesson not in {k[:2] for k in known} | set(known)]
    if unknown:
        raise SystemExit(f"--lessons: unknown {unknown}; widget lessons are {known}")
    lessons = [next(k for k in known if k == lesson or k[:2] == lesson) for lesson in lessons]
    results = measure(lessons, args.client, args.runs, args.parallel, args.cell_timeout, args.out)
    print(summary(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
