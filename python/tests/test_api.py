"""The Python API against the command line: the same reports, the same records, the plans
file's arrays, and errors that raise (never crash the interpreter).

Run by scripts/test.sh after the Rust tests (the wheel from scripts/wheel.sh installed in
target/py-test); RESCUE_SIM_BIN names the CLI built by `cargo build --release`.
"""

import json
import os
import signal
import struct
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import rescue_sim as rs

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("RESCUE_SIM_BIN", ROOT / "target" / "release" / "rescue-sim"))


def cli(*args, cwd=None):
    assert BIN.is_file(), f"the CLI is missing: {BIN} (cargo build --release)"
    out = subprocess.run([str(BIN), *args], capture_output=True, text=True, cwd=cwd)
    return out


def without_wall_time(report):
    r = dict(report)
    r.pop("wall_time_s")
    return r


def test_run_reports_equal_the_clis():
    for path, seed, sets in [
        (None, 3, {}),
        (ROOT / "maps" / "rescue.toml", 1, {}),
        (ROOT / "maps" / "corridor.toml", 2, {"sim.noise": "slip", "sim.slip_probability": 0.05}),
    ]:
        scn = rs.Scenario.paper() if path is None else rs.Scenario.load(path)
        if sets:
            scn = scn.with_set(sets)
        ours = scn.run(seed=seed)
        args = ["run", "--json", "--seed", str(seed)]
        if path is not None:
            args.insert(1, str(path))
        for k, v in sets.items():
            args += ["--set", f"{k}={v}"]
        out = cli(*args)
        assert out.returncode in (0, 1), out.stderr
        theirs = json.loads(out.stdout)
        assert set(ours) == set(theirs)
        assert without_wall_time(ours) == without_wall_time(theirs), path


def test_batch_records_equal_the_lines_of_batch_records(tmp_path):
    scn = rs.Scenario.paper().with_set({"sim.heading_sigma_deg": 30})
    ours = scn.batch(seeds=6, first_seed=4, jobs=2, no_wall_time=True)
    out = cli("batch", "--seeds", "6", "--first-seed", "4", "--set", "sim.heading_sigma_deg=30",
              "--records", str(tmp_path / "r.jsonl"), "--no-wall-time")
    assert out.returncode in (0, 1), out.stderr
    lines = (tmp_path / "r.jsonl").read_text().splitlines()
    theirs = sorted((json.loads(l) for l in lines[1:]), key=lambda r: r["seed"])
    assert [r["seed"] for r in ours] == list(range(4, 10))
    assert ours == theirs


def read_plans_file(path):
    """The plans file read independently: magic, version, JSON header, then per goal the
    values (f64), the greedy actions (u8, 255 none) and the path lengths (f32)."""
    b = Path(path).read_bytes()
    assert b[:8] == b"RSPLANS\0"
    (version,) = struct.unpack("<I", b[8:12])
    assert version == 2
    (n,) = struct.unpack("<Q", b[12:20])
    header = json.loads(b[20 : 20 + n])
    pos, goals = 20 + n, {}
    for g in header["goals"]:
        c = g["cells"]
        values = np.frombuffer(b, dtype="<f8", count=c, offset=pos)
        pos += 8 * c
        actions = np.frombuffer(b, dtype="u1", count=c, offset=pos)
        pos += c
        pos += 4 * c
        goals[g["name"]] = (values, actions)
    assert pos == len(b)
    return goals


def test_plans_arrays_equal_the_plans_files(tmp_path):
    scn = rs.Scenario.paper()
    plans = scn.solve()
    assert plans.goals() == ["v1", "v2", "exit"]
    plans.save(tmp_path / "p.plans")
    out = cli("plan", "--save-plans", str(tmp_path / "cli.plans"))
    assert out.returncode in (0, 1), out.stderr
    h, w = plans.shape
    for path in [tmp_path / "p.plans", tmp_path / "cli.plans"]:
        for name, (values, actions) in read_plans_file(path).items():
            v = plans.values(name)
            a = plans.policy(name)
            assert v.shape == (h, w) and v.dtype == np.float64
            assert a.shape == (h, w) and a.dtype == np.int8
            # The file is bottom row first; the arrays are top row first, as the map file.
            fv = values.reshape(h, w)[::-1]
            fa = actions.reshape(h, w)[::-1].astype(np.int16)
            known = ~np.isnan(v)
            assert np.array_equal(v[known], fv[known])
            assert np.array_equal(np.where(fa == 255, -1, fa), a.astype(np.int16))
            assert known.sum() > 0 and (~known).sum() > 0
    loaded = rs.Plans.load(tmp_path / "p.plans", scn)
    assert np.array_equal(loaded.values("v1"), plans.values("v1"), equal_nan=True)
    assert plans.origin == (-8.0, -1.0) and plans.resolution == 1.0
    # Plans of another map are refused.
    other = rs.Scenario.load(ROOT / "maps" / "corridor.toml")
    with pytest.raises(ValueError, match="plans"):
        rs.Plans.load(tmp_path / "p.plans", other)
    with pytest.raises(ValueError):
        other.run(plans=plans)


def test_with_set_converts_python_values_and_validates_once():
    s = rs.Scenario.paper()
    t = s.with_set({"sim.noise": "gaussian", "sim.speed_sigma": 0.2, "sim.seed": 7,
                    "sim.safety": False, "sim.priority": ["r2", "r1"]})
    assert "speed_sigma = 0.2" in t.toml and "safety = false" in t.toml
    assert t.with_set({"sim.seed": np.int64(9)}).toml.count("seed = 9") == 1
    assert s.toml != t.toml  # the original is unchanged
    assert t.run(seed=1)["success"] in (True, False)


@pytest.mark.parametrize(
    "sets, words",
    [
        ({"sim.bogus": 1}, "sim.bogus"),
        ({"sim.time_limit": float("nan")}, "sim.time_limit"),
        ({"sim.max_speed": -1.0}, "sim.max_speed"),
        ({"planner.gamma": 7}, "planner.gamma"),
        ({"sim.noise": "wobbly"}, "sim.noise"),
        ({"sensing.beams": 0}, "sensing.beams"),
        ({"sim.seed": object()}, "sim.seed"),
        ({"sim.seed": 2**70}, "sim.seed"),
    ],
)
def test_bad_values_raise_value_error_naming_the_key(sets, words):
    with pytest.raises(ValueError, match=words.replace(".", r"\.")):
        rs.Scenario.paper().with_set(sets)


def test_bad_files_and_arguments_raise(tmp_path):
    with pytest.raises(OSError, match="nope.toml"):
        rs.Scenario.load(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[map]\nfile = 3\n")
    with pytest.raises(ValueError, match="bad.toml"):
        rs.Scenario.load(bad)
    with pytest.raises(OSError, match="missing.txt"):
        rs.Scenario.from_toml('[map]\nfile = "missing.txt"\n', base_dir=tmp_path)
    # A victim inside a wall, and one off the map.
    scenario = """[map]
file = "office.txt"
[[robots]]
name = "r1"
start = [4.5, 23.5]
[[exits]]
name = "e"
position = [1.5, 22.5]
[[victims]]
name = "v1"
position = %s
"""
    with pytest.raises(ValueError, match="v1"):
        rs.Scenario.from_toml(scenario % "[0.5, 0.5]", base_dir=ROOT / "maps")
    with pytest.raises(ValueError, match="v1"):
        rs.Scenario.from_toml(scenario % "[1000.0, 0.5]", base_dir=ROOT / "maps")
    assert rs.Scenario.from_toml(scenario % "[12.5, 37.5]", base_dir=ROOT / "maps").victims == ["v1"]
    s = rs.Scenario.paper()
    with pytest.raises(ValueError):
        s.batch(seeds=0)
    with pytest.raises(ValueError):
        s.batch(seeds=2, first_seed=2**64 - 1)
    with pytest.raises(ValueError):
        s.batch(seeds=2, jobs=0)
    with pytest.raises(OverflowError):
        s.run(seed=-1)
    with pytest.raises(ValueError, match="no goal"):
        s.solve().values("v9")


def test_from_toml_reads_a_relative_map_from_base_dir():
    text = (ROOT / "maps" / "corridor.toml").read_text()
    a = rs.Scenario.from_toml(text, base_dir=ROOT / "maps")
    b = rs.Scenario.load(ROOT / "maps" / "corridor.toml")
    assert without_wall_time(a.run(seed=5)) == without_wall_time(b.run(seed=5)) | {"scenario": a.name}


def test_a_recording_is_written(tmp_path):
    r = rs.Scenario.paper().run(seed=2, record=tmp_path / "r.rrd")
    assert r["success"]
    assert (tmp_path / "r.rrd").read_bytes()[:4] == b"RRF2"
    with pytest.raises(OSError):
        rs.Scenario.paper().run(record=tmp_path / "no" / "such" / "r.rrd")


def test_ctrl_c_raises_keyboard_interrupt_and_stops_the_batch():
    s = rs.Scenario.paper()
    s.solve()
    # Python turns SIGINT into KeyboardInterrupt only if it was not ignored when the
    # interpreter started; a test run started from a background job inherits SIGINT ignored
    # (two fresh-clone CI runs launched so in session 9 hung here, then failed). Install
    # Python's own handler, as an interactive session has it, and put back what was there.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    # Ctrl-C once a second until the batch stops. 20,000 seeds take one to two minutes
    # uninterrupted, so a batch that ignores Ctrl-C fails this test ("DID NOT RAISE") instead
    # of hanging it.
    done = threading.Event()

    def ctrl_c():
        while not done.wait(1.0):
            os.kill(os.getpid(), signal.SIGINT)

    poker = threading.Thread(target=ctrl_c, daemon=True)
    poker.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            s.batch(seeds=20_000, jobs=2)
        done.set()
        poker.join()
        # The library installed no handler: Python's own is still there.
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        done.set()
        poker.join()
        signal.signal(signal.SIGINT, previous)


def test_review_regressions_raise_instead_of_crashing():
    s = rs.Scenario.paper()
    # A list that holds itself: a ValueError, not a stack overflow.
    loop = []
    loop.append(loop)
    with pytest.raises(ValueError, match="nested"):
        s.with_set({"sim.priority": loop})
    # numpy's bool is a bool.
    assert "safety = false" in s.with_set({"sim.safety": np.bool_(False)}).toml
    # Plans of the same map for other goals are refused (they would index the wrong victims).
    plans = s.solve()
    moved = rs.Scenario.from_toml(
        s.toml.replace("position = [60.0, 18.0]", "position = [61.0, 18.0]"), base_dir=ROOT / "maps"
    )
    assert moved.victims == s.victims
    with pytest.raises(ValueError, match="goals"):
        moved.run(plans=plans)
