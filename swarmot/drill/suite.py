"""Several scenarios, each on its own network, `jobs` at a time (thin shell over `drill_run.py`)."""

from __future__ import annotations

import json
import threading
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from swarmot.drill.checker import Check, Verdict
from swarmot.drill.drill_report import results_document, table
from swarmot.drill.drill_run import DrillAborted, DrillSettings, ScenarioRun
from swarmot.drill.drill_scenarios import Scenario
from swarmot.drill.netns import DrillEnvError
from swarmot.mission import Mission
from swarmot.processes import ProcessError


def error_verdict(name: str, message: str) -> Verdict:
    return Verdict(name, [Check("drill ran", False, message)], {"waypoints": 0})


def run_suite(scenarios: list[Scenario], mission: Mission, out: Path, *, jobs: int = 5,
              settings: DrillSettings = DrillSettings(), repo: Path | None = None,
              progress: Callable[[str], None] | None = None) -> tuple[list[Verdict], dict]:
    """Run `scenarios` (slot k+1 for the k-th), write `out/results.json`; (verdicts, document)."""
    out.mkdir(parents=True, exist_ok=True)
    abort = threading.Event()
    started = time.monotonic()
    verdicts: dict[str, Verdict] = {}
    errors: dict[str, str] = {}
    say = progress or (lambda _msg: None)

    def one(slot: int, sc: Scenario) -> None:
        say(f"{sc.name}: starting ({sc.title})")
        t0 = time.monotonic()
        try:
            run = ScenarioRun(sc, mission, out / sc.name, slot=slot, settings=settings, repo=repo,
                              seed=slot, abort=abort)
            v = run.run()
        except DrillAborted:
            v, errors[sc.name] = error_verdict(sc.name, "interrupted"), "interrupted"
        except (DrillEnvError, ProcessError, OSError, ValueError) as exc:
            errors[sc.name] = str(exc)
            v = error_verdict(sc.name, str(exc))
        except Exception as exc:  # noqa: BLE001 - one scenario's bug must not hide the others
            errors[sc.name] = f"{type(exc).__name__}: {exc}"
            (out / f"{sc.name}.traceback.txt").write_text(traceback.format_exc())
            v = error_verdict(sc.name, errors[sc.name])
        verdicts[sc.name] = v
        say(f"{sc.name}: {'PASS' if v.ok else 'FAIL'} in {time.monotonic() - t0:.0f} s")

    pool = ThreadPoolExecutor(max_workers=max(1, jobs), thread_name_prefix="drill")
    futures = [pool.submit(one, k + 1, sc) for k, sc in enumerate(scenarios)]
    try:
        for f in futures:
            while not f.done():
                time.sleep(0.2)  # wake up for Ctrl-C / SIGTERM in the main thread
    except BaseException:
        abort.set()  # every running scenario stops and tears its network down
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    ordered = [verdicts[sc.name] for sc in scenarios if sc.name in verdicts]
    doc = results_document(ordered, mission=mission.name, wall_s=time.monotonic() - started, jobs=jobs,
                           errors=errors)
    (out / "results.json").write_text(json.dumps(doc, indent=1))
    (out / "table.txt").write_text(table(ordered) + "\n")
    return ordered, doc
