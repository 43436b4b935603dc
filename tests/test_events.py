"""Event kinds: an enum the shipped code emits, user kinds registered, anything else refused."""

from __future__ import annotations

import json

import pytest
from test_loader import errors

from bt_blind.events import Event, EventKind, EventLog, checked_kind, register_event_kind
from bt_blind.loader import load_tree_text


def test_a_kind_is_logged_as_its_value_and_compares_equal_to_it() -> None:
    log = EventLog()
    seen: list[Event] = []
    log.subscribe(seen.append)
    log.emit(Event(1.0, EventKind.OBJECT_BINNED, "Drop", "in the basket"))
    (e,) = log.events
    assert e.kind == "object_binned" and type(e.kind) is str  # plain data in the log
    assert e.kind == EventKind.OBJECT_BINNED and seen == [e]
    assert json.loads(json.dumps(e.to_json()))["kind"] == "object_binned"
    assert log.of_kind(EventKind.OBJECT_BINNED) == [e] == log.of_kind("object_binned")
    assert f"{EventKind.SKIN_CONTACT}" == "skin_contact"


def test_an_unknown_kind_is_refused_where_it_is_emitted_with_a_did_you_mean() -> None:
    log = EventLog()
    with pytest.raises(
        ValueError, match="unknown event kind 'skin_contcat'; did you mean 'skin_contact'"
    ):
        log.emit(Event(0.0, "skin_contcat", "Descend", "contact"))
    assert log.events == []


def test_a_users_own_kind_is_registered_once_and_then_emitted() -> None:
    with pytest.raises(ValueError, match="unknown event kind 'lamp_blinked_test'"):
        checked_kind("lamp_blinked_test")
    assert register_event_kind("lamp_blinked_test") == "lamp_blinked_test"
    log = EventLog()
    log.emit(Event(0.0, "lamp_blinked_test", "Lamp", "blink"))
    assert [e.kind for e in log.events] == ["lamp_blinked_test"]
    for bad in ("Lamp", "lamp blinked", "", "1lamp"):
        with pytest.raises(ValueError, match="lowercase identifier"):
            register_event_kind(bad)


def test_a_misspelt_kind_in_a_tree_file_is_a_located_load_error() -> None:
    (e,) = errors("root:\n  behaviour: Event\n  params: {kind: objet_binned, message: done}\n")
    assert e.startswith("t.yaml:3:11: Event params: unknown event kind 'objet_binned'; ")
    assert "did you mean 'object_binned'?" in e
    load_tree_text("root:\n  behaviour: Event\n  params: {kind: object_binned}\n", "t.yaml")


def test_a_behaviour_that_emits_an_unregistered_kind_stops_the_run_with_a_setup_error(
    null_rig,
) -> None:
    from py_trees.common import Status

    from bt_blind.behaviour import BlindBehaviour
    from bt_blind.errors import SetupError
    from bt_blind.registry import Registry
    from bt_blind.runner import Runner

    class Chatty(BlindBehaviour):
        """Emits a kind nobody registered."""

        NAME = "Chatty"

        def update(self) -> Status:
            self.emit("chatter", "hello")
            return Status.SUCCESS

    loaded = load_tree_text("root: {behaviour: Chatty}\n", "t.yaml", registry=Registry([Chatty]))
    with pytest.raises(SetupError, match="unknown event kind 'chatter'") as e:
        Runner(loaded, null_rig).run()
    assert e.value.exit_code == 2 and null_rig.stopped  # the rig stopped before the report
