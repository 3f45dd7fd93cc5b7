"""index.html for a run, paper or study directory: its tables (from report.md), every
figure, the video, the config and versions, and a link to each file. Self-contained:
relative links only, no script, nothing from the network."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

STYLE = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; padding: 0 1em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 12px; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
thead { background: #f2f2f2; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figure img { max-width: 520px; border: 1px solid #ddd; }
figcaption { font-size: 12px; color: #555; }
pre { background: #f7f7f7; padding: 0.6em; overflow: auto; font-size: 11px; max-height: 30em; }
video { max-width: 100%; border: 1px solid #ccc; }
"""


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


def markdown(md: str) -> str:
    """The Markdown our reports use: headings, tables, bullets, images, paragraphs."""
    out, lines, i = [], md.splitlines(), 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("#"):
            level = len(ln) - len(ln.lstrip("#"))
            out.append(f"<h{min(level + 1, 6)}>{_inline(ln[level:].strip())}</h{min(level + 1, 6)}>")
        elif ln.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
                if not all(re.fullmatch(r":?-{3,}:?", c) for c in cells):
                    rows.append(cells)
                i += 1
            head, body = rows[0], rows[1:]
            out.append("<table><thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr></thead><tbody>"
                       + "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body)
                       + "</tbody></table>")
            continue
        elif ln.startswith("- "):
            items = []
            while i < len(lines) and lines[i].startswith("- "):
                items.append(f"<li>{_inline(lines[i][2:])}</li>")
                i += 1
            out.append("<ul>" + "".join(items) + "</ul>")
            continue
        elif re.fullmatch(r"!\[[^\]]*\]\([^)]+\)", ln.strip()):
            alt, src = re.fullmatch(r"!\[([^\]]*)\]\(([^)]+)\)", ln.strip()).groups()
            out.append(f'<img src="{html.escape(src)}" alt="{html.escape(alt)}">')
        elif ln.strip():
            out.append(f"<p>{_inline(ln)}</p>")
        i += 1
    return "\n".join(out)


def final_name(name: str) -> str:
    """A run directory's name once complete: `.name.partial` (being written) is `name`."""
    if name.startswith(".") and name.endswith(".partial"):
        return name[1 : -len(".partial")]
    return name


def write_index(d: Path) -> Path:
    """Build d/index.html from what the directory holds."""
    d = Path(d)
    title = final_name(d.name)
    parts = [f"<h1>{html.escape(title)}</h1>"]
    if (d / "report.md").exists():
        parts.append(markdown((d / "report.md").read_text()))
    videos = sorted(d.glob("video*.mp4"))
    for v in videos:
        parts.append(f'<h2>Video: {html.escape(v.name)}</h2><video controls preload="metadata" src="{v.name}"></video>')
    figs = sorted(p for p in d.rglob("*.png") if p.is_file())
    if figs:
        parts.append("<h2>Figures</h2>")
        for f in figs:
            rel = f.relative_to(d).as_posix()
            parts.append(f'<figure><a href="{html.escape(rel)}"><img src="{html.escape(rel)}" alt="{html.escape(rel)}" '
                         f'loading="eager"></a><figcaption>{html.escape(rel)}</figcaption></figure>')
    cfg = d / "config.json" if (d / "config.json").exists() else d / "spec.json"
    if cfg.exists():
        doc = json.loads(cfg.read_text())
        if "versions" in doc:
            parts.append("<h2>Versions</h2><table><tbody>" + "".join(
                f"<tr><td>{html.escape(k)}</td><td>{html.escape(str(v))}</td></tr>" for k, v in doc["versions"].items())
                + "</tbody></table>")
        parts.append(f"<h2>Configuration ({cfg.name})</h2><pre>{html.escape(json.dumps(doc, indent=1, sort_keys=True))}</pre>")
    files = sorted(p for p in d.rglob("*") if p.is_file() and p.name != "index.html" and not p.name.startswith("."))
    parts.append("<h2>Files</h2><ul>" + "".join(
        f'<li><a href="{html.escape(p.relative_to(d).as_posix())}">{html.escape(p.relative_to(d).as_posix())}</a> '
        f"({p.stat().st_size:,} bytes)</li>" for p in files) + "</ul>")
    page = ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + html.escape(title)
            + "</title><style>" + STYLE + "</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")
    path = d / "index.html"
    path.write_text(page)
    return path
