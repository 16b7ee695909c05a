"""Problem 5's robustness suite: >= 50 seeded scenarios, every one judged from the simulator's truth.

The camera renders 96 x 96 here (the detector needs the sign's letters, which it resolves from ~1.5 m
at this size; the stop happens at 0.5 m) to keep the suite to a couple of minutes on 2 cores.
"""

import numpy as np
import pytest
from scenarios import Scenario, judge, run_scenario, scenario_suite, signs_met

from hw2lib.robot.supervisor import STOP_MIN_DIST

SUITE_CAMERA = 96


@pytest.fixture(scope="module")
def suite():
    return scenario_suite(seed=0)


def test_suite_covers_what_it_should(suite):
    names = " | ".join(s.name for s in suite)
    assert len(suite) >= 50
    for kind in ("route", "mirrored", "red box", "two signs", "sign behind", "close start"):
        assert kind in names, kind
    assert max(s.drop_rate for s in suite) == pytest.approx(0.3)
    assert len({s.camera_noise for s in suite}) > 2 and len({round(s.light["diffuse"], 3) for s in suite[1:]}) > 10
    mirrored = [s for s in suite if s.name.startswith("mirrored")]
    assert all(s.goal[1] > 0 for s in mirrored) and all(s.goal[1] < 0 for s in suite if s.name.startswith("route"))
    assert [s.name for s in scenario_suite(seed=0)] == [s.name for s in suite]  # seeded: the same suite again
    assert scenario_suite(seed=0)[5].signs == suite[5].signs


def test_judge_catches_a_missed_sign_and_a_stop_at_a_box():
    """The judge itself, on made-up runs: a sign met without a stop, and a stop next to a red box."""

    class Fake:
        def __init__(self, t, poses, v):
            tr = {"t": t, "pose": poses, "velocity": np.column_stack([v, 0 * v])}
            self.robot = type("R", (), {"recorder": type("Rec", (), {"trajectory": type(
                "T", (), {"arrays": staticmethod(lambda: tr)})})})

    t = np.linspace(0, 10, 301)
    poses = np.column_stack([np.zeros_like(t), -0.2 * t, np.full_like(t, -np.pi / 2)])  # down the y axis
    sc = Scenario("fake", 0, goal=(0.0, -2.0, -np.pi / 2), signs=[(0.25, -1.5, np.pi)],
                  red_boxes=[(-0.3, -0.6, 0.0, 0.15)])
    assert signs_met(poses, sc.signs) == [True]
    no_stop = {"stops": [], "position_error": 0.0}
    assert judge(sc, no_stop, Fake(t, poses, np.full_like(t, 0.2))) == ["sign 0 met: 0 stops"]
    at_box = {"stops": [{"t_start": 2.5, "t_end": 5.5, "duration": 3.0, "distance_to_sign": 1.0}],
              "position_error": 0.0}
    problems = judge(sc, at_box, Fake(t, poses, np.where((t > 2.5) & (t < 5.5), 0.0, 0.2)))
    assert "stopped at a red box at t = 2.5 s" in problems and "sign 0 met: 0 stops" in problems
    assert STOP_MIN_DIST == 0.5


def test_every_scenario_passes_with_the_colour_detector(suite, capsys):
    failures = []
    stops = []
    for scenario in suite:
        summary, problems = run_scenario(scenario, camera_size=SUITE_CAMERA)
        stops += summary["stops"]
        if problems:
            failures.append(f"{scenario.name} (seed {scenario.seed}): {'; '.join(problems)}")
    passed = len(suite) - len(failures)
    durations = [s["duration"] for s in stops]
    distances = [s["distance_to_sign"] for s in stops]
    with capsys.disabled():
        print(f"\nP5 scenario suite (colour detector, {SUITE_CAMERA} px): {passed}/{len(suite)} passed; "
              f"{len(stops)} stops, {min(durations):.2f}-{max(durations):.2f} s, "
              f"{min(distances):.3f}-{max(distances):.3f} m from the sign's centre")
    assert not failures, f"{passed}/{len(suite)} passed:\n" + "\n".join(failures)
