"""Tests of the robustness campaign (tools/sil/campaign) and its report
section (tools/report/campaign_report.py), pytest.

  python3 -m pytest tests/sim/test_campaign.py --sil PATH/wmr-sil [--plan-tool PATH/wmr-plan]
                    --config-dir config --work DIR

The helpers' tests (drawing, percentiles, plant INI, verdicts, report) need
no build; the campaign tests run a small campaign against the wmr-sil of
--sil (its build directory is the campaign's --build; with --plan-tool the
campaign plans scenario 1 itself, else it runs builtin:paper:17 online).
The campaign seed is WMR_TEST_SEED (tests/conftest.py prints it).
"""
import csv
import importlib.machinery
import importlib.util
import json
import os
import shlex
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CAMPAIGN = os.path.join(ROOT, "tools", "sil", "campaign")
sys.path.insert(0, os.path.join(ROOT, "tools", "report"))
import campaign_report  # noqa: E402


def load_campaign():
    loader = importlib.machinery.SourceFileLoader("campaign", CAMPAIGN)
    spec = importlib.util.spec_from_loader("campaign", loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


cp = load_campaign()
DEFAULT_RANGES = {key: lo_hi for key, lo_hi, _, _ in cp.RANGES.values()}
FIGURE_COLUMNS = ["final_position_error_m", "final_error_theta_deg", "run_duration_s", "min_normal_force_n",
                  "max_tracking_error_m", "peak_cmd_nm", "saturation_count", "final_state", "fault", "verdict"]


# ---- helpers, without wmr-sil ----

def test_parse_range():
    assert cp.parse_range("--load-kg", "0,20", (0, 100)) == (0.0, 20.0)
    assert cp.parse_range("--uncertainty", "5", (-50, 100)) == (5.0, 5.0)
    for bad in ("20,0", "x", "1,2,3", "-1,2", "0,101", "nan", ""):
        with pytest.raises(cp.CampaignError) as e:
            cp.parse_range("--load-kg", bad, (0, 100))
        assert "--load-kg '%s'" % bad in str(e.value)


def test_percentiles(ctx):
    p = cp.percentiles(list(range(1, 102)) + [None], "high")
    assert p == {"n": 101, "p50": 51.0, "p90": 91.0, "p99": 100.0, "max": 101.0}
    low = cp.percentiles(list(range(1, 102)), "low")
    assert low == {"n": 101, "p50": 51.0, "p10": 11.0, "p1": 2.0, "min": 1.0}
    rng = np.random.default_rng(ctx.seed)
    v = list(rng.lognormal(size=37))
    hi, lo = cp.percentiles(v, "high"), cp.percentiles(v, "low")
    assert hi["p50"] <= hi["p90"] <= hi["p99"] <= hi["max"] == max(v)
    assert lo["p50"] >= lo["p10"] >= lo["p1"] >= lo["min"] == min(v)
    assert cp.percentiles([None], "high") == {"n": 0, "p50": None, "p90": None, "p99": None, "max": None}


def test_run_seeds(ctx):
    a = cp.draw_run_seeds(ctx.seed, 500)
    assert len(set(a)) == 500 and all(1 <= s < 2 ** 53 for s in a)
    assert a == cp.draw_run_seeds(ctx.seed, 500)
    assert a[:20] == cp.draw_run_seeds(ctx.seed, 20)  # a shorter campaign is a prefix
    assert a[:20] != cp.draw_run_seeds(ctx.seed + 1, 20)


def test_draw_params(ctx):
    seeds = cp.draw_run_seeds(ctx.seed, 300)
    ps = [cp.draw_params(s, DEFAULT_RANGES) for s in seeds]
    for key, (lo, hi) in DEFAULT_RANGES.items():
        v = np.array([p[key] for p in ps])
        assert v.min() >= lo and v.max() <= hi, key
        if hi > lo:  # spread over the range, not stuck at a value
            assert v.max() - v.min() > 0.8 * (hi - lo), key
    assert ps[0] == cp.draw_params(seeds[0], DEFAULT_RANGES)
    p = ps[0]
    assert p["velocity_noise_rad_s"] == pytest.approx(0.01 * p["noise_scale"])
    assert p["encoder_noise_counts"] == pytest.approx(1.0 * p["noise_scale"])
    fixed = dict(DEFAULT_RANGES, floor_friction=(0.8, 0.8))
    q = cp.draw_params(seeds[0], fixed)
    assert q["floor_friction"] == 0.8
    assert q["load_mass_kg"] == p["load_mass_kg"]  # fixing one range leaves the others' draws


def ini_values(text, section, key):
    cur, out = "", []
    for line in text.splitlines():
        s = line.split(";")[0].strip()
        if s.startswith("["):
            cur = s.strip("[]").strip()
        elif "=" in s and cur == section and s.split("=")[0].strip() == key:
            out.append(float(s.split("=")[1]))
    return out


def test_load_izz_as_load20(ctx):
    with open(os.path.join(ctx.config_dir, "load20.ini")) as f:
        text = f.read()
    m, izz = ini_values(text, "robot", "load_mass_kg")[0], ini_values(text, "robot", "load_izz_kgm2")[0]
    assert cp.load_izz_kgm2(m) == pytest.approx(izz, rel=1e-12)
    assert cp.load_izz_kgm2(0.0) == 0.0  # config.c refuses an inertia without mass


def test_plant_ini_text(ctx):
    with open(os.path.join(ctx.config_dir, "default.ini")) as f:
        text = f.read()
    out = cp.plant_ini_text(text, 12.5, 1.3333)
    assert ini_values(out, "robot", "load_mass_kg") == [12.5]
    assert ini_values(out, "robot", "load_izz_kgm2") == [1.3333]
    assert ini_values(out, "robot", "body_mass_kg") == ini_values(text, "robot", "body_mass_kg")
    assert ini_values(out, "floor", "friction_coeff") == ini_values(text, "floor", "friction_coeff")
    assert max(len(line) for line in out.splitlines()) <= 197  # wmr/config.h
    bare = cp.plant_ini_text("[floor]\nfriction_coeff = 0.8\n", 3.0, 0.32)
    assert ini_values(bare, "robot", "load_mass_kg") == [3.0]
    assert ini_values(bare, "floor", "friction_coeff") == [0.8]


def test_ini_value(ctx):
    with open(os.path.join(ctx.config_dir, "default.ini")) as f:
        text = f.read()
    assert cp.ini_value(text, "control", "goal_tolerance_m") == ini_values(text, "control", "goal_tolerance_m")[0]
    assert cp.ini_value(text, "robot", "goal_tolerance_m") is None  # another section's key
    assert cp.ini_value("[control]\nkp_1_s2 = 25\n", "control", "goal_tolerance_m") is None


def row(**kw):
    r = {"exit_code": 0, "final_state": "DONE", "fault": "NONE", "reached_done": True, "lifted_cycles": 0}
    r.update(kw)
    return r


def test_verdicts():
    lifts = {"lift_events_" + n: 0 for n in ("right", "left", "front", "rear")}
    assert cp.verdict_of(row()) == "ok"
    assert cp.verdict_of(row(**lifts)) == "ok"
    assert cp.verdict_of(row(exit_code=3)) == "tipped"
    assert cp.verdict_of(row(tipped=True)) == "tipped"
    assert cp.verdict_of(row(**dict(lifts, lift_events_front=2))) == "lifted"
    assert cp.verdict_of(row(lifted_cycles=5)) == "lifted"  # the older wmr-sil: no lift_events
    assert cp.verdict_of(row(lifted_cycles=5, **lifts)) == "ok"  # lift_events decide when present
    assert cp.verdict_of(row(final_state="FAULT", fault="TRACKING", reached_done=False)) == "fault"
    assert cp.verdict_of(row(final_state="RUNNING", reached_done=False)) == "fault"
    assert cp.verdict_of(row(exit_code=3, tipped=True, final_state="FAULT")) == "tipped+fault"
    assert cp.verdict_of(row(final_position_error_m=0.06), 0.05) == "off_goal"
    assert cp.verdict_of(row(final_position_error_m=0.04), 0.05) == "ok"
    assert cp.verdict_of(row(final_position_error_m=0.06)) == "ok"  # no tolerance: no judgement
    err = {"exit_code": 1, "error": "exit 1: plan error"}
    assert cp.verdict_of(err) == "error"


def test_figures_of_new_keys():
    data = {"final_position_error_m": 0.002, "peak_slip_m_s": [0.01, 0.03], "slip_distance_m": [0.1, 0.2],
            "peak_friction_used": [0.5, 0.7], "lift_events": [0, 1, 2, 0], "tipped": False, "floor_friction": 0.75}
    f = cp.figures_of(data)
    assert f["peak_slip_m_s"] == 0.03 and f["peak_slip_right_m_s"] == 0.01
    assert f["slip_distance_left_m"] == 0.2 and f["peak_friction_used"] == 0.7
    assert (f["lift_events_left"], f["lift_events_front"]) == (1, 2)
    assert f["floor_friction_reported"] == 0.75 and f["tipped"] is False
    old = cp.figures_of({"final_position_error_m": 0.002})  # a wmr-sil before the floor model
    assert old["peak_slip_m_s"] is None and old["lift_events_right"] is None and old["tipped"] is None


def test_bad_options_exit_2(capsys):
    for argv, named in ((["--runs", "0"], "--runs '0'"), (["--friction", "0.9,0.1"], "--friction '0.9,0.1'"),
                        (["--build", "/nonexistent"], "--build '/nonexistent'"),
                        (["--plan", "/nonexistent.bin", "--build", "/nonexistent"], "/nonexistent")):
        assert cp.main(argv) == 2
        assert named in capsys.readouterr().err


def synthetic_rows(ctx, n, slip=True):
    rng = np.random.default_rng(ctx.seed)
    rows = []
    for i in range(n):
        r = {"final_position_error_m": str(rng.uniform(0, 0.004)), "min_normal_force_n": str(rng.uniform(150, 250)),
             "run_duration_s": str(rng.uniform(5.6, 6.1)), "reached_done": "True",
             "peak_slip_m_s": str(rng.uniform(0, 0.02)) if slip else "", "verdict": "ok"}
        rows.append(r)
    rows[0]["verdict"], rows[0]["reached_done"], rows[0]["run_duration_s"] = "fault", "False", "0"
    return rows


def test_report_section(ctx, tmp_path):
    rows = synthetic_rows(ctx, 40)
    md = campaign_report.campaign_section(rows, str(tmp_path))
    for _, _, _, _, png in campaign_report.HISTOGRAMS:
        assert os.path.getsize(tmp_path / png) > 1000, png
        assert "](%s)" % png in md
    assert "40 runs: tipped 0, lifted 0, fault 1, off_goal 0, error 0." in md
    assert "| Run time (START to DONE) [s] | 39 |" in md  # the faulted run has no run time
    no_slip = campaign_report.campaign_section(synthetic_rows(ctx, 10, slip=False), str(tmp_path / "b"))
    assert "no run has `peak_slip_m_s`" in no_slip
    assert not (tmp_path / "b" / "campaign_peak_slip.png").exists()
    with pytest.raises(ValueError):
        campaign_report.campaign_section([], str(tmp_path))


# ---- a small campaign against wmr-sil ----

@pytest.fixture(scope="module")
def camp_ctx(ctx):
    if not ctx.sil:
        pytest.skip("no --sil: the campaign tests need a built wmr-sil")
    build = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(ctx.sil))))
    args = ["--build", build, "--config", os.path.join(ctx.config_dir, "default.ini")]
    if not ctx.plan_tool:
        args += ["--plan", "builtin:paper:17", "--mode", "online"]
        print("campaign plan: builtin:paper:17, online (no wmr-plan)")
    return ctx, args


def run_campaign(camp_ctx, out, *extra):
    ctx, args = camp_ctx
    cmd = [sys.executable, CAMPAIGN, "--out", out] + args + list(extra)
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    print(p.stdout + p.stderr)
    assert p.returncode in (0, 1), "campaign failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr)
    with open(os.path.join(out, "campaign.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(out, "campaign.json")) as f:
        summary = json.load(f)
    return p, rows, summary


@pytest.fixture(scope="module")
def small(camp_ctx):
    ctx = camp_ctx[0]
    out = os.path.join(ctx.work, "campaign_a")
    return run_campaign(camp_ctx, out, "--runs", "8", "--jobs", "2", "--seed", str(ctx.seed), "--keep-json")


def test_campaign_structure(camp_ctx, small):
    ctx = camp_ctx[0]
    p, rows, summary = small
    lines = p.stdout.strip().splitlines()
    assert lines[0].startswith("campaign: seed %d " % ctx.seed)
    assert "wall time" in lines[-1] and "runs/s" in lines[-1]
    assert len(rows) == 8 and list(rows[0].keys()) == cp.CSV_COLUMNS
    assert [int(r["index"]) for r in rows] == list(range(8))
    assert [int(r["seed"]) for r in rows] == cp.draw_run_seeds(ctx.seed, 8)
    assert summary["campaign_seed"] == ctx.seed and summary["runs"] == 8
    assert summary["goal_tolerance_m"] == 0.05  # config/default.ini [control]
    if "--floor-friction" in subprocess.run([ctx.sil, "--help"], stdout=subprocess.PIPE, text=True).stdout:
        # the floor model's wmr-sil: the friction is applied and every key is there
        assert summary["floor_friction_applied"] and summary["missing_keys"] == []
        assert all(r["floor_friction_reported"] == r["floor_friction"] for r in rows)
        assert all(r["peak_slip_m_s"] != "" and r["lift_events_rear"] != "" for r in rows)
    for r in rows:
        assert r["exit_code"] in ("0", "1", "3") and r["final_state"], r
        assert float(r["final_position_error_m"]) >= 0.0
        assert os.path.exists(os.path.join(ctx.work, "campaign_a", "runs", r["seed"] + ".json"))  # --keep-json


def test_campaign_verdicts_and_exit(small):
    p, rows, summary = small
    bad = [r for r in rows if r["verdict"] != "ok"]
    assert (p.returncode == 1) == bool(bad)
    assert [b["seed"] for b in summary["bad_runs"]] == [int(r["seed"]) for r in bad]
    for k in cp.VERDICTS:
        assert summary["counts"][k] == sum(k in r["verdict"].split("+") for r in rows), k
    counts = summary["counts"]
    assert ("runs 8: tipped %d, lifted %d, faults %d, off goal %d (> 0.05 m), errors %d"
            % (counts["tipped"], counts["lifted"], counts["fault"], counts["off_goal"], counts["error"])) in p.stdout
    if bad:
        assert "seeds of the runs that tipped, lifted or failed: " in p.stdout


def test_campaign_percentiles(small):
    _, rows, summary = small
    for key, _, _, tail in cp.FIGURES:
        s = summary["percentiles"][key]
        pool = [r for r in rows if key != "run_duration_s" or r["reached_done"] == "True"]
        vals = [float(r[key]) for r in pool if r[key] != ""]
        assert s["n"] == len(vals), key
        if not vals:
            assert key in ("peak_slip_m_s",), key  # only the new keys may be absent
            assert key in summary["missing_keys"]
            continue
        if tail == "high":
            assert s["p50"] <= s["p90"] <= s["p99"] <= s["max"] == max(vals), key
        else:
            assert s["p50"] >= s["p10"] >= s["p1"] >= s["min"] == min(vals), key
        assert s["p50"] == pytest.approx(float(np.percentile(vals, 50)), rel=1e-12), key


def test_campaign_reproduces(camp_ctx, small):
    """The same campaign seed on another number of jobs: the same draws and
    figures; another seed: other draws."""
    ctx = camp_ctx[0]
    _, rows, _ = small
    _, again, _ = run_campaign(camp_ctx, os.path.join(ctx.work, "campaign_b"), "--runs", "8", "--jobs", "1",
                               "--seed", str(ctx.seed))
    drawn = [k for k in cp.CSV_COLUMNS[:cp.CSV_COLUMNS.index("verdict")]]
    for a, b in zip(rows, again):
        assert [a[k] for k in drawn + FIGURE_COLUMNS] == [b[k] for k in drawn + FIGURE_COLUMNS]
    _, other, _ = run_campaign(camp_ctx, os.path.join(ctx.work, "campaign_c"), "--runs", "2", "--jobs", "2",
                               "--seed", str(ctx.seed + 1))
    assert other[0]["seed"] != rows[0]["seed"] and other[0]["load_mass_kg"] != rows[0]["load_mass_kg"]


def test_campaign_rerun_one_seed(camp_ctx, small):
    """A run's printed command, alone: the campaign's figures bit for bit."""
    ctx = camp_ctx[0]
    _, rows, _ = small
    r = rows[5]
    j = os.path.join(ctx.work, "rerun.json")
    p = subprocess.run(shlex.split(r["command"]) + ["--json", j], stdout=subprocess.PIPE, text=True)
    assert p.returncode in (0, 3), p.stdout
    assert "seed %s" % r["seed"] in p.stdout
    with open(j) as f:
        data = json.load(f)
    assert data["seed"] == int(r["seed"])
    for k in ("final_position_error_m", "min_normal_force_n", "run_duration_s", "max_tracking_error_m"):
        assert repr(data[k]) == r[k], k
    assert data["plant_config"].endswith(r["seed"] + ".ini")


def test_campaign_failure_names_seed(camp_ctx):
    """A load far beyond the drives (1.5 t) and no time scaling: every run
    fails (a tracking fault, or DONE far off the goal), exit 1, the seeds and
    commands are printed, and a printed command fails again alone."""
    ctx = camp_ctx[0]
    p, rows, summary = run_campaign(camp_ctx, os.path.join(ctx.work, "campaign_heavy"), "--runs", "2",
                                    "--jobs", "2", "--seed", str(ctx.seed), "--load-kg", "1500,3000",
                                    "--mode", "off")
    assert p.returncode == 1
    assert all(r["verdict"] != "ok" for r in rows)
    line = [x for x in p.stdout.splitlines() if x.startswith("seeds of the runs that tipped, lifted or failed: ")]
    assert line and line[0].split(": ")[1].split() == [r["seed"] for r in rows]
    cmd = summary["bad_runs"][0]["command"]
    assert cmd in p.stdout
    j = os.path.join(ctx.work, "rerun_heavy.json")
    subprocess.run(shlex.split(cmd) + ["--quiet", "--json", j], check=False)
    with open(j) as f:
        data = json.load(f)
    assert (data["final_state"], data["fault"]) == (rows[0]["final_state"], rows[0]["fault"])
    assert repr(data["final_position_error_m"]) == rows[0]["final_position_error_m"]


def test_report_of_campaign(small, tmp_path):
    _, rows, _ = small
    md = campaign_report.campaign_section(rows, str(tmp_path))
    assert "8 runs:" in md and os.path.exists(tmp_path / "campaign_final_error.png")


# ---- against the floor model's interface, before it lands in wmr-sil ----

FAKE_SIL = r'''#!/usr/bin/python3
"""A stand-in wmr-sil with the floor model's interface: --floor-friction, the
new JSON keys and exit 3 on a tip-over (friction above 0.85 tips here)."""
import json, sys
if "--help" in sys.argv:
    print("  --floor-friction MU   the floor's friction coefficient")
    sys.exit(0)
args = [x for x in sys.argv[1:] if x not in ("--uncertainty-random", "--quiet")]
a = dict(zip(args[0::2], args[1::2]))
mu = float(a["--floor-friction"])
load = [float(l.split("=")[1].split(";")[0]) for l in open(a["--plant-config"]) if l.startswith("load_mass_kg")][0]
tipped = mu > 0.85
d = {"seed": int(a["--seed"]), "final_state": "FAULT" if tipped else "DONE", "fault": "NONE",
     "reached_done": not tipped, "final_position_error_m": load * 1e-4, "run_duration_s": 5.0 + mu,
     "min_normal_force_n": 300.0 - 10 * load, "lifted_cycles": 0, "floor_friction": mu, "tipped": tipped,
     "tip_time_s": 2.5 if tipped else None, "peak_slip_m_s": [mu * 0.01, mu * 0.02],
     "slip_distance_m": [0.1, 0.2], "peak_friction_used": [0.3, 0.4], "slip_dissipated_j": 1.5,
     "lift_events": [0, 0, 1 if load > 15 else 0, 0]}
print("wmr-sil: seed %d" % d["seed"])
json.dump(d, open(sys.argv[sys.argv.index("--json") + 1], "w"))
sys.exit(3 if tipped else 0)
'''


def test_campaign_floor_model_interface(ctx, tmp_path):
    """With a wmr-sil that has --floor-friction and the new keys: the option is
    passed, slip is summarised, exit 3 counts as a tip-over and lift_events as
    lifts."""
    sil = tmp_path / "build" / "tools" / "sil" / "wmr-sil"
    sil.parent.mkdir(parents=True)
    sil.write_text(FAKE_SIL)
    sil.chmod(0o755)
    out = str(tmp_path / "out")
    p = subprocess.run([sys.executable, CAMPAIGN, "--build", str(tmp_path / "build"), "--plan", "builtin:paper:17",
                        "--mode", "online", "--runs", "30", "--jobs", "2", "--seed", str(ctx.seed), "--out", out],
                       stdout=subprocess.PIPE, text=True)
    print(p.stdout)
    with open(os.path.join(out, "campaign.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(out, "campaign.json")) as f:
        summary = json.load(f)
    tipped = [r for r in rows if float(r["floor_friction"]) > 0.85]
    lifted = [r for r in rows if float(r["load_mass_kg"]) > 15]
    assert tipped and lifted, "the draws should cover both cases in 30 runs"
    assert p.returncode == 1
    assert all("--floor-friction " + r["floor_friction"] in r["command"] for r in rows)
    assert all(r["floor_friction_reported"] == r["floor_friction"] for r in rows)
    assert summary["counts"]["tipped"] == len(tipped) and summary["counts"]["lifted"] == len(lifted)
    assert summary["counts"]["error"] == 0 and summary["missing_keys"] == []
    assert all("tipped" in r["verdict"] and r["exit_code"] == "3" for r in tipped)
    slip = summary["percentiles"]["peak_slip_m_s"]
    assert slip["n"] == 30 and slip["max"] == max(0.02 * float(r["floor_friction"]) for r in rows)
    assert "NOT applied" not in p.stdout and "absent from" not in p.stdout
    assert "tipped at 2.500 s" in p.stdout
