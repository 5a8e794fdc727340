#!/usr/bin/env python3
"""Index of the committed reports (docs/reports/README.md), written by make_reports.sh:
python3 perf/report/summarize.py REPORTS_DIR SCENE...   (standard library only)."""
import csv
import os
import sys


def rows(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def first_line_with(path, prefix):
    if not os.path.exists(path):
        return ""
    with open(path) as f:
        for line in f:
            if line.startswith(prefix):
                return line.strip()
    return ""


def main():
    out, scenes = sys.argv[1], sys.argv[2:]
    print("# Committed error-against-time reports\n")
    print("Regenerate with `bash perf/report/make_reports.sh build` (method: docs/ERROR-VS-TIME.md).\n")
    for s in scenes:
        name = s.split(":", 1)[1] if ":" in s else s
        md = os.path.join(out, name, "report.md")
        print("- [%s](%s/report.md): %s; %s" % (s, name, first_line_with(md, "- resolution:")[2:],
                                                first_line_with(md, "- reference:")[2:]))
    print("\n## Table 3 (partial times by subtraction), all reports\n")
    print("| scene | #BF | RT ms (%) | BF ms (%) | RES ms (%) | FPS RT+BF | FPS RT+BF+RES |")
    print("|---|---|---|---|---|---|---|")
    for s in scenes:
        name = s.split(":", 1)[1] if ":" in s else s
        t = {r["row"]: r for r in rows(os.path.join(out, name, "table3.csv"))}
        bf = first_line_with(os.path.join(out, name, "report.md"), "- SPMM materials:")
        nbf = bf.split("(#BF): ")[1].split(",")[0] if "(#BF): " in bf else "?"
        if len(t) == 3:
            cell = lambda r: "%.2f (%.0f%%)" % (float(t[r]["partial_ms"]), float(t[r]["partial_pct"]))
            print("| %s | %s | %s | %s | %s | %.1f | %.1f |" % (s, nbf, cell("RT"), cell("RT+BF"), cell("RT+BF+RES"),
                                                              float(t["RT+BF"]["fps"]), float(t["RT+BF+RES"]["fps"])))
    print("\n## Table 3, exact per-stage device times (wavefront pipeline, same full setting)\n")
    print("| scene | RT device ms (%) | BF device ms (%) | RES device ms (%) | SPMM share |")
    print("|---|---|---|---|---|")
    for s in scenes:
        name = s.split(":", 1)[1] if ":" in s else s
        t = {r["row"]: r for r in rows(os.path.join(out, name, "table3.csv"))}
        if len(t) == 3 and t["RT"].get("wavefront_stage_device_ms", "n/a") != "n/a":
            cell = lambda r: "%.2f (%.0f%%)" % (float(t[r]["wavefront_stage_device_ms"]),
                                                float(t[r]["wavefront_stage_pct"]))
            share = float(t["RT+BF"]["wavefront_stage_pct"]) + float(t["RT+BF+RES"]["wavefront_stage_pct"])
            print("| %s | %s | %s | %s | %.0f%% |" % (s, cell("RT"), cell("RT+BF"), cell("RT+BF+RES"), share))
    print("\n## Convergence slopes (log RMSE against log spp)\n")
    print("| scene | estimator | slope raw (spp <= R/16) | slope corrected (spp <= R/4) |")
    print("|---|---|---|---|")
    for s in scenes:
        name = s.split(":", 1)[1] if ":" in s else s
        for r in rows(os.path.join(out, name, "slopes.csv")):
            print("| %s | %s | %.3f | %.3f |" % (s, r["estimator"], float(r["slope_raw"]), float(r["slope_corrected"])))
    print("\n## Table 4 per report\n")
    for s in scenes:
        name = s.split(":", 1)[1] if ":" in s else s
        p = os.path.join(out, name, "table4.md")
        if os.path.exists(p):
            print("### %s\n" % s)
            with open(p) as f:
                print(f.read())
    return 0


if __name__ == "__main__":
    sys.exit(main())
