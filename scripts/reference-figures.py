"""Prints the figures docs/reference-results.md quotes, from the committed reference folders
under results/ (after scripts/regenerate-references.sh), so that every number there can be
traced to its file. Standard library only.

    python3 scripts/reference-figures.py [RESULTS_FOLDER]
"""

import json
import os
import statistics
import sys


def load(folder, name):
    with open(os.path.join(folder, name, "results.json")) as f:
        return json.load(f)


def machine(results):
    m = results["machine"]
    return f"{m['cpu_model']}, {m['cores']} cores, commit {m['commit']}, {m['date']}"


def medians(results):
    """(label, particles) -> median ms per step."""
    return {(r["label"], r["particles"]): r["summary"]["median_ms"] for r in results["runs"]}


def checks(results):
    """Every run's check verdicts: label, particles, statuses seen."""
    out = []
    for r in results["runs"]:
        statuses = sorted({c["status"] for c in r.get("checks") or []})
        out.append((r["label"], r["particles"], r["status"], statuses))
    return out


def visits(run, start, end):
    """Max visits per step of `run` at simulated times in [start, end)."""
    return [
        rec["visits"]["max"] if isinstance(rec["visits"], dict) else rec["visits"]
        for rec in run["records"]
        if rec.get("visits") is not None and start <= rec["time"] < end
    ]


def print_checks(results):
    for label, particles, status, statuses in checks(results):
        print(f"  {label:<40} {particles:>8} {status:<10} checks {', '.join(statuses) or '-'}")


def default(folder):
    r = load(folder, "default")
    print("default:", machine(r))
    m = medians(r)
    grid = m[("cpu-grid", 8192)]
    for (label, particles), ms in sorted(m.items()):
        if particles == 8192:
            print(f"  {label:<40} {ms:9.3f} ms  {ms / grid:6.2f}x cpu-grid")
    print_checks(r)


def timing(folder):
    r = load(folder, "paper-fig4-timing-cpu")
    print("paper-fig4-timing-cpu:", machine(r))
    m = medians(r)
    for (label, particles), ms in sorted(m.items(), key=lambda x: (x[0][1], x[0][0])):
        ratio = ms / m[("cpu-grid", particles)]
        print(f"  {label:<12} {particles:>8} {ms:9.2f} ms  {ratio:5.2f}x cpu-grid")
    r = load(folder, "paper-fig4-timing")
    print("paper-fig4-timing:", machine(r))
    print_checks(r)


def dam(folder):
    for name in ["paper-fig4-dam", "dam-obstacle", "dam-paddle"]:
        r = load(folder, name)
        print(f"{name}:", machine(r))
        print_checks(r)


def visits_figures(folder):
    r = load(folder, "paper-fig4-visits")
    print("paper-fig4-visits:", machine(r))
    for run in r["runs"]:
        first = visits(run, 0.0, 1e9)[:1]
        late = visits(run, 1.0, 3.01)
        if not late:
            continue
        print(
            f"  {run['label']:<44} first {first[0] if first else '-':>5}  t in [1, 3]: "
            f"median {statistics.median(late):6.0f}  min {min(late):5}  max {max(late):5}"
        )
    r = load(folder, "visits-every-step")
    print("visits-every-step:", machine(r))
    pca = None
    rows = []
    for run in r["runs"]:
        records = run["records"]
        half = records[len(records) // 2 :]
        values = [rec["visits"] for rec in half if rec.get("visits") is not None]
        values = [v["max"] if isinstance(v, dict) else v for v in values]
        reorder = [rec["phases_ms"].get("reorder") for rec in records if not rec["warmup"]]
        reorder = [t for t in reorder if t is not None]
        median_visits = statistics.median(values) if values else None
        if "pca" in run["label"]:
            pca = median_visits
        rows.append((run["label"], median_visits, statistics.median(reorder) if reorder else None))
    for label, median_visits, reorder in rows:
        ratio = f"{median_visits / pca:5.2f}x PCA" if pca and median_visits else ""
        cost = f"re-ordering {reorder:8.2f} ms" if reorder is not None else ""
        print(f"  {label:<44} median max visits {median_visits}  {ratio}  {cost}")
    print_checks(r)


def bench(folder):
    path = os.path.join(folder, "bench-cpu")
    print("bench-cpu:")
    for name in sorted(os.listdir(path)):
        if not name.endswith(".json"):
            continue
        with open(os.path.join(path, name)) as f:
            report = json.load(f)
        if "rounds" in report:
            # scripts/size-scaling.py's rounds of separate processes.
            med = report["medians"]
            print(f"  {name:<36} {report['build_commit']} {len(report['rounds'])} rounds of "
                  f"{report['finder']}: {report['small_points']} points {med['small_ms']:.2f} ms, "
                  f"{report['large_points']} {med['large_ms']:.2f} (1 thread "
                  f"{med['large_one_thread_ms']:.2f}); slope median {med['slope']:.3f} "
                  f"(of the medians {report['slope_of_medians']:.3f}, rounds "
                  f"{min(r['slope'] for r in report['rounds']):.3f} to "
                  f"{max(r['slope'] for r in report['rounds']):.3f}); 2 threads against 1 median "
                  f"{med['thread_speedup']:.2f}x (rounds "
                  f"{min(r['thread_speedup'] for r in report['rounds']):.2f} to "
                  f"{max(r['thread_speedup'] for r in report['rounds']):.2f})")
            continue
        m = report["machine"]
        cells = "  ".join(f"{f['name']} {f['median_ms']:.1f}" for f in report["finders"])
        rounds = ", interleaved" if report.get("interleaved") else ""
        print(f"  {name:<36} {m['commit']} threads {m['threads']}{rounds}: {cells}")
        for finder in report["finders"]:
            phases = finder.get("phases") or []
            if phases:
                split = ", ".join(f"{p['name']} {p['median_ms']:.2f}" for p in phases)
                print(f"    {finder['name']} phases (medians, ms): {split}")


def main():
    folder = sys.argv[1] if len(sys.argv) > 1 else "results"
    default(folder)
    timing(folder)
    dam(folder)
    visits_figures(folder)
    bench(folder)


if __name__ == "__main__":
    main()
