"""``swarmforage vision table|fit|oned`` and ``swarmforage comm fit`` through :func:`swarmforage.cli.main`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from swarmforage.cli import main
from swarmforage.models import vision
from swarmforage.models.comm_fit import sound_model
from swarmforage.models.vision_table import finite_horizon_p_s


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _assert_usage_error(capsys, *argv):
    code, out, err = _run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"swarmforage {argv[0]}: error: "), err
    return lines[0]


# --------------------------------------------------------------------------- vision table
def test_vision_table_json(capsys, tmp_path):
    out_png = tmp_path / "fig3.png"
    code, out, _ = _run(capsys, "vision", "table", "--grid", "0.1,0.5,1", "--objects", "10", "--steps", "50",
                        "--seed", "3", "--json", "--plot", str(out_png))
    assert code == 0
    data = json.loads(out)
    assert {"grid", "mc", "se", "exact", "stationary"} <= set(data)
    assert data["grid"] == [0.1, 0.5, 1.0]
    for key in ("mc", "se", "exact", "stationary"):
        assert np.shape(data[key]) == (3, 3)
    # rows are P_s2s, columns P_u2s
    assert data["exact"][0][1] == pytest.approx(finite_horizon_p_s(0.1, 0.5, 50))
    assert data["stationary"][2][0] == pytest.approx(1.0)  # P_s2s = 1: always seen in the long run
    assert out_png.stat().st_size > 5_000


def test_vision_table_text(capsys):
    code, out, _ = _run(capsys, "vision", "table", "--grid", "0.2,0.8", "--objects", "5", "--steps", "20")
    assert code == 0
    assert "Monte Carlo" in out and len(out.strip().splitlines()) == 5


@pytest.mark.parametrize("argv", [
    ("vision", "table", "--grid", "0.1,1.5"),
    ("vision", "table", "--grid", "0.1,x"),
    ("vision", "table", "--objects", "0"),
])
def test_vision_table_bad_input(capsys, argv):
    _assert_usage_error(capsys, *argv)


# --------------------------------------------------------------------------- vision fit
@pytest.fixture
def detections(tmp_path):
    f = tmp_path / "det.csv"
    f.write_text("object,f0,f1,f2,f3,f4\nA,0,0,0,,\nB,1,1,1,1,\nC,1,0,1,1,0\nD,1,1,0,,\n")
    return f


def test_vision_fit_json(capsys, detections):
    code, out, _ = _run(capsys, "vision", "fit", str(detections), "--json")
    assert code == 0
    data = json.loads(out)
    assert {"mean", "std", "pooled", "objects"} <= set(data)
    for key in ("mean", "std", "pooled"):
        assert set(data[key]) == {"P_s2s", "P_u2s", "P_s"}
    assert data["objects"] == 4 and data["undefined"] == "zero"
    assert data["mean"]["P_s2s"] == pytest.approx((0 + 1 + 1 / 3 + 1 / 2) / 4)
    assert data["pooled"]["P_s"] == pytest.approx(9 / 15)


def test_vision_fit_drop_leaves_one_object_and_null_std(capsys, detections):
    code, out, _ = _run(capsys, "vision", "fit", str(detections), "--undefined", "drop", "--json")
    data = json.loads(out)
    assert code == 0 and data["objects"] == 1 and data["std"]["P_s2s"] is None


def test_vision_fit_text_and_save_preset(capsys, detections, tmp_path, monkeypatch):
    monkeypatch.setenv("SWARMFORAGE_HOME", str(tmp_path / "home"))
    try:
        code, out, _ = _run(capsys, "vision", "fit", str(detections), "--fps", "50", "--resample-fps", "50",
                            "--save-preset", "cli-test-det")
        assert code == 0
        assert "mean" in out and "pooled" in out and "saved preset 'cli-test-det'" in out
        assert (tmp_path / "home" / "presets" / "cli-test-det.toml").is_file()
        preset = vision.get_preset("cli-test-det")  # what `swarmforage run --vision-preset` resolves through
        assert preset.p_s2s == pytest.approx((0 + 1 + 1 / 3 + 1 / 2) / 4) and preset.fps == 50.0
    finally:
        vision.PRESETS.pop("cli-test-det", None)


@pytest.mark.parametrize("extra", [("--resample-fps", "3"), ("--fps", "-5"), ("--save-preset", "perfect")])
def test_vision_fit_bad_options(capsys, detections, extra):
    _assert_usage_error(capsys, "vision", "fit", str(detections), *extra)


def test_vision_fit_bad_files(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("L1,1,0,2\n")
    line = _assert_usage_error(capsys, "vision", "fit", str(bad))
    assert "bad.csv line 1, column 4" in line
    _assert_usage_error(capsys, "vision", "fit", str(tmp_path / "missing.csv"))


# --------------------------------------------------------------------------- comm fit
def test_comm_fit_json_and_plot(capsys, tmp_path):
    rng = np.random.default_rng(0)
    d = rng.uniform(0, 14, 600)
    y = sound_model(d, 299.18, 0.12, 48.18) * (1 - rng.normal(0, 0.06, d.size))
    f = tmp_path / "sound.csv"
    f.write_text("distance,soundIntensity\n" + "".join(f"{a},{b}\n" for a, b in zip(d, y)))
    png = tmp_path / "fit.png"
    code, out, _ = _run(capsys, "comm", "fit", str(f), "--json", "--plot", str(png))
    assert code == 0
    data = json.loads(out)
    assert {"A0", "alpha", "Ae", "ci95", "noise_rel"} <= set(data)
    lo, hi = data["ci95"]["alpha"]
    assert lo < data["alpha"] < hi
    assert png.stat().st_size > 5_000
    code, out, _ = _run(capsys, "comm", "fit", str(f), "--fix-ae", "48.18")
    assert code == 0 and "Ae held" in out and "alpha" in out


@pytest.mark.parametrize("text", ["d,intensity\n1,2\n2,3\n3,4\n", "distance,intensity\n1,2\n1,3\n2,4\n",
                                  "distance,intensity\n-1,2\n1,3\n2,4\n", "distance,intensity\n1,x\n"])
def test_comm_fit_bad_files(capsys, tmp_path, text):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    _assert_usage_error(capsys, "comm", "fit", str(f))


# --------------------------------------------------------------------------- vision oned
def test_vision_oned_json(capsys, tmp_path):
    png = tmp_path / "fig9.png"
    code, out, _ = _run(capsys, "vision", "oned", "--seconds", "2", "--seed", "1", "--json", "--plot", str(png))
    assert code == 0
    rows = json.loads(out)["rows"]
    assert len(rows) == 3 * 14 * 14
    assert {"forward_share", "p_s", "rate_hz", "p_s2s", "p_u2s", "seed"} <= set(rows[0])
    assert {r["rate_hz"] for r in rows} == {40.0, 4.0, 1.0}
    assert all(r["steps"] == 80 for r in rows)
    assert png.stat().st_size > 10_000


def test_vision_oned_bad_input(capsys):
    _assert_usage_error(capsys, "vision", "oned", "--seconds", "0")
    _assert_usage_error(capsys, "vision", "oned", "--seed", "-1")
