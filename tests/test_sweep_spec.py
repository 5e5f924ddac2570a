"""Sweep files: the grid, compound axes, seeded samples, dotted-key overrides, point ids, errors naming the key."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.sweep.spec import apply_overrides, load_sweep, parse_sweep, point_id

ROOT = Path(__file__).resolve().parent.parent
BASE = str(ROOT / "scenarios" / "paper_fig6.toml")

ISSUE_FORM = """\
base = "scenarios/paper_fig6.toml"      # relative to the sweep file, or absolute
[axes]                                  # the grid: every combination
"controller.gains.beta_per_s" = [100.0, 150.0]
"estimates.psi_q_fraction" = [0.9, 1.0]
[set]                                   # fixed overrides for every point
"simulation.duration_s" = 3.0
"""


def spec_of(**doc: object):
    return parse_sweep({"base": BASE, **doc}, path=Path("/nowhere/s.toml"))


def test_the_issue_form_verbatim(tmp_path: Path) -> None:
    (tmp_path / "scenarios").mkdir()
    shutil.copy(BASE, tmp_path / "scenarios" / "paper_fig6.toml")
    (tmp_path / "s.toml").write_text(ISSUE_FORM)
    spec = load_sweep(tmp_path / "s.toml")
    assert spec.name == "s" and spec.base_path == tmp_path / "scenarios" / "paper_fig6.toml"
    points = spec.points()
    # every combination, the last axis fastest; [set] in every point, not an input
    assert [(p.inputs["controller.gains.beta_per_s"], p.inputs["estimates.psi_q_fraction"]) for p in points] == [
        (100.0, 0.9),
        (100.0, 1.0),
        (150.0, 0.9),
        (150.0, 1.0),
    ]
    assert all(p.overrides["simulation.duration_s"] == 3.0 and "simulation.duration_s" not in p.inputs for p in points)
    assert spec.input_keys == ["controller.gains.beta_per_s", "estimates.psi_q_fraction"]
    scenario = spec.scenario(points[3].overrides)
    assert scenario.simulation.duration_s == 3.0 and scenario.estimates.psi_q_fraction == 1.0
    assert dict(scenario.controller.gains)["beta"] == 150.0
    assert scenario.name == "paper_fig6"


def test_base_relative_to_the_sweep_file_first_and_shipped_by_name(tmp_path: Path) -> None:
    spec = load_sweep(ROOT / "sweeps" / "demo.toml")
    assert spec.base_path.resolve() == Path(BASE).resolve()
    assert spec_of(base="paper_fig6").base_path.name == "paper_fig6.toml"
    with pytest.raises(ConfigError, match="no such file") as info:
        spec_of(base="nope/x.toml")
    assert info.value.key == "base"


def test_compound_axis_moves_its_keys_together() -> None:
    spec = spec_of(
        axes={
            "estimates.psi_q_fraction + estimates.psi_q_wrong": [[0.5, "all"], [1.5, "gravity"]],
            "estimates.K_fraction": [0.8, 1.2],
        }
    )
    got = [tuple(p.inputs.values()) for p in spec.points()]
    assert got == [(0.5, "all", 0.8), (0.5, "all", 1.2), (1.5, "gravity", 0.8), (1.5, "gravity", 1.2)]
    assert spec.axes[0].name == "estimates.psi_q_fraction + estimates.psi_q_wrong"
    with pytest.raises(ConfigError, match="each value must be an array of 2"):
        spec_of(axes={"estimates.psi_q_fraction + estimates.psi_q_wrong": [0.5, 1.5]})


def test_random_samples_are_seeded_and_in_range() -> None:
    sample = {
        "n": 50,
        "seed": 7,
        "uniform": {"controller.gains.beta_per_s": [50.0, 200.0]},
        "log_uniform": {"controller.gains.L_o": [1.0, 100.0]},
        "choice": {"estimates.psi_q_wrong": ["all", "gravity"]},
    }
    a = spec_of(sample=sample, axes={"estimates.K_fraction": [0.9, 1.1]}).points()
    b = spec_of(sample=sample, axes={"estimates.K_fraction": [0.9, 1.1]}).points()
    c = spec_of(sample={**sample, "seed": 8}, axes={"estimates.K_fraction": [0.9, 1.1]}).points()
    assert len(a) == 100  # the grid times n
    assert [p.inputs for p in a] == [p.inputs for p in b]
    assert [p.inputs for p in a] != [p.inputs for p in c]
    beta = np.array([p.inputs["controller.gains.beta_per_s"] for p in a])
    lo = np.array([p.inputs["controller.gains.L_o"] for p in a])
    assert 50.0 <= beta.min() and beta.max() <= 200.0 and beta.std() > 20.0
    assert 1.0 <= lo.min() and lo.max() <= 100.0
    # uniform in log: about half the draws below the geometric middle 10 (a linear draw puts ~9 % there)
    assert 0.3 < np.mean(lo < 10.0) < 0.7
    assert {p.inputs["estimates.psi_q_wrong"] for p in a} == {"all", "gravity"}
    assert len({p.point_id for p in a}) == 100


def test_point_ids_are_stable_and_follow_base_and_overrides() -> None:
    spec = spec_of(axes={"estimates.psi_q_fraction": [0.9, 1.0]})
    ids = [p.point_id for p in spec.points()]
    assert ids == [p.point_id for p in spec_of(axes={"estimates.psi_q_fraction": [0.9, 1.0]}).points()]
    assert ids[0] == point_id(spec.base_sha, {"estimates.psi_q_fraction": 0.9})
    assert ids[0] != point_id("another base", {"estimates.psi_q_fraction": 0.9})
    assert ids[0] != spec_of(axes={"estimates.psi_q_fraction": [0.9]}, set={"simulation.duration_s": 1.0}).points()[0]


def test_apply_overrides_sets_dotted_keys_on_a_copy() -> None:
    doc = {"controller": {"gains": {"beta_per_s": 100.0}}, "name": "x"}
    out = apply_overrides(doc, {"controller.gains.beta_per_s": 5.0, "robot.sea.defaults.link_damping_Nms_per_rad": 2})
    assert out["controller"]["gains"]["beta_per_s"] == 5.0 and doc["controller"]["gains"]["beta_per_s"] == 100.0
    assert out["robot"]["sea"]["defaults"]["link_damping_Nms_per_rad"] == 2
    with pytest.raises(ConfigError, match="name is a value") as info:
        apply_overrides(doc, {"name.x": 1})
    assert info.value.key == "name.x"


@pytest.mark.parametrize(
    ("doc", "match"),
    [
        ({"axis": {}}, r"unknown key\(s\) \['axis'\]"),
        ({"axes": {"estimates.psi_q_fraction": []}}, "non-empty array"),
        ({"axes": {"estimates.psi_q_fraction": [1.0, 1.0]}}, "repeated values"),
        ({"axes": {"a..b": [1.0]}}, "not a dotted scenario key"),
        ({"axes": {"estimates.K_fraction": [1.0]}, "set": {"estimates.K_fraction": 1.0}}, "more than once"),
        ({"sample": {"n": 0, "uniform": {"estimates.K_fraction": [0.5, 1.0]}}}, r"sample\.n must be an integer >= 1"),
        ({"sample": {"n": 2, "uniform": {"estimates.K_fraction": [1.0, 0.5]}}}, "low < high"),
        ({"sample": {"n": 2, "log_uniform": {"estimates.K_fraction": [0.0, 1.0]}}}, "low > 0"),
        ({"sample": {"n": 2}}, "draws nothing"),
        ({"sample": {"n": 2, "normal": {}}}, "unknown key"),
        # [set] applies to every point: a bad value there fails the sweep, naming the key
        ({"set": {"simulation.duration_s": -1.0}}, r"simulation\.duration_s"),
        ({"set": {"controller.gainz.beta_per_s": 1.0}}, "gainz"),
    ],
)
def test_bad_sweep_files_are_refused_naming_the_key(doc: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        spec_of(**doc)


def test_bad_axis_values_are_left_to_the_point() -> None:
    # one bad value fails its point at run time, not the sweep (a failing point is recorded, never fatal)
    spec = spec_of(axes={"controller.gains.beta_per_s": [100.0, -1.0]})
    points = spec.points()
    spec.scenario(points[0].overrides)
    with pytest.raises(ConfigError, match=r"controller\.gains\.beta_per_s"):
        spec.scenario(points[1].overrides)


def test_shipped_sweeps_load_and_the_robustness_one_is_the_matrix() -> None:
    from sea_hri.app.robustness import two_link_matrix

    demo = load_sweep(ROOT / "sweeps" / "demo.toml")
    assert len(demo.points()) == 4
    rob = load_sweep(ROOT / "sweeps" / "robustness.toml")
    points = rob.points()
    cases = {
        (c.psi_q_fraction, c.wrong, c.psi_theta_fraction, c.D_q, c.K_factor) for c in two_link_matrix()
    }  # the matrix's cases, their sensors aside
    got = {tuple(p.inputs.values()) for p in points}
    assert len(points) == len(cases) == 144 and got == cases
    for p in (points[0], points[-1]):
        s = rob.scenario(p.overrides)
        assert math.isclose(s.simulation.duration_s, 18.0) and dict(s.controller.config)["allow_unstable_gains"]


def test_the_example_of_the_docs_is_a_valid_sweep(tmp_path: Path) -> None:
    text = (ROOT / "docs" / "sweeps.md").read_text().split("```toml\n")[1].split("```")[0]
    (tmp_path / "s.toml").write_text(text.replace('"../scenarios/paper_fig6.toml"', repr(BASE).replace("'", '"')))
    spec = load_sweep(tmp_path / "s.toml")
    points = spec.points()
    assert len(points) == 2 * 2 * 8  # beta x the compound axis x n samples
    for p in points[:2]:
        spec.scenario(p.overrides)
