#!/usr/bin/env python3
"""Summarises a tools/gpu_check.sh folder into summary.json and summary.md.

Reads what the steps left (steps.tsv, info.log and the JSON files of the benchmarks and
renders); a step that failed or was cut short leaves its figures out, and the summary says
so. Standard library only, so it runs wherever the check does.

    python3 tools/gpu_summary.py OUT
"""

import json
import sys
from pathlib import Path


def load(path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def steps(folder):
    rows = []
    for line in (folder / "steps.tsv").read_text().splitlines():
        name, verdict, status, seconds = line.split("\t")
        rows.append({"step": name, "verdict": verdict, "status": int(status), "seconds": float(seconds)})
    return rows


def adapter(folder):
    try:
        lines = (folder / "info.log").read_text().splitlines()
    except OSError:
        return None, None
    first = next((l for l in lines if l and not l.startswith(" ")), None)
    tuning = next((l.strip() for l in lines if "renders use:" in l), None)
    return first, tuning


def render_figures(stats):
    if stats is None:
        return None
    return {
        "width": stats["width"],
        "height": stats["height"],
        "mean_spp": stats["mean_spp"],
        "seconds": stats["seconds"],
        "setup_seconds": stats["setup_seconds"],
        "mrays_per_s": stats["mrays_per_s"],
        "rays": stats["rays"],
        "estimated_rmse": stats["estimated_rmse"],
        "stopped_by": stats["stopped_by"],
        "dispatches": stats["dispatches"],
        "dispatch": stats.get("dispatch"),
    }


def summarise(folder):
    summary = {"commit": (folder / "commit.txt").read_text().strip() if (folder / "commit.txt").exists() else None}
    summary["adapter"], summary["tuning"] = adapter(folder)
    summary["steps"] = steps(folder)
    trace = load(folder / "trace.json")
    if trace:
        summary["trace"] = [
            {k: r[k] for k in ("mesh", "bvh", "rays", "query", "workgroup_size", "ray_count", "mrays_per_s")}
            for r in trace["rows"]
        ]
    suite = load(folder / "suite.json")
    if suite:
        summary["suite"] = [
            {k: r[k] for k in ("scene", "width", "spp", "triangles", "pipeline_seconds", "render_seconds", "mrays_per_s")}
            for r in suite
        ]
    spec = load(folder / "specialisation.json")
    if spec:
        summary["specialisation"] = [
            {k: r[k] for k in ("scene", "shader", "wgsl_bytes", "compile_seconds", "render_seconds")} for r in spec
        ]
    summary["showcase"] = render_figures(load(folder / "showcase.json"))
    summary["render_workgroups"] = {
        p.stem.removeprefix("workgroup_"): render_figures(load(p)) for p in sorted(folder.glob("workgroup_*.json"))
    }
    summary["headline"] = {
        p.stem.removeprefix("headline_"): render_figures(load(p)) for p in sorted(folder.glob("headline_*.json"))
    }
    summary["time_to_error"] = {
        p.stem.removeprefix("error_"): render_figures(load(p)) for p in sorted(folder.glob("error_*.json"))
    }
    return summary


def markdown(s):
    out = [f"# prism GPU check: {s['adapter'] or 'adapter unknown'}", ""]
    out += [f"Commit {s['commit']}. Tuning: {s['tuning']}.", ""]
    out += ["| step | verdict | s |", "|---|---|---:|"]
    out += [f"| {r['step']} | {r['verdict']} | {r['seconds']:.1f} |" for r in s["steps"]]

    def renders(title, rows):
        rows = {k: v for k, v in rows.items() if v}
        if not rows:
            return []
        lines = ["", f"## {title}", "", "| run | size | spp | s | Mrays/s | est. RMSE | longest dispatch s |",
                 "|---|---|---:|---:|---:|---:|---:|"]
        for name, r in rows.items():
            longest = (r.get("dispatch") or {}).get("longest_seconds", float("nan"))
            lines.append(
                f"| {name} | {r['width']}×{r['height']} | {r['mean_spp']:.1f} | {r['seconds']:.3f} | "
                f"{r['mrays_per_s']:.1f} | {r['estimated_rmse'] or float('nan'):.5f} | {longest:.4f} |"
            )
        return lines

    out += renders("Headline renders (camera + shadow rays)", s["headline"])
    out += renders("Time to the error target", s["time_to_error"])
    out += renders("Showcase", {"showcase": s["showcase"]})
    out += renders("Render workgroup sweep (showcase)", s["render_workgroups"])
    if s.get("trace"):
        out += ["", "## Trace API (`prism bench trace`)", "", "| mesh | bvh | rays | query | workgroup | Mrays/s |",
                "|---|---|---|---|---:|---:|"]
        out += [
            f"| {r['mesh']} | {r['bvh']} | {r['rays']} | {r['query']} | {r['workgroup_size']} | {r['mrays_per_s']:.1f} |"
            for r in s["trace"]
        ]
    if s.get("suite"):
        out += ["", "## Suite (`prism bench suite`)", "", "| scene | size | spp | pipeline s | render s | Mrays/s |",
                "|---|---:|---:|---:|---:|---:|"]
        out += [
            f"| {r['scene']} | {r['width']} | {r['spp']} | {r['pipeline_seconds']:.2f} | {r['render_seconds']:.3f} | {r['mrays_per_s']:.1f} |"
            for r in s["suite"]
        ]
    if s.get("specialisation"):
        out += ["", "## Specialisation", "", "| scene | shader | WGSL bytes | compile s | render s |",
                "|---|---|---:|---:|---:|"]
        out += [
            f"| {r['scene']} | {r['shader']} | {r['wgsl_bytes']} | {r['compile_seconds']:.2f} | {r['render_seconds']:.3f} |"
            for r in s["specialisation"]
        ]
    return "\n".join(out) + "\n"


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: tools/gpu_summary.py OUT")
    folder = Path(sys.argv[1])
    if not (folder / "steps.tsv").is_file():
        sys.exit(f"{folder}: no steps.tsv (not a gpu_check folder)")
    s = summarise(folder)
    (folder / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    (folder / "summary.md").write_text(markdown(s))


if __name__ == "__main__":
    main()
