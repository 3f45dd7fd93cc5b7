"""The documentation's generated pages and pictures (`./dev docs` runs this, then MkDocs):

- cli.md: every command's `--help`, and each subcommand's, as argparse prints it;
- gallery.md and robots/NAME.md: every library robot's picture (`python -m cddr_mj.robots
  show`), its source, its row of `python -m cddr_mj.robots list` and its robot file;
- img/run.png: the paper robot's default square, both plants (a run's xy figure);
- img/gen_*.png: a frame of each kind of video, a run's figures, a workspace map and the
  inverse-dynamics figure.

`python docs/generate.py [DOCS_DIR]` (default: this folder). Nothing here is edited by hand:
the generated files are ignored by git and rebuilt on every build."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

COMMANDS = ("cddr_mj.run", "cddr_mj.study", "cddr_mj.robots", "cddr_mj.report", "cddr_mj.workspace", "cddr_mj.view",
            "cddr_mj.dynamics", "cddr_mj.tune", "cddr_mj.bench")


def _help(module: str, *sub: str) -> str:
    r = subprocess.run([sys.executable, "-m", module, *sub, "--help"], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, COLUMNS="100"))
    if r.returncode != 0:
        raise SystemExit(f"python -m {module} {' '.join(sub)} --help failed: {r.stderr.strip()[-500:]}")
    return r.stdout.rstrip()


def _subcommands(text: str) -> list[str]:
    """The {a,b,c} of a usage line: a command's subcommands."""
    usage = text.split("\n\n", 1)[0]
    m = re.search(r"\{([a-z_,]+)\}", usage)
    return m.group(1).split(",") if m else []


def cli_page(out: Path) -> None:
    parts = ["# Command-line reference", "",
             "Generated from the commands' own argparse parsers (`docs/generate.py`): what `--help` prints.", ""]
    for mod in COMMANDS:
        top = _help(mod)
        parts += [f"## python -m {mod}", "", "```text", top, "```", ""]
        for sub in _subcommands(top):
            if mod == "cddr_mj.bench":  # bench's names are benches, not subcommands with their own help
                break
            parts += [f"### python -m {mod} {sub}", "", "```text", _help(mod, sub), "```", ""]
    (out / "cli.md").write_text("\n".join(parts) + "\n")


def gallery(out: Path) -> None:
    from cddr_mj.cli.robots import show, summary_rows
    from cddr_mj.model.robot import library, load_robot

    (out / "robots").mkdir(exist_ok=True)
    (out / "img").mkdir(exist_ok=True)
    header = ["robot", "motion", "n", "mass kg", "band N", "home taut (closed form)", "margin N",
              "wrench-feasible % (home slice)", "wrench closure %"]
    rows = {r[0]: r for r in summary_rows(library())}
    lines = ["# Robot gallery", "", "Every library robot (`models/robots/`), drawn at home by "
             "`python -m cddr_mj.robots show NAME` with its statics; the field's converted files are on "
             "[Robots](robots.md).", ""]
    for name in library():
        rob = load_robot(name)
        with tempfile.TemporaryDirectory() as tmp:
            png = show(name, Path(tmp))
            shutil.copy(Path(png) / "robot.png", out / "img" / f"robot_{name}.png")
        page = [f"# {name}", "", f"![{name} at home](../img/robot_{name}.png)", "", f"**Source.** {rob.source}", "",
                "| " + " | ".join(header) + " |", "|" + "---|" * len(header), "| " + " | ".join(rows[name]) + " |", "",
                "The robot file:", "", "```toml", Path(rob.path).read_text().rstrip(), "```", ""]
        (out / "robots" / f"{name}.md").write_text("\n".join(page))
        lines += [f"## [{name}](robots/{name}.md)", "", f"![{name}](img/robot_{name}.png)", "",
                  f"{rob.motion}, {rob.n} cables, {rob.mass:g} kg. {rob.source}", ""]
    (out / "gallery.md").write_text("\n".join(lines))


def run_picture(out: Path) -> None:
    import cddr_mj
    from cddr_mj.core.figstyle import pyplot
    from cddr_mj.outputs.plots import xy_paths

    res = cddr_mj.run(cddr_mj.config("square", duration=20.0, video=False, figures=False))
    (out / "img").mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copy(xy_paths(res, Path(tmp), pyplot()), out / "img" / "run.png")


def _command_dir(tmp: Path, *argv: str) -> Path:
    """Run `python -m ARGV --out TMP --quiet`-style commands; the one directory they wrote."""
    r = subprocess.run([sys.executable, "-m", *argv, "--out", str(tmp)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise SystemExit(f"python -m {' '.join(argv)} failed: {r.stderr.strip()[-800:]}")
    (d,) = [p for p in tmp.iterdir() if p.is_dir()]
    return d


def _frame(video: Path, t: float, png: Path) -> None:
    """The frame at t s of a run's video, as PNG (imageio-ffmpeg's ffmpeg, as the runs use)."""
    import imageio_ffmpeg

    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-loglevel", "error", "-y", "-ss", f"{t:g}", "-i", str(video),
                    "-frames:v", "1", str(png)], check=True, timeout=120)


def pictures(out: Path) -> None:
    """The pictures the pages show (img/gen_*.png): a frame of each kind of video (a planar
    robot's, a spatial rigid one's), a run's figures, a workspace map and the inverse-dynamics
    figure, each made by the command a user runs."""
    img = out / "img"
    img.mkdir(exist_ok=True)
    for robot, t in (("cddr4", 2.0), ("ipanema1", 2.0)):
        with tempfile.TemporaryDirectory() as tmp:
            run = _command_dir(Path(tmp), "cddr_mj.run", "square", "--robot", robot, "--duration", "4", "--quiet")
            _frame(run / "video.mp4", t, img / f"gen_video_{robot}.png")
            if robot == "cddr4":
                for fig in ("error_time", "tensions", "kinematic_vs_physics"):
                    shutil.copy(run / f"{fig}.png", img / f"gen_{fig}.png")
    with tempfile.TemporaryDirectory() as tmp:
        ws = _command_dir(Path(tmp), "cddr_mj.workspace", "--robot", "kntu")
        shutil.copy(ws / "workspace.png", img / "gen_workspace_kntu.png")
    with tempfile.TemporaryDirectory() as tmp:
        dyn = _command_dir(Path(tmp), "cddr_mj.dynamics", "square", "--robot", "kntu", "--winch", "torque",
                           "--duration", "20")
        shutil.copy(dyn / "inverse_dynamics.png", img / "gen_inverse_dynamics_kntu.png")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path(__file__).resolve().parent
    cli_page(out)
    gallery(out)
    run_picture(out)
    pictures(out)
    print(f"generated {out}/cli.md, gallery.md, robots/, img/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
