"""The documentation cannot go stale: the site builds with warnings as errors from a copy of
docs/ (its generated pages and pictures made as `./dev docs` makes them), its pages hold a
picture of every library robot, every command and the API's names; README stays a front
door; the docs' Python and robot-file blocks run. (Every command the docs show answers
--help: tests/test_trust.py, which reads README and docs/ alike.)"""

import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _blocks(kind: str):
    for page in sorted(DOCS.glob("*.md")):
        for m in re.finditer(rf"(<!-- slow -->\n)?```{kind}\n(.*?)```", page.read_text(), re.S):
            yield page.name, bool(m.group(1)), m.group(2)


def test_readme_is_a_front_door():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    for page in re.findall(r"\]\((docs/[\w-]+\.md)\)", text):  # every page it points to exists
        assert (ROOT / page).is_file(), page
    assert "./dev run square" in text and "./dev test" in text and "## Python API" in text


def test_every_page_is_in_the_site_s_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    generated = {"cli.md", "gallery.md"}
    for page in DOCS.glob("*.md"):
        assert f": {page.name}" in nav, page.name
    assert all(f": {g}" in nav for g in generated)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built as `./dev docs` builds it, from a copy (the checkout is left as it is)."""
    work = tmp_path_factory.mktemp("docs")
    shutil.copytree(DOCS, work / "docs", ignore=shutil.ignore_patterns("cli.md", "gallery.md", "robots", "robot_*.png",
                                                                        "gen_*.png"))
    shutil.copy(ROOT / "mkdocs.yml", work / "mkdocs.yml")
    r = subprocess.run([sys.executable, str(work / "docs" / "generate.py"), str(work / "docs")], capture_output=True,
                       text=True, timeout=600, cwd=work)
    assert r.returncode == 0, r.stderr[-3000:]
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(work / "mkdocs.yml"), "-d",
                        str(work / "site")], capture_output=True, text=True, timeout=600, cwd=ROOT,
                       env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    assert "WARNING" not in r.stderr, r.stderr[-3000:]
    return work / "site"


def test_the_site_builds_offline_with_a_page_and_a_picture_for_every_robot(site):
    from cddr_mj.model.robot import library

    assert (site / "index.html").is_file() and (site / "img" / "run.png").stat().st_size > 10_000
    for pic in ("video_cddr4", "video_ipanema1", "error_time", "tensions", "kinematic_vs_physics", "workspace_kntu",
                "inverse_dynamics_kntu"):  # a frame of each kind of video, a run's figures, a map, inverse dynamics
        assert (site / "img" / f"gen_{pic}.png").stat().st_size > 10_000, pic
    for name in library():
        page = (site / "robots" / f"{name}.html").read_text()
        assert f"robot_{name}.png" in page and (site / "img" / f"robot_{name}.png").stat().st_size > 10_000
        assert name in (site / "gallery.html").read_text()
    for html in site.rglob("*.html"):  # nothing fetched from elsewhere
        text = html.read_text()
        assert not re.search(r"<(script|link)[^>]+(src|href)=\"https?://", text), html.name


def test_the_cli_page_names_every_command_and_the_api_page_every_name(site):
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_generate", DOCS / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    COMMANDS = gen.COMMANDS

    cli = (site / "cli.html").read_text()
    for mod in COMMANDS:
        assert f"python -m {mod}" in cli, mod
    for sub in ("step", "square", "paper", "tune", "list", "show", "convert"):
        assert sub in cli
    api = (site / "api.html").read_text()
    for name in ("cddr_mj.config", "cddr_mj.simulate", "cddr_mj.run", "run_all", "cddr_mj.load_run",
                 "cddr_mj.inverse_dynamics", "Registry", "PhysicsParams", "ModelParams"):
        assert name in api, name


@pytest.mark.parametrize("page, code", [pytest.param(p, c, marks=[pytest.mark.slow] if slow else [])
                                        for p, slow, c in _blocks("python")],
                         ids=[f"{p}-{i}" for i, (p, _, _) in enumerate(_blocks("python"))])
def test_every_python_block_of_the_docs_runs(page, code, tmp_path):
    """Each ```python block in a fresh interpreter (one a page marks `<!-- slow -->`, a block
    that takes minutes, runs with the slow tests)."""
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=280)
    assert r.returncode == 0, (page, r.stderr[-3000:])


@pytest.mark.parametrize("page, block", [(p, c) for p, _, c in _blocks("toml") if "[[cables]]" in c or "[cable]" in c])
def test_every_robot_file_block_of_the_docs_reads(page, block):
    """A TOML block with cables is a robot file (or its [cable] table): it parses, and a whole
    one loads as a robot."""
    from cddr_mj.model.robot import CABLE_KEYS, ROBOT_KEYS, WINCH_KEYS, _from_dict

    d = tomllib.loads(block)
    assert set(d) <= ROBOT_KEYS | set(CABLE_KEYS), sorted(set(d) - ROBOT_KEYS)  # a [cable] table alone, or a file
    assert set(d.get("cable", {})) <= set(CABLE_KEYS) and set(d.get("winch", {})) <= set(WINCH_KEYS)
    for c in d.get("cables", []):
        assert set(c) <= {"anchor", "attachment", "name", "pulley"}, c
    if "motion" in d and len(d.get("cables", [])) > 1:  # a whole robot file loads
        assert _from_dict(d, "doc").n == len(d["cables"])


def test_the_robot_table_is_what_robots_list_prints():
    """docs/robots.md's table of every robot is `python -m cddr_mj.robots list --runs
    --duration 20`'s output: its statics and workspace columns are recomputed here and must
    agree cell by cell (the run columns take minutes: `robots list --runs` regenerates them)."""
    from cddr_mj.cli.robots import summary_rows
    from cddr_mj.model.robot import field_library, library

    text = (DOCS / "robots.md").read_text()
    rows = [line.strip("|").split(" | ") for line in text.splitlines() if line.startswith("| ")
            and not line.startswith("| robot |")]
    table = {r[0].strip(): [c.strip() for c in r] for r in rows if r[0].strip() in set(library() + field_library())}
    assert set(table) == set(library() + field_library())
    for row in summary_rows(library() + field_library()):
        assert table[row[0]][:11] == row, row[0]


def _matches(printed: str, value: float) -> bool:
    """A number as a table prints it equals `value` to its printed digits."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(float(printed) - value) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9) + 1e-12


@pytest.mark.slow
def test_the_model_based_comparison_table_is_what_its_command_computes():
    """docs/control.md's kntu table (`python examples/model_based.py --duration 20`: the
    quintic square on torque winches, the model exact) against a run of the same config:
    every printed number (RMS and max in mm and mrad, the tensions after 1 s, slack %,
    energy) to its printed digits."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("model_based_example", ROOT / "examples" / "model_based.py")
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    res = ex.results("kntu", "square", 20.0, 0.0, workers=2)
    labels = {"PI": "pi", "SMC": "smc", "Fuzzy-SMC": "fuzzy_smc", "CTC": "ctc", "PD+G": "pdg", "LQR": "lqr"}
    text = (DOCS / "control.md").read_text()
    table = text[text.index("| controller | RMS x, y mm | RMS θ mrad"):].split("\n\n")[0].splitlines()[2:]
    assert len(table) == 6
    for line in table:
        cells = [c.strip() for c in line.strip("|").split("|")]
        m = res.metrics["physics"][labels[cells[0]]]
        rx, ry = cells[1].split(", ")
        mx, my = cells[3].split(", ")
        lo, hi = cells[4].split(" … ")
        checks = [(rx, 1e3 * m["rms_error"]["x"]), (ry, 1e3 * m["rms_error"]["y"]), (cells[2], 1e3 * m["rms_error"]["theta"]),
                  (mx, 1e3 * m["max_abs_error_after_lead_in"]["x"]), (my, 1e3 * m["max_abs_error_after_lead_in"]["y"]),
                  (lo, m["tension_min_after_1s"]), (hi, m["tension_max_after_1s"]), (cells[5], 100 * m["slack_fraction"]),
                  (cells[6], m["energy"])]
        for printed, value in checks:
            assert _matches(printed, value), (cells[0], printed, value)
