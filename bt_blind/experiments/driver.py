"""Drive a campaign: skip what DIR already holds, run the rest on an executor, record each result.

The parent process is the only writer of the results file: workers return
result dicts, the driver appends each one (flushed) as soon as it arrives, so a
kill at any moment loses at most the runs that were in flight, which the next
invocation runs again. Runs that end "INTERRUPTED" (a Ctrl-C reached a runner)
are not results and are not recorded.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from bt_blind.experiments.campaigns import RunSpec
from bt_blind.experiments.executors import Outcome
from bt_blind.experiments.store import ResultStore
from bt_blind.status import RunStatus

__all__ = ["CampaignProgress", "CampaignSummary", "run_campaign", "success_rate"]


class _Executor(Protocol):
    workers: int

    def run(self, specs: Sequence[RunSpec]) -> Any: ...

    def close(self) -> None: ...


def success_rate(results: Sequence[dict[str, Any]]) -> float | None:
    """Fraction of objects binned over all results that had objects (None if none had any)."""
    total = 0
    binned = 0
    for r in results:
        t, n = r.get("objects_total"), r.get("objects_in_bin")
        if isinstance(t, int) and t > 0 and isinstance(n, int):
            total += t
            binned += n
    return binned / total if total else None


@dataclass
class CampaignProgress:
    """What a progress display is told after each run (and once at the start)."""

    total: int
    done: int
    skipped: int
    new: int
    errors: int
    success: float | None
    last: Outcome | None = None


@dataclass
class CampaignSummary:
    """The end of a campaign invocation."""

    out: Path
    total: int
    skipped: int
    new: int
    errors: int
    success: float | None
    complete: bool
    results: list[dict[str, Any]] = field(default_factory=list)


def run_campaign(
    specs: Sequence[RunSpec],
    out: str | Path,
    executor: _Executor,
    *,
    manifest: dict[str, Any],
    on_progress: Callable[[CampaignProgress], None] | None = None,
) -> CampaignSummary:
    """Run the specs not yet recorded in ``out`` and record each result as it comes.

    ``manifest`` pins the campaign (name, seed, tree) in ``out/campaign.json``.
    Raises UsageError (from the store) for a locked or mismatching directory.
    A KeyboardInterrupt stops the executor and propagates after the results
    so far are safely on disk.
    """
    with ResultStore(out, manifest) as store:
        todo = store.pending(specs)
        wanted = {s.run_id for s in specs}
        kept = [r for rid, r in store.done.items() if rid in wanted]
        skipped = len(specs) - len(todo)
        new = errors = 0

        def progress(last: Outcome | None) -> None:
            if on_progress is not None:
                on_progress(
                    CampaignProgress(
                        total=len(specs),
                        done=skipped + new,
                        skipped=skipped,
                        new=new,
                        errors=errors,
                        success=success_rate(kept),
                        last=last,
                    )
                )

        progress(None)
        if todo:
            try:
                for outcome in executor.run(todo):
                    if outcome.error is not None:
                        errors += 1
                        store.append_error(
                            outcome.spec.run_id, outcome.error, outcome.spec.to_json()
                        )
                    elif (
                        outcome.result is not None
                        and outcome.result.get("status") != RunStatus.INTERRUPTED
                    ):
                        if store.append(outcome.result):
                            new += 1
                            kept.append(store.done[outcome.spec.run_id])
                    progress(outcome)
            finally:
                executor.close()
        return CampaignSummary(
            out=Path(out),
            total=len(specs),
            skipped=skipped,
            new=new,
            errors=errors,
            success=success_rate(kept),
            complete=skipped + new == len(specs),
            results=kept,
        )
