"""The notebooks where students use them: JupyterLab in Chromium, all cells run, widgets and clicks.

Each notebook runs on its quick data sets (HW2_QUICK=1 in the kernel's environment, P3's 5 % scale).
"""

import json
import math

import pytest

from hw2lib.paths import REPO_ROOT

NOTEBOOK_NAMES = sorted(p.name for p in (REPO_ROOT / "notebooks").glob("P*.ipynb"))
P0 = "P0_turtlebot_lab.ipynb"
P2 = "P2_line_extraction.ipynb"

# P0 (v) after the run: a fresh robot and its map on the interactive (ipympl) backend, with a Nav Goal tool.
NAV_GOAL_SETUP = """%matplotlib widget
import json as _json
nav_robot = Robot(signs_world(), camera_hz=None, lidar_hz=5)
nav_controller = nav_robot.add(PoseController())
nav_fig, nav_ax = plt.subplots(figsize=(5, 6))
show_map(nav_robot, scan=False, ax=nav_ax, title="click for a Nav Goal")
nav_tool = plots.NavGoalTool(nav_ax, lambda x, y, th: nav_robot.publish("/cmd_pose", M.pose2d(x, y, th)))
nav_fig.canvas.draw()
def _figure_fraction(x, y):
    px, py = nav_ax.transData.transform((x, y))
    return [float(px / nav_fig.bbox.width), float(1 - py / nav_fig.bbox.height)]
print(_json.dumps({"target": _figure_fraction(2.5, -1.0), "north": _figure_fraction(2.5, 0.0)}))
plt.show()
"""
NAV_GOAL_DRIVE = """nav_robot.run(60.0, until=lambda: parked(nav_robot, nav_controller))
print(_json.dumps({"goals": nav_tool.goals, "pose": [float(v) for v in nav_robot.pose()],
                   "reached": bool(nav_tool.goals and at_goal(nav_robot.pose(), nav_tool.goals[-1]))}))
nav_robot.close()
"""


def printed(outputs: list[dict]) -> dict:
    """The JSON line a cell printed."""
    text = "".join(out.get("text", "") for out in outputs if out.get("output_type") == "stream")
    return json.loads(text.strip().splitlines()[-1])


@pytest.mark.parametrize("name", NOTEBOOK_NAMES)
def test_notebook_runs_clean_in_jupyterlab(notebooks_run, name):
    run = notebooks_run(name)
    cells = run["cells"]
    errors = [f"cell {i}: {out['ename']}: {out['evalue']}" for i, cell in enumerate(cells)
              for out in cell["outputs"] if out.get("output_type") == "error"]
    assert not errors, errors
    code = [cell for cell in cells if cell["type"] == "code"]
    assert all(cell["count"] is not None for cell in code), "run-all stopped before the last cell"
    figures = sum(1 for cell in code for out in cell["outputs"] if "image/png" in out.get("data", {}))
    assert figures >= 1, "no figure in the notebook's outputs"
    images = run["images"]
    assert len(images) >= figures, (len(images), figures)  # every figure output is in the page
    assert all(img["loaded"] and img["shown"] for img in images), [img for img in images if not img["loaded"]]
    print(f"{name}: {len(code)} code cells, {figures} figures, {run['seconds']:.0f} s in JupyterLab "
          f"(kernel CPU {run['kernel_cpu_seconds']:.0f} s)")


def test_p2_explorer_slider_redraws_the_plot(notebooks_run):
    notebook = notebooks_run(P2)["notebook"]
    page = notebook.page
    page.bring_to_front()  # later notebooks opened pages of their own
    explorer = page.locator(".widget-interact").first
    plot = explorer.locator(".widget-output img").first
    before = plot.get_attribute("src")
    slider = explorer.locator(".widget-slider").filter(has_text="threshold")
    assert slider.locator(".widget-readout").inner_text().strip() == "0.020"
    slider.locator(".noUi-handle").focus()
    page.keyboard.press("End")  # threshold to its maximum, 0.2 m
    page.wait_for_function("""([before]) => {
        const img = document.querySelector('.widget-interact .widget-output img');
        return img && img.src !== before && img.complete && img.naturalWidth > 0; }""", arg=[before], timeout=60_000)
    assert slider.locator(".widget-readout").inner_text().strip() == "0.200"
    assert plot.get_attribute("src") != before


def test_p0_click_on_the_map_sends_the_robot_to_the_goal(notebooks_run):
    notebook = notebooks_run(P0)["notebook"]
    page = notebook.page
    page.bring_to_front()  # later notebooks opened pages of their own
    where = printed(notebook.append_and_run(NAV_GOAL_SETUP))
    canvas = page.locator(".jupyter-matplotlib-canvas-div").last
    canvas.scroll_into_view_if_needed()
    canvas.locator("canvas").last.wait_for(state="visible")
    box = canvas.bounding_box()

    def pixel(fraction):
        return box["x"] + fraction[0] * box["width"], box["y"] + fraction[1] * box["height"]

    press, toward = pixel(where["target"]), pixel(where["north"])
    page.mouse.move(*press)
    page.mouse.down()
    page.mouse.move(*toward, steps=5)  # drag toward +y: the goal heading
    page.mouse.up()
    result = printed(notebook.append_and_run(NAV_GOAL_DRIVE))
    assert len(result["goals"]) == 1, result["goals"]
    x, y, theta = result["goals"][0]
    assert math.hypot(x - 2.5, y + 1.0) < 0.15, (x, y)  # the click landed where it was aimed
    assert abs(theta - math.pi / 2) < 0.2, theta
    assert result["reached"], result["pose"]
