"""The viewer's panels, each a rich renderable: tree, header, blackboard, events, timing.

Each panel draws from a :class:`~bt_blind.viz.model.ViewState` only, so the live
run, the plain snapshots and the replay look the same. Without colour (NO_COLOR,
a pipe) every status still reads from its glyph, and the running path and
changed blackboard keys from their markers.
"""

from __future__ import annotations

from typing import Any

from rich.console import Console, ConsoleOptions, RenderResult
from rich.table import Table
from rich.text import Text

from bt_blind.events import EventKind
from bt_blind.viz.model import TreeSpec, ViewState, format_value, running_path

__all__ = [
    "GLYPHS",
    "TreeView",
    "TreePanel",
    "HeaderPanel",
    "BlackboardPanel",
    "EventsPanel",
    "TimingPanel",
    "timing_table",
]

#: Status -> (glyph, style).
GLYPHS: dict[str, tuple[str, str]] = {
    "SUCCESS": ("✔", "green"),
    "FAILURE": ("✘", "red"),
    "RUNNING": ("▶", "yellow"),
    "INVALID": ("·", "dim"),
}

_KIND_MARK = {
    "sequence": "→",
    "selector": "?",
    "parallel": "⇉",
    "decorator": "◇",
    "subtree": "▣",
}

_EVENT_STYLE = {
    "skin_contact": "magenta",
    "ft_contact": "cyan",
    "grasp_attempt": "blue",
    "grasp_result": "bold blue",
    "object_binned": "bold green",
    "failure": "bold red",
    "fault": "bold red reverse",
    "info": "dim",
}


class TreeView:
    """Which nodes are collapsed and which one the cursor is on: the tree's view settings.

    ``collapsed`` is ``None`` while it is automatic (subtrees fold when the tree
    does not fit the panel); the first explicit toggle fixes it.
    """

    def __init__(self, spec: TreeSpec) -> None:
        """Automatic folding, no cursor."""
        self.spec = spec
        self.collapsed: set[int] | None = None
        self.cursor: int | None = None

    def foldable(self, node_id: int) -> bool:
        """Whether a node has children to fold."""
        return bool(self.spec.nodes[node_id].children)

    def auto_collapsed(
        self, height: int | None, running: set[int] | frozenset = frozenset()
    ) -> set[int]:
        """The nodes to fold so that the tree fits ``height`` lines.

        Subtrees off the running path fold first (largest first), then those on it,
        then composites from the deepest level up.
        """
        n = len(self.spec.nodes)
        if height is None or n <= height:
            return set()
        subs = [x for x in self.spec.nodes if x.is_subtree and x.children]
        subs.sort(key=lambda x: (x.id in running, -len(self.spec.subtree_ids(x.id))))
        folded: set[int] = set()
        for x in subs:
            folded.add(x.id)
            if len(self.visible(folded)) <= height:
                return folded
        depths = sorted({x.depth for x in self.spec.nodes if x.children}, reverse=True)
        for d in depths:
            folded |= {x.id for x in self.spec.nodes if x.children and x.depth == d and d > 0}
            if len(self.visible(folded)) <= height:
                break
        return folded

    def effective(
        self, height: int | None, running: set[int] | frozenset = frozenset()
    ) -> set[int]:
        """The folded set in force for a panel of ``height`` lines."""
        if self.collapsed is not None:
            return self.collapsed
        return self.auto_collapsed(height, running)

    def visible(self, folded: set[int]) -> list[int]:
        """Ids shown when ``folded`` nodes hide their descendants, in pre-order."""
        out: list[int] = []
        stack = [0] if self.spec.nodes else []
        while stack:
            i = stack.pop()
            out.append(i)
            if i not in folded:
                stack.extend(reversed(self.spec.nodes[i].children))
        return out

    def toggle(self, node_id: int, height: int | None = None) -> None:
        """Fold or unfold one node (fixes the automatic folding first)."""
        if self.collapsed is None:
            self.collapsed = set(self.auto_collapsed(height))
        if not self.foldable(node_id):
            return
        if node_id in self.collapsed:
            self.collapsed.discard(node_id)
        else:
            self.collapsed.add(node_id)

    def expand_all(self) -> None:
        """Unfold every node."""
        self.collapsed = set()

    def collapse_subtrees(self) -> None:
        """Fold every subtree (and composites, if the tree has no subtrees)."""
        subs = {x.id for x in self.spec.nodes if x.is_subtree and x.children}
        if not subs:
            subs = {x.id for x in self.spec.nodes if x.children and x.depth > 0}
        self.collapsed = subs

    def move(self, delta: int, height: int | None = None) -> None:
        """Move the cursor by ``delta`` visible rows."""
        rows = self.visible(self.effective(height))
        if not rows:
            return
        if self.cursor not in rows:
            self.cursor = rows[0]
            return
        idx = rows.index(self.cursor) + delta
        self.cursor = rows[max(0, min(len(rows) - 1, idx))]


class TreePanel:
    """The tree: a glyph and colour per node status, the running path highlighted.

    Folded nodes show how many nodes they hide and, if one of them runs, which.
    If even the folded tree is taller than the panel, a window around the cursor
    (or the deepest running node) is shown.
    """

    def __init__(
        self,
        state: ViewState,
        view: TreeView | None = None,
        *,
        height: int | None = None,
        show_types: bool = True,
    ) -> None:
        """``height`` limits the lines (None: the console's options decide, else unlimited)."""
        self.state = state
        self.view = view or TreeView(state.spec)
        self.height = height
        self.show_types = show_types

    def lines(self, height: int | None = None) -> list[Text]:
        """The panel's lines, fitted to ``height``."""
        spec, status = self.state.spec, self.state.status
        if not spec.nodes:
            return [Text("(empty tree)", style="dim")]
        path = running_path(spec, status)
        folded = self.view.effective(height, path)
        rows = self.view.visible(folded)
        out: list[Text] = []
        prefixes = self._prefixes(rows)
        for i in rows:
            n = spec.nodes[i]
            glyph, style = GLYPHS.get(status[i], ("?", ""))
            on_path = i in path
            t = Text()
            t.append(prefixes[i], style="dim")
            if self.view.cursor == i:
                t.append("›", style="bold")
            else:
                t.append(" ")
            t.append(glyph, style=style)
            t.append(" ")
            if n.children:
                t.append("▸ " if i in folded else "▾ ", style="dim")
            if n.subtree and n.kind != "subtree":
                t.append("▣ ", style="bold dim")
            mark = _KIND_MARK.get(n.kind) or ("◇" if n.kind != "behaviour" and n.children else "")
            if mark:
                t.append(mark + " ", style="bold dim")
            name_style = "bold reverse " + style if on_path else style
            t.append(n.name, style=name_style.strip())
            if on_path:
                t.append(" ◀", style="bold yellow")
            if self.show_types and n.type_name and n.type_name != n.name:
                t.append(f"  {n.type_name}", style="dim italic")
            if i in folded:
                hidden = spec.subtree_ids(i)[1:]
                t.append(f"  (+{len(hidden)})", style="dim")
                inner = [j for j in hidden if j in path and not spec.nodes[j].children]
                if inner:
                    t.append(f" ▶ {spec.nodes[inner[-1]].name}", style="yellow")
            out.append(t)
        if height is not None and len(out) > height:
            focus = self.view.cursor
            if focus not in rows:
                deepest = [j for j in rows if j in path]
                focus = deepest[-1] if deepest else rows[0]
            at = rows.index(focus)
            start = max(0, min(at - height // 2, len(out) - height))
            window = out[start : start + height]
            if start > 0:
                window[0] = Text(f"  ↑ {start} more", style="dim")
            if start + height < len(out):
                window[-1] = Text(f"  ↓ {len(out) - start - height + 1} more", style="dim")
            out = window
        return out

    def _prefixes(self, rows: list[int]) -> dict[int, str]:
        """Box-drawing guides per visible node."""
        spec = self.state.spec
        shown = set(rows)
        out: dict[int, str] = {}
        last_child: dict[int, bool] = {}
        for i in rows:
            n = spec.nodes[i]
            if n.parent is None:
                out[i] = ""
                last_child[i] = True
                continue
            sibs = [c for c in spec.nodes[n.parent].children if c in shown]
            last_child[i] = sibs[-1] == i
            guides = ""
            a = n.parent
            chain = []
            while a is not None and spec.nodes[a].parent is not None:
                chain.append(a)
                a = spec.nodes[a].parent
            for anc in reversed(chain):
                guides += "   " if last_child[anc] else "│  "
            out[i] = guides + ("└─" if last_child[i] else "├─")
        return out

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        """Yield one Text per line (cropped to the width, never wrapped)."""
        height = self.height if self.height is not None else options.height
        for line in self.lines(height):
            line.no_wrap = True
            line.overflow = "ellipsis"
            yield line


def _fmt_seconds(s: float) -> str:
    if s < 60:
        return f"{s:.2f} s"
    m, sec = divmod(s, 60.0)
    return f"{int(m)}:{sec:05.2f}"


class HeaderPanel:
    """One line: tree name, tick, rig time, wall time, real-time factor, mode and result."""

    def __init__(self, state: ViewState, hint: str = "") -> None:
        """``hint`` is a short key help shown on a second line."""
        self.state = state
        self.hint = hint

    def text(self) -> Text:
        """The first line: tree, tick, rig and wall time, real-time factor, root status, result."""
        s = self.state
        t = Text()
        t.append("bt-blind ", style="bold")
        t.append(s.spec.name, style="bold cyan")
        t.append(f"  tick {s.tick}")
        t.append(f"  rig {_fmt_seconds(s.rig_time)}")
        t.append(f"  wall {_fmt_seconds(s.wall_time)}")
        rtf = s.real_time_factor
        t.append(f"  RTF {rtf:.1f}×" if rtf is not None else "  RTF –")
        root = s.status[0] if s.status else "INVALID"
        glyph, style = GLYPHS.get(root, ("?", ""))
        t.append("  root ")
        t.append(f"{glyph} {root}", style=style)
        if s.result:
            t.append(f"  [{s.result}]", style="bold")
        return t

    def second_line(self) -> Text:
        """The mode (PAUSED, STEP, REPLAY) with its reason, then the key hint."""
        s = self.state
        t = Text(no_wrap=True, overflow="ellipsis")
        if s.mode:
            t.append(f"{s.mode}", style="bold reverse")
            t.append(" ")
        if s.message:
            t.append(s.message, style="bold")
            t.append("  ")
        if self.hint:
            t.append(self.hint, style="dim")
        return t

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        """The header line and the mode / key hint line."""
        first = self.text()
        first.no_wrap = True
        first.overflow = "ellipsis"
        yield first
        second = self.second_line()
        if second.plain:
            yield second


def cut_key(key: str, width: int) -> str:
    """``key`` in at most ``width`` characters, cut from the left (``…/Localize/p1``).

    The end of a key says which it is; a cut lands on a ``/`` where one is near.
    """
    if len(key) <= width:
        return key
    tail = key[len(key) - (width - 1) :]
    slash = tail.find("/")
    if 0 < slash <= len(tail) // 2:
        tail = tail[slash:]
    return "…" + tail


class BlackboardPanel:
    """The declared keys with their values; the keys changed this tick marked ``*`` and highlighted."""

    def __init__(self, state: ViewState, *, height: int | None = None, width: int = 60) -> None:
        """``height`` caps the rows (changed keys are kept first when it does)."""
        self.state = state
        self.height = height
        self.width = width

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        """A key/type/value table."""
        s = self.state
        keys = list(s.spec.keys) or sorted(s.bb)
        height = self.height if self.height is not None else options.height
        table = Table(box=None, show_header=True, pad_edge=False, expand=False, header_style="bold")
        table.add_column("", width=1, no_wrap=True)
        table.add_column("key", no_wrap=True, overflow="crop")
        table.add_column("type", no_wrap=True, style="dim")
        table.add_column("value", no_wrap=True, overflow="ellipsis")
        if height is not None and len(keys) > max(1, height - 1):
            room = max(1, height - 2)
            changed = [k for k in keys if k in s.bb_changed]
            rest = [k for k in keys if k not in s.bb_changed]
            shown = (changed + rest)[:room]
            keys = [k for k in keys if k in shown]
        key_width = max(12, int(options.max_width * 0.4))
        for key in keys:
            typ = s.spec.keys.get(key, "")
            if key in s.bb:
                val = format_value(s.bb[key], self.width)
            else:
                val = "–"
            shown_key = cut_key(key, key_width)
            if key in s.bb_changed:
                table.add_row("*", shown_key, typ, val, style="bold yellow")
            else:
                table.add_row(" ", shown_key, typ, val, style="" if key in s.bb else "dim")
        if not keys:
            yield Text("(no blackboard keys)", style="dim")
            return
        yield table


def event_line(e: dict[str, Any]) -> Text:
    """One event as ``t  kind  node  message`` (plus the pad for skin contacts)."""
    kind = str(e.get("kind", ""))
    t = Text()
    t.append(f"{float(e.get('t', 0.0)):.2f}s ", style="dim")
    t.append(f"{kind:<13}", style=_EVENT_STYLE.get(kind, ""))
    t.append(f" {e.get('node', '')}: ", style="bold")
    msg = str(e.get("message", ""))
    data = e.get("data") or {}
    if kind == EventKind.SKIN_CONTACT and "pad" in data and str(data["pad"]) not in msg:
        msg += f" [pad {data['pad']}]"
    if kind == EventKind.GRASP_RESULT and "success" in data and not msg:
        msg = "success" if data["success"] else "failed"
    t.append(msg)
    return t


class EventsPanel:
    """The newest events, newest last: contacts, grasps, binned objects, failures with reasons."""

    def __init__(self, state: ViewState, *, height: int | None = None) -> None:
        """``height`` caps the rows shown."""
        self.state = state
        self.height = height

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        """The last events that fit."""
        height = self.height if self.height is not None else options.height
        events = list(self.state.events)
        if height is not None:
            events = events[-max(1, height) :]
        if not events:
            yield Text("(no events yet)", style="dim")
            return
        for e in events:
            line = event_line(e)
            line.no_wrap = True
            line.overflow = "ellipsis"
            yield line


def timing_table(spec: TreeSpec, timing: dict[int, dict[str, float]], limit: int | None = None):
    """A rich Table of per-node timing: ticks ticked and RUNNING, rig time RUNNING, µs per tick."""
    table = Table(title=None, box=None, header_style="bold", pad_edge=False)
    table.add_column("node", no_wrap=True, overflow="ellipsis")
    table.add_column("ticked", justify="right")
    table.add_column("running", justify="right")
    table.add_column("rig s", justify="right")
    table.add_column("µs/tick", justify="right")
    table.add_column("max µs", justify="right")
    rows = [(i, t) for i, t in timing.items() if t.get("ticks", 0) > 0]
    if limit is not None:
        rows.sort(key=lambda r: -r[1].get("wall_us_total", 0.0))
        rows = sorted(rows[:limit], key=lambda r: r[0])
    for i, t in rows:
        n = spec.nodes[i]
        ticks = int(t.get("ticks", 0))
        mean = t.get("wall_us_total", 0.0) / ticks if ticks else 0.0
        table.add_row(
            "  " * n.depth + n.name,
            str(ticks),
            str(int(t.get("running_ticks", 0))),
            f"{t.get('running_rig_s', 0.0):.2f}",
            f"{mean:.1f}",
            f"{t.get('wall_us_max', 0.0):.0f}",
        )
    return table


class TimingPanel:
    """Per-node timing in the live view: the nodes that cost the most wall time."""

    def __init__(self, state: ViewState, *, height: int | None = None) -> None:
        """``height`` caps the rows."""
        self.state = state
        self.height = height

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        """The table, or a note when no timing is recorded."""
        if not self.state.timing:
            yield Text("(no timing)", style="dim")
            return
        height = self.height if self.height is not None else options.height
        limit = None if height is None else max(1, height - 1)
        yield timing_table(self.state.spec, self.state.timing, limit)
