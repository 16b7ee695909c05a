"""The Graphviz state diagram of the supervisor: every row drawn, real self-loops, labels apart."""

import shutil

import numpy as np
import pytest

from hw2lib.robot import fsm_diagram
from hw2lib.robot.supervisor import Event, Mode, Transition, transition_table

needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz `dot` is not installed")


def test_every_row_of_the_table_is_an_edge_label_and_self_transitions_are_loops():
    table = transition_table()
    source = fsm_diagram.dot_source(table)
    for row in table:
        arrow = f"{row.source.name} -> {row.target.name} "
        edge = next(line for line in source.splitlines() if line.strip().startswith(arrow))
        assert row.event.value in edge
    assert "NAV -> NAV " in source  # a new /nav_pose in NAV keeps NAV: a loop, not a note
    assert sum(len(events) for events in fsm_diagram.edges(table).values()) == len(table)


def test_the_diagram_follows_the_table_it_is_given():
    table = (Transition(Mode.IDLE, Event.NAV_GOAL, Mode.NAV), Transition(Mode.NAV, Event.AT_GOAL, Mode.IDLE))
    source = fsm_diagram.dot_source(table)
    assert "IDLE -> NAV" in source and "NAV -> IDLE" in source and "STOP" not in source


@needs_dot
def test_render_png_lays_out_labels_apart_from_each_other_and_from_the_modes():
    import shlex
    import subprocess

    table = transition_table()
    assert fsm_diagram.render_png(table).startswith(b"\x89PNG")
    plain = subprocess.run(["dot", "-Tplain"], input=fsm_diagram.dot_source(table), capture_output=True,
                           text=True, check=True).stdout.splitlines()
    rows = [shlex.split(line) for line in plain]
    nodes = {f[1]: (float(f[2]), float(f[3]), float(f[4]) / 2) for f in rows if f[0] == "node"}
    labels = []
    for f in rows:
        if f[0] == "edge":
            n = int(f[3])
            if len(f) > 4 + 2 * n + 2:  # a labelled edge: the label text, then its centre
                labels.append((float(f[-4]), float(f[-3])))
    assert len(labels) == len(fsm_diagram.edges(table))
    centres = np.array(labels)
    gaps = np.linalg.norm(centres[:, None] - centres[None], axis=-1)[np.triu_indices(len(centres), 1)]
    assert gaps.min() > 0.15, gaps.min()  # inches: more than a line of 10 pt text apart
    for x, y in labels:
        assert all(np.hypot(x - nx, y - ny) > r for nx, ny, r in nodes.values())


def test_render_png_without_dot_is_a_one_line_error(monkeypatch):
    monkeypatch.setattr(fsm_diagram.shutil, "which", lambda name: None)
    assert not fsm_diagram.has_dot()
    with pytest.raises(fsm_diagram.DiagramError, match="Graphviz `dot` not found"):
        fsm_diagram.render_png(transition_table())
