"""`cosim study`: accuracy against cost. Runs the product of the varied settings as `cosim run` subprocesses,
compares each variant with the finest one and writes a table (CSV, printed) and a plot of error against wall time
with the Pareto front marked."""
from __future__ import annotations

import csv
import itertools
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim_common.scene import SceneError
from cosim_common.threads import default_threads

from .executors import Task
from .scene import dumps, load_scene, parse_override, read_scene

# Settings with a direction of refinement: the reference takes the finest value of each.
FINEST = {"dem.dt": min, "coupling.window": min, "coupling.convergence.tolerance": min,
          "fem.order": max, "fem.refine": max}


@dataclass
class Variant:
    name: str
    settings: dict  # key -> value as typed on the command line
    reference: bool = False
    summary: dict | None = None
    failure: str = ""
    quantities: dict = field(default_factory=dict)
    errors: dict = field(default_factory=dict)
    run: dict = field(default_factory=dict)  # where and how long: executors.run_task's result

    def overrides(self) -> list[str]:
        return [f"{k}={v}" for k, v in self.settings.items()]

    @property
    def label(self) -> str:
        return ", ".join(f"{k.split('.')[-1]}={v}" for k, v in self.settings.items())


def parse_vary(texts: list[str]) -> dict[str, list[str]]:
    varied: dict[str, list[str]] = {}
    for text in texts:
        key, sep, values = text.partition("=")
        key = key.strip()
        items = [v.strip() for v in values.split(",")]
        if not sep or not key or not all(items):
            raise SceneError(f"--vary {text!r} must be KEY=V1,V2,... (no empty values)")
        if key in varied:
            raise SceneError(f"--vary {key}: the key is varied twice")
        if len(set(items)) != len(items):
            raise SceneError(f"--vary {text!r}: a value is listed twice")
        varied[key] = items
    return varied


def parse_reference(text: str | None) -> dict[str, str]:
    if not text:
        return {}
    out = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise SceneError(f"--reference {text!r} must be KEY=V,KEY=V,...")
        out[key.strip()] = value.strip()
    return out


def _typed(value: str):
    return parse_override(f"v={value}")[1]


def plan(scene_path: str, base_sets: list[str], varied: dict[str, list[str]],
         reference: dict[str, str]) -> tuple[list[Variant], Variant, list[str]]:
    """The variants of the product and the reference (one of them, or an extra run); every scene is loaded
    (validated) here, so a bad key or value stops the study before anything runs."""
    notes = []
    variants = [Variant(f"v{i + 1:02d}", dict(zip(varied, combo)))
                for i, combo in enumerate(itertools.product(*varied.values()))]
    for v in variants:
        _validate(scene_path, base_sets, v)
    ref_settings = {}
    for key, values in varied.items():
        if key in reference:
            ref_settings[key] = reference[key]
        elif key in FINEST:
            ref_settings[key] = FINEST[key](values, key=_typed)
        else:
            ref_settings[key] = values[0]
            notes.append(f"{key} has no finer direction: the reference takes its first value {values[0]} "
                         "(name another with --reference)")
    ref_settings.update({k: v for k, v in reference.items() if k not in varied})
    ref = next((v for v in variants if v.settings == ref_settings), None)
    if ref is None:
        ref = Variant("ref", ref_settings)
        _validate(scene_path, base_sets, ref)
        variants.append(ref)
        notes.append("the reference is not one of the variants: it runs as an extra variant 'ref'")
    ref.reference = True
    return variants, ref, notes


def _validate(scene_path: str, base_sets: list[str], v: Variant) -> None:
    try:
        load_scene(scene_path, base_sets + v.overrides())
    except SceneError as exc:
        raise SceneError(f"variant {' '.join(v.overrides())}: {exc}") from None


def tasks(scene_path: str, base_sets: list[str], variants: list[Variant], out: Path, threads: int | None,
          shared_sets: list[str]) -> list[Task]:
    """Each variant as a whole `cosim run` of its own, on its scene resolved here: the overrides applied, every
    path (the scene file's and the --set values') made absolute from the scene's folder, so that a worker that
    starts elsewhere reads neither the scene file nor anything relative."""
    out = out.resolve()
    made = []
    for v in variants:
        scene, _ = read_scene(scene_path, shared_sets + base_sets + v.overrides())
        argv = ["--out", str(out / v.name), "--quiet", "--overwrite", "--no-plots"]
        if threads:
            argv += ["--threads", str(threads)]
        made.append(Task(v.name, dumps(scene), argv, str(out / v.name), str(out / "logs" / f"{v.name}.log")))
    return made


def shared_threads(scene_path: str, base_sets: list[str], backend, threads: int | None) -> list[str]:
    """Runs that go at once on this machine share its cores: each DEM its share, unless the scene (or a
    variant, whose own setting comes later and wins) says how many. A cluster's hosts are not this machine:
    there each run takes its host's cores (README: one single-threaded worker a host, or --threads)."""
    if backend.local and backend.jobs > 1 and not threads and load_scene(scene_path, base_sets).dem.threads is None:
        return [f"dem.threads={default_threads(backend.jobs)}"]
    return []


def run_study(scene_path: str, base_sets: list[str], variants: list[Variant], out: Path, backend,
              threads: int | None, quiet: bool, timeout_s: float | None = None) -> str:
    """Runs the variants, filling each one's summary or failure; returns why the runs stopped coming back where
    the backend's scheduler went away, else ''."""
    shared_sets = shared_threads(scene_path, base_sets, backend, threads)
    by_name = {v.name: v for v in variants}

    def report(task: Task, result: dict) -> None:
        v = by_name[task.name]
        v.summary, v.failure, v.run = result["summary"], result["failure"], result
        if not quiet:
            what = f"failed ({v.failure})" if v.failure else f"{v.summary['wall_time_s']:.1f} s"
            where = f" on {result['worker']}" if result["worker"] else ""
            print(f"  {v.name} [{v.label}]{' (reference)' if v.reference else ''}: {what}{where}",
                  file=sys.stderr, flush=True)
    backend.run(tasks(scene_path, base_sets, variants, out, threads, shared_sets), timeout_s, report)
    return backend.lost


def quantities(summary: dict, footprint: bool) -> dict[str, tuple[object, bool]]:
    """Name -> (value, converges). Vector values are compared as vectors. Under point loads (the vertex mapping's
    forces on FE nodes) the largest displacement and the peak stress are singular: they grow with every
    refinement, so they are shown as peak_* (mesh-dependent) and kept out of the error; under the footprint
    mapping's tractions they converge."""
    fem, cpl = summary.get("fem", {}), summary.get("coupling", {})
    q: dict[str, tuple[object, bool]] = {}
    if "max_displacement" in fem:
        q["max_displacement" if footprint else "peak_displacement"] = (fem["max_displacement"], footprint)
    if "reaction_total" in fem:
        q["support_reaction"] = (fem["reaction_total"], True)
    if "force_total" in cpl:
        q["contact_force"] = (cpl["force_total"], True)
    for name, probe in sorted(fem.get("probes", {}).items()):
        if probe.get("inside"):
            q[f"probe_{name}_von_mises"] = (probe["von_mises"], True)
    if "max_von_mises" in fem:
        q["max_von_mises" if footprint else "peak_von_mises"] = (fem["max_von_mises"], footprint)
    return q


# What quantities() shows but leaves out of the error under point loads, and their units.
MESH_DEPENDENT = {"peak_displacement": "m", "peak_von_mises": "Pa"}

# Changes below this fraction of a quantity are the solvers' rounding (an iterative FE solve's 1e-10), not
# convergence.
ROUNDING = 1e-8

# Settings refined in steps: how much finer one step is (fem.refine halves the elements' size each level).
REFINEMENT_RATIO = {"fem.refine": lambda coarse, fine: 2.0 ** (int(fine) - int(coarse)),
                    "dem.dt": lambda coarse, fine: float(coarse) / float(fine),
                    "coupling.window": lambda coarse, fine: float(coarse) / float(fine)}


def observed_orders(variants: list[Variant], varied: list[str], converging: list[str]) -> list[dict]:
    """For each refined setting and each converging quantity, along every sequence of three or more variants
    that differ in that setting alone (coarse to fine): the changes between neighbours and the observed order
    p = log(change_i / change_i+1) / log(ratio), the last pair's (h^p convergence: each refinement's change is
    ratio^-p of the previous one)."""
    out = []
    done = [v for v in variants if v.summary is not None]
    for key in (k for k in varied if k in REFINEMENT_RATIO):
        others = [k for k in varied if k != key]
        groups: dict[tuple, list[Variant]] = {}
        for v in done:
            groups.setdefault(tuple(v.settings.get(k) for k in others), []).append(v)
        for fixed, members in groups.items():
            # coarse to fine: finer is the setting's FINEST direction
            members = sorted(members, key=lambda v: float(v.settings[key]), reverse=FINEST[key] is min)
            if len(members) < 3:
                continue
            for name in converging:
                values = [v.quantities.get(name, (None,))[0] for v in members]
                if any(value is None for value in values):
                    continue
                changes = [float(np.linalg.norm(np.subtract(b, a, dtype=float))) for a, b in zip(values, values[1:])]
                # a quantity the refinement does not move (the load on a fixed DEM) changes by rounding only
                settled = max(changes) <= ROUNDING * float(np.linalg.norm(np.asarray(values[-1], float)))
                ratio = REFINEMENT_RATIO[key](members[-2].settings[key], members[-1].settings[key])
                order = (float(np.log(changes[-2] / changes[-1]) / np.log(ratio))
                         if not settled and changes[-1] > 0.0 and changes[-2] > 0.0 else None)
                out.append({"setting": key, "values": [v.settings[key] for v in members],
                            "fixed": dict(zip(others, fixed)), "quantity": name, "changes": changes,
                            "settled": settled,
                            "halving": settled or all(b <= 0.5 * a for a, b in zip(changes, changes[1:])),
                            "observed_order": order})
    return out


def format_orders(orders: list[dict]) -> list[str]:
    lines = []
    for o in orders:
        fixed = ", ".join(f"{k}={v}" for k, v in o["fixed"].items())
        order = "-" if o["observed_order"] is None else f"{o['observed_order']:.2f}"
        verdict = (", unchanged (to rounding)" if o["settled"] else f", observed order {order}"
                   + ("" if o["halving"] else " (a change not at most half the previous one)"))
        lines.append(f"{o['setting']} {','.join(o['values'])}{' (' + fixed + ')' if fixed else ''}: "
                     f"{o['quantity']} changes {', '.join(f'{c:.3g}' for c in o['changes'])}{verdict}")
    return lines


def _relative(a, b) -> float:
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    scale = float(np.linalg.norm(b))
    diff = float(np.linalg.norm(a - b))
    return diff / scale if scale > 0 else (0.0 if diff == 0 else float("inf"))


def evaluate(variants: list[Variant], ref: Variant, footprint: bool) -> list[str]:
    """Fills each variant's quantities and errors against the reference; returns the converging names."""
    if ref.summary is None:
        raise SceneError(f"the reference run {ref.name} [{ref.label}] failed: {ref.failure}")
    ref_q = quantities(ref.summary, footprint)
    converging = [k for k, (_, conv) in ref_q.items() if conv]
    for v in variants:
        if v.summary is None:
            continue
        v.quantities = quantities(v.summary, footprint)
        v.errors = {k: _relative(v.quantities[k][0], ref_q[k][0]) for k in converging if k in v.quantities}
        v.errors["error"] = max(v.errors.values()) if v.errors else None
    return converging


def pareto(variants: list[Variant]) -> set[str]:
    """Variants no other one beats in both wall time and error."""
    done = [v for v in variants if v.summary is not None and v.errors.get("error") is not None]
    front = set()
    for v in done:
        t, e = v.summary["wall_time_s"], v.errors["error"]
        if not any(w is not v and w.summary["wall_time_s"] <= t and w.errors["error"] <= e
                   and (w.summary["wall_time_s"] < t or w.errors["error"] < e) for w in done):
            front.add(v.name)
    return front


def _scalar(value) -> float:
    return float(np.linalg.norm(value)) if isinstance(value, list) else float(value)


def rows(variants: list[Variant], varied: list[str], converging: list[str], front: set[str]) -> list[dict]:
    out = []
    for v in variants:
        row = {"variant": v.name, **{k: v.settings.get(k, "") for k in varied},
               "reference": int(v.reference), "pareto": int(v.name in front), "failed": v.failure}
        s = v.summary or {}
        row["wall_time_s"] = s.get("wall_time_s")
        row["dem_steps"] = s.get("dem", {}).get("steps")
        row["fem_dofs"] = s.get("fem", {}).get("dofs")
        row["coupling_iterations"] = s.get("coupling", {}).get("iterations_total")
        row["error"] = v.errors.get("error")
        for k in converging:
            row[f"err_{k}"] = v.errors.get(k)
        for k, (value, _) in v.quantities.items():
            row[k] = _scalar(value)
        row.update(run_columns(v.run))
        out.append(row)
    return out


def run_columns(run: dict) -> dict:
    """Where each run went and what it cost there: the wall time of its `cosim run` process from start to
    exit and the CPU time of its process tree (master and solvers) over it."""
    return {"process_wall_time_s": run.get("wall_time_s"), "cpu_time_s": run.get("cpu_time_s"),
            "worker": run.get("worker", "")}


def write_csv(table: list[dict], path: Path) -> None:
    fields = list(dict.fromkeys(k for row in table for k in row))
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(table)


def _fmt(value) -> str:
    if value is None or value == "":
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def format_table(table: list[dict], varied: list[str], converging: list[str]) -> str:
    singular = [k for k in MESH_DEPENDENT if any(k in r for r in table)]
    cols = (["variant"] + varied + ["wall_time_s", "dem_steps", "fem_dofs", "coupling_iterations", "error"]
            + [f"err_{k}" for k in converging] + singular)
    heads = [f"{c} [{MESH_DEPENDENT[c]}] (mesh-dependent, not in error)" if c in MESH_DEPENDENT else c
             for c in cols]
    cells = []
    for r in table:
        line = [_fmt(r.get(c)) for c in cols]
        line[0] += " (ref)" if r["reference"] else (" *" if r["pareto"] else "")
        if r["failed"]:
            line[len(varied) + 1:] = ["failed"] + [""] * (len(cols) - len(varied) - 2)
        cells.append(line)
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(heads, widths))]
    lines += ["  ".join(c.ljust(w) for c, w in zip(cell, widths)) for cell in cells]
    lines.append("* on the Pareto front (no variant is both faster and more accurate); error = the largest "
                 "relative error of " + ", ".join(converging) + " against the reference")
    return "\n".join(lines)


def plot(variants: list[Variant], front: set[str], path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    done = [v for v in variants if v.summary is not None and v.errors.get("error") is not None]
    others = [v for v in done if not v.reference]
    positive = [v.errors["error"] for v in others if v.errors["error"] > 0]
    floor = min(positive) / 10 if positive else 1e-12
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for v in others:
        e = v.errors["error"]
        on = v.name in front
        ax.scatter(v.summary["wall_time_s"], max(e, floor), s=50 if on else 30, marker="o" if e > 0 else "v",
                   color="#c44e52" if on else "#4c72b0", zorder=3)
        # the front's points carry their settings, the others their variant name (the table has the rest)
        ax.annotate(f"{v.name}: {v.label}" if on else v.name, (v.summary["wall_time_s"], max(e, floor)),
                    fontsize=6.5 if on else 6, color="0.1" if on else "0.45", xytext=(4, 3),
                    textcoords="offset points")
    line = sorted((v for v in others if v.name in front), key=lambda v: v.summary["wall_time_s"])
    if line:
        ax.step([v.summary["wall_time_s"] for v in line], [max(v.errors["error"], floor) for v in line],
                where="post", color="#c44e52", lw=1.2, label="Pareto front")
    ref = next(v for v in done if v.reference)
    ax.axvline(ref.summary["wall_time_s"], color="0.4", ls="--", lw=1,
               label=f"reference [{ref.label}] {ref.summary['wall_time_s']:.1f} s")
    t_min = min(v.summary["wall_time_s"] for v in done)
    for level, text in ((0.01, "1 %"), (0.05, "5 %")):
        ax.axhline(level, color="0.75", lw=0.8)
        ax.text(t_min, level, text, fontsize=7, color="0.4", va="bottom")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("relative error against the reference")
    ax.set_title(f"{title}: accuracy against cost", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
