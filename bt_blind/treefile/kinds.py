"""The composite and decorator node kinds of the tree format, their arguments and builders.

Each :class:`Kind` lists its arguments with types (the loader checks them and
the JSON Schema is generated from them) and a ``build`` function that makes the
py_trees node from checked values and the already built children. Time
measuring decorators come from :mod:`bt_blind.decorators` (rig clock).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import OneShotPolicy, ParallelPolicy, Status

from bt_blind import decorators as bt_decorators
from bt_blind.treefile.types import ANY, BOOL, INT, STR, TypeSpec
from bt_blind.treefile.types import FLOAT as _FLOAT

__all__ = ["Arg", "Kind", "KINDS", "COMPOSITES", "DECORATORS"]

Behaviour = py_trees.behaviour.Behaviour


@dataclass(frozen=True)
class Arg:
    """One argument of a composite or decorator.

    ``key_type`` is set for arguments that name a blackboard key (resolved in the
    node's namespace and type-checked like a port of that type).
    """

    type: TypeSpec
    required: bool = False
    default: Any = None
    doc: str = ""
    key_type: str | None = None


@dataclass(frozen=True)
class Kind:
    """A node kind other than a behaviour: ``sequence``, ``retry``, ``timeout``..."""

    name: str
    type_name: str
    category: str  # "composite" or "decorator"
    doc: str
    args: dict[str, Arg] = field(default_factory=dict)
    build: Callable[[str, dict[str, Any], list[Behaviour]], Behaviour] | None = None
    check: Callable[[dict[str, Any]], list[tuple[str, str]]] | None = None


def _lit(*choices: Any) -> TypeSpec:
    return TypeSpec("literal", choices=tuple(choices))


_NAME_DOC = "node name (unique among its siblings); defaults to the kind's name"


# --------------------------------------------------------------------------- composites


def _build_sequence(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return py_trees.composites.Sequence(name=name, memory=v["memory"], children=children)


def _build_selector(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return py_trees.composites.Selector(name=name, memory=v["memory"], children=children)


def _build_parallel(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    policy_name = v["policy"]
    sync = v.get("synchronise")
    if sync is None:
        sync = policy_name != "one"
    policy: ParallelPolicy.Base
    if policy_name == "one":
        policy = ParallelPolicy.SuccessOnOne()
    elif policy_name == "selected":
        chosen = [c for c in children if c.name in set(v.get("selected") or ())]
        policy = ParallelPolicy.SuccessOnSelected(children=chosen, synchronise=bool(sync))
    else:
        policy = ParallelPolicy.SuccessOnAll(synchronise=bool(sync))
    return py_trees.composites.Parallel(name=name, policy=policy, children=children)


def _check_parallel(v: dict[str, Any]) -> list[tuple[str, str]]:
    out = []
    if v.get("policy") == "one" and v.get("synchronise"):
        out.append(("synchronise", "policy 'one' cannot be synchronised (set synchronise: false)"))
    if v.get("policy") == "selected" and not v.get("selected"):
        out.append(("selected", "policy 'selected' needs 'selected: [child names]'"))
    if v.get("policy") != "selected" and v.get("selected"):
        out.append(("selected", "'selected' is only used with policy 'selected'"))
    return out


_MEMORY_DOC = (
    "true: resume at the running child on the next tick; "
    "false: re-evaluate from the first child every tick"
)

COMPOSITES: dict[str, Kind] = {
    "sequence": Kind(
        "sequence",
        "Sequence",
        "composite",
        "Tick children in order; fail at the first failure, succeed when all succeed.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "memory": Arg(BOOL, required=True, doc=_MEMORY_DOC),
        },
        _build_sequence,
    ),
    "selector": Kind(
        "selector",
        "Selector",
        "composite",
        "Tick children in priority order; succeed at the first success, fail when all fail.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "memory": Arg(BOOL, required=True, doc=_MEMORY_DOC),
        },
        _build_selector,
    ),
    "parallel": Kind(
        "parallel",
        "Parallel",
        "composite",
        "Tick every child every tick; fail if one fails, succeed per the policy.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "policy": Arg(
                _lit("all", "one", "selected"),
                default="all",
                doc="succeed when all children, one child, or the 'selected' children succeed",
            ),
            "synchronise": Arg(
                BOOL,
                doc="skip children that already succeeded until the policy is met "
                "(default true for 'all'/'selected'; must be false for 'one')",
            ),
            "selected": Arg(
                TypeSpec("seq", (STR,)), doc="names of the children policy 'selected' waits for"
            ),
        },
        _build_parallel,
        _check_parallel,
    ),
}


# --------------------------------------------------------------------------- decorators


def _simple(cls: type) -> Callable[[str, dict[str, Any], list[Behaviour]], Behaviour]:
    def build(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
        return cls(name=name, child=children[0])

    return build


def _build_retry(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return py_trees.decorators.Retry(name=name, child=children[0], num_failures=v["num_failures"])


def _build_repeat(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    cls = bt_decorators.RepeatWithinTick if v.get("within_tick") else py_trees.decorators.Repeat
    return cls(name=name, child=children[0], num_success=v["num_success"])


def _build_timeout(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return bt_decorators.Timeout(name=name, child=children[0], duration=v["duration"])


_ONE_SHOT = {
    "on_completion": OneShotPolicy.ON_COMPLETION,
    "on_successful_completion": OneShotPolicy.ON_SUCCESSFUL_COMPLETION,
}


def _build_one_shot(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return py_trees.decorators.OneShot(name=name, child=children[0], policy=_ONE_SHOT[v["policy"]])


def _build_eternal_guard(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return py_trees.decorators.EternalGuard(
        name=name,
        child=children[0],
        condition=bt_decorators.blackboard_condition(v["key"], v["op"], v.get("value")),
        blackboard_keys=[v["key"]],
    )


_STATUS = {"success": Status.SUCCESS, "failure": Status.FAILURE, "running": Status.RUNNING}


def _build_condition(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return py_trees.decorators.Condition(name=name, child=children[0], status=_STATUS[v["status"]])


def _build_status_to_bb(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return py_trees.decorators.StatusToBlackboard(
        name=name, child=children[0], variable_name=v["key"]
    )


def _build_for_each(name: str, v: dict[str, Any], children: list[Behaviour]) -> Behaviour:
    return py_trees.decorators.ForEach(
        name=name, child=children[0], source_key=v["source_key"], target_key=v["target_key"]
    )


def _check_retry(v: dict[str, Any]) -> list[tuple[str, str]]:
    n = v.get("num_failures")
    return (
        [("num_failures", f"must be at least 1 (got {n})")] if isinstance(n, int) and n < 1 else []
    )


def _check_repeat(v: dict[str, Any]) -> list[tuple[str, str]]:
    n = v.get("num_success")
    if isinstance(n, int) and n != -1 and n < 1:
        return [("num_success", f"must be at least 1, or -1 to repeat forever (got {n})")]
    return []


def _check_timeout(v: dict[str, Any]) -> list[tuple[str, str]]:
    d = v.get("duration")
    if isinstance(d, float) and not d > 0:
        return [("duration", f"must be a positive number of seconds (got {d:g})")]
    return []


_OPS = tuple(bt_decorators.CONDITION_OPS) + ("exists", "missing")

_CONVERTERS = {
    "running_is_failure": (py_trees.decorators.RunningIsFailure, "RUNNING becomes FAILURE."),
    "running_is_success": (py_trees.decorators.RunningIsSuccess, "RUNNING becomes SUCCESS."),
    "failure_is_success": (py_trees.decorators.FailureIsSuccess, "FAILURE becomes SUCCESS."),
    "failure_is_running": (py_trees.decorators.FailureIsRunning, "FAILURE becomes RUNNING."),
    "success_is_failure": (py_trees.decorators.SuccessIsFailure, "SUCCESS becomes FAILURE."),
    "success_is_running": (py_trees.decorators.SuccessIsRunning, "SUCCESS becomes RUNNING."),
}

DECORATORS: dict[str, Kind] = {
    "retry": Kind(
        "retry",
        "Retry",
        "decorator",
        "Re-run a failing child; fail after num_failures failures.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "num_failures": Arg(INT, required=True, doc="failures allowed"),
        },
        _build_retry,
        _check_retry,
    ),
    "repeat": Kind(
        "repeat",
        "Repeat",
        "decorator",
        "Re-run a succeeding child; succeed after num_success successes (-1: forever).",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "num_success": Arg(INT, required=True, doc="successes to reach, -1 for forever"),
            "within_tick": Arg(
                BOOL,
                default=False,
                doc="run a child that succeeded again in the same tick (as BT.CPP's Repeat "
                "runs a synchronous child); false: on the next tick (py_trees' Repeat)",
            ),
        },
        _build_repeat,
        _check_repeat,
    ),
    "inverter": Kind(
        "inverter",
        "Inverter",
        "decorator",
        "Swap SUCCESS and FAILURE.",
        {"name": Arg(STR, doc=_NAME_DOC)},
        _simple(py_trees.decorators.Inverter),
    ),
    "timeout": Kind(
        "timeout",
        "Timeout",
        "decorator",
        "Fail (stopping the child) after duration seconds of RIG time.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "duration": Arg(_FLOAT, required=True, doc="seconds of rig time"),
        },
        _build_timeout,
        _check_timeout,
    ),
    "one_shot": Kind(
        "one_shot",
        "OneShot",
        "decorator",
        "Run the child to completion once; afterwards return its final status without ticking it.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "policy": Arg(
                _lit("on_completion", "on_successful_completion"),
                default="on_successful_completion",
                doc="latch on any completion, or only on success (failures are re-run)",
            ),
        },
        _build_one_shot,
    ),
    "eternal_guard": Kind(
        "eternal_guard",
        "EternalGuard",
        "decorator",
        "Check a blackboard condition before every tick of the child; fail (stopping it) when false.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "key": Arg(STR, required=True, doc="blackboard key to test", key_type="any"),
            "op": Arg(_lit(*_OPS), default="truthy", doc="comparison with value"),
            "value": Arg(ANY, doc="value compared against"),
        },
        _build_eternal_guard,
    ),
    "condition": Kind(
        "condition",
        "Condition",
        "decorator",
        "RUNNING until the child returns the given status, then SUCCESS.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "status": Arg(
                _lit("success", "failure", "running"), required=True, doc="status to wait for"
            ),
        },
        _build_condition,
    ),
    "pass_through": Kind(
        "pass_through",
        "PassThrough",
        "decorator",
        "Reflect the child's status unchanged.",
        {"name": Arg(STR, doc=_NAME_DOC)},
        _simple(py_trees.decorators.PassThrough),
    ),
    "count": Kind(
        "count",
        "Count",
        "decorator",
        "Count the child's ticks and outcomes (for introspection).",
        {"name": Arg(STR, doc=_NAME_DOC)},
        _simple(py_trees.decorators.Count),
    ),
    "status_to_blackboard": Kind(
        "status_to_blackboard",
        "StatusToBlackboard",
        "decorator",
        "Write the child's status to a blackboard key.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "key": Arg(STR, required=True, doc="key written with the status", key_type="Status"),
        },
        _build_status_to_bb,
    ),
    "for_each": Kind(
        "for_each",
        "ForEach",
        "decorator",
        "Run the child once per item of the list under source_key, the item under target_key.",
        {
            "name": Arg(STR, doc=_NAME_DOC),
            "source_key": Arg(STR, required=True, doc="key holding the list", key_type="any"),
            "target_key": Arg(STR, required=True, doc="key set to each item", key_type="any"),
        },
        _build_for_each,
    ),
}
for _name, (_cls, _doc) in _CONVERTERS.items():
    DECORATORS[_name] = Kind(
        _name, _cls.__name__, "decorator", _doc, {"name": Arg(STR, doc=_NAME_DOC)}, _simple(_cls)
    )

#: Every kind a node may have besides ``behaviour`` and ``subtree``.
KINDS: dict[str, Kind] = {**COMPOSITES, **DECORATORS}
