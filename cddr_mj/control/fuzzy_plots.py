"""Pictures of the fuzzy surface a fuzzy-control user expects: s_F(e, ∫e) in 3-D
(MATLAB's gensurf), a heat map with the rule grid, the membership functions (Fig. 5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cddr_mj.control.fuzzy import INPUT_RANGE, RULE_TABLE, TERMS, build_variables, make_fast_surface
from cddr_mj.core.figstyle import COLUMN, PAGE, save_figure


def surface_grid(output_points: int, n: int = 121):
    g = np.linspace(-INPUT_RANGE, INPUT_RANGE, n)
    e, ie = np.meshgrid(g, g)  # rows: ∫e, columns: e
    return g, make_fast_surface(output_points)(e, ie)


def write_fuzzy_figures(params, out: Path, plt) -> list[Path]:
    """fuzzy_surface_3d, fuzzy_surface_heatmap, fuzzy_membership (.png) and fuzzy_surface.npz."""

    g, s = surface_grid(params.output_points)
    np.savez(out / "fuzzy_surface.npz", e=g, integral=g, s=s,
             note=np.array("s[i, j] = s_F(e=e[j], integral=integral[i])"))
    files = []
    fig = plt.figure(figsize=(COLUMN * 1.2, COLUMN))
    ax = fig.add_subplot(projection="3d")
    E, I = np.meshgrid(g, g)
    ax.plot_surface(E, I, s, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel("e")
    ax.set_ylabel("∫e")
    ax.set_zlabel("$s_F$")
    ax.set_title("fuzzy sliding surface $s_F(e, \\int e)$")
    files.append(save_figure(fig, out / "fuzzy_surface_3d.png"))

    fig, ax = plt.subplots(figsize=(COLUMN * 1.15, COLUMN))
    im = ax.imshow(s, origin="lower", extent=(g[0], g[-1], g[0], g[-1]), cmap="RdBu_r", vmin=-0.6, vmax=0.6)
    centres = np.linspace(-INPUT_RANGE, INPUT_RANGE, len(TERMS))
    # the grid between the terms' peaks, each rule's output term in its own cell (on the
    # peaks, the labels sat on the lines)
    for c in (centres[:-1] + centres[1:]) / 2:
        ax.axvline(c, color="k", lw=0.3, alpha=0.5)
        ax.axhline(c, color="k", lw=0.3, alpha=0.5)
    for r, row in enumerate(RULE_TABLE):
        for col, out_term in enumerate(row):
            ax.text(centres[col], centres[r], out_term, ha="center", va="center", fontsize=5,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7))
    half = (centres[1] - centres[0]) / 2  # the outer terms' cells whole: a margin beyond the universes (grey)
    ax.set_xlim(centres[0] - half, centres[-1] + half)
    ax.set_ylim(centres[0] - half, centres[-1] + half)
    ax.set_facecolor("0.85")
    ax.set_xticks(centres, TERMS)
    ax.set_yticks(centres, TERMS)
    ax.set_xlabel("e")
    ax.set_ylabel("∫e")
    ax.grid(False)
    fig.colorbar(im, ax=ax, label="$s_F$", shrink=0.8)
    ax.set_title("$s_F$ with the rule grid (Table 1)")
    files.append(save_figure(fig, out / "fuzzy_surface_heatmap.png"))

    e, ie, sv = build_variables(params.output_points)
    fig, axes = plt.subplots(1, 3, figsize=(PAGE, 1.6))
    for ax, var, label in zip(axes, (e, ie, sv), ("e", "∫e", "$s_F$")):
        for t in TERMS:
            ax.plot(var.universe, var[t].mf, label=t)
        ax.set_xlabel(label)
        ax.set_ylabel("membership")
        ax.set_ylim(0, 1.05)
    axes[2].legend(loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("membership functions (paper Fig. 5)", fontsize=8)
    files.append(save_figure(fig, out / "fuzzy_membership.png"))
    return files
