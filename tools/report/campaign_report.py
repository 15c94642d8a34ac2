"""The robustness campaign's section of a report (tools/sil/campaign).

  campaign_section(rows_or_csv, out_dir) -> markdown text

writes histograms (final position error, peak slip, least normal force, run
time) as PNGs into out_dir and returns a markdown section that shows them
with the run counts. rows_or_csv: the path of a campaign.csv, or its rows
(dicts as csv.DictReader gives them, or the campaign's own rows). A figure no
run has (a wmr-sil without the floor model has no peak_slip_m_s) gets a line
saying so instead of a histogram. Needs numpy and matplotlib (Agg).
"""
import csv
import os

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# column, title, unit shown, scale from the CSV's SI unit, file name
HISTOGRAMS = [
    ("final_position_error_m", "Final position error", "mm", 1e3, "campaign_final_error.png"),
    ("peak_slip_m_s", "Peak wheel slip (max of right, left)", "mm/s", 1e3, "campaign_peak_slip.png"),
    ("min_normal_force_n", "Least normal force", "N", 1.0, "campaign_min_normal_force.png"),
    ("run_duration_s", "Run time (START to DONE)", "s", 1.0, "campaign_run_time.png"),
]
VERDICTS = ("tipped", "lifted", "fault", "off_goal", "error")
# both tails: the error and the slip are bad high, the least normal force low
PERCENTILES = (0, 1, 50, 99, 100)


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def column(rows, key):
    """The finite values of a column (CSV strings or numbers); empty cells and
    runs that did not reach DONE (for the run time) left out."""
    out = []
    for r in rows:
        if key == "run_duration_s" and str(r.get("reached_done")) != "True":
            continue
        v = r.get(key)
        if v is None or v == "":
            continue
        v = float(v)
        if np.isfinite(v):
            out.append(v)
    return np.asarray(out)


def histogram(values, title, unit, path):
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.hist(values, bins=min(50, max(5, int(np.sqrt(values.size)))), color="tab:blue", edgecolor="white")
    ax.set_xlabel("%s [%s]" % (title, unit))
    ax.set_ylabel("runs")
    ax.set_title("%s, %d runs" % (title, values.size))
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def counts_line(rows):
    flags = [str(r.get("verdict", "")).split("+") for r in rows]
    parts = ["%s %d" % (v, sum(v in f for f in flags)) for v in VERDICTS]
    return "%d runs: %s." % (len(rows), ", ".join(parts))


def campaign_section(rows_or_csv, out_dir, title="Robustness campaign"):
    """Writes the histogram PNGs into out_dir; returns the markdown section
    (PNG links relative to out_dir). ValueError when there are no rows."""
    rows = read_rows(rows_or_csv) if isinstance(rows_or_csv, (str, os.PathLike)) else list(rows_or_csv)
    if not rows:
        raise ValueError("campaign_section: no runs (empty campaign.csv?)")
    os.makedirs(out_dir, exist_ok=True)
    lines = ["## %s" % title, "", counts_line(rows), "",
             "| figure | runs | min | p1 | p50 | p99 | max |", "|---|---|---|---|---|---|---|"]
    figs = []
    for key, name, unit, scale, png in HISTOGRAMS:
        v = column(rows, key) * scale
        if v.size == 0:
            lines.append("| %s [%s] | 0 | - | - | - | - | - |" % (name, unit))
            figs.append("%s: no run has `%s` (absent from wmr-sil's JSON)." % (name, key))
            continue
        p = np.percentile(v, PERCENTILES)
        lines.append("| %s [%s] | %d | %s |" % (name, unit, v.size, " | ".join("%.4g" % x for x in p)))
        histogram(v, name, unit, os.path.join(out_dir, png))
        figs.append("![%s](%s)" % (name, png))
    return "\n".join(lines) + "\n\n" + "\n\n".join(figs) + "\n"
