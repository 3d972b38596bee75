"""``topo-nav experiment attention`` end to end on a small world (two conditions, one
run): JSON, PNG, saved maps, the Rerun recording, and bad input as one line with exit
code 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from topo_nav.cli import main
from topo_nav.maps import load

SMALL = {
    "name": "attention-small",
    "ground": {"size": [5.0, 3.0], "origin": [-1.0, -1.5], "tile": 0.3, "roughness": 0.003},
    "objects": [
        {
            "id": "b30",
            "type": "protrusion",
            "center": [1.4, 0.6],
            "size": [0.1, 0.1],
            "height": 0.03,
        },
        {
            "id": "b60",
            "type": "protrusion",
            "center": [2.0, -0.3],
            "size": [0.1, 0.1],
            "height": 0.06,
        },
    ],
    "robot": {"profile": "diablo", "start": [0.0, 0.0, 0.0]},
    "tasks": [{"goal": [3.0, 0.0]}],
}


CONDITIONS = "plain,attention_gaze_15"


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, int]:
    d = tmp_path_factory.mktemp("attention")
    world = d / "small.yaml"
    world.write_text(yaml.safe_dump(SMALL))
    args = ["experiment", "attention", "--runs", "1", "--seed", "3", "--world", str(world)]
    args += ["--conditions", CONDITIONS, "--json", str(d / "att.json")]
    code = main([*args, "--save-maps", str(d / "maps"), "--rrd", str(d / "att.rrd")])
    doc = json.loads((d / "att.json").read_text())
    return d, doc, code


@pytest.mark.slow
def test_json_has_every_figure_per_condition(outputs: tuple[Path, dict, int]) -> None:
    _, doc, code = outputs
    assert code == 0
    assert list(doc["worlds"]) == ["attention-small"], "keyed by the world's name"
    entry = doc["worlds"]["attention-small"]
    conds = entry["conditions"]
    assert set(conds) == set(CONDITIONS.split(","))
    for c in conds.values():
        assert c["nodes"]["mean"] > 50 and len(c["nodes"]["values"]) == 1
        assert 0.0 <= c["obstacle_recall"]["mean"] <= 1.0
        assert 0.0 <= c["false_positive_rate"]["mean"] <= 1.0
        for key in ("gaze_share", "path_length_m", "time_s", "frames_to_resolve", "flagged_m"):
            assert key in c, key
        run = c["runs"][0]
        assert [p["id"] for p in run["protrusions"]] == ["b30", "b60"]
        assert [p["obstacle"] for p in run["protrusions"]] == [False, True]  # 30 vs 60 mm
    base = conds["plain"]["nodes"]["mean"]
    att = conds["attention_gaze_15"]["nodes"]["mean"]
    assert entry["increase_pct"]["attention_gaze_15"] == pytest.approx(
        (att - base) / base * 100.0, abs=0.01
    )
    assert conds["plain"]["gaze_share"]["mean"] == 0.0
    assert doc["seed"] == 3 and doc["config"]["attention"]["enabled"] is True
    assert doc["runs_completed"] == doc["runs"] == 1, "the checkpoint after each run index"


@pytest.mark.slow
def test_figure_maps_config_and_recording_are_written(outputs: tuple[Path, dict, int]) -> None:
    d, doc, _ = outputs
    (png,) = doc["png"].values()
    assert Path(png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and Path(png).stat().st_size > 20_000
    assert Path(doc["config_file"]).is_file()
    for c in CONDITIONS.split(","):
        m = load(d / "maps" / f"attention-small-{c}-0.topomap")
        m.check()
        assert len(m) > 50 and m.traversable.any()
        assert m.attention.dtype == np.bool_
    rr = pytest.importorskip("rerun")
    entities = {chunk.entity_path for chunk in rr.chunk.RrdReader(str(d / "att.rrd")).stream()}
    assert any(e.endswith("/gaze_pitch_deg") for e in entities), sorted(entities)
    assert any(e.endswith("/scan") for e in entities) and any("/map/local/" in e for e in entities)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--world", "no-such-world"], "no-such-world"),
        (["--runs", "0"], "runs must be >= 1"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """(A condition it does not have is a usage error: tests/cli/test_choices.py.)"""
    code = main(["experiment", "attention", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0]
