"""The batch API: ``swarmforage.sweep`` -> DataFrame, resumable through a ledger, safe without a ``__main__`` guard."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np

from swarmforage import SimConfig, simulate
from swarmforage.batch import result_row, runs_frame, sweep
from swarmforage.store import open_store

BASE = SimConfig.from_profile("paper", swarm={"n_robots": 4}, run={"max_time": 30.0})
AXES = {"world": ["One50m", "Uniform50m"], "comm.queue": [1, 40]}


def test_sweep_frame_has_a_row_per_run_matching_simulate(tmp_path):
    store = tmp_path / "s.sqlite"
    df = sweep(BASE, AXES, reps=2, workers=2, store=store, progress=False)
    assert len(df) == 2 * 2 * 2
    assert list(df[["world", "comm.queue", "rep"]].itertuples(index=False, name=None))[:3] == [
        ("One50m", 1, 0), ("One50m", 1, 1), ("One50m", 40, 0)]
    for col in ("t_90", "t_end", "censored", "picked", "delivered", "seed", "swarm.n_robots", "time_searching_s",
                "broadcast_attraction_s", "distance_m"):
        assert col in df.columns
    assert (df["swarm.n_robots"] == 4).all()
    # Any row is reproducible from its configuration and seed.
    row = df.iloc[5]
    cfg = BASE.replace(world={"name": row["world"]}, comm={"queue": int(row["comm.queue"])})
    again = simulate(cfg, int(row["seed"]))
    assert again.picked == row["picked"] and again.t_end == row["t_end"]
    assert result_row(again.to_dict())["distance_m"] == row["distance_m"]
    # The same call on the same store computes nothing and gives the same frame.
    with open_store(store) as s:
        before = s.count()
    df2 = sweep(BASE, AXES, reps=2, workers=1, store=store, progress=False)
    with open_store(store) as s:
        assert s.count() == before
        assert len(runs_frame(s)) == before
        assert s.to_pandas("sweep").equals(runs_frame(s, "sweep"))
    assert df2.equals(df)


def test_frame_independent_of_workers_and_executor_inline(tmp_path):
    a = sweep(BASE, {"comm.noise": [0.0, 1.0]}, reps=2, workers=1, progress=False)
    b = sweep(BASE, {"comm.noise": [0.0, 1.0]}, reps=2, workers=2, progress=False)
    cols = [c for c in a.columns if c != "version"]
    assert a[cols].equals(b[cols])
    assert not np.isnan(a["distance_m"]).any()


def test_script_without_main_guard_runs(tmp_path):
    script = tmp_path / "notebook_like.py"
    script.write_text(textwrap.dedent("""
        import json
        import swarmforage as sf
        from swarmforage.batch import sweep
        cfg = sf.SimConfig.from_profile("paper", swarm={"n_robots": 3}, run={"max_time": 10.0})
        df = sweep(cfg, {"comm.queue": [1, 8]}, reps=2, workers=2, progress=False)
        print(json.dumps(len(df)))
    """))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == 4


def test_result_repr_is_compact_and_times_are_labelled():
    r = simulate(BASE, 3)
    text = repr(r)
    assert len(text) < 250 and "\n" not in text and "array" not in text
    assert "seed=3" in text and "One50m" in text
    assert list(r.state_time) == ["searching", "acquiring", "homing", "avoiding", "picking", "parked"]
    assert np.array_equal(r.state_time["homing"], r.time_in_state[:, 2])
    assert list(r.signal_time) == ["repulsion", "attraction"]
    row = r.to_row()
    assert row["time_homing_s"] == r.time_in_state[:, 2].mean()
    assert row["swarm.n_robots"] == 4 and row["seed"] == 3
