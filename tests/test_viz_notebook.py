"""Jupyter: a notebook that runs a short simulation shows the player inline (executed by nbclient)."""

from __future__ import annotations

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

CELLS = [
    "from swarmforage import SimConfig, simulate\n"
    "result = simulate(SimConfig.from_dict({'swarm': {'n_robots': 6}, 'run': {'max_time': 30}}), 2, record_every=1.0)\n"
    "result",  # a RunResult with a recording shows its player
    "result.recording",  # and so does the Recording itself
    "simulate(SimConfig.from_dict({'swarm': {'n_robots': 6}, 'run': {'max_time': 5}}), 2)",  # no recording: plain repr
]


def _html(cell) -> str:
    return "".join(o.get("data", {}).get("text/html", "") for o in cell.outputs if o.output_type == "execute_result")


def test_a_notebook_cell_shows_the_player(tmp_path, monkeypatch):
    # the kernel's connection file and IPython's profile go to the test's folder, never the user's home
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in CELLS])
    nbclient.NotebookClient(nb, timeout=240, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    for cell in nb.cells[:2]:
        html = _html(cell)
        assert 'class="sfp swarmforage-player"' in html
        assert "window.SwarmforagePlayer" in html and "SwarmforagePlayer(document.getElementById(" in html
        assert "One50m" in html  # the caption names the world
    ids = [_html(c).split('id="', 1)[1].split('"', 1)[0] for c in nb.cells[:2]]
    assert ids[0] != ids[1]  # two players on one page do not share an element
    last = nb.cells[2].outputs
    assert _html(nb.cells[2]) == ""
    assert any("RunResult(" in o.get("data", {}).get("text/plain", "") for o in last)
