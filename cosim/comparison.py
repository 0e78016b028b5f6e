"""`cosim compare`: the same scene under each coupling mode, side by side (table, CSV and plot)."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .scene import load_scene
from .studies import Variant, run_columns

COLUMNS = [("mode", "mode", ""), ("max_displacement", "max displacement", "m"),
           ("max_von_mises", "max von Mises", "Pa"), ("contact_force", "total contact force", "N"),
           ("wall_time_s", "wall time", "s"), ("iterations_total", "coupling iterations", ""),
           ("interface_residual", "interface residual (end)", ""), ("converged", "converged", "")]
# After the results: whether the run failed, and where it ran at what cost (study.run_columns).
RUN_COLUMNS = ["failed", "process_wall_time_s", "cpu_time_s", "worker"]


def row_of(summary: dict) -> dict:
    fem = summary.get("fem", {})
    coupling = summary.get("coupling", {})
    force = coupling.get("force_total")
    return {"mode": summary["mode"], "max_displacement": fem.get("max_displacement"),
            "max_von_mises": fem.get("max_von_mises"),
            "contact_force": float(np.linalg.norm(force)) if force is not None else None,
            "wall_time_s": summary["wall_time_s"], "iterations_total": coupling.get("iterations_total"),
            "interface_residual": coupling.get("interface_residual"),
            "converged": coupling.get("converged") if summary["mode"] != "two-way-explicit" else None}


def plan(scene_path: str, base_sets: list[str], scene, modes: list[str]) -> list[Variant]:
    """Each mode as a variant of its own (a whole `cosim run`, like a study's); coupling.adapt halves implicit
    windows only."""
    variants = []
    for mode in modes:
        settings = {"coupling.mode": mode}
        if scene.coupling.adapt and mode != "two-way-implicit":
            settings["coupling.adapt"] = "false"
        variants.append(Variant(mode, settings))
        load_scene(scene_path, base_sets + variants[-1].overrides())
    return variants


def finish(variants: list[Variant], out: Path, title: str) -> list[dict]:
    rows = [{**(row_of(v.summary) if v.summary else {"mode": v.name}), "failed": v.failure, **run_columns(v.run)}
            for v in variants]
    write_table(rows, out / "compare.csv")
    plot(rows, out / "compare.png", title)
    return rows


def write_table(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=[c for c, _, _ in COLUMNS] + RUN_COLUMNS, restval="")
        writer.writeheader()
        writer.writerows(rows)


def format_table(rows: list[dict]) -> str:
    heads = [f"{label} [{unit}]" if unit else label for _, label, unit in COLUMNS]
    cells = [[_fmt(r.get(c)) for c, _, _ in COLUMNS] if not r["failed"] else [r["mode"], f"failed: {r['failed']}"]
             + [""] * (len(COLUMNS) - 2) for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(heads, widths))]
    lines += ["  ".join(c.ljust(w) for c, w in zip(cell, widths)) for cell in cells]
    return "\n".join(lines)


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def plot(rows: list[dict], path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = COLUMNS[1:6]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.4))
    modes = [r["mode"] for r in rows]
    for ax, (key, label, unit) in zip(axes, panels):
        values = [r[key] if r.get(key) is not None else 0.0 for r in rows]
        ax.bar(range(len(modes)), values, color=["#4c72b0", "#dd8452", "#55a868", "#c44e52"][:len(modes)])
        ax.set_xticks(range(len(modes)), modes, rotation=30, ha="right", fontsize=8)
        ax.set_title(f"{label}" + (f" [{unit}]" if unit else ""), fontsize=9)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
    fig.suptitle(f"{title}: coupling modes compared", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
